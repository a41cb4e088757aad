//! The DVR figures of merit from recorded waveforms: retained PCC voltage, load-voltage fundamental and
//! THD over the event, response and recovery times of the load space vector, and the space-vector
//! magnitude in pu of sampled phase voltages. Pure functions of the samples: runs nothing, no I/O.

// Phase loops index several parallel three-element arrays; ranges read better than zipped iterators.
#![allow(clippy::needless_range_loop)]

use super::network::PHASES;
use crate::Error;
use emt_analysis::{analyse, ThdConfig, ThdMode};
use emt_control::signal::space_vector_magnitude;

/// The space-vector magnitude of each sample of the three-phase set `a`, `b`, `c`, divided by `base`
/// (the nominal phase peak, so a balanced nominal set gives 1.0 pu at every instant): the controller's
/// per-sample [`space_vector_magnitude`] (the same arithmetic as the runner's response time).
pub fn space_vector_pu(a: &[f64], b: &[f64], c: &[f64], base: f64) -> Vec<f64> {
    a.iter()
        .zip(b)
        .zip(c)
        .map(|((&a, &b), &c)| space_vector_magnitude(a, b, c) / base)
        .collect()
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
pub fn dvr_metrics(inp: &DvrInput) -> Result<DvrMetrics, Error> {
    let t = inp.time;
    for s in inp.pcc.iter().chain(inp.load.iter()) {
        if s.len() != t.len() {
            return Err(Error::DvrMetricsInput {
                key: "voltages",
                message: format!("{} samples for {} times", s.len(), t.len()),
            });
        }
    }
    if inp.base_peak.is_nan() || inp.base_peak <= 0.0 {
        return Err(Error::DvrMetricsInput {
            key: "base_peak",
            message: format!("{} V must be positive", inp.base_peak),
        });
    }
    if inp.fault_end.is_nan() || inp.fault_end <= inp.fault_start {
        return Err(Error::DvrMetricsInput {
            key: "fault_end",
            message: format!(
                "{} s is not after fault_start {} s",
                inp.fault_end, inp.fault_start
            ),
        });
    }
    let cycles = ((inp.fault_end - inp.fault_start) * inp.f0 + 1e-9).floor() as usize;
    if cycles == 0 {
        return Err(Error::DvrMetricsInput {
            key: "fault_end",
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
    let thd = |what: &str, p: usize, x: &[f64]| {
        analyse(t, x, &cfg).map_err(|source| Error::DvrMetricsThd {
            signal: format!("v({what}_{})", PHASES[p]),
            source,
        })
    };
    for p in 0..3 {
        retained[p] = thd("pcc", p, inp.pcc[p])?.fundamental / inp.base_peak;
        let r = thd("load", p, inp.load[p])?;
        load_f[p] = r.fundamental / inp.base_peak;
        load_thd[p] = r.thd_percent;
    }
    let sv = space_vector_pu(inp.load[0], inp.load[1], inp.load[2], inp.base_peak);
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
    fn space_vector_of_balanced_set_is_constant() {
        let t: Vec<f64> = (0..500).map(|k| k as f64 * 4e-5).collect();
        let ph = |s: f64| {
            t.iter()
                .map(|t| 8980.0 * (2.0 * PI * 50.0 * t - s).cos())
                .collect::<Vec<_>>()
        };
        let sv = space_vector_pu(&ph(0.0), &ph(2.0 * PI / 3.0), &ph(-2.0 * PI / 3.0), 8980.0);
        assert!(sv.iter().all(|v| (v - 1.0).abs() < 1e-12));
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
