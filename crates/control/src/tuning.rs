//! Tuning rules for a first-order-plus-dead-time (FOPDT) model `K e^{-θ s}/(τ s + 1)`:
//! IMC-PID (Rivera, Morari and Skogestad 1986, first-order Padé `e^{-θ s} ≈ (1 - θs/2)/(1 + θs/2)`)
//! in PI, PID and PID-with-filter forms, and Cohen-Coon PI/PID.

use crate::error::{check_nonneg, check_pos};
use crate::poly::Poly;
use crate::tf::Tf;
use crate::ControlError;
use serde::{Deserialize, Serialize};

/// IMC-PID controller form.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImcPidForm {
    /// `kc = (2τ+θ)/(2Kλ)`, `ti = τ + θ/2` (Rivera's "improved PI"; λ > 1.7 θ recommended).
    Pi,
    /// `kc = (2τ+θ)/(K(2λ+θ))`, `ti = τ + θ/2`, `td = τθ/(2τ+θ)` (λ > 0.8 θ recommended).
    Pid,
    /// `kc = (2τ+θ)/(2K(λ+θ))`, `ti = τ + θ/2`, `td = τθ/(2τ+θ)`, `tf = λθ/(2(λ+θ))` (λ > 0.25 θ).
    PidFilter,
}

/// Cohen-Coon controller form.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CohenCoonForm {
    /// PI.
    Pi,
    /// PID (ideal form).
    Pid,
}

/// Ideal-form tuning `kc (1 + 1/(ti s) + td s)/(tf s + 1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tuning {
    /// Controller gain (1/K units).
    pub kc: f64,
    /// Integral time (s).
    pub ti: f64,
    /// Derivative time (s); 0 for PI.
    pub td: f64,
    /// Derivative/lag filter time constant (s); 0 for none.
    pub tf: f64,
}

impl Tuning {
    /// The controller `kc (ti td s^2 + ti s + 1) / (ti s (tf s + 1))` (improper for an unfiltered PID).
    pub fn controller_tf(&self) -> Tf {
        let num = Poly::from_vec(vec![
            self.kc * self.ti * self.td,
            self.kc * self.ti,
            self.kc,
        ]);
        let den = Poly::from_vec(vec![self.ti * self.tf, self.ti, 0.0]);
        Tf { num, den }
    }

    /// Parallel gains `(kp, ki, kd)` (ki in 1/s, kd in s), ignoring the filter.
    pub fn parallel(&self) -> (f64, f64, f64) {
        (self.kc, self.kc / self.ti, self.kc * self.td)
    }
}

fn check_fopdt(k: f64, tau: f64, theta: f64) -> Result<(), ControlError> {
    if !k.is_finite() || k == 0.0 {
        return Err(ControlError::param(
            "k",
            k,
            "process gain must be finite and non-zero",
        ));
    }
    check_pos("tau", tau)?;
    check_nonneg("theta", theta)
}

/// The FOPDT rational part `K/(τ s + 1)` (the dead time is kept separately, exactly).
pub fn fopdt(k: f64, tau: f64) -> Result<Tf, ControlError> {
    check_fopdt(k, tau, 0.0)?;
    Tf::new(&[k], &[tau, 1.0])
}

/// IMC-PID tuning for `K e^{-θ s}/(τ s + 1)` with filter time constant `lambda` (s).
pub fn imc_pid(
    k: f64,
    tau: f64,
    theta: f64,
    lambda: f64,
    form: ImcPidForm,
) -> Result<Tuning, ControlError> {
    check_fopdt(k, tau, theta)?;
    check_pos("lambda", lambda)?;
    let ti = tau + theta / 2.0;
    let td = tau * theta / (2.0 * tau + theta);
    Ok(match form {
        ImcPidForm::Pi => Tuning {
            kc: (2.0 * tau + theta) / (2.0 * k * lambda),
            ti,
            td: 0.0,
            tf: 0.0,
        },
        ImcPidForm::Pid => Tuning {
            kc: (2.0 * tau + theta) / (k * (2.0 * lambda + theta)),
            ti,
            td,
            tf: 0.0,
        },
        ImcPidForm::PidFilter => Tuning {
            kc: (2.0 * tau + theta) / (2.0 * k * (lambda + theta)),
            ti,
            td,
            tf: lambda * theta / (2.0 * (lambda + theta)),
        },
    })
}

/// The λ (s) for which the IMC-PID (PID form) gain equals `kc`: `λ = ((2τ+θ)/(K kc) - θ)/2`.
pub fn imc_pid_lambda_for_gain(k: f64, tau: f64, theta: f64, kc: f64) -> Result<f64, ControlError> {
    check_fopdt(k, tau, theta)?;
    let l = ((2.0 * tau + theta) / (k * kc) - theta) / 2.0;
    if !(l.is_finite() && l > 0.0) {
        return Err(ControlError::param(
            "kc",
            kc,
            "no positive lambda gives this gain",
        ));
    }
    Ok(l)
}

/// Cohen-Coon tuning for `K e^{-θ s}/(τ s + 1)`, with `r = θ/τ`:
/// PI `kc = (τ/(Kθ))(0.9 + r/12)`, `ti = θ(30 + 3r)/(9 + 20r)`;
/// PID `kc = (τ/(Kθ))(4/3 + r/4)`, `ti = θ(32 + 6r)/(13 + 8r)`, `td = 4θ/(11 + 2r)`.
pub fn cohen_coon(
    k: f64,
    tau: f64,
    theta: f64,
    form: CohenCoonForm,
) -> Result<Tuning, ControlError> {
    check_fopdt(k, tau, theta)?;
    check_pos("theta", theta)?;
    let r = theta / tau;
    let g = tau / (k * theta);
    Ok(match form {
        CohenCoonForm::Pi => Tuning {
            kc: g * (0.9 + r / 12.0),
            ti: theta * (30.0 + 3.0 * r) / (9.0 + 20.0 * r),
            td: 0.0,
            tf: 0.0,
        },
        CohenCoonForm::Pid => Tuning {
            kc: g * (4.0 / 3.0 + r / 4.0),
            ti: theta * (32.0 + 6.0 * r) / (13.0 + 8.0 * r),
            td: 4.0 * theta / (11.0 + 2.0 * r),
            tf: 0.0,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The second source's conical-tank model 2.688 e^{-40 s}/(115 s + 1).
    const K: f64 = 2.688;
    const TAU: f64 = 115.0;
    const THETA: f64 = 40.0;

    #[test]
    fn second_source_imc_pid_numbers() {
        // Kc = 0.9658 is reproduced by lambda = 0.8 theta = 32 s (Rivera's lower bound).
        let lam = imc_pid_lambda_for_gain(K, TAU, THETA, 0.9658).unwrap();
        assert!((lam - 32.0).abs() < 0.01, "lambda {lam}");
        let t = imc_pid(K, TAU, THETA, 32.0, ImcPidForm::Pid).unwrap();
        // kc = 0.965831 (0.9658 to 4 decimals); td = 0.283951 min, printed 0.2839: truncated, not rounded.
        assert!((t.kc - 0.9658).abs() < 5e-5, "kc {}", t.kc);
        let trunc4 = |x: f64| (x * 1e4).floor() / 1e4;
        assert_eq!(trunc4(t.td / 60.0), 0.2839, "td {} min", t.td / 60.0);
        // tau_I = tau + theta/2 = 135 s = 2.25 min; the paper prints 2.26 min (see docs/control.md).
        assert!((t.ti - 135.0).abs() < 1e-12);
        assert!((t.ti / 60.0 - 2.26).abs() < 0.0101);
    }

    #[test]
    fn imc_pid_controller_times_pade_plant_is_the_imc_loop() {
        // Gc G_pade = (1 - θs/2) / (s (λ + θ/2)) for the PID form.
        let lam = 50.0;
        let t = imc_pid(K, TAU, THETA, lam, ImcPidForm::Pid).unwrap();
        let c = t.controller_tf();
        let g = Tf::new(
            &[-K * THETA / 2.0, K],
            &[TAU * THETA / 2.0, TAU + THETA / 2.0, 1.0],
        )
        .unwrap();
        for w in [1e-3, 1e-2, 0.1] {
            let s = nalgebra::Complex::new(0.0, w);
            let l = c.freq(w) * g.freq(w);
            let e = (1.0 - s * THETA / 2.0) / (s * (lam + THETA / 2.0));
            assert!((l - e).norm() < 1e-9 * e.norm());
        }
        assert!(imc_pid(K, TAU, THETA, 0.0, ImcPidForm::Pid).is_err());
        assert!(imc_pid(0.0, TAU, THETA, 1.0, ImcPidForm::Pid).is_err());
    }

    #[test]
    fn cohen_coon_values() {
        let t = cohen_coon(K, TAU, THETA, CohenCoonForm::Pid).unwrap();
        let r = THETA / TAU;
        assert!((t.kc - TAU / (K * THETA) * (4.0 / 3.0 + r / 4.0)).abs() < 1e-12);
        assert!((t.kc - 1.5191).abs() < 1e-3, "{}", t.kc);
        let p = cohen_coon(K, TAU, THETA, CohenCoonForm::Pi).unwrap();
        assert!(p.td == 0.0 && p.kc > 0.0 && p.ti > 0.0);
        assert!(cohen_coon(K, TAU, 0.0, CohenCoonForm::Pi).is_err());
    }
}
