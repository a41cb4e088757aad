//! Capacitors as trapezoidal companion models, struct-of-arrays: compile, history and update.
//! Knows nothing of other families.

use super::{Cur, ElemRef};
use crate::sim::compile::stamps::Stamper;

/// The capacitors, one entry per capacitor a -> b: `i = g v - ih` with the history current
/// `ih = g v + i` (trapezoidal) or `g v` (backward Euler at half a step).
#[derive(Debug, Clone, Default)]
pub(crate) struct Capacitors {
    /// Terminal a (MNA index).
    pub a: Vec<u32>,
    /// Terminal b (MNA index).
    pub b: Vec<u32>,
    /// Companion conductance `2C/dt`, S.
    pub g: Vec<f64>,
    /// Initial voltages, V (compile only: the first state's values).
    pub ic: Vec<f64>,
}

impl Capacitors {
    /// Number of capacitors.
    pub(crate) fn len(&self) -> usize {
        self.a.len()
    }

    /// Compile a capacitor of `farad` F (initial voltage `ic`, V) between `a` and `b`.
    pub(crate) fn compile(
        &mut self,
        st: &mut Stamper,
        (a, b): (u32, u32),
        farad: f64,
        ic: f64,
        dt: f64,
    ) -> ElemRef {
        let g = 2.0 * farad / dt;
        st.conductance(a, b, g);
        st.edges.push((a, b));
        let k = self.a.len() as u32;
        self.a.push(a);
        self.b.push(b);
        self.g.push(g);
        self.ic.push(ic);
        ElemRef::Cur(Cur::Cap(k))
    }

    /// The history currents of the present state (voltages `v`, currents `i`) into `ih`:
    /// trapezoidal (`trap`) or backward Euler at half a step.
    #[inline]
    pub(crate) fn history(&self, v: &[f64], i: &[f64], ih: &mut [f64], trap: bool) {
        let caps = self.g.iter().zip(v.iter().zip(i.iter())).zip(ih.iter_mut());
        for ((&g, (&v, &i)), ih_out) in caps {
            let gv = g * v;
            *ih_out = if trap { gv + i } else { gv };
        }
    }

    /// The update phase: voltages and currents after the step from the solved voltages `xn` and
    /// the history currents `ih` used by it, and their trapezoidal history currents into `ih_out`.
    #[inline]
    pub(crate) fn update(
        &self,
        xn: &[f64],
        ih: &[f64],
        (v_out, i_out): (&mut [f64], &mut [f64]),
        ih_out: &mut [f64],
    ) {
        let caps = self
            .a
            .iter()
            .zip(&self.b)
            .zip(&self.g)
            .zip(ih)
            .zip(v_out.iter_mut().zip(i_out.iter_mut()))
            .zip(ih_out.iter_mut());
        for (((((&a, &b), &g), &ih), (cv, ci)), ih_out) in caps {
            let v = xn[a as usize] - xn[b as usize];
            let gv = g * v;
            *cv = v;
            *ci = gv - ih;
            *ih_out = gv + *ci;
        }
    }
}
