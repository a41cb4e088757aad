//! Transmission lines: SPICE `T` (lossless, `Z0=`/`TD=` or `F=`/`NL=`), `O` with an LTRA model
//! (`R= L= G=0 C= LEN=`) and `.emt line` (one conductor from per-metre data, or a transposed
//! three-phase line from its sequence data; `model=pi sections=N` for the nominal pi-section
//! cascade). Values evaluated and validated here; the modal data and phase matrices computed.

use super::emt::EmtLine;
use super::scope::Scope;
use super::{Elab, ElementKind, PiSections};
use crate::diag::Span;
use crate::limits::MAX_ELEMENTS;
use crate::parse::{ElemSyn, ModelType, Name, Val};
use emt_core::{LineMode, LineModel};
use std::rc::Rc;

/// The most pi sections of one line (each is a few elements; the netlist's element limit
/// applies to the total as well).
pub(crate) const MAX_PI_SECTIONS: u32 = 10_000;

/// The parameters of `.emt line`: one conductor's, the sequence data, the phase matrices (the
/// first 12: the data forms), then length and model.
pub(super) const LINE_KEYS: &[&str] = &[
    "r", "l", "c", "r1", "l1", "c1", "r0", "l0", "c0", "rmat", "lmat", "cmat", "length", "model",
    "sections",
];

/// The known numeric parameters of an LTRA model: the line's own, then ngspice's controls of its
/// convolution (warned about and ignored).
const LTRA_PARAMS: &[&str] = &[
    "r",
    "l",
    "g",
    "c",
    "len",
    "rel",
    "abs",
    "compactrel",
    "compactabs",
];

impl Elab<'_> {
    /// A SPICE `T` or `O` element (`syn`), its nodes in `scope`, and the hidden elements it
    /// adds (a zero-length line's second conductor).
    pub(super) fn spice_line(
        &mut self,
        name: &str,
        sp: &Span,
        syn: &ElemSyn,
        scope: &Rc<Scope>,
    ) -> Option<(ElementKind, Vec<(String, ElementKind)>)> {
        match syn {
            ElemSyn::T { nodes, params } => {
                let nodes = nodes.clone().map(|x| self.node(scope, &x));
                let k = self.spice_t(name, sp, nodes, params, scope)?;
                Some((k, Vec::new()))
            }
            ElemSyn::O { nodes, model } => {
                let nodes = nodes.clone().map(|x| self.node(scope, &x));
                self.spice_o(name, sp, nodes, model, scope)
            }
            _ => None,
        }
    }

    /// SPICE `T n1 n2 n3 n4 Z0=z TD=t` (or `F=f [NL=nl]`, NL 0.25 by default, TD = NL/F).
    fn spice_t(
        &mut self,
        name: &str,
        sp: &Span,
        nodes: [String; 4],
        params: &[(Name, Val)],
        scope: &Rc<Scope>,
    ) -> Option<ElementKind> {
        let get = |this: &mut Self, keys: &[&str]| -> Option<Option<f64>> {
            match params.iter().find(|(n, _)| keys.contains(&n.name.as_str())) {
                Some((_, v)) => this.eval(v, scope).map(Some),
                None => Some(None),
            }
        };
        let mut ok = true;
        for (n, _) in params {
            match n.name.as_str() {
                "z0" | "zo" | "td" | "f" | "nl" => {}
                "ic" => self.diags.warning(
                    &n.span,
                    format!("`IC=` of `{name}` ignored: emt starts every line at rest"),
                ),
                _ => {
                    self.diags.error(
                        &n.span,
                        format!(
                            "unknown parameter `{}` of line `{name}` (Z0, TD, F, NL, IC)",
                            n.name
                        ),
                    );
                    ok = false;
                }
            }
        }
        let z0 = get(self, &["z0", "zo"])?;
        let td = get(self, &["td"])?;
        let f = get(self, &["f"])?;
        let nl = get(self, &["nl"])?;
        let Some(z0) = z0 else {
            self.diags.error(
                sp,
                format!("line `{name}` needs `Z0=` (its surge impedance)"),
            );
            return None;
        };
        let z0 = self.positive(Some(z0), sp, &format!("Z0 of `{name}`"))?;
        let tau = match (td, f) {
            (Some(td), _) => self.positive(Some(td), sp, &format!("TD of `{name}`"))?,
            (None, Some(f)) => {
                let f = self.positive(Some(f), sp, &format!("F of `{name}`"))?;
                let nl = self.positive(Some(nl.unwrap_or(0.25)), sp, &format!("NL of `{name}`"))?;
                nl / f
            }
            (None, None) => {
                self.diags.error(
                    sp,
                    format!("line `{name}` needs `TD=` (its delay) or `F=` with `NL=`"),
                );
                return None;
            }
        };
        let mode = LineMode {
            zc: z0,
            tau,
            r: 0.0,
        };
        self.two_port(name, sp, nodes, LineModel::single(mode), ok)
    }

    /// SPICE `O n1 n2 n3 n4 model` with `.model NAME LTRA R= L= G= C= LEN=`: the Bergeron line
    /// of the same data with its resistance lumped (G must be 0); with `LEN=0`, whatever the
    /// per-metre data, its two conductors as direct connections (`zero_length`).
    fn spice_o(
        &mut self,
        name: &str,
        sp: &Span,
        nodes: [String; 4],
        m: &Name,
        scope: &Rc<Scope>,
    ) -> Option<(ElementKind, Vec<(String, ElementKind)>)> {
        let (model, mscope) = self.model(scope, m, ModelType::Ltra)?;
        for (n, _) in &model.params {
            if LTRA_PARAMS[5..].contains(&n.name.as_str()) {
                self.diags.warning(
                    &n.span,
                    format!(
                        "LTRA parameter `{}` ignored (a control of ngspice's convolution)",
                        n.name
                    ),
                );
            }
        }
        let p = self.model_params(&model, &mscope, &LTRA_PARAMS[..5]);
        let msp = &model.name.span;
        let mname = &model.name.name;
        if p.get("len") == Some(&0.0) {
            return self.zero_length(name, sp, nodes, mname);
        }
        let g = p.get("g").copied().unwrap_or(0.0);
        if g != 0.0 {
            self.diags.error(
                msp,
                format!(
                    "model `{mname}`: G = {g} is not supported (emt's lossy line, a Bergeron line \
                     with lumped resistance, has no shunt conductance: G must be 0)"
                ),
            );
            return None;
        }
        let need = |this: &mut Self, k: &str, zero_ok: bool| -> Option<f64> {
            let Some(&v) = p.get(k) else {
                if zero_ok {
                    return Some(0.0);
                }
                this.diags.error(
                    msp,
                    format!("model `{mname}` needs `{}=`", k.to_ascii_uppercase()),
                );
                return None;
            };
            let what = format!("model `{mname}`: `{}`", k.to_ascii_uppercase());
            this.in_range(msp, &what, v, zero_ok)
        };
        let r = need(self, "r", true);
        let l = need(self, "l", false);
        let c = need(self, "c", false);
        let len = need(self, "len", false);
        let (r, l, c, len) = (r?, l?, c?, len?);
        let mode = LineMode::from_per_metre(r, l, c, len);
        let k = self.two_port(name, sp, nodes, LineModel::single(mode), true)?;
        Some((k, Vec::new()))
    }

    /// An LTRA line of zero length (ngspice gives each end the other's voltage and current,
    /// whatever R, L, G and C): its conductor `n1`-`n3` as a 0 V source named as the line (so that
    /// `i(NAME)` is the current into port 1), and its reference conductor `n2`-`n4`, when those are
    /// different nodes, as a hidden second one; said with a warning.
    fn zero_length(
        &mut self,
        name: &str,
        sp: &Span,
        nodes: [String; 4],
        mname: &str,
    ) -> Option<(ElementKind, Vec<(String, ElementKind)>)> {
        let [a1, r1, a2, r2] = nodes;
        if a1 == a2 {
            self.diags.error(
                sp,
                format!(
                    "line `{name}` has LEN = 0 and both ends at node `{a1}`: it connects nothing"
                ),
            );
            return None;
        }
        self.diags.warning(
            sp,
            format!(
                "line `{name}` (model `{mname}`) has LEN = 0: its ends are connected directly \
                 ({a1} to {a2}, {r1} to {r2}), as ngspice's zero-length line"
            ),
        );
        let short = |pos: String, neg: String| ElementKind::Vsource {
            pos,
            neg,
            wave: emt_core::Waveform::Dc(0.0),
            init: None,
        };
        let extra = if r1 == r2 {
            Vec::new()
        } else {
            vec![(format!("{name}#ref"), short(r1, r2))]
        };
        Some((short(a1, a2), extra))
    }

    /// A single-conductor line between ports n1-n2 and n3-n4 (a shorted port is an error).
    fn two_port(
        &mut self,
        name: &str,
        sp: &Span,
        nodes: [String; 4],
        model: LineModel,
        ok: bool,
    ) -> Option<ElementKind> {
        for (k, (a, b)) in [(&nodes[0], &nodes[1]), (&nodes[2], &nodes[3])]
            .into_iter()
            .enumerate()
        {
            if a == b {
                self.diags.error(
                    sp,
                    format!(
                        "port {} of line `{name}` is shorted (both its nodes are `{a}`)",
                        k + 1
                    ),
                );
                return None;
            }
        }
        let [a1, r1, a2, r2] = nodes;
        ok.then_some(ElementKind::Line {
            ends: [vec![a1], vec![a2]],
            refs: [r1, r2],
            model,
            pi: None,
        })
    }

    /// `.emt line NAME n1 n2 r= l= c= length=` or `.emt line NAME a1 b1 c1 a2 b2 c2 r1= l1= c1=
    /// r0= l0= c0= length=` (SI units per metre), `[model=bergeron|pi sections=N]`.
    pub(super) fn emt_line(&mut self, a: &EmtLine) -> Option<ElementKind> {
        let EmtLine {
            name,
            sp,
            ref nodes,
            ..
        } = *a;
        let n = nodes.len() / 2;
        let pi = match a.get("model").map(|(k, toks)| (k.span.clone(), toks)) {
            None => false,
            Some((_, toks)) if toks.len() == 1 && toks[0].is_word("bergeron") => false,
            Some((_, toks)) if toks.len() == 1 && toks[0].is_word("pi") => true,
            Some((span, _)) => {
                self.diags
                    .error(&span, format!("`model=` of `{name}` is `bergeron` or `pi`"));
                return None;
            }
        };
        let length = self.emt_one(a, "length", None);
        let length = self.positive(length, sp, &format!("length of `{name}`"))?;
        let (model, rm, lm, cm) = self.line_data(a, n, length)?;
        let pi = if pi {
            let sections = self.emt_one(a, "sections", Some(10.0))?;
            if !(sections >= 1.0 && sections <= MAX_PI_SECTIONS as f64 && sections.fract() == 0.0) {
                self.diags.error(
                    sp,
                    format!(
                        "`sections=` of `{name}` must be a whole number from 1 to \
                         {MAX_PI_SECTIONS}, got {sections}"
                    ),
                );
                return None;
            }
            // a negative phase-to-phase capacitance (c0 > c1) has no pi-section of capacitors
            if (0..n * n).any(|k| k % (n + 1) != 0 && cm[k] > 0.0) {
                self.diags.error(
                    sp,
                    format!(
                        "line `{name}`: c0 > c1 (a positive off-diagonal capacitance) gives \
                         negative phase-to-phase capacitances; its pi-sections cannot be built \
                         from capacitors (use model=bergeron)"
                    ),
                );
                return None;
            }
            // each section: its series group, n capacitors to ground, n(n-1)/2 between conductors
            let per = 1 + n as u64 + (n * (n - 1) / 2) as u64;
            self.pi_elements += per * sections as u64;
            if self.out.elements.len() as u64 + self.pi_elements > MAX_ELEMENTS {
                self.diags.error(
                    sp,
                    format!(
                        "the pi-sections of `{name}` take the circuit beyond limit MAX_ELEMENTS = \
                         {MAX_ELEMENTS} elements"
                    ),
                );
                return None;
            }
            Some(PiSections {
                sections: sections as u32,
                r: rm,
                l: lm,
                c: cm,
                length,
            })
        } else {
            if a.get("sections").is_some() {
                self.diags.warning(
                    sp,
                    format!("`sections=` of `{name}` ignored: it applies to model=pi"),
                );
            }
            None
        };
        Some(ElementKind::Line {
            ends: [nodes[..n].to_vec(), nodes[n..].to_vec()],
            refs: [String::from("0"), String::from("0")],
            model,
            pi,
        })
    }

    /// The modal data and per-metre phase matrices (r, l, c) of an `.emt line` of `n`
    /// conductors: one conductor's `r= l= c=`, a transposed three-phase line's sequence data, or
    /// the phase matrices `rmat= lmat= cmat=` (any `n`); keys of another form are errors.
    #[allow(clippy::type_complexity)]
    fn line_data(
        &mut self,
        a: &EmtLine,
        n: usize,
        length: f64,
    ) -> Option<(LineModel, Vec<f64>, Vec<f64>, Vec<f64>)> {
        let EmtLine { name, sp, .. } = *a;
        let matrix = ["rmat", "lmat", "cmat"].iter().any(|k| a.get(k).is_some());
        let per_m = |this: &mut Self, k: &str, zero_ok: bool| -> Option<f64> {
            let v = this.emt_one(a, k, None)?;
            let what = format!("`{k}=` of line `{name}`");
            this.in_range(sp, &what, v, zero_ok)
        };
        if !matrix && n != 1 && n != 3 {
            self.diags.error(
                sp,
                format!(
                    "line `{name}` of {n} conductors needs its phase matrices `rmat= lmat= cmat=`"
                ),
            );
            return None;
        }
        let form: &[&str] = if matrix {
            &["rmat", "lmat", "cmat"]
        } else if n == 1 {
            &["r", "l", "c"]
        } else {
            &["r1", "l1", "c1", "r0", "l0", "c0"]
        };
        let mut ok = true;
        for (k, _) in a.params {
            let kn = k.name.as_str();
            if LINE_KEYS[..12].contains(&kn) && !form.contains(&kn) {
                self.diags.error(
                    &k.span,
                    format!(
                        "`{kn}=` does not apply to line `{name}` (its data are {})",
                        form.join(" ")
                    ),
                );
                ok = false;
            }
        }
        if !ok {
            return None;
        }
        if matrix {
            return self.matrix_data(a, n, length);
        }
        let (model, rm, lm, cm) = if n == 1 {
            let r = per_m(self, "r", true);
            let l = per_m(self, "l", false);
            let c = per_m(self, "c", false);
            let (r, l, c) = (r?, l?, c?);
            let model = LineModel::single(LineMode::from_per_metre(r, l, c, length));
            (model, vec![r], vec![l], vec![c])
        } else {
            let mut seq = [0.0; 6];
            let mut bad = false;
            for (k, key) in ["r1", "l1", "c1", "r0", "l0", "c0"].iter().enumerate() {
                match per_m(self, key, k % 3 == 0) {
                    Some(v) => seq[k] = v,
                    None => bad = true,
                }
            }
            if bad {
                return None;
            }
            let (pos, zero) = ([seq[0], seq[1], seq[2]], [seq[3], seq[4], seq[5]]);
            // the phase matrices of a transposed line: self (X0 + 2 X1)/3, mutual (X0 - X1)/3
            let mat = |x1: f64, x0: f64| -> Vec<f64> {
                let (s, m) = ((x0 + 2.0 * x1) / 3.0, (x0 - x1) / 3.0);
                (0..9).map(|i| if i % 4 == 0 { s } else { m }).collect()
            };
            let model = LineModel::transposed_three_phase(pos, zero, length);
            (
                model,
                mat(pos[0], zero[0]),
                mat(pos[1], zero[1]),
                mat(pos[2], zero[2]),
            )
        };
        Some((model, rm, lm, cm))
    }

    /// `rmat= lmat= cmat=`: `n x n` per-metre matrices, row-major or their lower triangle row by
    /// row; `rmat` zero when absent. The modal transformation is the lossless one (see
    /// `LineModel::from_phase_matrices`); a resistance coupling it leaves above 5 % is a warning.
    #[allow(clippy::type_complexity)]
    fn matrix_data(
        &mut self,
        a: &EmtLine,
        n: usize,
        length: f64,
    ) -> Option<(LineModel, Vec<f64>, Vec<f64>, Vec<f64>)> {
        let EmtLine { name, sp, .. } = *a;
        let full = |this: &mut Self, k: &str| -> Option<Option<Vec<f64>>> {
            let Some(v) = this.emt_nums(a, k, None)? else {
                return Some(None);
            };
            if v.len() == n * n {
                return Some(Some(v));
            }
            if v.len() == n * (n + 1) / 2 {
                // the lower triangle, row by row
                let mut m = vec![0.0; n * n];
                let mut it = v.iter();
                for j in 0..n {
                    for k in 0..=j {
                        let x = *it.next()?;
                        m[j * n + k] = x;
                        m[k * n + j] = x;
                    }
                }
                return Some(Some(m));
            }
            this.diags.error(
                sp,
                format!(
                    "`{k}=` of line `{name}` needs {} values ({n} x {n}) or {} (its lower \
                     triangle), got {}",
                    n * n,
                    n * (n + 1) / 2,
                    v.len()
                ),
            );
            None
        };
        let r = full(self, "rmat");
        let l = full(self, "lmat");
        let c = full(self, "cmat");
        let (r, l, c) = (r?, l?, c?);
        let r = r.unwrap_or_else(|| vec![0.0; n * n]);
        let (Some(l), Some(c)) = (l, c) else {
            self.diags.error(
                sp,
                format!("line `{name}` needs both `lmat=` and `cmat=` (per metre)"),
            );
            return None;
        };
        match LineModel::from_phase_matrices(n, (&r, &l, &c), length) {
            Ok((model, coupling)) => {
                if coupling > 0.05 {
                    self.diags.warning(
                        sp,
                        format!(
                            "line `{name}`: the modes leave its resistance coupled by up to {:.1} % \
                             (neglected by the constant-parameter model)",
                            100.0 * coupling
                        ),
                    );
                }
                Some((model, r, l, c))
            }
            Err(e) => {
                self.diags
                    .error(sp, format!("line `{name}`: the matrix {e}"));
                None
            }
        }
    }

    /// `v` when it is finite and positive (or zero, with `zero_ok`); else an error at `span`
    /// saying that `what` must be so.
    fn in_range(&mut self, span: &Span, what: &str, v: f64, zero_ok: bool) -> Option<f64> {
        if v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0)) {
            return Some(v);
        }
        let range = if zero_ok {
            "zero or positive"
        } else {
            "positive"
        };
        self.diags
            .error(span, format!("{what} must be {range}, got {v}"));
        None
    }
}
