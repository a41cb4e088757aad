//! The MPC's settings ([`MpcConfig`], soft output bounds, observer weights) and their validation.
//! Checks settings only: builds no matrices and solves nothing.

use crate::ControlError;

/// Soft output bounds: violations cost `weight * e^2` with one slack `e` shared by all outputs and samples.
#[derive(Debug, Clone, PartialEq)]
pub struct SoftOutputBounds {
    /// Lower bound per output (`-inf` for none).
    pub y_min: Vec<f64>,
    /// Upper bound per output (`+inf` for none).
    pub y_max: Vec<f64>,
    /// Penalty on the squared slack (positive).
    pub weight: f64,
}

/// Noise intensities of the steady-state Kalman filter on the disturbance-augmented model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverWeights {
    /// Process-noise variance on each model state.
    pub process: f64,
    /// Variance of the random walk driving each output disturbance.
    pub disturbance: f64,
    /// Measurement-noise variance on each output.
    pub measurement: f64,
}

impl Default for ObserverWeights {
    fn default() -> Self {
        ObserverWeights {
            process: 1e-3,
            disturbance: 1.0,
            measurement: 1.0,
        }
    }
}

/// MPC settings. Vectors sized per input (`nu`) or per output (`ny`); bounds may be infinite.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcConfig {
    /// Prediction horizon P (samples).
    pub prediction_horizon: usize,
    /// Control horizon M (samples, 1 <= M <= P).
    pub control_horizon: usize,
    /// Output weight per output (Q diagonal, >= 0, not all zero).
    pub output_weight: Vec<f64>,
    /// Move-suppression weight per input (W diagonal, >= 0; 0 allowed when Theta has full column rank).
    pub move_weight: Vec<f64>,
    /// Input lower bounds per input.
    pub u_min: Vec<f64>,
    /// Input upper bounds per input.
    pub u_max: Vec<f64>,
    /// Input-rate lower bound per input, per sample (<= 0).
    pub du_min: Vec<f64>,
    /// Input-rate upper bound per input, per sample (>= 0).
    pub du_max: Vec<f64>,
    /// Optional soft output bounds.
    pub soft_output: Option<SoftOutputBounds>,
    /// Kalman-filter noise intensities.
    pub observer: ObserverWeights,
}

/// Longest prediction horizon P, samples: the condensed prediction matrix grows as P^2 (P = 1000 with one
/// output and M = P: 8 MB, and the QP's work with it).
pub const MAX_HORIZON: usize = 1000;

impl MpcConfig {
    /// A single-input single-output configuration with no constraints.
    pub fn siso(prediction_horizon: usize, control_horizon: usize, move_weight: f64) -> Self {
        MpcConfig {
            prediction_horizon,
            control_horizon,
            output_weight: vec![1.0],
            move_weight: vec![move_weight],
            u_min: vec![f64::NEG_INFINITY],
            u_max: vec![f64::INFINITY],
            du_min: vec![f64::NEG_INFINITY],
            du_max: vec![f64::INFINITY],
            soft_output: None,
            observer: ObserverWeights::default(),
        }
    }
}

/// A settings error naming the key.
pub(super) fn config(key: &'static str, message: impl Into<String>) -> ControlError {
    ControlError::MpcConfig {
        key,
        message: message.into(),
    }
}

impl MpcConfig {
    /// Check the settings against a model with `nu` inputs and `ny` outputs: horizons, vector lengths,
    /// weights, bounds, soft bounds and observer weights.
    pub(super) fn check(&self, nu: usize, ny: usize) -> Result<(), ControlError> {
        let cfg = self;
        let (p, m) = (cfg.prediction_horizon, cfg.control_horizon);
        if p == 0 {
            return Err(config("prediction_horizon", "must be at least 1"));
        }
        if p > MAX_HORIZON {
            return Err(config(
                "prediction_horizon",
                format!("must be at most {MAX_HORIZON} samples, got {p}"),
            ));
        }
        if m == 0 || m > p {
            return Err(config(
                "control_horizon",
                format!("must be between 1 and P = {p}, got {m}"),
            ));
        }
        let check_len = |key: &'static str, v: &[f64], n: usize| {
            if v.len() == n {
                Ok(())
            } else {
                Err(config(key, format!("needs {n} values, got {}", v.len())))
            }
        };
        check_len("output_weight", &cfg.output_weight, ny)?;
        check_len("move_weight", &cfg.move_weight, nu)?;
        check_len("u_min", &cfg.u_min, nu)?;
        check_len("u_max", &cfg.u_max, nu)?;
        check_len("du_min", &cfg.du_min, nu)?;
        check_len("du_max", &cfg.du_max, nu)?;
        if cfg
            .output_weight
            .iter()
            .any(|w| !(w.is_finite() && *w >= 0.0))
            || cfg.output_weight.iter().all(|w| *w == 0.0)
        {
            return Err(config(
                "output_weight",
                "must be finite, >= 0 and not all zero",
            ));
        }
        if cfg
            .move_weight
            .iter()
            .any(|w| !(w.is_finite() && *w >= 0.0))
        {
            return Err(config("move_weight", "must be finite and >= 0"));
        }
        for j in 0..nu {
            if cfg.u_min[j].is_nan() || cfg.u_max[j].is_nan() || cfg.u_min[j] >= cfg.u_max[j] {
                return Err(config(
                    "u_min",
                    format!(
                        "input {j}: need u_min < u_max, got {} and {}",
                        cfg.u_min[j], cfg.u_max[j]
                    ),
                ));
            }
            if cfg.du_min[j].is_nan()
                || cfg.du_max[j].is_nan()
                || cfg.du_min[j] > 0.0
                || cfg.du_max[j] < 0.0
                || cfg.du_min[j] == cfg.du_max[j]
            {
                return Err(config(
                    "du_min",
                    format!(
                        "input {j}: need du_min <= 0 <= du_max, du_min < du_max, got {} and {}",
                        cfg.du_min[j], cfg.du_max[j]
                    ),
                ));
            }
        }
        if let Some(s) = &cfg.soft_output {
            check_len("soft_output.y_min", &s.y_min, ny)?;
            check_len("soft_output.y_max", &s.y_max, ny)?;
            if !(s.weight.is_finite() && s.weight > 0.0) {
                return Err(config("soft_output.weight", "must be positive"));
            }
            if (0..ny)
                .any(|o| s.y_min[o].is_nan() || s.y_max[o].is_nan() || s.y_min[o] >= s.y_max[o])
            {
                return Err(config(
                    "soft_output.y_min",
                    "need y_min < y_max for every output",
                ));
            }
        }
        let w = cfg.observer;
        let observer_ok = w.process >= 0.0
            && w.disturbance > 0.0
            && w.measurement > 0.0
            && [w.process, w.disturbance, w.measurement]
                .iter()
                .all(|v| v.is_finite());
        if !observer_ok {
            return Err(config(
                "observer",
                "need process >= 0, disturbance > 0, measurement > 0",
            ));
        }
        Ok(())
    }
}
