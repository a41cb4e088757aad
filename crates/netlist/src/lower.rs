//! Lowering: a validated [`Netlist`] to `emt-core` builder calls, probes to core [`Probe`]s, and the
//! small controller that drives netlist-gated IGBTs and initialises controller-set sources.

use crate::diag::{Diagnostic, Severity};
use crate::elab::{Conn, ElementKind, Netlist, Wave};
use crate::parse::ProbeWhat;
use crate::NetlistError;
use emt_core::{
    Circuit, Connection, ControlIo, Controller, DiodeModel, ElementId, NodeId, Probe, SwitchModel,
    ThreePhaseWinding, VSwitchModel, Waveform, Winding,
};
use std::collections::HashMap;

/// Magnetising inductance used when a transformer's `lm` is omitted, H (practically no magnetising
/// current: 1e6 H draws 35 uA at 11 kV, 50 Hz).
pub const LM_ABSENT: f64 = 1e6;

/// A netlist lowered to an `emt-core` circuit, with the name tables needed to resolve probes.
#[derive(Debug, Clone)]
pub struct Built {
    /// The circuit, ready for [`emt_core::Simulation::new`].
    pub circuit: Circuit,
    /// Netlist current names (`r1`, `vs.a`, `t1.2`, `tx.a.1`) to (element, winding index).
    currents: HashMap<String, (ElementId, Option<usize>)>,
    /// The netlist's own controller (IGBT gates from `ctrl=`, initial values of `.emt vext/iext`).
    pub control: NetlistControl,
}

/// Drives `.emt igbt ... ctrl=cp,cn` gates from their control voltage (comparator with hysteresis,
/// evaluated every step, acting from the next step), sets the `init=` values of `.emt vext`/`iext`
/// sources and closes the `.emt switch ... closed` switches at t = 0 (from the first step on).
#[derive(Debug, Clone, Default)]
pub struct NetlistControl {
    gates: Vec<Gate>,
    inits: Vec<(ElementId, f64)>,
    closed: Vec<ElementId>,
    started: bool,
}

#[derive(Debug, Clone)]
struct Gate {
    id: ElementId,
    cp: NodeId,
    cn: NodeId,
    vt: f64,
    vh: f64,
    on: bool,
}

impl NetlistControl {
    /// Whether there is anything to drive (otherwise the controller need not be passed to `run`).
    pub fn is_needed(&self) -> bool {
        !self.gates.is_empty() || !self.inits.is_empty() || !self.closed.is_empty()
    }
}

impl Controller for NetlistControl {
    fn update(&mut self, _t: f64, io: &mut ControlIo<'_>) {
        if !self.started {
            self.started = true;
            for &(id, v) in &self.inits {
                io.set_source(id, v);
            }
            for &id in &self.closed {
                io.set_gate(id, true, None);
            }
        }
        for g in &mut self.gates {
            let v = io.voltage(g.cp, g.cn);
            let on = if g.on {
                v >= g.vt - g.vh
            } else {
                v > g.vt + g.vh
            };
            if on != g.on {
                g.on = on;
                io.set_gate(g.id, on, None);
            }
        }
    }
}

fn wave(w: &Wave) -> Waveform {
    match w {
        Wave::Dc(v) => Waveform::Dc(*v),
        Wave::Sin {
            vo,
            va,
            freq,
            td,
            theta,
            phase_deg,
        } => Waveform::Sin {
            vo: *vo,
            va: *va,
            freq: *freq,
            td: *td,
            theta: *theta,
            phase_deg: *phase_deg,
        },
        Wave::Pulse {
            v1,
            v2,
            td,
            tr,
            tf,
            pw,
            per,
        } => Waveform::Pulse {
            v1: *v1,
            v2: *v2,
            td: *td,
            tr: *tr,
            tf: *tf,
            pw: *pw,
            per: *per,
        },
        Wave::Pwl {
            points,
            repeat_from,
        } => Waveform::Pwl {
            points: points.clone(),
            repeat_from: *repeat_from,
        },
        Wave::External(_) => Waveform::External,
    }
}

fn conn(c: Conn) -> Connection {
    match c {
        Conn::Y => Connection::Y,
        Conn::Yg => Connection::Yg,
        Conn::D => Connection::Delta,
    }
}

/// Build the `emt-core` circuit. A value the core rejects becomes an error at the element's position.
pub fn build(netlist: &Netlist) -> Result<Built, NetlistError> {
    let mut c = Circuit::new();
    let mut currents: HashMap<String, (ElementId, Option<usize>)> = HashMap::new();
    let mut control = NetlistControl::default();
    let mut diags = Vec::new();
    // top-level nodes first, in netlist order, so that node numbering follows the file
    for n in &netlist.top_nodes {
        c.node(n);
    }
    for e in &netlist.elements {
        let name = e.name.as_str();
        if matches!(e.kind, ElementKind::Coupling { .. }) {
            continue; // after all inductors exist
        }
        let r: Result<(), emt_core::CoreError> = (|| {
            match &e.kind {
                ElementKind::Resistor { a, b, ohm } => {
                    let (a, b) = (c.node(a), c.node(b));
                    let id = c.add_resistor(name, a, b, *ohm)?;
                    currents.insert(name.into(), (id, None));
                }
                ElementKind::Inductor { a, b, henry, ic } => {
                    let (a, b) = (c.node(a), c.node(b));
                    let id = c.add_inductor(name, a, b, *henry, *ic)?;
                    currents.insert(name.into(), (id, None));
                }
                ElementKind::Capacitor { a, b, farad, ic } => {
                    let (a, b) = (c.node(a), c.node(b));
                    let id = c.add_capacitor(name, a, b, *farad, *ic)?;
                    currents.insert(name.into(), (id, None));
                }
                ElementKind::Coupling { .. } => {}
                ElementKind::Vsource { pos, neg, wave: w }
                | ElementKind::Isource { pos, neg, wave: w } => {
                    let (p, m) = (c.node(pos), c.node(neg));
                    let id = if matches!(e.kind, ElementKind::Vsource { .. }) {
                        c.add_voltage_source(name, p, m, wave(w))?
                    } else {
                        c.add_current_source(name, p, m, wave(w))?
                    };
                    if let Wave::External(init) = w {
                        control.inits.push((id, *init));
                    }
                    currents.insert(name.into(), (id, None));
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
                    let (a, b, cp, cn) = (c.node(a), c.node(b), c.node(cp), c.node(cn));
                    let m = VSwitchModel {
                        vt: *vt,
                        vh: *vh,
                        ron: *ron,
                        roff: *roff,
                    };
                    let id = c.add_voltage_switch(name, a, b, cp, cn, m, *on)?;
                    currents.insert(name.into(), (id, None));
                }
                ElementKind::Diode {
                    anode,
                    cathode,
                    ron,
                    roff,
                    vf,
                } => {
                    let (a, k) = (c.node(anode), c.node(cathode));
                    let id = c.add_diode(
                        name,
                        a,
                        k,
                        DiodeModel {
                            ron: *ron,
                            roff: *roff,
                            vf: *vf,
                        },
                    )?;
                    currents.insert(name.into(), (id, None));
                }
                ElementKind::Vsrc3 {
                    abc,
                    n,
                    vll,
                    freq,
                    phase_deg,
                } => {
                    let abc_id = [c.node(&abc[0]), c.node(&abc[1]), c.node(&abc[2])];
                    let nn = c.node(n);
                    let ids =
                        c.add_three_phase_source(name, abc_id, nn, *vll, *freq, *phase_deg)?;
                    for (id, ph) in ids.iter().zip(["a", "b", "c"]) {
                        currents.insert(format!("{name}.{ph}"), (*id, None));
                    }
                }
                ElementKind::Xfmr { windings, rm, lm } => {
                    let ws: Vec<Winding> = windings
                        .iter()
                        .map(|w| Winding {
                            pos: c.node(&w.pos),
                            neg: c.node(&w.neg),
                            v_rated: w.v,
                            r: w.r,
                            l_leak: w.l,
                        })
                        .collect();
                    let lm = if lm.is_finite() { *lm } else { LM_ABSENT };
                    let id = c.add_transformer(name, &ws, *rm, lm)?;
                    currents.insert(name.into(), (id, Some(0)));
                    for k in 0..ws.len() {
                        currents.insert(format!("{name}.{}", k + 1), (id, Some(k)));
                    }
                }
                ElementKind::Xfmr3 { sides, rm, lm } => {
                    let ss: Vec<ThreePhaseWinding> = sides
                        .iter()
                        .map(|s| ThreePhaseWinding {
                            abc: [c.node(&s.abc[0]), c.node(&s.abc[1]), c.node(&s.abc[2])],
                            conn: conn(s.conn),
                            v_ll_rated: s.vll,
                            r: s.r,
                            l_leak: s.l,
                        })
                        .collect();
                    let lm = if lm.is_finite() { *lm } else { LM_ABSENT };
                    let ids = c.add_three_phase_transformer(name, &ss, *rm, lm)?;
                    for (id, ph) in ids.iter().zip(["a", "b", "c"]) {
                        currents.insert(format!("{name}.{ph}"), (*id, Some(0)));
                        for k in 0..ss.len() {
                            currents.insert(format!("{name}.{ph}.{}", k + 1), (*id, Some(k)));
                        }
                    }
                }
                ElementKind::Breaker {
                    a,
                    b,
                    times,
                    closed,
                    izero,
                    ron,
                    roff,
                } => {
                    let (a, b) = (c.node(a), c.node(b));
                    let m = SwitchModel {
                        ron: *ron,
                        roff: *roff,
                    };
                    let id = c.add_time_switch(name, a, b, m, *closed, times.clone(), *izero)?;
                    currents.insert(name.into(), (id, None));
                }
                ElementKind::Switch {
                    a,
                    b,
                    closed,
                    ron,
                    roff,
                } => {
                    let (a, b) = (c.node(a), c.node(b));
                    let m = SwitchModel {
                        ron: *ron,
                        roff: *roff,
                    };
                    let id = c.add_gate_switch(name, a, b, m)?;
                    if *closed {
                        control.closed.push(id);
                    }
                    currents.insert(name.into(), (id, None));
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
                    let (a, b) = (c.node(col), c.node(emi));
                    let sw = SwitchModel {
                        ron: *ron,
                        roff: *roff,
                    };
                    let d = DiodeModel {
                        ron: *rd,
                        roff: *roff,
                        vf: *vfd,
                    };
                    let id = c.add_igbt_diode(name, a, b, sw, d)?;
                    if let Some((cp, cn)) = ctrl {
                        let (cp, cn) = (c.node(cp), c.node(cn));
                        control.gates.push(Gate {
                            id,
                            cp,
                            cn,
                            vt: *vt,
                            vh: *vh,
                            on: false,
                        });
                    }
                    currents.insert(name.into(), (id, None));
                }
            }
            Ok(())
        })();
        if let Err(err) = r {
            diags.push(Diagnostic {
                severity: Severity::Error,
                span: e.span.clone(),
                message: err.to_string(),
            });
        }
    }
    for e in &netlist.elements {
        if let ElementKind::Coupling { l1, l2, k } = &e.kind {
            if let (Some(&(i1, _)), Some(&(i2, _))) = (currents.get(l1), currents.get(l2)) {
                if let Err(err) = c.add_coupling(&e.name, i1, i2, *k) {
                    diags.push(Diagnostic {
                        severity: Severity::Error,
                        span: e.span.clone(),
                        message: err.to_string(),
                    });
                }
            }
        }
    }
    if !diags.is_empty() {
        return Err(NetlistError::Invalid { diagnostics: diags });
    }
    Ok(Built {
        circuit: c,
        currents,
        control,
    })
}

impl Built {
    /// The core probe for a netlist probe (names as in the netlist: `v(x1.a)`, `i(vs.a)`, `i(t1.2)`).
    /// `Err` names the unknown node or element.
    pub fn probe(&self, what: &ProbeWhat) -> Result<Probe, String> {
        let node = |n: &str| -> Result<NodeId, String> {
            self.circuit
                .find_node(n)
                .ok_or_else(|| format!("unknown node `{n}` in probe"))
        };
        match what {
            ProbeWhat::V(a, b) => {
                let a = node(a)?;
                let b = match b {
                    Some(b) => node(b)?,
                    None => NodeId::GROUND,
                };
                Ok(Probe::Voltage(a, b))
            }
            ProbeWhat::I(e) => match self.currents.get(e) {
                Some(&(id, None)) => Ok(Probe::Current(id)),
                Some(&(id, Some(0))) => Ok(Probe::Current(id)),
                Some(&(id, Some(k))) => Ok(Probe::WindingCurrent(id, k)),
                None => Err(format!("unknown element `{e}` in probe")),
            },
        }
    }

    /// The element id of a netlist element name (`x1.q1`, case-insensitive), for a Rust controller.
    pub fn element(&self, name: &str) -> Option<ElementId> {
        self.currents
            .get(name)
            .or_else(|| self.currents.get(&name.to_ascii_lowercase()))
            .map(|x| x.0)
    }

    /// Alias of [`Built::element`].
    pub fn find_element(&self, name: &str) -> Option<ElementId> {
        self.element(name)
    }

    /// The node id of a netlist node name (`pcc_a`, `x1.mid`, case-insensitive; `0`/`gnd` is ground).
    pub fn find_node(&self, name: &str) -> Option<NodeId> {
        self.circuit
            .find_node(name)
            .or_else(|| self.circuit.find_node(&name.to_ascii_lowercase()))
    }
}
