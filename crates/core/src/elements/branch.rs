//! Resistive and R-L branches: resistors (stamped once, no state), uncoupled inductors, merged
//! series R-L chains (with their derived inner nodes) and transformer leakage branches as
//! trapezoidal companion models. Knows nothing of switches, sources or coupled groups.

use super::{Cur, ElemRef};
use crate::sim::compile::stamps::Stamper;

/// The R-L branches, struct-of-arrays, one entry per branch a -> b: `i = g v + ih` with the
/// history current `ih = g (v + kt i)` (trapezoidal) or `g kb i` (backward Euler at half a step).
#[derive(Debug, Clone, Default)]
pub(crate) struct RlBranches {
    /// Terminal a (MNA index).
    pub a: Vec<u32>,
    /// Terminal b (MNA index).
    pub b: Vec<u32>,
    /// Companion conductance `1 / (R + 2L/dt)`, S.
    pub g: Vec<f64>,
    /// Trapezoidal history constant `2L/dt - R`, ohm.
    pub kt: Vec<f64>,
    /// Backward-Euler half-step history constant `2L/dt`, ohm.
    pub kb: Vec<f64>,
    /// Initial currents, A (compile only: the first state's values).
    pub ic: Vec<f64>,
}

/// An eliminated inner node of a series chain: v = v(a) - r_before i - lfrac (v(a) - v(b) - r i).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Derived {
    /// The chain's end a (MNA index).
    pub a: u32,
    /// The chain's end b (MNA index).
    pub b: u32,
    /// The chain's current.
    pub cur: Cur,
    /// Resistance between a and the node, ohm.
    pub r_before: f64,
    /// Inductance between a and the node over the chain's inductance (0 without inductance).
    pub lfrac: f64,
    /// The chain's resistance, ohm.
    pub r: f64,
}

impl Derived {
    /// The node's voltage from the ends' voltages `va`, `vb` (V) and the chain current `i` (A).
    #[inline]
    pub(crate) fn voltage(&self, va: f64, vb: f64, i: f64) -> f64 {
        va - self.r_before * i - self.lfrac * (va - vb - self.r * i)
    }
}

/// The trapezoidal history current of an R-L branch (conductance `g`, constant `kt`) with voltage
/// `v` and current `i`: one expression for the update phase and the history phase, whose bits must
/// agree.
#[inline(always)]
fn rl_trap_history(g: f64, kt: f64, v: f64, i: f64) -> f64 {
    g * (v + kt * i)
}

impl RlBranches {
    /// Number of branches.
    pub(crate) fn len(&self) -> usize {
        self.a.len()
    }

    /// Add a branch with its constants; returns its index.
    fn push(&mut self, (a, b): (u32, u32), g: f64, kt: f64, kb: f64, ic: f64) -> u32 {
        let k = self.a.len() as u32;
        self.a.push(a);
        self.b.push(b);
        self.g.push(g);
        self.kt.push(kt);
        self.kb.push(kb);
        self.ic.push(ic);
        k
    }

    /// Compile an uncoupled inductor of `henry` H (initial current `ic`, A) between `a` and `b`.
    pub(crate) fn compile_inductor(
        &mut self,
        st: &mut Stamper,
        (a, b): (u32, u32),
        henry: f64,
        ic: f64,
        dt: f64,
    ) -> ElemRef {
        let g = dt / (2.0 * henry);
        st.conductance(a, b, g);
        let k = self.push((a, b), g, 2.0 * henry / dt, 2.0 * henry / dt, ic);
        ElemRef::Cur(Cur::Rl(k))
    }

    /// Compile a series R-L branch of `r` ohm and `l` H (`l` > 0) between `a` and `b`.
    pub(crate) fn compile_rl(
        &mut self,
        st: &mut Stamper,
        (a, b): (u32, u32),
        (r, l): (f64, f64),
        ic: f64,
        dt: f64,
    ) -> Cur {
        let z = r + 2.0 * l / dt;
        st.conductance(a, b, 1.0 / z);
        Cur::Rl(self.push((a, b), 1.0 / z, 2.0 * l / dt - r, 2.0 * l / dt, ic))
    }

    /// The history currents of the present state (voltages from `x`, currents `i`) into `ih`:
    /// trapezoidal (`trap`) or backward Euler at half a step.
    #[inline]
    pub(crate) fn history(&self, x: &[f64], i: &[f64], ih: &mut [f64], trap: bool) {
        // (zipped slices: no bounds checks on the branch arrays; separate loops per method)
        let rl = self
            .a
            .iter()
            .zip(&self.b)
            .zip(&self.g)
            .zip(i.iter().zip(ih.iter_mut()));
        if trap {
            for ((((&a, &b), &g), (&i, ih_out)), &kt) in rl.zip(&self.kt) {
                *ih_out = rl_trap_history(g, kt, x[a as usize] - x[b as usize], i);
            }
        } else {
            for ((((_, _), &g), (&i, ih_out)), &kb) in rl.zip(&self.kb) {
                *ih_out = g * kb * i;
            }
        }
    }

    /// The update phase: the currents after the step from the solved voltages `xn` and the
    /// history currents `ih` used by it into `i_out`, and their trapezoidal history currents for
    /// the next step into `ih_out` (the expression of [`RlBranches::history`] on the same values).
    #[inline]
    pub(crate) fn update(&self, xn: &[f64], ih: &[f64], i_out: &mut [f64], ih_out: &mut [f64]) {
        let rl = self
            .a
            .iter()
            .zip(&self.b)
            .zip(self.g.iter().zip(&self.kt))
            .zip(ih)
            .zip(i_out.iter_mut().zip(ih_out.iter_mut()));
        for ((((&a, &b), (&g, &kt)), &ih), (out, ih_out)) in rl {
            let v = xn[a as usize] - xn[b as usize];
            let i = g * v + ih;
            *out = i;
            *ih_out = rl_trap_history(g, kt, v, i);
        }
    }
}

/// Compile a resistor of `ohm` between `a` and `b` (a constant stamp, no state).
pub(crate) fn compile_resistor(st: &mut Stamper, (a, b): (u32, u32), ohm: f64) -> ElemRef {
    st.conductance(a, b, 1.0 / ohm);
    st.edges.push((a, b));
    ElemRef::Cur(Cur::Res { a, b, g: 1.0 / ohm })
}
