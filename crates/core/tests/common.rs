//! Helpers shared by the integration tests: sinusoidal sources and phasor extraction by a one-cycle DFT.
#![allow(dead_code)]

use emt_core::Waveform;

/// A sinusoidal source `vpk sin(2 pi f t + phase_deg)` (V or A peak, Hz, degrees), no offset or delay.
pub fn sine(vpk: f64, f: f64, phase_deg: f64) -> Waveform {
    Waveform::Sin {
        vo: 0.0,
        va: vpk,
        freq: f,
        td: 0.0,
        theta: 0.0,
        phase_deg,
    }
}

/// Fundamental phasor (peak amplitude, phase in rad, sine reference) of `y` sampled at `t` over the
/// window [t0, t0 + 1/f), using the trapezoid-free rectangular DFT over whole samples.
pub fn phasor(t: &[f64], y: &[f64], f: f64, t0: f64) -> (f64, f64) {
    let period = 1.0 / f;
    let (mut re, mut im, mut n) = (0.0, 0.0, 0usize);
    for (k, &tk) in t.iter().enumerate() {
        if tk >= t0 - 1e-12 && tk < t0 + period - 1e-12 {
            let w = 2.0 * std::f64::consts::PI * f * tk;
            re += y[k] * w.sin();
            im += y[k] * w.cos();
            n += 1;
        }
    }
    let (re, im) = (2.0 * re / n as f64, 2.0 * im / n as f64);
    // y = A sin(wt + phi) = A cos(phi) sin(wt) + A sin(phi) cos(wt)
    (re.hypot(im), im.atan2(re))
}

/// Wrap an angle difference to (-pi, pi].
pub fn wrap(a: f64) -> f64 {
    let mut a = a % (2.0 * std::f64::consts::PI);
    if a > std::f64::consts::PI {
        a -= 2.0 * std::f64::consts::PI;
    }
    if a <= -std::f64::consts::PI {
        a += 2.0 * std::f64::consts::PI;
    }
    a
}

/// Minimal complex arithmetic for phasor references.
#[derive(Clone, Copy, Debug)]
pub struct C(pub f64, pub f64);
impl C {
    pub fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
    pub fn arg(self) -> f64 {
        self.1.atan2(self.0)
    }
    pub fn polar(r: f64, th: f64) -> C {
        C(r * th.cos(), r * th.sin())
    }
    /// The principal square root.
    pub fn sqrt(self) -> C {
        C::polar(self.abs().sqrt(), 0.5 * self.arg())
    }
    pub fn exp(self) -> C {
        C::polar(self.0.exp(), self.1)
    }
    pub fn cosh(self) -> C {
        let (a, b) = (self.exp(), C(-self.0, -self.1).exp());
        C(0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1))
    }
    pub fn sinh(self) -> C {
        let (a, b) = (self.exp(), C(-self.0, -self.1).exp());
        C(0.5 * (a.0 - b.0), 0.5 * (a.1 - b.1))
    }
}
impl std::ops::Add for C {
    type Output = C;
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
}
impl std::ops::Sub for C {
    type Output = C;
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
}
impl std::ops::Mul for C {
    type Output = C;
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
}
impl std::ops::Div for C {
    type Output = C;
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
}
pub fn par(a: C, b: C) -> C {
    (a * b) / (a + b)
}
