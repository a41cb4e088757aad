//! Tokens to values, names, node lists and `name=value` assignments: the small pieces that every
//! statement parser shares. Reports bad numbers and expressions; evaluates nothing.

use super::{Name, Parser, Val, ValueKind};
use crate::diag::Span;
use crate::expr;
use crate::lex::{self, Line, TokKind, Token};

impl Parser<'_> {
    pub(super) fn name(t: &Token) -> Name {
        Name {
            name: t.lower(),
            span: t.span.clone(),
        }
    }

    /// A value token (number or expression); reports and returns `None` otherwise.
    pub(super) fn value(&mut self, t: &Token) -> Option<Val> {
        match t.kind {
            TokKind::Word => match lex::parse_number(&t.text) {
                Some(v) => Some(Val {
                    kind: ValueKind::Num(v),
                    span: t.span.clone(),
                }),
                None => {
                    self.diags
                        .error(&t.span, format!("bad number `{}`", t.text));
                    None
                }
            },
            TokKind::Expr => self.expr_val(&t.text, &t.span.shifted(1)),
            _ => {
                self.diags
                    .error(&t.span, format!("expected a value, found `{}`", t.text));
                None
            }
        }
    }

    pub(super) fn expr_val(&mut self, text: &str, span: &Span) -> Option<Val> {
        match expr::parse_with(text, &self.funcs) {
            Ok(e) => Some(Val {
                kind: ValueKind::Expr(e),
                span: span.clone(),
            }),
            Err(e) => {
                let col = text[..e.offset.min(text.len())].chars().count();
                self.diags.error(
                    &span.shifted(col),
                    format!("in expression `{}`: {}", shortened(text), e.message),
                );
                None
            }
        }
    }

    pub(super) fn is_value(t: &Token) -> bool {
        t.kind == TokKind::Expr
            || (t.kind == TokKind::Word && lex::number_prefix(&t.text).is_some())
    }

    /// The end of a value starting at `toks[from]`: the index of the next `name =` (a name that
    /// starts with a letter or `_`, the `=` not doubled), else the line's end. The comparisons of
    /// an unbraced expression, `v(a) >= 2.5`, `x != 1`, `a == b`, are no keys.
    pub(super) fn value_end(toks: &[Token], from: usize) -> usize {
        let eq = |j: usize| toks.get(j).map(|x| x.kind) == Some(TokKind::Eq);
        let key_at = |j: usize| {
            toks[j].kind == TokKind::Word
                && toks[j]
                    .text
                    .starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
                && eq(j + 1)
                && !eq(j + 2)
                && !(j > 0 && eq(j - 1))
        };
        (from..toks.len())
            .find(|&j| key_at(j))
            .unwrap_or(toks.len())
    }

    /// `name=value` pairs from token `from` on. With `bare_expr`, a value may be an unbraced expression
    /// spanning tokens up to the next `name =`.
    pub(super) fn assignments(
        &mut self,
        line: &Line,
        from: usize,
        bare_expr: bool,
    ) -> Vec<(Name, Val)> {
        let toks = &line.tokens;
        let mut out = Vec::new();
        let mut i = from;
        while i < toks.len() {
            let t = &toks[i];
            if t.kind != TokKind::Word || toks.get(i + 1).map(|x| x.kind) != Some(TokKind::Eq) {
                self.diags.error(
                    &t.span,
                    format!("expected `name=value`, found `{}`", t.text),
                );
                i += 1;
                continue;
            }
            let name = Self::name(t);
            i += 2;
            let start = i;
            i = Self::value_end(toks, i);
            if start == i {
                self.diags
                    .error(&t.span, format!("`{}=` has no value", t.text));
                continue;
            }
            let single = i - start == 1
                && (toks[start].kind != TokKind::Word
                    || !bare_expr
                    || lex::parse_number(&toks[start].text).is_some());
            let val = if single {
                self.value(&toks[start])
            } else if bare_expr {
                let (a, b) = (toks[start].range.0, toks[i - 1].range.1);
                let text = line.text[a..b].to_string();
                self.expr_val(&text, &toks[start].span)
            } else {
                self.diags.error(
                    &toks[start + 1].span,
                    format!("unexpected `{}`", toks[start + 1].text),
                );
                None
            };
            if let Some(v) = val {
                out.push((name, v));
            }
        }
        out
    }

    pub(super) fn nodes<const N: usize>(
        &mut self,
        toks: &[&Token],
        name: &Token,
    ) -> Option<[Name; N]> {
        if toks.len() < N + 1 {
            self.diags
                .error(&name.span, format!("`{}` needs {N} nodes", name.text));
            return None;
        }
        if let Some(t) = toks[1..=N].iter().find(|t| t.kind != TokKind::Word) {
            self.diags
                .error(&t.span, format!("expected a node name, found `{}`", t.text));
            return None;
        }
        let v: Vec<Name> = toks[1..=N].iter().map(|t| Self::name(t)).collect();
        v.try_into().ok()
    }
}

/// An expression's text for a message: whole when short, else its first 60 characters and `...` (a
/// hostile expression may be megabytes long).
fn shortened(text: &str) -> std::borrow::Cow<'_, str> {
    if text.chars().count() <= 80 {
        return text.into();
    }
    let head: String = text.chars().take(60).collect();
    format!("{head}...").into()
}
