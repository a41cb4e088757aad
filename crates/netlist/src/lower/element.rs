//! Element lowering: one flat netlist element to its `emt-core` builder call(s), recording the names
//! that `i(...)` probes resolve to and what the netlist's controller drives. Node numbering is the
//! caller's (`build`); values pass through unchanged.

use super::control::{Gate, NetlistControl};
use super::{conn, LM_ABSENT};
use crate::elab::ElementKind;
use emt_core::{
    Circuit, Controlled, CoreError, DiodeModel, ElementId, SwitchModel, ThreePhaseWinding,
    VSwitchModel, Winding,
};
use std::collections::HashMap;

/// The lowering state: the circuit being built and the tables `Built` keeps.
pub(super) struct Lowering {
    /// The circuit being built.
    pub(super) c: Circuit,
    /// Netlist current names to (element, winding index).
    pub(super) currents: HashMap<String, (ElementId, Option<usize>)>,
    /// The netlist's controller being set up.
    pub(super) control: NetlistControl,
}

impl Lowering {
    /// Add element `name` (anything but a coupling, which needs all inductors first).
    pub(super) fn element(&mut self, name: &str, kind: &ElementKind) -> Result<(), CoreError> {
        match kind {
            ElementKind::Resistor { a, b, ohm } => {
                let (a, b) = (self.c.node(a), self.c.node(b));
                let id = self.c.add_resistor(name, a, b, *ohm)?;
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::Inductor { a, b, henry, ic } => {
                let (a, b) = (self.c.node(a), self.c.node(b));
                let id = self.c.add_inductor(name, a, b, *henry, *ic)?;
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::Nlind { a, b, curve, phi0 } => {
                let (a, b) = (self.c.node(a), self.c.node(b));
                let id = self.c.add_saturable_inductor(name, a, b, curve, *phi0)?;
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::Capacitor { a, b, farad, ic } => {
                let (a, b) = (self.c.node(a), self.c.node(b));
                let id = self.c.add_capacitor(name, a, b, *farad, *ic)?;
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::Coupling { .. } => {}
            ElementKind::Vsource {
                pos,
                neg,
                wave: w,
                init,
            }
            | ElementKind::Isource {
                pos,
                neg,
                wave: w,
                init,
            } => {
                let (p, m) = (self.c.node(pos), self.c.node(neg));
                let id = if matches!(kind, ElementKind::Vsource { .. }) {
                    self.c.add_voltage_source(name, p, m, w.clone())?
                } else {
                    self.c.add_current_source(name, p, m, w.clone())?
                };
                if let Some(init) = init {
                    self.control.inits.push((id, *init));
                }
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::VSwitch {
                a,
                b,
                cp,
                cn,
                vt,
                vh,
                ron,
                roff,
                on,
            } => {
                let (a, b, cp, cn) = (
                    self.c.node(a),
                    self.c.node(b),
                    self.c.node(cp),
                    self.c.node(cn),
                );
                let m = VSwitchModel {
                    vt: *vt,
                    vh: *vh,
                    ron: *ron,
                    roff: *roff,
                };
                let id = self.c.add_voltage_switch(name, a, b, cp, cn, m, *on)?;
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::Diode {
                anode,
                cathode,
                ron,
                roff,
                vf,
            } => {
                let (a, k) = (self.c.node(anode), self.c.node(cathode));
                let id = self.c.add_diode(
                    name,
                    a,
                    k,
                    DiodeModel {
                        ron: *ron,
                        roff: *roff,
                        vf: *vf,
                    },
                )?;
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::SpiceDiode { anode, cathode, d } => {
                let (a, k) = (self.c.node(anode), self.c.node(cathode));
                let id = self.c.add_spice_diode(name, a, k, *d)?;
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::Behav {
                pos,
                neg,
                ops,
                sense,
                voltage,
            } => {
                let (a, b) = (self.c.node(pos), self.c.node(neg));
                let sense: Vec<_> = sense
                    .iter()
                    .map(|(p, q)| (self.c.node(p), self.c.node(q)))
                    .collect();
                let expr =
                    emt_core::behav::Expr::new(ops.clone(), sense.len() + 1).map_err(|_| {
                        CoreError::InvalidValue {
                            element: name.to_string(),
                            what: "behavioural expression program",
                            value: ops.len() as f64,
                        }
                    })?;
                let law = emt_core::BehavLaw { expr, sense };
                let id = if *voltage {
                    self.c.add_behavioural_voltage(name, (a, b), law)?
                } else {
                    self.c.add_behavioural_current(name, (a, b), law)?
                };
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::Mov { a, b, law } => {
                let (a, b) = (self.c.node(a), self.c.node(b));
                let id = self.c.add_arrester(name, (a, b), law.clone())?;
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::Vsrc3 { .. } | ElementKind::Xfmr { .. } | ElementKind::Xfmr3 { .. } => {
                self.polyphase(name, kind)?
            }
            ElementKind::Breaker { .. } | ElementKind::Switch { .. } | ElementKind::Igbt { .. } => {
                self.switch(name, kind)?
            }
            ElementKind::Line { .. } => self.line(name, kind)?,
            // after every element (an F or H may name a source defined later): `controlled`
            ElementKind::Controlled { .. } | ElementKind::CSwitch { .. } => {}
        }
        Ok(())
    }

    /// Three-phase sources and transformers: several core elements or windings under one name.
    fn polyphase(&mut self, name: &str, kind: &ElementKind) -> Result<(), CoreError> {
        match kind {
            ElementKind::Vsrc3 {
                abc,
                n,
                vll,
                freq,
                phase_deg,
            } => {
                let abc_id = [
                    self.c.node(&abc[0]),
                    self.c.node(&abc[1]),
                    self.c.node(&abc[2]),
                ];
                let nn = self.c.node(n);
                let ids = self
                    .c
                    .add_three_phase_source(name, abc_id, nn, *vll, *freq, *phase_deg)?;
                for (id, ph) in ids.iter().zip(["a", "b", "c"]) {
                    self.currents.insert(format!("{name}.{ph}"), (*id, None));
                }
            }
            ElementKind::Xfmr {
                windings,
                rm,
                lm,
                sat,
            } => {
                let ws: Vec<Winding> = windings
                    .iter()
                    .map(|w| Winding {
                        pos: self.c.node(&w.pos),
                        neg: self.c.node(&w.neg),
                        v_rated: w.v,
                        r: w.r,
                        l_leak: w.l,
                    })
                    .collect();
                let lm = if lm.is_finite() { *lm } else { LM_ABSENT };
                let id = self.c.add_transformer(name, &ws, *rm, lm)?;
                self.currents.insert(name.into(), (id, Some(0)));
                for k in 0..ws.len() {
                    self.currents
                        .insert(format!("{name}.{}", k + 1), (id, Some(k)));
                }
                if let Some(s) = sat {
                    self.saturable_core(name, id, &s.curve, s.phi0[0])?;
                }
            }
            ElementKind::Xfmr3 { sides, rm, lm, sat } => {
                let ss: Vec<ThreePhaseWinding> = sides
                    .iter()
                    .map(|s| ThreePhaseWinding {
                        abc: [
                            self.c.node(&s.abc[0]),
                            self.c.node(&s.abc[1]),
                            self.c.node(&s.abc[2]),
                        ],
                        conn: conn(s.conn),
                        v_ll_rated: s.vll,
                        r: s.r,
                        l_leak: s.l,
                    })
                    .collect();
                let lm = if lm.is_finite() { *lm } else { LM_ABSENT };
                let ids = self.c.add_three_phase_transformer(name, &ss, *rm, lm)?;
                for (k, (id, ph)) in ids.iter().zip(["a", "b", "c"]).enumerate() {
                    self.currents.insert(format!("{name}.{ph}"), (*id, Some(0)));
                    for k in 0..ss.len() {
                        self.currents
                            .insert(format!("{name}.{ph}.{}", k + 1), (*id, Some(k)));
                    }
                    if let Some(s) = sat {
                        let unit = format!("{name}.{ph}");
                        self.saturable_core(&unit, *id, &s.curve, s.phi0[k])?;
                    }
                }
            }
            _ => unreachable!("polyphase called for another kind"),
        }
        Ok(())
    }

    /// The saturable core `<unit>.sat` of transformer (unit) `id`: a saturable inductor across its
    /// magnetising branch (behind winding 1's series impedance, in parallel with `lm`), the curve
    /// in winding 1's amperes and flux linkage.
    fn saturable_core(
        &mut self,
        unit: &str,
        id: ElementId,
        curve: &[(f64, f64)],
        phi0: f64,
    ) -> Result<(), CoreError> {
        let Some(emt_core::ElementKind::Transformer { windings, mid, .. }) =
            self.c.element_kind(id)
        else {
            return Err(CoreError::WrongElement {
                element: unit.to_string(),
                reason: "not a transformer".into(),
            });
        };
        let (w1, mid) = (windings[0], *mid);
        if mid == w1.pos {
            // without a series branch, i(unit.1) would not include the core's current
            return Err(CoreError::WrongElement {
                element: unit.to_string(),
                reason: "`sat=` needs a series resistance or leakage inductance on winding 1 \
                         (the saturable core sits behind it)"
                    .into(),
            });
        }
        let name = format!("{unit}.sat");
        let sid = self
            .c
            .add_saturable_inductor(&name, mid, w1.neg, curve, phi0)?;
        self.currents.insert(name, (sid, None));
        Ok(())
    }

    /// Breakers, gate switches and IGBTs: switches whose state a time table or a controller sets.
    fn switch(&mut self, name: &str, kind: &ElementKind) -> Result<(), CoreError> {
        match kind {
            ElementKind::Breaker {
                a,
                b,
                times,
                closed,
                izero,
                ron,
                roff,
            } => {
                let (a, b) = (self.c.node(a), self.c.node(b));
                let m = SwitchModel {
                    ron: *ron,
                    roff: *roff,
                };
                let id = self
                    .c
                    .add_time_switch(name, a, b, m, *closed, times.clone(), *izero)?;
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::Switch {
                a,
                b,
                closed,
                ron,
                roff,
            } => {
                let (a, b) = (self.c.node(a), self.c.node(b));
                let m = SwitchModel {
                    ron: *ron,
                    roff: *roff,
                };
                let id = self.c.add_gate_switch(name, a, b, m)?;
                if *closed {
                    self.control.closed.push(id);
                }
                self.currents.insert(name.into(), (id, None));
            }
            ElementKind::Igbt {
                c: col,
                e: emi,
                ctrl,
                vt,
                vh,
                ron,
                roff,
                rd,
                vfd,
            } => {
                let (a, b) = (self.c.node(col), self.c.node(emi));
                let sw = SwitchModel {
                    ron: *ron,
                    roff: *roff,
                };
                let d = DiodeModel {
                    ron: *rd,
                    roff: *roff,
                    vf: *vfd,
                };
                let id = self.c.add_igbt_diode(name, a, b, sw, d)?;
                if let Some((cp, cn)) = ctrl {
                    let (cp, cn) = (self.c.node(cp), self.c.node(cn));
                    self.control.gates.push(Gate {
                        id,
                        cp,
                        cn,
                        vt: *vt,
                        vh: *vh,
                        on: false,
                    });
                }
                self.currents.insert(name.into(), (id, None));
            }
            _ => unreachable!("switch called for another kind"),
        }
        Ok(())
    }
}

impl Lowering {
    /// A controlled source (after every other element, so that an F or H finds its source);
    /// an unknown controlling source is an error naming it.
    pub(super) fn controlled(&mut self, name: &str, kind: &ElementKind) -> Result<(), CoreError> {
        if let ElementKind::CSwitch {
            a,
            b,
            vsrc,
            it,
            ih,
            ron,
            roff,
            on,
        } = kind
        {
            let vs = self.source_id(name, vsrc)?;
            let (a, b) = (self.c.node(a), self.c.node(b));
            let m = VSwitchModel {
                vt: *it,
                vh: *ih,
                ron: *ron,
                roff: *roff,
            };
            let id = self.c.add_current_switch(name, (a, b), vs, m, *on)?;
            self.currents.insert(name.into(), (id, None));
            return Ok(());
        }
        let ElementKind::Controlled {
            kind: letter,
            pos,
            neg,
            ctrl_nodes,
            ctrl_source,
            gain,
        } = kind
        else {
            return Ok(());
        };
        let (p, m) = (self.c.node(pos), self.c.node(neg));
        let by = match (ctrl_nodes, ctrl_source) {
            (Some((a, b)), _) => {
                let (cp, cn) = (self.c.node(a), self.c.node(b));
                if *letter == 'e' {
                    Controlled::Vcvs { cp, cn }
                } else {
                    Controlled::Vccs { cp, cn }
                }
            }
            (None, Some(v)) => {
                let vsrc = self.source_id(name, v)?;
                if *letter == 'f' {
                    Controlled::Cccs { vsrc }
                } else {
                    Controlled::Ccvs { vsrc }
                }
            }
            (None, None) => return Ok(()),
        };
        let id = self.c.add_controlled_source(name, (p, m), by, *gain)?;
        self.currents.insert(name.into(), (id, None));
        Ok(())
    }
}

impl Lowering {
    /// The element id of the controlling source `v` of element `name` (an error naming it when
    /// it does not exist).
    fn source_id(&self, name: &str, v: &str) -> Result<ElementId, CoreError> {
        match self.currents.get(v) {
            Some(&(id, _)) => Ok(id),
            None => Err(CoreError::WrongElement {
                element: name.to_string(),
                reason: format!("its controlling voltage source `{v}` does not exist"),
            }),
        }
    }
}
