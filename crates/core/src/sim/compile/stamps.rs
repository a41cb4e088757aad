//! The stamp collector of the compile step: matrix slots and values in stamping order (each slot's
//! value is summed in that order, so the order is part of the bits), supernode row/column folding
//! and the topology edges for the connectivity check. No element knowledge, no numerics beyond sums.

use crate::solver::{Pattern, PatternBuilder};
use crate::CoreError;

/// The finished stamps of the compile step.
pub(crate) struct Stamped {
    /// The sparsity pattern.
    pub pattern: Pattern,
    /// The constant values per slot.
    pub base_vals: Vec<f64>,
    /// The topology edges.
    pub edges: Vec<(u32, u32)>,
}

/// Collects the sparsity pattern and the constant stamps of the conductance matrix.
pub(crate) struct Stamper {
    /// The pattern being built (rows: solved unknowns; columns: all MNA indices but ground).
    pb: PatternBuilder,
    /// `(slot, value)` of every constant stamp, in stamping order.
    stamps: Vec<(usize, f64)>,
    /// Row that a stamp on each MNA index goes to (a supernode member's goes to its root).
    row_to: Vec<u32>,
    /// Per MNA index, the offset-value column of a supernode member (`u32::MAX` for other nodes).
    col_off: Vec<u32>,
    /// Topology edges (MNA indices) of the network without switches, for the connectivity check.
    pub edges: Vec<(u32, u32)>,
}

impl Stamper {
    /// A stamper for `nu` solved unknowns and `nfull` matrix columns, with the supernode folding
    /// `row_to` and `col_off` (both of length `nfull + 1`).
    pub(crate) fn new(nu: usize, nfull: usize, row_to: Vec<u32>, col_off: Vec<u32>) -> Self {
        Stamper {
            pb: PatternBuilder::new(nu, nfull),
            stamps: Vec::new(),
            row_to,
            col_off,
            edges: Vec::new(),
        }
    }

    /// Add `v` at row `r`, column `cc` (MNA indices) to `st`: on a supernode member's row to its
    /// root's row; on its column to the root's column and to its offset-value column.
    fn stamp_into(&mut self, st: &mut Vec<(usize, f64)>, r: u32, cc: u32, v: f64) {
        let r = self.row_to[r as usize] as usize;
        let co = self.col_off[cc as usize];
        if co == u32::MAX {
            if let Some(s) = self.pb.slot(r, cc as usize) {
                st.push((s, v));
            }
        } else {
            if let Some(s) = self.pb.slot(r, self.row_to[cc as usize] as usize) {
                st.push((s, v));
            }
            if let Some(s) = self.pb.slot(r, co as usize) {
                st.push((s, v));
            }
        }
    }

    /// A constant stamp `v` at row `r`, column `c`.
    pub(crate) fn stamp(&mut self, r: u32, c: u32, v: f64) {
        let mut st = std::mem::take(&mut self.stamps);
        self.stamp_into(&mut st, r, c, v);
        self.stamps = st;
    }

    /// A constant conductance `g` (S) between `a` and `b`.
    pub(crate) fn conductance(&mut self, a: u32, b: u32, g: f64) {
        self.stamp(a, a, g);
        self.stamp(a, b, -g);
        self.stamp(b, a, -g);
        self.stamp(b, b, g);
    }

    /// The slots of a variable conductance between `a` and `b` with their signs (a switch).
    pub(crate) fn conductance_slots(&mut self, a: u32, b: u32) -> Vec<(usize, f64)> {
        let mut l = Vec::new();
        self.stamp_into(&mut l, a, a, 1.0);
        self.stamp_into(&mut l, a, b, -1.0);
        self.stamp_into(&mut l, b, a, -1.0);
        self.stamp_into(&mut l, b, b, 1.0);
        l
    }

    /// The finished pattern, the constant values summed per slot in stamping order, and the edges;
    /// a structurally empty column is a floating unknown, named from `names`.
    pub(crate) fn finish(self, names: &[String]) -> Result<Stamped, CoreError> {
        let pattern = self.pb.finish().map_err(|c0| CoreError::FloatingNodes {
            nodes: vec![names[c0].clone()],
        })?;
        let mut base_vals = vec![0.0; pattern.nslots];
        for (s, v) in self.stamps {
            base_vals[s] += v;
        }
        Ok(Stamped {
            pattern,
            base_vals,
            edges: self.edges,
        })
    }
}
