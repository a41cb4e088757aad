//! `.meas tran` lines checked against the circuit: their probes must exist, and a `PARAM=`
//! expression name earlier measurements or top-level parameters (whose values it keeps). A name
//! defined again is a warning (ngspice evaluates both; later references read the last).

use super::{Elab, ProbeReq};
use crate::diag::Span;
use crate::expr::Expr;
use crate::parse::{MeasKindSyn, Stmt, Val, ValueKind};
use emt_analysis::meas::Kind;
use std::collections::HashMap;
use std::rc::Rc;

/// A validated `.meas tran` measurement.
#[derive(Clone, Debug)]
pub struct Meas {
    /// The result's name (lower-cased, as ngspice prints it).
    pub name: String,
    /// Where the line is.
    pub span: Span,
    /// What it computes.
    pub kind: MeasKind,
}

/// What a measurement computes.
#[derive(Clone, Debug)]
pub enum MeasKind {
    /// A measurement of probes (evaluated by `emt_analysis::meas::Measurer`).
    Probe(Kind<ProbeReq>),
    /// `PARAM='expr'` of earlier results and top-level parameters.
    Param(MeasExpr),
    /// A measurement written so that ngspice reports it as failed (the reason); so does emt.
    Failed(String),
}

/// A `PARAM=` expression with the values of the top-level parameters it names.
#[derive(Clone, Debug)]
pub struct MeasExpr {
    expr: Expr,
    params: HashMap<String, f64>,
}

impl MeasExpr {
    /// Evaluate with `result` giving earlier measurements' values (`None`: that one failed).
    pub fn eval(&self, result: &dyn Fn(&str) -> Option<Option<f64>>) -> Result<f64, String> {
        self.expr
            .eval(&mut |n, off| {
                let message = match result(n) {
                    Some(Some(v)) => return Ok(v),
                    Some(None) => format!("measurement `{n}` has no value"),
                    None => match self.params.get(n) {
                        Some(v) => return Ok(*v),
                        None => format!("unknown name `{n}`"),
                    },
                };
                Err(crate::expr::ExprError {
                    message,
                    offset: off,
                })
            })
            .map_err(|e| e.message)
    }
}

/// The variables of an expression.
fn vars<'e>(e: &'e Expr, out: &mut Vec<&'e str>) {
    match e {
        Expr::Num(_) => {}
        Expr::Var(n, _) => out.push(n),
        Expr::Neg(a) | Expr::Not(a) => vars(a, out),
        Expr::Bin(_, a, b) => {
            vars(a, out);
            vars(b, out);
        }
        Expr::Call(_, args) => args.iter().for_each(|a| vars(a, out)),
        Expr::Cond(c, a, b) => {
            vars(c, out);
            vars(a, out);
            vars(b, out);
        }
        Expr::Volt(..) | Expr::Curr(..) => {}
    }
}

impl Elab<'_> {
    /// The top-level `.meas tran` lines into `out.meas`.
    pub(super) fn measurements(&mut self, stmts: &[Stmt], top: &Rc<super::scope::Scope>) {
        let mut seen: HashMap<String, Span> = HashMap::new();
        for s in stmts {
            let Stmt::Meas(m) = s else { continue };
            if self.out.meas.len() >= crate::limits::MAX_MEAS {
                let max = crate::limits::MAX_MEAS;
                self.diags.error(
                    &m.span,
                    format!("more than limit MAX_MEAS = {max} `.meas` lines"),
                );
                return;
            }
            if let Some(first) = seen.get(&m.name.name) {
                // ngspice evaluates and prints every one; a later `PARAM=` reads the last
                self.diags.warning(
                    &m.name.span,
                    format!(
                        "`.meas` result `{}` is defined again (first at {first}): both are \
                         evaluated and printed (and are sweep columns); a later `PARAM=` and \
                         `--meas-out` read this one",
                        m.name.name
                    ),
                );
            }
            let kind = match &m.kind {
                MeasKindSyn::Kind(k) => {
                    let mut ok = true;
                    for p in k.signals() {
                        if let Err(e) = self.out.check_probe(&p.what) {
                            self.diags.error(&p.span, e.to_string());
                            ok = false;
                        }
                    }
                    if !ok {
                        continue;
                    }
                    MeasKind::Probe(k.map(&mut |p| ProbeReq {
                        label: p.label.clone(),
                        what: p.what.clone(),
                    }))
                }
                MeasKindSyn::Param(e) => {
                    let mut names = Vec::new();
                    vars(e, &mut names);
                    let mut params = HashMap::new();
                    let mut ok = true;
                    for n in names {
                        if seen.contains_key(n) || params.contains_key(n) {
                            continue;
                        }
                        let v = Val {
                            kind: ValueKind::Expr(Expr::Var(n.to_string(), 0)),
                            span: m.name.span.clone(),
                        };
                        match self.eval(&v, top) {
                            Some(x) => {
                                params.insert(n.to_string(), x);
                            }
                            None => ok = false,
                        }
                    }
                    if !ok {
                        continue;
                    }
                    MeasKind::Param(MeasExpr {
                        expr: e.clone(),
                        params,
                    })
                }
                MeasKindSyn::Failed(why) => MeasKind::Failed(why.clone()),
            };
            seen.entry(m.name.name.clone())
                .or_insert_with(|| m.name.span.clone());
            self.out.meas.push(Meas {
                name: m.name.name.clone(),
                span: m.span.clone(),
                kind,
            });
        }
    }
}
