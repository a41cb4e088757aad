//! Generic power-quality metrics: sliding one-cycle RMS and IEEE 1159 event detection and
//! classification, on any magnitude series. Knows no particular device or study (the DVR figures of
//! merit are in emt-cases, `emt_cases::dvr::metrics`); no I/O.

use crate::error::{Error, Result};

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
}
