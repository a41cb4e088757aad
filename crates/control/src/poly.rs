//! Real polynomials in `s` with coefficients in descending powers, and their roots.

use crate::ControlError;
use nalgebra::linalg::Schur;
use nalgebra::{Complex, DMatrix};

/// Highest degree whose roots [`Poly::roots`] computes (a dense companion matrix of this size; the
/// analyses need degrees of about 40: IMC filter order and plant degree are at most 20 each).
pub const MAX_ROOTS_DEGREE: usize = 200;

/// Most Schur (QR) iterations per degree in [`Poly::roots`]; a few per root is typical, so reaching
/// this means the iteration does not converge.
pub const MAX_ROOT_ITERATIONS_PER_DEGREE: usize = 100;

/// A real polynomial `c[0] s^n + c[1] s^(n-1) + ... + c[n]` (descending powers, leading coefficient
/// non-zero unless the polynomial is the zero polynomial `[0.0]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Poly {
    c: Vec<f64>,
}

impl Poly {
    /// Build from descending coefficients; leading zeros are dropped. An empty slice is an error.
    pub fn new(coeffs: &[f64]) -> Result<Poly, ControlError> {
        if coeffs.is_empty() {
            return Err(ControlError::tf("polynomial", "no coefficients"));
        }
        if let Some(bad) = coeffs.iter().find(|c| !c.is_finite()) {
            return Err(ControlError::tf(
                "polynomial",
                format!("coefficient {bad} is not finite"),
            ));
        }
        Ok(Poly::from_vec(coeffs.to_vec()))
    }

    /// Build from descending coefficients without validation (internal use: values are finite).
    pub(crate) fn from_vec(mut c: Vec<f64>) -> Poly {
        let first = c
            .iter()
            .position(|&x| x != 0.0)
            .unwrap_or(c.len().saturating_sub(1));
        c.drain(..first);
        if c.is_empty() {
            c.push(0.0);
        }
        Poly { c }
    }

    /// The constant polynomial `k`.
    pub fn constant(k: f64) -> Poly {
        Poly { c: vec![k] }
    }

    /// The monic polynomial with the given roots (complex roots must come in conjugate pairs;
    /// the tiny imaginary residue of the product is dropped).
    pub fn from_roots(roots: &[Complex<f64>]) -> Poly {
        let mut acc: Vec<Complex<f64>> = vec![Complex::new(1.0, 0.0)];
        for r in roots {
            let mut next = vec![Complex::new(0.0, 0.0); acc.len() + 1];
            for (i, a) in acc.iter().enumerate() {
                next[i] += a;
                next[i + 1] -= a * r;
            }
            acc = next;
        }
        Poly::from_vec(acc.iter().map(|z| z.re).collect())
    }

    /// Coefficients, descending powers.
    pub fn coeffs(&self) -> &[f64] {
        &self.c
    }

    /// Degree (0 for constants, including the zero polynomial).
    pub fn degree(&self) -> usize {
        self.c.len() - 1
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.c.iter().all(|&x| x == 0.0)
    }

    /// Leading coefficient.
    pub fn leading(&self) -> f64 {
        self.c[0]
    }

    /// Value at `s = 0`.
    pub fn at_zero(&self) -> f64 {
        *self.c.last().expect("non-empty")
    }

    /// Evaluate at a real point (Horner).
    pub fn eval(&self, x: f64) -> f64 {
        self.c.iter().fold(0.0, |acc, &c| acc * x + c)
    }

    /// Evaluate at a complex point (Horner).
    pub fn eval_c(&self, z: Complex<f64>) -> Complex<f64> {
        self.c
            .iter()
            .fold(Complex::new(0.0, 0.0), |acc, &c| acc * z + c)
    }

    /// Product.
    pub fn mul(&self, o: &Poly) -> Poly {
        let mut r = vec![0.0; self.c.len() + o.c.len() - 1];
        for (i, a) in self.c.iter().enumerate() {
            for (j, b) in o.c.iter().enumerate() {
                r[i + j] += a * b;
            }
        }
        Poly::from_vec(r)
    }

    /// Sum.
    pub fn add(&self, o: &Poly) -> Poly {
        let n = self.c.len().max(o.c.len());
        let mut r = vec![0.0; n];
        for (i, a) in self.c.iter().rev().enumerate() {
            r[n - 1 - i] += a;
        }
        for (i, b) in o.c.iter().rev().enumerate() {
            r[n - 1 - i] += b;
        }
        Poly::from_vec(r)
    }

    /// Difference `self - o`.
    pub fn sub(&self, o: &Poly) -> Poly {
        self.add(&o.scale(-1.0))
    }

    /// Multiply by a scalar.
    pub fn scale(&self, k: f64) -> Poly {
        Poly::from_vec(self.c.iter().map(|x| x * k).collect())
    }

    /// `p(s)^n`.
    pub fn pow(&self, n: usize) -> Poly {
        (0..n).fold(Poly::constant(1.0), |acc, _| acc.mul(self))
    }

    /// Divide by `s` when the constant term is (numerically) zero: drops the last coefficient.
    /// `tol` is relative to the largest coefficient magnitude.
    pub fn div_s(&self, tol: f64) -> Option<Poly> {
        let big = self.c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if self.c.len() < 2 || self.at_zero().abs() > tol * big {
            return None;
        }
        Some(Poly::from_vec(self.c[..self.c.len() - 1].to_vec()))
    }

    /// Roots (eigenvalues of the companion matrix). Exact zero roots are returned exactly. A
    /// degree above [`MAX_ROOTS_DEGREE`] is refused, and the eigenvalue (Schur) iteration stops with
    /// an error after [`MAX_ROOT_ITERATIONS_PER_DEGREE`] iterations per degree.
    pub fn roots(&self) -> Result<Vec<Complex<f64>>, ControlError> {
        self.roots_within(MAX_ROOT_ITERATIONS_PER_DEGREE)
    }

    /// [`Poly::roots`] with at most `per_degree` Schur iterations per degree.
    fn roots_within(&self, per_degree: usize) -> Result<Vec<Complex<f64>>, ControlError> {
        if self.degree() > MAX_ROOTS_DEGREE {
            return Err(ControlError::Numerical {
                what: "polynomial roots".into(),
                reason: format!(
                    "degree {} is above the limit MAX_ROOTS_DEGREE = {MAX_ROOTS_DEGREE}",
                    self.degree()
                ),
            });
        }
        let mut c = self.c.clone();
        let mut out = Vec::new();
        while c.len() > 1 && *c.last().expect("non-empty") == 0.0 {
            c.pop();
            out.push(Complex::new(0.0, 0.0));
        }
        let n = c.len() - 1;
        if n == 0 {
            return Ok(out);
        }
        if n == 1 {
            out.push(Complex::new(-c[1] / c[0], 0.0));
            return Ok(out);
        }
        if n == 2 {
            let (a, b, cc) = (c[0], c[1], c[2]);
            let disc = b * b - 4.0 * a * cc;
            if disc >= 0.0 {
                // Numerically stable real roots.
                let q = -0.5 * (b + b.signum() * disc.sqrt());
                let (r1, r2) = if q == 0.0 {
                    (0.0, 0.0)
                } else {
                    (q / a, cc / q)
                };
                out.push(Complex::new(r1, 0.0));
                out.push(Complex::new(r2, 0.0));
            } else {
                let re = -b / (2.0 * a);
                let im = (-disc).sqrt() / (2.0 * a.abs());
                out.push(Complex::new(re, im));
                out.push(Complex::new(re, -im));
            }
            return Ok(out);
        }
        let mut m = DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            m[(0, j)] = -c[j + 1] / c[0];
        }
        for i in 1..n {
            m[(i, i - 1)] = 1.0;
        }
        // `complex_eigenvalues` iterates until convergence, without bound: cap the iterations
        let cap = per_degree.saturating_mul(n).max(1);
        let schur = Schur::try_new(m, f64::EPSILON, cap).ok_or_else(|| ControlError::Numerical {
            what: "polynomial roots".into(),
            reason: format!(
                "the eigenvalue iteration of the degree-{n} companion matrix did not converge \
                 within {cap} iterations (limit MAX_ROOT_ITERATIONS_PER_DEGREE = {per_degree} per degree)"
            ),
        })?;
        out.extend(schur.complex_eigenvalues().iter().copied());
        Ok(out)
    }

    /// Format as `a s^2 + b s + c` with 6 significant digits.
    pub fn pretty(&self) -> String {
        let n = self.degree();
        let mut parts: Vec<String> = Vec::new();
        for (i, &c) in self.c.iter().enumerate() {
            let p = n - i;
            if c == 0.0 && self.c.len() > 1 {
                continue;
            }
            let coef = format_sig(c.abs());
            let term = match p {
                0 => coef,
                1 => format!("{coef} s"),
                _ => format!("{coef} s^{p}"),
            };
            let sign = if c < 0.0 { "-" } else { "+" };
            if parts.is_empty() {
                parts.push(if c < 0.0 { format!("-{term}") } else { term });
            } else {
                parts.push(format!("{sign} {term}"));
            }
        }
        parts.join(" ")
    }
}

/// Format a number with 6 significant digits, using exponent notation outside [1e-3, 1e6).
pub fn format_sig(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if (1e-3..1e6).contains(&a) {
        let digits = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{x:.5e}");
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_and_roots() {
        let p = Poly::new(&[1.0, -3.0, 2.0]).unwrap(); // (s-1)(s-2)
        let mut r: Vec<f64> = p.roots().unwrap().iter().map(|z| z.re).collect();
        r.sort_by(f64::total_cmp);
        assert!((r[0] - 1.0).abs() < 1e-12 && (r[1] - 2.0).abs() < 1e-12);
        let q = Poly::from_roots(&[
            Complex::new(-1.0, 2.0),
            Complex::new(-1.0, -2.0),
            Complex::new(-3.0, 0.0),
        ]);
        assert_eq!(q.degree(), 3);
        // (s^2 + 2s + 5)(s + 3) = s^3 + 5 s^2 + 11 s + 15
        for (a, b) in q.coeffs().iter().zip([1.0, 5.0, 11.0, 15.0]) {
            assert!((a - b).abs() < 1e-12);
        }
        let mut rr = q.roots().unwrap();
        rr.sort_by(|a, b| a.im.total_cmp(&b.im));
        assert!((rr[0] - Complex::new(-1.0, -2.0)).norm() < 1e-9);
        assert!((rr[2] - Complex::new(-1.0, 2.0)).norm() < 1e-9);
        let s = p.mul(&q);
        assert_eq!(s.degree(), 5);
        assert!((s.eval(1.5) - p.eval(1.5) * q.eval(1.5)).abs() < 1e-12);
        assert!(p.sub(&p).is_zero());
        assert_eq!(Poly::new(&[0.0, 0.0, 2.0]).unwrap().degree(), 0);
        assert!(Poly::new(&[]).is_err());
        assert_eq!(
            Poly::new(&[1.0, 2.0, 0.0])
                .unwrap()
                .div_s(1e-12)
                .unwrap()
                .coeffs(),
            &[1.0, 2.0]
        );
    }

    /// The iteration cap ends a root search that does not converge with an error: one iteration
    /// per degree cannot find the roots of a degree-6 polynomial, the default finds them; a degree
    /// above the cap is refused before any matrix is built.
    #[test]
    fn root_iterations_and_degree_are_capped() {
        let roots: Vec<Complex<f64>> = (1..=6).map(|k| Complex::new(-(k as f64), 0.0)).collect();
        let p = Poly::from_roots(&roots);
        let e = p.roots_within(0).unwrap_err().to_string();
        assert!(
            e.contains("did not converge within 1 iterations")
                && e.contains("MAX_ROOT_ITERATIONS_PER_DEGREE"),
            "{e}"
        );
        let mut r: Vec<f64> = p.roots().unwrap().iter().map(|z| z.re).collect();
        r.sort_by(f64::total_cmp);
        for (k, v) in r.iter().enumerate() {
            assert!((v + (6 - k) as f64).abs() < 1e-6, "{r:?}");
        }
        let big = Poly::new(&vec![1.0; MAX_ROOTS_DEGREE + 2]).unwrap();
        let e = big.roots().unwrap_err().to_string();
        assert!(e.contains("MAX_ROOTS_DEGREE = 200"), "{e}");
        assert!(Poly::new(&vec![1.0; MAX_ROOTS_DEGREE + 1])
            .unwrap()
            .roots()
            .is_ok());
    }
}
