//! The lexer: physical lines to logical lines (comments, `+` continuations, `.control` blocks, `.end`)
//! and logical lines to tokens with spans; SPICE numbers with scale suffixes. Knows no statements:
//! what a line means is the parser's.

use crate::diag::{Diagnostics, Span};
use std::sync::Arc;

/// What a token is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum TokKind {
    /// A name, number or keyword (anything not below).
    Word,
    /// `{...}` or `'...'`: an expression; the text is the inside.
    Expr,
    /// `"..."`: a quoted string; the text is the inside.
    Str,
    /// `(`
    LParen,
    /// `)`
    RParen,
    /// `=`
    Eq,
}

/// One token of a logical line.
#[derive(Clone, Debug)]
pub(crate) struct Token {
    /// Kind.
    pub kind: TokKind,
    /// The text as written (inside of braces or quotes for `Expr` and `Str`).
    pub text: String,
    /// Where it starts.
    pub span: Span,
    /// Byte range of the whole token in the logical line's text.
    pub range: (usize, usize),
    /// Whether a comma separated it from the previous token (lists of `.emt` lines).
    pub after_comma: bool,
}

impl Token {
    /// The text lower-cased (names are case-insensitive).
    pub fn lower(&self) -> String {
        self.text.to_ascii_lowercase()
    }

    /// Whether this is a word equal to `kw` ignoring case.
    pub fn is_word(&self, kw: &str) -> bool {
        self.kind == TokKind::Word && self.text.eq_ignore_ascii_case(kw)
    }
}

/// A logical line: a statement with its continuations joined, comments removed.
#[derive(Clone, Debug)]
pub(crate) struct Line {
    /// The joined text (continuations joined by a space).
    pub text: String,
    /// The tokens.
    pub tokens: Vec<Token>,
    /// Where the line starts (its first token).
    pub span: Span,
    /// Pieces of `text`: (byte offset, span of that byte), to map offsets back to positions.
    pieces: Vec<(usize, Span)>,
}

/// A position in a logical line's pieces, moved forward only, so that the spans of all the tokens of
/// a line cost time linear in its length (a line of 10^6 PWL points).
#[derive(Default)]
struct SpanCursor {
    /// Index of the piece holding `pos`.
    piece: usize,
    /// A byte offset of the line's text (a char boundary).
    pos: usize,
    /// Characters from the start of that piece to `pos`.
    chars: usize,
}

impl Line {
    /// The span of byte `offset` of `text`, from `cur`, which is moved to `offset`; offsets asked in
    /// increasing order. The same span as the last piece starting at or before `offset`, shifted by
    /// the characters from that piece's start.
    fn span_at(&self, cur: &mut SpanCursor, offset: usize) -> Span {
        while cur.piece + 1 < self.pieces.len() && self.pieces[cur.piece + 1].0 <= offset {
            cur.piece += 1;
            cur.pos = self.pieces[cur.piece].0;
            cur.chars = 0;
        }
        let end = offset.min(self.text.len());
        if end >= cur.pos {
            cur.chars += self.text[cur.pos..end].chars().count();
            cur.pos = end;
        } else {
            // not in increasing order: count again from the piece's start
            cur.pos = self.pieces[cur.piece].0.min(end);
            cur.chars = self.text[cur.pos..end].chars().count();
            cur.pos = end;
        }
        self.pieces[cur.piece].1.shifted(cur.chars)
    }
}

/// The result of lexing one file.
#[derive(Debug, Default)]
pub(crate) struct Lexed {
    /// The title (first line), when the file has one.
    pub title: Option<String>,
    /// The logical lines.
    pub lines: Vec<Line>,
}

/// Strip a trailing comment (`;` anywhere, `$` followed by a space, a tab or the end) outside braces
/// and quotes.
fn strip_comment(s: &str) -> &str {
    let b = s.as_bytes();
    let mut depth = 0i32;
    let mut quote = false;
    for (i, &c) in b.iter().enumerate() {
        match c {
            b'"' => quote = !quote,
            b'{' if !quote => depth += 1,
            b'}' if !quote => depth -= 1,
            b';' if !quote && depth <= 0 => return &s[..i],
            b'$' if !quote && depth <= 0 => {
                let next = b.get(i + 1).copied();
                if matches!(next, None | Some(b' ') | Some(b'\t')) {
                    return &s[..i];
                }
            }
            _ => {}
        }
    }
    s
}

/// Lex a file's text. `has_title` is true for the top file (its first line is the title).
pub(crate) fn lex(file: &Arc<str>, text: &str, has_title: bool, diags: &mut Diagnostics) -> Lexed {
    let mut out = Lexed::default();
    // (text, pieces) of logical lines before tokenising.
    let mut raw: Vec<(String, Vec<(usize, Span)>)> = Vec::new();
    let mut control: Option<Span> = None;
    // the first `tran` command of a `.control` block: (as a `.tran` line, its position)
    let mut control_tran: Option<(String, Span)> = None;
    for (idx, phys) in text.lines().enumerate() {
        let lineno = idx as u32 + 1;
        let phys = phys.strip_suffix('\r').unwrap_or(phys);
        if idx == 0 && has_title {
            out.title = Some(phys.trim().to_string());
            continue;
        }
        let lead = phys.len() - phys.trim_start().len();
        let col0 = phys[..lead].chars().count() as u32 + 1;
        let trimmed = phys.trim();
        let lower = trimmed.to_ascii_lowercase();
        let first_word = lower.split_whitespace().next().unwrap_or("");
        if let Some(start) = &control {
            if first_word == ".endc" {
                diags.note(start, "`.control` block skipped (ngspice script)");
                control = None;
            } else if first_word == "tran" && has_title && control_tran.is_none() {
                // ngspice runs it; used as the `.tran` line when the netlist has none
                let body = strip_comment(trimmed).trim_end();
                let sp = Span::new(file, lineno, col0.saturating_sub(1).max(1));
                control_tran = Some((format!(".{body}"), sp));
            }
            continue;
        }
        if first_word == ".control" {
            control = Some(Span::new(file, lineno, col0));
            continue;
        }
        if trimmed.is_empty() || trimmed.starts_with('*') {
            continue;
        }
        if trimmed.starts_with([
            '=', '[', ']', '?', '(', ')', '&', '%', '$', '"', '!', ':', ',', ';', '\u{c}',
        ]) {
            // ngspice replaces such a line with a comment, with a warning
            diags.warning(
                &Span::new(file, lineno, col0),
                format!(
                    "line starting with `{}` read as a comment (as ngspice does)",
                    trimmed.chars().next().unwrap_or(' ')
                ),
            );
            continue;
        }
        if first_word == ".end" {
            break;
        }
        let body = strip_comment(trimmed);
        if body.trim().is_empty() {
            continue;
        }
        if let Some(rest) = body.strip_prefix('+') {
            let sp = Span::new(file, lineno, col0 + 1);
            match raw.last_mut() {
                Some((t, pieces)) => {
                    t.push(' ');
                    pieces.push((t.len(), sp));
                    t.push_str(rest);
                }
                None => diags.error(
                    &Span::new(file, lineno, col0),
                    "continuation line `+` with no line to continue",
                ),
            }
            continue;
        }
        raw.push((body.to_string(), vec![(0, Span::new(file, lineno, col0))]));
    }
    if let Some(start) = control {
        diags.error(&start, "`.control` block without `.endc`");
    }
    if let Some((text, sp)) = control_tran {
        let has_tran = raw.iter().any(|(t, _)| {
            let w = t.split_whitespace().next().unwrap_or("");
            w.eq_ignore_ascii_case(".tran")
        });
        if !has_tran {
            diags.note(
                &sp,
                "the `tran` command of the `.control` block is the transient analysis (the netlist has no `.tran` line)",
            );
            raw.push((text, vec![(0, sp)]));
        }
    }
    for (text, pieces) in raw {
        let mut line = Line {
            text,
            tokens: Vec::new(),
            span: pieces[0].1.clone(),
            pieces,
        };
        line.tokens = tokenize(&line, diags);
        if let Some(t) = line.tokens.first() {
            line.span = t.span.clone();
        }
        if !line.tokens.is_empty() {
            out.lines.push(line);
        }
    }
    out
}

fn tokenize(line: &Line, diags: &mut Diagnostics) -> Vec<Token> {
    let s = line.text.as_str();
    let b = s.as_bytes();
    let mut toks = Vec::new();
    let mut i = 0;
    let mut comma = false;
    let mut cur = SpanCursor::default();
    while i < b.len() {
        let c = b[i];
        let start = i;
        let (kind, text, end) = match c {
            b' ' | b'\t' => {
                i += 1;
                continue;
            }
            b',' => {
                comma = true;
                i += 1;
                continue;
            }
            b'(' => (TokKind::LParen, "(".to_string(), i + 1),
            b')' => (TokKind::RParen, ")".to_string(), i + 1),
            b'=' => (TokKind::Eq, "=".to_string(), i + 1),
            b'{' => {
                let mut depth = 0;
                let mut j = i;
                while j < b.len() {
                    match b[j] {
                        b'{' => depth += 1,
                        b'}' => {
                            depth -= 1;
                            if depth == 0 {
                                break;
                            }
                        }
                        _ => {}
                    }
                    j += 1;
                }
                if j >= b.len() {
                    diags.error(
                        &line.span_at(&mut cur, i),
                        format!("unterminated expression `{}`", &s[i..]),
                    );
                    (TokKind::Expr, s[i + 1..].to_string(), b.len())
                } else {
                    (TokKind::Expr, s[i + 1..j].to_string(), j + 1)
                }
            }
            b'\'' | b'"' => {
                let kind = if c == b'"' {
                    TokKind::Str
                } else {
                    TokKind::Expr
                };
                match s[i + 1..].find(c as char) {
                    Some(k) => (kind, s[i + 1..i + 1 + k].to_string(), i + 2 + k),
                    None => {
                        diags.error(
                            &line.span_at(&mut cur, i),
                            format!("unterminated quote `{}`", &s[i..]),
                        );
                        (kind, s[i + 1..].to_string(), b.len())
                    }
                }
            }
            _ => {
                let mut j = i;
                while j < b.len()
                    && !matches!(b[j], b' ' | b'\t' | b',' | b'(' | b')' | b'=' | b'{' | b'"')
                {
                    j += 1;
                }
                (TokKind::Word, s[i..j].to_string(), j)
            }
        };
        toks.push(Token {
            kind,
            text,
            span: line.span_at(&mut cur, start),
            range: (start, end),
            after_comma: comma,
        });
        comma = false;
        i = end;
    }
    toks
}

/// Parse a SPICE number: decimal literal, optional exponent, optional scale suffix
/// (f p n u m k meg g t mil, any case), then any letters (units), which are ignored.
/// Returns `None` when the text is not a number.
pub fn parse_number(s: &str) -> Option<f64> {
    let (v, rest) = number_prefix(s)?;
    if rest.is_empty() {
        Some(v)
    } else {
        None
    }
}

/// Parse the longest SPICE number at the start of `s` (suffix and unit letters included) and return the
/// value and the rest of the text (which starts with a non-letter).
pub(crate) fn number_prefix(s: &str) -> Option<(f64, &str)> {
    let b = s.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    let digits_start = i;
    while i < b.len() && b[i].is_ascii_digit() {
        i += 1;
    }
    let mut ndig = i - digits_start;
    if i < b.len() && b[i] == b'.' {
        i += 1;
        let f0 = i;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        ndig += i - f0;
    }
    if ndig == 0 {
        return None;
    }
    // exponent: e[+-]digits (only when digits follow, else `e` is a unit letter)
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        let e0 = j;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        if j > e0 {
            i = j;
        }
    }
    let lit = &s[..i];
    let rest = &s[i..];
    let lower = rest.to_ascii_lowercase();
    // scale as a power of ten, applied in the decimal literal so that `10u` is exactly the double 1e-5
    // the micro sign (U+00B5) or Greek mu (U+03BC), as ngspice reads them
    let micro = rest
        .strip_prefix('\u{b5}')
        .or_else(|| rest.strip_prefix('\u{3bc}'));
    let (pow10, mil) = if micro.is_some() {
        (-6, false)
    } else if lower.starts_with("meg") {
        (6, false)
    } else if lower.starts_with("mil") {
        (0, true)
    } else {
        match lower.as_bytes().first() {
            Some(b'f') => (-15, false),
            Some(b'p') => (-12, false),
            Some(b'n') => (-9, false),
            Some(b'u') => (-6, false),
            Some(b'm') => (-3, false),
            Some(b'k') => (3, false),
            Some(b'g') => (9, false),
            Some(b't') => (12, false),
            _ => (0, false),
        }
    };
    let (base, exp) = match lit.find(['e', 'E']) {
        Some(k) => (&lit[..k], lit[k + 1..].parse::<i32>().ok()?),
        None => (lit, 0),
    };
    let mut value: f64 = format!("{base}e{}", exp + pow10).parse().ok()?;
    if mil {
        value *= 25.4e-6;
    }
    let rest = micro.unwrap_or(rest);
    let letters = rest.bytes().take_while(|c| c.is_ascii_alphabetic()).count();
    Some((value, &rest[letters..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1e-300)
    }

    #[test]
    fn numbers_and_suffixes() {
        let cases = [
            ("1", 1.0),
            ("-2.5", -2.5),
            ("+.5", 0.5),
            ("1e3", 1e3),
            ("1E-3", 1e-3),
            ("10uF", 10e-6),
            ("2\u{b5}", 2e-6),
            ("20\u{3bc}F", 20e-6),
            ("1kOhm", 1e3),
            ("1mH", 1e-3),
            ("1M", 1e-3),
            ("2.5MEG", 2.5e6),
            ("2.5megohm", 2.5e6),
            ("3mil", 3.0 * 25.4e-6),
            ("4f", 4e-15),
            ("4p", 4e-12),
            ("4n", 4e-9),
            ("4g", 4e9),
            ("4T", 4e12),
            ("1e3k", 1e6),
            ("5V", 5.0),
            ("5e", 5.0),
            ("11k", 11e3),
        ];
        for (s, v) in cases {
            let got = parse_number(s).unwrap_or_else(|| panic!("{s} not parsed"));
            assert!(close(got, v), "{s}: {got} != {v}");
        }
        for bad in ["", "x5", "1.2.3", "k", ".", "-", "1k5", "1e3.4", "--1"] {
            assert!(parse_number(bad).is_none(), "{bad} parsed");
        }
    }

    fn lx(text: &str) -> (Lexed, Diagnostics) {
        let mut d = Diagnostics::default();
        let f: Arc<str> = Arc::from("t.cir");
        let l = lex(&f, text, true, &mut d);
        (l, d)
    }

    #[test]
    fn title_comments_continuations() {
        let (l, d) = lx("R1 a b 1 title only\n* comment\nR1 a b 1k ; trailing\n+ tc=0 $ more\n\n  C1 x 0 1u $\n");
        assert!(!d.has_errors());
        assert_eq!(l.title.as_deref(), Some("R1 a b 1 title only"));
        assert_eq!(l.lines.len(), 2);
        let t: Vec<_> = l.lines[0].tokens.iter().map(|t| t.text.as_str()).collect();
        assert_eq!(t, ["R1", "a", "b", "1k", "tc", "=", "0"]);
        // continuation token span points at line 4
        assert_eq!(l.lines[0].tokens[4].span.line, 4);
        assert_eq!(l.lines[0].tokens[4].span.col, 3);
        assert_eq!(l.lines[1].tokens[0].span.col, 3);
        assert_eq!(l.lines[1].tokens[0].span.line, 6);
    }

    #[test]
    fn braces_parens_commas_and_end() {
        let (l, d) = lx("t\nV1 a 0 SIN(0 {max(a, b)} 50)\n.emt x t=1,2\n.end\nR9 bad\n");
        assert!(!d.has_errors());
        assert_eq!(l.lines.len(), 2);
        let toks = &l.lines[0].tokens;
        assert_eq!(toks[3].kind, TokKind::Word);
        assert_eq!(toks[4].kind, TokKind::LParen);
        assert_eq!(toks[6].kind, TokKind::Expr);
        assert_eq!(toks[6].text, "max(a, b)");
        assert_eq!(toks[6].span.col, 14);
        let e = &l.lines[1].tokens;
        assert!(e[5].after_comma && !e[4].after_comma);
    }

    #[test]
    fn control_tran_is_the_tran_line_when_there_is_none() {
        let (l, d) = lx("t\nR1 a 0 1\n.control\n  tran 1us 10ms ; go\nplot v(a)\n.endc\n");
        assert_eq!(l.lines.last().unwrap().text, ".tran 1us 10ms");
        assert!(d.items.iter().any(|i| i.message.contains("`tran` command")));
        let (l, _) = lx("t\n.tran 1u 1m\n.control\ntran 1us 10ms\n.endc\n");
        assert_eq!(l.lines.len(), 1);
        assert_eq!(l.lines[0].text, ".tran 1u 1m");
    }

    #[test]
    fn lines_with_unusual_leading_characters_are_comments() {
        let (l, d) = lx("t\nR1 a 0 1\n:\n, x\nR2 a 0 1\n");
        assert_eq!(l.lines.len(), 2);
        assert_eq!(d.items.len(), 2);
        assert!(d.items[0].message.contains("read as a comment"));
    }

    #[test]
    fn control_blocks_skipped_with_note() {
        let (l, d) = lx("t\nR1 a 0 1\n.control\nrun\nwrdata x v(a)\n.endc\nR2 a 0 1\n");
        assert_eq!(l.lines.len(), 2);
        assert_eq!(d.items.len(), 1);
        assert!(d.items[0].message.contains(".control"));
        let (_, d) = lx("t\n.control\nrun\n");
        assert!(d.has_errors());
    }

    #[test]
    fn errors_for_orphan_continuation_and_unterminated() {
        let (_, d) = lx("t\n+ a b\nR1 a b {1+2\n");
        let e: Vec<_> = d.errors().collect();
        assert_eq!(e.len(), 2);
        assert_eq!(e[0].span.line, 2);
        assert_eq!((e[1].span.line, e[1].span.col), (3, 8));
    }
}
