//! The elaborator: the syntax tree to a validated, flat circuit description. Evaluates parameters in
//! their scopes, expands subcircuit instances (hierarchical names `x1.r3`), resolves models, checks names
//! and probes. Every error is collected.

use crate::diag::{Diagnostics, Span};
use crate::expr::ExprError;
use crate::lex::{self, TokKind, Token};
use crate::parse::{
    ElemStmt, ElemSyn, EmtKind, ModelSyn, ModelType, Name, ProbeWhat, Stmt, Subckt, Val, ValueKind,
    WaveSyn,
};
use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::rc::Rc;

/// A source waveform with all values evaluated (SPICE defaults filled in).
#[derive(Clone, Debug, PartialEq)]
pub enum Wave {
    /// Constant, V or A.
    Dc(f64),
    /// `SIN(vo va freq td theta phase_deg)`.
    Sin {
        /// Offset.
        vo: f64,
        /// Peak amplitude.
        va: f64,
        /// Hz.
        freq: f64,
        /// Delay, s.
        td: f64,
        /// Damping, 1/s.
        theta: f64,
        /// Phase, degrees.
        phase_deg: f64,
    },
    /// `PULSE(v1 v2 td tr tf pw per)`, times in s.
    Pulse {
        /// Initial value.
        v1: f64,
        /// Pulsed value.
        v2: f64,
        /// Delay.
        td: f64,
        /// Rise time.
        tr: f64,
        /// Fall time.
        tf: f64,
        /// Width.
        pw: f64,
        /// Period.
        per: f64,
    },
    /// `PWL(t v ...) [r=]`.
    Pwl {
        /// (s, value) points.
        points: Vec<(f64, f64)>,
        /// Start of the repeated section, s.
        repeat_from: Option<f64>,
    },
    /// Set by a controller (`.emt vext`/`iext`), with its initial value.
    External(f64),
}

/// Winding connection of a three-phase transformer side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Conn {
    /// Star, neutral floating.
    Y,
    /// Star, neutral grounded.
    Yg,
    /// Delta.
    D,
}

/// One side of a three-phase transformer.
#[derive(Clone, Debug, PartialEq)]
pub struct Side3 {
    /// Phase nodes a, b, c.
    pub abc: [String; 3],
    /// Connection.
    pub conn: Conn,
    /// Rated line-to-line voltage, V rms.
    pub vll: f64,
    /// Winding resistance, ohm.
    pub r: f64,
    /// Winding leakage inductance, H.
    pub l: f64,
}

/// One winding of a single-phase transformer.
#[derive(Clone, Debug, PartialEq)]
pub struct Winding1 {
    /// Dotted node.
    pub pos: String,
    /// Other node.
    pub neg: String,
    /// Rated voltage, V.
    pub v: f64,
    /// Resistance, ohm.
    pub r: f64,
    /// Leakage inductance, H.
    pub l: f64,
}

/// A flat element: names and nodes are full hierarchical names, values in SI units.
#[derive(Clone, Debug, PartialEq)]
pub enum ElementKind {
    /// Resistor, ohm.
    Resistor { a: String, b: String, ohm: f64 },
    /// Inductor, H, initial current A.
    Inductor {
        a: String,
        b: String,
        henry: f64,
        ic: Option<f64>,
    },
    /// Capacitor, F, initial voltage V.
    Capacitor {
        a: String,
        b: String,
        farad: f64,
        ic: Option<f64>,
    },
    /// Mutual coupling of two inductors (full names).
    Coupling { l1: String, l2: String, k: f64 },
    /// Voltage source.
    Vsource {
        pos: String,
        neg: String,
        wave: Wave,
    },
    /// Current source (flows pos -> source -> neg).
    Isource {
        pos: String,
        neg: String,
        wave: Wave,
    },
    /// SPICE `S` switch.
    VSwitch {
        a: String,
        b: String,
        cp: String,
        cn: String,
        vt: f64,
        vh: f64,
        ron: f64,
        roff: f64,
        on: bool,
    },
    /// Diode (EMT two-state model).
    Diode {
        anode: String,
        cathode: String,
        ron: f64,
        roff: f64,
        vf: f64,
    },
    /// Three-phase source (line-to-line rms V, Hz, degrees).
    Vsrc3 {
        abc: [String; 3],
        n: String,
        vll: f64,
        freq: f64,
        phase_deg: f64,
    },
    /// Single-phase transformer with 2 or 3 windings; magnetising branch on winding 1 (ohm, H; infinite = absent).
    Xfmr {
        windings: Vec<Winding1>,
        rm: f64,
        lm: f64,
    },
    /// Three-phase transformer bank.
    Xfmr3 { sides: [Side3; 2], rm: f64, lm: f64 },
    /// Time-controlled breaker.
    Breaker {
        a: String,
        b: String,
        times: Vec<f64>,
        closed: bool,
        izero: bool,
        ron: f64,
        roff: f64,
    },
    /// Ideal switch whose gate a Rust controller sets (`ControlIo::set_gate`); `closed`: the netlist's
    /// controller closes it at t = 0.
    Switch {
        a: String,
        b: String,
        closed: bool,
        ron: f64,
        roff: f64,
    },
    /// IGBT with anti-parallel diode; `ctrl` = gate control nodes when netlist-gated.
    Igbt {
        c: String,
        e: String,
        ctrl: Option<(String, String)>,
        vt: f64,
        vh: f64,
        ron: f64,
        roff: f64,
        rd: f64,
        vfd: f64,
    },
}

/// A flat element.
#[derive(Clone, Debug, PartialEq)]
pub struct Element {
    /// Full lower-case name (`x1.r3`).
    pub name: String,
    /// Where it was written.
    pub span: Span,
    /// What it is.
    pub kind: ElementKind,
}

/// The transient analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct Tran {
    /// TSTEP, s.
    pub tstep: f64,
    /// TSTOP, s.
    pub tstop: f64,
    /// TSTART, s (no output before it).
    pub tstart: f64,
    /// TMAX, s.
    pub tmax: Option<f64>,
    /// UIC given.
    pub uic: bool,
}

impl Tran {
    /// The EMT time step: TMAX when given, else TSTEP (s).
    pub fn dt(&self) -> f64 {
        self.tmax.filter(|t| *t > 0.0).unwrap_or(self.tstep)
    }
}

/// A validated probe.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeReq {
    /// The column label (as written, lower-cased).
    pub label: String,
    /// The measurement, full names.
    pub what: ProbeWhat,
}

/// The validated, flat netlist.
#[derive(Clone, Debug, Default)]
pub struct Netlist {
    /// Title line.
    pub title: String,
    /// Elements in netlist order (instances expanded in place).
    pub elements: Vec<Element>,
    /// `.tran`, if given.
    pub tran: Option<Tran>,
    /// Probes selected by `.save`/`.probe`/`.print` (empty: none selected).
    pub probes: Vec<ProbeReq>,
    /// Top-level nodes (ground excluded) in order of first appearance.
    pub top_nodes: Vec<String>,
    /// Every node name (full names), ground excluded.
    pub nodes: HashSet<String>,
    /// Names that `i(...)` accepts: elements and their parts (`vs.a`, `t1.1`).
    pub current_names: HashSet<String>,
}

impl Netlist {
    /// Check a probe against the circuit: nodes and elements must exist. `Err` names the unknown one.
    pub fn check_probe(&self, what: &ProbeWhat) -> Result<(), String> {
        let node_ok = |n: &str| n == "0" || n == "gnd" || self.nodes.contains(n);
        match what {
            ProbeWhat::V(a, b) => {
                for n in std::iter::once(a).chain(b.iter()) {
                    if !node_ok(n) {
                        return Err(format!("unknown node `{n}` in probe"));
                    }
                }
                Ok(())
            }
            ProbeWhat::I(e) => {
                if self.current_names.contains(e) {
                    Ok(())
                } else {
                    Err(format!("unknown element `{e}` in probe"))
                }
            }
        }
    }
}

enum PState {
    Pending(Val),
    Busy,
    Done(f64),
    Failed,
}

struct Scope {
    parent: Option<Rc<Scope>>,
    params: RefCell<HashMap<String, PState>>,
    subckts: HashMap<String, Rc<Subckt>>,
    models: HashMap<String, Rc<ModelSyn>>,
    prefix: String,
    ports: HashMap<String, String>,
}

/// Silent: the error was already reported.
enum EvalErr {
    Silent,
    Msg(ExprError),
}

struct Elab<'d> {
    diags: &'d mut Diagnostics,
    out: Netlist,
    names: HashMap<String, Span>,
    couplings: Vec<(usize, Span, Span)>,
    tstop_hint: Option<(f64, f64)>,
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

const SW_PARAMS: &[&str] = &["vt", "vh", "ron", "roff"];
const D_PARAMS: &[&str] = &[
    "is", "js", "n", "rs", "cjo", "cj0", "cj", "vj", "pb", "m", "mj", "tt", "bv", "vb", "ibv",
    "ib", "eg", "xti", "kf", "af", "fc", "tnom", "tref", "area", "cjsw", "cjp", "php", "mjsw",
    "ikf", "ik", "ikr", "isr", "nr", "nbv", "ibvl", "nbvl", "trs", "tbv", "tcv", "level", "vf",
    "roff", "lm", "lp", "xm", "xp", "jsw", "ns", "rsw",
];

impl<'d> Elab<'d> {
    fn eval_param(&mut self, scope: &Rc<Scope>, name: &str) -> Result<f64, EvalErr> {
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
                let r = self.eval(&val, scope);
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
    fn eval(&mut self, v: &Val, scope: &Rc<Scope>) -> Option<f64> {
        let r = match &v.kind {
            ValueKind::Num(x) => Ok(*x),
            ValueKind::Expr(e) => {
                let mut silent = false;
                let mut err_pos: Option<(ExprError, bool)> = None;
                let r = e.eval(&mut |n, off| {
                    let Some(sc) = find_param(scope, n) else {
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

    fn node(&mut self, scope: &Rc<Scope>, n: &Name) -> String {
        if n.name == "0" || n.name == "gnd" {
            return "0".into();
        }
        if let Some(outer) = scope.ports.get(&n.name) {
            return outer.clone();
        }
        let full = format!("{}{}", scope.prefix, n.name);
        if self.out.nodes.insert(full.clone()) && scope.prefix.is_empty() {
            self.out.top_nodes.push(full.clone());
        }
        full
    }

    fn add(&mut self, name: String, span: &Span, kind: ElementKind, parts: &[String]) {
        self.out.current_names.insert(name.clone());
        for p in parts {
            self.out.current_names.insert(format!("{name}.{p}"));
        }
        self.out.elements.push(Element {
            name,
            span: span.clone(),
            kind,
        });
    }

    fn new_scope(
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
                    if let Some(prev) = subckts.get(&sc.name.name) {
                        let prev: &Rc<Subckt> = prev;
                        self.diags.error(
                            &sc.name.span,
                            format!(
                                "duplicate subcircuit `{}` (first defined at {})",
                                sc.name.name, prev.name.span
                            ),
                        );
                        continue;
                    }
                    subckts.insert(sc.name.name.clone(), sc.clone());
                }
                Stmt::Model(m) => {
                    if let Some(prev) = models.get(&m.name.name) {
                        self.diags.error(
                            &m.name.span,
                            format!(
                                "duplicate model `{}` (first defined at {})",
                                m.name.name, prev.name.span
                            ),
                        );
                        continue;
                    }
                    models.insert(m.name.name.clone(), m.clone());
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

    fn block(&mut self, stmts: &[Stmt], scope: &Rc<Scope>, chain: &mut Vec<String>) {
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
    fn body(&mut self, stmts: &[Stmt], scope: &Rc<Scope>, chain: &mut Vec<String>) {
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
                Stmt::Tran(t) if !scope.prefix.is_empty() || !chain.is_empty() => {
                    self.diags.error(&t.span, "`.tran` inside a subcircuit")
                }
                Stmt::Save(p, _) if !chain.is_empty() => {
                    if let Some(p) = p.first() {
                        self.diags
                            .error(&p.span, "probe selection inside a subcircuit")
                    }
                }
                _ => {}
            }
        }
    }

    fn model(
        &mut self,
        scope: &Rc<Scope>,
        name: &Name,
        want: ModelType,
    ) -> Option<(Rc<ModelSyn>, Rc<Scope>)> {
        let mut s = Some(scope.clone());
        while let Some(sc) = s {
            if let Some(m) = sc.models.get(&name.name) {
                if m.mtype != want {
                    let w = if want == ModelType::Sw { "SW" } else { "D" };
                    self.diags.error(
                        &name.span,
                        format!("model `{}` is not a {w} model", name.name),
                    );
                    return None;
                }
                return Some((m.clone(), sc.clone()));
            }
            s = sc.parent.clone();
        }
        self.diags
            .error(&name.span, format!("unknown model `{}`", name.name));
        None
    }

    fn model_params(
        &mut self,
        m: &ModelSyn,
        scope: &Rc<Scope>,
        known: &[&str],
    ) -> HashMap<String, f64> {
        let mut out = HashMap::new();
        for (n, v) in &m.params {
            if !known.contains(&n.name.as_str()) {
                self.diags.warning(
                    &n.span,
                    format!("unknown model parameter `{}` ignored", n.name),
                );
                continue;
            }
            if let Some(x) = self.eval(v, scope) {
                out.insert(n.name.clone(), x);
            }
        }
        out
    }

    fn positive(&mut self, v: Option<f64>, span: &Span, what: &str) -> Option<f64> {
        let v = v?;
        if v > 0.0 {
            Some(v)
        } else {
            self.diags
                .error(span, format!("{what} must be positive, got {v}"));
            None
        }
    }

    fn wave(&mut self, w: &WaveSyn, scope: &Rc<Scope>, span: &Span) -> Option<Wave> {
        let vals = |list: &[Val], this: &mut Self| -> Option<Vec<f64>> {
            let v: Vec<Option<f64>> = list.iter().map(|v| this.eval(v, scope)).collect();
            v.into_iter().collect()
        };
        let (tstep, tstop) = self.tstop_hint.unwrap_or((0.0, 0.0));
        Some(match w {
            WaveSyn::Dc(v) => Wave::Dc(self.eval(v, scope)?),
            WaveSyn::Sin(a) => {
                let v = vals(a, self)?;
                let g = |i: usize, d: f64| v.get(i).copied().unwrap_or(d);
                let freq = match v.get(2) {
                    Some(f) => *f,
                    None if tstop > 0.0 => 1.0 / tstop,
                    None => {
                        self.diags.error(
                            span,
                            "`SIN` without a frequency needs `.tran` (default 1/TSTOP)",
                        );
                        return None;
                    }
                };
                Wave::Sin {
                    vo: v[0],
                    va: v[1],
                    freq,
                    td: g(3, 0.0),
                    theta: g(4, 0.0),
                    phase_deg: g(5, 0.0),
                }
            }
            WaveSyn::Pulse(a) => {
                let v = vals(a, self)?;
                let g = |i: usize, d: f64| v.get(i).copied().unwrap_or(d);
                Wave::Pulse {
                    v1: v[0],
                    v2: v[1],
                    td: g(2, 0.0),
                    tr: g(3, tstep),
                    tf: g(4, tstep),
                    pw: g(5, tstop),
                    per: g(6, tstop),
                }
            }
            WaveSyn::Pwl(a, r) => {
                let v = vals(a, self)?;
                let points: Vec<(f64, f64)> = v.chunks(2).map(|c| (c[0], c[1])).collect();
                for w in points.windows(2) {
                    if w[1].0 < w[0].0 {
                        self.diags.error(
                            span,
                            format!(
                                "`PWL` times must not decrease ({} after {})",
                                w[1].0, w[0].0
                            ),
                        );
                        return None;
                    }
                }
                let repeat_from = match r {
                    Some(r) => Some(self.eval(r, scope)?),
                    None => None,
                };
                Wave::Pwl {
                    points,
                    repeat_from,
                }
            }
        })
    }

    fn element(&mut self, e: &ElemStmt, scope: &Rc<Scope>, chain: &mut Vec<String>) {
        let name = format!("{}{}", scope.prefix, e.name.name);
        let sp = &e.name.span;
        // names are checked before the element itself, so that a broken first definition still clashes
        if let Some(first) = self.names.get(&name) {
            self.diags.error(
                sp,
                format!("duplicate element name `{name}` (first defined at {first})"),
            );
            return;
        }
        self.names.insert(name.clone(), sp.clone());
        let kind = match &e.syn {
            ElemSyn::R(n, v) => {
                let (a, b) = (self.node(scope, &n[0]), self.node(scope, &n[1]));
                let x = self.eval(v, scope);
                let Some(ohm) = x.filter(|x| *x != 0.0) else {
                    if x.is_some() {
                        self.diags
                            .error(&v.span, format!("resistor `{name}` has zero resistance"));
                    }
                    return;
                };
                ElementKind::Resistor { a, b, ohm }
            }
            ElemSyn::L(n, v, ic) | ElemSyn::C(n, v, ic) => {
                let (a, b) = (self.node(scope, &n[0]), self.node(scope, &n[1]));
                let x = self.eval(v, scope);
                let ic = match ic {
                    Some(ic) => match self.eval(ic, scope) {
                        Some(x) => Some(x),
                        None => return,
                    },
                    None => None,
                };
                let Some(x) = self.positive(x, &v.span, &format!("the value of `{name}`")) else {
                    return;
                };
                if matches!(e.syn, ElemSyn::L(..)) {
                    ElementKind::Inductor { a, b, henry: x, ic }
                } else {
                    ElementKind::Capacitor { a, b, farad: x, ic }
                }
            }
            ElemSyn::K(l1, l2, k) => {
                let Some(kv) = self.eval(k, scope) else {
                    return;
                };
                if !(kv > 0.0 && kv < 1.0) {
                    self.diags.error(
                        &k.span,
                        format!("coupling coefficient of `{name}` must be in (0, 1) (k = 1 makes the EMT inductance matrix singular), got {kv}"),
                    );
                    return;
                }
                let idx = self.out.elements.len();
                self.couplings.push((idx, l1.span.clone(), l2.span.clone()));
                ElementKind::Coupling {
                    l1: format!("{}{}", scope.prefix, l1.name),
                    l2: format!("{}{}", scope.prefix, l2.name),
                    k: kv,
                }
            }
            ElemSyn::V(n, w) | ElemSyn::I(n, w) => {
                let (pos, neg) = (self.node(scope, &n[0]), self.node(scope, &n[1]));
                let Some(wave) = self.wave(w, scope, sp) else {
                    return;
                };
                if matches!(e.syn, ElemSyn::V(..)) {
                    ElementKind::Vsource { pos, neg, wave }
                } else {
                    ElementKind::Isource { pos, neg, wave }
                }
            }
            ElemSyn::S(n, m, on) => {
                let nodes: Vec<String> = n.iter().map(|x| self.node(scope, x)).collect();
                let Some((model, mscope)) = self.model(scope, m, ModelType::Sw) else {
                    return;
                };
                let p = self.model_params(&model, &mscope, SW_PARAMS);
                let g = |k: &str, d: f64| p.get(k).copied().unwrap_or(d);
                let (ron, roff) = (g("ron", 1.0), g("roff", 1e12));
                if !(ron > 0.0 && roff > 0.0) || g("vh", 0.0) < 0.0 {
                    self.diags.error(
                        &model.name.span,
                        format!(
                            "model `{}`: Ron and Roff must be positive and Vh not negative",
                            model.name.name
                        ),
                    );
                    return;
                }
                ElementKind::VSwitch {
                    a: nodes[0].clone(),
                    b: nodes[1].clone(),
                    cp: nodes[2].clone(),
                    cn: nodes[3].clone(),
                    vt: g("vt", 0.0),
                    vh: g("vh", 0.0),
                    ron,
                    roff,
                    on: *on,
                }
            }
            ElemSyn::D(n, m) => {
                let (anode, cathode) = (self.node(scope, &n[0]), self.node(scope, &n[1]));
                let Some((model, mscope)) = self.model(scope, m, ModelType::D) else {
                    return;
                };
                let p = self.model_params(&model, &mscope, D_PARAMS);
                let ron = p.get("rs").copied().filter(|r| *r > 0.0).unwrap_or(1e-3);
                let roff = p.get("roff").copied().unwrap_or(1e6);
                let vf = p.get("vf").copied().unwrap_or(0.0);
                if roff.is_nan() || roff <= ron || vf < 0.0 {
                    self.diags.error(
                        &model.name.span,
                        format!(
                            "model `{}`: roff must exceed Rs and vf must not be negative",
                            model.name.name
                        ),
                    );
                    return;
                }
                ElementKind::Diode {
                    anode,
                    cathode,
                    ron,
                    roff,
                    vf,
                }
            }
            ElemSyn::X(nodes, sub, params) => {
                self.instance(&name, e, nodes, sub, params, scope, chain);
                return;
            }
            ElemSyn::Emt {
                kind,
                nodes,
                params,
                flags,
            } => {
                let Some(k) = self.emt(&name, sp, *kind, nodes, params, flags, scope) else {
                    return;
                };
                k
            }
        };
        let parts: Vec<String> = match &kind {
            ElementKind::Vsrc3 { .. } => vec!["a".into(), "b".into(), "c".into()],
            ElementKind::Xfmr { windings, .. } => {
                (1..=windings.len()).map(|k| k.to_string()).collect()
            }
            ElementKind::Xfmr3 { .. } => ["a", "b", "c", "a.1", "a.2", "b.1", "b.2", "c.1", "c.2"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            _ => vec![],
        };
        self.add(name, sp, kind, &parts);
    }

    #[allow(clippy::too_many_arguments)]
    fn instance(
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

    #[allow(clippy::too_many_arguments)]
    fn emt(
        &mut self,
        name: &str,
        sp: &Span,
        kind: EmtKind,
        nodes: &[Name],
        params: &[(Name, Vec<Token>)],
        flags: &[Name],
        scope: &Rc<Scope>,
    ) -> Option<ElementKind> {
        let (keys, flag_names): (&[&str], &[&str]) = match kind {
            EmtKind::Vsrc3 => (&["vll", "f", "phase"], &[]),
            EmtKind::Xfmr => (&["v", "r", "l", "rm", "lm"], &[]),
            EmtKind::Xfmr3 => (&["conn", "vll", "r", "l", "rm", "lm"], &[]),
            EmtKind::Breaker => (&["t", "ron", "roff"], &["closed", "izero"]),
            EmtKind::Switch => (&["ron", "roff"], &["closed"]),
            EmtKind::Igbt => (&["ctrl", "vt", "vh", "ron", "roff", "rd", "vfd"], &[]),
            EmtKind::Vext | EmtKind::Iext => (&["init"], &[]),
        };
        let mut ok = true;
        for (k, _) in params {
            if !keys.contains(&k.name.as_str()) {
                self.diags.error(
                    &k.span,
                    format!(
                        "unknown parameter `{}` of `.emt` element `{name}` (known: {})",
                        k.name,
                        keys.join(" ")
                    ),
                );
                ok = false;
            }
        }
        for f in flags {
            if !flag_names.contains(&f.name.as_str()) {
                let msg = if flag_names.is_empty() {
                    format!("unexpected `{}` (too many nodes?)", f.name)
                } else {
                    format!(
                        "unknown flag `{}` (known: {})",
                        f.name,
                        flag_names.join(" ")
                    )
                };
                self.diags.error(&f.span, msg);
                ok = false;
            }
        }
        let nodes: Vec<String> = nodes.iter().map(|n| self.node(scope, n)).collect();
        let get = |k: &str| params.iter().find(|(n, _)| n.name == k);
        // numbers of a list parameter, with the expected count
        let nums = |this: &mut Self, k: &str, count: Option<usize>| -> Option<Option<Vec<f64>>> {
            let Some((kn, items)) = get(k) else {
                return Some(None);
            };
            let mut v = Vec::new();
            for t in items {
                let x = match t.kind {
                    TokKind::Expr => {
                        let val = match crate::expr::parse(&t.text) {
                            Ok(e) => Val {
                                kind: ValueKind::Expr(e),
                                span: t.span.shifted(1),
                            },
                            Err(e) => {
                                this.diags.error(
                                    &t.span.shifted(1 + e.offset),
                                    format!("in expression `{}`: {}", t.text, e.message),
                                );
                                return None;
                            }
                        };
                        this.eval(&val, scope)?
                    }
                    _ => match lex::parse_number(&t.text) {
                        Some(x) => x,
                        None => {
                            this.diags
                                .error(&t.span, format!("bad number `{}`", t.text));
                            return None;
                        }
                    },
                };
                v.push(x);
            }
            if let Some(c) = count {
                if v.len() != c {
                    this.diags.error(
                        &kn.span,
                        format!("`{k}=` of `{name}` needs {c} value(s), got {}", v.len()),
                    );
                    return None;
                }
            }
            Some(Some(v))
        };
        let one = |this: &mut Self, k: &str, d: Option<f64>| -> Option<f64> {
            match nums(this, k, Some(1))? {
                Some(v) => Some(v[0]),
                None => {
                    if d.is_none() {
                        this.diags
                            .error(sp, format!("`.emt` element `{name}` needs `{k}=`"));
                    }
                    d
                }
            }
        };
        let out = match kind {
            EmtKind::Vsrc3 => {
                let vll = one(self, "vll", None);
                let f = one(self, "f", Some(50.0));
                let ph = one(self, "phase", Some(0.0));
                let vll = self.positive(vll, sp, "vll")?;
                let f = self.positive(f, sp, "f")?;
                ElementKind::Vsrc3 {
                    abc: [nodes[0].clone(), nodes[1].clone(), nodes[2].clone()],
                    n: nodes[3].clone(),
                    vll,
                    freq: f,
                    phase_deg: ph?,
                }
            }
            EmtKind::Xfmr => {
                let nw = nodes.len() / 2;
                let v = nums(self, "v", Some(nw));
                let r = nums(self, "r", Some(nw));
                let l = nums(self, "l", Some(nw));
                let rm = one(self, "rm", Some(f64::INFINITY));
                let lm = one(self, "lm", Some(f64::INFINITY));
                let (Some(v), Some(r), Some(l), Some(rm), Some(lm)) = (v, r, l, rm, lm) else {
                    return None;
                };
                let Some(v) = v else {
                    self.diags.error(
                        sp,
                        format!("`.emt xfmr {name}` needs `v=` (rated winding voltages)"),
                    );
                    return None;
                };
                let r = r.unwrap_or(vec![0.0; nw]);
                let l = l.unwrap_or(vec![0.0; nw]);
                if v.iter().any(|x| *x <= 0.0)
                    || r.iter().chain(&l).any(|x| *x < 0.0)
                    || rm <= 0.0
                    || lm <= 0.0
                {
                    self.diags.error(sp, format!("`{name}`: rated voltages, rm and lm must be positive, r and l not negative"));
                    return None;
                }
                let windings = (0..nw)
                    .map(|k| Winding1 {
                        pos: nodes[2 * k].clone(),
                        neg: nodes[2 * k + 1].clone(),
                        v: v[k],
                        r: r[k],
                        l: l[k],
                    })
                    .collect();
                ElementKind::Xfmr { windings, rm, lm }
            }
            EmtKind::Xfmr3 => {
                let vll = nums(self, "vll", Some(2));
                let r = nums(self, "r", Some(2));
                let l = nums(self, "l", Some(2));
                let rm = one(self, "rm", Some(f64::INFINITY));
                let lm = one(self, "lm", Some(f64::INFINITY));
                let conn = match get("conn") {
                    None => {
                        self.diags.error(
                            sp,
                            format!("`.emt xfmr3 {name}` needs `conn=` (y, yg or d per side)"),
                        );
                        None
                    }
                    Some((kn, items)) if items.len() != 2 => {
                        self.diags.error(
                            &kn.span,
                            format!("`conn=` of `{name}` needs 2 values, got {}", items.len()),
                        );
                        None
                    }
                    Some((_, items)) => {
                        let mut c = Vec::new();
                        for t in items {
                            match t.lower().as_str() {
                                "y" => c.push(Conn::Y),
                                "yg" => c.push(Conn::Yg),
                                "d" | "delta" => c.push(Conn::D),
                                _ => self.diags.error(
                                    &t.span,
                                    format!("unknown connection `{}` (y, yg or d)", t.text),
                                ),
                            }
                        }
                        (c.len() == 2).then_some(c)
                    }
                };
                let (Some(vll), Some(r), Some(l), Some(rm), Some(lm), Some(conn)) =
                    (vll, r, l, rm, lm, conn)
                else {
                    return None;
                };
                let Some(vll) = vll else {
                    self.diags
                        .error(sp, format!("`.emt xfmr3 {name}` needs `vll=`"));
                    return None;
                };
                let r = r.unwrap_or(vec![0.0; 2]);
                let l = l.unwrap_or(vec![0.0; 2]);
                if vll.iter().any(|x| *x <= 0.0)
                    || r.iter().chain(&l).any(|x| *x < 0.0)
                    || rm <= 0.0
                    || lm <= 0.0
                {
                    self.diags.error(
                        sp,
                        format!("`{name}`: vll, rm and lm must be positive, r and l not negative"),
                    );
                    return None;
                }
                let side = |k: usize| Side3 {
                    abc: [
                        nodes[3 * k].clone(),
                        nodes[3 * k + 1].clone(),
                        nodes[3 * k + 2].clone(),
                    ],
                    conn: conn[k],
                    vll: vll[k],
                    r: r[k],
                    l: l[k],
                };
                for (k, c) in conn.iter().enumerate() {
                    if *c == Conn::Y {
                        self.out.nodes.insert(format!("{name}.n{}", k + 1));
                    }
                }
                ElementKind::Xfmr3 {
                    sides: [side(0), side(1)],
                    rm,
                    lm,
                }
            }
            EmtKind::Breaker => {
                let t = nums(self, "t", None)?;
                let ron = one(self, "ron", Some(1e-3));
                let roff = one(self, "roff", Some(1e6));
                let Some(times) = t else {
                    self.diags.error(
                        sp,
                        format!("`.emt breaker {name}` needs `t=` (switching times)"),
                    );
                    return None;
                };
                if times.windows(2).any(|w| w[1] <= w[0]) || times.iter().any(|t| *t < 0.0) {
                    self.diags.error(
                        sp,
                        format!("switching times of `{name}` must be increasing and not negative"),
                    );
                    return None;
                }
                let ron = self.positive(ron, sp, "ron")?;
                let roff = self.positive(roff, sp, "roff")?;
                let has = |f: &str| flags.iter().any(|x| x.name == f);
                ElementKind::Breaker {
                    a: nodes[0].clone(),
                    b: nodes[1].clone(),
                    times,
                    closed: has("closed"),
                    izero: has("izero"),
                    ron,
                    roff,
                }
            }
            EmtKind::Switch => {
                let ron = one(self, "ron", Some(1e-3));
                let roff = one(self, "roff", Some(1e6));
                let ron = self.positive(ron, sp, "ron")?;
                let roff = self.positive(roff, sp, "roff")?;
                ElementKind::Switch {
                    a: nodes[0].clone(),
                    b: nodes[1].clone(),
                    closed: flags.iter().any(|x| x.name == "closed"),
                    ron,
                    roff,
                }
            }
            EmtKind::Igbt => {
                let ctrl = match get("ctrl") {
                    None => None,
                    Some((kn, items))
                        if items.len() != 2 || items.iter().any(|t| t.kind != TokKind::Word) =>
                    {
                        self.diags.error(
                            &kn.span,
                            format!("`ctrl=` of `{name}` needs two node names (ctrl=cp,cn)"),
                        );
                        return None;
                    }
                    Some((_, items)) => {
                        let a = self.node(
                            scope,
                            &Name {
                                name: items[0].lower(),
                                span: items[0].span.clone(),
                            },
                        );
                        let b = self.node(
                            scope,
                            &Name {
                                name: items[1].lower(),
                                span: items[1].span.clone(),
                            },
                        );
                        Some((a, b))
                    }
                };
                let vals: Vec<Option<f64>> = [
                    ("vt", 0.0),
                    ("vh", 0.0),
                    ("ron", 1e-3),
                    ("roff", 1e6),
                    ("rd", 1e-3),
                    ("vfd", 0.0),
                ]
                .iter()
                .map(|(k, d)| one(self, k, Some(*d)))
                .collect();
                let v: Vec<f64> = vals.into_iter().collect::<Option<Vec<_>>>()?;
                if !(v[2] > 0.0 && v[3] > v[2] && v[4] > 0.0 && v[3] > v[4])
                    || v[1] < 0.0
                    || v[5] < 0.0
                {
                    self.diags.error(sp, format!("`{name}`: ron, rd must be positive and below roff; vh, vfd not negative"));
                    return None;
                }
                ElementKind::Igbt {
                    c: nodes[0].clone(),
                    e: nodes[1].clone(),
                    ctrl,
                    vt: v[0],
                    vh: v[1],
                    ron: v[2],
                    roff: v[3],
                    rd: v[4],
                    vfd: v[5],
                }
            }
            EmtKind::Vext | EmtKind::Iext => {
                let init = one(self, "init", Some(0.0))?;
                let (pos, neg) = (nodes[0].clone(), nodes[1].clone());
                if kind == EmtKind::Vext {
                    ElementKind::Vsource {
                        pos,
                        neg,
                        wave: Wave::External(init),
                    }
                } else {
                    ElementKind::Isource {
                        pos,
                        neg,
                        wave: Wave::External(init),
                    }
                }
            }
        };
        ok.then_some(out)
    }
}

/// Elaborate a parsed netlist. Errors and warnings go to `diags`; the result is meaningful only when
/// `diags` has no errors.
pub fn elaborate(parsed: &crate::parse::Parsed, diags: &mut Diagnostics) -> Netlist {
    elaborate_with(parsed, &[], None, diags)
}

/// [`elaborate`] with top-level parameter overrides: each `(name, value)` replaces the value of the
/// top-level `.param name` (as if the line said `.param name=value`; parameters defined from it follow).
/// A name that is not a top-level parameter is an error at `origin` (the top file's first line when
/// `None` is given by a caller without a file).
pub fn elaborate_with(
    parsed: &crate::parse::Parsed,
    overrides: &[(&str, f64)],
    origin: Option<&Span>,
    diags: &mut Diagnostics,
) -> Netlist {
    let mut el = Elab {
        diags,
        out: Netlist {
            title: parsed.title.clone(),
            ..Default::default()
        },
        names: HashMap::new(),
        couplings: Vec::new(),
        tstop_hint: None,
    };
    let top = el.new_scope(
        &parsed.stmts,
        None,
        String::new(),
        HashMap::new(),
        HashMap::new(),
    );
    for (name, value) in overrides {
        let key = name.to_ascii_lowercase();
        let known = top.params.borrow().contains_key(&key);
        let at = origin
            .cloned()
            .unwrap_or_else(|| Span::new(&std::sync::Arc::from("<netlist>"), 1, 1));
        if !known {
            let mut names: Vec<String> = top.params.borrow().keys().cloned().collect();
            names.sort();
            el.diags.error(
                &at,
                format!(
                    "parameter override `{key}={value}`: the netlist has no top-level `.param {key}` \
                     (its top-level parameters: {})",
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(" ")
                    }
                ),
            );
        } else if !value.is_finite() {
            el.diags.error(
                &at,
                format!("parameter override `{key}={value}`: not a finite number"),
            );
        } else {
            top.params.borrow_mut().insert(key, PState::Done(*value));
        }
    }
    // .tran first: SIN and PULSE defaults depend on it
    let mut tran_span: Option<Span> = None;
    for s in &parsed.stmts {
        if let Stmt::Tran(t) = s {
            if let Some(first) = &tran_span {
                el.diags
                    .error(&t.span, format!("second `.tran` (first at {first})"));
                continue;
            }
            tran_span = Some(t.span.clone());
            let v: Vec<Option<f64>> = t.vals.iter().map(|v| el.eval(v, &top)).collect();
            if t.vals.len() < 2 || v.iter().any(Option::is_none) {
                continue;
            }
            let v: Vec<f64> = v.into_iter().map(|x| x.unwrap_or(0.0)).collect();
            let tran = Tran {
                tstep: v[0],
                tstop: v[1],
                tstart: v.get(2).copied().unwrap_or(0.0),
                tmax: v.get(3).copied(),
                uic: t.uic,
            };
            if tran.tstep.is_nan()
                || tran.tstep <= 0.0
                || tran.tstop.is_nan()
                || tran.tstop <= 0.0
                || tran.tstart < 0.0
                || tran.tstart >= tran.tstop
            {
                el.diags.error(
                    &t.span,
                    "`.tran` needs TSTEP > 0, TSTOP > 0 and 0 <= TSTART < TSTOP",
                );
                continue;
            }
            if !tran.uic {
                el.diags.warning(&t.span, "`.tran` without UIC: ngspice starts from a DC operating point, emt from the initial conditions (as ngspice with UIC)");
            }
            el.tstop_hint = Some((tran.tstep, tran.tstop));
            el.out.tran = Some(tran);
        }
    }
    let mut chain = Vec::new();
    el.block(&parsed.stmts, &top, &mut chain);
    // couplings refer to inductors
    let kinds: HashMap<String, bool> = el
        .out
        .elements
        .iter()
        .map(|e| {
            (
                e.name.clone(),
                matches!(e.kind, ElementKind::Inductor { .. }),
            )
        })
        .collect();
    for (idx, s1, s2) in std::mem::take(&mut el.couplings) {
        let Some(e) = el.out.elements.get(idx) else {
            continue;
        };
        if let ElementKind::Coupling { l1, l2, .. } = &e.kind {
            for (l, sp) in [(l1.clone(), s1), (l2.clone(), s2)] {
                match kinds.get(&l) {
                    Some(true) => {}
                    Some(false) => el.diags.error(&sp, format!("`{l}` is not an inductor")),
                    None => el.diags.error(&sp, format!("unknown inductor `{l}`")),
                }
            }
        }
    }
    // probes
    let mut probes = Vec::new();
    let mut all = false;
    for s in &parsed.stmts {
        if let Stmt::Save(list, a) = s {
            all |= a.is_some();
            for p in list {
                match el.out.check_probe(&p.what) {
                    Ok(()) => probes.push(ProbeReq {
                        label: p.label.clone(),
                        what: p.what.clone(),
                    }),
                    Err(m) => el.diags.error(&p.span, m),
                }
            }
        }
    }
    if all {
        for n in el.out.top_nodes.clone() {
            let label = format!("v({n})");
            if !probes.iter().any(|p: &ProbeReq| p.label == label) {
                probes.push(ProbeReq {
                    label,
                    what: ProbeWhat::V(n, None),
                });
            }
        }
    }
    el.out.probes = probes;
    el.out
}
