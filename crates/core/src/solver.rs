//! Sparse LU for the nodal system: one fill-reducing ordering per circuit (faer COLAMD), a numeric
//! factorisation per switching state (faer simplicial LU), the factors copied into flat arrays for a
//! cheap allocation-free solve, and a bounded cache of factorisations keyed by the switching state.

use std::collections::HashMap;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::colamd;
use faer::sparse::linalg::lu::simplicial::{self, SimplicialLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};

/// Structure of the full nodal matrix (all non-ground unknowns and known-voltage nodes), fixed for a circuit.
#[derive(Debug, Clone)]
pub(crate) struct Pattern {
    /// Number of solved unknowns (free nodes and source branch currents).
    pub n: usize,
    /// Number of value slots.
    pub nslots: usize,
    /// CSC pattern of the solved block (rows sorted).
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// For each CSC entry, the value slot.
    pub csc_slot: Vec<usize>,
    /// Entries coupling solved rows to known-voltage columns: (row, full column, slot).
    pub uk: Vec<(u32, u32, usize)>,
    /// Fill-reducing column order.
    pub col_perm: Vec<usize>,
    pub col_perm_inv: Vec<usize>,
}

/// Collects matrix entry positions during stamping.
#[derive(Debug, Default)]
pub(crate) struct PatternBuilder {
    n: usize,
    nfull: usize,
    slots: HashMap<(u32, u32), usize>,
}

impl PatternBuilder {
    pub fn new(n: usize, nfull: usize) -> Self {
        PatternBuilder {
            n,
            nfull,
            slots: HashMap::new(),
        }
    }

    /// The slot of entry (r, c) in the full matrix, or `None` if it is not needed (ground, or a row of a
    /// known-voltage node).
    pub fn slot(&mut self, r: usize, c: usize) -> Option<usize> {
        if r >= self.n || c >= self.nfull {
            return None;
        }
        let len = self.slots.len();
        Some(*self.slots.entry((r as u32, c as u32)).or_insert(len))
    }

    pub fn finish(self) -> Result<Pattern, usize> {
        let n = self.n;
        let nslots = self.slots.len();
        let mut uu: Vec<(usize, usize, usize)> = Vec::new();
        let mut uk = Vec::new();
        for (&(r, c), &s) in &self.slots {
            if (c as usize) < n {
                uu.push((c as usize, r as usize, s));
            } else {
                uk.push((r, c, s));
            }
        }
        // every unknown gets a diagonal entry so that the pattern is structurally square
        uu.sort_unstable();
        uk.sort_unstable();
        let mut col_ptr = vec![0usize; n + 1];
        for &(c, _, _) in &uu {
            col_ptr[c + 1] += 1;
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let row_idx: Vec<usize> = uu.iter().map(|e| e.1).collect();
        let csc_slot: Vec<usize> = uu.iter().map(|e| e.2).collect();
        for c in 0..n {
            if col_ptr[c] == col_ptr[c + 1] {
                return Err(c);
            }
        }
        let mut col_perm = vec![0usize; n];
        let mut col_perm_inv = vec![0usize; n];
        if n > 0 {
            let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
            let req = colamd::order_scratch::<usize>(n, n, row_idx.len());
            let mut buf = MemBuffer::new(req);
            colamd::order(
                &mut col_perm,
                &mut col_perm_inv,
                sym,
                colamd::Control::default(),
                MemStack::new(&mut buf),
            )
            .map_err(|_| 0usize)?;
        }
        Ok(Pattern {
            n,
            nslots,
            col_ptr,
            row_idx,
            csc_slot,
            uk,
            col_perm,
            col_perm_inv,
        })
    }
}

/// LU factors of one switching state, in flat arrays.
#[derive(Debug, Clone)]
pub(crate) struct Factor {
    /// y[p] = b[row_perm[p]].
    row_perm: Vec<u32>,
    /// Strictly lower part of L by columns (permuted row indices).
    l_ptr: Vec<u32>,
    l_idx: Vec<u32>,
    l_val: Vec<f64>,
    /// Strictly upper part of U by columns.
    u_ptr: Vec<u32>,
    u_idx: Vec<u32>,
    u_val: Vec<f64>,
    u_dinv: Vec<f64>,
    col_perm: Vec<u32>,
    /// Coupling to known node voltages: rhs[row] -= val * x[col].
    pub uk: Vec<(u32, u32, f64)>,
}

pub(crate) enum FactorError {
    /// Pivot vanished at this unknown (index in the solved block).
    Singular(usize),
}

impl Factor {
    /// Factorise the matrix whose slot values are `vals`.
    pub fn new(p: &Pattern, vals: &[f64]) -> Result<Factor, FactorError> {
        let n = p.n;
        let csc_val: Vec<f64> = p.csc_slot.iter().map(|&s| vals[s]).collect();
        let uk: Vec<(u32, u32, f64)> =
            p.uk.iter()
                .filter(|e| vals[e.2] != 0.0)
                .map(|&(r, c, s)| (r, c, vals[s]))
                .collect();
        if n == 0 {
            return Ok(Factor {
                row_perm: vec![],
                l_ptr: vec![0],
                l_idx: vec![],
                l_val: vec![],
                u_ptr: vec![0],
                u_idx: vec![],
                u_val: vec![],
                u_dinv: vec![],
                col_perm: vec![],
                uk,
            });
        }
        let amax = csc_val.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &p.col_ptr, None, &p.row_idx);
        let a = SparseColMatRef::new(sym, &csc_val);
        let mut row_perm = vec![0usize; n];
        let mut row_perm_inv = vec![0usize; n];
        let mut lu = SimplicialLu::<usize, f64>::new();
        let col_perm = PermRef::new_checked(&p.col_perm, &p.col_perm_inv, n);
        let req = simplicial::factorize_simplicial_numeric_lu_scratch::<usize, f64>(n, n);
        let mut buf = MemBuffer::new(req);
        let res = simplicial::factorize_simplicial_numeric_lu(
            &mut row_perm,
            &mut row_perm_inv,
            &mut lu,
            a,
            col_perm,
            MemStack::new(&mut buf),
        );
        if let Err(e) = res {
            let j = match e {
                faer::sparse::linalg::LuError::SymbolicSingular { index } => index,
                _ => 0,
            };
            return Err(FactorError::Singular(p.col_perm[j.min(n - 1)]));
        }
        let l = lu.l_factor_unsorted();
        let u = lu.u_factor_unsorted();
        let mut f = Factor {
            row_perm: row_perm.iter().map(|&r| r as u32).collect(),
            l_ptr: Vec::with_capacity(n + 1),
            l_idx: Vec::new(),
            l_val: Vec::new(),
            u_ptr: Vec::with_capacity(n + 1),
            u_idx: Vec::new(),
            u_val: Vec::new(),
            u_dinv: vec![0.0; n],
            col_perm: p.col_perm.iter().map(|&c| c as u32).collect(),
            uk,
        };
        f.l_ptr.push(0);
        f.u_ptr.push(0);
        let tol = 1e-13 * amax.max(f64::MIN_POSITIVE);
        for j in 0..n {
            for (&r, &v) in l.row_idx_of_col_raw(j).iter().zip(l.val_of_col(j)) {
                if r > j && v != 0.0 {
                    f.l_idx.push(r as u32);
                    f.l_val.push(v);
                }
            }
            f.l_ptr.push(f.l_idx.len() as u32);
            let mut diag = 0.0;
            for (&r, &v) in u.row_idx_of_col_raw(j).iter().zip(u.val_of_col(j)) {
                if r == j {
                    diag = v;
                } else if r < j && v != 0.0 {
                    f.u_idx.push(r as u32);
                    f.u_val.push(v);
                }
            }
            f.u_ptr.push(f.u_idx.len() as u32);
            if diag.abs() <= tol || !diag.is_finite() {
                return Err(FactorError::Singular(p.col_perm[j]));
            }
            f.u_dinv[j] = 1.0 / diag;
        }
        Ok(f)
    }

    /// Nonzeros of L + U (unit diagonal of L not counted, diagonal of U counted).
    pub fn nonzeros(&self) -> usize {
        self.l_idx.len() + self.u_idx.len() + self.u_dinv.len()
    }

    /// Solve A x = b; `y` is scratch of length n; the result goes to `x[..n]`.
    #[inline]
    pub fn solve(&self, b: &[f64], y: &mut [f64], x: &mut [f64]) {
        let n = self.u_dinv.len();
        let y = &mut y[..n];
        for (yp, &r) in y.iter_mut().zip(&self.row_perm) {
            *yp = b[r as usize];
        }
        for j in 0..n {
            let yj = y[j];
            let (s, e) = (self.l_ptr[j] as usize, self.l_ptr[j + 1] as usize);
            for (&r, &v) in self.l_idx[s..e].iter().zip(&self.l_val[s..e]) {
                y[r as usize] -= v * yj;
            }
        }
        for j in (0..n).rev() {
            let yj = y[j] * self.u_dinv[j];
            y[j] = yj;
            let (s, e) = (self.u_ptr[j] as usize, self.u_ptr[j + 1] as usize);
            for (&r, &v) in self.u_idx[s..e].iter().zip(&self.u_val[s..e]) {
                y[r as usize] -= v * yj;
            }
        }
        for (&c, &yj) in self.col_perm.iter().zip(y.iter()) {
            x[c as usize] = yj;
        }
    }
}

/// Bounded cache of factorisations keyed by the switching-state bit vector (least recently used evicted).
#[derive(Debug)]
pub(crate) struct FactorCache {
    map: HashMap<Vec<u64>, usize>,
    pub factors: Vec<Factor>,
    keys: Vec<Vec<u64>>,
    last_use: Vec<u64>,
    clock: u64,
    cap: usize,
}

impl FactorCache {
    pub fn new(cap: usize) -> Self {
        FactorCache {
            map: HashMap::new(),
            factors: Vec::new(),
            keys: Vec::new(),
            last_use: Vec::new(),
            clock: 0,
            cap: cap.max(1),
        }
    }

    pub fn get(&mut self, key: &[u64]) -> Option<usize> {
        let i = *self.map.get(key)?;
        self.clock += 1;
        self.last_use[i] = self.clock;
        Some(i)
    }

    /// Insert a factorisation, evicting the least recently used one when full; returns its slot.
    pub fn insert(&mut self, key: &[u64], f: Factor) -> usize {
        self.clock += 1;
        if self.factors.len() < self.cap {
            self.factors.push(f);
            self.keys.push(key.to_vec());
            self.last_use.push(self.clock);
            let i = self.factors.len() - 1;
            self.map.insert(key.to_vec(), i);
            return i;
        }
        let (i, _) = self
            .last_use
            .iter()
            .enumerate()
            .min_by_key(|(_, &u)| u)
            .expect("cache not empty");
        self.map.remove(&self.keys[i]);
        self.factors[i] = f;
        self.keys[i] = key.to_vec();
        self.last_use[i] = self.clock;
        self.map.insert(key.to_vec(), i);
        i
    }

    pub fn len(&self) -> usize {
        self.factors.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factor_solves_like_dense() {
        // a small unsymmetric matrix with a zero diagonal entry (needs pivoting)
        let a = [
            [4.0, 1.0, 0.0, 1.0],
            [1.0, 0.0, 2.0, 0.0],
            [0.0, 2.0, 5.0, 1.0],
            [1.0, 0.0, 1.0, 3.0],
        ];
        let mut pb = PatternBuilder::new(4, 4);
        let mut vals = vec![];
        for (r, row) in a.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                if v != 0.0 || r == c {
                    let s = pb.slot(r, c).unwrap();
                    if vals.len() <= s {
                        vals.resize(s + 1, 0.0);
                    }
                    vals[s] += v;
                }
            }
        }
        let p = pb.finish().ok().unwrap();
        let f = Factor::new(&p, &vals).ok().unwrap();
        let xs = [1.0, -2.0, 3.0, 0.5];
        let b: Vec<f64> = (0..4)
            .map(|r| (0..4).map(|c| a[r][c] * xs[c]).sum())
            .collect();
        let mut y = vec![0.0; 4];
        let mut x = vec![0.0; 4];
        f.solve(&b, &mut y, &mut x);
        for k in 0..4 {
            assert!((x[k] - xs[k]).abs() < 1e-12, "x = {x:?}");
        }
    }
}
