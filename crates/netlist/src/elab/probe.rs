//! Probe checks: whether a probe's nodes and elements exist in the flat netlist, and the probe
//! selection of `.save`/`.probe`/`.print` (with `all`). Does not touch the elements themselves.

use super::{Elab, ElementKind, Netlist, ProbeReq};
use crate::error::ProbeError;
use crate::parse::{ProbeWhat, Stmt};

impl Netlist {
    /// Check a probe against the circuit: nodes and elements must exist. `Err` names the unknown one.
    pub fn check_probe(&self, what: &ProbeWhat) -> Result<(), ProbeError> {
        let node_ok = |n: &str| n == "0" || n == "gnd" || self.nodes.contains(n);
        match what {
            ProbeWhat::V(a, b) => {
                for n in std::iter::once(a).chain(b.iter()) {
                    if !node_ok(n) {
                        return Err(ProbeError::UnknownNode { node: n.clone() });
                    }
                }
                Ok(())
            }
            ProbeWhat::E(e) => {
                if self.movs.contains(e) {
                    Ok(())
                } else {
                    Err(ProbeError::UnknownElement { element: e.clone() })
                }
            }
            ProbeWhat::I(e) => {
                if self.current_names.contains(e) || self.current_names.contains(&xyce_hierarchy(e))
                {
                    Ok(())
                } else {
                    Err(ProbeError::UnknownElement { element: e.clone() })
                }
            }
            ProbeWhat::Phi(e) => {
                if self.is_flux_name(e) {
                    Ok(())
                } else {
                    Err(ProbeError::NoFlux { element: e.clone() })
                }
            }
            ProbeWhat::Expr(x) => x.leaves().try_for_each(|w| self.check_probe(w)),
        }
    }

    /// Whether `e` names a saturable inductor: an `.emt nlind`, or the saturable core of a
    /// transformer (`t1.sat`, `tx.a.sat`).
    fn is_flux_name(&self, e: &str) -> bool {
        let base = e.strip_suffix(".sat");
        self.elements.iter().any(|el| match &el.kind {
            ElementKind::Nlind { .. } => el.name == e,
            ElementKind::Xfmr { sat: Some(_), .. } => base == Some(el.name.as_str()),
            ElementKind::Xfmr3 { sat: Some(_), .. } => base.is_some_and(|b| {
                ["a", "b", "c"]
                    .iter()
                    .any(|ph| b == format!("{}.{ph}", el.name))
            }),
            _ => false,
        })
    }
}

impl Elab<'_> {
    /// The probes selected by `.save`/`.probe`/`.print`/`.plot` (checked against the circuit),
    /// each once (a probe named by several lines, `.save v(a)` and `.plot tran v(a)`, is one
    /// column), then with `all` every top-level node voltage not selected yet, into `out.probes`.
    pub(super) fn select_probes(&mut self, stmts: &[Stmt]) {
        let mut probes = Vec::new();
        // a set, not a search of the list: linear in the number of probes
        let mut seen: std::collections::HashSet<String> = std::collections::HashSet::new();
        let mut all = false;
        for s in stmts {
            if let Stmt::Save {
                probes: list,
                all: a,
            } = s
            {
                all |= a.is_some();
                for p in list {
                    match self.out.check_probe(&p.what) {
                        Ok(()) if !seen.insert(p.label.clone()) => {}
                        Ok(()) => probes.push(ProbeReq {
                            label: p.label.clone(),
                            what: p.what.clone(),
                        }),
                        Err(m) => self.diags.error(&p.span, m.to_string()),
                    }
                }
            }
        }
        if all {
            for n in self.out.top_nodes.clone() {
                let label = format!("v({n})");
                if seen.insert(label.clone()) {
                    probes.push(ProbeReq {
                        label,
                        what: ProbeWhat::V(n, None),
                    });
                }
            }
        }
        self.out.probes = probes;
    }
}

/// An element name written with Xyce's hierarchy separator (`i(xks1:l1)`) as emt and ngspice
/// name it (`xks1.l1`): the name a probe falls back to when its own is unknown.
pub(crate) fn xyce_hierarchy(e: &str) -> String {
    e.replace(':', ".")
}
