//! `B n+ n- I={expr}` / `V={expr}`: the behavioural source's expression compiled to an
//! `emt_core::behav` program. `.param`s and constants become numbers here, `time` is input 0,
//! each distinct `v(n)` / `v(n, m)` one further input (its nodes checked once every element
//! exists); each distinct `i(vname)` one further input, the voltage of a hidden node
//! `<bname>#i<k>` driven by a unit-gain CCVS (`H`) `<bname>#i<k>` controlled by `vname`, so that
//! the source's current (an MNA unknown) linearises like a voltage.

use super::scope::Scope;
use super::{Elab, ElementKind};
use crate::diag::Span;
use crate::expr::{Expr, Func, Op as B};
use crate::parse::{Name, Val, ValueKind};
use emt_core::behav::Op;
use std::rc::Rc;

/// The sensed node pairs of one expression while it is compiled.
type Sense = Vec<(String, String)>;

/// The hidden unit-gain CCVS elements (name, kind) that make `i(vname)` a sensed voltage.
pub(super) type Sensors = Vec<(String, ElementKind)>;

/// An expression being compiled: the B source's name, its sensed pairs and current sensors.
struct Compiling<'a> {
    bname: &'a str,
    sense: Sense,
    sensors: Sensors,
    /// `ddt()` occurrences so far.
    ddts: u32,
}

impl Elab<'_> {
    /// The B source `name` between `nodes` with expression `value` (its current, or with
    /// `voltage` its voltage), and the hidden current sensors its `i(...)` need.
    pub(super) fn behavioural(
        &mut self,
        name: &str,
        (nodes, value, voltage): (&[Name; 2], &Val, bool),
        scope: &Rc<Scope>,
    ) -> Option<(ElementKind, Sensors)> {
        let (pos, neg) = (self.node(scope, &nodes[0]), self.node(scope, &nodes[1]));
        let mut ops = Vec::new();
        let mut cx = Compiling {
            bname: name,
            sense: Sense::new(),
            sensors: Sensors::new(),
            ddts: 0,
        };
        match &value.kind {
            ValueKind::Num(x) => ops.push(Op::Const(*x)),
            ValueKind::Expr(e) => {
                self.behav_ops(e, (&value.span, scope), &mut ops, &mut cx)?;
            }
        }
        let kind = ElementKind::Behav {
            pos,
            neg,
            ops,
            sense: cx.sense,
            voltage,
        };
        Some((kind, cx.sensors))
    }

    /// ngspice's nonlinear capacitor, `C n+ n- c='expr'` whose expression reads `v()` or `i()`:
    /// the current `i = m scale expr dv/dt` of a B source `I = {expr * ddt(v(n+, n-))}` (checked
    /// against ngspice 39: `c='1u*(1+v(a))'` charged through 1 kohm follows `C(v) dv/dt`, not the
    /// derivative of `C(v) v`, within 0.1 % of an ODE solution). Its `IC=` has no state to set:
    /// a warning.
    /// An inductance that reads the circuit is an error naming `.emt nlind`.
    pub(super) fn nonlinear_reactor(
        &mut self,
        name: &str,
        inductor: bool,
        (nodes, value, ic): (&[Name; 2], &Val, Option<&Val>),
        mult: &Option<Box<[Option<Val>; 2]>>,
        scope: &Rc<Scope>,
    ) -> Option<(ElementKind, Sensors)> {
        let ValueKind::Expr(e) = &value.kind else {
            unreachable!("only an expression reads the circuit")
        };
        if inductor {
            self.diags.error(
                &value.span,
                format!(
                    "`{name}`: an inductance that is an expression of `v()`/`i()` (a nonlinear \
                     inductor) is not supported; a saturable inductor is `.emt nlind NAME n1 n2 \
                     table=(i1 flux1 ...)`"
                ),
            );
            return None;
        }
        // ngspice's `captemp.c`/`capload.c`: C scale m
        let (m, scale) = self.multiplier(mult, scope)?;
        let m = m * scale;
        if let Some(ic) = ic {
            self.diags.warning(
                &ic.span,
                format!(
                    "`ic=` of `{name}` ignored: its capacitance is an expression of the circuit \
                     (a nonlinear capacitor, solved as the current C(v) dv/dt), which keeps no \
                     initial voltage of its own"
                ),
            );
        }
        let dv = Expr::Call(
            Func::Ddt,
            vec![Expr::Volt(
                nodes[0].name.clone(),
                Some(nodes[1].name.clone()),
                0,
            )],
        );
        let c = Expr::Bin(B::Mul, Box::new(Expr::Num(m)), Box::new(e.clone()));
        let val = Val {
            kind: ValueKind::Expr(Expr::Bin(B::Mul, Box::new(c), Box::new(dv))),
            span: value.span.clone(),
        };
        self.behavioural(name, (nodes, &val, false), scope)
    }

    /// Postfix code of `e` into `ops`; `None` after an error (reported).
    fn behav_ops(
        &mut self,
        e: &Expr,
        (span, scope): (&Span, &Rc<Scope>),
        ops: &mut Vec<Op>,
        cx: &mut Compiling,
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
                self.behav_ops(a, at, ops, cx)?;
                ops.push(Op::Neg);
            }
            Expr::Not(a) => {
                self.behav_ops(a, at, ops, cx)?;
                ops.push(Op::Not);
            }
            Expr::Bin(op, a, b) => {
                self.behav_ops(a, at, ops, cx)?;
                self.behav_ops(b, at, ops, cx)?;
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
            Expr::Call(Func::Ddt, args) => {
                // the backward difference over the step (`emt_core::behav`, docs/models.md)
                for a in args {
                    self.behav_ops(a, at, ops, cx)?;
                }
                ops.push(Op::Ddt(cx.ddts));
                cx.ddts += 1;
            }
            Expr::Call(Func::Limit, args) => {
                // max(x, lo) then min(.., hi)
                self.diags.warning(
                    span,
                    "`limit(x, lo, hi)` is read as the clamp of x to [lo, hi] (PSpice, LTspice, \
                     Xyce); ngspice 39 evaluates it in a B source as 0 (its `limit` is a \
                     statistical function), so ngspice gives this source another value",
                );
                self.behav_ops(&args[0], at, ops, cx)?;
                self.behav_ops(&args[1], at, ops, cx)?;
                ops.push(Op::Max);
                self.behav_ops(&args[2], at, ops, cx)?;
                ops.push(Op::Min);
            }
            Expr::Call(f, args) => {
                for a in args {
                    self.behav_ops(a, at, ops, cx)?;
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
                    Func::Fn1(f) => f.op(),
                    Func::Ddt | Func::Limit => unreachable!("compiled above"),
                });
            }
            Expr::Cond(c, a, b) => {
                self.behav_ops(c, at, ops, cx)?;
                self.behav_ops(a, at, ops, cx)?;
                self.behav_ops(b, at, ops, cx)?;
                ops.push(Op::Select);
            }
            Expr::Volt(p, q, off) => {
                let here = span.shifted(*off);
                let p = self.sensed_node(scope, p, &here);
                let q = match q {
                    Some(q) => self.sensed_node(scope, q, &here),
                    None => "0".to_string(),
                };
                ops.push(Op::Input(cx.input((p, q))));
            }
            Expr::Curr(n, off) => {
                let src = format!("{}{}", scope.prefix, n);
                self.sensed_src.push((src.clone(), span.shifted(*off)));
                ops.push(Op::Input(self.current_input(src, cx)));
            }
        }
        Some(())
    }

    /// The input that reads the current of voltage source `src` (full name): the node of a
    /// hidden unit CCVS, one per source and B source.
    fn current_input(&mut self, src: String, cx: &mut Compiling) -> u32 {
        let k = match cx.sensors.iter().position(
            |(_, e)| matches!(e, ElementKind::Controlled { ctrl_source: Some(s), .. } if *s == src),
        ) {
            Some(k) => k,
            None => {
                let hidden = format!("{}#i{}", cx.bname, cx.sensors.len() + 1);
                self.out.nodes.insert(hidden.clone());
                let h = ElementKind::Controlled {
                    kind: 'h',
                    pos: hidden.clone(),
                    neg: "0".into(),
                    ctrl_nodes: None,
                    ctrl_source: Some(src),
                    gain: 1.0,
                };
                cx.sensors.push((hidden, h));
                cx.sensors.len() - 1
            }
        };
        let node = cx.sensors[k].0.clone();
        cx.input((node, "0".into()))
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

    /// Every node a `v(...)` reads exists (an element connects to it), and every `i(...)`
    /// names an independent voltage source.
    pub(super) fn check_sensed(&mut self) {
        for (n, at) in std::mem::take(&mut self.sensed_src) {
            let e = self.out.elements.iter().find(|e| e.name == n);
            match e.map(|e| &e.kind) {
                Some(ElementKind::Vsource { .. }) => {}
                Some(_) => self.diags.error(
                    &at,
                    format!(
                        "`i({n})` in a B source: `{n}` is not an independent voltage source \
                         (a B source reads the current of a `V` element)"
                    ),
                ),
                None => self.diags.error(
                    &at,
                    format!("unknown voltage source `{n}` in `i(...)` of a B source"),
                ),
            }
        }
        for (n, at) in std::mem::take(&mut self.sensed) {
            if !self.out.nodes.contains(&n) {
                self.diags
                    .error(&at, format!("unknown node `{n}` in `v(...)` of a B source"));
            }
        }
    }
}

impl Compiling<'_> {
    /// The input number of the sensed pair `pair` (a new input when it is new).
    fn input(&mut self, pair: (String, String)) -> u32 {
        let k = match self.sense.iter().position(|s| *s == pair) {
            Some(k) => k,
            None => {
                self.sense.push(pair);
                self.sense.len() - 1
            }
        };
        k as u32 + 1
    }
}
