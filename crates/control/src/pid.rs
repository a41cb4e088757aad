//! PI and PID controllers: parallel or ideal form, filtered derivative, output limits, clamping
//! anti-windup and bumpless enable/disable.
//!
//! Continuous law (parallel form): `u = kp e + ki ∫e dt + kd s/(tf s + 1) e`; the ideal form
//! `kc (1 + 1/(ti s) + td s/(tf s + 1))` maps to `kp = kc, ki = kc/ti, kd = kc td`.
//! Discretisation: trapezoidal integral, Tustin derivative filter (backward difference when `tf = 0`).

use crate::block::Block;
use crate::blocks::check_limits;
use crate::error::{check_nonneg, check_ts};
use crate::ControlError;
use serde::{Deserialize, Serialize};

/// PID gains in either form (serde: `form = "parallel"` or `form = "ideal"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "form", rename_all = "kebab-case", deny_unknown_fields)]
pub enum PidGains {
    /// `kp + ki/s + kd s`.
    Parallel {
        /// Proportional gain.
        kp: f64,
        /// Integral gain (1/s).
        #[serde(default)]
        ki: f64,
        /// Derivative gain (s).
        #[serde(default)]
        kd: f64,
    },
    /// `kc (1 + 1/(ti s) + td s)`; `ti = inf` (or omitted) means no integral action.
    Ideal {
        /// Controller gain.
        kc: f64,
        /// Integral time (s).
        #[serde(default = "inf")]
        ti: f64,
        /// Derivative time (s).
        #[serde(default)]
        td: f64,
    },
}

fn inf() -> f64 {
    f64::INFINITY
}

impl PidGains {
    /// `(kp, ki, kd)` of the parallel form.
    pub fn parallel(&self) -> Result<(f64, f64, f64), ControlError> {
        let (kp, ki, kd) = match *self {
            PidGains::Parallel { kp, ki, kd } => (kp, ki, kd),
            PidGains::Ideal { kc, ti, td } => {
                if ti.is_nan() || ti <= 0.0 {
                    return Err(ControlError::param(
                        "ti",
                        ti,
                        "integral time must be > 0 s (inf: none)",
                    ));
                }
                check_nonneg("td", td)?;
                (kc, if ti.is_infinite() { 0.0 } else { kc / ti }, kc * td)
            }
        };
        for (n, v) in [("kp", kp), ("ki", ki), ("kd", kd)] {
            if !v.is_finite() {
                return Err(ControlError::param(n, v, "must be finite"));
            }
        }
        Ok((kp, ki, kd))
    }
}

/// Options of a [`Pid`] beyond its gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidOptions {
    /// Derivative filter time constant (s); 0 = unfiltered (backward difference).
    #[serde(default)]
    pub tf: f64,
    /// Lower output limit.
    #[serde(default = "neg_inf")]
    pub u_min: f64,
    /// Upper output limit.
    #[serde(default = "inf")]
    pub u_max: f64,
    /// Initial integral state (output units).
    #[serde(default)]
    pub i0: f64,
}

fn neg_inf() -> f64 {
    f64::NEG_INFINITY
}

impl Default for PidOptions {
    fn default() -> Self {
        PidOptions {
            tf: 0.0,
            u_min: f64::NEG_INFINITY,
            u_max: f64::INFINITY,
            i0: 0.0,
        }
    }
}

/// How a [`Pid`] keeps its integral from winding up at the output limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AntiWindup {
    /// Conditional integration (default): the integral stops while the unlimited output is beyond a
    /// limit and the error drives it further; the integral itself stays inside the limits.
    #[default]
    Conditional,
    /// Integral clamping to the limits of the output: after each step the integral is clamped so that
    /// `p + i + d` lies inside the limits, so the output leaves a limit as soon as the error reverses.
    ClampToOutput,
}

/// A discrete PID controller; input = error `e = r - y`, output = actuator command `u`.
#[derive(Debug, Clone)]
pub struct Pid {
    kp: f64,
    ki: f64,
    kd: f64,
    opt: PidOptions,
    ts: f64,
    anti_windup: AntiWindup,
    // state
    i: f64,
    d: f64,
    e_prev: f64,
    enabled: bool,
    manual: f64,
    last_u: f64,
}

impl Pid {
    /// Build a PID with gains, options and sample period `ts` (s).
    pub fn new(gains: PidGains, opt: PidOptions, ts: f64) -> Result<Pid, ControlError> {
        check_ts(ts)?;
        let (kp, ki, kd) = gains.parallel()?;
        check_nonneg("tf", opt.tf)?;
        check_limits(opt.u_min, opt.u_max)?;
        let i0 = opt.i0.clamp(opt.u_min, opt.u_max);
        Ok(Pid {
            kp,
            ki,
            kd,
            opt,
            ts,
            anti_windup: AntiWindup::Conditional,
            i: i0,
            d: 0.0,
            e_prev: 0.0,
            enabled: true,
            manual: 0.0,
            last_u: 0.0,
        })
    }

    /// A PI controller `kp + ki/s` with output limits.
    pub fn pi(kp: f64, ki: f64, u_min: f64, u_max: f64, ts: f64) -> Result<Pid, ControlError> {
        Pid::new(
            PidGains::Parallel { kp, ki, kd: 0.0 },
            PidOptions {
                u_min,
                u_max,
                ..Default::default()
            },
            ts,
        )
    }

    /// The same controller with another anti-windup method.
    pub fn with_anti_windup(mut self, a: AntiWindup) -> Pid {
        self.anti_windup = a;
        self
    }

    /// Integral state (output units).
    pub fn integral(&self) -> f64 {
        self.i
    }

    /// Enable or disable. While disabled the output is the manual value (see [`Pid::set_manual`]) and
    /// the integral tracks it, so that enabling is bumpless (the output continues from the manual value).
    pub fn set_enabled(&mut self, on: bool) {
        if !on && self.enabled {
            self.manual = self.last_u;
        }
        self.enabled = on;
    }

    /// The output while disabled.
    pub fn set_manual(&mut self, u: f64) {
        self.manual = u.clamp(self.opt.u_min, self.opt.u_max);
    }

    /// Whether the controller is in automatic mode.
    pub fn is_enabled(&self) -> bool {
        self.enabled
    }

    /// Bumpless start on an error step: set the state as if the error had been 0 and had just stepped
    /// to `e`, with the output for it equal to `u` (clamped to the limits). The filtered derivative holds
    /// its instantaneous step response `kd e / tf` (0 without a filter), the integral the rest of `u`;
    /// the next [`Block::step`] with the same `e` continues from `u` by one integration step.
    pub fn preload(&mut self, u: f64, e: f64) {
        let u = u.clamp(self.opt.u_min, self.opt.u_max);
        self.d = if self.opt.tf > 0.0 {
            self.kd * e / self.opt.tf
        } else {
            0.0
        };
        self.e_prev = e;
        self.i = u - self.kp * e - self.d;
        self.enabled = true;
        self.last_u = u;
    }
}

impl Block for Pid {
    fn step(&mut self, e: f64) -> f64 {
        let (ts, tf) = (self.ts, self.opt.tf);
        let de = e - self.e_prev;
        self.d = if tf > 0.0 {
            ((2.0 * tf - ts) * self.d + 2.0 * self.kd * de) / (2.0 * tf + ts)
        } else {
            self.kd * de / ts
        };
        let p = self.kp * e;
        let u = if self.enabled {
            let cand = self.i + self.ki * ts * 0.5 * (e + self.e_prev);
            let u_un = p + cand + self.d;
            if self.anti_windup == AntiWindup::ClampToOutput {
                let rest = p + self.d;
                self.i = cand.clamp(self.opt.u_min - rest, self.opt.u_max - rest);
                let u = (self.i + rest).clamp(self.opt.u_min, self.opt.u_max);
                self.e_prev = e;
                self.last_u = u;
                return u;
            }
            // Clamping anti-windup: do not integrate further into a saturated direction.
            let winding = (u_un > self.opt.u_max && e * self.ki > 0.0)
                || (u_un < self.opt.u_min && e * self.ki < 0.0);
            if !winding {
                self.i = cand.clamp(self.opt.u_min, self.opt.u_max);
            }
            (p + self.i + self.d).clamp(self.opt.u_min, self.opt.u_max)
        } else {
            // Tracking: choose the integral so that P + I + D equals the manual output.
            self.i = (self.manual - p - self.d).clamp(self.opt.u_min, self.opt.u_max);
            self.manual
        };
        self.e_prev = e;
        self.last_u = u;
        u
    }

    fn reset(&mut self) {
        self.i = self.opt.i0.clamp(self.opt.u_min, self.opt.u_max);
        self.d = 0.0;
        self.e_prev = 0.0;
        self.enabled = true;
        self.manual = 0.0;
        self.last_u = 0.0;
    }

    fn ts(&self) -> f64 {
        self.ts
    }
}

impl crate::state::Stateful for Pid {
    fn save_state(&self, out: &mut Vec<f64>) {
        out.extend([
            self.i,
            self.d,
            self.e_prev,
            self.enabled as u8 as f64,
            self.manual,
            self.last_u,
        ]);
    }
    fn load_state(
        &mut self,
        r: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        self.i = r.f64()?;
        self.d = r.f64()?;
        self.e_prev = r.f64()?;
        self.enabled = r.bool()?;
        self.manual = r.f64()?;
        self.last_u = r.f64()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pi_open_loop_step_is_a_ramp() {
        // u(t) = kp + ki t for a unit error step; trapezoid integral is exact for a ramp after k = 1.
        let ts = 1e-3;
        let mut c = Pid::pi(2.0, 50.0, f64::NEG_INFINITY, f64::INFINITY, ts).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..1000 {
            let u = c.step(1.0);
            let t = k as f64 * ts;
            worst = worst.max((u - (2.0 + 50.0 * t)).abs());
        }
        // The first sample integrates half a step (trapezoid with e[-1] = 0): error ki ts / 2.
        assert!(worst <= 50.0 * ts * 0.5 + 1e-12, "worst {worst}");
    }

    #[test]
    fn filtered_derivative_matches_continuous() {
        // kd s/(tf s + 1) on a unit step: (kd/tf) e^{-t/tf}; compare the integral (area = kd).
        let (ts, tf, kd) = (1e-5, 1e-3, 0.5);
        let g = PidGains::Parallel {
            kp: 0.0,
            ki: 0.0,
            kd,
        };
        let mut c = Pid::new(
            g,
            PidOptions {
                tf,
                ..Default::default()
            },
            ts,
        )
        .unwrap();
        let mut area = 0.0;
        let mut worst: f64 = 0.0;
        for k in 0..20_000 {
            let u = c.step(1.0);
            area += u * ts;
            if k > 0 {
                worst = worst.max((u - kd / tf * (-(k as f64) * ts / tf).exp()).abs());
            }
        }
        assert!((area - kd).abs() < 1e-2 * kd, "area {area}");
        assert!(worst < 0.01 * kd / tf, "worst {worst}");
    }

    #[test]
    fn anti_windup_keeps_integrator_bounded_and_recovers() {
        let ts = 1e-3;
        let mut c = Pid::pi(1.0, 100.0, -1.0, 1.0, ts).unwrap();
        for _ in 0..10_000 {
            let u = c.step(10.0);
            assert!(u <= 1.0);
            assert!(c.integral() <= 1.0);
        }
        // With anti-windup, reversing the error leaves saturation within a few samples.
        let mut k_leave = None;
        for k in 0..1000 {
            if c.step(-0.5) < 1.0 {
                k_leave = Some(k);
                break;
            }
        }
        assert!(k_leave.unwrap() < 5, "{k_leave:?}");
    }

    #[test]
    fn clamp_to_output_leaves_the_limit_when_the_error_reverses() {
        let ts = 1e-3;
        let mut c = Pid::pi(1.0, 100.0, -1.0, 1.0, ts)
            .unwrap()
            .with_anti_windup(AntiWindup::ClampToOutput);
        for _ in 0..1000 {
            assert!(c.step(0.5) <= 1.0);
        }
        // p + i = 1 exactly at the limit: i = 0.5
        assert!((c.integral() - 0.5).abs() < 1e-12, "{}", c.integral());
        // the first step with a negative error is below the limit: p drops at once
        let u = c.step(-0.2);
        assert!(
            (u - (-0.2 + 0.5 + 100.0 * ts * 0.5 * (0.5 - 0.2))).abs() < 1e-12,
            "{u}"
        );
    }

    #[test]
    fn bumpless_enable() {
        let ts = 1e-3;
        let mut c = Pid::pi(1.0, 10.0, -10.0, 10.0, ts).unwrap();
        c.set_enabled(false);
        c.set_manual(3.0);
        for _ in 0..100 {
            assert_eq!(c.step(0.7), 3.0);
        }
        c.set_enabled(true);
        let u = c.step(0.7);
        // Continues from the manual value (plus one sample of integral action).
        assert!((u - 3.0).abs() < 10.0 * 0.7 * ts + 1e-12, "u {u}");
    }

    #[test]
    fn preload_starts_from_the_given_output() {
        let ts = 1e-4;
        // PI: the first step after the preload is u + ki ts e
        let mut c = Pid::pi(0.5, 100.0, -1.0, 1.0, ts).unwrap();
        c.preload(0.3, 0.2);
        assert!((c.step(0.2) - (0.3 + 100.0 * ts * 0.2)).abs() < 1e-12);
        // with a filtered derivative the output at the preload is u, and the derivative term then
        // decays as the continuous one does after an error step (kd e / tf e^(-t / tf))
        let (kp, ki, kd, tf) = (1.0, 10.0, 0.02, 1e-2);
        let mut c = Pid::new(
            PidGains::Parallel { kp, ki, kd },
            PidOptions {
                tf,
                ..Default::default()
            },
            ts,
        )
        .unwrap();
        let (u0, e) = (2.0, 0.5);
        c.preload(u0, e);
        let mut worst: f64 = 0.0;
        for k in 1..=1000 {
            let t = k as f64 * ts;
            let y = c.step(e);
            let expect = u0 + ki * e * t - kd * e / tf * (1.0 - (-t / tf).exp());
            worst = worst.max((y - expect).abs());
        }
        assert!(worst < 1e-4, "worst {worst}");
    }

    #[test]
    fn ideal_form_maps_to_parallel() {
        let g = PidGains::Ideal {
            kc: 2.0,
            ti: 4.0,
            td: 0.5,
        };
        assert_eq!(g.parallel().unwrap(), (2.0, 0.5, 1.0));
        assert!(PidGains::Ideal {
            kc: 1.0,
            ti: 0.0,
            td: 0.0
        }
        .parallel()
        .is_err());
    }
}
