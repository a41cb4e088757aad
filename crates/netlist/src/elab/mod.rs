//! The elaborator: the syntax tree to a validated, flat circuit description. Evaluates parameters in
//! their scopes, expands subcircuit instances (hierarchical names `x1.r3`), resolves models, checks names
//! and probes. Every error is collected. This module holds the pass's state and its top-level order.

mod behav;
mod diode_temp;
mod element;
mod emt;
mod ic;
mod instance;
mod line;
mod meas;
mod modulated;
mod nonlinear;
mod probe;
mod reactive;
mod resistor;
pub(crate) use probe::xyce_hierarchy;
mod saturable;
mod scope;
mod size;
mod temperature;
mod types;

pub(crate) use element::line_parts;
pub use meas::{Meas, MeasExpr, MeasKind};
pub use types::*;

use crate::diag::{Diagnostics, Span};
use crate::parse::{Name, Stmt};
use scope::{PState, Scope};
use std::collections::HashMap;
use std::rc::Rc;

/// The elaboration state: the netlist being built and what the later checks need.
struct Elab<'d> {
    /// Where errors and warnings go.
    diags: &'d mut Diagnostics,
    /// The netlist being built.
    out: Netlist,
    /// Element full names already defined, with where.
    names: HashMap<String, Span>,
    /// Couplings to check once all inductors exist: (element index, span of L1, span of L2).
    couplings: Vec<(usize, Span, Span)>,
    /// `.tran` TSTEP and TSTOP, s, for the SIN and PULSE defaults.
    tstop_hint: Option<(f64, f64)>,
    /// Parameters being evaluated now, nested (bounded by `MAX_PARAM_DEPTH`).
    param_depth: usize,
    /// Full names of the instances expanded (`x1`, `x1.x2`), with where.
    instances: HashMap<String, Span>,
    /// Names written with a `.` (elements and nodes), checked against instance paths at the end.
    dotted: Vec<Dotted>,
    /// Core elements that the pi-section lines add beyond their one netlist element each.
    pi_elements: u64,
    /// Nodes read by B sources' `v(...)`, checked once all elements exist: (full name, where).
    sensed: Vec<(String, Span)>,
    /// The voltage sources an `i(...)` of a B source reads (full names), with its position.
    sensed_src: Vec<(String, Span)>,
    /// The circuit temperature TEMP and TNOM, degrees C (`.temp`, `.options temp= tnom=`;
    /// SPICE's 27 and 27 by default).
    temp: (f64, f64),
}

/// A name written with a `.` inside: it may collide with an instance's path.
struct Dotted {
    /// The full name (scope prefix included).
    full: String,
    /// Length of the scope prefix in `full`, bytes.
    prefix_len: usize,
    /// Where it is written.
    span: Span,
    /// A node (else an element, whose first letter is its type).
    node: bool,
}

impl Elab<'_> {
    fn node(&mut self, scope: &Rc<Scope>, n: &Name) -> String {
        if n.name == "0" || n.name == "gnd" {
            return "0".into();
        }
        if let Some(outer) = scope.ports.get(&n.name) {
            return outer.clone();
        }
        let full = format!("{}{}", scope.prefix, n.name);
        let new = self.out.nodes.insert(full.clone());
        if new && scope.prefix.is_empty() {
            self.out.top_nodes.push(full.clone());
        }
        if n.name.contains('.') {
            self.dotted.push(Dotted {
                full: full.clone(),
                prefix_len: scope.prefix.len(),
                span: n.span.clone(),
                node: true,
            });
        }
        full
    }

    fn add(&mut self, name: String, span: &Span, kind: ElementKind, parts: &[String]) {
        self.out.current_names.insert(name.clone());
        if matches!(kind, ElementKind::Mov { .. }) {
            self.out.movs.insert(name.clone());
        }
        for p in parts {
            self.out.current_names.insert(format!("{name}.{p}"));
        }
        self.out.elements.push(Element {
            name,
            span: span.clone(),
            kind,
        });
    }
}

/// Elaborate a parsed netlist (its own `.save`/`.probe`/`.print` selection only with
/// `own_probes`: a caller that gives its probes skips it, and the names it would refuse). Errors and warnings go to `diags`; the result is meaningful only when
/// `diags` has no errors. Top-level parameter overrides: each `(name, value)` replaces the value of the
/// top-level `.param name` (as if the line said `.param name=value`; parameters defined from it follow).
/// A name that is not a top-level parameter is an error at `origin` (the top file's first line when
/// `None` is given by a caller without a file).
pub(crate) fn elaborate(
    parsed: &crate::parse::Parsed,
    overrides: &[(&str, f64)],
    origin: Option<&Span>,
    diags: &mut Diagnostics,
    own_probes: bool,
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
        param_depth: 0,
        instances: HashMap::new(),
        dotted: Vec::new(),
        pi_elements: 0,
        sensed: Vec::new(),
        sensed_src: Vec::new(),
        temp: (temperature::TNOM_DEFAULT, temperature::TNOM_DEFAULT),
    };
    let top = el.new_scope(
        &parsed.stmts,
        None,
        String::new(),
        HashMap::new(),
        HashMap::new(),
    );
    el.overrides(&top, overrides, origin);
    // .tran first: SIN and PULSE defaults depend on it
    el.tran(&parsed.stmts, &top);
    el.temperature(&parsed.stmts, &top);
    if !el.size_ok(&parsed.stmts) {
        return el.out;
    }
    let mut chain = Vec::new();
    el.block(&parsed.stmts, &top, &mut chain);
    el.check_couplings();
    el.check_paths();
    el.check_sensed();
    el.initial_voltages(&parsed.stmts, &top);
    if own_probes {
        el.select_probes(&parsed.stmts);
    }
    el.measurements(&parsed.stmts, &top);
    el.out
}

impl Elab<'_> {
    /// Apply the top-level parameter overrides to the top scope; an unknown name or a value that is
    /// not finite is an error at `origin`.
    fn overrides(&mut self, top: &Rc<Scope>, overrides: &[(&str, f64)], origin: Option<&Span>) {
        for (name, value) in overrides {
            let key = name.to_ascii_lowercase();
            let known = top.params.borrow().contains_key(&key);
            let at = origin
                .cloned()
                .unwrap_or_else(|| Span::new(&std::sync::Arc::from("<netlist>"), 1, 1));
            if !known {
                let mut names: Vec<String> = top.params.borrow().keys().cloned().collect();
                names.sort();
                let list = if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(" ")
                };
                self.diags.error(
                    &at,
                    format!(
                        "parameter override `{key}={value}`: the netlist has no top-level \
                         `.param {key}` (its top-level parameters: {list})"
                    ),
                );
            } else if !value.is_finite() {
                self.diags.error(
                    &at,
                    format!("parameter override `{key}={value}`: not a finite number"),
                );
            } else {
                top.params.borrow_mut().insert(key, PState::Done(*value));
            }
        }
    }

    /// Evaluate `.tran` (the first one; a second is an error) into `out.tran` and the SIN/PULSE
    /// default hint.
    fn tran(&mut self, stmts: &[Stmt], top: &Rc<Scope>) {
        let mut tran_span: Option<Span> = None;
        for s in stmts {
            if let Stmt::Tran(t) = s {
                if let Some(first) = &tran_span {
                    // ngspice runs each `.tran`, the last written first (a deck that includes a
                    // netlist with a `.tran` of its own); emt runs one
                    self.diags.warning(
                        &t.span,
                        format!(
                            "second `.tran` ignored: emt runs one transient analysis, the first \
                             (at {first}), where ngspice 39 runs each, the last written first"
                        ),
                    );
                    continue;
                }
                tran_span = Some(t.span.clone());
                let v: Vec<Option<f64>> = t.vals.iter().map(|v| self.eval(v, top)).collect();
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
                    self.diags.error(
                        &t.span,
                        "`.tran` needs TSTEP > 0, TSTOP > 0 and 0 <= TSTART < TSTOP",
                    );
                    continue;
                }
                self.tstop_hint = Some((tran.tstep, tran.tstop));
                self.out.tran = Some(tran);
            }
        }
    }

    /// Warn about a name written with a `.` that is, or starts with, the path of an instance
    /// (`x1.mid` at the top level is silently the node `mid` of instance `x1`; `Rx1.r1` beside
    /// `x1.r1` reads as one of its elements). Warnings: ngspice reads both the same way.
    fn check_paths(&mut self) {
        for d in std::mem::take(&mut self.dotted) {
            let written = &d.full[d.prefix_len..];
            let prefix = &d.full[..d.prefix_len];
            let letter = if d.node { 0 } else { 1 };
            for (k, _) in written.match_indices('.') {
                let mut cands = vec![format!("{prefix}{}", &written[..k])];
                if letter == 1 && k > 1 {
                    cands.push(format!("{prefix}{}", &written[1..k]));
                }
                if let Some((inst, at)) = cands
                    .iter()
                    .find_map(|c| self.instances.get(c).map(|at| (c.clone(), at.clone())))
                {
                    let (what, means) = if d.node {
                        (
                            "node",
                            "it is that instance's internal node, one node with it",
                        )
                    } else {
                        (
                            "element",
                            "it is a separate element that reads like one of that instance's",
                        )
                    };
                    self.diags.warning(
                        &d.span,
                        format!(
                            "{what} `{}` collides with the path of instance `{inst}` (at {at}): \
                             {means} (as in ngspice); rename it if that is not meant",
                            d.full
                        ),
                    );
                    break;
                }
            }
        }
    }

    /// Couplings refer to inductors: report the ones that name something else or nothing.
    fn check_couplings(&mut self) {
        let kinds: HashMap<String, bool> = self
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
        // a second coupling of the same pair would silently replace the first one
        let mut pairs: HashMap<(String, String), (String, Span)> = HashMap::new();
        for (idx, s1, s2) in std::mem::take(&mut self.couplings) {
            let Some(e) = self.out.elements.get(idx) else {
                continue;
            };
            if let ElementKind::Coupling { l1, l2, .. } = &e.kind {
                let key = if l1 <= l2 {
                    (l1.clone(), l2.clone())
                } else {
                    (l2.clone(), l1.clone())
                };
                if let Some((first, at)) = pairs.get(&key) {
                    self.diags.error(
                        &e.span,
                        format!(
                            "`{}` couples `{}` and `{}` again (`{first}` at {at} already does)",
                            e.name, key.0, key.1
                        ),
                    );
                } else {
                    pairs.insert(key, (e.name.clone(), e.span.clone()));
                }
                for (l, sp) in [(l1.clone(), s1), (l2.clone(), s2)] {
                    match kinds.get(&l) {
                        Some(true) => {}
                        Some(false) => self.diags.error(&sp, format!("`{l}` is not an inductor")),
                        None => self.diags.error(&sp, format!("unknown inductor `{l}`")),
                    }
                }
            }
        }
    }
}
