//! The nested blocks: `.subckt ... .ends` and `.if/.elseif/.else/.endif`, read into nested statement
//! lists. No evaluation: conditions are kept as values for the elaborator.

use super::{Parser, Stmt, Subckt, Val};
use crate::diag::Span;
use crate::lex::{Line, TokKind};
use std::path::Path;

impl Parser<'_> {
    /// The condition of a `.if`/`.elseif` line: the rest of the line as an expression (`(a == 1)`,
    /// `{a == 1}` or bare).
    pub(super) fn condition(&mut self, line: &Line) -> Option<Val> {
        let kw = &line.tokens[0];
        let rest = &line.tokens[1..];
        if rest.is_empty() {
            self.diags
                .error(&kw.span, format!("`{}` needs a condition", kw.text));
            return None;
        }
        if rest.len() == 1 && rest[0].kind == TokKind::Expr {
            return self.expr_val(&rest[0].text, &rest[0].span.shifted(1));
        }
        let (a, b) = (rest[0].range.0, rest[rest.len() - 1].range.1);
        let text = line.text[a..b].to_string();
        self.expr_val(&text, &rest[0].span)
    }

    /// A `.if` block whose `.if` line is `line` (already consumed), up to and including its `.endif`;
    /// beyond the nesting limit the block is reported and skipped.
    pub(super) fn conditional(
        &mut self,
        lines: &[Line],
        i: &mut usize,
        line: &Line,
        dir: &Path,
    ) -> Option<Stmt> {
        if !self.enter(&line.tokens[0].span) {
            skip_block(lines, i, ".if", ".endif");
            return None;
        }
        let r = self.conditional_body(lines, i, line, dir);
        self.nesting -= 1;
        r
    }

    fn conditional_body(
        &mut self,
        lines: &[Line],
        i: &mut usize,
        line: &Line,
        dir: &Path,
    ) -> Option<Stmt> {
        let mut branches = Vec::new();
        let mut cond = self.condition(line);
        let mut ok = cond.is_some();
        let mut is_else = false;
        let mut else_span: Option<Span> = None;
        loop {
            self.if_depth += 1;
            let body = self.block(lines, i, None, dir);
            self.if_depth -= 1;
            branches.push((if is_else { None } else { cond.take() }, body));
            let Some(term) = lines.get(*i) else {
                self.diags
                    .error(&line.tokens[0].span, "`.if` without `.endif`");
                return None;
            };
            *i += 1;
            let t0 = &term.tokens[0];
            match t0.lower().as_str() {
                ".endif" => break,
                ".else" | ".elseif" if is_else => {
                    let first = else_span
                        .as_ref()
                        .map(|s| s.to_string())
                        .unwrap_or_default();
                    self.diags.error(
                        &t0.span,
                        format!("`{}` after `.else` (at {first})", t0.text),
                    );
                    ok = false;
                }
                ".else" => {
                    is_else = true;
                    else_span = Some(t0.span.clone());
                }
                _ => {
                    cond = self.condition(term);
                    ok &= cond.is_some();
                }
            }
        }
        ok.then_some(Stmt::If(branches))
    }

    /// A `.subckt` definition whose first line is `line` (already consumed), up to and including its
    /// `.ends`; beyond the nesting limit the definition is reported and skipped.
    pub(super) fn subckt(
        &mut self,
        lines: &[Line],
        i: &mut usize,
        line: &Line,
        dir: &Path,
    ) -> Option<Subckt> {
        if !self.enter(&line.tokens[0].span) {
            skip_block(lines, i, ".subckt", ".ends");
            return None;
        }
        let r = self.subckt_body(lines, i, line, dir);
        self.nesting -= 1;
        r
    }

    fn subckt_body(
        &mut self,
        lines: &[Line],
        i: &mut usize,
        line: &Line,
        dir: &Path,
    ) -> Option<Subckt> {
        let toks = &line.tokens;
        let Some(nt) = toks.get(1) else {
            self.diags.error(&line.span, "`.subckt` needs a name");
            // still consume the body
            let _ = self.block(lines, i, Some(&Self::name(&toks[0])), dir);
            return None;
        };
        let name = Self::name(nt);
        let mut ports = Vec::new();
        let mut k = 2;
        while k < toks.len() {
            let t = &toks[k];
            if t.is_word("params:") {
                k += 1;
                break;
            }
            if toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq) {
                break;
            }
            if t.kind == TokKind::Word {
                ports.push(Self::name(t));
            } else {
                self.diags.error(
                    &t.span,
                    format!("expected a port node name, found `{}`", t.text),
                );
            }
            k += 1;
        }
        let params = self.assignments(line, k, true);
        self.no_constants(&params);
        let body = self.block(lines, i, Some(&name), dir);
        Some(Subckt {
            name,
            ports,
            params,
            body,
        })
    }
}

/// Skip the lines of a block opened by `open` (already consumed) up to and including its matching
/// `close`, without recursion (nested `open`s counted).
fn skip_block(lines: &[Line], i: &mut usize, open: &str, close: &str) {
    let mut depth = 1usize;
    while let Some(l) = lines.get(*i) {
        *i += 1;
        let kw = l.tokens[0].lower();
        if kw == open {
            depth += 1;
        } else if kw == close {
            depth -= 1;
            if depth == 0 {
                return;
            }
        }
    }
}
