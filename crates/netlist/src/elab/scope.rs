//! Scopes and parameters: one scope per file top and per subcircuit instance, holding its parameters
//! (evaluated lazily, cycles detected), subcircuit and model definitions, name prefix and port map.
//! Evaluates values; creates no elements.

use super::Elab;
use crate::diag::Span;
use crate::expr::ExprError;
use crate::limits::MAX_PARAM_DEPTH;
use crate::parse::{ModelSyn, Name, Stmt, Subckt, Val, ValueKind};
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

/// The evaluation state of one parameter.
pub(super) enum PState {
    /// Not evaluated yet: the value as written.
    Pending(Val),
    /// Being evaluated (seeing it again is a cycle).
    Busy,
    /// Evaluated.
    Done(f64),
    /// Its evaluation failed (already reported).
    Failed,
}

/// One scope: the top level or one subcircuit instance.
pub(super) struct Scope {
    /// The enclosing scope where names not found here are looked up (the definition's scope for an
    /// instance).
    pub(super) parent: Option<Rc<Scope>>,
    /// Parameters defined here, by lower-case name.
    pub(super) params: RefCell<HashMap<String, PState>>,
    /// Subcircuits defined here.
    pub(super) subckts: HashMap<String, Rc<Subckt>>,
    /// Models defined here.
    pub(super) models: HashMap<String, Rc<ModelSyn>>,
    /// Prefix of the names created here (`x1.`; empty at the top level).
    pub(super) prefix: String,
    /// Port nodes of an instance: the subcircuit's port name to the outer full node name.
    pub(super) ports: HashMap<String, String>,
}

/// Why a parameter has no value. `Silent`: the error was already reported.
pub(super) enum EvalErr {
    /// Already reported.
    Silent,
    /// To be reported at the use.
    Msg(ExprError),
}

fn find_param(scope: &Rc<Scope>, name: &str) -> Option<Rc<Scope>> {
    let mut s = Some(scope.clone());
    while let Some(sc) = s {
        if sc.params.borrow().contains_key(name) {
            return Some(sc);
        }
        s = sc.parent.clone();
    }
    None
}

impl Elab<'_> {
    pub(super) fn eval_param(&mut self, scope: &Rc<Scope>, name: &str) -> Result<f64, EvalErr> {
        let state = std::mem::replace(
            scope
                .params
                .borrow_mut()
                .get_mut(name)
                .expect("param exists"),
            PState::Busy,
        );
        match state {
            PState::Done(v) => {
                scope
                    .params
                    .borrow_mut()
                    .insert(name.to_string(), PState::Done(v));
                Ok(v)
            }
            PState::Failed => {
                scope
                    .params
                    .borrow_mut()
                    .insert(name.to_string(), PState::Failed);
                Err(EvalErr::Silent)
            }
            PState::Busy => {
                // restore and report the cycle
                Err(EvalErr::Msg(ExprError {
                    message: format!("parameter `{name}` depends on itself"),
                    offset: 0,
                }))
            }
            PState::Pending(val) => {
                if self.param_depth >= MAX_PARAM_DEPTH {
                    scope
                        .params
                        .borrow_mut()
                        .insert(name.to_string(), PState::Pending(val));
                    return Err(EvalErr::Msg(ExprError {
                        message: format!(
                            "parameter `{name}`: chain of parameters defined from one another \
                             longer than limit MAX_PARAM_DEPTH = {MAX_PARAM_DEPTH}"
                        ),
                        offset: 0,
                    }));
                }
                self.param_depth += 1;
                let r = self.eval(&val, scope);
                self.param_depth -= 1;
                let st = match r {
                    Some(v) => PState::Done(v),
                    None => PState::Failed,
                };
                scope.params.borrow_mut().insert(name.to_string(), st);
                r.ok_or(EvalErr::Silent)
            }
        }
    }

    /// Evaluate a value in `scope`; reports errors and returns `None`.
    pub(super) fn eval(&mut self, v: &Val, scope: &Rc<Scope>) -> Option<f64> {
        let r = match &v.kind {
            ValueKind::Num(x) => Ok(*x),
            ValueKind::Expr(e) => {
                let mut silent = false;
                let mut err_pos: Option<(ExprError, bool)> = None;
                let r = e.eval(&mut |n, off| {
                    let Some(sc) = find_param(scope, n) else {
                        if let Some(c) = crate::expr::constant(n) {
                            return Ok(c);
                        }
                        return Err(ExprError {
                            message: format!("undefined parameter `{n}`"),
                            offset: off,
                        });
                    };
                    match self.eval_param(&sc, n) {
                        Ok(v) => Ok(v),
                        Err(EvalErr::Silent) => {
                            silent = true;
                            Err(ExprError {
                                message: String::new(),
                                offset: off,
                            })
                        }
                        Err(EvalErr::Msg(m)) => {
                            err_pos = Some((
                                ExprError {
                                    message: m.message,
                                    offset: off,
                                },
                                true,
                            ));
                            Err(ExprError {
                                message: String::new(),
                                offset: off,
                            })
                        }
                    }
                });
                match r {
                    Ok(x) => Ok(x),
                    Err(_) if silent => Err(None),
                    Err(e) => Err(Some(err_pos.map(|p| p.0).unwrap_or(e))),
                }
            }
        };
        match r {
            Ok(x) if x.is_finite() => Some(x),
            Ok(x) => {
                self.diags.error(&v.span, format!("value evaluates to {x}"));
                None
            }
            Err(None) => None,
            Err(Some(e)) => {
                self.diags.error(&v.span.shifted(e.offset), e.message);
                None
            }
        }
    }

    /// Whether `name`, a `what` (subcircuit or model), is defined here for the first time; if not
    /// (first at `prev`), a warning, and the first definition stands, as in ngspice 39
    /// ("redefinition of .subckt NAME, ignored"; a second `.model` changes nothing): a library
    /// included twice.
    fn first_definition(&mut self, what: &str, name: &Name, prev: Option<&Span>) -> bool {
        let Some(prev) = prev else {
            return true;
        };
        self.diags.warning(
            &name.span,
            format!(
                "{what} `{}` defined again: the first definition (at {prev}) is used, as in \
                 ngspice",
                name.name
            ),
        );
        false
    }

    pub(super) fn new_scope(
        &mut self,
        stmts: &[Stmt],
        parent: Option<Rc<Scope>>,
        prefix: String,
        ports: HashMap<String, String>,
        params: HashMap<String, PState>,
    ) -> Rc<Scope> {
        let mut params = params;
        let mut subckts = HashMap::new();
        let mut models: HashMap<String, Rc<ModelSyn>> = HashMap::new();
        let mut param_spans: HashMap<String, Span> = HashMap::new();
        for s in stmts {
            match s {
                Stmt::Param(list) => {
                    for (n, v) in list {
                        if params.contains_key(&n.name) {
                            let at = param_spans
                                .get(&n.name)
                                .map(|s| format!(" (first defined at {s})"))
                                .unwrap_or_default();
                            self.diags
                                .error(&n.span, format!("duplicate parameter `{}`{at}", n.name));
                            continue;
                        }
                        param_spans.insert(n.name.clone(), n.span.clone());
                        params.insert(n.name.clone(), PState::Pending(v.clone()));
                    }
                }
                Stmt::Subckt(sc) => {
                    let prev = subckts
                        .get(&sc.name.name)
                        .map(|p: &Rc<Subckt>| &p.name.span);
                    if self.first_definition("subcircuit", &sc.name, prev) {
                        subckts.insert(sc.name.name.clone(), sc.clone());
                    }
                }
                Stmt::Model(m) => {
                    let prev = models.get(&m.name.name).map(|p| &p.name.span);
                    if self.first_definition("model", &m.name, prev) {
                        models.insert(m.name.name.clone(), m.clone());
                    }
                }
                _ => {}
            }
        }
        Rc::new(Scope {
            parent,
            params: RefCell::new(params),
            subckts,
            models,
            prefix,
            ports,
        })
    }
}
