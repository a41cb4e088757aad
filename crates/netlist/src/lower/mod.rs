//! Lowering: a validated [`Netlist`] to `emt-core` builder calls, probes to core [`Probe`]s, and the
//! small controller that drives netlist-gated IGBTs and initialises controller-set sources. This
//! module holds the entry point, node order, couplings and the name tables; no netlist checks.

mod control;
mod element;
mod line;

pub use control::NetlistControl;

use crate::diag::{Diagnostic, Severity};
use crate::elab::{Conn, ElementKind, Netlist};
use crate::error::{NetlistError, ProbeError};
use crate::parse::ProbeWhat;
use element::Lowering;
use emt_core::{Circuit, Connection, ElementId, NodeId, Probe};
use std::collections::HashMap;

/// Magnetising inductance used when a transformer's `lm` is omitted, H (practically no magnetising
/// current: 1e6 H draws 35 uA at 11 kV, 50 Hz).
pub(crate) const LM_ABSENT: f64 = 1e6;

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

fn conn(c: Conn) -> Connection {
    match c {
        Conn::Y => Connection::Y,
        Conn::Yg => Connection::Yg,
        Conn::D => Connection::Delta,
    }
}

/// Build the `emt-core` circuit. A value the core rejects becomes an error at the element's position.
pub fn build(netlist: &Netlist) -> Result<Built, NetlistError> {
    let mut lw = Lowering {
        c: Circuit::new(),
        currents: HashMap::new(),
        control: NetlistControl::default(),
    };
    let mut diags = Vec::new();
    // top-level nodes first, in netlist order, so that node numbering follows the file
    for n in &netlist.top_nodes {
        lw.c.node(n);
    }
    for e in &netlist.elements {
        let name = e.name.as_str();
        if matches!(e.kind, ElementKind::Coupling { .. }) {
            continue; // after all inductors exist
        }
        if let Err(err) = lw.element(name, &e.kind) {
            diags.push(Diagnostic {
                severity: Severity::Error,
                span: e.span.clone(),
                message: err.to_string(),
            });
        }
    }
    // controlled sources after every other element: an F or H may name a later source
    for e in &netlist.elements {
        if matches!(
            e.kind,
            ElementKind::Controlled { .. } | ElementKind::CSwitch { .. }
        ) {
            if let Err(err) = lw.controlled(&e.name, &e.kind) {
                diags.push(Diagnostic {
                    severity: Severity::Error,
                    span: e.span.clone(),
                    message: err.to_string(),
                });
            }
        }
    }
    let Lowering {
        mut c,
        currents,
        control,
    } = lw;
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
    pub fn probe(&self, what: &ProbeWhat) -> Result<Probe, ProbeError> {
        let node = |n: &str| -> Result<NodeId, ProbeError> {
            self.circuit
                .find_node(n)
                .ok_or_else(|| ProbeError::UnknownNode { node: n.into() })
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
            ProbeWhat::E(e) => match self.currents.get(e) {
                Some(&(id, _)) => Ok(Probe::Energy(id)),
                None => Err(ProbeError::UnknownElement { element: e.clone() }),
            },
            ProbeWhat::I(e) => match self
                .currents
                .get(e)
                .or_else(|| self.currents.get(&crate::elab::xyce_hierarchy(e)))
            {
                Some(&(id, None)) => Ok(Probe::Current(id)),
                Some(&(id, Some(0))) => Ok(Probe::Current(id)),
                Some(&(id, Some(k))) => match self.circuit.element_kind(id) {
                    Some(emt_core::ElementKind::Line { .. }) => Ok(Probe::LineCurrent(id, k)),
                    _ => Ok(Probe::WindingCurrent(id, k)),
                },
                None => Err(ProbeError::UnknownElement { element: e.clone() }),
            },
            ProbeWhat::Phi(e) => match self.currents.get(e) {
                Some(&(id, None)) => match self.circuit.element_kind(id) {
                    Some(emt_core::ElementKind::SaturableInductor { .. }) => Ok(Probe::Flux(id)),
                    _ => Err(ProbeError::NoFlux { element: e.clone() }),
                },
                _ => Err(ProbeError::NoFlux { element: e.clone() }),
            },
            ProbeWhat::Expr(_) => Err(ProbeError::NotSimple {
                text: format!("{what:?}"),
            }),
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
