//! `.ic v(node)=value`: initial node voltages, applied as ngspice does with UIC: a capacitor
//! without its own `IC=` starts at the difference of its nodes' initial voltages (a node not
//! listed is at 0). An unknown node is an error at its position.

use super::scope::Scope;
use super::{Elab, ElementKind};
use crate::parse::Stmt;
use std::collections::HashMap;
use std::rc::Rc;

impl Elab<'_> {
    /// Apply the top level's `.ic` lines to the capacitors.
    pub(super) fn initial_voltages(&mut self, stmts: &[Stmt], top: &Rc<Scope>) {
        let mut v0: HashMap<String, f64> = HashMap::new();
        for s in stmts {
            let Stmt::Ic(list) = s else { continue };
            for (n, val) in list {
                if !(self.out.nodes.contains(&n.name) || n.name == "0" || n.name == "gnd") {
                    self.diags
                        .error(&n.span, format!("unknown node `{}` in `.ic`", n.name));
                    continue;
                }
                if let Some(x) = self.eval(val, top) {
                    v0.insert(n.name.clone(), x);
                    self.out.ic.retain(|(m, _)| *m != n.name);
                    self.out.ic.push((n.name.clone(), x));
                }
            }
        }
        if v0.is_empty() {
            return;
        }
        let at = |n: &str| v0.get(n).copied().unwrap_or(0.0);
        for e in &mut self.out.elements {
            if let ElementKind::Capacitor { a, b, ic, .. } = &mut e.kind {
                if ic.is_none() && (v0.contains_key(a.as_str()) || v0.contains_key(b.as_str())) {
                    *ic = Some(at(a) - at(b));
                }
            }
        }
    }
}
