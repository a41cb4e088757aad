//! Statement lists and subcircuit instances: elaborates a block in its scope (choosing `.if`
//! branches), expands `X` instances into child scopes with their ports and parameters, and refuses
//! recursive definitions. Element values are left to `element.rs` and `emt.rs`.

use super::scope::{PState, Scope};
use super::Elab;
use crate::limits::MAX_INSTANCE_DEPTH;
use crate::parse::{ElemStmt, Name, Stmt, Val};
use std::collections::HashMap;
use std::rc::Rc;

impl Elab<'_> {
    pub(super) fn block(&mut self, stmts: &[Stmt], scope: &Rc<Scope>, chain: &mut Vec<String>) {
        // parameter errors are reported even when unused
        let names: Vec<String> = scope.params.borrow().keys().cloned().collect();
        let mut names = names;
        names.sort();
        for n in names {
            let _ = self.eval_param(scope, &n);
        }
        self.body(stmts, scope, chain);
    }

    /// Elaborate the elements of `stmts` in `scope`, choosing one branch of each `.if` block.
    pub(super) fn body(&mut self, stmts: &[Stmt], scope: &Rc<Scope>, chain: &mut Vec<String>) {
        for s in stmts {
            match s {
                Stmt::If(branches) => {
                    for (cond, body) in branches {
                        let take = match cond {
                            None => true,
                            Some(c) => match self.eval(c, scope) {
                                Some(v) => v != 0.0,
                                None => break, // reported; elaborate no branch
                            },
                        };
                        if take {
                            self.body(body, scope, chain);
                            break;
                        }
                    }
                }
                Stmt::Elem(e) => self.element(e, scope, chain),
                Stmt::Ic(list) if !chain.is_empty() => {
                    if let Some((n, _)) = list.first() {
                        self.diags.error(&n.span, "`.ic` inside a subcircuit");
                    }
                }
                Stmt::Tran(t) if !scope.prefix.is_empty() || !chain.is_empty() => {
                    self.diags.error(&t.span, "`.tran` inside a subcircuit")
                }
                Stmt::Temp { span, .. } if !chain.is_empty() => {
                    self.diags.error(span, "`.temp` inside a subcircuit")
                }
                Stmt::Meas(m) if !chain.is_empty() => {
                    self.diags.error(&m.span, "`.meas` inside a subcircuit")
                }
                Stmt::Save { probes: p, .. } if !chain.is_empty() => {
                    if let Some(p) = p.first() {
                        self.diags
                            .error(&p.span, "probe selection inside a subcircuit")
                    }
                }
                _ => {}
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn instance(
        &mut self,
        name: &str,
        e: &ElemStmt,
        nodes: &[Name],
        sub: &Name,
        params: &[(Name, Val)],
        scope: &Rc<Scope>,
        chain: &mut Vec<String>,
    ) {
        // find the definition and the scope it was defined in
        let mut s = Some(scope.clone());
        let mut found = None;
        while let Some(sc) = s {
            if let Some(d) = sc.subckts.get(&sub.name) {
                found = Some((d.clone(), sc.clone()));
                break;
            }
            s = sc.parent.clone();
        }
        let Some((def, defscope)) = found else {
            self.diags
                .error(&sub.span, format!("unknown subcircuit `{}`", sub.name));
            return;
        };
        if chain.len() >= MAX_INSTANCE_DEPTH {
            self.diags.error(
                &e.name.span,
                format!(
                    "instance `{name}`: subcircuit instances nested deeper than limit \
                     MAX_INSTANCE_DEPTH = {MAX_INSTANCE_DEPTH}"
                ),
            );
            return;
        }
        if chain.contains(&def.name.name) {
            let path = chain
                .iter()
                .chain(std::iter::once(&def.name.name))
                .cloned()
                .collect::<Vec<_>>()
                .join(" -> ");
            self.diags.error(
                &sub.span,
                format!("recursive subcircuit `{}` ({path})", def.name.name),
            );
            return;
        }
        self.instances
            .entry(name.to_string())
            .or_insert_with(|| e.name.span.clone());
        if nodes.len() != def.ports.len() {
            self.diags.error(
                &e.name.span,
                format!(
                    "`{}` connects {} nodes but subcircuit `{}` has {} ports",
                    e.name.name,
                    nodes.len(),
                    def.name.name,
                    def.ports.len()
                ),
            );
            return;
        }
        let mut ports = HashMap::new();
        for (p, n) in def.ports.iter().zip(nodes) {
            let outer = self.node(scope, n);
            ports.insert(p.name.clone(), outer);
        }
        let mut pmap: HashMap<String, PState> = HashMap::new();
        for (n, v) in &def.params {
            pmap.insert(n.name.clone(), PState::Pending(v.clone()));
        }
        for (n, v) in params {
            if !pmap.contains_key(&n.name) {
                self.diags.error(
                    &n.span,
                    format!(
                        "subcircuit `{}` has no parameter `{}`",
                        def.name.name, n.name
                    ),
                );
                continue;
            }
            let st = match self.eval(v, scope) {
                Some(x) => PState::Done(x),
                None => PState::Failed,
            };
            pmap.insert(n.name.clone(), st);
        }
        for s in &def.body {
            if let Stmt::Param(list) = s {
                for (n, _) in list {
                    if pmap.contains_key(&n.name)
                        && def.params.iter().any(|(d, _)| d.name == n.name)
                    {
                        self.diags.error(
                            &n.span,
                            format!(
                                "`.param {}` redefines a parameter of subcircuit `{}`",
                                n.name, def.name.name
                            ),
                        );
                    }
                }
            }
        }
        let child = self.new_scope(&def.body, Some(defscope), format!("{name}."), ports, pmap);
        chain.push(def.name.name.clone());
        self.block(&def.body, &child, chain);
        chain.pop();
    }
}
