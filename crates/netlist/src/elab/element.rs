//! SPICE elements (R, L, C, K, V, I, S, D): values evaluated and checked, models resolved, source
//! waveforms with their SPICE defaults. Dispatches `X` to `instance.rs` and `.emt` to `emt.rs`.

use super::scope::Scope;
use super::{Elab, ElementKind};
use crate::diag::Span;
use crate::parse::{CtrlSyn, ElemStmt, ElemSyn, ModelSyn, ModelType, Name, Val, WaveSyn};
use emt_core::Waveform;
use std::collections::HashMap;
use std::rc::Rc;

const SW_PARAMS: &[&str] = &["vt", "vh", "ron", "roff"];
const VSWITCH_PARAMS: &[&str] = &["von", "voff", "ron", "roff"];
pub(super) const D_PARAMS: &[&str] = &[
    "is",
    "js",
    "n",
    "rs",
    "cjo",
    "cj0",
    "cj",
    "vj",
    "pb",
    "m",
    "mj",
    "tt",
    "bv",
    "vb",
    "ibv",
    "ib",
    "eg",
    "xti",
    "kf",
    "af",
    "fc",
    "tnom",
    "tref",
    "area",
    "cjsw",
    "cjp",
    "php",
    "mjsw",
    "ikf",
    "ik",
    "ikr",
    "isr",
    "nr",
    "nbv",
    "ibvl",
    "nbvl",
    "trs",
    "tbv",
    "tcv",
    "level",
    "vf",
    "roff",
    "lm",
    "lp",
    "xm",
    "xp",
    "jsw",
    "ns",
    "rsw",
    "ron",
    "vfwd",
    "vrev",
    "rrev",
    "ilimit",
    "revilimit",
    "epsilon",
    "revepsilon",
    "trs1",
    "trs2",
    "tm1",
    "tm2",
    "ttt1",
    "ttt2",
    "tlev",
    "tlevc",
    "cta",
    "ctc",
    "ctp",
    "tpb",
    "tvj",
    "tphp",
    "fcs",
    "jtun",
    "jtunsw",
    "ntun",
    "xtitun",
    "keg",
    "pj",
];

/// The parameters that select emt's two-state diode: its own `vf` and `roff`, and LTspice's
/// `vfwd` and `ron` of its piecewise-linear ("ideal") diode, which mean the same.
const D_TWO_STATE: &[&str] = &["vf", "vfwd", "roff", "ron"];

/// Diode model parameters with a physical range: (name, must be strictly positive, the range in
/// words). Others are not negative when listed with `false`.
const D_RANGES: &[(&str, bool, &str)] = &[
    (
        "rs",
        false,
        "zero or positive (0 or absent: the default on-resistance 1 mOhm)",
    ),
    ("roff", true, "positive"),
    ("ron", false, "zero or positive"),
    ("vf", false, "zero or positive"),
    ("vfwd", false, "zero or positive"),
    ("is", false, "zero or positive"),
    ("js", false, "zero or positive"),
    ("n", true, "positive"),
    ("cjo", false, "zero or positive"),
    ("cj0", false, "zero or positive"),
    ("cj", false, "zero or positive"),
    ("vj", true, "positive"),
    ("pb", true, "positive"),
    ("tt", false, "zero or positive"),
    ("m", false, "zero or positive"),
    ("mj", false, "zero or positive"),
    ("fc", false, "zero or positive"),
    ("bv", false, "zero or positive"),
    ("vb", false, "zero or positive"),
    ("ibv", false, "zero or positive"),
    ("ib", false, "zero or positive"),
    ("area", true, "positive"),
    ("eg", true, "positive"),
    ("jsw", false, "zero or positive"),
    ("ns", true, "positive"),
    ("cjsw", false, "zero or positive"),
    ("cjp", false, "zero or positive"),
    ("php", true, "positive"),
    ("mjsw", false, "zero or positive"),
    ("fcs", false, "zero or positive"),
    ("pj", false, "zero or positive"),
    ("ikf", false, "zero or positive"),
    ("ik", false, "zero or positive"),
    ("ikr", false, "zero or positive"),
    ("isr", false, "zero or positive"),
    ("nr", true, "positive"),
];

impl Elab<'_> {
    /// A SPICE `W` switch of a CSW model (`IT`, `IH`, `RON`, `ROFF`; ngspice's defaults 0, 0, 1 ohm,
    /// 1e12 ohm); its controlling source resolved when lowering.
    fn current_switch(&mut self, syn: &ElemSyn, scope: &Rc<Scope>) -> Option<ElementKind> {
        let ElemSyn::W {
            nodes: n,
            vsrc,
            model: m,
            on,
        } = syn
        else {
            return None;
        };
        let (a, b) = (self.node(scope, &n[0]), self.node(scope, &n[1]));
        let (model, mscope) = self.model(scope, m, ModelType::Csw)?;
        let p = self.model_params(&model, &mscope, &["it", "ih", "ron", "roff"]);
        let g = |k: &str, d: f64| p.get(k).copied().unwrap_or(d);
        let (ron, roff, ih) = (g("ron", 1.0), g("roff", 1e12), g("ih", 0.0));
        if !(ron > 0.0 && roff > 0.0 && ih >= 0.0) {
            self.diags.error(
                &model.name.span,
                format!(
                    "model `{}`: Ron and Roff must be positive and Ih not negative",
                    model.name.name
                ),
            );
            return None;
        }
        Some(ElementKind::CSwitch {
            a,
            b,
            vsrc: format!("{}{}", scope.prefix, vsrc.name),
            it: g("it", 0.0),
            ih,
            ron,
            roff,
            on: *on,
        })
    }

    /// A SPICE `S` switch of an SW (or PSpice VSWITCH) model.
    fn switch_element(&mut self, syn: &ElemSyn, scope: &Rc<Scope>) -> Option<ElementKind> {
        let ElemSyn::S {
            nodes: n,
            model: m,
            on,
        } = syn
        else {
            return None;
        };

        let nodes: Vec<String> = n.iter().map(|x| self.node(scope, x)).collect();
        let (model, mscope) = self.model(scope, m, ModelType::Sw)?;
        let vswitch = model.mtype == ModelType::Vswitch;
        let known = if vswitch { VSWITCH_PARAMS } else { SW_PARAMS };
        let mut p = self.model_params(&model, &mscope, known);
        if vswitch {
            // PSpice: the resistance moves smoothly from ROFF at VOFF to RON at VON
            // (defaults 1 V, 0 V, 1 ohm, 1 Mohm); emt switches ideally half way
            let (von, voff) = (
                p.get("von").copied().unwrap_or(1.0),
                p.get("voff").copied().unwrap_or(0.0),
            );
            if von.is_nan() || voff.is_nan() || von <= voff {
                self.diags.error(
                    &model.name.span,
                    format!(
                        "VSWITCH `{}`: VON = {von} not above VOFF = {voff} (a switch on \
                         at low voltage) is not supported",
                        model.name.name
                    ),
                );
                return None;
            }
            self.diags.warning(
                &model.name.span,
                format!(
                    "VSWITCH `{}`: its smooth transition from VOFF = {voff} to VON = {von} \
                     is an ideal switch at {} V",
                    model.name.name,
                    0.5 * (von + voff)
                ),
            );
            p.insert("vt".into(), 0.5 * (von + voff));
            p.entry("roff".into()).or_insert(1e6);
        }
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
            return None;
        }
        Some(ElementKind::VSwitch {
            a: nodes[0].clone(),
            b: nodes[1].clone(),
            cp: nodes[2].clone(),
            cn: nodes[3].clone(),
            vt: g("vt", 0.0),
            vh: g("vh", 0.0),
            ron,
            roff,
            on: *on,
        })
    }

    /// A linear controlled source (`E`, `F`, `G`, `H`): nodes, gain, the control (nodes, or the
    /// full name of the controlling voltage source, resolved when lowering).
    fn controlled(&mut self, syn: &ElemSyn, scope: &Rc<Scope>) -> Option<ElementKind> {
        let ElemSyn::Ctrl {
            letter,
            nodes: n,
            ctrl,
            gain,
        } = syn
        else {
            return None;
        };

        let (pos, neg) = (self.node(scope, &n[0]), self.node(scope, &n[1]));
        let g = self.eval(gain, scope)?;
        let (ctrl_nodes, ctrl_source) = match ctrl {
            CtrlSyn::Nodes(c) => (
                Some((self.node(scope, &c[0]), self.node(scope, &c[1]))),
                None,
            ),
            CtrlSyn::Source(v) => (None, Some(format!("{}{}", scope.prefix, v.name))),
        };
        Some(ElementKind::Controlled {
            kind: *letter,
            pos,
            neg,
            ctrl_nodes,
            ctrl_source,
            gain: g,
        })
    }

    pub(super) fn model(
        &mut self,
        scope: &Rc<Scope>,
        name: &Name,
        want: ModelType,
    ) -> Option<(Rc<ModelSyn>, Rc<Scope>)> {
        let mut s = Some(scope.clone());
        while let Some(sc) = s {
            if let Some(m) = sc.models.get(&name.name) {
                let sw = |t: ModelType| matches!(t, ModelType::Sw | ModelType::Vswitch);
                if m.mtype != want && !(sw(m.mtype) && sw(want)) {
                    let w = match want {
                        ModelType::Sw => "SW",
                        ModelType::D => "D",
                        ModelType::Ltra => "LTRA",
                        ModelType::Vswitch => "VSWITCH",
                        ModelType::Csw => "CSW",
                        ModelType::R => "R",
                        ModelType::C => "C",
                        ModelType::L => "L",
                    };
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

    pub(super) fn model_params(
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

    /// A `D` element: SPICE's law (`spice_diode`) for a model without emt's `vf=`/`roff=`, else
    /// the two-state diode.
    fn diode(&mut self, syn: &ElemSyn, scope: &Rc<Scope>) -> Option<ElementKind> {
        let ElemSyn::D {
            nodes: n,
            model: m,
            inst,
        } = syn
        else {
            return None;
        };
        let (anode, cathode) = (self.node(scope, &n[0]), self.node(scope, &n[1]));
        let (model, mscope) = self.model(scope, m, ModelType::D)?;
        let p = self.model_params(&model, &mscope, D_PARAMS);
        if !self.d_ranges_ok(&model, &p) {
            return None;
        }
        if !D_TWO_STATE.iter().any(|n| p.contains_key(*n)) {
            // no EMT parameter: SPICE's exponential law, through the Newton iteration
            self.spice_diode(&model, &p, (inst, scope), (anode, cathode))
        } else {
            let given = [&inst.area, &inst.pj, &inst.mult, &inst.temp, &inst.dtemp];
            if let Some(v) = given.into_iter().flatten().next() {
                self.diags.warning(
                    &v.span,
                    "the two-state diode (vf=, vfwd=, roff=, ron=) has no area, multiplier or \
                     temperature: its instance parameters are ignored",
                );
            }
            self.two_state_diode(&model, &p, (anode, cathode))
        }
    }

    /// emt's two-state diode of `model` (values `p`, at least one of [`D_TWO_STATE`] given):
    /// on-resistance `ron` or `Rs` (1 mOhm when neither is given or 0), forward voltage `vf` or
    /// `vfwd`, off-resistance `roff`; a warning for every other given parameter, which it has no
    /// counterpart for.
    fn two_state_diode(
        &mut self,
        model: &ModelSyn,
        p: &HashMap<String, f64>,
        (anode, cathode): (String, String),
    ) -> Option<ElementKind> {
        let mname = &model.name.name;
        for (n, _) in &model.params {
            let name = n.name.as_str();
            let used = match name {
                "vf" | "roff" | "ron" => true,
                "vfwd" => !p.contains_key("vf"),
                "rs" => !p.contains_key("ron"),
                "area" | "level" => p.get(name) == Some(&1.0),
                _ => false,
            };
            if !used && p.contains_key(name) {
                self.diags.warning(
                    &n.span,
                    format!(
                        "model `{mname}`: `{name}` ignored: emt's two-state diode (chosen by \
                         `vf`, `vfwd`, `roff` or `ron`) has an on-resistance (`ron`, else `Rs`), \
                         a forward voltage (`vf`, else `vfwd`) and an off-resistance (`roff`) only"
                    ),
                );
            }
        }
        let ron = (p.get("ron").or_else(|| p.get("rs")).copied())
            .filter(|r| *r > 0.0)
            .unwrap_or(1e-3);
        let roff = p.get("roff").copied().unwrap_or(1e6);
        let vf = p
            .get("vf")
            .or_else(|| p.get("vfwd"))
            .copied()
            .unwrap_or(0.0);
        if roff.is_nan() || roff <= ron || vf.is_nan() || vf < 0.0 {
            self.diags.error(
                &model.name.span,
                format!("model `{mname}`: roff must exceed the on-resistance and vf must not be negative"),
            );
            return None;
        }
        Some(ElementKind::Diode {
            anode,
            cathode,
            ron,
            roff,
            vf,
        })
    }

    /// An `R`/`L`/`C`'s `m=` and `scale=` (1 when absent), each positive, else an error at it.
    pub(super) fn multiplier(
        &mut self,
        mult: &Option<Box<[Option<Val>; 2]>>,
        scope: &Rc<Scope>,
    ) -> Option<(f64, f64)> {
        let Some(ms) = mult else {
            return Some((1.0, 1.0));
        };
        let mut out = [1.0, 1.0];
        for (k, what) in ["m", "scale"].iter().enumerate() {
            if let Some(v) = &ms[k] {
                let x = self.eval(v, scope);
                out[k] = self.positive(x, &v.span, &format!("`{what}=`"))?;
            }
        }
        Some((out[0], out[1]))
    }

    /// Physical ranges of the diode model parameters (used and ignored alike): a value outside is
    /// an error, not a silent substitute (`Rs=-1` was the default 1 mOhm). `false` when reported.
    fn d_ranges_ok(&mut self, model: &ModelSyn, p: &HashMap<String, f64>) -> bool {
        let mut ok = true;
        for (n, v) in &model.params {
            let Some(x) = p.get(&n.name).copied() else {
                continue;
            };
            let Some((_, strict, what)) = D_RANGES.iter().find(|r| r.0 == n.name) else {
                continue;
            };
            let bad = if *strict { x <= 0.0 } else { x < 0.0 };
            if bad {
                self.diags.error(
                    &v.span,
                    format!(
                        "model `{}`: `{}` must be {what}, got {x}",
                        model.name.name, n.name
                    ),
                );
                ok = false;
            }
        }
        ok
    }

    pub(super) fn positive(&mut self, v: Option<f64>, span: &Span, what: &str) -> Option<f64> {
        let v = v?;
        if v > 0.0 {
            Some(v)
        } else {
            self.diags
                .error(span, format!("{what} must be positive, got {v}"));
            None
        }
    }

    pub(super) fn wave(&mut self, w: &WaveSyn, scope: &Rc<Scope>, span: &Span) -> Option<Waveform> {
        let vals = |list: &[Val], this: &mut Self| -> Option<Vec<f64>> {
            let v: Vec<Option<f64>> = list.iter().map(|v| this.eval(v, scope)).collect();
            v.into_iter().collect()
        };
        let (tstep, tstop) = self.tstop_hint.unwrap_or((0.0, 0.0));
        Some(match w {
            WaveSyn::Dc(v) => Waveform::Dc(self.eval(v, scope)?),
            WaveSyn::Am(_) | WaveSyn::Sffm(_) | WaveSyn::Exp(_) => {
                self.diags.error(
                    span,
                    "`AM`, `SFFM` and `EXP` are waveforms of V and I elements only",
                );
                return None;
            }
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
                Waveform::Sin {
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
                // as in SPICE (ngspice's `vsrcload.c`), a rise, fall, width or period written as
                // 0 takes its default too: TSTEP, TSTEP, TSTOP, TSTOP (said, as it replaces a value)
                let mut spice_default = |i: usize, d: f64, what: &str| match v.get(i) {
                    Some(&x) if x == 0.0 && d > 0.0 => {
                        self.diags.warning(
                            span,
                            format!("`PULSE` {what} 0 is {d:e} s, as in SPICE (the .tran default)"),
                        );
                        d
                    }
                    _ => g(i, d),
                };
                Waveform::Pulse {
                    v1: v[0],
                    v2: v[1],
                    td: g(2, 0.0),
                    tr: spice_default(3, tstep, "rise time"),
                    tf: spice_default(4, tstep, "fall time"),
                    pw: spice_default(5, tstop, "width"),
                    per: spice_default(6, tstop, "period"),
                }
            }
            WaveSyn::Pwl(a, r, td) => {
                let v = vals(a, self)?;
                // `td=` delays the whole waveform (its repetition too), as in ngspice
                let delay = match td {
                    Some(d) => self.eval(d, scope)?,
                    None => 0.0,
                };
                let points: Vec<(f64, f64)> = v
                    .chunks(2)
                    .map(|c| (if td.is_some() { c[0] + delay } else { c[0] }, c[1]))
                    .collect();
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
                    Some(r) if td.is_some() => Some(self.eval(r, scope)? + delay),
                    Some(r) => Some(self.eval(r, scope)?),
                    None => None,
                };
                Waveform::Pwl {
                    points,
                    repeat_from,
                }
            }
        })
    }

    /// An independent `V` (`is_v`) or `I` source `name` between `n` with waveform `w`; an `AM` or
    /// `SFFM` waveform makes it a behavioural source of `time` (`modulated.rs`).
    fn independent(
        &mut self,
        name: &str,
        (n, w, is_v): (&[Name; 2], &WaveSyn, bool),
        (scope, sp): (&Rc<Scope>, &Span),
    ) -> Option<ElementKind> {
        let (pos, neg) = (self.node(scope, &n[0]), self.node(scope, &n[1]));
        if let Some(k) = self.modulated((name, is_v), (&pos, &neg), w, (scope, sp))? {
            return Some(k);
        }
        let wave = match w {
            WaveSyn::Exp(a) => self.exp_wave(name, a, scope)?,
            _ => self.wave(w, scope, sp)?,
        };
        Some(if is_v {
            ElementKind::Vsource {
                pos,
                neg,
                wave,
                init: None,
            }
        } else {
            ElementKind::Isource {
                pos,
                neg,
                wave,
                init: None,
            }
        })
    }

    pub(super) fn element(&mut self, e: &ElemStmt, scope: &Rc<Scope>, chain: &mut Vec<String>) {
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
        if e.name.name.contains('.') {
            self.dotted.push(super::Dotted {
                full: name.clone(),
                prefix_len: scope.prefix.len(),
                span: sp.clone(),
                node: false,
            });
        }
        // the hidden elements of a B source's `i(...)` (after the source)
        let mut extra = Vec::new();
        let kind = match &e.syn {
            ElemSyn::R { .. } => match self.resistor(&name, &e.syn, scope) {
                Some(k) => k,
                None => return,
            },
            ElemSyn::L { .. } | ElemSyn::C { .. } => match self.reactor(&name, &e.syn, scope) {
                Some((k, sensors)) => {
                    extra = sensors;
                    k
                }
                None => return,
            },
            ElemSyn::K { l1, l2, k } => {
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
            ElemSyn::V { nodes: n, wave: w } | ElemSyn::I { nodes: n, wave: w } => {
                let is_v = matches!(e.syn, ElemSyn::V { .. });
                let Some(k) = self.independent(&name, (n, w, is_v), (scope, sp)) else {
                    return;
                };
                k
            }
            ElemSyn::W { .. } => {
                let Some(k) = self.current_switch(&e.syn, scope) else {
                    return;
                };
                k
            }
            ElemSyn::S { .. } => {
                let Some(k) = self.switch_element(&e.syn, scope) else {
                    return;
                };
                k
            }
            ElemSyn::B {
                nodes: n,
                value,
                voltage,
            } => {
                let Some((k, sensors)) = self.behavioural(&name, (n, value, *voltage), scope)
                else {
                    return;
                };
                extra = sensors;
                k
            }
            ElemSyn::D { .. } => {
                let Some(k) = self.diode(&e.syn, scope) else {
                    return;
                };
                k
            }
            ElemSyn::Ctrl { .. } => {
                let Some(k) = self.controlled(&e.syn, scope) else {
                    return;
                };
                k
            }
            ElemSyn::T { .. } | ElemSyn::O { .. } => {
                let Some((k, hidden)) = self.spice_line(&name, sp, &e.syn, scope) else {
                    return;
                };
                extra = hidden;
                k
            }
            ElemSyn::X {
                nodes,
                subckt: sub,
                params,
            } => {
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
        let parts = element_parts(&kind);
        self.add(name, sp, kind, &parts);
        for (hidden, k) in extra {
            self.add(hidden, sp, k, &[]);
        }
    }
}

/// The current names of a line's terminals: `1` and `2` (the ends) for one conductor; the
/// conductor letter and the end (`a1 b1 c1 a2 b2 c2`) for three; `<k>.<end>` otherwise.
pub(crate) fn line_parts(n: usize) -> Vec<String> {
    match n {
        1 => vec!["1".into(), "2".into()],
        3 => ["a1", "b1", "c1", "a2", "b2", "c2"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        _ => (1..=2)
            .flat_map(|e| (1..=n).map(move |k| format!("{k}.{e}")))
            .collect(),
    }
}

/// The current names of an element's parts (`i(vs.a)`, `i(t1.2)`, `i(tl.a1)`, `i(tl.z3)`).
fn element_parts(kind: &ElementKind) -> Vec<String> {
    match kind {
        ElementKind::Vsrc3 { .. } => vec!["a".into(), "b".into(), "c".into()],
        ElementKind::Xfmr { windings, sat, .. } => (1..=windings.len())
            .map(|k| k.to_string())
            .chain(sat.as_ref().map(|_| "sat".to_string()))
            .collect(),
        ElementKind::Xfmr3 { sat, .. } => {
            let sats: &[&str] = if sat.is_some() {
                &["a.sat", "b.sat", "c.sat"]
            } else {
                &[]
            };
            ["a", "b", "c", "a.1", "a.2", "b.1", "b.2", "c.1", "c.2"]
                .iter()
                .chain(sats)
                .map(|s| s.to_string())
                .collect()
        }
        ElementKind::Line { ends, pi: None, .. } => line_parts(ends[0].len()),
        ElementKind::Line { pi: Some(p), .. } => {
            (1..=p.sections).map(|k| format!("z{k}")).collect()
        }
        _ => vec![],
    }
}
