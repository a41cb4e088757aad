//! Power-quality metrics: sliding one-cycle RMS, three-phase space-vector magnitude, IEEE 1159
//! event detection and classification, and the DVR figures of merit (retained voltage, load
//! voltage during the event, response and recovery time).

use crate::error::{Error, Result};
use crate::thd::{analyse, ThdConfig, ThdMode};

/// A sliding RMS: values at the sample times that have a full window behind them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RmsSeries {
    /// Times, s (each at least one window after the first sample).
    pub time: Vec<f64>,
    /// RMS over the window `[t - period, t]`, in the signal's unit.
    pub rms: Vec<f64>,
}

/// The sliding RMS over a window of `period` seconds (one cycle: `1 / f0`), treating the signal
/// as piecewise linear between samples (exact integrals of `x^2`), so any step pattern works.
pub fn sliding_rms(time: &[f64], values: &[f64], period: f64) -> Result<RmsSeries> {
    if time.len() != values.len() || time.len() < 2 {
        return Err(Error::InvalidParameter {
            name: "values",
            message: format!(
                "{} values for {} times (need at least 2)",
                values.len(),
                time.len()
            ),
        });
    }
    if period.is_nan() || period <= 0.0 {
        return Err(Error::InvalidParameter {
            name: "period",
            message: format!("{period} s must be positive"),
        });
    }
    // cum[k] = integral of x^2 from time[0] to time[k].
    let mut cum = Vec::with_capacity(time.len());
    cum.push(0.0);
    for k in 1..time.len() {
        let (a, b, h) = (values[k - 1], values[k], time[k] - time[k - 1]);
        cum.push(cum[k - 1] + h * (a * a + a * b + b * b) / 3.0);
    }
    // Integral of x^2 from time[0] to tau, tau inside segment j.
    let partial = |j: usize, tau: f64| -> f64 {
        if j + 1 >= time.len() {
            return cum[j];
        }
        let (a, b, h) = (values[j], values[j + 1], time[j + 1] - time[j]);
        let d = tau - time[j];
        let s = b - a;
        cum[j] + a * a * d + a * s * d * d / h + s * s * d * d * d / (3.0 * h * h)
    };
    let mut out = RmsSeries::default();
    let tol = 1e-9 * period;
    let mut j = 0;
    for k in 0..time.len() {
        let tau = time[k] - period;
        if tau < time[0] - tol {
            continue;
        }
        let tau = tau.max(time[0]);
        while j + 1 < time.len() && time[j + 1] <= tau {
            j += 1;
        }
        let e = (cum[k] - partial(j, tau)).max(0.0);
        out.time.push(time[k]);
        out.rms.push((e / period).sqrt());
    }
    Ok(out)
}

/// Space-vector magnitude `|(2/3)(a + alpha b + alpha^2 c)|` of a three-phase set, divided by
/// `base` (the nominal phase peak, so a balanced nominal set gives 1.0 pu at every instant).
pub fn space_vector_magnitude(a: &[f64], b: &[f64], c: &[f64], base: f64) -> Vec<f64> {
    let s3 = 3f64.sqrt();
    a.iter()
        .zip(b)
        .zip(c)
        .map(|((&a, &b), &c)| {
            let alpha = (2.0 / 3.0) * (a - 0.5 * b - 0.5 * c);
            let beta = (2.0 / 3.0) * (s3 / 2.0) * (b - c);
            alpha.hypot(beta) / base
        })
        .collect()
}

/// IEEE 1159 categories of a short- or long-duration RMS variation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// 0.1 pu <= minimum < 0.9 pu.
    Sag,
    /// Maximum > 1.1 pu.
    Swell,
    /// Minimum < 0.1 pu.
    Interruption,
}

/// IEEE 1159 duration classes (cycles of f0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DurationClass {
    /// Shorter than half a cycle (not an RMS variation in IEEE 1159's sense).
    Transient,
    /// 0.5 to 30 cycles (sags and swells; an interruption this short is momentary).
    Instantaneous,
    /// 30 cycles to 3 s (interruptions: 0.5 cycles to 3 s).
    Momentary,
    /// 3 s to 1 min.
    Temporary,
    /// Longer than 1 min (undervoltage, overvoltage or sustained interruption).
    Sustained,
}

/// One detected event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Sag, swell or interruption.
    pub kind: EventKind,
    /// Duration class.
    pub class: DurationClass,
    /// Start (threshold crossing, interpolated), s.
    pub start: f64,
    /// End (return into the band, interpolated; the last sample time if still ongoing), s.
    pub end: f64,
    /// `end - start`, s.
    pub duration: f64,
    /// Minimum (sag, interruption) or maximum (swell) magnitude, pu.
    pub extreme_pu: f64,
    /// True when the data end before the magnitude returned into the band.
    pub ongoing: bool,
}

/// Classify a duration `d` (s) for a kind at fundamental `f0` (Hz), per IEEE 1159.
pub fn classify(kind: EventKind, d: f64, f0: f64) -> DurationClass {
    let cycles = d * f0;
    if cycles < 0.5 {
        DurationClass::Transient
    } else if cycles <= 30.0 && kind != EventKind::Interruption {
        DurationClass::Instantaneous
    } else if d <= 3.0 {
        DurationClass::Momentary
    } else if d <= 60.0 {
        DurationClass::Temporary
    } else {
        DurationClass::Sustained
    }
}

/// Detect sags (< 0.9 pu), interruptions (minimum < 0.1 pu) and swells (> 1.1 pu) in a
/// magnitude series `pu(time)` (typically a sliding one-cycle RMS divided by nominal, or a
/// space-vector magnitude), and classify them by duration at fundamental `f0`.
pub fn detect_events(time: &[f64], pu: &[f64], f0: f64) -> Vec<Event> {
    let n = time.len().min(pu.len());
    let state = |v: f64| -> i8 {
        if v < 0.9 {
            -1
        } else if v > 1.1 {
            1
        } else {
            0
        }
    };
    // Interpolated crossing of `level` between samples k-1 and k.
    let cross = |k: usize, level: f64| -> f64 {
        if k == 0 {
            return time[0];
        }
        let (a, b) = (pu[k - 1], pu[k]);
        if (b - a).abs() < f64::MIN_POSITIVE {
            return time[k];
        }
        let s = ((level - a) / (b - a)).clamp(0.0, 1.0);
        time[k - 1] + s * (time[k] - time[k - 1])
    };
    let mut events = Vec::new();
    let mut k = 0;
    while k < n {
        let s = state(pu[k]);
        if s == 0 || !pu[k].is_finite() {
            k += 1;
            continue;
        }
        let level = if s < 0 { 0.9 } else { 1.1 };
        let start = cross(k, level);
        let mut extreme = pu[k];
        let mut j = k;
        while j < n && state(pu[j]) == s {
            extreme = if s < 0 {
                extreme.min(pu[j])
            } else {
                extreme.max(pu[j])
            };
            j += 1;
        }
        let ongoing = j == n;
        let end = if ongoing {
            time[n - 1]
        } else {
            cross(j, level)
        };
        let kind = match s {
            1 => EventKind::Swell,
            _ if extreme < 0.1 => EventKind::Interruption,
            _ => EventKind::Sag,
        };
        let duration = end - start;
        events.push(Event {
            kind,
            class: classify(kind, duration, f0),
            start,
            end,
            duration,
            extreme_pu: extreme,
            ongoing,
        });
        k = j;
    }
    events
}

/// The waveforms and times a DVR assessment needs.
#[derive(Debug, Clone, Copy)]
pub struct DvrInput<'a> {
    /// Sample times, s.
    pub time: &'a [f64],
    /// PCC (supply-side) phase voltages a, b, c, V.
    pub pcc: [&'a [f64]; 3],
    /// Load phase voltages a, b, c, V.
    pub load: [&'a [f64]; 3],
    /// Fundamental frequency, Hz.
    pub f0: f64,
    /// Nominal phase-voltage peak, V (the 1 pu base).
    pub base_peak: f64,
    /// Fault inception, s.
    pub fault_start: f64,
    /// Fault clearing, s.
    pub fault_end: f64,
}

/// DVR figures of merit.
#[derive(Debug, Clone, PartialEq)]
pub struct DvrMetrics {
    /// Fundamental of each PCC phase over the event window, pu (the retained voltage).
    pub retained_pcc_pu: [f64; 3],
    /// Fundamental of each load phase over the event window, pu.
    pub load_fundamental_pu: [f64; 3],
    /// THD (powergui mode) of each load phase over the event window, %.
    pub load_thd_percent: [f64; 3],
    /// Whole cycles in the event window (starting at `fault_start`).
    pub window_cycles: usize,
    /// From fault inception to the instant the load space-vector magnitude re-enters
    /// 0.9..=1.1 pu and stays there until the event ends, s (0 if it never left the band;
    /// `None` if it is outside the band when the event ends).
    pub response_time: Option<f64>,
    /// From fault clearing to the instant the load space-vector magnitude re-enters the band and
    /// stays there until the end of the data, s (`None` if outside at the end of the data).
    pub recovery_time: Option<f64>,
}

/// Time from `t_from` until `sv` (pu) re-enters [0.9, 1.1] for good within samples `i0..i1`
/// (exclusive end); `Some(0)` if it is never outside, `None` if outside at the last sample.
fn settle_time(time: &[f64], sv: &[f64], i0: usize, i1: usize, t_from: f64) -> Option<f64> {
    let outside = |v: f64| !(0.9..=1.1).contains(&v);
    let last_out = (i0..i1).rev().find(|&k| outside(sv[k]));
    match last_out {
        None => Some(0.0),
        Some(k) if k + 1 >= i1 => None,
        Some(k) => Some((time[k + 1] - t_from).max(0.0)),
    }
}

/// Compute the DVR metrics of one event.
pub fn dvr_metrics(inp: &DvrInput) -> Result<DvrMetrics> {
    let t = inp.time;
    for s in inp.pcc.iter().chain(inp.load.iter()) {
        if s.len() != t.len() {
            return Err(Error::InvalidParameter {
                name: "voltages",
                message: format!("{} samples for {} times", s.len(), t.len()),
            });
        }
    }
    if inp.base_peak.is_nan() || inp.base_peak <= 0.0 {
        return Err(Error::InvalidParameter {
            name: "base_peak",
            message: format!("{} V must be positive", inp.base_peak),
        });
    }
    if inp.fault_end.is_nan() || inp.fault_end <= inp.fault_start {
        return Err(Error::InvalidParameter {
            name: "fault_end",
            message: format!(
                "{} s is not after fault_start {} s",
                inp.fault_end, inp.fault_start
            ),
        });
    }
    let cycles = ((inp.fault_end - inp.fault_start) * inp.f0 + 1e-9).floor() as usize;
    if cycles == 0 {
        return Err(Error::InvalidParameter {
            name: "fault_end",
            message: "the event is shorter than one cycle".into(),
        });
    }
    let cfg = ThdConfig {
        f0: inp.f0,
        start: inp.fault_start,
        cycles,
        mode: ThdMode::Powergui,
        max_freq: None,
        max_order: 50,
    };
    let mut retained = [0.0; 3];
    let mut load_f = [0.0; 3];
    let mut load_thd = [0.0; 3];
    for p in 0..3 {
        retained[p] = analyse(t, inp.pcc[p], &cfg)?.fundamental / inp.base_peak;
        let r = analyse(t, inp.load[p], &cfg)?;
        load_f[p] = r.fundamental / inp.base_peak;
        load_thd[p] = r.thd_percent;
    }
    let sv = space_vector_magnitude(inp.load[0], inp.load[1], inp.load[2], inp.base_peak);
    let i0 = t.partition_point(|&x| x < inp.fault_start);
    let i1 = t.partition_point(|&x| x <= inp.fault_end);
    let response = settle_time(t, &sv, i0, i1, inp.fault_start);
    let recovery = settle_time(t, &sv, i1, t.len(), inp.fault_end);
    Ok(DvrMetrics {
        retained_pcc_pu: retained,
        load_fundamental_pu: load_f,
        load_thd_percent: load_thd,
        window_cycles: cycles,
        response_time: response,
        recovery_time: recovery,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn rms_of_constant_and_sine() {
        let time: Vec<f64> = (0..2001).map(|k| k as f64 * 1e-4).collect();
        let c = vec![2.5; time.len()];
        let r = sliding_rms(&time, &c, 0.02).unwrap();
        assert!(r.rms.iter().all(|v| (v - 2.5).abs() < 1e-12));
        assert!((r.time[0] - 0.02).abs() < 1e-12);
        // Non-uniform steps, sine of peak 1: RMS 1/sqrt(2) to the piecewise-linear error.
        let mut tt = vec![0.0];
        while *tt.last().unwrap() < 0.1 {
            let k = tt.len() as f64;
            tt.push(tt.last().unwrap() + 2e-5 * (1.0 + 0.5 * (k * 0.37).sin()));
        }
        let v: Vec<f64> = tt.iter().map(|t| (2.0 * PI * 50.0 * t).sin()).collect();
        let r = sliding_rms(&tt, &v, 0.02).unwrap();
        let worst = r
            .rms
            .iter()
            .map(|x| (x - 0.5f64.sqrt()).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-5, "worst RMS error {worst}");
    }

    #[test]
    fn space_vector_of_balanced_set_is_constant() {
        let t: Vec<f64> = (0..500).map(|k| k as f64 * 4e-5).collect();
        let ph = |s: f64| {
            t.iter()
                .map(|t| 8980.0 * (2.0 * PI * 50.0 * t - s).cos())
                .collect::<Vec<_>>()
        };
        let sv =
            space_vector_magnitude(&ph(0.0), &ph(2.0 * PI / 3.0), &ph(-2.0 * PI / 3.0), 8980.0);
        assert!(sv.iter().all(|v| (v - 1.0).abs() < 1e-12));
    }

    #[test]
    fn events_are_detected_and_classified() {
        // A 0.5 pu sag from 0.1 s to 0.3 s (10 cycles), then an interruption of 0.05 pu for 1 s,
        // then a 1.2 pu swell of 5 s.
        let time: Vec<f64> = (0..80_000).map(|k| k as f64 * 1e-4).collect();
        let pu: Vec<f64> = time
            .iter()
            .map(|&t| {
                if (0.1..0.3).contains(&t) {
                    0.5
                } else if (1.0..2.0).contains(&t) {
                    0.05
                } else if (2.5..7.5).contains(&t) {
                    1.2
                } else {
                    1.0
                }
            })
            .collect();
        let ev = detect_events(&time, &pu, 50.0);
        assert_eq!(ev.len(), 3, "{ev:?}");
        assert_eq!(
            (ev[0].kind, ev[0].class),
            (EventKind::Sag, DurationClass::Instantaneous)
        );
        assert!((ev[0].duration - 0.2).abs() < 2e-4);
        assert_eq!(
            (ev[1].kind, ev[1].class),
            (EventKind::Interruption, DurationClass::Momentary)
        );
        assert_eq!(
            (ev[2].kind, ev[2].class),
            (EventKind::Swell, DurationClass::Temporary)
        );
        assert!((ev[2].extreme_pu - 1.2).abs() < 1e-12);
        assert_eq!(
            classify(EventKind::Sag, 0.005, 50.0),
            DurationClass::Transient
        );
        assert_eq!(
            classify(EventKind::Sag, 120.0, 50.0),
            DurationClass::Sustained
        );
        assert_eq!(
            classify(EventKind::Interruption, 0.1, 50.0),
            DurationClass::Momentary
        );
    }

    /// Synthetic DVR event: PCC sags to 0.6 pu at 0.1 s until 0.3 s; the load voltage dips to
    /// 0.6 pu and is restored linearly (in amplitude) over 4 ms; after clearing it swells to
    /// 1.3 pu and returns over 2 ms.
    #[test]
    fn dvr_response_and_recovery_times() {
        let dt = 1e-5;
        let time: Vec<f64> = (0..50_000).map(|k| k as f64 * dt).collect();
        let amp_pcc = |t: f64| if (0.1..0.3).contains(&t) { 0.6 } else { 1.0 };
        let amp_load = |t: f64| {
            if (0.1..0.104).contains(&t) {
                0.6 + 0.4 * (t - 0.1) / 0.004
            } else if (0.3..0.302).contains(&t) {
                1.3 - 0.3 * (t - 0.3) / 0.002
            } else {
                1.0
            }
        };
        let w = 2.0 * PI * 50.0;
        let ph = |amp: &dyn Fn(f64) -> f64, s: f64| {
            time.iter()
                .map(|&t| 100.0 * amp(t) * (w * t - s).cos())
                .collect::<Vec<_>>()
        };
        let pcc = [
            ph(&amp_pcc, 0.0),
            ph(&amp_pcc, 2.0 * PI / 3.0),
            ph(&amp_pcc, -2.0 * PI / 3.0),
        ];
        let load = [
            ph(&amp_load, 0.0),
            ph(&amp_load, 2.0 * PI / 3.0),
            ph(&amp_load, -2.0 * PI / 3.0),
        ];
        let m = dvr_metrics(&DvrInput {
            time: &time,
            pcc: [&pcc[0], &pcc[1], &pcc[2]],
            load: [&load[0], &load[1], &load[2]],
            f0: 50.0,
            base_peak: 100.0,
            fault_start: 0.1,
            fault_end: 0.3,
        })
        .unwrap();
        assert_eq!(m.window_cycles, 10);
        for p in 0..3 {
            assert!(
                (m.retained_pcc_pu[p] - 0.6).abs() < 1e-9,
                "{:?}",
                m.retained_pcc_pu
            );
        }
        // Amplitude 0.6 + 100 t: enters 0.9 pu at 3 ms after inception.
        let resp = m.response_time.unwrap();
        assert!((resp - 0.003).abs() < 2e-5, "response {resp}");
        // 1.3 - 150 t: back to 1.1 pu after 4/3 ms.
        let rec = m.recovery_time.unwrap();
        assert!((rec - 0.002 * 2.0 / 3.0).abs() < 2e-5, "recovery {rec}");
    }
}
