//! The three plants of the tank study (deviation input in mA, absolute level output in cm): the FOPDT
//! with an exact delay, the source's state-space model and the nonlinear two-conical-tank model, and
//! building the one a case selects. Plant models only: no controllers, no metrics.

use super::cfg_err;
use super::params::{Nonlinear, PlantKind, SsModel, TankCase};
use crate::Error;
use emt_control::mpc::StateSpace;
use emt_control::ControlError;
use nalgebra::DMatrix;

pub(super) trait Plant {
    /// Level, cm.
    fn level(&self) -> f64;
    /// Advance by `dt` with the valve at `valve` % held over the step.
    fn step(&mut self, valve: f64, dt: f64);
}

/// A delay line of whole integration steps (exact for a delay that is a multiple of dt).
struct DelayLine {
    /// The last `n` inputs, a ring buffer.
    buf: Vec<f64>,
    /// Index of the oldest input in `buf` (the next one out).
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

/// Plant (a): `k e^(-theta s)/(tau s + 1)`, stepped exactly (ZOH) with a delay line of whole steps.
struct FopdtPlant {
    /// Level deviation from `level0`, cm.
    y: f64,
    /// `e^(-dt/tau)`.
    a: f64,
    /// Gain, cm per mA.
    k: f64,
    /// Level at the operating point, cm.
    level0: f64,
    /// Valve at the operating point, %.
    valve0: f64,
    /// Valve stem lift per model input unit, % per mA.
    per_unit: f64,
    /// The dead time's delay line (model input, mA).
    delay: DelayLine,
    /// Dead time in integration steps.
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

/// Plant (b): the source's state-space model, ZOH-discretised at the integration step.
struct SsPlant {
    /// The discrete model.
    model: StateSpace,
    /// Its state.
    x: [f64; 2],
    /// Level at the operating point, cm.
    level0: f64,
    /// Valve at the operating point, %.
    valve0: f64,
    /// Valve stem lift per model input unit, % per mA.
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
    /// Geometry and flow coefficients.
    p: Nonlinear,
    /// Levels of tanks 1 and 2, cm.
    h: [f64; 2],
    /// The inlet delay line (valve position, %).
    delay: DelayLine,
    /// Inlet delay in integration steps.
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

/// Longest plant transport delay, integration steps (`fopdt.theta_s`, `nonlinear.delay_s` over
/// `scenario.dt_s`): the delay line holds one `f64` per step, 80 MB at the limit.
pub const MAX_DELAY_STEPS: usize = 10_000_000;

/// A delay as a whole number of integration steps, at most [`MAX_DELAY_STEPS`].
fn delay_steps(key: &str, t: f64, dt: f64) -> Result<usize, Error> {
    let n = whole_steps(key, t, dt)?;
    if n > MAX_DELAY_STEPS {
        return Err(cfg_err(
            key,
            format!("{t} s is {n} integration steps; at most {MAX_DELAY_STEPS} are allowed"),
        ));
    }
    Ok(n)
}

pub(super) fn whole_steps(key: &str, t: f64, dt: f64) -> Result<usize, Error> {
    let n = (t / dt).round();
    if !(t.is_finite() && t >= 0.0) || (n * dt - t).abs() > 1e-9 * t.max(1.0) {
        return Err(cfg_err(
            key,
            format!("{t} s must be a whole number of integration steps (scenario.dt_s = {dt} s)"),
        ));
    }
    Ok(n as usize)
}

pub(super) fn build_plant(case: &TankCase) -> Result<(Box<dyn Plant>, f64), Error> {
    let sc = &case.scenario;
    let dt = sc.dt_s;
    match case.plant {
        PlantKind::Fopdt => {
            let f = &case.fopdt;
            if !(f.tau_s > 0.0 && f.k.is_finite() && f.k != 0.0) {
                return Err(cfg_err("fopdt", "need k != 0 and tau_s > 0"));
            }
            let nd = delay_steps("fopdt.theta_s", f.theta_s, dt)?;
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
            let nd = delay_steps("nonlinear.delay_s", p.delay_s, dt)?;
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

pub(super) fn ss_model(m: &SsModel, ts: f64) -> Result<StateSpace, ControlError> {
    let a = DMatrix::from_row_slice(2, 2, &[m.a[0][0], m.a[0][1], m.a[1][0], m.a[1][1]]);
    let b = DMatrix::from_row_slice(2, 1, &m.b);
    let c = DMatrix::from_row_slice(1, 2, &m.c);
    StateSpace::zoh(&a, &b, &c, ts)
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
