//! `.emt` elements (three-phase sources, transformers, breakers, switches, IGBTs, controller-set
//! sources): parameter lists checked against each kind, evaluated and validated. SPICE elements are
//! in `element.rs`.

use super::scope::Scope;
use super::{Conn, Elab, ElementKind, Side3, Winding1};
use crate::diag::Span;
use crate::lex::{self, TokKind, Token};
use crate::parse::{EmtKind, Name, Val, ValueKind};
use emt_core::Waveform;
use std::rc::Rc;

/// One `.emt` line being elaborated: what every kind's reader needs.
pub(super) struct EmtLine<'a> {
    /// Full element name (`x1.t1`).
    pub name: &'a str,
    /// Where the element name was written.
    pub sp: &'a Span,
    /// The nodes, full names, in the order written.
    pub nodes: Vec<String>,
    /// `key=list` parameters as written.
    pub params: &'a [(Name, Vec<Token>)],
    /// Flags (words after the nodes).
    flags: &'a [Name],
    /// The scope the line is elaborated in.
    scope: &'a Rc<Scope>,
}

impl EmtLine<'_> {
    /// The parameter `k` as written, if given.
    pub(super) fn get(&self, k: &str) -> Option<&(Name, Vec<Token>)> {
        self.params.iter().find(|(n, _)| n.name == k)
    }
}

impl Elab<'_> {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn emt(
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
            EmtKind::Xfmr => (&["v", "r", "l", "rm", "lm", "sat", "phi0"], &[]),
            EmtKind::Xfmr3 => (&["conn", "vll", "r", "l", "rm", "lm", "sat", "phi0"], &[]),
            EmtKind::Nlind => (&["table", "phi0"], &[]),
            EmtKind::Breaker => (&["t", "ron", "roff"], &["closed", "izero"]),
            EmtKind::Switch => (&["ron", "roff"], &["closed"]),
            EmtKind::Igbt => (&["ctrl", "vt", "vh", "ron", "roff", "rd", "vfd"], &[]),
            EmtKind::Vext | EmtKind::Iext => (&["init"], &[]),
            EmtKind::Line => (super::line::LINE_KEYS, &[]),
            EmtKind::Mov => (&["vref", "iref", "alpha", "table"], &[]),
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
        let a = EmtLine {
            name,
            sp,
            nodes,
            params,
            flags,
            scope,
        };
        let out = match kind {
            EmtKind::Vsrc3 => self.emt_vsrc3(&a)?,
            EmtKind::Xfmr => self.emt_xfmr(&a)?,
            EmtKind::Xfmr3 => self.emt_xfmr3(&a)?,
            EmtKind::Breaker => self.emt_breaker(&a)?,
            EmtKind::Switch => self.emt_switch(&a)?,
            EmtKind::Igbt => self.emt_igbt(&a)?,
            EmtKind::Vext | EmtKind::Iext => self.emt_ext(&a, kind)?,
            EmtKind::Line => self.emt_line(&a)?,
            EmtKind::Mov => self.emt_mov(&a)?,
            EmtKind::Nlind => self.emt_nlind(&a)?,
        };
        ok.then_some(out)
    }

    /// The numbers of the list parameter `k` (`None` inside when not given), with the expected count;
    /// `None` when one is bad (reported).
    pub(super) fn emt_nums(
        &mut self,
        a: &EmtLine,
        k: &str,
        count: Option<usize>,
    ) -> Option<Option<Vec<f64>>> {
        let EmtLine { name, scope, .. } = *a;
        let Some((kn, items)) = a.get(k) else {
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
                            self.diags.error(
                                &t.span.shifted(1 + e.offset),
                                format!("in expression `{}`: {}", t.text, e.message),
                            );
                            return None;
                        }
                    };
                    self.eval(&val, scope)?
                }
                _ => match lex::parse_number(&t.text) {
                    Some(x) => x,
                    None => {
                        self.diags
                            .error(&t.span, format!("bad number `{}`", t.text));
                        return None;
                    }
                },
            };
            v.push(x);
        }
        if let Some(c) = count {
            if v.len() != c {
                self.diags.error(
                    &kn.span,
                    format!("`{k}=` of `{name}` needs {c} value(s), got {}", v.len()),
                );
                return None;
            }
        }
        Some(Some(v))
    }

    /// The single number of parameter `k`, or the default `d` when not given (no default: an error).
    pub(super) fn emt_one(&mut self, a: &EmtLine, k: &str, d: Option<f64>) -> Option<f64> {
        let EmtLine { name, sp, .. } = *a;
        match self.emt_nums(a, k, Some(1))? {
            Some(v) => Some(v[0]),
            None => {
                if d.is_none() {
                    self.diags
                        .error(sp, format!("`.emt` element `{name}` needs `{k}=`"));
                }
                d
            }
        }
    }

    /// `.emt vsrc3`: line-to-line rms voltage, frequency and phase of a three-phase source.
    fn emt_vsrc3(&mut self, a: &EmtLine) -> Option<ElementKind> {
        let EmtLine { sp, ref nodes, .. } = *a;
        let vll = self.emt_one(a, "vll", None);
        let f = self.emt_one(a, "f", Some(50.0));
        let ph = self.emt_one(a, "phase", Some(0.0));
        let vll = self.positive(vll, sp, "vll")?;
        let f = self.positive(f, sp, "f")?;
        Some(ElementKind::Vsrc3 {
            abc: [nodes[0].clone(), nodes[1].clone(), nodes[2].clone()],
            n: nodes[3].clone(),
            vll,
            freq: f,
            phase_deg: ph?,
        })
    }

    /// `.emt xfmr`: a single-phase transformer with 2 or 3 windings.
    fn emt_xfmr(&mut self, a: &EmtLine) -> Option<ElementKind> {
        let EmtLine {
            name,
            sp,
            ref nodes,
            ..
        } = *a;
        let nw = nodes.len() / 2;
        let v = self.emt_nums(a, "v", Some(nw));
        let r = self.emt_nums(a, "r", Some(nw));
        let l = self.emt_nums(a, "l", Some(nw));
        let rm = self.emt_one(a, "rm", Some(f64::INFINITY));
        let lm = self.emt_one(a, "lm", Some(f64::INFINITY));
        let sat = self.emt_sat(a, 1);
        let (Some(v), Some(r), Some(l), Some(rm), Some(lm), Some(sat)) = (v, r, l, rm, lm, sat)
        else {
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
            self.diags.error(
                sp,
                format!(
                    "`{name}`: rated voltages, rm and lm must be positive, r and l not negative"
                ),
            );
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
        Some(ElementKind::Xfmr {
            windings,
            rm,
            lm,
            sat,
        })
    }

    /// `.emt xfmr3`: a three-phase two-winding transformer bank with its connections.
    fn emt_xfmr3(&mut self, a: &EmtLine) -> Option<ElementKind> {
        let EmtLine {
            name,
            sp,
            ref nodes,
            ..
        } = *a;
        let vll = self.emt_nums(a, "vll", Some(2));
        let r = self.emt_nums(a, "r", Some(2));
        let l = self.emt_nums(a, "l", Some(2));
        let rm = self.emt_one(a, "rm", Some(f64::INFINITY));
        let lm = self.emt_one(a, "lm", Some(f64::INFINITY));
        let sat = self.emt_sat(a, 3);
        let conn = match a.get("conn") {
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
        let (Some(vll), Some(r), Some(l), Some(rm), Some(lm), Some(conn), Some(sat)) =
            (vll, r, l, rm, lm, conn, sat)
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
        Some(ElementKind::Xfmr3 {
            sides: [side(0), side(1)],
            rm,
            lm,
            sat,
        })
    }

    /// `.emt breaker`: a time-controlled breaker with its switching times.
    fn emt_breaker(&mut self, a: &EmtLine) -> Option<ElementKind> {
        let EmtLine {
            name,
            sp,
            ref nodes,
            flags,
            ..
        } = *a;
        let t = self.emt_nums(a, "t", None)?;
        let ron = self.emt_one(a, "ron", Some(1e-3));
        let roff = self.emt_one(a, "roff", Some(1e6));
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
        Some(ElementKind::Breaker {
            a: nodes[0].clone(),
            b: nodes[1].clone(),
            times,
            closed: has("closed"),
            izero: has("izero"),
            ron,
            roff,
        })
    }

    /// `.emt switch`: an ideal switch gated by a controller.
    fn emt_switch(&mut self, a: &EmtLine) -> Option<ElementKind> {
        let EmtLine {
            sp,
            ref nodes,
            flags,
            ..
        } = *a;
        let ron = self.emt_one(a, "ron", Some(1e-3));
        let roff = self.emt_one(a, "roff", Some(1e6));
        let ron = self.positive(ron, sp, "ron")?;
        let roff = self.positive(roff, sp, "roff")?;
        Some(ElementKind::Switch {
            a: nodes[0].clone(),
            b: nodes[1].clone(),
            closed: flags.iter().any(|x| x.name == "closed"),
            ron,
            roff,
        })
    }

    /// `.emt igbt`: an IGBT with anti-parallel diode, optionally gated from control nodes.
    fn emt_igbt(&mut self, a: &EmtLine) -> Option<ElementKind> {
        let EmtLine {
            name,
            sp,
            ref nodes,
            scope,
            ..
        } = *a;
        let ctrl = match a.get("ctrl") {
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
        .map(|(k, d)| self.emt_one(a, k, Some(*d)))
        .collect();
        let v: Vec<f64> = vals.into_iter().collect::<Option<Vec<_>>>()?;
        if !(v[2] > 0.0 && v[3] > v[2] && v[4] > 0.0 && v[3] > v[4]) || v[1] < 0.0 || v[5] < 0.0 {
            self.diags.error(
                sp,
                format!("`{name}`: ron, rd must be positive and below roff; vh, vfd not negative"),
            );
            return None;
        }
        Some(ElementKind::Igbt {
            c: nodes[0].clone(),
            e: nodes[1].clone(),
            ctrl,
            vt: v[0],
            vh: v[1],
            ron: v[2],
            roff: v[3],
            rd: v[4],
            vfd: v[5],
        })
    }

    /// `.emt vext`/`iext`: a voltage or current source set by a controller, with its initial value.
    fn emt_ext(&mut self, a: &EmtLine, kind: EmtKind) -> Option<ElementKind> {
        let nodes = &a.nodes;
        let init = self.emt_one(a, "init", Some(0.0))?;
        let (pos, neg) = (nodes[0].clone(), nodes[1].clone());
        Some(if kind == EmtKind::Vext {
            ElementKind::Vsource {
                pos,
                neg,
                wave: Waveform::External,
                init: Some(init),
            }
        } else {
            ElementKind::Isource {
                pos,
                neg,
                wave: Waveform::External,
                init: Some(init),
            }
        })
    }
}
