//! The programmatic circuit builder: nodes, elements and their parameters, validated as they are added.

mod multiport;
mod nonlinear;
pub(crate) mod split;

use std::collections::HashMap;

use crate::{
    Connection, Controlled, CoreError, DiodeModel, ElementId, LineModel, NlDevice, NodeId,
    SwitchModel, ThreePhaseWinding, VSwitchModel, Waveform, Winding,
};

/// What an element is; the parameters as given to the builder.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ElementKind {
    /// Resistor, ohm.
    Resistor { a: NodeId, b: NodeId, ohm: f64 },
    /// Inductor, H; optional initial current a->b, A.
    Inductor {
        a: NodeId,
        b: NodeId,
        henry: f64,
        ic: Option<f64>,
    },
    /// Capacitor, F; optional initial voltage a-b, V.
    Capacitor {
        a: NodeId,
        b: NodeId,
        farad: f64,
        ic: Option<f64>,
    },
    /// Mutual coupling between two inductors, coefficient k (|k| < 1).
    Coupling {
        l1: ElementId,
        l2: ElementId,
        k: f64,
    },
    /// Independent voltage source, v(pos) - v(neg) = w(t).
    VoltageSource {
        pos: NodeId,
        neg: NodeId,
        w: Waveform,
    },
    /// Independent current source, w(t) flows from pos through the source to neg.
    CurrentSource {
        pos: NodeId,
        neg: NodeId,
        w: Waveform,
    },
    /// Time-controlled switch (breaker).
    TimeSwitch {
        a: NodeId,
        b: NodeId,
        m: SwitchModel,
        initially_closed: bool,
        toggle_times: Vec<f64>,
        open_at_current_zero: bool,
    },
    /// Voltage-controlled switch (SPICE S).
    VoltageSwitch {
        a: NodeId,
        b: NodeId,
        ctrl_pos: NodeId,
        ctrl_neg: NodeId,
        m: VSwitchModel,
        initially_on: bool,
    },
    /// Current-controlled switch (SPICE W): on above `m.vt + m.vh`, off below `m.vt - m.vh` of the
    /// current of voltage source `vsrc` (A; the model's `vt`/`vh` read as currents).
    CurrentSwitch {
        a: NodeId,
        b: NodeId,
        vsrc: ElementId,
        m: VSwitchModel,
        initially_on: bool,
    },
    /// Gate-controlled ideal switch.
    GateSwitch {
        a: NodeId,
        b: NodeId,
        m: SwitchModel,
    },
    /// Piecewise-linear diode.
    Diode {
        anode: NodeId,
        cathode: NodeId,
        m: DiodeModel,
    },
    /// Gate-controlled switch (collector -> emitter) with an anti-parallel diode (emitter -> collector).
    IgbtDiode {
        collector: NodeId,
        emitter: NodeId,
        sw: SwitchModel,
        d: DiodeModel,
    },
    /// Single-phase 2- or 3-winding transformer; magnetising branch Rm || Lm (ohm, H) across winding 1
    /// behind its leakage impedance; `mid` is the internal node between winding 1's series impedance and
    /// the magnetising branch.
    Transformer {
        windings: Vec<Winding>,
        rm: f64,
        lm: f64,
        mid: NodeId,
    },
    /// Linear controlled source (SPICE E, F, G, H) between `pos` and `neg`.
    Controlled {
        pos: NodeId,
        neg: NodeId,
        by: Controlled,
        gain: f64,
    },
    /// `m` magnetically and resistively coupled series branches `a[k] -> b[k]`:
    /// `v = R i + L di/dt` with full `m x m` matrices (row-major; a pi-section of a
    /// multi-conductor line).
    CoupledRl {
        a: Vec<NodeId>,
        b: Vec<NodeId>,
        r: Vec<f64>,
        l: Vec<f64>,
    },
    /// Distributed-parameter line (Bergeron model) of `model.conductors()` conductors: end 1's
    /// conductors `ends[0]` against its reference node `refs[0]`, end 2's `ends[1]` against
    /// `refs[1]` (conductor k of end 1 runs to conductor k of end 2).
    Line {
        ends: [Vec<NodeId>; 2],
        refs: [NodeId; 2],
        model: LineModel,
    },
    /// A nonlinear two-terminal device (current from `a` to `b`), solved by the Newton iteration
    /// of the step.
    Nonlinear { a: NodeId, b: NodeId, dev: NlDevice },
    /// Saturable inductor a->b: the flux-current curve `curve` (checked, origin first; points
    /// `(current A, flux linkage Wb-turns)` for `i >= 0`, odd-symmetric, last slope continued) and
    /// the initial flux linkage `phi0` (Wb-turns; the initial current is the curve's there).
    SaturableInductor {
        a: NodeId,
        b: NodeId,
        curve: Vec<(f64, f64)>,
        phi0: f64,
    },
}

impl ElementKind {
    /// The two terminals of a two-terminal branch (a switch's or a controlled source's output,
    /// without its controls); `None` for couplings, transformers, coupled R-L groups and lines.
    pub(crate) fn branch_terminals(&self) -> Option<(NodeId, NodeId)> {
        match self {
            Self::Resistor { a, b, .. }
            | Self::Inductor { a, b, .. }
            | Self::SaturableInductor { a, b, .. }
            | Self::Capacitor { a, b, .. }
            | Self::VoltageSource { pos: a, neg: b, .. }
            | Self::CurrentSource { pos: a, neg: b, .. }
            | Self::TimeSwitch { a, b, .. }
            | Self::VoltageSwitch { a, b, .. }
            | Self::CurrentSwitch { a, b, .. }
            | Self::GateSwitch { a, b, .. }
            | Self::Nonlinear { a, b, .. }
            | Self::Controlled { pos: a, neg: b, .. }
            | Self::Diode {
                anode: a,
                cathode: b,
                ..
            }
            | Self::IgbtDiode {
                collector: a,
                emitter: b,
                ..
            } => Some((*a, *b)),
            Self::Coupling { .. }
            | Self::Transformer { .. }
            | Self::CoupledRl { .. }
            | Self::Line { .. } => None,
        }
    }

    /// The element's terminal nodes (circuit indices) in terminal order; a transformer lists each
    /// winding's terminals and then its magnetising node twice; a coupling has none.
    pub(crate) fn nodes(&self) -> Vec<usize> {
        if let Self::Nonlinear {
            a,
            b,
            dev: crate::NlDevice::Behavioural(law),
        } = self
        {
            let mut v = vec![a.index(), b.index()];
            for (p, q) in &law.sense {
                v.extend([p.index(), q.index()]);
            }
            return v;
        }
        match self {
            Self::VoltageSwitch {
                a,
                b,
                ctrl_pos,
                ctrl_neg,
                ..
            } => {
                vec![a.index(), b.index(), ctrl_pos.index(), ctrl_neg.index()]
            }
            Self::Transformer { windings, mid, .. } => {
                let mut v: Vec<usize> = windings
                    .iter()
                    .flat_map(|w| [w.pos.index(), w.neg.index()])
                    .collect();
                v.push(mid.index());
                v.push(mid.index());
                v
            }
            Self::Controlled {
                pos,
                neg,
                by: Controlled::Vcvs { cp, cn } | Controlled::Vccs { cp, cn },
                ..
            } => vec![pos.index(), neg.index(), cp.index(), cn.index()],
            Self::CoupledRl { a, b, .. } => a
                .iter()
                .zip(b)
                .flat_map(|(a, b)| [a.index(), b.index()])
                .collect(),
            Self::Line { ends, refs, .. } => ends
                .iter()
                .zip(refs)
                .flat_map(|(e, r)| e.iter().flat_map(move |n| [n.index(), r.index()]))
                .collect(),
            Self::Coupling { .. } => vec![],
            // the other two-terminal branches: their two terminals
            _ => self
                .branch_terminals()
                .map_or_else(Vec::new, |(a, b)| vec![a.index(), b.index()]),
        }
    }
}

#[derive(Debug, Clone)]
pub(crate) struct Element {
    pub name: String,
    pub kind: ElementKind,
}

/// A circuit under construction. Build it with the `add_*` methods, then hand it to
/// [`crate::Simulation::new`].
#[derive(Debug, Clone)]
pub struct Circuit {
    pub(crate) node_names: Vec<String>,
    node_index: HashMap<String, NodeId>,
    pub(crate) elements: Vec<Element>,
    element_index: HashMap<String, ElementId>,
}

impl Default for Circuit {
    fn default() -> Self {
        Self::new()
    }
}

fn check_pos(element: &str, what: &'static str, v: f64) -> Result<(), CoreError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(CoreError::InvalidValue {
            element: element.to_string(),
            what,
            value: v,
        })
    }
}

fn check_nonneg(element: &str, what: &'static str, v: f64) -> Result<(), CoreError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(CoreError::InvalidValue {
            element: element.to_string(),
            what,
            value: v,
        })
    }
}

fn check_finite(element: &str, what: &'static str, v: f64) -> Result<(), CoreError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(CoreError::InvalidValue {
            element: element.to_string(),
            what,
            value: v,
        })
    }
}

fn check_switch(name: &str, ron: f64, roff: f64) -> Result<(), CoreError> {
    check_pos(name, "ron", ron)?;
    if roff.is_nan() || roff <= ron {
        return Err(CoreError::InvalidValue {
            element: name.to_string(),
            what: "roff (must exceed ron)",
            value: roff,
        });
    }
    Ok(())
}

impl Circuit {
    /// An empty circuit containing only the ground node ("0").
    pub fn new() -> Self {
        let mut node_index = HashMap::new();
        node_index.insert("0".to_string(), NodeId::GROUND);
        node_index.insert("gnd".to_string(), NodeId::GROUND);
        Circuit {
            node_names: vec!["0".to_string()],
            node_index,
            elements: Vec::new(),
            element_index: HashMap::new(),
        }
    }

    /// Get or create the node called `name`; "0" and "gnd" are ground.
    pub fn node(&mut self, name: &str) -> NodeId {
        if let Some(&n) = self.node_index.get(name) {
            return n;
        }
        let id = NodeId(self.node_names.len() as u32);
        self.node_names.push(name.to_string());
        self.node_index.insert(name.to_string(), id);
        id
    }

    /// The node called `name`, if it exists.
    pub fn find_node(&self, name: &str) -> Option<NodeId> {
        self.node_index.get(name).copied()
    }

    /// Name of node `n` ("0" for ground).
    pub fn node_name(&self, n: NodeId) -> &str {
        self.node_names
            .get(n.index())
            .map(|s| s.as_str())
            .unwrap_or("?")
    }

    /// Number of nodes including ground.
    pub fn node_count(&self) -> usize {
        self.node_names.len()
    }

    /// Number of elements.
    pub fn element_count(&self) -> usize {
        self.elements.len()
    }

    /// The ids of every element, in insertion order.
    pub fn element_ids(&self) -> impl Iterator<Item = ElementId> + '_ {
        (0..self.elements.len() as u32).map(ElementId)
    }

    /// The element called `name`, if it exists.
    pub fn find_element(&self, name: &str) -> Option<ElementId> {
        self.element_index.get(name).copied()
    }

    /// Name of element `e`.
    pub fn element_name(&self, e: ElementId) -> &str {
        self.elements
            .get(e.index())
            .map(|x| x.name.as_str())
            .unwrap_or("?")
    }

    /// What element `e` is.
    pub fn element_kind(&self, e: ElementId) -> Option<&ElementKind> {
        self.elements.get(e.index()).map(|x| &x.kind)
    }

    fn check_node(&self, n: NodeId) -> Result<(), CoreError> {
        if n.index() < self.node_names.len() {
            Ok(())
        } else {
            Err(CoreError::UnknownId {
                what: "node",
                index: n.index(),
            })
        }
    }

    fn push(&mut self, name: &str, kind: ElementKind) -> Result<ElementId, CoreError> {
        if self.element_index.contains_key(name) {
            return Err(CoreError::DuplicateName {
                name: name.to_string(),
            });
        }
        let id = ElementId(self.elements.len() as u32);
        self.elements.push(Element {
            name: name.to_string(),
            kind,
        });
        self.element_index.insert(name.to_string(), id);
        Ok(id)
    }

    /// Resistor of `ohm` ohm between `a` and `b`.
    pub fn add_resistor(
        &mut self,
        name: &str,
        a: NodeId,
        b: NodeId,
        ohm: f64,
    ) -> Result<ElementId, CoreError> {
        self.check_node(a)?;
        self.check_node(b)?;
        check_pos(name, "resistance", ohm)?;
        self.push(name, ElementKind::Resistor { a, b, ohm })
    }

    /// Inductor of `henry` H; `ic_amp` is the initial current a->b (A), zero if `None`.
    pub fn add_inductor(
        &mut self,
        name: &str,
        a: NodeId,
        b: NodeId,
        henry: f64,
        ic_amp: Option<f64>,
    ) -> Result<ElementId, CoreError> {
        self.check_node(a)?;
        self.check_node(b)?;
        check_pos(name, "inductance", henry)?;
        if let Some(i) = ic_amp {
            check_finite(name, "initial current", i)?;
        }
        self.push(
            name,
            ElementKind::Inductor {
                a,
                b,
                henry,
                ic: ic_amp,
            },
        )
    }

    /// Saturable inductor between `a` and `b`: the flux-current curve `points` (`(current A, flux
    /// linkage Wb-turns)` for `i >= 0`, the origin given or implied; odd-symmetric, the last slope
    /// continued) and the initial flux linkage `phi0` (Wb-turns). A curve with fewer than two
    /// points, not monotone or with a zero slope is a [`CoreError::SaturationCurve`].
    pub fn add_saturable_inductor(
        &mut self,
        name: &str,
        a: NodeId,
        b: NodeId,
        points: &[(f64, f64)],
        phi0: f64,
    ) -> Result<ElementId, CoreError> {
        self.check_node(a)?;
        self.check_node(b)?;
        let curve = crate::elements::saturable::check_curve(name, points)?;
        check_finite(name, "initial flux linkage phi0", phi0)?;
        self.push(name, ElementKind::SaturableInductor { a, b, curve, phi0 })
    }

    /// Capacitor of `farad` F; `ic_volt` is the initial voltage v(a)-v(b) (V), zero if `None`.
    pub fn add_capacitor(
        &mut self,
        name: &str,
        a: NodeId,
        b: NodeId,
        farad: f64,
        ic_volt: Option<f64>,
    ) -> Result<ElementId, CoreError> {
        self.check_node(a)?;
        self.check_node(b)?;
        check_pos(name, "capacitance", farad)?;
        if let Some(v) = ic_volt {
            check_finite(name, "initial voltage", v)?;
        }
        self.push(
            name,
            ElementKind::Capacitor {
                a,
                b,
                farad,
                ic: ic_volt,
            },
        )
    }

    /// Mutual coupling (SPICE K) between inductors `l1` and `l2`: M = k*sqrt(L1*L2), 0 < |k| < 1.
    pub fn add_coupling(
        &mut self,
        name: &str,
        l1: ElementId,
        l2: ElementId,
        k: f64,
    ) -> Result<ElementId, CoreError> {
        for l in [l1, l2] {
            match self.elements.get(l.index()) {
                Some(Element {
                    kind: ElementKind::Inductor { .. },
                    ..
                }) => {}
                Some(e) => {
                    return Err(CoreError::WrongElement {
                        element: e.name.clone(),
                        reason: format!("coupling `{name}` needs an inductor"),
                    })
                }
                None => {
                    return Err(CoreError::UnknownId {
                        what: "element",
                        index: l.index(),
                    })
                }
            }
        }
        if l1 == l2 {
            return Err(CoreError::WrongElement {
                element: self.elements[l1.index()].name.clone(),
                reason: format!("coupling `{name}` couples an inductor with itself"),
            });
        }
        if !(k.is_finite() && k.abs() < 1.0 && k != 0.0) {
            return Err(CoreError::InvalidValue {
                element: name.to_string(),
                what: "coupling coefficient (0 < |k| < 1)",
                value: k,
            });
        }
        self.push(name, ElementKind::Coupling { l1, l2, k })
    }

    /// Independent voltage source: v(pos) - v(neg) = w(t), V.
    pub fn add_voltage_source(
        &mut self,
        name: &str,
        pos: NodeId,
        neg: NodeId,
        w: Waveform,
    ) -> Result<ElementId, CoreError> {
        self.check_node(pos)?;
        self.check_node(neg)?;
        if pos == neg {
            return Err(CoreError::WrongElement {
                element: name.to_string(),
                reason: "voltage source shorted (both terminals on one node)".into(),
            });
        }
        w.validate()
            .map_err(|(what, value)| CoreError::InvalidValue {
                element: name.to_string(),
                what,
                value,
            })?;
        self.push(name, ElementKind::VoltageSource { pos, neg, w })
    }

    /// Independent current source, A; SPICE convention: the current flows from `pos` through the source
    /// to `neg` (it is injected into `neg`).
    pub fn add_current_source(
        &mut self,
        name: &str,
        pos: NodeId,
        neg: NodeId,
        w: Waveform,
    ) -> Result<ElementId, CoreError> {
        self.check_node(pos)?;
        self.check_node(neg)?;
        w.validate()
            .map_err(|(what, value)| CoreError::InvalidValue {
                element: name.to_string(),
                what,
                value,
            })?;
        self.push(name, ElementKind::CurrentSource { pos, neg, w })
    }

    /// Time-controlled switch (breaker): the state toggles at each of `toggle_times` (s, increasing).
    /// With `open_at_current_zero`, an opening command waits for the next zero crossing of the current.
    #[allow(clippy::too_many_arguments)]
    pub fn add_time_switch(
        &mut self,
        name: &str,
        a: NodeId,
        b: NodeId,
        m: SwitchModel,
        initially_closed: bool,
        toggle_times: Vec<f64>,
        open_at_current_zero: bool,
    ) -> Result<ElementId, CoreError> {
        self.check_node(a)?;
        self.check_node(b)?;
        check_switch(name, m.ron, m.roff)?;
        let mut last = f64::NEG_INFINITY;
        for &t in &toggle_times {
            if !t.is_finite() || t < 0.0 || t <= last {
                return Err(CoreError::InvalidValue {
                    element: name.to_string(),
                    what: "toggle time (must be >= 0 and increasing)",
                    value: t,
                });
            }
            last = t;
        }
        self.push(
            name,
            ElementKind::TimeSwitch {
                a,
                b,
                m,
                initially_closed,
                toggle_times,
                open_at_current_zero,
            },
        )
    }

    /// Voltage-controlled switch between `a` and `b`, controlled by v(ctrl_pos) - v(ctrl_neg).
    #[allow(clippy::too_many_arguments)]
    pub fn add_voltage_switch(
        &mut self,
        name: &str,
        a: NodeId,
        b: NodeId,
        ctrl_pos: NodeId,
        ctrl_neg: NodeId,
        m: VSwitchModel,
        initially_on: bool,
    ) -> Result<ElementId, CoreError> {
        for n in [a, b, ctrl_pos, ctrl_neg] {
            self.check_node(n)?;
        }
        check_switch(name, m.ron, m.roff)?;
        check_finite(name, "threshold", m.vt)?;
        check_nonneg(name, "hysteresis", m.vh)?;
        self.push(
            name,
            ElementKind::VoltageSwitch {
                a,
                b,
                ctrl_pos,
                ctrl_neg,
                m,
                initially_on,
            },
        )
    }

    /// Ideal switch driven by a gate signal from a [`crate::Controller`]; initially off.
    pub fn add_gate_switch(
        &mut self,
        name: &str,
        a: NodeId,
        b: NodeId,
        m: SwitchModel,
    ) -> Result<ElementId, CoreError> {
        self.check_node(a)?;
        self.check_node(b)?;
        check_switch(name, m.ron, m.roff)?;
        self.push(name, ElementKind::GateSwitch { a, b, m })
    }

    /// Piecewise-linear two-state diode, current positive from anode to cathode.
    pub fn add_diode(
        &mut self,
        name: &str,
        anode: NodeId,
        cathode: NodeId,
        m: DiodeModel,
    ) -> Result<ElementId, CoreError> {
        self.check_node(anode)?;
        self.check_node(cathode)?;
        check_switch(name, m.ron, m.roff)?;
        check_nonneg(name, "forward voltage", m.vf)?;
        self.push(name, ElementKind::Diode { anode, cathode, m })
    }

    /// IGBT (gate-controlled switch collector->emitter, initially off) with anti-parallel diode
    /// (emitter->collector). Its current is positive from collector to emitter.
    pub fn add_igbt_diode(
        &mut self,
        name: &str,
        collector: NodeId,
        emitter: NodeId,
        sw: SwitchModel,
        d: DiodeModel,
    ) -> Result<ElementId, CoreError> {
        self.check_node(collector)?;
        self.check_node(emitter)?;
        check_switch(name, sw.ron, sw.roff)?;
        check_switch(name, d.ron, d.roff)?;
        check_nonneg(name, "diode forward voltage", d.vf)?;
        self.push(
            name,
            ElementKind::IgbtDiode {
                collector,
                emitter,
                sw,
                d,
            },
        )
    }

    /// Single-phase transformer with 2 or 3 windings. Winding 1 carries the magnetising branch: Rm (ohm,
    /// may be infinite) in parallel with Lm (H, finite), both referred to winding 1 and placed behind
    /// winding 1's resistance and leakage (T model). Windings 2 and 3 need a non-zero resistance or
    /// leakage inductance.
    pub fn add_transformer(
        &mut self,
        name: &str,
        windings: &[Winding],
        rm: f64,
        lm: f64,
    ) -> Result<ElementId, CoreError> {
        if !(2..=3).contains(&windings.len()) {
            return Err(CoreError::WrongElement {
                element: name.to_string(),
                reason: format!(
                    "a transformer needs 2 or 3 windings, got {}",
                    windings.len()
                ),
            });
        }
        for (k, w) in windings.iter().enumerate() {
            self.check_node(w.pos)?;
            self.check_node(w.neg)?;
            check_pos(name, "winding rated voltage", w.v_rated)?;
            check_nonneg(name, "winding resistance", w.r)?;
            check_nonneg(name, "winding leakage inductance", w.l_leak)?;
            if k > 0 && w.r == 0.0 && w.l_leak == 0.0 {
                return Err(CoreError::WrongElement {
                    element: name.to_string(),
                    reason: format!(
                        "winding {} needs a non-zero resistance or leakage inductance",
                        k + 1
                    ),
                });
            }
            if w.pos == w.neg {
                return Err(CoreError::WrongElement {
                    element: name.to_string(),
                    reason: format!("winding {} shorted", k + 1),
                });
            }
        }
        check_pos(name, "magnetising inductance lm", lm)?;
        if rm.is_nan() || rm <= 0.0 {
            return Err(CoreError::InvalidValue {
                element: name.to_string(),
                what: "magnetising resistance rm",
                value: rm,
            });
        }
        if self.element_index.contains_key(name) {
            return Err(CoreError::DuplicateName {
                name: name.to_string(),
            });
        }
        let w1 = windings[0];
        let mid = if w1.r == 0.0 && w1.l_leak == 0.0 {
            w1.pos
        } else {
            self.node(&format!("{name}#m"))
        };
        self.push(
            name,
            ElementKind::Transformer {
                windings: windings.to_vec(),
                rm,
                lm,
                mid,
            },
        )
    }

    /// Three-phase bank of three single-phase transformers named `<name>.a`, `<name>.b`, `<name>.c`.
    /// Each side's windings are connected as given (see [`Connection`]); a single-phase winding is rated
    /// `v_ll_rated` (Delta) or `v_ll_rated/sqrt(3)` (Y, Yg). `rm`, `lm` are per unit (single-phase
    /// transformer) referred to the first side's winding.
    pub fn add_three_phase_transformer(
        &mut self,
        name: &str,
        sides: &[ThreePhaseWinding],
        rm: f64,
        lm: f64,
    ) -> Result<Vec<ElementId>, CoreError> {
        if !(2..=3).contains(&sides.len()) {
            return Err(CoreError::WrongElement {
                element: name.to_string(),
                reason: format!("a transformer needs 2 or 3 windings, got {}", sides.len()),
            });
        }
        for s in sides {
            check_pos(name, "rated line voltage", s.v_ll_rated)?;
        }
        let phases = ["a", "b", "c"];
        let neutrals: Vec<NodeId> = sides
            .iter()
            .enumerate()
            .map(|(k, s)| match s.conn {
                Connection::Y => self.node(&format!("{name}.n{}", k + 1)),
                _ => NodeId::GROUND,
            })
            .collect();
        let mut ids = Vec::with_capacity(3);
        for (p, ph) in phases.iter().enumerate() {
            let ws: Vec<Winding> = sides
                .iter()
                .zip(&neutrals)
                .map(|(s, &n)| {
                    let (pos, neg, v) = match s.conn {
                        Connection::Y | Connection::Yg => (s.abc[p], n, s.v_ll_rated / 3f64.sqrt()),
                        Connection::Delta => (s.abc[p], s.abc[(p + 1) % 3], s.v_ll_rated),
                    };
                    Winding {
                        pos,
                        neg,
                        v_rated: v,
                        r: s.r,
                        l_leak: s.l_leak,
                    }
                })
                .collect();
            ids.push(self.add_transformer(&format!("{name}.{ph}"), &ws, rm, lm)?);
        }
        Ok(ids)
    }

    /// Balanced three-phase voltage source: three sine sources from `abc` to `neutral` named
    /// `<name>.a/.b/.c`, line-to-line `v_ll_rms` (V rms), phase a at `phase_deg` (sine reference), b lagging
    /// by 120 degrees, c leading by 120 degrees.
    pub fn add_three_phase_source(
        &mut self,
        name: &str,
        abc: [NodeId; 3],
        neutral: NodeId,
        v_ll_rms: f64,
        freq_hz: f64,
        phase_deg: f64,
    ) -> Result<[ElementId; 3], CoreError> {
        check_nonneg(name, "line voltage", v_ll_rms)?;
        check_finite(name, "frequency", freq_hz)?;
        let va = v_ll_rms * (2.0f64 / 3.0).sqrt();
        let mut ids = [ElementId(0); 3];
        for (k, ph) in ["a", "b", "c"].iter().enumerate() {
            let w = Waveform::Sin {
                vo: 0.0,
                va,
                freq: freq_hz,
                td: 0.0,
                theta: 0.0,
                phase_deg: phase_deg - 120.0 * k as f64,
            };
            ids[k] = self.add_voltage_source(&format!("{name}.{ph}"), abc[k], neutral, w)?;
        }
        Ok(ids)
    }
}
