//! The steady start: the periodic steady state ([`SteadyState`]) written into the compiled
//! network's state before the first step: inductor and coupled-port currents, capacitor voltages
//! and currents, the node voltages of the t = 0 row, and the lines' past waves (their ring buffers
//! for the steps before the start, and their modal end currents). The first step then continues a
//! periodic solution instead of starting from rest.

use super::Engine;
use crate::elements::{Cur, ElemRef};
use crate::scan::{assemble::mode_y, Complex, SteadyState};
use crate::{Circuit, CoreError, ElementId, ElementKind, NodeId};

type C = Complex<f64>;

/// The circuit an engine was built from as a piece of the whole circuit a start was solved on:
/// the whole circuit itself, or a part of a network split at its lines (`circuit/split.rs`),
/// whose nodes and elements are the whole's under other numbers. A cut line is the whole line
/// in the parts of both its ends (each part's copy with the far end grounded), so a part's line
/// is started from both ends' whole solution, as the unsplit line is.
pub(crate) struct InWhole<'a> {
    /// The whole circuit (the one the steady state or operating point is of).
    pub whole: &'a Circuit,
    /// Per node of the engine's circuit: the whole circuit's node.
    pub node: Vec<NodeId>,
    /// Per element of the engine's circuit: the whole circuit's element.
    pub elem: Vec<ElementId>,
}

impl<'a> InWhole<'a> {
    /// The whole circuit as the engine's own.
    pub(crate) fn identity(c: &'a Circuit) -> InWhole<'a> {
        InWhole {
            whole: c,
            node: (0..c.node_count() as u32).map(NodeId).collect(),
            elem: c.element_ids().collect(),
        }
    }

    /// Engine element `ei`: the whole circuit's index and kind.
    fn element(&self, ei: usize) -> (usize, &'a ElementKind) {
        let w = self.elem[ei].index();
        (w, &self.whole.elements[w].kind)
    }
}

impl Engine {
    /// Write the steady state `ss` of `map.whole` into the state at t = 0 of this engine (built
    /// from the whole or from a part of it, as `map` says). Call before the first step.
    pub(crate) fn start_steady(
        &mut self,
        map: &InWhole<'_>,
        ss: &SteadyState,
    ) -> Result<(), CoreError> {
        if self.step != 0 || self.t != 0.0 {
            return Err(CoreError::InvalidOption {
                what: "steady start",
                reason: "the simulation has already advanced".into(),
            });
        }
        self.steady_started = true;
        for (n, &k) in self.node_map.iter().enumerate().skip(1) {
            // an inner node of a merged chain is derived from its ends and the chain's current
            let derived = matches!(self.derived.get(n), Some(Some(_)));
            if !derived && (k as usize) < self.cur.x.len() {
                self.cur.x[k as usize] = ss.voltage(map.node[n], 0.0);
            }
        }
        for ei in 0..self.elem.len() {
            let (we, kind) = map.element(ei);
            match (kind, &self.elem[ei]) {
                (ElementKind::Inductor { .. }, r) => {
                    let i = ss.branch_current(we, 0, 0.0);
                    match *r {
                        ElemRef::Cur(Cur::Rl(k)) => self.cur.rl_i[k as usize] = i,
                        ElemRef::Chain {
                            cur: Cur::Rl(k),
                            sign,
                        } => self.cur.rl_i[k as usize] = sign * i,
                        ElemRef::Cur(Cur::Grp(p)) => self.cur.grp_i[p as usize] = i,
                        _ => {}
                    }
                }
                (ElementKind::Capacitor { a, b, farad, .. }, ElemRef::Cur(Cur::Cap(k))) => {
                    let k = *k as usize;
                    self.cur.cap_v[k] = ss.voltage(*a, 0.0) - ss.voltage(*b, 0.0);
                    self.cur.cap_i[k] =
                        farad * (ss.voltage_rate(*a, 0.0) - ss.voltage_rate(*b, 0.0));
                }
                (ElementKind::CoupledRl { .. }, ElemRef::Group { grp_off, m }) => {
                    for j in 0..*m as usize {
                        self.cur.grp_i[*grp_off as usize + j] = ss.branch_current(we, j, 0.0);
                    }
                }
                (
                    ElementKind::Transformer { .. },
                    ElemRef::Transformer {
                        w1,
                        grp_off,
                        m,
                        series,
                        ..
                    },
                ) => {
                    if *series {
                        if let Cur::Rl(k) = w1 {
                            self.cur.rl_i[*k as usize] = ss.branch_current(we, 0, 0.0);
                        }
                    }
                    for j in 0..*m as usize {
                        self.cur.grp_i[*grp_off as usize + j] = ss.branch_current(we, 1 + j, 0.0);
                    }
                }
                (ElementKind::Line { ends, refs, model }, ElemRef::Line { port0, .. }) => {
                    self.start_line(ss, (ends, refs, model), *port0);
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// A line's past waves and present modal end currents from the steady state: per frequency the
    /// modal voltage phasors of each end (`Ti^T` of the port voltages) and the modal currents of
    /// the exact distributed mode (`mode_y`).
    fn start_line(
        &mut self,
        ss: &SteadyState,
        (ends, refs, model): (&[Vec<NodeId>; 2], &[NodeId; 2], &crate::LineModel),
        port0: u32,
    ) {
        let n = model.conductors();
        for k in 0..n {
            // per frequency: (w, modal voltage phasor per end, modal current phasor per end)
            let mut parts: Vec<(f64, [C; 2], [C; 2])> = Vec::new();
            for (w, v) in ss.parts() {
                let mut vm = [C::new(0.0, 0.0); 2];
                for (e, vme) in vm.iter_mut().enumerate() {
                    for (p, &node) in ends[e].iter().enumerate() {
                        let vp = ss.node_phasor(v, node) - ss.node_phasor(v, refs[e]);
                        *vme += vp * model.ti[p * n + k];
                    }
                }
                let (y11, y12) = mode_y(&model.modes[k], w);
                let im = [y11 * vm[0] + y12 * vm[1], y11 * vm[1] + y12 * vm[0]];
                parts.push((w, vm, im));
            }
            let at = |e: usize, t: f64| -> (f64, f64) {
                let (mut v, mut i) = (0.0, 0.0);
                for (w, vm, im) in &parts {
                    let r = C::from_polar(1.0, w * t);
                    v += (vm[e] * r).re;
                    i += (im[e] * r).re;
                }
                (v, i)
            };
            let m = self.lines.mode_of(port0, k);
            self.lines.prefill_mode(m, self.dt, at);
            for e in 0..2 {
                self.cur.ln_i[2 * m + e] = at(e, 0.0).1;
            }
        }
    }
}
