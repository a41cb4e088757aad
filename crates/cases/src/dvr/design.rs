//! Controller design on the LC-filter model Gp(s) = 1 / (L C s^2 + R C s + 1) (thesis section 5.4):
//! the IMC controller Gc = q / (1 - q Gp) with q = Gp^-1 / (lambda s + 1)^2, and the PI tuned by
//! maximising the integral gain subject to a maximum-sensitivity bound (Astrom-Hagglund's MIGO idea).

use nalgebra::Complex;

type C64 = Complex<f64>;

/// The LC-filter plant.
#[derive(Debug, Clone, Copy)]
pub struct LcPlant {
    /// Inductance, H.
    pub l: f64,
    /// Series resistance, ohm.
    pub r: f64,
    /// Capacitance, F.
    pub c: f64,
}

impl LcPlant {
    /// Gp(jw).
    pub fn freq(&self, w: f64) -> C64 {
        let s = C64::new(0.0, w);
        1.0 / (self.l * self.c * s * s + self.r * self.c * s + 1.0)
    }
    /// Natural frequency, rad/s.
    pub fn wn(&self) -> f64 {
        1.0 / (self.l * self.c).sqrt()
    }
    /// Damping ratio.
    pub fn zeta(&self) -> f64 {
        0.5 * self.r * (self.c / self.l).sqrt()
    }
}

/// The n = 2 IMC controller in parallel form: Gc(s) = k_inf + k_i / s + k_l / (s + a).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImcParallel {
    /// Direct (high-frequency) gain.
    pub k_inf: f64,
    /// Integral gain, 1/s.
    pub k_i: f64,
    /// Gain of the first-order lag, 1/s.
    pub k_l: f64,
    /// Pole of the lag, rad/s (2 / lambda).
    pub a: f64,
}

/// Gc = (L C s^2 + R C s + 1) / (lambda s (lambda s + 2)), split into partial fractions.
pub fn imc(p: &LcPlant, lambda: f64) -> ImcParallel {
    let lc = p.l * p.c;
    let rc = p.r * p.c;
    let a = 2.0 / lambda;
    let num_at = |s: f64| lc * s * s + rc * s + 1.0;
    ImcParallel {
        k_inf: lc / (lambda * lambda),
        k_i: 1.0 / (2.0 * lambda),
        // residue at s = -a of num / (lambda^2 s (s + a))
        k_l: num_at(-a) / (lambda * lambda * (-a)),
        a,
    }
}

impl ImcParallel {
    /// Gc(jw).
    pub fn freq(&self, w: f64) -> C64 {
        let s = C64::new(0.0, w);
        self.k_inf + self.k_i / s + self.k_l / (s + self.a)
    }
}

/// Logarithmic frequency grid, rad/s.
fn grid() -> impl Iterator<Item = f64> {
    (0..4000).map(|k| 10f64.powf(k as f64 * 6.0 / 3999.0))
}

/// Peak sensitivity max |1 / (1 + C Gp)| of a loop over the grid.
pub fn peak_sensitivity(p: &LcPlant, c: impl Fn(f64) -> C64) -> f64 {
    grid()
        .map(|w| (1.0 / (1.0 + c(w) * p.freq(w))).norm())
        .fold(0.0, f64::max)
}

/// PI gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiGains {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain, 1/s.
    pub ki: f64,
}

/// The PI with the largest integral gain whose nominal loop with `p` is stable and has a peak sensitivity
/// of at most `ms_max`: a scan over kp in [0, 3] (step 0.01) with a bisection on ki for each.
pub fn tune_pi(p: &LcPlant, ms_max: f64) -> PiGains {
    let mut best = PiGains { kp: 0.0, ki: 0.0 };
    for k in 0..=300 {
        let kp = k as f64 * 0.01;
        let ok = |ki: f64| {
            // closed loop L C s^3 + R C s^2 + (1 + kp) s + ki: Routh-Hurwitz
            let stable = p.r * p.c * (1.0 + kp) > p.l * p.c * ki;
            stable && peak_sensitivity(p, |w| C64::new(kp, -ki / w)) <= ms_max
        };
        if !ok(1e-9) {
            continue;
        }
        let (mut lo, mut hi) = (0.0, 1e6);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if ok(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        if lo > best.ki {
            best = PiGains { kp, ki: lo };
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    const THESIS: LcPlant = LcPlant {
        l: 3e-3,
        r: 1.0,
        c: 20e-6,
    };

    #[test]
    fn plant_matches_the_thesis_numbers() {
        assert!((THESIS.wn() - 4082.48).abs() < 0.01);
        assert!((THESIS.zeta() - 0.0408).abs() < 1e-4);
    }

    #[test]
    fn imc_loop_is_the_target_loop() {
        // Gc Gp = 1 / (lambda s (lambda s + 2)) exactly for the nominal plant.
        let lam = 1e-3;
        let c = imc(&THESIS, lam);
        for w in [10.0, 300.0, 4082.0, 1e5] {
            let l = c.freq(w) * THESIS.freq(w);
            let s = C64::new(0.0, w);
            let target = 1.0 / (lam * s * (lam * s + 2.0));
            assert!((l - target).norm() < 1e-9 * target.norm(), "w = {w}");
        }
        // peak sensitivity of the target loop: 2/sqrt(3) = 1.155 (1.25 dB; the thesis reports 1.23 dB)
        let ms = peak_sensitivity(&THESIS, |w| c.freq(w));
        assert!((ms - 2.0 / 3f64.sqrt()).abs() < 1e-3, "{ms}");
    }

    #[test]
    fn pi_tuning_respects_its_bound_and_python_reference() {
        // python (numpy) scan of the same rule gave kp = 0, ki = 95.1 for ms <= 1.4 on the thesis plant
        let g = tune_pi(&THESIS, 1.4);
        let ms = peak_sensitivity(&THESIS, |w| C64::new(g.kp, -g.ki / w));
        assert!(ms <= 1.4 + 1e-9);
        assert!((g.ki - 95.1).abs() < 1.0 && g.kp < 0.02, "{g:?}");
    }
}
