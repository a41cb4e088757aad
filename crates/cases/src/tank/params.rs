//! The `study = "tank"` case file's settings: the plant choice, the operating point and run settings,
//! the three plant models' parameters and the three controllers' settings, with the source's values as
//! defaults. Data and parsing only: builds no plant or controller, runs nothing.

use crate::case::CaseFile;
use crate::Error;
use emt_control::mpc::ObserverWeights;
use serde::{Deserialize, Serialize};

/// Which plant the controllers act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// (a) `K e^(-theta s)/(tau s + 1)` with an exact transport delay.
    #[default]
    Fopdt,
    /// (b) the source's continuous state-space model (the Pade twin of (a)).
    StateSpace,
    /// (c) two interacting conical tanks with an inlet transport delay.
    Nonlinear,
}

impl PlantKind {
    /// The case-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            PlantKind::Fopdt => "fopdt",
            PlantKind::StateSpace => "state_space",
            PlantKind::Nonlinear => "nonlinear",
        }
    }
}

/// Operating point and run settings.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Level at the operating point, cm (the source's 16 cm steady state).
    pub level_cm: f64,
    /// Valve stem lift at the operating point, % (the source's 30 %).
    pub valve_percent: f64,
    /// Set point applied at t = 0, cm.
    pub setpoint_cm: f64,
    /// Simulated time, s.
    pub t_end_s: f64,
    /// Plant integration step, s (must divide every controller sample time and the delays).
    pub dt_s: f64,
    /// Valve stem lift per model input unit, % per mA (16 mA span = 100 %: 6.25).
    pub percent_per_unit: f64,
    /// Physical valve travel, % (the actuator saturates here for every controller).
    pub valve_min_percent: f64,
    /// Physical valve travel, %.
    pub valve_max_percent: f64,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            level_cm: 16.0,
            valve_percent: 30.0,
            setpoint_cm: 20.0,
            t_end_s: 1500.0,
            dt_s: 0.1,
            percent_per_unit: 6.25,
            valve_min_percent: 0.0,
            valve_max_percent: 100.0,
        }
    }
}

/// The FOPDT model (a), also the basis of the PID and IMC-PID designs.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Fopdt {
    /// Gain, cm per mA.
    pub k: f64,
    /// Time constant, s.
    pub tau_s: f64,
    /// Dead time, s.
    pub theta_s: f64,
}

impl Default for Fopdt {
    fn default() -> Self {
        Fopdt {
            k: 2.688,
            tau_s: 115.0,
            theta_s: 40.0,
        }
    }
}

/// The continuous state-space model (b): `dx/dt = A x + B u`, `y = C x` (time in s).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SsModel {
    /// A, row-major 2x2 (1/s).
    pub a: [[f64; 2]; 2],
    /// B (column).
    pub b: [f64; 2],
    /// C (row).
    pub c: [f64; 2],
}

impl Default for SsModel {
    fn default() -> Self {
        SsModel {
            a: [[-0.0587, -0.0278], [0.0156, 0.0]],
            b: [0.25, 0.0],
            c: [-0.0935, 0.2992],
        }
    }
}

/// The nonlinear plant (c): two interacting conical tanks (apex down). Tank 1 is fed through the
/// control valve (after an inlet transport delay) and its level is controlled; tank 2 has a constant
/// inflow from the sump; the tanks exchange water through a connecting pipe; both drain by gravity.
/// Flows in cm^3/s: `q_in = kv * valve(t - delay)`, `q12 = beta12 sgn(h1-h2) sqrt|h1-h2|`,
/// `q_out,i = beta_i sqrt(h_i)`; cross-section `pi (R h/H)^2`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Nonlinear {
    /// Tank height H, cm (both tanks).
    pub height_cm: f64,
    /// Top radius R, cm (both tanks).
    pub top_radius_cm: f64,
    /// Valve flow coefficient, cm^3/s per % of stem lift.
    pub kv: f64,
    /// Tank-1 outlet coefficient, cm^2.5/s.
    pub beta1: f64,
    /// Interconnecting-pipe coefficient, cm^2.5/s.
    pub beta12: f64,
    /// Tank-2 outlet coefficient, cm^2.5/s.
    pub beta2: f64,
    /// Constant inflow to tank 2, cm^3/s.
    pub q2: f64,
    /// Inlet transport delay (pipe, valve and sensor lags lumped), s.
    pub delay_s: f64,
}

impl Default for Nonlinear {
    fn default() -> Self {
        Nonlinear {
            height_cm: 70.0,
            top_radius_cm: 17.5,
            kv: 0.2314,
            beta1: 3.132,
            beta12: 1.612,
            beta2: 4.192,
            q2: 27.77,
            delay_s: 40.0,
        }
    }
}

/// PID with the source's Cohen-Coon gains (parallel form, filtered derivative).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidSettings {
    /// Proportional gain, mA/cm.
    pub kp: f64,
    /// Integral gain, mA/(cm s).
    pub ki: f64,
    /// Derivative gain, mA s/cm.
    pub kd: f64,
    /// Derivative filter as a fraction of the derivative time kd/kp (tf = n * td).
    pub filter_fraction: f64,
    /// Sample time, s.
    pub ts_s: f64,
}

impl Default for PidSettings {
    fn default() -> Self {
        PidSettings {
            kp: 1.15909,
            ki: 0.0115,
            kd: 6.8401,
            filter_fraction: 0.1,
            ts_s: 1.0,
        }
    }
}

/// IMC-PID from the FOPDT model by the Rivera-Morari-Skogestad rules (PID form) with filter `lambda`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImcPidSettings {
    /// IMC filter time constant, s (32 s = 0.8 theta gives the source's Kc = 0.9658).
    pub lambda_s: f64,
    /// Derivative filter as a fraction of tau_D.
    pub filter_fraction: f64,
    /// Sample time, s.
    pub ts_s: f64,
}

impl Default for ImcPidSettings {
    fn default() -> Self {
        ImcPidSettings {
            lambda_s: 32.0,
            filter_fraction: 0.1,
            ts_s: 1.0,
        }
    }
}

/// MPC on the state-space model (b), ZOH-discretised at `ts_s`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcSettings {
    /// Sample (control interval), s.
    pub ts_s: f64,
    /// Prediction horizon P, samples.
    pub prediction_horizon: usize,
    /// Control horizon M, samples.
    pub control_horizon: usize,
    /// Move-suppression weight w (the source: 0).
    pub move_weight: f64,
    /// Valve lower bound, %.
    pub valve_min_percent: f64,
    /// Valve upper bound, %.
    pub valve_max_percent: f64,
    /// Largest valve move per sample, % (0 or omitted: unlimited).
    pub valve_rate_percent: f64,
    /// Optional soft upper level bound, cm (0: none).
    pub level_soft_max_cm: f64,
    /// Penalty on the squared soft-bound slack.
    pub soft_weight: f64,
    /// Kalman process-noise variance on the model states.
    pub observer_process: f64,
    /// Kalman variance of the output-disturbance random walk.
    pub observer_disturbance: f64,
    /// Kalman measurement-noise variance.
    pub observer_measurement: f64,
}

impl Default for MpcSettings {
    fn default() -> Self {
        let o = ObserverWeights::default();
        MpcSettings {
            ts_s: 10.0,
            prediction_horizon: 30,
            control_horizon: 7,
            move_weight: 0.0,
            valve_min_percent: 25.0,
            valve_max_percent: 75.0,
            valve_rate_percent: 0.0,
            level_soft_max_cm: 0.0,
            soft_weight: 100.0,
            observer_process: o.process,
            observer_disturbance: o.disturbance,
            observer_measurement: o.measurement,
        }
    }
}

/// A `study = "tank"` case file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankCase {
    /// Always `"tank"`.
    pub study: String,
    /// Optional description.
    #[serde(default)]
    pub title: String,
    /// The plant the controllers act on.
    #[serde(default)]
    pub plant: PlantKind,
    /// Operating point and run settings.
    #[serde(default)]
    pub scenario: Scenario,
    /// Model (a).
    #[serde(default)]
    pub fopdt: Fopdt,
    /// Model (b).
    #[serde(default)]
    pub state_space: SsModel,
    /// Plant (c).
    #[serde(default)]
    pub nonlinear: Nonlinear,
    /// The PID controller.
    #[serde(default)]
    pub pid: PidSettings,
    /// The IMC-PID controller.
    #[serde(default)]
    pub imc_pid: ImcPidSettings,
    /// The MPC.
    #[serde(default)]
    pub mpc: MpcSettings,
}

impl TankCase {
    /// Parse a loaded case file (with its overrides) into a tank case.
    pub fn from_case(case: &CaseFile) -> Result<Self, Error> {
        case.parse::<TankCase>()
    }
}

/// A case with every section at its default (the source's study) on `plant`.
#[cfg(test)]
pub(super) fn default_case(plant: PlantKind) -> TankCase {
    TankCase {
        study: "tank".into(),
        title: String::new(),
        plant,
        scenario: Scenario::default(),
        fopdt: Fopdt::default(),
        state_space: SsModel::default(),
        nonlinear: Nonlinear::default(),
        pid: PidSettings::default(),
        imc_pid: ImcPidSettings::default(),
        mpc: MpcSettings::default(),
    }
}
