//! `.emt` lines (three-phase sources, transformers, breakers, switches, IGBTs, controller-set
//! sources): kind, name, nodes, `key=list` parameters and flags, as written. No evaluation.

use super::{ElemStmt, ElemSyn, EmtKind, Name, Parser};
use crate::lex::{Line, TokKind, Token};

impl EmtKind {
    pub(super) fn from_name(s: &str) -> Option<EmtKind> {
        Some(match s {
            "vsrc3" => EmtKind::Vsrc3,
            "xfmr" => EmtKind::Xfmr,
            "xfmr3" => EmtKind::Xfmr3,
            "breaker" => EmtKind::Breaker,
            "switch" => EmtKind::Switch,
            "igbt" => EmtKind::Igbt,
            "vext" => EmtKind::Vext,
            "iext" => EmtKind::Iext,
            "line" => EmtKind::Line,
            "mov" => EmtKind::Mov,
            "nlind" => EmtKind::Nlind,
            _ => return None,
        })
    }

    /// Allowed node counts.
    pub(super) fn node_counts(self) -> &'static [usize] {
        match self {
            EmtKind::Vsrc3 => &[4],
            EmtKind::Xfmr => &[4, 6],
            EmtKind::Xfmr3 => &[6],
            // 1 to 12 conductors at each end
            EmtKind::Line => &[2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24],
            EmtKind::Breaker
            | EmtKind::Switch
            | EmtKind::Igbt
            | EmtKind::Vext
            | EmtKind::Iext
            | EmtKind::Mov
            | EmtKind::Nlind => &[2],
        }
    }
}

impl Parser<'_> {
    pub(super) fn emt(&mut self, line: &Line) -> Option<ElemStmt> {
        let toks: Vec<&Token> = line.tokens.iter().collect();
        let Some(kt) = toks.get(1) else {
            self.diags.error(
                &line.span,
                "`.emt` needs an element kind (vsrc3, xfmr, xfmr3, breaker, switch, igbt, vext, iext, line, mov, nlind)",
            );
            return None;
        };
        let Some(kind) = EmtKind::from_name(&kt.lower()) else {
            self.diags.error(&kt.span, format!("unknown `.emt` element kind `{}` (vsrc3, xfmr, xfmr3, breaker, switch, igbt, vext, iext, line, mov, nlind)", kt.text));
            return None;
        };
        let Some(nt) = toks.get(2).filter(|t| t.kind == TokKind::Word) else {
            self.diags.error(
                &kt.span,
                format!("`.emt {}` needs an element name", kt.text),
            );
            return None;
        };
        let mut words = Vec::new();
        let mut params: Vec<(Name, Vec<Token>)> = Vec::new();
        let mut k = 3;
        while k < toks.len() {
            let t = toks[k];
            if t.kind == TokKind::Word && toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq) {
                let mut items = Vec::new();
                k += 2;
                if toks.get(k).map(|x| x.kind) == Some(TokKind::LParen) {
                    // a parenthesised list `key=(a b c ...)`, separated by spaces or commas
                    let open = toks[k];
                    k += 1;
                    while let Some(v) = toks
                        .get(k)
                        .filter(|v| matches!(v.kind, TokKind::Word | TokKind::Expr))
                    {
                        items.push((*v).clone());
                        k += 1;
                    }
                    if toks.get(k).map(|x| x.kind) == Some(TokKind::RParen) {
                        k += 1;
                    } else {
                        let at = toks.get(k).map_or(&open.span, |x| &x.span);
                        self.diags
                            .error(at, format!("`{}=(` is not closed by `)`", t.text));
                    }
                } else if let Some(v) = toks
                    .get(k)
                    .filter(|v| matches!(v.kind, TokKind::Word | TokKind::Expr))
                {
                    items.push((*v).clone());
                    k += 1;
                    while let Some(v) = toks.get(k).filter(|v| {
                        v.after_comma && matches!(v.kind, TokKind::Word | TokKind::Expr)
                    }) {
                        items.push((*v).clone());
                        k += 1;
                    }
                } else {
                    self.diags
                        .error(&t.span, format!("`{}=` has no value", t.text));
                }
                if params.iter().any(|(n, _)| n.name == t.lower()) {
                    self.diags
                        .error(&t.span, format!("`{}` given twice", t.text));
                }
                params.push((Self::name(t), items));
                continue;
            }
            if t.kind == TokKind::Word {
                words.push(Self::name(t));
            } else {
                self.diags
                    .error(&t.span, format!("unexpected `{}`", t.text));
            }
            k += 1;
        }
        let counts = kind.node_counts();
        let max = *counts.iter().max().unwrap_or(&0);
        let nn = words.len().min(max);
        if !counts.contains(&nn) {
            self.diags.error(
                &nt.span,
                format!(
                    "`.emt {}` needs {} nodes, got {}",
                    kt.lower(),
                    counts
                        .iter()
                        .map(|c| c.to_string())
                        .collect::<Vec<_>>()
                        .join(" or "),
                    nn
                ),
            );
            return None;
        }
        let flags = words.split_off(nn);
        Some(ElemStmt {
            name: Self::name(nt),
            syn: ElemSyn::Emt {
                kind,
                nodes: words,
                params,
                flags,
            },
        })
    }
}
