//! Continuous-time rational transfer functions, their state-space realisation and discretisation
//! (zero-order hold, first-order hold, Tustin with optional prewarp).

use crate::error::check_ts;
use crate::poly::Poly;
use crate::ControlError;
use nalgebra::{Complex, DMatrix, DVector};

/// A rational transfer function `num(s) / den(s)` (continuous time).
#[derive(Debug, Clone, PartialEq)]
pub struct Tf {
    /// Numerator.
    pub num: Poly,
    /// Denominator (never the zero polynomial).
    pub den: Poly,
}

impl Tf {
    /// Build from descending coefficients; the denominator must not be all zeros.
    pub fn new(num: &[f64], den: &[f64]) -> Result<Tf, ControlError> {
        let num = Poly::new(num)?;
        let den = Poly::new(den)?;
        Tf::from_polys(num, den)
    }

    /// Build from polynomials; the denominator must not be the zero polynomial.
    pub fn from_polys(num: Poly, den: Poly) -> Result<Tf, ControlError> {
        if den.is_zero() {
            return Err(ControlError::tf("denominator", "all coefficients are zero"));
        }
        Ok(Tf { num, den })
    }

    /// A constant gain.
    pub fn gain(k: f64) -> Tf {
        Tf {
            num: Poly::constant(k),
            den: Poly::constant(1.0),
        }
    }

    /// `deg(den) - deg(num)` (negative for improper transfer functions; the zero numerator counts as proper).
    pub fn relative_degree(&self) -> i64 {
        if self.num.is_zero() {
            return self.den.degree() as i64;
        }
        self.den.degree() as i64 - self.num.degree() as i64
    }

    /// True when `deg(num) <= deg(den)`.
    pub fn is_proper(&self) -> bool {
        self.relative_degree() >= 0
    }

    /// Frequency response at `s`.
    pub fn eval_c(&self, s: Complex<f64>) -> Complex<f64> {
        self.num.eval_c(s) / self.den.eval_c(s)
    }

    /// Frequency response at `s = j w` (w in rad/s).
    pub fn freq(&self, w: f64) -> Complex<f64> {
        self.eval_c(Complex::new(0.0, w))
    }

    /// Steady-state gain `num(0)/den(0)` (infinite with a pole at the origin).
    pub fn dc_gain(&self) -> f64 {
        self.num.at_zero() / self.den.at_zero()
    }

    /// Poles (roots of the denominator; an error if [`Poly::roots`] fails).
    pub fn poles(&self) -> Result<Vec<Complex<f64>>, ControlError> {
        self.den.roots()
    }

    /// Zeros (roots of the numerator; none for the zero numerator).
    pub fn zeros(&self) -> Result<Vec<Complex<f64>>, ControlError> {
        if self.num.is_zero() {
            Ok(Vec::new())
        } else {
            self.num.roots()
        }
    }

    /// True when every pole has a strictly negative real part (`tol` is an absolute margin, 1/s).
    pub fn is_stable(&self, tol: f64) -> Result<bool, ControlError> {
        Ok(self.poles()?.iter().all(|p| p.re < -tol))
    }

    /// Series connection `self * o`.
    pub fn series(&self, o: &Tf) -> Tf {
        Tf {
            num: self.num.mul(&o.num),
            den: self.den.mul(&o.den),
        }
    }

    /// Unity negative feedback `self / (1 + self)`.
    pub fn feedback_unity(&self) -> Tf {
        Tf {
            num: self.num.clone(),
            den: self.den.add(&self.num),
        }
    }

    /// Normalise so the denominator is monic.
    pub fn monic(&self) -> Tf {
        let a = self.den.leading();
        Tf {
            num: self.num.scale(1.0 / a),
            den: self.den.scale(1.0 / a),
        }
    }

    /// Controllable-canonical state-space realisation `(A, B, C, D)`; needs a proper transfer function.
    pub fn state_space(&self) -> Result<StateSpace, ControlError> {
        if !self.is_proper() {
            return Err(ControlError::tf(
                "transfer function",
                format!(
                    "is not proper (numerator degree {} > denominator degree {})",
                    self.num.degree(),
                    self.den.degree()
                ),
            ));
        }
        let m = self.monic();
        let n = m.den.degree();
        let a = m.den.coeffs();
        let mut b = vec![0.0; n + 1];
        let nc = m.num.coeffs();
        b[n + 1 - nc.len()..].copy_from_slice(nc);
        if m.num.is_zero() {
            b.iter_mut().for_each(|x| *x = 0.0);
        }
        let d = b[0];
        let mut am = DMatrix::zeros(n, n);
        let mut bm = DVector::zeros(n);
        let mut cm = DMatrix::zeros(1, n);
        if n > 0 {
            for j in 0..n {
                am[(0, j)] = -a[j + 1];
                // c_j = b_{j+1} - a_{j+1} * d
                cm[(0, j)] = b[j + 1] - a[j + 1] * d;
            }
            for i in 1..n {
                am[(i, i - 1)] = 1.0;
            }
            bm[0] = 1.0;
        }
        Ok(StateSpace {
            a: am,
            b: bm,
            c: cm,
            d,
        })
    }
}

/// A single-input single-output continuous state-space model `x' = A x + B u`, `y = C x + D u`.
#[derive(Debug, Clone)]
pub struct StateSpace {
    /// State matrix (n x n).
    pub a: DMatrix<f64>,
    /// Input vector (n).
    pub b: DVector<f64>,
    /// Output row (1 x n).
    pub c: DMatrix<f64>,
    /// Feed-through.
    pub d: f64,
}

/// First-order-hold step matrices `(Phi, G0, G1)`, see [`StateSpace::foh`].
pub type Foh = (DMatrix<f64>, DVector<f64>, DVector<f64>);

/// How a continuous transfer function becomes a discrete block.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "kebab-case", tag = "method")]
pub enum Discretisation {
    /// Bilinear (trapezoidal) transform `s = (2/Ts) (z-1)/(z+1)`.
    #[default]
    Tustin,
    /// Tustin with prewarping at `prewarp_rad_s` (rad/s): the discrete response equals the continuous
    /// one exactly at that frequency.
    TustinPrewarp {
        /// Prewarp frequency (rad/s).
        prewarp_rad_s: f64,
    },
    /// Zero-order hold on the input (exact for piecewise-constant inputs).
    Zoh,
}

/// A discrete SISO state-space model `x[k+1] = Ad x[k] + Bd u[k]`, `y[k] = Cd x[k] + Dd u[k]`.
#[derive(Debug, Clone)]
pub struct DiscreteSs {
    /// State matrix.
    pub a: DMatrix<f64>,
    /// Input vector.
    pub b: DVector<f64>,
    /// Output row (as a vector).
    pub c: DVector<f64>,
    /// Feed-through.
    pub d: f64,
    /// Sample period (s).
    pub ts: f64,
}

impl StateSpace {
    /// Number of states.
    pub fn order(&self) -> usize {
        self.b.len()
    }

    /// Exact zero-order-hold discretisation with period `ts` (s).
    pub fn zoh(&self, ts: f64) -> Result<DiscreteSs, ControlError> {
        check_ts(ts)?;
        let n = self.order();
        let mut m = DMatrix::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&(&self.a * ts));
        m.view_mut((0, n), (n, 1)).copy_from(&(&self.b * ts));
        let e = m.exp();
        Ok(DiscreteSs {
            a: e.view((0, 0), (n, n)).into_owned(),
            b: e.view((0, n), (n, 1)).column(0).into_owned(),
            c: self.c.row(0).transpose(),
            d: self.d,
            ts,
        })
    }

    /// First-order-hold matrices for a step of `h` (s) with the input linear between samples:
    /// `x(h) = Phi x(0) + G0 u(0) + G1 (u(h) - u(0))`. Returns `(Phi, G0, G1)`.
    pub fn foh(&self, h: f64) -> Result<Foh, ControlError> {
        check_ts(h)?;
        let n = self.order();
        let mut m = DMatrix::zeros(n + 2, n + 2);
        m.view_mut((0, 0), (n, n)).copy_from(&(&self.a * h));
        m.view_mut((0, n), (n, 1)).copy_from(&(&self.b * h));
        m[(n, n + 1)] = 1.0;
        let e = m.exp();
        Ok((
            e.view((0, 0), (n, n)).into_owned(),
            e.view((0, n), (n, 1)).column(0).into_owned(),
            e.view((0, n + 1), (n, 1)).column(0).into_owned(),
        ))
    }

    /// Bilinear discretisation; `prewarp` in rad/s (None: plain Tustin).
    pub fn tustin(&self, ts: f64, prewarp: Option<f64>) -> Result<DiscreteSs, ControlError> {
        check_ts(ts)?;
        let alpha = match prewarp {
            None => ts / 2.0,
            Some(w) => {
                if !(w.is_finite() && w > 0.0 && w * ts < std::f64::consts::PI) {
                    return Err(ControlError::param(
                        "prewarp_rad_s",
                        w,
                        "must be in (0, pi/ts) rad/s",
                    ));
                }
                (w * ts / 2.0).tan() / w
            }
        };
        let n = self.order();
        let i = DMatrix::<f64>::identity(n, n);
        let m = (&i - &self.a * alpha)
            .try_inverse()
            .ok_or_else(|| ControlError::Numerical {
                what: "Tustin discretisation".into(),
                reason: "I - A Ts/2 is singular (pole at s = 2/Ts)".into(),
            })?;
        let ad = &m * (&i + &self.a * alpha);
        let bd = &m * &self.b * (2.0 * alpha);
        let cm = &self.c * &m;
        let dd = self.d + alpha * (&cm * &self.b)[(0, 0)];
        Ok(DiscreteSs {
            a: ad,
            b: bd,
            c: cm.row(0).transpose(),
            d: dd,
            ts,
        })
    }
}

impl Tf {
    /// Discretise with period `ts` (s) by `method`.
    pub fn discretise(&self, ts: f64, method: Discretisation) -> Result<DiscreteSs, ControlError> {
        let ss = self.state_space()?;
        match method {
            Discretisation::Tustin => ss.tustin(ts, None),
            Discretisation::TustinPrewarp { prewarp_rad_s } => ss.tustin(ts, Some(prewarp_rad_s)),
            Discretisation::Zoh => ss.zoh(ts),
        }
    }

    /// Pretty `num / den` string.
    pub fn pretty(&self) -> String {
        format!("({}) / ({})", self.num.pretty(), self.den.pretty())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn realisation_matches_tf() {
        let g = Tf::new(&[2.0, 3.0, 1.0], &[1.0, 4.0, 6.0, 4.0]).unwrap();
        let ss = g.state_space().unwrap();
        for w in [0.1, 1.0, 7.0] {
            let s = Complex::new(0.0, w);
            let n = ss.order();
            let m =
                DMatrix::<Complex<f64>>::identity(n, n) * s - ss.a.map(|x| Complex::new(x, 0.0));
            let inv = m.try_inverse().unwrap();
            let h = (ss.c.map(|x| Complex::new(x, 0.0)) * inv * ss.b.map(|x| Complex::new(x, 0.0)))
                [(0, 0)]
                + ss.d;
            assert!((h - g.freq(w)).norm() < 1e-12 * g.freq(w).norm().max(1.0));
        }
        // Biproper: D carries the high-frequency gain.
        let b = Tf::new(&[3.0, 1.0], &[2.0, 1.0])
            .unwrap()
            .state_space()
            .unwrap();
        assert!((b.d - 1.5).abs() < 1e-15);
        assert!(Tf::new(&[1.0, 0.0, 0.0], &[1.0, 1.0])
            .unwrap()
            .state_space()
            .is_err());
        assert!(Tf::new(&[1.0], &[0.0, 0.0]).is_err());
    }

    #[test]
    fn tustin_prewarp_matches_at_the_prewarp_frequency() {
        let g = Tf::new(&[1.0], &[1e-3, 1.0]).unwrap();
        let ts = 1e-3;
        let w0 = 1500.0;
        let d = g
            .discretise(ts, Discretisation::TustinPrewarp { prewarp_rad_s: w0 })
            .unwrap();
        let z = Complex::new(0.0, w0 * ts).exp();
        let hd = d.c[0] * d.b[0] / (z - d.a[(0, 0)]) + d.d;
        assert!((hd - g.freq(w0)).norm() < 1e-12);
    }
}
