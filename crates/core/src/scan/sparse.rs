//! The scan's sparse complex LU: the pattern of the nodal matrix and faer's symbolic LU (COLAMD
//! column order, simplicial or supernodal as faer chooses) computed once per scan, then per
//! frequency only the values summed into the pattern, the numeric factorisation (partial
//! pivoting) and one solve, in buffers reused from point to point.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::factor::PartialPivLuParams;
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuSymbolicParams, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Mat, Par, Spec};
use nalgebra::Complex;

type C = Complex<f64>;

/// The fixed part of a sparse scan: the pattern, where each stamped entry goes, the symbolic LU
/// and the work space.
pub(super) struct SparseLu {
    /// The stamped positions `(row, column)` the pattern was made from, in stamping order.
    pos: Vec<(u32, u32)>,
    /// Per stamped entry: its value slot (column-major order of the pattern).
    slot: Vec<usize>,
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, C>,
    vals: Vec<C>,
    /// The residual of a solution (refinement).
    res: Mat<C>,
    mem: MemBuffer,
}

impl SparseLu {
    /// The pattern of `dim` unknowns with the entries `t` (positions only) and its symbolic LU;
    /// `None` when faer cannot make one (out of memory).
    pub(super) fn new(dim: usize, t: &[(u32, u32, C)]) -> Option<SparseLu> {
        let pos: Vec<(u32, u32)> = t.iter().map(|&(r, c, _)| (r, c)).collect();
        // unique positions in column-major order; every diagonal present so that an unknown
        // without entries is a numeric (not a structural) zero pivot
        let mut keys: Vec<(u32, u32)> = pos.iter().map(|&(r, c)| (c, r)).collect();
        keys.extend((0..dim as u32).map(|k| (k, k)));
        keys.sort_unstable();
        keys.dedup();
        let mut col_ptr = vec![0usize; dim + 1];
        for &(c, _) in &keys {
            col_ptr[c as usize + 1] += 1;
        }
        for j in 0..dim {
            col_ptr[j + 1] += col_ptr[j];
        }
        let row_idx: Vec<usize> = keys.iter().map(|&(_, r)| r as usize).collect();
        let slot: Vec<usize> = (pos.iter())
            .map(|&(r, c)| keys.binary_search(&(c, r)).expect("a stamped position"))
            .collect();
        let nnz = keys.len();
        let pattern = SymbolicSparseColMat::new_checked(dim, dim, col_ptr, None, row_idx);
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), LuSymbolicParams::default()).ok()?;
        let params: Spec<PartialPivLuParams, C> = Default::default();
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<C>(Par::Seq, params),
            symbolic.solve_in_place_scratch::<C>(1, Par::Seq),
        ]);
        Some(SparseLu {
            pos,
            slot,
            pattern,
            symbolic,
            numeric: NumericLu::new(),
            vals: vec![C::new(0.0, 0.0); nnz],
            res: Mat::zeros(dim, 1),
            mem: MemBuffer::try_new(req).ok()?,
        })
    }

    /// Whether the entries `t` have the positions this pattern was made from.
    pub(super) fn fits(&self, t: &[(u32, u32, C)]) -> bool {
        self.pos.len() == t.len() && (self.pos.iter().zip(t)).all(|(p, e)| p.0 == e.0 && p.1 == e.1)
    }

    /// Solve the matrix of entries `t` (which [`SparseLu::fits`]) for `rhs`, in place. `false`:
    /// the matrix is singular (a zero pivot column); non-finite results are the caller's check.
    pub(super) fn solve(&mut self, t: &[(u32, u32, C)], rhs: &mut Mat<C>) -> bool {
        self.vals.fill(C::new(0.0, 0.0));
        for (&(_, _, v), &s) in t.iter().zip(&self.slot) {
            self.vals[s] += v;
        }
        let a = SparseColMatRef::new(self.pattern.as_ref(), &self.vals);
        let stack = MemStack::new(&mut self.mem);
        let lu = match self.symbolic.factorize_numeric_lu(
            &mut self.numeric,
            a,
            Par::Seq,
            stack,
            Default::default(),
        ) {
            Ok(lu) => lu,
            Err(_) => return false,
        };
        // one step of iterative refinement: the residual of the right-hand side `b` (kept in
        // `res`) with the stamped entries, solved with the same factors and added
        self.res.as_mut().copy_from(rhs.as_ref());
        lu.solve_in_place_with_conj(
            Conj::No,
            rhs.as_mut(),
            Par::Seq,
            MemStack::new(&mut self.mem),
        );
        for &(r, c, v) in t {
            self.res[(r as usize, 0)] -= v * rhs[(c as usize, 0)];
        }
        lu.solve_in_place_with_conj(
            Conj::No,
            self.res.as_mut(),
            Par::Seq,
            MemStack::new(&mut self.mem),
        );
        for i in 0..rhs.nrows() {
            rhs[(i, 0)] += self.res[(i, 0)];
        }
        true
    }
}
