//! Three-phase signal blocks: amplitude-invariant Clarke and Park transforms, a synchronous-
//! reference-frame PLL, one-cycle RMS, space-vector magnitude and a sag detector with hysteresis.
//!
//! Conventions (amplitude-invariant, d axis aligned with phase a at θ = 0):
//! `α = (2/3)(a - b/2 - c/2)`, `β = (b - c)/√3`, `0 = (a + b + c)/3`;
//! `d = α cos θ + β sin θ`, `q = -α sin θ + β cos θ`. A balanced set `a = V cos(θ)`, `b = V cos(θ - 2π/3)`,
//! `c = V cos(θ + 2π/3)` gives `d = V`, `q = 0`.

use crate::block::{Block, MultiBlock};
use crate::error::{check_pos, check_ts};
use crate::ControlError;
use std::f64::consts::{PI, TAU};

/// `(α, β, 0)` from `(a, b, c)`.
pub fn clarke(a: f64, b: f64, c: f64) -> [f64; 3] {
    [
        (2.0 / 3.0) * (a - 0.5 * b - 0.5 * c),
        (b - c) / 3f64.sqrt(),
        (a + b + c) / 3.0,
    ]
}

/// `(a, b, c)` from `(α, β, 0)`.
pub fn inverse_clarke(alpha: f64, beta: f64, zero: f64) -> [f64; 3] {
    let s = 3f64.sqrt() / 2.0;
    [
        alpha + zero,
        -0.5 * alpha + s * beta + zero,
        -0.5 * alpha - s * beta + zero,
    ]
}

/// `(d, q)` from `(α, β)` at angle `theta` (rad).
pub fn park(alpha: f64, beta: f64, theta: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [alpha * c + beta * s, -alpha * s + beta * c]
}

/// `(α, β)` from `(d, q)` at angle `theta` (rad).
pub fn inverse_park(d: f64, q: f64, theta: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [d * c - q * s, d * s + q * c]
}

/// `(d, q, 0)` from `(a, b, c)` at angle `theta` (rad).
pub fn abc_to_dq0(a: f64, b: f64, c: f64, theta: f64) -> [f64; 3] {
    let [al, be, z] = clarke(a, b, c);
    let [d, q] = park(al, be, theta);
    [d, q, z]
}

/// `(a, b, c)` from `(d, q, 0)` at angle `theta` (rad).
pub fn dq0_to_abc(d: f64, q: f64, zero: f64, theta: f64) -> [f64; 3] {
    let [al, be] = inverse_park(d, q, theta);
    inverse_clarke(al, be, zero)
}

/// Space-vector magnitude `sqrt(α² + β²)` of `(a, b, c)` (equals the phase amplitude for a balanced set).
pub fn space_vector_magnitude(a: f64, b: f64, c: f64) -> f64 {
    let [al, be, _] = clarke(a, b, c);
    al.hypot(be)
}

/// Parameters of the SRF-PLL.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PllParams {
    /// Nominal frequency (Hz).
    pub f_nominal: f64,
    /// Proportional gain of the loop filter (rad/s per unit of normalised q).
    pub kp: f64,
    /// Integral gain (rad/s² per unit of normalised q).
    pub ki: f64,
}

impl PllParams {
    /// Gains for a loop natural frequency `wn` (rad/s) and damping `zeta` on the normalised error:
    /// the small-signal loop is `(kp s + ki)/(s² + kp s + ki)` with `kp = 2 ζ ωn`, `ki = ωn²`.
    pub fn from_bandwidth(f_nominal: f64, wn: f64, zeta: f64) -> PllParams {
        PllParams {
            f_nominal,
            kp: 2.0 * zeta * wn,
            ki: wn * wn,
        }
    }
}

/// Synchronous-reference-frame PLL: Park-transform the input with the estimated angle, drive the
/// normalised `q` component (`q / |v|`, ≈ sin of the phase error) to zero with a PI that sets the
/// frequency; the angle integrates the frequency (forward Euler, wrapped to [0, 2π)).
///
/// Inputs `[a, b, c]`; outputs `[theta (rad), omega (rad/s), d, q]`. For cosine-referenced inputs
/// `a = V cos(φ)` the locked angle is `φ`; for sine-referenced inputs it is `φ - π/2`.
#[derive(Debug, Clone)]
pub struct Pll {
    p: PllParams,
    ts: f64,
    theta: f64,
    integ: f64,
    omega: f64,
    theta0: f64,
    v_ref: Option<f64>,
}

impl Pll {
    /// A PLL with sample period `ts` (s) starting at angle `theta0` (rad) and the nominal frequency.
    pub fn new(p: PllParams, theta0: f64, ts: f64) -> Result<Pll, ControlError> {
        check_ts(ts)?;
        check_pos("f_nominal", p.f_nominal)?;
        check_pos("kp", p.kp)?;
        check_pos("ki", p.ki)?;
        let w0 = TAU * p.f_nominal;
        Ok(Pll {
            p,
            ts,
            theta: theta0.rem_euclid(TAU),
            integ: 0.0,
            omega: w0,
            theta0,
            v_ref: None,
        })
    }

    /// Normalise the phase error by a fixed amplitude `v_ref` (the nominal peak) instead of the
    /// measured `|v|`: the loop gain then falls with the voltage, and the PLL coasts at its last frequency
    /// when the voltage collapses (an interruption) instead of following noise at full gain.
    pub fn with_fixed_amplitude(mut self, v_ref: f64) -> Result<Pll, ControlError> {
        check_pos("v_ref", v_ref)?;
        self.v_ref = Some(v_ref);
        Ok(self)
    }

    /// Current angle estimate (rad, in [0, 2π)).
    pub fn theta(&self) -> f64 {
        self.theta
    }

    /// Current frequency estimate (rad/s).
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// One sample: returns `(theta, omega, d, q)` where `theta` is the angle used for this sample's
    /// transform (the estimate of the input angle at this instant).
    pub fn update(&mut self, a: f64, b: f64, c: f64) -> (f64, f64, f64, f64) {
        let th = self.theta;
        let [d, q, _] = abc_to_dq0(a, b, c, th);
        let err = match self.v_ref {
            Some(v) => q / v,
            None => {
                let mag = d.hypot(q);
                if mag > 1e-12 {
                    q / mag
                } else {
                    0.0
                }
            }
        };
        self.integ += self.p.ki * self.ts * err;
        self.omega = TAU * self.p.f_nominal + self.p.kp * err + self.integ;
        self.theta = (self.theta + self.omega * self.ts).rem_euclid(TAU);
        (th, self.omega, d, q)
    }

    /// One sample with the loop open: the angle advances at the held frequency and the loop filter keeps
    /// its state (to hold the pre-disturbance phase while a compensator acts). Returns what
    /// [`Pll::update`] returns.
    pub fn update_frozen(&mut self, a: f64, b: f64, c: f64) -> (f64, f64, f64, f64) {
        let th = self.theta;
        let [d, q, _] = abc_to_dq0(a, b, c, th);
        self.theta = (self.theta + self.omega * self.ts).rem_euclid(TAU);
        (th, self.omega, d, q)
    }
}

impl MultiBlock for Pll {
    fn n_inputs(&self) -> usize {
        3
    }
    fn n_outputs(&self) -> usize {
        4
    }
    fn step_multi(&mut self, u: &[f64], y: &mut [f64]) {
        let (th, w, d, q) = self.update(u[0], u[1], u[2]);
        y[..4].copy_from_slice(&[th, w, d, q]);
    }
    fn reset_multi(&mut self) {
        self.theta = self.theta0.rem_euclid(TAU);
        self.integ = 0.0;
        self.omega = TAU * self.p.f_nominal;
    }
    fn ts_multi(&self) -> f64 {
        self.ts
    }
}

/// Wrap an angle difference into (-π, π].
pub fn wrap_angle(x: f64) -> f64 {
    let y = (x + PI).rem_euclid(TAU) - PI;
    if y == -PI {
        PI
    } else {
        y
    }
}

/// Sliding one-cycle RMS over `round(1/(f ts))` samples (a running sum of squares, re-summed every
/// window to stop rounding drift). The output ramps in from zero until the window is full.
#[derive(Debug, Clone)]
pub struct OneCycleRms {
    buf: Vec<f64>,
    head: usize,
    sum: f64,
    count: usize,
    ts: f64,
}

impl OneCycleRms {
    /// RMS over one cycle of `f` (Hz) sampled every `ts` (s).
    pub fn new(f: f64, ts: f64) -> Result<OneCycleRms, ControlError> {
        check_ts(ts)?;
        check_pos("f", f)?;
        let n = (1.0 / (f * ts)).round() as usize;
        if n < 2 {
            return Err(ControlError::param(
                "f",
                f,
                "one cycle must span at least 2 samples",
            ));
        }
        Ok(OneCycleRms {
            buf: vec![0.0; n],
            head: 0,
            sum: 0.0,
            count: 0,
            ts,
        })
    }
}

impl Block for OneCycleRms {
    fn step(&mut self, u: f64) -> f64 {
        let n = self.buf.len();
        let sq = u * u;
        self.sum += sq - self.buf[self.head];
        self.buf[self.head] = sq;
        self.head = (self.head + 1) % n;
        self.count += 1;
        if self.head == 0 {
            self.sum = self.buf.iter().sum();
        }
        (self.sum.max(0.0) / n as f64).sqrt()
    }
    fn reset(&mut self) {
        self.buf.fill(0.0);
        self.head = 0;
        self.sum = 0.0;
        self.count = 0;
    }
    fn ts(&self) -> f64 {
        self.ts
    }
}

/// Sag detector: output 1.0 once the input (e.g. a per-unit magnitude) falls below `threshold`, and
/// back to 0.0 only when it rises above `threshold + hysteresis`.
#[derive(Debug, Clone)]
pub struct SagDetector {
    threshold: f64,
    hysteresis: f64,
    active: bool,
    ts: f64,
}

impl SagDetector {
    /// Threshold and hysteresis (input units, hysteresis >= 0), sample period (s).
    pub fn new(threshold: f64, hysteresis: f64, ts: f64) -> Result<SagDetector, ControlError> {
        check_ts(ts)?;
        if !threshold.is_finite() {
            return Err(ControlError::param(
                "threshold",
                threshold,
                "must be finite",
            ));
        }
        crate::error::check_nonneg("hysteresis", hysteresis)?;
        Ok(SagDetector {
            threshold,
            hysteresis,
            active: false,
            ts,
        })
    }

    /// Whether a sag is currently detected.
    pub fn active(&self) -> bool {
        self.active
    }
}

impl Block for SagDetector {
    fn step(&mut self, u: f64) -> f64 {
        if self.active {
            if u > self.threshold + self.hysteresis {
                self.active = false;
            }
        } else if u < self.threshold {
            self.active = true;
        }
        if self.active {
            1.0
        } else {
            0.0
        }
    }
    fn reset(&mut self) {
        self.active = false;
    }
    fn ts(&self) -> f64 {
        self.ts
    }
}

/// Space-vector magnitude as a block: inputs `[a, b, c]`, output `[|v|]`.
#[derive(Debug, Clone)]
pub struct SpaceVectorMagnitude {
    ts: f64,
}

impl SpaceVectorMagnitude {
    /// Sample period (s).
    pub fn new(ts: f64) -> Result<Self, ControlError> {
        check_ts(ts)?;
        Ok(SpaceVectorMagnitude { ts })
    }
}

impl MultiBlock for SpaceVectorMagnitude {
    fn n_inputs(&self) -> usize {
        3
    }
    fn n_outputs(&self) -> usize {
        1
    }
    fn step_multi(&mut self, u: &[f64], y: &mut [f64]) {
        y[0] = space_vector_magnitude(u[0], u[1], u[2]);
    }
    fn reset_multi(&mut self) {}
    fn ts_multi(&self) -> f64 {
        self.ts
    }
}

/// Park transform as a block: inputs `[a, b, c, theta]`, outputs `[d, q, 0]`.
#[derive(Debug, Clone)]
pub struct ParkBlock {
    ts: f64,
}

impl ParkBlock {
    /// Sample period (s).
    pub fn new(ts: f64) -> Result<Self, ControlError> {
        check_ts(ts)?;
        Ok(ParkBlock { ts })
    }
}

impl MultiBlock for ParkBlock {
    fn n_inputs(&self) -> usize {
        4
    }
    fn n_outputs(&self) -> usize {
        3
    }
    fn step_multi(&mut self, u: &[f64], y: &mut [f64]) {
        y[..3].copy_from_slice(&abc_to_dq0(u[0], u[1], u[2], u[3]));
    }
    fn reset_multi(&mut self) {}
    fn ts_multi(&self) -> f64 {
        self.ts
    }
}

/// Inverse Park as a block: inputs `[d, q, 0, theta]`, outputs `[a, b, c]`.
#[derive(Debug, Clone)]
pub struct InverseParkBlock {
    ts: f64,
}

impl InverseParkBlock {
    /// Sample period (s).
    pub fn new(ts: f64) -> Result<Self, ControlError> {
        check_ts(ts)?;
        Ok(InverseParkBlock { ts })
    }
}

impl MultiBlock for InverseParkBlock {
    fn n_inputs(&self) -> usize {
        4
    }
    fn n_outputs(&self) -> usize {
        3
    }
    fn step_multi(&mut self, u: &[f64], y: &mut [f64]) {
        y[..3].copy_from_slice(&dq0_to_abc(u[0], u[1], u[2], u[3]));
    }
    fn reset_multi(&mut self) {}
    fn ts_multi(&self) -> f64 {
        self.ts
    }
}

impl crate::state::Stateful for Pll {
    fn save_state(&self, out: &mut Vec<f64>) {
        out.extend([self.theta, self.integ, self.omega]);
        crate::state::put_opt(out, self.v_ref);
    }
    fn load_state(
        &mut self,
        r: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        self.theta = r.f64()?;
        self.integ = r.f64()?;
        self.omega = r.f64()?;
        self.v_ref = r.opt()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn abc(v: f64, th: f64) -> [f64; 3] {
        [
            v * th.cos(),
            v * (th - TAU / 3.0).cos(),
            v * (th + TAU / 3.0).cos(),
        ]
    }

    #[test]
    fn transforms_are_amplitude_invariant_and_invert() {
        let th = 0.7;
        let [a, b, c] = abc(2.0, th);
        let [d, q, z] = abc_to_dq0(a, b, c, th);
        assert!((d - 2.0).abs() < 1e-12 && q.abs() < 1e-12 && z.abs() < 1e-12);
        let back = dq0_to_abc(0.3, -1.2, 0.1, 1.9);
        let [d2, q2, z2] = abc_to_dq0(back[0], back[1], back[2], 1.9);
        assert!((d2 - 0.3).abs() < 1e-12 && (q2 + 1.2).abs() < 1e-12 && (z2 - 0.1).abs() < 1e-12);
        assert!((space_vector_magnitude(a, b, c) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn pll_locks_within_two_cycles_and_tracks_a_phase_jump() {
        let f = 50.0;
        let ts = 1e-4;
        let w = TAU * f;
        let p = PllParams::from_bandwidth(f, 2.0 * PI * 40.0, 0.8);
        // Start 60 degrees off.
        let mut pll = Pll::new(p, -PI / 3.0, ts).unwrap();
        let n_cycle = (1.0 / (f * ts)).round() as usize;
        let mut err_at_2 = f64::NAN;
        let jump = 0.5; // rad, at t = 0.1 s
        let mut err_after_jump = f64::NAN;
        for k in 0..(10 * n_cycle) {
            let t = k as f64 * ts;
            let phase = w * t + if k >= 5 * n_cycle { jump } else { 0.0 };
            let [a, b, c] = abc(1.0, phase);
            let (th, _, _, _) = pll.update(a, b, c);
            let e = wrap_angle(th - phase).abs();
            if k == 2 * n_cycle {
                err_at_2 = e;
            }
            if k == 7 * n_cycle {
                err_after_jump = e;
            }
        }
        // Locked within 2 cycles: phase error below 1 degree.
        assert!(
            err_at_2 < 1f64.to_radians(),
            "error after 2 cycles {} deg",
            err_at_2.to_degrees()
        );
        assert!(
            err_after_jump < 1f64.to_radians(),
            "error 2 cycles after jump {} deg",
            err_after_jump.to_degrees()
        );
        assert!((pll.omega() - w).abs() < 0.5, "omega {}", pll.omega());
    }

    #[test]
    fn pll_with_fixed_amplitude_coasts_and_frozen_holds_the_frequency() {
        let (f, ts) = (50.0, 1e-4);
        let w = TAU * f;
        let p = PllParams::from_bandwidth(f, 2.0 * PI * 20.0, 0.707);
        let mut pll = Pll::new(p, 0.0, ts)
            .unwrap()
            .with_fixed_amplitude(1.0)
            .unwrap();
        assert!(Pll::new(p, 0.0, ts)
            .unwrap()
            .with_fixed_amplitude(0.0)
            .is_err());
        // lock on a 1 pu set 1.02 Hz above nominal
        let w1 = w + TAU * 1.02;
        for k in 0..20_000 {
            let [a, b, c] = abc(1.0, w1 * k as f64 * ts);
            pll.update(a, b, c);
        }
        assert!((pll.omega() - w1).abs() < 1e-3, "omega {}", pll.omega());
        // the voltage collapses to 1e-4 pu with a phase jump: the error is q / 1, so the frequency
        // barely moves (with q / |v| it would slew at full gain)
        let k0 = 20_000;
        for k in k0..k0 + 200 {
            let [a, b, c] = abc(1e-4, w1 * k as f64 * ts + 1.0);
            pll.update(a, b, c);
        }
        assert!((pll.omega() - w1).abs() < 0.1, "omega {}", pll.omega());
        // frozen: the angle advances at the held frequency exactly, whatever the input
        let (om, th0) = (pll.omega(), pll.theta());
        for _ in 0..100 {
            let (_, o, _, _) = pll.update_frozen(0.0, 5.0, -3.0);
            assert_eq!(o, om);
        }
        let expect = (th0 + 100.0 * om * ts).rem_euclid(TAU);
        assert!(wrap_angle(pll.theta() - expect).abs() < 1e-9);
    }

    #[test]
    fn rms_and_sag_detector() {
        let ts = 1e-4;
        let mut r = OneCycleRms::new(50.0, ts).unwrap();
        let mut y = 0.0;
        for k in 0..400 {
            y = r.step(2.0 * (TAU * 50.0 * k as f64 * ts).sin());
        }
        assert!((y - 2.0 / 2f64.sqrt()).abs() < 1e-9, "{y}");
        let mut s = SagDetector::new(0.9, 0.02, ts).unwrap();
        let seq = [1.0, 0.95, 0.89, 0.91, 0.915, 0.93, 0.85];
        let out: Vec<f64> = seq.iter().map(|&v| s.step(v)).collect();
        assert_eq!(out, vec![0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0]);
    }
}
