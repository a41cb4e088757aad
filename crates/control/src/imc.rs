//! Internal model control (IMC) from a rational plant with optional dead time: factorisation into
//! invertible and non-invertible parts, the IMC controller `q(s)`, the equivalent feedback controller
//! `Gc = q / (1 - q G)` with its exact PID form when it exists, and the discrete IMC block.
//!
//! Factorisation (simple, Morari-Zafiriou): `G(s) = G+(s) G-(s)` with
//! `G+(s) = e^{-θ s} Π_j (1 - s/z_j)` over the zeros with `Re z_j >= 0`, so `G+(0) = 1`;
//! `q(s) = G-(s)^{-1} / (λ s + 1)^n`, and the nominal closed loop is `T = G+ / (λ s + 1)^n`.

use crate::block::Block;
use crate::blocks::{check_limits, TfBlock, TransportDelay};
use crate::error::{check_nonneg, check_pos, check_ts};
use crate::poly::Poly;
use crate::tf::{Discretisation, Tf};
use crate::ControlError;
use nalgebra::Complex;

/// Highest IMC filter order n and plant denominator degree: the analysis finds the roots of the closed
/// loop (degree about n + deg G), and the eigenvalue iteration has no bound beyond that size.
pub const MAX_FILTER_ORDER: usize = 20;

/// The ideal-PID-times-filter form `Gc = kc (1 + 1/(ti s) + td s) / (tf s + 1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidEquivalent {
    /// Controller gain.
    pub kc: f64,
    /// Integral time (s).
    pub ti: f64,
    /// Derivative time (s); 0 for a PI.
    pub td: f64,
    /// Filter time constant (s); 0 for none.
    pub tf: f64,
}

impl PidEquivalent {
    /// Recognise `num/den` as an ideal PID times a first-order filter: `den = s (a1 s + a0)` with
    /// `a0 != 0`, `deg num <= 2`, `num(0) != 0` and a non-zero `s` coefficient. `None` otherwise.
    pub fn from_tf(gc: &Tf) -> Option<PidEquivalent> {
        let q = gc.den.div_s(1e-12)?;
        if q.degree() > 1 || gc.num.degree() > 2 || gc.num.is_zero() {
            return None;
        }
        let qc = q.coeffs();
        let (a1, a0) = if qc.len() == 2 {
            (qc[0], qc[1])
        } else {
            (0.0, qc[0])
        };
        let mut b = [0.0; 3];
        let nc = gc.num.coeffs();
        b[3 - nc.len()..].copy_from_slice(nc);
        let (b2, b1, b0) = (b[0], b[1], b[2]);
        if a0 == 0.0 || b0 == 0.0 || b1 == 0.0 {
            return None;
        }
        Some(PidEquivalent {
            kc: b1 / a0,
            ti: b1 / b0,
            td: b2 / b1,
            tf: a1 / a0,
        })
    }

    /// The transfer function `kc (ti td s^2 + ti s + 1) / (ti s (tf s + 1))`.
    pub fn tf(&self) -> Tf {
        let num = Poly::from_vec(vec![
            self.kc * self.ti * self.td,
            self.kc * self.ti,
            self.kc,
        ]);
        let den = Poly::from_vec(vec![self.ti * self.tf, self.ti, 0.0]);
        Tf { num, den }
    }
}

/// An IMC design (see the module docs for the equations).
#[derive(Debug, Clone)]
pub struct ImcDesign {
    /// The plant's rational part `G(s)`.
    pub plant: Tf,
    /// Plant dead time θ (s).
    pub delay: f64,
    /// Filter time constant λ (s).
    pub lambda: f64,
    /// Filter order n.
    pub order: usize,
    /// The polynomial non-invertible factor `Π (1 - s/z_j)` (equal to 1 without RHP zeros).
    pub p_plus: Poly,
    /// Invertible part `G-(s)` (rational part only).
    pub g_minus: Tf,
    /// IMC controller `q(s) = G-^{-1}(s) / (λ s + 1)^n`.
    pub q: Tf,
    /// Equivalent feedback controller `Gc = q/(1 - q G)`; `None` with dead time (not rational).
    pub gc: Option<Tf>,
    /// `Gc` as an ideal PID times a first-order filter, when exact.
    pub pid: Option<PidEquivalent>,
}

impl ImcDesign {
    /// Design from the plant `G(s) e^{-delay s}`, λ (s) and an optional filter order (default: the
    /// smallest order that makes `q` proper, at least 1).
    pub fn new(
        plant: &Tf,
        delay: f64,
        lambda: f64,
        order: Option<usize>,
    ) -> Result<ImcDesign, ControlError> {
        check_pos("lambda", lambda)?;
        check_nonneg("delay", delay)?;
        if !plant.is_proper() {
            return Err(ControlError::tf(
                "plant",
                format!(
                    "is not proper (numerator degree {} > denominator degree {}); IMC needs a proper plant",
                    plant.num.degree(),
                    plant.den.degree()
                ),
            ));
        }
        if plant.num.is_zero() {
            return Err(ControlError::tf("plant", "numerator is zero"));
        }
        if plant.den.degree() > MAX_FILTER_ORDER {
            return Err(ControlError::param(
                "order",
                plant.den.degree() as f64,
                format!(
                    "the filter order and the plant's degree must be at most {MAX_FILTER_ORDER} \
                     (the closed loop's roots are computed)"
                ),
            ));
        }
        for p in plant.poles()? {
            if p.re >= -1e-12 * p.norm().max(1.0) {
                return Err(ControlError::UnstablePlant {
                    re: p.re,
                    im: p.im,
                    method: "IMC".into(),
                });
            }
        }
        if plant.num.at_zero() == 0.0 {
            return Err(ControlError::tf(
                "plant",
                "has a zero at s = 0; IMC cannot give offset-free tracking",
            ));
        }
        let zeros = plant.zeros()?;
        let scale = zeros.iter().fold(1.0f64, |m, z| m.max(z.norm()));
        let (bad, good): (Vec<Complex<f64>>, Vec<Complex<f64>>) = zeros
            .iter()
            .partition(|z| z.re >= -1e-9 * scale.max(z.norm()));
        let (p_plus, n_minus) = if bad.is_empty() {
            (Poly::constant(1.0), plant.num.clone())
        } else {
            // Π(1 - s/z) = Π(-1/z) * Π(s - z)
            let k: Complex<f64> = bad
                .iter()
                .fold(Complex::new(1.0, 0.0), |acc, z| acc * (-1.0 / z));
            let p_plus = Poly::from_roots(&bad).scale(k.re);
            let n_minus = Poly::from_roots(&good).scale(plant.num.leading() / k.re);
            (p_plus, n_minus)
        };
        let rel = plant.den.degree() as i64 - n_minus.degree() as i64;
        let need = rel.max(1) as usize;
        let n = order.unwrap_or(need);
        if n > MAX_FILTER_ORDER || plant.den.degree() > MAX_FILTER_ORDER {
            return Err(ControlError::param(
                "order",
                n as f64,
                format!(
                    "the filter order and the plant's degree must be at most {MAX_FILTER_ORDER} \
                     (the closed loop's roots are computed)"
                ),
            ));
        }
        if n < need {
            return Err(ControlError::param(
                "order",
                n as f64,
                format!("filter order must be >= {need} (relative degree of G-) for a proper q(s)"),
            ));
        }
        let fd = Poly::from_vec(vec![lambda, 1.0]).pow(n);
        let g_minus = Tf {
            num: n_minus.clone(),
            den: plant.den.clone(),
        };
        let q = Tf {
            num: plant.den.clone(),
            den: n_minus.mul(&fd),
        };
        let (gc, pid) = if delay == 0.0 {
            // Gc = D / (N- (Fd - P+)), Fd(0) = P+(0) = 1, so (Fd - P+) = s R(s) exactly.
            let diff = fd.sub(&p_plus);
            let mut c = diff.coeffs().to_vec();
            c.pop();
            let r = Poly::from_vec(c);
            let den = n_minus.mul(&r).mul(&Poly::from_vec(vec![1.0, 0.0]));
            let gc = Tf {
                num: plant.den.clone(),
                den,
            };
            let pid = PidEquivalent::from_tf(&gc);
            (Some(gc), pid)
        } else {
            (None, None)
        };
        Ok(ImcDesign {
            plant: plant.clone(),
            delay,
            lambda,
            order: n,
            p_plus,
            g_minus,
            q,
            gc,
            pid,
        })
    }

    /// The nominal complementary sensitivity's rational part `T(s) = G+ / (λ s + 1)^n`
    /// (the full `T` is this times `e^{-delay s}`).
    pub fn closed_loop(&self) -> Tf {
        Tf {
            num: self.p_plus.clone(),
            den: Poly::from_vec(vec![self.lambda, 1.0]).pow(self.order),
        }
    }

    /// Loop transfer `L(jw) = Gc G = T/(1 - T)` at `w` (rad/s), dead time included exactly.
    pub fn loop_freq(&self, w: f64) -> Complex<f64> {
        let t = self.closed_loop().freq(w) * Complex::new(0.0, -w * self.delay).exp();
        t / (Complex::new(1.0, 0.0) - t)
    }
}

/// Which realisation a discrete IMC controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ImcStructure {
    /// `u = q (e + G_model u)`: internal model in parallel with the plant (handles dead time).
    #[default]
    Imc,
    /// The equivalent feedback controller `Gc = q/(1 - q G)` as one transfer-function block.
    Feedback,
}

/// A discrete IMC controller; input = error `e = r - y`, output = actuator command `u`.
///
/// In the IMC structure, `q` is discretised by `method` (default Tustin), the internal model by
/// zero-order hold (exact for the held actuator signal) followed by a transport delay; the model is
/// driven by the limited command, which gives anti-windup for free.
pub struct ImcBlock {
    inner: ImcInner,
    u_min: f64,
    u_max: f64,
    ts: f64,
}

enum ImcInner {
    Imc {
        q: Box<TfBlock>,
        model: Box<TfBlock>,
        delay: TransportDelay,
        zero_delay: bool,
    },
    Feedback(Box<TfBlock>),
}

impl ImcBlock {
    /// Build from a design with sample period `ts` (s), realisation and limits on `u`.
    pub fn new(
        d: &ImcDesign,
        ts: f64,
        structure: ImcStructure,
        method: Discretisation,
        u_min: f64,
        u_max: f64,
    ) -> Result<ImcBlock, ControlError> {
        check_ts(ts)?;
        check_limits(u_min, u_max)?;
        let inner = match structure {
            ImcStructure::Imc => ImcInner::Imc {
                q: Box::new(TfBlock::new(&d.q, ts, method)?),
                model: Box::new(TfBlock::new(&d.plant, ts, Discretisation::Zoh)?),
                delay: TransportDelay::new(d.delay, 0.0, ts)?,
                zero_delay: d.delay == 0.0,
            },
            ImcStructure::Feedback => {
                let gc = d.gc.as_ref().ok_or_else(|| ControlError::param(
                    "delay",
                    d.delay,
                    "the feedback form Gc = q/(1-qG) is not rational with dead time; use structure = \"imc\"",
                ))?;
                ImcInner::Feedback(Box::new(TfBlock::new(gc, ts, method)?))
            }
        };
        Ok(ImcBlock {
            inner,
            u_min,
            u_max,
            ts,
        })
    }
}

impl Block for ImcBlock {
    fn step(&mut self, e: f64) -> f64 {
        let (lo, hi) = (self.u_min, self.u_max);
        match &mut self.inner {
            ImcInner::Feedback(b) => b.step(e).clamp(lo, hi),
            ImcInner::Imc {
                q,
                model,
                delay,
                zero_delay,
            } => {
                // y_m = Cm xm + Dm w, w = u delayed; u = Cq xq + Dq (e + y_m).
                if *zero_delay {
                    let dm = model.feedthrough();
                    let dq = q.feedthrough();
                    let ym0 = model.state_output();
                    let u = ((q.state_output() + dq * (e + ym0)) / (1.0 - dq * dm)).clamp(lo, hi);
                    let ym = ym0 + dm * u;
                    q.advance(e + ym);
                    model.advance(u);
                    u
                } else {
                    // With dead time >= one sample the model output does not depend on u[k].
                    let ym = model.state_output();
                    let u = q.step(e + ym).clamp(lo, hi);
                    let w = delay.step(u);
                    model.advance(w);
                    u
                }
            }
        }
    }

    fn reset(&mut self) {
        match &mut self.inner {
            ImcInner::Feedback(b) => b.reset(),
            ImcInner::Imc {
                q, model, delay, ..
            } => {
                q.reset();
                model.reset();
                delay.reset();
            }
        }
    }

    fn ts(&self) -> f64 {
        self.ts
    }
}

/// The thesis's LC output filter as a plant: `G(s) = (1/LC) / (s^2 + (R/L) s + 1/LC)`
/// (L in H, R in ohm in series with L, C in F).
pub fn lc_filter_plant(l: f64, r: f64, c: f64) -> Result<Tf, ControlError> {
    check_pos("L", l)?;
    check_nonneg("R", r)?;
    check_pos("C", c)?;
    Tf::new(&[1.0 / (l * c)], &[1.0, r / l, 1.0 / (l * c)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lc_filter_natural_frequency_and_damping() {
        // Thesis: L = 3 mH, R = 1 ohm, C = 20 uF; "zeta = 0.04 and wn = 4082.4 rad/s".
        let g = lc_filter_plant(3e-3, 1.0, 20e-6).unwrap();
        let p = g.poles().unwrap();
        let wn = p[0].norm();
        let zeta = -p[0].re / wn;
        assert!((wn - 4082.4829).abs() < 1e-3, "wn {wn}");
        assert!((zeta - 0.0408248).abs() < 1e-6, "zeta {zeta}");
        // 2 zeta wn = R/L and wn^2 = 1/LC exactly.
        assert!((2.0 * zeta * wn - 1.0 / 3e-3).abs() < 1e-9);
        assert!((g.dc_gain() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn lc_filter_design_is_pid_with_filter() {
        let g = lc_filter_plant(3e-3, 1.0, 20e-6).unwrap();
        for lambda in [1e-4, 1e-3] {
            let d = ImcDesign::new(&g, 0.0, lambda, None).unwrap();
            assert_eq!(d.order, 2);
            let p = d.pid.unwrap();
            // kc = RC/(2 λ), ti = RC, td = L/R, tf = λ/2 (derived in docs/control.md).
            let (rc, lr) = (1.0 * 20e-6, 3e-3 / 1.0);
            assert!((p.kc - rc / (2.0 * lambda)).abs() < 1e-12 * p.kc);
            assert!((p.ti - rc).abs() < 1e-15);
            assert!((p.td - lr).abs() < 1e-12);
            assert!((p.tf - lambda / 2.0).abs() < 1e-15);
            // Gc G = 1/(λ s (λ s + 2)) on a few frequencies.
            let gc = d.gc.as_ref().unwrap();
            for w in [10.0, 3e3, 1e5] {
                let l = gc.freq(w) * g.freq(w);
                let s = Complex::new(0.0, w);
                let expect = 1.0 / (lambda * s * (lambda * s + 2.0));
                assert!((l - expect).norm() < 1e-9 * expect.norm());
                assert!((d.loop_freq(w) - expect).norm() < 1e-9 * expect.norm());
            }
        }
    }

    #[test]
    fn rhp_zero_goes_to_g_plus() {
        // G = (1 - 2 s)/((s+1)(3 s+1)): G+ = 1 - 2 s, T = (1 - 2 s)/(λ s + 1)^2... order 1 suffices? no:
        // G- = 1/((s+1)(3s+1)) has relative degree 2.
        let g = Tf::new(&[-2.0, 1.0], &[3.0, 4.0, 1.0]).unwrap();
        let d = ImcDesign::new(&g, 0.0, 0.5, None).unwrap();
        assert_eq!(d.order, 2);
        assert!((d.p_plus.eval(0.0) - 1.0).abs() < 1e-12);
        assert!((d.p_plus.eval(0.5)).abs() < 1e-12);
        for w in [0.1, 1.0, 10.0] {
            let gg = d.p_plus.eval_c(Complex::new(0.0, w)) * d.g_minus.freq(w);
            assert!((gg - g.freq(w)).norm() < 1e-12);
        }
        assert!(ImcDesign::new(&g, 0.0, 0.5, Some(1)).is_err());
        assert!(ImcDesign::new(&g, 0.0, 0.0, None).is_err());
        assert!(ImcDesign::new(&Tf::new(&[1.0], &[1.0, -1.0]).unwrap(), 0.0, 1.0, None).is_err());
        assert!(ImcDesign::new(
            &Tf::new(&[1.0, 0.0, 1.0], &[1.0, 1.0]).unwrap(),
            0.0,
            1.0,
            None
        )
        .is_err());
    }

    #[test]
    fn discrete_imc_loop_tracks_like_the_filter() {
        // Close the loop on the exact ZOH plant: y should follow 1/(λ s + 1)^2 (delayed for dead time).
        let g = Tf::new(&[2.0], &[5.0, 1.0]).unwrap();
        for (delay, structure) in [
            (0.0, ImcStructure::Imc),
            (0.0, ImcStructure::Feedback),
            (0.5, ImcStructure::Imc),
        ] {
            let lambda = 1.0;
            let d = ImcDesign::new(&g, delay, lambda, Some(2)).unwrap();
            let ts = 1e-3;
            let mut c = ImcBlock::new(
                &d,
                ts,
                structure,
                Discretisation::Tustin,
                f64::NEG_INFINITY,
                f64::INFINITY,
            )
            .unwrap();
            let mut plant = TfBlock::new(&g, ts, Discretisation::Zoh).unwrap();
            let mut dl = TransportDelay::new(delay, 0.0, ts).unwrap();
            let mut worst: f64 = 0.0;
            let mut y = 0.0;
            for k in 0..10_000 {
                let t = k as f64 * ts;
                let u = c.step(1.0 - y);
                // The plant output at t_{k+1} from u held on [t_k, t_{k+1}).
                y = plant.step(dl.step(u));
                let _ = y;
                y = plant.state_output();
                let tt = t + ts - delay;
                let expect = if tt <= 0.0 {
                    0.0
                } else {
                    1.0 - (1.0 + tt / lambda) * (-tt / lambda).exp()
                };
                worst = worst.max((y - expect).abs());
            }
            assert!(worst < 5e-3, "{structure:?} delay {delay}: worst {worst}");
        }
    }
}
