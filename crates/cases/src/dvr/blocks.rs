//! The DVR controller's discrete blocks (sample period `ts`, s): a first-order low-pass, the PI and the
//! n = 2 IMC controller with clamping anti-windup and bumpless preload, a synchronous-frame PLL, and
//! the phase-shifted-carrier PWM of a cascaded H-bridge phase. Minimal versions kept here because the
//! DVR needs preload (bumpless start at the detector's edge) and allocation-free edge timing; the general
//! blocks live in `emt-control`.

use std::f64::consts::PI;

/// First-order low-pass 1 / (tau s + 1), Tustin.
#[derive(Debug, Clone)]
pub struct LowPass {
    a: f64,
    b: f64,
    u1: f64,
    y: f64,
}

impl LowPass {
    /// `tau` s, sample period `ts` s, initial output `y0`.
    pub fn new(tau: f64, ts: f64, y0: f64) -> Self {
        let k = 2.0 * tau / ts;
        LowPass {
            a: (k - 1.0) / (k + 1.0),
            b: 1.0 / (k + 1.0),
            u1: y0,
            y: y0,
        }
    }
    /// Step with input `u`, returns the output.
    pub fn step(&mut self, u: f64) -> f64 {
        self.y = self.a * self.y + self.b * (u + self.u1);
        self.u1 = u;
        self.y
    }
    /// The current output.
    pub fn y(&self) -> f64 {
        self.y
    }
}

/// A feedback controller with output limits: PI or the n = 2 IMC controller in parallel form
/// `k_inf + k_i / s + k_l / (s + a)` (see [`super::design`]). The integrator is clamped so the output stays
/// inside the limits (anti-windup); `preload` sets the integrator so that the output equals a value.
#[derive(Debug, Clone)]
pub struct Compensator {
    k_p: f64,
    k_i: f64,
    k_l: f64,
    lag_a: f64,
    lag_b: f64,
    ts: f64,
    lo: f64,
    hi: f64,
    integ: f64,
    lag: f64,
    e1: f64,
}

impl Compensator {
    /// PI `kp + ki / s`.
    pub fn pi(kp: f64, ki: f64, lo: f64, hi: f64, ts: f64) -> Self {
        Self::parallel(kp, ki, 0.0, 1.0, lo, hi, ts)
    }

    /// `k_inf + k_i / s + k_l / (s + a)`; the lag is discretised by Tustin, the integrator by the
    /// trapezoidal rule.
    pub fn parallel(k_inf: f64, k_i: f64, k_l: f64, a: f64, lo: f64, hi: f64, ts: f64) -> Self {
        let k = 2.0 / ts;
        Compensator {
            k_p: k_inf,
            k_i,
            k_l,
            lag_a: (k - a) / (k + a),
            lag_b: 1.0 / (k + a),
            ts,
            lo,
            hi,
            integ: 0.0,
            lag: 0.0,
            e1: 0.0,
        }
    }

    /// Reset all states to zero.
    pub fn reset(&mut self) {
        self.integ = 0.0;
        self.lag = 0.0;
        self.e1 = 0.0;
    }

    /// Set the state so that the output for error `e` (with a zero lag state) is `u`.
    pub fn preload(&mut self, u: f64, e: f64) {
        self.lag = 0.0;
        self.e1 = e;
        self.integ = u - self.k_p * e;
    }

    /// Step with error `e`, returns the limited output.
    pub fn step(&mut self, e: f64) -> f64 {
        let integ = self.integ + 0.5 * self.ts * self.k_i * (e + self.e1);
        self.lag = self.lag_a * self.lag + self.lag_b * self.k_l * (e + self.e1);
        self.e1 = e;
        let rest = self.k_p * e + self.lag;
        // clamp the integrator so that the output stays inside the limits
        self.integ = integ.clamp(self.lo - rest, self.hi - rest);
        (self.integ + rest).clamp(self.lo, self.hi)
    }
}

/// Amplitude-invariant Park transform with the sine convention `v_a = d sin(theta) + q cos(theta)`.
pub fn park(v: [f64; 3], theta: f64) -> (f64, f64) {
    let s = [
        theta.sin(),
        (theta - 2.0 * PI / 3.0).sin(),
        (theta + 2.0 * PI / 3.0).sin(),
    ];
    let c = [
        theta.cos(),
        (theta - 2.0 * PI / 3.0).cos(),
        (theta + 2.0 * PI / 3.0).cos(),
    ];
    let d = 2.0 / 3.0 * (v[0] * s[0] + v[1] * s[1] + v[2] * s[2]);
    let q = 2.0 / 3.0 * (v[0] * c[0] + v[1] * c[1] + v[2] * c[2]);
    (d, q)
}

/// Synchronous-frame PLL on a three-phase voltage normalised by a fixed nominal peak (so it freewheels
/// at its last frequency when the voltage vanishes). Locks `theta` so that `v_a = V sin(theta)`.
#[derive(Debug, Clone)]
pub struct Pll {
    kp: f64,
    ki: f64,
    ts: f64,
    w0: f64,
    integ: f64,
    /// Angle, rad (wrapped to [0, 2 pi)).
    pub theta: f64,
    /// Frequency, rad/s.
    pub omega: f64,
}

impl Pll {
    /// Nominal frequency `f0` Hz, natural frequency `fn_hz` Hz, damping 0.707.
    pub fn new(f0: f64, fn_hz: f64, ts: f64) -> Self {
        let wn = 2.0 * PI * fn_hz;
        Pll {
            kp: 2.0 * 0.707 * wn,
            ki: wn * wn,
            ts,
            w0: 2.0 * PI * f0,
            integ: 0.0,
            theta: 0.0,
            omega: 2.0 * PI * f0,
        }
    }
    /// Step with the voltages `v` (pu of the nominal peak) sampled at the current angle; returns their
    /// (d, q) on that angle, then advances the angle to the next sample.
    pub fn step(&mut self, v: [f64; 3]) -> (f64, f64) {
        let (d, q) = park(v, self.theta);
        self.integ += self.ki * q * self.ts;
        self.omega = self.w0 + self.kp * q + self.integ;
        self.theta = (self.theta + self.omega * self.ts).rem_euclid(2.0 * PI);
        (d, q)
    }
    /// Step with the loop opened: the angle advances at the held frequency (used while the DVR injects,
    /// so the references keep the pre-disturbance phase). Returns (d, q) like [`Pll::step`].
    pub fn step_frozen(&mut self, v: [f64; 3]) -> (f64, f64) {
        let dq = park(v, self.theta);
        self.theta = (self.theta + self.omega * self.ts).rem_euclid(2.0 * PI);
        dq
    }
}

/// Unit triangle carrier: -1 at phase 0, +1 at phase 0.5.
fn tri(x: f64) -> f64 {
    let f = x - x.floor();
    1.0 - 4.0 * (f - 0.5).abs()
}

/// Phase-shifted-carrier PWM of `n` cascaded H-bridges (unipolar): cell `j` uses a carrier shifted by
/// `j / (2 n)` of a period; leg A is up while `m > carrier`, leg B is up while `-m > carrier`. The output has
/// 2 n + 1 levels and its first carrier group at 2 n fc.
#[derive(Debug, Clone)]
pub struct PsPwm {
    n: usize,
    fc: f64,
}

/// A leg's gate command for the next step: the state at its end, and the crossing time if it changes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegCmd {
    /// Upper device on (the leg at DC+) at the end of the step.
    pub up: bool,
    /// The exact crossing time inside the step, s.
    pub edge: Option<f64>,
}

impl PsPwm {
    /// `n` cells, carrier frequency `fc` Hz.
    pub fn new(n: usize, fc: f64) -> Self {
        PsPwm { n, fc }
    }

    /// Commands of leg `leg` (0 = A, 1 = B) of cell `j` over [t0, t1] for the modulation `m` (held).
    pub fn leg(&self, j: usize, leg: usize, m: f64, t0: f64, t1: f64) -> LegCmd {
        let shift = j as f64 / (2.0 * self.n as f64);
        let r = if leg == 0 { m } else { -m };
        let f0 = r - tri(t0 * self.fc + shift);
        let f1 = r - tri(t1 * self.fc + shift);
        let up = f1 > 0.0;
        let edge = if (f0 > 0.0) != up && f0 != f1 {
            Some(t0 + (t1 - t0) * f0 / (f0 - f1))
        } else {
            None
        };
        LegCmd { up, edge }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pi_clamps_and_preloads() {
        let mut c = Compensator::pi(0.5, 100.0, -1.0, 1.0, 1e-3);
        for _ in 0..10_000 {
            assert!(c.step(1.0) <= 1.0);
        }
        // anti-windup: a negative error brings the output down at once, not after unwinding
        let y = c.step(-1.0);
        assert!(y < 0.6, "{y}");
        c.preload(0.3, 0.2);
        assert!((c.step(0.2) - (0.3 + 100.0 * 1e-3 * 0.2)).abs() < 1e-12);
    }

    #[test]
    fn pll_locks_to_a_balanced_set() {
        let ts = 1e-5;
        let mut p = Pll::new(50.0, 20.0, ts);
        let w = 2.0 * PI * 50.0;
        let (mut d, mut q) = (0.0, 1.0);
        // 0.3 s: a 1 rad initial error pulls in within a few 1/(zeta wn) = 11 ms time constants
        for k in 0..30_000 {
            let t = k as f64 * ts;
            let v = [
                (w * t + 1.0).sin(),
                (w * t + 1.0 - 2.0 * PI / 3.0).sin(),
                (w * t + 1.0 + 2.0 * PI / 3.0).sin(),
            ];
            (d, q) = p.step(v);
        }
        assert!(q.abs() < 1e-3 && (d - 1.0).abs() < 1e-3, "{d} {q}");
        assert!((p.omega - w).abs() < 0.01, "{}", p.omega);
    }

    #[test]
    fn ps_pwm_levels_average_to_the_reference() {
        // average cell-sum output over a carrier period equals n * m (unipolar: each cell gives m)
        let n = 3;
        let pwm = PsPwm::new(n, 1000.0);
        let ts = 1e-7;
        let m = 0.37;
        let mut sum = 0.0;
        let steps = 10_000;
        let mut levels = std::collections::BTreeSet::new();
        for k in 0..steps {
            let t = k as f64 * ts;
            let mut v = 0;
            for j in 0..n {
                let a = pwm.leg(j, 0, m, t, t + ts).up as i32;
                let b = pwm.leg(j, 1, m, t, t + ts).up as i32;
                v += a - b;
            }
            levels.insert(v);
            sum += v as f64;
        }
        let avg = sum / steps as f64 / n as f64;
        assert!((avg - m).abs() < 2e-3, "{avg}");
        assert!(levels.len() <= 2, "{levels:?}"); // near m = 0.37 only adjacent levels are used
    }
}
