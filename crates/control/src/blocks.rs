//! Elementary discrete blocks: gain, sum, saturation, rate limiter, first-order low-pass, transport
//! delay, clamped integrator, and the general transfer-function block (continuous `num/den`
//! discretised by Tustin, prewarped Tustin or ZOH, realised as state space).

use crate::block::{Block, MultiBlock};
use crate::error::{check_nonneg, check_pos, check_ts};
use crate::tf::{DiscreteSs, Discretisation, Tf};
use crate::ControlError;
use nalgebra::DVector;

/// `y = k u`.
#[derive(Debug, Clone)]
pub struct Gain {
    /// Gain (output unit per input unit).
    pub k: f64,
    ts: f64,
}

impl Gain {
    /// A gain `k` sampled every `ts` (s).
    pub fn new(k: f64, ts: f64) -> Result<Gain, ControlError> {
        check_ts(ts)?;
        if !k.is_finite() {
            return Err(ControlError::param("k", k, "must be finite"));
        }
        Ok(Gain { k, ts })
    }
}

impl Block for Gain {
    fn step(&mut self, u: f64) -> f64 {
        self.k * u
    }
    fn reset(&mut self) {}
    fn ts(&self) -> f64 {
        self.ts
    }
}

/// `y = sum_i sign_i u_i` (signs are +1 or -1).
#[derive(Debug, Clone)]
pub struct Sum {
    signs: Vec<f64>,
    ts: f64,
}

impl Sum {
    /// A summing junction with one sign per input, e.g. `[1.0, -1.0]` for `r - y`.
    pub fn new(signs: &[f64], ts: f64) -> Result<Sum, ControlError> {
        check_ts(ts)?;
        if signs.is_empty() {
            return Err(ControlError::param(
                "signs",
                0.0,
                "a sum needs at least one input",
            ));
        }
        Ok(Sum {
            signs: signs.to_vec(),
            ts,
        })
    }
}

impl MultiBlock for Sum {
    fn n_inputs(&self) -> usize {
        self.signs.len()
    }
    fn n_outputs(&self) -> usize {
        1
    }
    fn step_multi(&mut self, u: &[f64], y: &mut [f64]) {
        y[0] = self.signs.iter().zip(u).map(|(s, x)| s * x).sum();
    }
    fn reset_multi(&mut self) {}
    fn ts_multi(&self) -> f64 {
        self.ts
    }
}

/// `y = clamp(u, lo, hi)`.
#[derive(Debug, Clone)]
pub struct Saturation {
    lo: f64,
    hi: f64,
    ts: f64,
}

impl Saturation {
    /// Limits `lo <= hi` (output units).
    pub fn new(lo: f64, hi: f64, ts: f64) -> Result<Saturation, ControlError> {
        check_ts(ts)?;
        check_limits(lo, hi)?;
        Ok(Saturation { lo, hi, ts })
    }
}

pub(crate) fn check_limits(lo: f64, hi: f64) -> Result<(), ControlError> {
    if lo.is_nan() || hi.is_nan() || lo > hi {
        return Err(ControlError::param(
            "lo",
            lo,
            format!("lower limit must be <= upper limit {hi}"),
        ));
    }
    Ok(())
}

impl Block for Saturation {
    fn step(&mut self, u: f64) -> f64 {
        u.clamp(self.lo, self.hi)
    }
    fn reset(&mut self) {}
    fn ts(&self) -> f64 {
        self.ts
    }
}

/// Slew-rate limiter: `|y[k] - y[k-1]| <= rate * ts`; starts at `y0`.
#[derive(Debug, Clone)]
pub struct RateLimiter {
    rise: f64,
    fall: f64,
    y0: f64,
    y: f64,
    ts: f64,
}

impl RateLimiter {
    /// Rising and falling rates (units/s, both > 0), initial output `y0`.
    pub fn new(rise: f64, fall: f64, y0: f64, ts: f64) -> Result<RateLimiter, ControlError> {
        check_ts(ts)?;
        check_pos("rise", rise)?;
        check_pos("fall", fall)?;
        Ok(RateLimiter {
            rise,
            fall,
            y0,
            y: y0,
            ts,
        })
    }
}

impl Block for RateLimiter {
    fn step(&mut self, u: f64) -> f64 {
        let up = self.y + self.rise * self.ts;
        let down = self.y - self.fall * self.ts;
        self.y = u.clamp(down, up);
        self.y
    }
    fn reset(&mut self) {
        self.y = self.y0;
    }
    fn ts(&self) -> f64 {
        self.ts
    }
}

/// A continuous transfer function `num(s)/den(s)` discretised and realised in state space.
///
/// The realisation is controllable canonical; the state starts at zero (or at the steady state for
/// a constant input via [`TfBlock::initialise_steady`]).
#[derive(Debug, Clone)]
pub struct TfBlock {
    ss: DiscreteSs,
    x: DVector<f64>,
    scratch: DVector<f64>,
}

impl TfBlock {
    /// Discretise `tf` with period `ts` (s) by `method`. The transfer function must be proper.
    pub fn new(tf: &Tf, ts: f64, method: Discretisation) -> Result<TfBlock, ControlError> {
        let ss = tf.discretise(ts, method)?;
        let finite =
            ss.a.iter()
                .chain(ss.b.iter())
                .chain(ss.c.iter())
                .all(|v| v.is_finite());
        if !(finite && ss.d.is_finite()) {
            return Err(ControlError::Numerical {
                what: "discretisation".into(),
                reason: format!(
                    "the discrete coefficients at ts = {ts} s are not finite (a time constant far \
                     below the sample time?)"
                ),
            });
        }
        let n = ss.b.len();
        Ok(TfBlock {
            ss,
            x: DVector::zeros(n),
            scratch: DVector::zeros(n),
        })
    }

    /// Put the state at the equilibrium for a constant input `u` (needs no pole at z = 1).
    pub fn initialise_steady(&mut self, u: f64) -> Result<(), ControlError> {
        let n = self.x.len();
        let m = nalgebra::DMatrix::<f64>::identity(n, n) - &self.ss.a;
        let x = m
            .lu()
            .solve(&(&self.ss.b * u))
            .ok_or_else(|| ControlError::Numerical {
                what: "steady-state initialisation".into(),
                reason: "the block has a pole at z = 1 (integrator)".into(),
            })?;
        self.x.copy_from(&x);
        Ok(())
    }

    /// Output for input `u` without advancing the state.
    pub fn peek(&self, u: f64) -> f64 {
        self.ss.c.dot(&self.x) + self.ss.d * u
    }

    /// Feed-through `Dd` of the discrete realisation.
    pub fn feedthrough(&self) -> f64 {
        self.ss.d
    }

    /// Output from the state only (`Cd x`).
    pub fn state_output(&self) -> f64 {
        self.ss.c.dot(&self.x)
    }

    /// Advance the state with input `u` (after the output was taken with `peek`).
    pub fn advance(&mut self, u: f64) {
        self.scratch.gemv(1.0, &self.ss.a, &self.x, 0.0);
        self.scratch.axpy(u, &self.ss.b, 1.0);
        std::mem::swap(&mut self.x, &mut self.scratch);
    }

    /// The discrete realisation.
    pub fn realisation(&self) -> &DiscreteSs {
        &self.ss
    }
}

impl Block for TfBlock {
    fn step(&mut self, u: f64) -> f64 {
        let y = self.peek(u);
        self.advance(u);
        y
    }
    fn reset(&mut self) {
        self.x.fill(0.0);
    }
    fn ts(&self) -> f64 {
        self.ss.ts
    }
}

/// First-order low-pass `1/(tau s + 1)`, Tustin-discretised (a [`TfBlock`] with a convenience constructor).
pub struct LowPass;

impl LowPass {
    /// Low-pass with time constant `tau` (s) sampled every `ts` (s).
    #[allow(clippy::new_ret_no_self)]
    pub fn new(tau: f64, ts: f64) -> Result<TfBlock, ControlError> {
        check_pos("tau", tau)?;
        TfBlock::new(&Tf::new(&[1.0], &[tau, 1.0])?, ts, Discretisation::Tustin)
    }
}

/// Transport delay of `delay` seconds: `y[k] = u(t_k - delay)`, with linear interpolation between
/// samples when `delay / ts` is not an integer; the output is `initial` until the buffer fills.
#[derive(Debug, Clone)]
pub struct TransportDelay {
    buf: Vec<f64>,
    head: usize,
    n: usize,
    frac: f64,
    initial: f64,
    ts: f64,
}

impl TransportDelay {
    /// Delay (s, >= 0), initial output, sample period (s).
    pub fn new(delay: f64, initial: f64, ts: f64) -> Result<TransportDelay, ControlError> {
        check_ts(ts)?;
        check_nonneg("delay", delay)?;
        let d = delay / ts;
        let mut n = d.floor() as usize;
        let mut frac = d - n as f64;
        if frac > 1.0 - 1e-9 {
            n += 1;
            frac = 0.0;
        } else if frac < 1e-9 {
            frac = 0.0;
        }
        Ok(TransportDelay {
            buf: vec![initial; n + 2],
            head: 0,
            n,
            frac,
            initial,
            ts,
        })
    }
}

impl Block for TransportDelay {
    fn step(&mut self, u: f64) -> f64 {
        let len = self.buf.len();
        self.buf[self.head] = u;
        let at = |k: usize, buf: &Vec<f64>, head: usize| buf[(head + len - k) % len];
        let y0 = at(self.n, &self.buf, self.head);
        let y = if self.frac == 0.0 {
            y0
        } else {
            y0 + self.frac * (at(self.n + 1, &self.buf, self.head) - y0)
        };
        self.head = (self.head + 1) % len;
        y
    }
    fn reset(&mut self) {
        self.buf.fill(self.initial);
        self.head = 0;
    }
    fn ts(&self) -> f64 {
        self.ts
    }
}

/// Integrator `y = y0 + k ∫ u dt` by the trapezoidal rule, clamped to `[lo, hi]` (clamping
/// anti-windup: the state itself never leaves the limits, so it recovers at once when `u` reverses).
#[derive(Debug, Clone)]
pub struct Integrator {
    k: f64,
    lo: f64,
    hi: f64,
    y0: f64,
    y: f64,
    u_prev: f64,
    ts: f64,
}

impl Integrator {
    /// Gain `k` (1/s), limits, initial output `y0` (clamped into the limits), sample period (s).
    pub fn new(k: f64, lo: f64, hi: f64, y0: f64, ts: f64) -> Result<Integrator, ControlError> {
        check_ts(ts)?;
        check_limits(lo, hi)?;
        if !k.is_finite() {
            return Err(ControlError::param("k", k, "must be finite"));
        }
        let y0 = y0.clamp(lo, hi);
        Ok(Integrator {
            k,
            lo,
            hi,
            y0,
            y: y0,
            u_prev: 0.0,
            ts,
        })
    }
}

impl Block for Integrator {
    fn step(&mut self, u: f64) -> f64 {
        self.y = (self.y + self.k * self.ts * 0.5 * (u + self.u_prev)).clamp(self.lo, self.hi);
        self.u_prev = u;
        self.y
    }
    fn reset(&mut self) {
        self.y = self.y0;
        self.u_prev = 0.0;
    }
    fn ts(&self) -> f64 {
        self.ts
    }
}

impl crate::state::Stateful for TfBlock {
    fn save_state(&self, out: &mut Vec<f64>) {
        out.extend(self.x.iter());
    }
    fn load_state(
        &mut self,
        r: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        r.fill(self.x.as_mut_slice())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Continuous step response of 1/(tau s + 1).
    fn lp(t: f64, tau: f64) -> f64 {
        1.0 - (-t / tau).exp()
    }

    #[test]
    fn low_pass_matches_continuous_step_within_stated_tolerance() {
        // Tustin: the error for a step is bounded by ~ ts/(2 tau) of the step (documented in docs/control.md).
        let (tau, ts) = (1e-3, 1e-5);
        let mut b = LowPass::new(tau, ts).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..1000 {
            let y = b.step(1.0);
            worst = worst.max((y - lp(k as f64 * ts, tau)).abs());
        }
        assert!(worst < ts / (2.0 * tau) + 1e-12, "worst {worst}");
        // ZOH of the TF: exact at the samples for a step, one sample later (state-output form).
        let mut z = TfBlock::new(
            &Tf::new(&[1.0], &[tau, 1.0]).unwrap(),
            ts,
            Discretisation::Zoh,
        )
        .unwrap();
        for k in 0..1000 {
            let y = z.step(1.0);
            assert!((y - lp(k as f64 * ts, tau)).abs() < 1e-12, "k {k}");
        }
    }

    #[test]
    fn second_order_tf_block_matches_continuous_step() {
        // wn = 100 rad/s, zeta = 0.3: y(t) = 1 - e^{-z wn t} (cos wd t + z/sqrt(1-z^2) sin wd t)
        let (wn, z) = (100.0f64, 0.3f64);
        let g = Tf::new(&[wn * wn], &[1.0, 2.0 * z * wn, wn * wn]).unwrap();
        let wd = wn * (1.0 - z * z).sqrt();
        let exact = |t: f64| {
            1.0 - (-z * wn * t).exp() * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin())
        };
        let ts = 1e-4;
        let mut b = TfBlock::new(&g, ts, Discretisation::Tustin).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..2000 {
            worst = worst.max((b.step(1.0) - exact(k as f64 * ts)).abs());
        }
        // Tolerance 1 % of the step for wn ts = 0.01.
        assert!(worst < 0.01, "worst {worst}");
    }

    #[test]
    fn integrator_stays_bounded_and_delay_delays() {
        let mut i = Integrator::new(1.0, -1.0, 1.0, 0.0, 1e-3).unwrap();
        for _ in 0..10_000 {
            assert!(i.step(5.0) <= 1.0);
        }
        // Recovers immediately when the input reverses (no wound-up state).
        // (trapezoid: the first reversed sample averages +5 and -5, the second moves down).
        i.step(-5.0);
        let y = i.step(-5.0);
        assert!(y < 1.0 - 4.0e-3, "{y}");
        let mut d = TransportDelay::new(3e-3, 0.0, 1e-3).unwrap();
        let out: Vec<f64> = (0..6).map(|k| d.step(k as f64 + 1.0)).collect();
        assert_eq!(out, vec![0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
        let mut h = TransportDelay::new(1.5e-3, 0.0, 1e-3).unwrap();
        let out: Vec<f64> = (0..4).map(|k| h.step(k as f64)).collect();
        assert!(
            (out[2] - 0.5).abs() < 1e-12 && (out[3] - 1.5).abs() < 1e-12,
            "{out:?}"
        );
        let mut r = RateLimiter::new(1000.0, 1000.0, 0.0, 1e-3).unwrap();
        assert_eq!(r.step(5.0), 1.0);
        assert!(Saturation::new(1.0, -1.0, 1e-3).is_err());
    }
}
