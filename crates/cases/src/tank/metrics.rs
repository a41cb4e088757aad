//! Table 4.1's figures: the source's table as printed and the same figures (steady state, offset, rise
//! and settling times, IAE, ISE, ITAE, valve extremes) computed from a run. Pure functions of the
//! traces: runs nothing.

use crate::Error;
use emt_control::analysis;
use serde::Serialize;

/// The source's Table 4.1 row for one controller.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SourceRow {
    /// Controller key.
    pub controller: &'static str,
    /// Set point, cm.
    pub setpoint: f64,
    /// Steady-state level, cm.
    pub steady_state: f64,
    /// Offset, cm.
    pub offset: f64,
    /// Rise time, s.
    pub rise_time_s: f64,
    /// Settling time, s.
    pub settling_time_s: f64,
    /// IAE (source's unstated scaling).
    pub iae: f64,
    /// ISE (source's unstated scaling).
    pub ise: f64,
    /// ITAE (source's unstated scaling).
    pub itae: f64,
}

/// Table 4.1 of the source, as printed.
pub const SOURCE_TABLE: [SourceRow; 3] = [
    SourceRow {
        controller: "pid",
        setpoint: 20.0,
        steady_state: 18.7,
        offset: 1.3,
        rise_time_s: 500.0,
        settling_time_s: 805.0,
        iae: 4.562,
        ise: 42.26015,
        itae: 0.001922,
    },
    SourceRow {
        controller: "imc_pid",
        setpoint: 20.0,
        steady_state: 19.2,
        offset: 0.8,
        rise_time_s: 400.0,
        settling_time_s: 550.0,
        iae: 3.729,
        ise: 32.87,
        itae: 0.0014,
    },
    SourceRow {
        controller: "mpc",
        setpoint: 20.0,
        steady_state: 19.9,
        offset: 0.1,
        rise_time_s: 200.0,
        settling_time_s: 220.0,
        iae: 1.261,
        ise: 11.213,
        itae: 0.0002,
    },
];

/// Time-domain figures of one closed-loop run (the columns of Table 4.1 plus the valve extremes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// Final level: mean over the last 5 % of the run, cm.
    pub steady_state: f64,
    /// Set point minus steady state, cm.
    pub offset: f64,
    /// 10-90 % rise time of the level change (initial to steady state), s (None if never reached).
    pub rise_time_s: Option<f64>,
    /// 2 % settling time: last exit from the band +-2 % of the level change around the steady
    /// state, s (None if still outside at the end).
    pub settling_time_s: Option<f64>,
    /// Integral of |e| dt, cm s (e = set point - level).
    pub iae: f64,
    /// Integral of e^2 dt, cm^2 s.
    pub ise: f64,
    /// Integral of t |e| dt, cm s^2.
    pub itae: f64,
    /// Smallest valve position, %.
    pub u_min: f64,
    /// Largest valve position, %.
    pub u_max: f64,
    /// Peak level, cm.
    pub peak_cm: f64,
}

/// Table 4.1's figures from a level response `y` (cm) to a set-point step to `r` from `y0`, and the
/// valve extremes. Rise and settling times by `emt_control::analysis::metrics` on the deviation
/// `y - y0` with the steady state as final value (10-90 % rise, 2 % band, interpolated); IAE, ISE, ITAE
/// by `emt_control::analysis::error_indices` (trapezoidal rule) on `e = r - y`.
///
/// An error if `t` is empty or `y` and `valve` do not have one value per time.
pub fn metrics(t: &[f64], y: &[f64], valve: &[f64], r: f64, y0: f64) -> Result<Metrics, Error> {
    if t.is_empty() || y.len() != t.len() || valve.len() != t.len() {
        return Err(Error::TankMetrics {
            message: format!(
                "need one level and one valve value per time and at least one time, got {} times, {} levels, {} valve values",
                t.len(),
                y.len(),
                valve.len()
            ),
        });
    }
    let n = t.len();
    let t_end = t[n - 1];
    let tail: Vec<f64> = t
        .iter()
        .zip(y)
        .filter(|(ti, _)| **ti >= 0.95 * t_end)
        .map(|(_, yi)| *yi)
        .collect();
    let steady = tail.iter().sum::<f64>() / tail.len() as f64;
    let dev: Vec<f64> = y.iter().map(|v| v - y0).collect();
    let step = analysis::metrics(t, &dev, steady - y0);
    let e: Vec<f64> = y.iter().map(|v| r - v).collect();
    let idx = analysis::error_indices(t, &e);
    let u_min = valve.iter().copied().fold(f64::INFINITY, f64::min);
    let u_max = valve.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let peak = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Ok(Metrics {
        steady_state: steady,
        offset: r - steady,
        rise_time_s: step.rise_time,
        settling_time_s: step.settling_time,
        iae: idx.iae,
        ise: idx.ise,
        itae: idx.itae,
        u_min,
        u_max,
        peak_cm: peak,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_a_first_order_response_are_analytic() {
        // y = 16 + 4 (1 - e^{-t/100}): rise 100 ln 9 s, 2 % settling 100 ln 50 s, IAE 400 cm s, ISE 800,
        // ITAE 4e4 (integrals to infinity; the run is long enough that the tails are below 1e-6)
        let t: Vec<f64> = (0..=300_000).map(|i| i as f64 * 0.01).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|t| 16.0 + 4.0 * (1.0 - (-t / 100.0).exp()))
            .collect();
        let v = vec![30.0; t.len()];
        let m = metrics(&t, &y, &v, 20.0, 16.0).unwrap();
        assert!((m.rise_time_s.unwrap() - 100.0 * 9f64.ln()).abs() < 0.01);
        assert!((m.settling_time_s.unwrap() - 100.0 * 50f64.ln()).abs() < 0.02);
        assert!((m.iae - 400.0).abs() < 1e-3, "{}", m.iae);
        assert!((m.ise - 800.0).abs() < 1e-3, "{}", m.ise);
        assert!((m.itae - 40_000.0).abs() < 0.1, "{}", m.itae);
    }

    #[test]
    fn empty_or_mismatched_traces_are_an_error_not_a_panic() {
        let e = metrics(&[], &[], &[], 20.0, 16.0).unwrap_err();
        assert!(matches!(e, Error::TankMetrics { .. }), "{e}");
        assert!(e.to_string().contains("0 times"), "{e}");
        let e = metrics(&[0.0, 1.0], &[16.0], &[30.0, 30.0], 20.0, 16.0).unwrap_err();
        assert!(e.to_string().contains("1 levels"), "{e}");
        // one sample is enough (no panic, finite figures)
        let m = metrics(&[0.0], &[16.0], &[30.0], 20.0, 16.0).unwrap();
        assert_eq!(m.steady_state, 16.0);
    }
}
