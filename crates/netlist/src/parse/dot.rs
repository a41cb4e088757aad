//! The simple directives: `.model`, `.tran`, `.save`/`.probe`/`.print` and `.options`. Each reads one
//! line; the nested blocks (`.subckt`, `.if`, `.include`) are elsewhere.

use super::{parse_probe, ModelSyn, ModelType, Name, Parser, ProbeSyn, ProbeWhat, TranSyn, Val};
use crate::diag::Span;
use crate::lex::{Line, TokKind, Token};
use crate::limits::MAX_PROBES;

const KNOWN_OPTIONS: &[&str] = &[
    "method",
    "reltol",
    "abstol",
    "vntol",
    "chgtol",
    "trtol",
    "itl1",
    "itl2",
    "itl4",
    "gmin",
    "maxord",
    "noacct",
    "nopage",
    "acct",
    "interp",
    "keepopinfo",
    "savecurrents",
];

/// The flags of an ngspice LTRA model card (its convolution's numerical controls).
const LTRA_FLAGS: &[&str] = &[
    "nosteplimit",
    "nocontrol",
    "lininterp",
    "mixedinterp",
    "quadinterp",
    "truncnr",
    "truncdontcut",
    "steplimit",
];

/// The analyses other than `tran` that a `.print`/`.plot` line may name (ngspice's).
const OTHER_ANALYSES: &[&str] = &[
    "ac", "dc", "op", "noise", "tf", "disto", "sens", "pz", "sp", "pss",
];

impl Parser<'_> {
    pub(super) fn model(&mut self, line: &Line) -> Option<ModelSyn> {
        let toks: Vec<&Token> = line
            .tokens
            .iter()
            .filter(|t| !matches!(t.kind, TokKind::LParen | TokKind::RParen))
            .collect();
        let (Some(n), Some(ty)) = (toks.get(1), toks.get(2)) else {
            self.diags
                .error(&line.span, "`.model` needs a name and a type");
            return None;
        };
        let mtype = match ty.lower().as_str() {
            "sw" => ModelType::Sw,
            "d" => ModelType::D,
            "ltra" => ModelType::Ltra,
            "vswitch" => ModelType::Vswitch,
            "csw" => ModelType::Csw,
            "r" => ModelType::R,
            "c" => ModelType::C,
            "l" => ModelType::L,
            other => {
                // a transistor model names its device kind (outside emt: no Q, M, J, Z elements)
                let device = match other {
                    "npn" | "pnp" => " (a BJT model)",
                    "nmos" | "pmos" | "vdmos" => " (a MOSFET model)",
                    "njf" | "pjf" => " (a JFET model)",
                    "nmf" | "pmf" => " (a MESFET model)",
                    _ => "",
                };
                self.diags.error(
                    &ty.span,
                    format!(
                        "model type `{}`{device} is not supported (SW, VSWITCH, CSW, D, R, C, L and LTRA are)",
                        ty.text
                    ),
                );
                return None;
            }
        };
        let mut params = Vec::new();
        let mut k = 3;
        while k < toks.len() {
            let t = toks[k];
            if t.kind == TokKind::Word && toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq) {
                match toks.get(k + 2) {
                    Some(v) if Self::is_value(v) => {
                        if let Some(v) = self.value(v) {
                            params.push((Self::name(t), v));
                        }
                        k += 3;
                    }
                    _ => {
                        self.diags.error(
                            &t.span,
                            format!("model parameter `{}` has no value", t.text),
                        );
                        k += 2;
                    }
                }
            } else if t.kind == TokKind::Word
                && !Self::is_value(t)
                && toks.get(k + 1).is_some_and(|v| Self::is_value(v))
                && !(mtype == ModelType::Ltra && LTRA_FLAGS.contains(&t.lower().as_str()))
            {
                // `RON 0.001`: SPICE's model cards take `name value` as `name=value`
                if let Some(v) = self.value(toks[k + 1]) {
                    params.push((Self::name(t), v));
                }
                k += 2;
            } else if mtype == ModelType::Ltra
                && t.kind == TokKind::Word
                && LTRA_FLAGS.contains(&t.lower().as_str())
            {
                // ngspice's numerical controls of its convolution: no meaning for a Bergeron line
                self.diags.warning(
                    &t.span,
                    format!(
                        "LTRA flag `{}` ignored (emt's Bergeron line has no convolution to control)",
                        t.text
                    ),
                );
                k += 1;
            } else {
                self.diags.error(
                    &t.span,
                    format!("expected `name=value` in `.model`, found `{}`", t.text),
                );
                k += 1;
            }
        }
        Some(ModelSyn {
            name: Self::name(n),
            mtype,
            params,
        })
    }

    /// `.ic v(n1)=x1 v(n2)=x2 ...`.
    pub(super) fn ic(&mut self, line: &Line) -> Vec<(Name, Val)> {
        let t = &line.tokens;
        let mut out = Vec::new();
        let mut k = 1;
        while k < t.len() {
            let shape = t.get(k).is_some_and(|x| x.is_word("v"))
                && t.get(k + 1).map(|x| x.kind) == Some(TokKind::LParen)
                && t.get(k + 2).map(|x| x.kind) == Some(TokKind::Word)
                && t.get(k + 3).map(|x| x.kind) == Some(TokKind::RParen)
                && t.get(k + 4).map(|x| x.kind) == Some(TokKind::Eq)
                && t.get(k + 5).is_some_and(Self::is_value);
            if !shape {
                self.diags.error(
                    &t[k].span,
                    format!("expected `v(node)=value` in `.ic`, found `{}`", t[k].text),
                );
                return out;
            }
            if let Some(v) = self.value(&t[k + 5]) {
                out.push((Self::name(&t[k + 2]), v));
            }
            k += 6;
        }
        out
    }

    pub(super) fn tran(&mut self, line: &Line) -> TranSyn {
        let mut vals = Vec::new();
        let mut uic = false;
        for t in &line.tokens[1..] {
            if t.is_word("uic") {
                uic = true;
            } else if let Some(v) = self.value(t) {
                vals.push(v);
            }
        }
        if vals.len() < 2 {
            self.diags
                .error(&line.span, "`.tran` needs TSTEP and TSTOP");
        } else if vals.len() > 4 {
            self.diags.error(
                &vals[4].span,
                "`.tran` takes at most TSTEP TSTOP TSTART TMAX [UIC]",
            );
        }
        TranSyn {
            span: line.span.clone(),
            vals,
            uic,
        }
    }

    pub(super) fn probes(&mut self, line: &Line) -> (Vec<ProbeSyn>, Option<Span>) {
        let toks = &line.tokens;
        let mut out = Vec::new();
        let mut all = None;
        let mut k = 1;
        if toks.get(1).is_some_and(|t| t.is_word("tran")) {
            k = 2;
        }
        let printing = toks[0].is_word(".print") || toks[0].is_word(".plot");
        if let Some(an) = toks
            .get(1)
            .filter(|t| printing && OTHER_ANALYSES.iter().any(|a| t.is_word(a)))
        {
            // `.plot ac vm(out)`: the output of an analysis emt does not run
            self.diags.warning(
                &an.span,
                format!(
                    "`{} {}` is ignored: emt runs transient analyses only",
                    toks[0].text, an.text
                ),
            );
            return (out, all);
        }
        while k < toks.len() {
            let t = &toks[k];
            if t.is_word("all") || t.is_word("allv") {
                all = Some(t.span.clone());
                k += 1;
                continue;
            }
            if t.is_word("alli") || t.is_word("allp") {
                // ngspice's every device current / power: name the ones wanted with i(...)
                self.diags.warning(
                    &t.span,
                    format!("`{}` (every device current or power) is not written: give i(element) probes", t.text),
                );
                k += 1;
                continue;
            }
            // an item: up to white space outside parentheses that no operator joins (`v(a) - v(b)`)
            let limit = toks[toks.len() - 1].range.1;
            let end = item_end(&line.text, t.range.0, limit);
            let text = &line.text[t.range.0..end];
            let single = end <= t.range.1;
            if !(single && t.kind == TokKind::Word && !text.contains('(')) {
                let low = text.to_ascii_lowercase();
                if low.starts_with("p(") && low.ends_with(')') && low.matches('(').count() == 1 {
                    // ngspice's device power, as `allp` above
                    self.diags.warning(
                        &t.span,
                        format!("`{text}` (a device's power) is not written: emt writes v(), i() and expressions of them"),
                    );
                    let next = (k + 1..toks.len()).find(|&j| toks[j].range.0 >= end);
                    k = next.unwrap_or(toks.len());
                    continue;
                }
                if text.matches('(').count() != text.matches(')').count() {
                    self.diags
                        .error(&t.span, format!("probe `{}(` has no `)`", t.text));
                    return (out, all);
                }
                match parse_probe(text) {
                    Ok(what) => out.push(ProbeSyn {
                        label: text.to_ascii_lowercase(),
                        what,
                        span: t.span.clone(),
                    }),
                    Err(e) => self.diags.error(&t.span, e.to_string()),
                }
                let next = (k + 1..toks.len()).find(|&j| toks[j].range.0 >= end);
                k = next.unwrap_or(toks.len());
                continue;
            }
            if t.kind == TokKind::Word && !t.text.contains(['@', '[', '#']) {
                // a bare node name, as ngspice's `.save`
                out.push(ProbeSyn {
                    label: t.lower(),
                    what: ProbeWhat::V(t.lower(), None),
                    span: t.span.clone(),
                });
            } else {
                self.diags
                    .error(&t.span, format!("unsupported probe `{}`", t.text));
            }
            k += 1;
        }
        let room = MAX_PROBES.saturating_sub(self.probes);
        if out.len() > room {
            self.diags.error(
                &out[room].span,
                format!("more than limit MAX_PROBES = {MAX_PROBES} probes"),
            );
            out.truncate(room);
        }
        self.probes += out.len();
        (out, all)
    }

    /// `.options`: the known ones accepted (`method` other than trapezoidal warned), `temp=` and
    /// `tnom=` as [`Stmt::Temp`], the unknown ones warned.
    pub(super) fn options(&mut self, line: &Line) -> Vec<super::Stmt> {
        let toks = &line.tokens;
        let mut k = 1;
        let mut out = Vec::new();
        while k < toks.len() {
            let t = &toks[k];
            if t.kind == TokKind::Word {
                let key = t.lower();
                let eq = toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq);
                if (key == "temp" || key == "tnom") && eq {
                    if let Some(v) = toks.get(k + 2).and_then(|v| self.value(v)) {
                        out.push(super::Stmt::Temp {
                            vals: vec![v],
                            tnom: key == "tnom",
                            span: t.span.clone(),
                        });
                    }
                } else if !KNOWN_OPTIONS.contains(&key.as_str()) {
                    self.diags
                        .warning(&t.span, format!("unknown option `{}` ignored", t.text));
                } else if key == "method" {
                    if let Some(v) = toks.get(k + 2) {
                        if !v.is_word("trap") && !v.is_word("trapezoidal") {
                            self.diags.warning(
                                &v.span,
                                format!(
                                    "method `{}` ignored: emt integrates with the trapezoidal rule",
                                    v.text
                                ),
                            );
                        }
                    }
                }
            }
            k += if toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq) {
                3
            } else {
                1
            };
        }
        out
    }
}

/// The end (byte offset, at most `limit`) of the probe item of `text` starting at `start`: the
/// first white space outside parentheses that is not next to a binary operator.
fn item_end(text: &str, start: usize, limit: usize) -> usize {
    let b = &text.as_bytes()[..limit.min(text.len())];
    let op = |c: u8| matches!(c, b'+' | b'-' | b'*' | b'/');
    let (mut i, mut depth, mut last) = (start, 0i32, 0u8);
    while i < b.len() {
        let c = b[i];
        match c {
            b'(' => depth += 1,
            b')' => depth -= 1,
            // ngspice separates `.print` items by commas too (`.PRINT TRAN I(VR1), I(VR2)`)
            b',' if depth <= 0 => return i,
            c if c.is_ascii_whitespace() && depth <= 0 => {
                let mut j = i;
                while j < b.len() && b[j].is_ascii_whitespace() {
                    j += 1;
                }
                if j < b.len() && (op(last) || op(b[j])) {
                    i = j;
                    continue;
                }
                return i;
            }
            _ => {}
        }
        if !c.is_ascii_whitespace() {
            last = c;
        }
        i += 1;
    }
    b.len()
}
