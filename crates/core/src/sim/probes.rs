//! Probe evaluation: node voltages (derived chain nodes included), element currents from the
//! families' branch currents, the KCL currents of known-node and supernode sources, switch
//! states, and the per-probe plans resolved once in `add_probe`. Reads the state; writes nothing.

use super::api::Probe;
use super::Engine;
use crate::elements::branch::Derived;
use crate::elements::{Cur, ElemRef};
use crate::{ElementId, NodeId};

/// Where a node voltage comes from, resolved once per probe.
#[derive(Debug, Clone, Copy)]
pub(crate) enum NodeRef {
    /// An entry of the solution vector.
    Index(u32),
    /// An inner node of a merged chain.
    Derived(Derived),
    /// Not a node of the circuit (NaN).
    Invalid,
}

/// How a probe is evaluated, resolved once in `Simulation::add_probe` (the same arithmetic as
/// [`Engine::probe`], without its look-ups).
#[derive(Debug, Clone, Copy)]
pub(crate) enum ProbePlan {
    /// v(a) - v(b).
    Voltage(NodeRef, NodeRef),
    /// An elementary branch current, times the sign of a merged chain's member.
    Current(Cur, Option<f64>),
    /// The current of the known-node source `known.list[k]`, with the element's sign.
    KnownSrc(u32, f64),
    /// Any other probe, evaluated by [`Engine::probe`].
    Other(Probe),
}

impl Engine {
    /// The evaluation plan of probe `p`.
    pub(crate) fn plan(&self, p: Probe) -> ProbePlan {
        match p {
            Probe::Voltage(a, b) => ProbePlan::Voltage(self.node_ref(a), self.node_ref(b)),
            Probe::Current(e) => match self.elem.get(e.index()) {
                Some(ElemRef::Cur(c)) => ProbePlan::Current(*c, None),
                Some(ElemRef::Chain { cur, sign }) => ProbePlan::Current(*cur, Some(*sign)),
                Some(ElemRef::KnownSrc { node, sign }) => {
                    ProbePlan::KnownSrc(self.known.pos[*node as usize], *sign)
                }
                Some(ElemRef::Line { port0, .. }) => ProbePlan::Current(Cur::Line(*port0), None),
                Some(ElemRef::Controlled { cur, gain, .. }) => {
                    ProbePlan::Current(*cur, Some(*gain))
                }
                Some(ElemRef::Group { grp_off, .. }) => {
                    ProbePlan::Current(Cur::Grp(*grp_off), None)
                }
                _ => ProbePlan::Other(p),
            },
            Probe::LineCurrent(e, k) => match self.elem.get(e.index()) {
                Some(ElemRef::Line { port0, ports }) if k < *ports as usize => {
                    ProbePlan::Current(Cur::Line(port0 + k as u32), None)
                }
                _ => ProbePlan::Other(p),
            },
            _ => ProbePlan::Other(p),
        }
    }

    /// The value of a planned probe at the current time point.
    #[inline]
    pub(crate) fn plan_value(&self, p: &ProbePlan) -> f64 {
        match p {
            ProbePlan::Voltage(a, b) => self.node_ref_value(a) - self.node_ref_value(b),
            ProbePlan::Current(c, None) => self.cur_value(*c),
            ProbePlan::Current(c, Some(sign)) => sign * self.cur_value(*c),
            ProbePlan::KnownSrc(k, sign) => self.known_src_current(*k as usize, *sign),
            ProbePlan::Other(p) => self.probe(*p),
        }
    }

    fn node_ref(&self, n: NodeId) -> NodeRef {
        match (self.derived.get(n.index()), self.node_map.get(n.index())) {
            (Some(Some(d)), _) => NodeRef::Derived(*d),
            (_, Some(&i)) => NodeRef::Index(i),
            _ => NodeRef::Invalid,
        }
    }

    #[inline]
    fn node_ref_value(&self, r: &NodeRef) -> f64 {
        match r {
            NodeRef::Index(i) => self.cur.x[*i as usize],
            NodeRef::Derived(d) => {
                let (va, vb) = (self.cur.x[d.a as usize], self.cur.x[d.b as usize]);
                let i = self.cur_value(d.cur);
                d.voltage(va, vb, i)
            }
            NodeRef::Invalid => f64::NAN,
        }
    }

    /// Voltage of node `n` at the current time point, V (NaN for a node not of the circuit).
    pub(crate) fn node_voltage(&self, n: NodeId) -> f64 {
        if let Some(Some(d)) = self.derived.get(n.index()) {
            let (va, vb) = (self.cur.x[d.a as usize], self.cur.x[d.b as usize]);
            let i = self.cur_value(d.cur);
            return d.voltage(va, vb, i);
        }
        self.node_map
            .get(n.index())
            .map(|&i| self.cur.x[i as usize])
            .unwrap_or(f64::NAN)
    }

    #[inline]
    pub(super) fn cur_value(&self, c: Cur) -> f64 {
        let x = &self.cur.x;
        match c {
            Cur::Res { a, b, g } => g * (x[a as usize] - x[b as usize]),
            Cur::Rl(k) => self.cur.rl_i[k as usize],
            Cur::Cap(k) => self.cur.cap_i[k as usize],
            Cur::Grp(k) => self.cur.grp_i[k as usize],
            Cur::Mna(k) => x[k as usize],
            Cur::Isrc { src } => self.sources.val[src as usize],
            Cur::Sw(k) => self.switches.current(x, k as usize),
            Cur::Line(k) => self.lines.current(k as usize, &self.cur.ln_i),
            Cur::Nl(k) => self.cur.nl_i[k as usize],
            Cur::Sat(k) => self.cur.sat_i[k as usize],
        }
    }

    /// Current of element `e` (port `port` of a transformer) at the current time point, A.
    pub(crate) fn element_current(&self, e: ElementId, port: usize) -> f64 {
        let x = &self.cur.x;
        match self.elem.get(e.index()) {
            Some(ElemRef::Cur(c)) => self.cur_value(*c),
            Some(ElemRef::Chain { cur, sign }) => sign * self.cur_value(*cur),
            Some(ElemRef::KnownSrc { node, sign }) => {
                self.known_src_current(self.known.pos[*node as usize] as usize, *sign)
            }
            Some(ElemRef::OffSrc { k }) => self.off_current(*k as usize),
            Some(ElemRef::Switch(k)) => self.switches.current(x, *k as usize),
            Some(ElemRef::Igbt { sw, d }) => {
                self.switches.current(x, *sw as usize) - self.switches.current(x, *d as usize)
            }
            Some(ElemRef::Transformer {
                w1,
                rm,
                grp_off,
                m,
                series,
            }) => {
                if port == 0 {
                    if *series {
                        self.cur_value(*w1)
                    } else {
                        self.cur.grp_i[*grp_off as usize]
                            + rm.map(|r| self.cur_value(r)).unwrap_or(0.0)
                    }
                } else if port < *m as usize {
                    self.cur.grp_i[*grp_off as usize + port]
                } else {
                    f64::NAN
                }
            }
            Some(ElemRef::Controlled { cur, gain, .. }) => gain * self.cur_value(*cur),
            Some(ElemRef::Group { grp_off, m }) if port < *m as usize => {
                self.cur.grp_i[*grp_off as usize + port]
            }
            Some(ElemRef::Line { port0, ports }) if port < *ports as usize => {
                self.lines.current(*port0 as usize + port, &self.cur.ln_i)
            }
            _ => f64::NAN,
        }
    }

    /// Current of the source fixing known node `known.list[k]` (KCL over its incident branches),
    /// with the element's `sign`.
    #[inline]
    fn known_src_current(&self, k: usize, sign: f64) -> f64 {
        let s: f64 = self.known.inc[k]
            .iter()
            .map(|&(c, sg)| sg * self.cur_value(c))
            .sum();
        -sign * s
    }

    /// Current pos->neg through the eliminated source of supernode member `k`, A: KCL at its node over
    /// the other elements and the sources hanging off it (recursively).
    fn off_current(&self, k: usize) -> f64 {
        let sn = &self.supernodes;
        let mut s: f64 = sn.inc[k]
            .iter()
            .map(|&(c, sg)| sg * self.cur_value(c))
            .sum();
        for &ch in &sn.children[k] {
            s -= sn.members[ch as usize].sign * self.off_current(ch as usize);
        }
        -sn.members[k].sign * s
    }

    /// Whether switch / diode / IGBT pair `e` conducts.
    pub(crate) fn switch_state(&self, e: ElementId) -> bool {
        let on = &self.switches.on;
        match self.elem.get(e.index()) {
            Some(ElemRef::Switch(k)) => on[*k as usize],
            Some(ElemRef::Igbt { sw, d }) => on[*sw as usize] || on[*d as usize],
            _ => false,
        }
    }

    /// The value of probe `p` at the current time point.
    pub(crate) fn probe(&self, p: Probe) -> f64 {
        match p {
            Probe::Voltage(a, b) => self.node_voltage(a) - self.node_voltage(b),
            Probe::Current(e) => self.element_current(e, 0),
            Probe::WindingCurrent(e, k) | Probe::LineCurrent(e, k) => self.element_current(e, k),
            Probe::SwitchState(e) => f64::from(u8::from(self.switch_state(e))),
            Probe::Energy(e) => match self.elem.get(e.index()) {
                Some(ElemRef::Cur(Cur::Nl(k))) => self.cur.nl_e[*k as usize],
                _ => f64::NAN,
            },
            Probe::Flux(e) => match self.elem.get(e.index()) {
                Some(ElemRef::Cur(Cur::Sat(k))) => {
                    let k = *k as usize;
                    self.sat.flux(k, self.cur.sat_i[k])
                }
                _ => f64::NAN,
            },
        }
    }
}
