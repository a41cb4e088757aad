//! SPICE element lines (R, L, C, K, V, I, S, D, X) and source waveforms as written. Values stay
//! unevaluated; the `.emt` lines are in `emt.rs`.

use super::{CtrlSyn, ElemStmt, ElemSyn, Name, Parser, Val, ValueKind, WaveSyn};
use crate::lex::{Line, TokKind, Token};

impl Parser<'_> {
    pub(super) fn element(&mut self, line: &Line) -> Option<ElemStmt> {
        let all: Vec<&Token> = line.tokens.iter().collect();
        let first = all[0];
        let toks: Vec<&Token> = all
            .iter()
            .copied()
            .filter(|t| !matches!(t.kind, TokKind::LParen | TokKind::RParen))
            .collect();
        let name = Self::name(first);
        let letter = name.name.chars().next().unwrap_or(' ');
        let syn = match letter {
            'r' | 'l' | 'c' => self.rlc(line, &toks, first, letter)?,
            'k' => {
                if toks.len() < 4 {
                    self.diags.error(
                        &first.span,
                        format!(
                            "`{}` needs two inductors and a coupling coefficient",
                            first.text
                        ),
                    );
                    return None;
                }
                let k = self.value(toks[3])?;
                if toks.len() > 4 {
                    self.diags
                        .error(&toks[4].span, format!("unexpected `{}`", toks[4].text));
                }
                ElemSyn::K {
                    l1: Self::name(toks[1]),
                    l2: Self::name(toks[2]),
                    k,
                }
            }
            'v' | 'i' => {
                let n: [Name; 2] = self.nodes(&toks, first)?;
                let w = self.wave(&toks[3..], first)?;
                if letter == 'v' {
                    ElemSyn::V { nodes: n, wave: w }
                } else {
                    ElemSyn::I { nodes: n, wave: w }
                }
            }
            's' => {
                let n: [Name; 4] = self.nodes(&toks, first)?;
                let Some(m) = toks.get(5) else {
                    self.diags
                        .error(&first.span, format!("`{}` needs a model name", first.text));
                    return None;
                };
                let mut on = false;
                for t in &toks[6..] {
                    if t.is_word("on") {
                        on = true;
                    } else if t.is_word("off") {
                        on = false;
                    } else {
                        self.diags.error(
                            &t.span,
                            format!("unexpected `{}` (ON or OFF expected)", t.text),
                        );
                    }
                }
                ElemSyn::S {
                    nodes: n,
                    model: Self::name(m),
                    on,
                }
            }
            'd' => {
                let n: [Name; 2] = self.nodes(&toks, first)?;
                let Some(m) = toks.get(3) else {
                    self.diags
                        .error(&first.span, format!("`{}` needs a model name", first.text));
                    return None;
                };
                let inst = Box::new(self.diode_instance(&toks[4..]));
                ElemSyn::D {
                    nodes: n,
                    model: Self::name(m),
                    inst,
                }
            }
            'x' => self.instance(line, &toks, first)?,
            'e' | 'f' | 'g' | 'h' => self.controlled(line, &toks, first, letter)?,
            't' => {
                let n: [Name; 4] = self.nodes(&toks, first)?;
                let params = self.key_values(&toks[5..])?;
                ElemSyn::T { nodes: n, params }
            }
            'o' => {
                let n: [Name; 4] = self.nodes(&toks, first)?;
                let Some(m) = toks.get(5) else {
                    self.diags.error(
                        &first.span,
                        format!("`{}` needs an LTRA model name", first.text),
                    );
                    return None;
                };
                if let Some(t) = toks.get(6) {
                    self.diags
                        .error(&t.span, format!("unexpected `{}`", t.text));
                }
                ElemSyn::O {
                    nodes: n,
                    model: Self::name(m),
                }
            }
            'w' => {
                let n: [Name; 2] = self.nodes(&toks, first)?;
                let (Some(v), Some(m)) = (toks.get(3), toks.get(4)) else {
                    self.diags.error(
                        &first.span,
                        format!(
                            "`{}` needs its controlling voltage source and a model",
                            first.text
                        ),
                    );
                    return None;
                };
                let mut on = false;
                for t in &toks[5..] {
                    if t.is_word("on") {
                        on = true;
                    } else if !t.is_word("off") {
                        self.diags.error(
                            &t.span,
                            format!("unexpected `{}` (ON or OFF expected)", t.text),
                        );
                    }
                }
                ElemSyn::W {
                    nodes: n,
                    vsrc: Self::name(v),
                    model: Self::name(m),
                    on,
                }
            }
            'a' => {
                self.diags.error(
                    &first.span,
                    format!(
                        "`{}` is an XSPICE code-model instance (`A` element): not supported by emt",
                        first.text
                    ),
                );
                return None;
            }
            'b' => self.behavioural(line, &toks, first)?,
            'j' | 'm' | 'q' | 'u' | 'y' | 'z' | 'p' | 'n' => {
                self.diags.error(
                    &first.span,
                    format!(
                        "element type `{}` of `{}` is not supported by emt",
                        letter.to_ascii_uppercase(),
                        first.text
                    ),
                );
                return None;
            }
            _ => {
                self.diags
                    .error(&first.span, format!("unknown element `{}`", first.text));
                return None;
            }
        };
        Some(ElemStmt { name, syn })
    }

    /// `B n+ n- I={expr}` or `B n+ n- V={expr}` (unbraced too); both, neither, and any other
    /// parameter are errors.
    fn behavioural(&mut self, line: &Line, toks: &[&Token], first: &Token) -> Option<ElemSyn> {
        let n: [Name; 2] = self.nodes(toks, first)?;
        if line.tokens.len() < 4 {
            self.diags.error(
                &first.span,
                format!(
                    "`{}` needs `I={{expression}}` or `V={{expression}}`",
                    first.text
                ),
            );
            return None;
        }
        let list = self.assignments(line, 3, true);
        let (mut cur, mut volt) = (None, None);
        for (name, val) in list {
            match name.name.as_str() {
                "i" => cur = Some((name, val)),
                "v" => volt = Some((name, val)),
                _ => {
                    self.diags.error(
                        &name.span,
                        format!(
                            "unknown parameter `{}` of B source `{}` (emt reads `I=` or `V=`)",
                            name.name, first.text
                        ),
                    );
                    return None;
                }
            }
        }
        if let (Some((v, _)), Some(_)) = (&volt, &cur) {
            self.diags.error(
                &v.span,
                format!(
                    "B source `{}` has both `V=` and `I=` (one of them)",
                    first.text
                ),
            );
            return None;
        }
        let voltage = volt.is_some();
        let Some((_, value)) = cur.or(volt) else {
            let written = line
                .tokens
                .windows(2)
                .any(|w| (w[0].is_word("i") || w[0].is_word("v")) && w[1].kind == TokKind::Eq);
            if written {
                return None; // its expression's error is reported
            }
            self.diags.error(
                &first.span,
                format!(
                    "`{}` needs `I={{expression}}` or `V={{expression}}`",
                    first.text
                ),
            );
            return None;
        };
        Some(ElemSyn::B {
            nodes: n,
            value,
            voltage,
        })
    }

    /// The behavioural form `E n+ n- VALUE={expr}` (`voltage`) or `G n+ n- VALUE={expr}` (`key`
    /// the `VALUE`, `VOL` or `CUR` token) of `first`: its one `key=expression`, as a B source's.
    fn value_form(
        &mut self,
        line: &Line,
        nodes: [Name; 2],
        (first, key): (&Token, &Token),
        voltage: bool,
    ) -> Option<ElemSyn> {
        let list = self.assignments(line, 3, true);
        let mut it = list.into_iter();
        let value = match (it.next(), it.next()) {
            (Some((k, v)), None) if k.name == key.lower() => v,
            (Some(_), Some((k, _))) | (Some((k, _)), None) => {
                self.diags.error(
                    &k.span,
                    format!(
                        "unexpected `{}=` in the `{}` form of `{}` (one expression)",
                        k.name,
                        key.text.to_ascii_uppercase(),
                        first.text
                    ),
                );
                return None;
            }
            (None, _) => return None, // its expression's error is reported
        };
        Some(ElemSyn::B {
            nodes,
            value,
            voltage,
        })
    }

    /// `E|G n+ n- nc+ nc- gain`, `F|H n+ n- vname gain`; `E n+ n- VALUE={expr}` (also `VOL=`)
    /// and `G n+ n- VALUE={expr}` (`CUR=`) are the B sources `V={expr}` and `I={expr}`, as ngspice
    /// reads them; the other behavioural forms (`POLY`, `TABLE`, ...) are errors naming the form.
    fn controlled(
        &mut self,
        line: &Line,
        toks: &[&Token],
        first: &Token,
        letter: char,
    ) -> Option<ElemSyn> {
        let n: [Name; 2] = self.nodes(toks, first)?;
        let b_form =
            |w: &str| w == "value" || (w, letter) == ("vol", 'e') || (w, letter) == ("cur", 'g');
        if let Some(t) = toks.get(3).filter(|t| {
            t.kind == TokKind::Word
                && b_form(&t.lower())
                && toks.get(4).map(|x| x.kind) == Some(TokKind::Eq)
        }) {
            return self.value_form(line, n, (first, t), letter == 'e');
        }
        if let Some(t) = toks.get(3).filter(|t| {
            let w = t.lower();
            t.kind == TokKind::Word
                && ["value", "poly", "table", "vol", "cur", "laplace", "freq"].contains(&w.as_str())
        }) {
            self.diags.error(
                &t.span,
                format!(
                    "the `{}` form of `{}` is not supported (only linear controlled sources: \
                     `{} n+ n- {} gain`)",
                    t.text.to_ascii_uppercase(),
                    first.text,
                    letter.to_ascii_uppercase(),
                    if matches!(letter, 'e' | 'g') {
                        "nc+ nc-"
                    } else {
                        "vname"
                    }
                ),
            );
            return None;
        }
        let (ctrl, k) = if matches!(letter, 'e' | 'g') {
            let c: [Name; 4] = self.nodes(toks, first)?;
            let [_, _, cp, cn] = c;
            (CtrlSyn::Nodes([cp, cn]), 5)
        } else {
            match toks.get(3).filter(|t| t.kind == TokKind::Word) {
                Some(v) => (CtrlSyn::Source(Self::name(v)), 4),
                None => {
                    self.diags.error(
                        &first.span,
                        format!("`{}` needs its controlling voltage source", first.text),
                    );
                    return None;
                }
            }
        };
        let Some(g) = toks.get(k) else {
            self.diags
                .error(&first.span, format!("`{}` needs a gain", first.text));
            return None;
        };
        let gain = self.value(g)?;
        if let Some(t) = toks.get(k + 1) {
            self.diags
                .error(&t.span, format!("unexpected `{}`", t.text));
        }
        Some(ElemSyn::Ctrl {
            letter,
            nodes: n,
            ctrl,
            gain,
        })
    }

    /// `key=value` pairs (keys lower-cased; a value list `IC=1,2` keeps its first value and is
    /// reported by the elaborator); `None` after an error.
    fn key_values(&mut self, toks: &[&Token]) -> Option<Vec<(Name, Val)>> {
        let mut out: Vec<(Name, Val)> = Vec::new();
        let mut k = 0;
        let mut ok = true;
        while k < toks.len() {
            let t = toks[k];
            if t.kind == TokKind::Word && toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq) {
                match toks.get(k + 2) {
                    Some(v) if Self::is_value(v) => {
                        if out.iter().any(|(n, _)| n.name == t.lower()) {
                            self.diags
                                .error(&t.span, format!("`{}` given twice", t.text));
                            ok = false;
                        }
                        if let Some(v) = self.value(v) {
                            out.push((Self::name(t), v));
                        } else {
                            ok = false;
                        }
                        k += 3;
                        // the rest of a comma list (`IC=v1,i1,v2,i2`)
                        while toks
                            .get(k)
                            .is_some_and(|v| v.after_comma && Self::is_value(v))
                        {
                            k += 1;
                        }
                    }
                    _ => {
                        self.diags
                            .error(&t.span, format!("`{}=` has no value", t.text));
                        ok = false;
                        k += 2;
                    }
                }
            } else {
                self.diags.error(
                    &t.span,
                    format!("expected `name=value`, found `{}`", t.text),
                );
                ok = false;
                k += 1;
            }
        }
        ok.then_some(out)
    }

    /// A diode's instance parameters after its model: the area factor (unlabelled or `area=`),
    /// `pj=`, `m=`, `temp=`, `dtemp=`; the others ngspice knows (`ic=`, `off`, `w=`, ...) are
    /// warnings (emt does not model them).
    fn diode_instance(&mut self, toks: &[&Token]) -> super::DInst {
        let mut d = super::DInst::default();
        let mut k = 0;
        while k < toks.len() {
            let t = toks[k];
            if t.kind == TokKind::Word && toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq) {
                let v = toks.get(k + 2).and_then(|v| self.value(v));
                if toks.get(k + 2).is_none() {
                    self.diags
                        .error(&t.span, format!("`{}=` has no value", t.text));
                }
                let slot = match t.lower().as_str() {
                    "area" => Some(&mut d.area),
                    "m" => Some(&mut d.mult),
                    "pj" => Some(&mut d.pj),
                    "temp" => Some(&mut d.temp),
                    "dtemp" => Some(&mut d.dtemp),
                    _ => None,
                };
                match slot {
                    Some(s) if s.is_some() => self
                        .diags
                        .error(&t.span, format!("`{}` given twice", t.text)),
                    Some(s) => *s = v,
                    None => self.diags.warning(
                        &t.span,
                        format!(
                            "instance parameter `{}` ignored (emt's diode has area=, pj=, m=, temp=, dtemp=)",
                            t.text
                        ),
                    ),
                }
                k += 3;
                continue;
            }
            if t.is_word("off") {
                self.diags.warning(
                    &t.span,
                    "`off` ignored: emt's operating point has no initial-guess hints",
                );
            } else if Self::is_value(t) && k == 0 {
                d.area = self.value(t);
            } else {
                self.diags
                    .error(&t.span, format!("unexpected `{}`", t.text));
            }
            k += 1;
        }
        d
    }

    /// `R`, `L` or `C` (`letter`): two nodes, the value (or `r=`/`l=`/`c=`), `IC=` for L and C, the
    /// temperature coefficients `tc1=`/`tc2=` and `temp=`/`dtemp=`; a model name (ngspice's
    /// semiconductor resistor, `inp2r.c`, and its capacitor and inductor models, `inp2c.c`,
    /// `inp2l.c`: `[value] [model]`).
    fn rlc(
        &mut self,
        line: &Line,
        toks: &[&Token],
        first: &Token,
        letter: char,
    ) -> Option<ElemSyn> {
        let n: [Name; 2] = self.nodes(toks, first)?;
        // value, possibly `r=value`, then key=value options
        let mut k = 3;
        let mut val = None;
        let mut ic = None;
        let (mut tc, mut temp, mut tce) = ([None, None], [None, None], None);
        let mut mult: [Option<Val>; 2] = [None, None];
        let (mut model, mut lw): (Option<Name>, [Option<Val>; 2]) = (None, [None, None]);
        while k < toks.len() {
            let t = toks[k];
            if t.kind == TokKind::Word && toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq) {
                let key = t.lower();
                if key == letter.to_string() && self.unquoted_expression(line, toks, k + 1) {
                    return None;
                }
                let v = toks.get(k + 2).and_then(|v| self.value(v));
                if toks.get(k + 2).is_none() {
                    self.diags
                        .error(&t.span, format!("`{}=` has no value", t.text));
                }
                match key.as_str() {
                    "ic" if letter != 'r' => ic = v,
                    "tc1" => tc[0] = v,
                    "tc2" => tc[1] = v,
                    "tc" if letter == 'r' => {
                        // `tc=tc1[,tc2]`
                        tc[0] = v;
                        if let Some(t2) = toks.get(k + 3).filter(|x| x.after_comma) {
                            tc[1] = self.value(t2);
                            k += 1;
                        }
                    }
                    "tce" if letter == 'r' => tce = v,
                    "temp" => temp[0] = v,
                    "dtemp" => temp[1] = v,
                    "l" if letter == 'r' => lw[0] = v,
                    "w" if letter == 'r' => lw[1] = v,
                    "m" => mult[0] = v,
                    "scale" => mult[1] = v,
                    k1 if k1 == letter.to_string() => val = val.or(v),
                    _ => self
                        .diags
                        .warning(&t.span, format!("instance parameter `{}` ignored", t.text)),
                }
                k += 3;
            } else if model.is_none()
                && t.kind == TokKind::Word
                && t.text
                    .starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
            {
                // ngspice reads a name after the nodes (or after the value) as the model of a
                // semiconductor resistor, a capacitor or an inductor; the elaboration checks that
                // it names one
                model = Some(Self::name(t));
                k += 1;
            } else if val.is_none() && (model.is_none() || letter != 'r') {
                // (ngspice's capacitor and inductor also take the value after the model)
                val = self.value(t);
                val.as_ref()?;
                k += 1;
            } else {
                self.diags.error(
                    &t.span,
                    format!(
                        "unexpected `{}` after the value of `{}`",
                        t.text, first.text
                    ),
                );
                k += 1;
            }
        }
        if letter == 'r' && model.is_none() {
            if let Some(g) = lw.iter().flatten().next() {
                self.diags.warning(
                    &g.span,
                    format!(
                        "`l=`/`w=` of `{}` ignored: they are the geometry of a resistor model \
                         (`.model NAME R(RSH= ...)`), and none is named",
                        first.text
                    ),
                );
            }
        }
        if val.is_none() && model.is_none() {
            self.diags
                .error(&first.span, format!("`{}` has no value", first.text));
            return None;
        }
        let mult = mult.iter().any(Option::is_some).then(|| Box::new(mult));
        let any_temp = tc.iter().chain(&temp).chain([&tce]).any(Option::is_some);
        let temp = any_temp.then(|| Box::new(super::RTemp { tc, t: temp, tce }));
        Some(match letter {
            'r' => ElemSyn::R {
                nodes: n,
                value: val,
                temp,
                model: model.map(|model| Box::new(super::RModelUse { model, lw })),
                mult,
            },
            'l' => ElemSyn::L {
                nodes: n,
                value: val,
                ic,
                temp,
                model,
                mult,
            },
            _ => ElemSyn::C {
                nodes: n,
                value: val,
                ic,
                temp,
                model,
                mult,
            },
        })
    }

    /// Whether the value after the `=` of `toks[eq]` spans more than one token up to the next
    /// `name =` (`c = (v(a) < 5) ? 1u : 2u`), which is reported as an error (ngspice 39 does not
    /// read it as that expression: checked, a capacitor so written charges as if of about 1 F,
    /// the same law in quotes as the law).
    fn unquoted_expression(&mut self, line: &Line, toks: &[&Token], eq: usize) -> bool {
        let all = &line.tokens;
        let Some(i_eq) = all.iter().position(|x| std::ptr::eq(x, toks[eq])) else {
            return false;
        };
        let end = Self::value_end(all, i_eq + 1);
        // parentheses alone do not make a value several tokens (`c=(1u)`)
        let words = all[i_eq + 1..end]
            .iter()
            .filter(|t| !matches!(t.kind, TokKind::LParen | TokKind::RParen))
            .count();
        if words <= 1 {
            return false;
        }
        let key = &toks[eq - 1].text;
        self.diags.error(
            &all[i_eq + 1].span,
            format!(
                "`{key}=` is followed by an expression without quotes or braces, which ngspice 39 \
                 does not read as one expression: write it in single quotes, `{key}='...'`"
            ),
        );
        true
    }

    /// `X`: nodes, the subcircuit name, then `[params:] name=value ...`.
    fn instance(&mut self, line: &Line, toks: &[&Token], first: &Token) -> Option<ElemSyn> {
        // nodes... subckt [params:] a=1 ...
        let mut k = 1;
        let mut words = Vec::new();
        while k < toks.len() {
            let t = toks[k];
            if t.is_word("params:") || toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq) {
                break;
            }
            if t.kind != TokKind::Word {
                self.diags.error(
                    &t.span,
                    format!("expected a node or subcircuit name, found `{}`", t.text),
                );
            } else {
                words.push(Self::name(t));
            }
            k += 1;
        }
        if toks.get(k).is_some_and(|t| t.is_word("params:")) {
            k += 1;
        }
        let Some(sub) = words.pop() else {
            self.diags.error(
                &first.span,
                format!("`{}` needs a subcircuit name", first.text),
            );
            return None;
        };
        // positions in the original token list for the assignments
        let from = toks.get(k).map(|t| {
            line.tokens
                .iter()
                .position(|x| std::ptr::eq(x, *t))
                .unwrap_or(0)
        });
        let params = match from {
            Some(f) => self.assignments(line, f, false),
            None => Vec::new(),
        };
        Some(ElemSyn::X {
            nodes: words,
            subckt: sub,
            params,
        })
    }

    pub(super) fn wave(&mut self, toks: &[&Token], elem: &Token) -> Option<WaveSyn> {
        let mut k = 0;
        let mut dc = None;
        let mut tran = None;
        let mut ok = true;
        let mut ac = None;
        while k < toks.len() {
            let t = toks[k];
            // `sine` is ngspice's other spelling of `sin`
            let kw = match t.lower().as_str() {
                "sine" => "sin".to_string(),
                w => w.to_string(),
            };
            if t.kind == TokKind::Word
                && matches!(kw.as_str(), "sin" | "pulse" | "pwl" | "am" | "sffm" | "exp")
            {
                k += 1;
                let mut args = Vec::new();
                while k < toks.len() && Self::is_value(toks[k]) {
                    match self.value(toks[k]) {
                        Some(v) => args.push(v),
                        None => ok = false,
                    }
                    k += 1;
                }
                let (lo, hi) = match kw.as_str() {
                    "sin" => (2, 6),
                    "pulse" => (2, 7),
                    "exp" => (2, 6),
                    "am" | "sffm" => (2, 8),
                    _ => (2, usize::MAX),
                };
                if args.len() < lo || args.len() > hi {
                    self.diags.error(
                        &t.span,
                        format!(
                            "`{}` takes {lo} to {} values, got {}",
                            t.text,
                            if hi == usize::MAX {
                                "any number of".to_string()
                            } else {
                                hi.to_string()
                            },
                            args.len()
                        ),
                    );
                    ok = false;
                }
                let (mut r, mut td) = (None, None);
                if kw == "pwl" {
                    if args.len() % 2 == 1 {
                        self.diags
                            .error(&t.span, "`PWL` needs pairs of time and value");
                        ok = false;
                    }
                    while k + 2 < toks.len() + 1
                        && toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq)
                    {
                        let key = toks[k];
                        match (key.lower().as_str(), toks.get(k + 2)) {
                            ("r", Some(v)) => r = self.value(v),
                            ("td", Some(v)) => td = self.value(v),
                            _ => {
                                self.diags.error(
                                    &key.span,
                                    format!("unsupported PWL option `{}`", key.text),
                                );
                                ok = false;
                            }
                        }
                        k += 3;
                    }
                }
                let w = match kw.as_str() {
                    "sin" => WaveSyn::Sin(args),
                    "pulse" => WaveSyn::Pulse(args),
                    "am" => WaveSyn::Am(args),
                    "sffm" => WaveSyn::Sffm(args),
                    "exp" => WaveSyn::Exp(args),
                    _ => WaveSyn::Pwl(args, r, td),
                };
                if tran.is_some() {
                    self.diags
                        .error(&t.span, "a source has only one transient waveform");
                }
                tran = Some(w);
                continue;
            }
            if t.kind == TokKind::Word {
                let feature = match kw.as_str() {
                    "trnoise" => Some("transient noise source `TRNOISE`"),
                    "trrandom" => Some("random source `TRRANDOM`"),
                    "pat" => Some("pattern source `PAT`"),
                    _ => None,
                };
                if let Some(f) = feature {
                    self.diags.error(
                        &t.span,
                        format!("the ngspice {f} of `{}` is not supported by emt (SIN, PULSE, PWL, EXP, AM, SFFM and DC are)", elem.text),
                    );
                    return None;
                }
            }
            if t.is_word("dc") {
                match toks.get(k + 1) {
                    Some(v) if Self::is_value(v) => {
                        dc = self.value(v);
                        k += 2;
                    }
                    _ => {
                        self.diags.error(&t.span, "`DC` needs a value");
                        return None;
                    }
                }
                continue;
            }
            if t.is_word("ac") {
                ac = Some(t.span.clone());
                self.diags.warning(
                    &t.span,
                    "`AC` specification ignored (no small-signal analysis in emt)",
                );
                k += 1;
                while k < toks.len() && Self::is_value(toks[k]) {
                    k += 1;
                }
                continue;
            }
            if Self::is_value(t) && dc.is_none() && tran.is_none() {
                dc = self.value(t);
                if dc.is_none() {
                    ok = false;
                }
                k += 1;
                continue;
            }
            self.diags.error(
                &t.span,
                format!("unexpected `{}` in source `{}`", t.text, elem.text),
            );
            ok = false;
            k += 1;
        }
        if !ok {
            return None;
        }
        match (tran, dc) {
            (Some(w), _) => Some(w),
            (None, Some(v)) => Some(WaveSyn::Dc(v)),
            // an `AC`-only source is 0 in a transient analysis, as in ngspice
            (None, None) if ac.is_some() => Some(WaveSyn::Dc(Val {
                kind: ValueKind::Num(0.0),
                span: ac.unwrap_or_else(|| elem.span.clone()),
            })),
            (None, None) => {
                self.diags
                    .error(&elem.span, format!("source `{}` has no value", elem.text));
                None
            }
        }
    }
}
