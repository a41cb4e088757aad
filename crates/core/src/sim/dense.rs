//! Small dense helpers of the compile step and the finite check: union-find, Gauss-Jordan
//! inversion and product of small row-major matrices. Pure functions on slices; no engine state.

/// Union-find over `0..n` with path halving; the lower index becomes the root.
#[derive(Clone)]
pub(crate) struct Uf {
    /// Parent of each element (a root is its own parent).
    parent: Vec<usize>,
}

impl Uf {
    /// `n` singletons.
    pub(crate) fn new(n: usize) -> Self {
        Uf {
            parent: (0..n).collect(),
        }
    }
    /// The root of `a`.
    pub(crate) fn find(&mut self, mut a: usize) -> usize {
        let p = &mut self.parent;
        while p[a] != a {
            p[a] = p[p[a]];
            a = p[a];
        }
        a
    }
    /// Join the sets of `a` and `b`; false if they were one already.
    pub(crate) fn union(&mut self, a: usize, b: usize) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        self.parent[ra.max(rb)] = ra.min(rb);
        true
    }
}

/// Invert a small dense matrix (row-major, m x m) by Gauss-Jordan with partial pivoting.
pub(crate) fn invert(m: usize, a: &[f64]) -> Option<Vec<f64>> {
    let mut a = a.to_vec();
    let mut inv = vec![0.0; m * m];
    for i in 0..m {
        inv[i * m + i] = 1.0;
    }
    let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    for c in 0..m {
        let p = (c..m).max_by(|&i, &j| a[i * m + c].abs().total_cmp(&a[j * m + c].abs()))?;
        if a[p * m + c].abs() <= 1e-14 * scale || a[p * m + c].is_nan() {
            return None;
        }
        for k in 0..m {
            a.swap(c * m + k, p * m + k);
            inv.swap(c * m + k, p * m + k);
        }
        let d = 1.0 / a[c * m + c];
        for k in 0..m {
            a[c * m + k] *= d;
            inv[c * m + k] *= d;
        }
        for r in 0..m {
            if r != c {
                let f = a[r * m + c];
                if f != 0.0 {
                    for k in 0..m {
                        a[r * m + k] -= f * a[c * m + k];
                        inv[r * m + k] -= f * inv[c * m + k];
                    }
                }
            }
        }
    }
    Some(inv)
}

/// The product `a b` of two m x m row-major matrices (each sum from +0.0, k ascending).
pub(crate) fn matmul(m: usize, a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut o = vec![0.0; m * m];
    for i in 0..m {
        for k in 0..m {
            for j in 0..m {
                o[i * m + j] += a[i * m + k] * b[k * m + j];
            }
        }
    }
    o
}

/// Whether every value is finite: `v * 0` is 0 for finite `v` and NaN otherwise; eight independent
/// accumulators keep the loop free of a serial dependency chain (it vectorises).
#[inline]
pub(crate) fn all_finite(v: &[f64]) -> bool {
    if v.len() < 8 {
        // (short rows and families: one accumulator, nothing to sum after it)
        let mut r = 0.0;
        for &x in v {
            r += x * 0.0;
        }
        return r == 0.0;
    }
    let mut acc = [0.0f64; 8];
    let mut it = v.chunks_exact(8);
    for c in &mut it {
        for k in 0..8 {
            acc[k] += c[k] * 0.0;
        }
    }
    let mut r = 0.0;
    for &x in it.remainder() {
        r += x * 0.0;
    }
    (acc.iter().sum::<f64>() + r) == 0.0
}
