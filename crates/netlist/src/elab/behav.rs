//! `B n+ n- I={expr}`: the behavioural current source's expression compiled to an
//! `emt_core::behav` program. `.param`s and constants become numbers here, `time` is input 0,
//! each distinct `v(n)` / `v(n, m)` one further input (its nodes checked once every element
//! exists); `i(...)` is an error naming the feature.

use super::scope::Scope;
use super::{Elab, ElementKind};
use crate::diag::Span;
use crate::expr::{Expr, Func, Op as B};
use crate::parse::{Name, Val, ValueKind};
use emt_core::behav::Op;
use std::rc::Rc;

/// The sensed node pairs of one expression while it is compiled.
type Sense = Vec<(String, String)>;

impl Elab<'_> {
    /// The B source `nodes` with current `value`.
    pub(super) fn behavioural(
        &mut self,
        nodes: &[Name; 2],
        value: &Val,
        scope: &Rc<Scope>,
    ) -> Option<ElementKind> {
        let (pos, neg) = (self.node(scope, &nodes[0]), self.node(scope, &nodes[1]));
        let mut ops = Vec::new();
        let mut sense = Sense::new();
        match &value.kind {
            ValueKind::Num(x) => ops.push(Op::Const(*x)),
            ValueKind::Expr(e) => {
                self.behav_ops(e, (&value.span, scope), &mut ops, &mut sense)?;
            }
        }
        Some(ElementKind::Behav {
            pos,
            neg,
            ops,
            sense,
        })
    }

    /// Postfix code of `e` into `ops`; `None` after an error (reported).
    fn behav_ops(
        &mut self,
        e: &Expr,
        (span, scope): (&Span, &Rc<Scope>),
        ops: &mut Vec<Op>,
        sense: &mut Sense,
    ) -> Option<()> {
        let at = (span, scope);
        match e {
            Expr::Num(v) => ops.push(Op::Const(*v)),
            Expr::Var(n, _) if n == "time" => ops.push(Op::Input(0)),
            Expr::Var(..) => {
                // a parameter or constant: its value, errors at its position
                let v = Val {
                    kind: ValueKind::Expr(e.clone()),
                    span: span.clone(),
                };
                ops.push(Op::Const(self.eval(&v, scope)?));
            }
            Expr::Neg(a) => {
                self.behav_ops(a, at, ops, sense)?;
                ops.push(Op::Neg);
            }
            Expr::Not(a) => {
                self.behav_ops(a, at, ops, sense)?;
                ops.push(Op::Not);
            }
            Expr::Bin(op, a, b) => {
                self.behav_ops(a, at, ops, sense)?;
                self.behav_ops(b, at, ops, sense)?;
                ops.push(match op {
                    B::Add => Op::Add,
                    B::Sub => Op::Sub,
                    B::Mul => Op::Mul,
                    B::Div => Op::Div,
                    B::Pow => Op::Pow,
                    B::Eq => Op::Eq,
                    B::Ne => Op::Ne,
                    B::Lt => Op::Lt,
                    B::Le => Op::Le,
                    B::Gt => Op::Gt,
                    B::Ge => Op::Ge,
                    B::And => Op::And,
                    B::Or => Op::Or,
                });
            }
            Expr::Call(f, args) => {
                for a in args {
                    self.behav_ops(a, at, ops, sense)?;
                }
                ops.push(match f {
                    Func::Sqrt => Op::Sqrt,
                    Func::Sin => Op::Sin,
                    Func::Cos => Op::Cos,
                    Func::Tan => Op::Tan,
                    Func::Exp => Op::Exp,
                    Func::Log => Op::Ln,
                    Func::Abs => Op::Abs,
                    Func::Sgn => Op::Sgn,
                    Func::Min => Op::Min,
                    Func::Max => Op::Max,
                    Func::Pow => Op::Pow,
                    Func::Pwr => Op::Pwr,
                });
            }
            Expr::Cond(c, a, b) => {
                self.behav_ops(c, at, ops, sense)?;
                self.behav_ops(a, at, ops, sense)?;
                self.behav_ops(b, at, ops, sense)?;
                ops.push(Op::Select);
            }
            Expr::Volt(p, q, off) => {
                let here = span.shifted(*off);
                let p = self.sensed_node(scope, p, &here);
                let q = match q {
                    Some(q) => self.sensed_node(scope, q, &here),
                    None => "0".to_string(),
                };
                let pair = (p, q);
                let k = match sense.iter().position(|s| *s == pair) {
                    Some(k) => k,
                    None => {
                        sense.push(pair);
                        sense.len() - 1
                    }
                };
                ops.push(Op::Input(k as u32 + 1));
            }
            Expr::Curr(n, off) => {
                self.diags.error(
                    &span.shifted(*off),
                    format!(
                        "`i({n})` in a B source's expression: a source's current as a control is \
                         not supported by emt (`v(...)`, `time` and parameters are)"
                    ),
                );
                return None;
            }
        }
        Some(())
    }

    /// The full name of node `n` read by `v(...)` in `scope`, to be checked at the end.
    fn sensed_node(&mut self, scope: &Rc<Scope>, n: &str, at: &Span) -> String {
        if n == "0" || n == "gnd" {
            return "0".into();
        }
        let full = match scope.ports.get(n) {
            Some(outer) => outer.clone(),
            None => format!("{}{}", scope.prefix, n),
        };
        self.sensed.push((full.clone(), at.clone()));
        full
    }

    /// Every node a `v(...)` reads exists (an element connects to it).
    pub(super) fn check_sensed(&mut self) {
        for (n, at) in std::mem::take(&mut self.sensed) {
            if !self.out.nodes.contains(&n) {
                self.diags
                    .error(&at, format!("unknown node `{n}` in `v(...)` of a B source"));
            }
        }
    }
}
