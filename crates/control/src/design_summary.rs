//! The figures of a [`DesignReport`] as one serialisable record: what `emt design --json` prints and
//! what the Python package's `emt.design_imc(...)` & co. return (one code path for both). Undefined
//! or non-finite figures are `None` (JSON `null`); the IMC-only figures are present only for IMC.

use crate::design::DesignReport;
use crate::imc::ImcDesign;
use serde::Serialize;

/// The PID equivalent's parameters (present when the controller is exactly a filtered ideal PID).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PidSummary {
    /// Controller gain.
    pub kc: f64,
    /// Integral time, s.
    pub tau_i_s: f64,
    /// Derivative time, s.
    pub tau_d_s: f64,
    /// Filter time constant, s.
    pub tau_f_s: f64,
}

/// The IMC design's own figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImcSummary {
    /// Filter time constant lambda, s.
    pub lambda_s: f64,
    /// Filter order.
    pub order: usize,
    /// Plant dead time, s.
    pub delay_s: f64,
    /// `q(s)` numerator, descending powers of s.
    pub q_num: Vec<f64>,
    /// `q(s)` denominator, descending powers of s.
    pub q_den: Vec<f64>,
}

/// A design's nominal-loop figures (units in the names).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignSummary {
    /// Closed-loop step rise time (10-90 %), s.
    pub rise_time_s: Option<f64>,
    /// Settling time (2 %), s.
    pub settling_time_s: Option<f64>,
    /// Overshoot, %.
    pub overshoot_percent: Option<f64>,
    /// Peak time, s (none without overshoot).
    pub peak_time_s: Option<f64>,
    /// Gain margin, dB (none without a phase crossover).
    pub gain_margin_db: Option<f64>,
    /// Phase margin, degrees (none without a gain crossover).
    pub phase_margin_deg: Option<f64>,
    /// Gain crossover, rad/s.
    pub gain_crossover_rad_s: Option<f64>,
    /// Phase crossover, rad/s.
    pub phase_crossover_rad_s: Option<f64>,
    /// Peak sensitivity Ms, dB.
    pub ms_db: Option<f64>,
    /// Peak complementary sensitivity Mt, dB.
    pub mt_db: Option<f64>,
    /// Frequency of Ms, rad/s.
    pub ms_rad_s: Option<f64>,
    /// Frequency of Mt, rad/s.
    pub mt_rad_s: Option<f64>,
    /// Feedback controller numerator (none for IMC with dead time).
    pub controller_num: Option<Vec<f64>>,
    /// Feedback controller denominator.
    pub controller_den: Option<Vec<f64>>,
    /// The PID equivalent, if exact.
    #[serde(flatten)]
    pub pid: Option<PidSummary>,
    /// Whether the nominal closed loop is stable (its step metrics are defined).
    pub closed_loop_stable: bool,
    /// Why the step metrics are undefined.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_error: Option<String>,
    /// The IMC design's figures (IMC only).
    #[serde(flatten)]
    pub imc: Option<ImcSummary>,
}

fn finite(x: Option<f64>) -> Option<f64> {
    x.filter(|v| v.is_finite())
}

impl DesignSummary {
    /// The summary of a report; `imc`: the IMC design it came from, if any.
    pub fn of(r: &DesignReport, imc: Option<&ImcDesign>) -> DesignSummary {
        let step = r.step.as_ref().ok();
        let m = &r.margins;
        DesignSummary {
            rise_time_s: finite(step.and_then(|s| s.rise_time)),
            settling_time_s: finite(step.and_then(|s| s.settling_time)),
            overshoot_percent: finite(step.map(|s| s.overshoot_percent)),
            peak_time_s: finite(step.and_then(|s| s.peak_time)),
            gain_margin_db: finite(m.gain_margin_db()),
            phase_margin_deg: finite(m.phase_margin_deg),
            gain_crossover_rad_s: finite(m.gain_crossover),
            phase_crossover_rad_s: finite(m.phase_crossover),
            ms_db: finite(Some(r.ms.db())),
            mt_db: finite(Some(r.mt.db())),
            ms_rad_s: finite(Some(r.ms.w)),
            mt_rad_s: finite(Some(r.mt.w)),
            controller_num: r.controller.as_ref().map(|c| c.num.coeffs().to_vec()),
            controller_den: r.controller.as_ref().map(|c| c.den.coeffs().to_vec()),
            pid: r.pid.map(|p| PidSummary {
                kc: p.kc,
                tau_i_s: p.ti,
                tau_d_s: p.td,
                tau_f_s: p.tf,
            }),
            closed_loop_stable: r.step.is_ok(),
            step_error: r.step.as_ref().err().cloned(),
            imc: imc.map(|d| ImcSummary {
                lambda_s: d.lambda,
                order: d.order,
                delay_s: d.delay,
                q_num: d.q.num.coeffs().to_vec(),
                q_den: d.q.den.coeffs().to_vec(),
            }),
        }
    }
}
