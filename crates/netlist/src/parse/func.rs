//! `.func name(p1, p2, ...) {body}` (also `'body'`, `= {body}` or a bare body): a user function,
//! known to every expression after its line (`crate::func`).

use super::Parser;
use crate::func::UserFunc;
use crate::lex::{Line, TokKind};

impl Parser<'_> {
    /// A `.func` line: defines the function, or reports what is wrong.
    pub(super) fn func(&mut self, line: &Line) {
        let toks = &line.tokens;
        let Some(nt) = toks.get(1) else {
            self.diags
                .error(&line.span, "`.func` needs a name, parameters and a body");
            return;
        };
        // the text after `.func`: `name(params) [=] body`
        let rest = &line.text[nt.range.0..];
        let (Some(open), Some(close)) = (rest.find('('), rest.find(')')) else {
            self.diags.error(
                &nt.span,
                "`.func` needs `name(p1, p2, ...)` and a body, e.g. `.func f(x) {2*x}`",
            );
            return;
        };
        let name = rest[..open].trim().to_ascii_lowercase();
        let ok_name = |s: &str| {
            s.chars()
                .next()
                .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        };
        if close < open || !ok_name(&name) {
            self.diags.error(
                &nt.span,
                format!("bad `.func` name `{}`", rest[..open].trim()),
            );
            return;
        }
        let mut params = Vec::new();
        for p in rest[open + 1..close].split(',') {
            let p = p.trim().to_ascii_lowercase();
            if !ok_name(&p) || params.contains(&p) {
                self.diags.error(
                    &nt.span,
                    format!("`.func {name}`: bad or repeated parameter name `{p}`"),
                );
                return;
            }
            params.push(p);
        }
        // the body: the token after `)` (an expression in braces or quotes), or the bare rest
        let after = nt.range.0 + close + 1;
        let body_tok = toks
            .iter()
            .find(|t| t.range.0 >= after && t.kind != TokKind::Eq);
        let Some(bt) = body_tok else {
            self.diags
                .error(&nt.span, format!("`.func {name}` has no body"));
            return;
        };
        let (text, span) = if bt.kind == TokKind::Expr {
            (bt.text.clone(), bt.span.shifted(1))
        } else {
            (line.text[bt.range.0..].to_string(), bt.span.clone())
        };
        if Self::is_builtin(&name) {
            self.diags.error(
                &nt.span,
                format!("`.func {name}`: `{name}` is a built-in function"),
            );
            return;
        }
        match crate::expr::parse_with(&text, &self.funcs) {
            Ok(body) => self.funcs.define(name, UserFunc { params, body }),
            Err(e) => {
                let col = text[..e.offset.min(text.len())].chars().count();
                self.diags.error(
                    &span.shifted(col),
                    format!("in `.func {name}` body `{text}`: {}", e.message),
                );
            }
        }
    }

    /// Whether `name` is a built-in function of expressions.
    fn is_builtin(name: &str) -> bool {
        crate::expr::builtin(name) || matches!(name, "if" | "v" | "i")
    }
}
