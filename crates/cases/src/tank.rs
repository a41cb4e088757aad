//! The conical-tank study of the second source: PID (Cohen-Coon gains), IMC-PID (Rivera rules) and a
//! constrained MPC (P = 30, M = 7, w = 0, valve 25-75 %) on the level of two interacting conical tanks,
//! with the plant taken as (a) the FOPDT `2.688 e^(-40 s)/(115 s + 1)` with an exact delay, (b) the
//! source's state-space (Pade) model, or (c) a nonlinear two-conical-tank model. See `docs/tank.md`.
//!
//! Units and variables: levels in cm, time in s, valve stem lift in %. The models' input is the valve
//! signal in mA of a 4-20 mA loop (1 mA = 6.25 % of stem lift; see `docs/tank.md` for why), in deviation
//! from the operating point (valve 30 %, level 16 cm). Controllers see deviation variables; results are
//! reported in absolute level (cm) and valve position (%).

use crate::case::CaseFile;
use crate::Error;
use emt_control::analysis;
use emt_control::block::Block;
use emt_control::mpc::{Mpc, MpcConfig, ObserverWeights, SoftOutputBounds, StateSpace};
use emt_control::pid::{Pid, PidGains, PidOptions};
use emt_control::tuning::{imc_pid, ImcPidForm};
use emt_control::ControlError;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

fn cfg_err(key: &str, message: impl Into<String>) -> Error {
    Error::TankConfig {
        key: key.to_string(),
        message: message.into(),
    }
}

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

/// One controller's closed-loop run.
#[derive(Debug, Clone)]
pub struct Run {
    /// `pid`, `imc_pid` or `mpc`.
    pub controller: &'static str,
    /// Level, cm, on the integration grid.
    pub level_cm: Vec<f64>,
    /// Valve position applied, %, on the integration grid.
    pub valve_percent: Vec<f64>,
    /// The metrics.
    pub metrics: Metrics,
    /// MPC only: largest active-set iteration count of a QP in the run (0 otherwise).
    pub qp_iterations_max: usize,
    /// MPC only: number of samples at which a valve bound was active.
    pub samples_at_bound: usize,
}

/// The designs actually used (reported beside the results).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Designs {
    /// PID (kp, ki, kd) in mA/cm, mA/(cm s), mA s/cm.
    pub pid: (f64, f64, f64),
    /// IMC-PID Kc (mA/cm), tau_I (s), tau_D (s) and the lambda (s) that produced them.
    pub imc_pid: (f64, f64, f64, f64),
    /// MPC valve bounds in model units (mA deviation).
    pub mpc_u_bounds: (f64, f64),
}

/// The whole study: the three runs on one plant.
#[derive(Debug, Clone)]
pub struct TankResult {
    /// The plant used.
    pub plant: PlantKind,
    /// Time grid, s.
    pub time: Vec<f64>,
    /// Set point, cm.
    pub setpoint_cm: f64,
    /// Initial (steady-state) level of the plant, cm.
    pub initial_level_cm: f64,
    /// PID, IMC-PID, MPC in this order.
    pub runs: Vec<Run>,
    /// The controller designs.
    pub designs: Designs,
}

// ---------------------------------------------------------------------------------------------------
// Plants (deviation input in mA, absolute level output in cm)

trait Plant {
    /// Level, cm.
    fn level(&self) -> f64;
    /// Advance by `dt` with the valve at `valve` % held over the step.
    fn step(&mut self, valve: f64, dt: f64);
}

/// A delay line of whole integration steps (exact for a delay that is a multiple of dt).
struct DelayLine {
    buf: Vec<f64>,
    pos: usize,
}

impl DelayLine {
    fn new(n: usize, init: f64) -> Self {
        DelayLine {
            buf: vec![init; n.max(1)],
            pos: 0,
        }
    }
    /// Push the current input and return the input from n steps ago (n = 0: the current one).
    fn push(&mut self, x: f64, n: usize) -> f64 {
        if n == 0 {
            return x;
        }
        let out = self.buf[self.pos];
        self.buf[self.pos] = x;
        self.pos = (self.pos + 1) % self.buf.len();
        out
    }
}

struct FopdtPlant {
    y: f64,
    a: f64,
    k: f64,
    level0: f64,
    valve0: f64,
    per_unit: f64,
    delay: DelayLine,
    nd: usize,
}

impl Plant for FopdtPlant {
    fn level(&self) -> f64 {
        self.level0 + self.y
    }
    fn step(&mut self, valve: f64, _dt: f64) {
        let u = self
            .delay
            .push((valve - self.valve0) / self.per_unit, self.nd);
        // exact ZOH step of k/(tau s + 1) with a = e^(-dt/tau)
        self.y = self.a * self.y + self.k * (1.0 - self.a) * u;
    }
}

struct SsPlant {
    model: StateSpace,
    x: [f64; 2],
    level0: f64,
    valve0: f64,
    per_unit: f64,
}

impl Plant for SsPlant {
    fn level(&self) -> f64 {
        self.level0 + self.model.c[(0, 0)] * self.x[0] + self.model.c[(0, 1)] * self.x[1]
    }
    fn step(&mut self, valve: f64, _dt: f64) {
        let u = (valve - self.valve0) / self.per_unit;
        let m = &self.model;
        let x0 = m.a[(0, 0)] * self.x[0] + m.a[(0, 1)] * self.x[1] + m.b[(0, 0)] * u;
        let x1 = m.a[(1, 0)] * self.x[0] + m.a[(1, 1)] * self.x[1] + m.b[(1, 0)] * u;
        self.x = [x0, x1];
    }
}

/// Plant (c), integrated by classical RK4 with the (delayed) valve held over each step.
pub struct ConicalTanks {
    p: Nonlinear,
    h: [f64; 2],
    delay: DelayLine,
    nd: usize,
}

impl ConicalTanks {
    fn area(&self, h: f64) -> f64 {
        let r = self.p.top_radius_cm * h / self.p.height_cm;
        std::f64::consts::PI * r * r
    }

    /// Net inflows (cm^3/s) of the two tanks at levels `h` with the valve at `valve` %.
    fn flows(p: &Nonlinear, h: [f64; 2], valve: f64) -> [f64; 2] {
        let dh = h[0] - h[1];
        // sgn(dh) sqrt|dh|, smoothed within 0.01 cm of equal levels (the operating region keeps
        // |h1 - h2| > 4 cm, where the smoothing changes the flow by less than 1e-6 relative)
        let q12 = p.beta12 * dh / (dh * dh + 1e-4).powf(0.25);
        let q1 = p.kv * valve - q12 - p.beta1 * h[0].max(0.0).sqrt();
        let q2 = p.q2 + q12 - p.beta2 * h[1].max(0.0).sqrt();
        [q1, q2]
    }

    fn deriv(&self, h: [f64; 2], valve: f64) -> [f64; 2] {
        let q = Self::flows(&self.p, h, valve);
        [q[0] / self.area(h[0]), q[1] / self.area(h[1])]
    }

    /// The steady levels for a constant valve position (Newton on the two flow balances).
    pub fn steady_state(p: &Nonlinear, valve: f64, guess: [f64; 2]) -> Option<[f64; 2]> {
        let mut h = guess;
        for _ in 0..100 {
            let f = Self::flows(p, h, valve);
            let eps = 1e-6;
            let mut j = [[0.0; 2]; 2];
            for c in 0..2 {
                let mut hp = h;
                hp[c] += eps;
                let fp = Self::flows(p, hp, valve);
                for r in 0..2 {
                    j[r][c] = (fp[r] - f[r]) / eps;
                }
            }
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det == 0.0 || !det.is_finite() {
                return None;
            }
            let d0 = (f[0] * j[1][1] - f[1] * j[0][1]) / det;
            let d1 = (j[0][0] * f[1] - j[1][0] * f[0]) / det;
            h = [(h[0] - d0).max(0.01), (h[1] - d1).max(0.01)];
            if d0.abs().max(d1.abs()) < 1e-12 {
                return Some(h);
            }
        }
        None
    }

    /// Tank levels, cm.
    pub fn levels(&self) -> [f64; 2] {
        self.h
    }
}

impl Plant for ConicalTanks {
    fn level(&self) -> f64 {
        self.h[0]
    }
    fn step(&mut self, valve: f64, dt: f64) {
        let v = self.delay.push(valve, self.nd);
        let h = self.h;
        let k1 = self.deriv(h, v);
        let k2 = self.deriv([h[0] + 0.5 * dt * k1[0], h[1] + 0.5 * dt * k1[1]], v);
        let k3 = self.deriv([h[0] + 0.5 * dt * k2[0], h[1] + 0.5 * dt * k2[1]], v);
        let k4 = self.deriv([h[0] + dt * k3[0], h[1] + dt * k3[1]], v);
        for i in 0..2 {
            self.h[i] = h[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

fn whole_steps(key: &str, t: f64, dt: f64) -> Result<usize, Error> {
    let n = (t / dt).round();
    if !(t.is_finite() && t >= 0.0) || (n * dt - t).abs() > 1e-9 * t.max(1.0) {
        return Err(cfg_err(
            key,
            format!("{t} s must be a whole number of integration steps (scenario.dt_s = {dt} s)"),
        ));
    }
    Ok(n as usize)
}

fn build_plant(case: &TankCase) -> Result<(Box<dyn Plant>, f64), Error> {
    let sc = &case.scenario;
    let dt = sc.dt_s;
    match case.plant {
        PlantKind::Fopdt => {
            let f = &case.fopdt;
            if !(f.tau_s > 0.0 && f.k.is_finite() && f.k != 0.0) {
                return Err(cfg_err("fopdt", "need k != 0 and tau_s > 0"));
            }
            let nd = whole_steps("fopdt.theta_s", f.theta_s, dt)?;
            let p = FopdtPlant {
                y: 0.0,
                a: (-dt / f.tau_s).exp(),
                k: f.k,
                level0: sc.level_cm,
                valve0: sc.valve_percent,
                per_unit: sc.percent_per_unit,
                delay: DelayLine::new(nd, 0.0),
                nd,
            };
            Ok((Box::new(p), sc.level_cm))
        }
        PlantKind::StateSpace => {
            let model = ss_model(&case.state_space, dt)
                .map_err(|e| cfg_err("state_space", e.to_string()))?;
            let p = SsPlant {
                model,
                x: [0.0; 2],
                level0: sc.level_cm,
                valve0: sc.valve_percent,
                per_unit: sc.percent_per_unit,
            };
            Ok((Box::new(p), sc.level_cm))
        }
        PlantKind::Nonlinear => {
            let p = case.nonlinear.clone();
            let positive = [
                p.height_cm,
                p.top_radius_cm,
                p.kv,
                p.beta1,
                p.beta12,
                p.beta2,
            ];
            if positive.iter().any(|v| !(v.is_finite() && *v > 0.0))
                || !(p.q2.is_finite() && p.q2 >= 0.0)
            {
                return Err(cfg_err(
                    "nonlinear",
                    "geometry and flow coefficients must be positive (q2 >= 0)",
                ));
            }
            let nd = whole_steps("nonlinear.delay_s", p.delay_s, dt)?;
            let h =
                ConicalTanks::steady_state(&p, sc.valve_percent, [sc.level_cm, sc.level_cm * 1.75])
                    .ok_or_else(|| {
                        cfg_err(
                            "nonlinear",
                            format!("no steady state at valve {} %", sc.valve_percent),
                        )
                    })?;
            let level0 = h[0];
            let t = ConicalTanks {
                p,
                h,
                delay: DelayLine::new(nd, sc.valve_percent),
                nd,
            };
            Ok((Box::new(t), level0))
        }
    }
}

fn ss_model(m: &SsModel, ts: f64) -> Result<StateSpace, ControlError> {
    let a = DMatrix::from_row_slice(2, 2, &[m.a[0][0], m.a[0][1], m.a[1][0], m.a[1][1]]);
    let b = DMatrix::from_row_slice(2, 1, &m.b);
    let c = DMatrix::from_row_slice(1, 2, &m.c);
    StateSpace::zoh(&a, &b, &c, ts)
}

// ---------------------------------------------------------------------------------------------------
// Controllers (deviation variables: level in cm, valve signal in mA)

enum Controller {
    Pid(Pid),
    Mpc(Box<Mpc>),
}

impl Controller {
    fn update(&mut self, y_dev: f64, r_dev: f64) -> Result<f64, ControlError> {
        match self {
            Controller::Pid(p) => Ok(p.step(r_dev - y_dev)),
            Controller::Mpc(m) => Ok(m.step(&[y_dev], &[r_dev])?[0]),
        }
    }
}

/// The controllers of a run: (name, controller, sample time in s).
type ControllerSet = Vec<(&'static str, Controller, f64)>;

/// The PID, IMC-PID and MPC as built for a case.
fn build_controllers(case: &TankCase) -> Result<(ControllerSet, Designs), Error> {
    let sc = &case.scenario;
    let per = sc.percent_per_unit;
    let phys = (
        (sc.valve_min_percent - sc.valve_percent) / per,
        (sc.valve_max_percent - sc.valve_percent) / per,
    );
    let pid_err = |controller, source| Error::TankControl { controller, source };
    // PID with the source's gains.
    let ps = &case.pid;
    let td = if ps.kp != 0.0 { ps.kd / ps.kp } else { 0.0 };
    let pid = Pid::new(
        PidGains::Parallel {
            kp: ps.kp,
            ki: ps.ki,
            kd: ps.kd,
        },
        PidOptions {
            tf: ps.filter_fraction * td,
            u_min: phys.0,
            u_max: phys.1,
            i0: 0.0,
        },
        ps.ts_s,
    )
    .map_err(|e| pid_err("pid", e))?;
    // IMC-PID by the Rivera rules on the FOPDT model.
    let f = &case.fopdt;
    let t = imc_pid(
        f.k,
        f.tau_s,
        f.theta_s,
        case.imc_pid.lambda_s,
        ImcPidForm::Pid,
    )
    .map_err(|e| pid_err("imc_pid", e))?;
    let imc = Pid::new(
        PidGains::Ideal {
            kc: t.kc,
            ti: t.ti,
            td: t.td,
        },
        PidOptions {
            tf: case.imc_pid.filter_fraction * t.td,
            u_min: phys.0,
            u_max: phys.1,
            i0: 0.0,
        },
        case.imc_pid.ts_s,
    )
    .map_err(|e| pid_err("imc_pid", e))?;
    // MPC on model (b).
    let ms = &case.mpc;
    let model = ss_model(&case.state_space, ms.ts_s)
        .map_err(|source| Error::TankMpc { time: 0.0, source })?;
    let mut cfg = MpcConfig::siso(ms.prediction_horizon, ms.control_horizon, ms.move_weight);
    let bounds = (
        (ms.valve_min_percent - sc.valve_percent) / per,
        (ms.valve_max_percent - sc.valve_percent) / per,
    );
    cfg.u_min = vec![bounds.0];
    cfg.u_max = vec![bounds.1];
    if ms.valve_rate_percent > 0.0 {
        cfg.du_min = vec![-ms.valve_rate_percent / per];
        cfg.du_max = vec![ms.valve_rate_percent / per];
    }
    if ms.level_soft_max_cm > 0.0 {
        cfg.soft_output = Some(SoftOutputBounds {
            y_min: vec![f64::NEG_INFINITY],
            y_max: vec![ms.level_soft_max_cm - sc.level_cm],
            weight: ms.soft_weight,
        });
    }
    cfg.observer = ObserverWeights {
        process: ms.observer_process,
        disturbance: ms.observer_disturbance,
        measurement: ms.observer_measurement,
    };
    let mpc = Mpc::new(model, cfg).map_err(|source| Error::TankMpc { time: 0.0, source })?;
    let designs = Designs {
        pid: (ps.kp, ps.ki, ps.kd),
        imc_pid: (t.kc, t.ti, t.td, case.imc_pid.lambda_s),
        mpc_u_bounds: bounds,
    };
    Ok((
        vec![
            ("pid", Controller::Pid(pid), ps.ts_s),
            ("imc_pid", Controller::Pid(imc), case.imc_pid.ts_s),
            ("mpc", Controller::Mpc(Box::new(mpc)), ms.ts_s),
        ],
        designs,
    ))
}

fn check_scenario(case: &TankCase) -> Result<(), Error> {
    let sc = &case.scenario;
    if !(sc.dt_s.is_finite() && sc.dt_s > 0.0) {
        return Err(cfg_err("scenario.dt_s", "must be positive"));
    }
    if !(sc.t_end_s.is_finite() && sc.t_end_s > 20.0 * sc.dt_s) {
        return Err(cfg_err(
            "scenario.t_end_s",
            "must be finite and at least 20 integration steps",
        ));
    }
    if !(sc.percent_per_unit.is_finite() && sc.percent_per_unit > 0.0) {
        return Err(cfg_err("scenario.percent_per_unit", "must be positive"));
    }
    if !(sc.valve_min_percent < sc.valve_percent && sc.valve_percent < sc.valve_max_percent) {
        return Err(cfg_err(
            "scenario.valve_percent",
            "must lie strictly inside the valve travel",
        ));
    }
    let ms = &case.mpc;
    if !(ms.valve_min_percent < sc.valve_percent && sc.valve_percent < ms.valve_max_percent) {
        return Err(cfg_err(
            "mpc.valve_min_percent",
            "the MPC valve bounds must contain the operating point",
        ));
    }
    if ms.valve_min_percent < sc.valve_min_percent || ms.valve_max_percent > sc.valve_max_percent {
        return Err(cfg_err(
            "mpc.valve_max_percent",
            "the MPC valve bounds must lie within the physical travel",
        ));
    }
    if (sc.setpoint_cm - sc.level_cm).abs() < 1e-9 {
        return Err(cfg_err(
            "scenario.setpoint_cm",
            "must differ from the operating level",
        ));
    }
    Ok(())
}

/// Run the study: each controller on the selected plant from the steady state, set-point step at t = 0.
pub fn run(case: &TankCase) -> Result<TankResult, Error> {
    check_scenario(case)?;
    let sc = &case.scenario;
    let dt = sc.dt_s;
    let n_steps = whole_steps("scenario.t_end_s", sc.t_end_s, dt)?;
    let (controllers, designs) = build_controllers(case)?;
    let time: Vec<f64> = (0..=n_steps).map(|i| i as f64 * dt).collect();
    let mut runs = Vec::new();
    let mut initial_level = sc.level_cm;
    for (name, mut ctl, ts) in controllers {
        let key = match name {
            "pid" => "pid.ts_s",
            "imc_pid" => "imc_pid.ts_s",
            _ => "mpc.ts_s",
        };
        let n_sub = whole_steps(key, ts, dt)?;
        if n_sub == 0 {
            return Err(cfg_err(key, "must be positive"));
        }
        let (mut plant, level0) = build_plant(case)?;
        initial_level = level0;
        let r_dev = sc.setpoint_cm - sc.level_cm;
        let mut level = Vec::with_capacity(n_steps + 1);
        let mut valve = Vec::with_capacity(n_steps + 1);
        let mut v = sc.valve_percent;
        let (mut qp_max, mut at_bound) = (0usize, 0usize);
        for (i, &t) in time.iter().enumerate() {
            let y = plant.level();
            if !y.is_finite() || y < 0.5 {
                return Err(Error::TankDiverged {
                    controller: name,
                    plant: case.plant.name(),
                    time: t,
                    message: format!("level {y} cm left the tank"),
                });
            }
            if i % n_sub == 0 {
                let u = ctl
                    .update(y - sc.level_cm, r_dev)
                    .map_err(|source| Error::TankMpc { time: t, source })?;
                v = (sc.valve_percent + sc.percent_per_unit * u)
                    .clamp(sc.valve_min_percent, sc.valve_max_percent);
                if let Controller::Mpc(m) = &ctl {
                    qp_max = qp_max.max(m.last_qp_info().iterations);
                    let ms = &case.mpc;
                    if (v - ms.valve_min_percent).abs() < 1e-9
                        || (v - ms.valve_max_percent).abs() < 1e-9
                    {
                        at_bound += 1;
                    }
                }
            }
            level.push(y);
            valve.push(v);
            if i < n_steps {
                plant.step(v, dt);
            }
        }
        let metrics = metrics(&time, &level, &valve, sc.setpoint_cm, level0);
        runs.push(Run {
            controller: name,
            level_cm: level,
            valve_percent: valve,
            metrics,
            qp_iterations_max: qp_max,
            samples_at_bound: at_bound,
        });
    }
    Ok(TankResult {
        plant: case.plant,
        time,
        setpoint_cm: sc.setpoint_cm,
        initial_level_cm: initial_level,
        runs,
        designs,
    })
}

/// Table 4.1's figures from a level response `y` (cm) to a set-point step to `r` from `y0`, and the
/// valve extremes. Rise and settling times by `emt_control::analysis::metrics` on the deviation
/// `y - y0` with the steady state as final value (10-90 % rise, 2 % band, interpolated); IAE, ISE, ITAE
/// by `emt_control::analysis::error_indices` (trapezoidal rule) on `e = r - y`.
pub fn metrics(t: &[f64], y: &[f64], valve: &[f64], r: f64, y0: f64) -> Metrics {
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
    Metrics {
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(plant: PlantKind) -> TankCase {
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

    #[test]
    fn imc_pid_lambda_32_s_gives_the_source_gains() {
        let (_, d) = build_controllers(&case(PlantKind::Fopdt)).unwrap();
        let (kc, ti, td, _) = d.imc_pid;
        assert!((kc - 0.9658).abs() < 5e-5, "Kc {kc}");
        // the source prints 2.26 min and 0.2839 min; the rules give 135 s = 2.25 min and 17.04 s
        assert!((ti / 60.0 - 2.26).abs() < 0.011, "tau_I {ti} s");
        assert!((td / 60.0 - 0.2839).abs() < 5e-4, "tau_D {td} s");
    }

    #[test]
    fn state_space_model_is_the_pade_twin_of_the_fopdt() {
        // C (sI - A)^-1 B = 2.688 (1 - 20 s)/((115 s + 1)(20 s + 1)): compare DC gain and coefficients
        let m = SsModel::default();
        let (a, b, c) = (m.a, m.b, m.c);
        // characteristic polynomial s^2 - tr(A) s + det(A)
        let tr = a[0][0] + a[1][1];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        // numerator of C adj(sI - A) B: s (C B) + (C adj(-A) B)
        let n1 = c[0] * b[0] + c[1] * b[1];
        let n0 =
            c[0] * (-a[1][1] * b[0] + a[0][1] * b[1]) + c[1] * (a[1][0] * b[0] - a[0][0] * b[1]);
        let pade_den = [2300.0, 135.0, 1.0];
        let pade_num = [-2.688 * 20.0, 2.688];
        // the source prints 3 significant digits: agreement to 0.5 %
        let close = |x: f64, y: f64| (x - y).abs() <= 5e-3 * y.abs();
        assert!(
            close(-tr, pade_den[1] / pade_den[0]),
            "s coefficient {}",
            -tr
        );
        assert!(close(det, pade_den[2] / pade_den[0]), "constant {det}");
        assert!(close(n1, pade_num[0] / pade_den[0]), "numerator s {n1}");
        assert!((n0 / det - 2.688).abs() < 0.01, "DC gain {}", n0 / det);
    }

    #[test]
    fn nonlinear_plant_linearises_to_the_fopdt_at_16_cm() {
        let p = Nonlinear::default();
        let h = ConicalTanks::steady_state(&p, 30.0, [16.0, 28.0]).unwrap();
        assert!((h[0] - 16.0).abs() < 0.01, "h1 at 30 %: {h:?}");
        // the source's open-loop test: 30 % -> 60 % ends at 30 cm
        let h60 = ConicalTanks::steady_state(&p, 60.0, [30.0, 34.0]).unwrap();
        assert!((h60[0] - 30.0).abs() < 0.1, "h1 at 60 %: {h60:?}");
        // DC gain by central difference, cm per mA (6.25 % per mA)
        let dv = 0.01;
        let hp = ConicalTanks::steady_state(&p, 30.0 + dv, h).unwrap();
        let hm = ConicalTanks::steady_state(&p, 30.0 - dv, h).unwrap();
        let k = (hp[0] - hm[0]) / (2.0 * dv / 6.25);
        assert!((k - 2.688).abs() < 0.005 * 2.688, "gain {k} cm/mA");
        // small-step response (0.5 % valve) against the FOPDT 2.688 e^-40s/(115 s + 1)
        let dt = 0.1;
        let mut t = ConicalTanks {
            p: p.clone(),
            h,
            delay: DelayLine::new(400, 30.0),
            nd: 400,
        };
        let du = 0.5 / 6.25;
        let dy_final = (ConicalTanks::steady_state(&p, 30.5, h).unwrap()[0] - h[0]).abs();
        let mut worst: f64 = 0.0;
        for i in 1..=15000 {
            t.step(30.5, dt);
            let time = i as f64 * dt;
            let fopdt = if time > 40.0 {
                2.688 * du * (1.0 - (-(time - 40.0) / 115.0).exp())
            } else {
                0.0
            };
            worst = worst.max((t.level() - h[0] - fopdt).abs());
        }
        assert!(
            worst < 0.05 * dy_final,
            "step-response deviation {worst} cm of {dy_final} cm"
        );
    }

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
        let m = metrics(&t, &y, &v, 20.0, 16.0);
        assert!((m.rise_time_s.unwrap() - 100.0 * 9f64.ln()).abs() < 0.01);
        assert!((m.settling_time_s.unwrap() - 100.0 * 50f64.ln()).abs() < 0.02);
        assert!((m.iae - 400.0).abs() < 1e-3, "{}", m.iae);
        assert!((m.ise - 800.0).abs() < 1e-3, "{}", m.ise);
        assert!((m.itae - 40_000.0).abs() < 0.1, "{}", m.itae);
    }

    #[test]
    fn mpc_never_violates_the_valve_bounds_on_any_plant() {
        for plant in [
            PlantKind::Fopdt,
            PlantKind::StateSpace,
            PlantKind::Nonlinear,
        ] {
            let r = run(&case(plant)).unwrap();
            let mpc = &r.runs[2];
            assert_eq!(mpc.controller, "mpc");
            for (k, v) in mpc.valve_percent.iter().enumerate() {
                assert!(
                    (25.0 - 1e-9..=75.0 + 1e-9).contains(v),
                    "{plant:?}: valve {v} % at sample {k}"
                );
            }
            assert!(
                mpc.samples_at_bound > 0,
                "{plant:?}: the valve constraint should be active at some sample"
            );
            // offset-free: integral action in all three controllers
            for run in &r.runs {
                assert!(
                    run.metrics.offset.abs() < 0.05,
                    "{plant:?} {}: offset {}",
                    run.controller,
                    run.metrics.offset
                );
            }
        }
    }
}
