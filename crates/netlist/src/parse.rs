//! The parser: logical lines to a spanned syntax tree (statements), with `.include` and `.subckt`
//! blocks resolved into nested statement lists. Errors are collected; parsing goes on.

use crate::diag::{Diagnostics, Span};
use crate::expr::{self, Expr};
use crate::lex::{self, Line, TokKind, Token};
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;

/// A value as written: a number or an expression.
#[derive(Clone, Debug)]
pub enum ValueKind {
    /// A number literal (already scaled).
    Num(f64),
    /// An `{expression}`; `text` is the inside.
    Expr(Expr),
}

/// A value with its position.
#[derive(Clone, Debug)]
pub struct Val {
    /// The value.
    pub kind: ValueKind,
    /// Where it was written (for expressions: the first character inside the braces).
    pub span: Span,
}

/// A name (node, element, model, subcircuit, parameter) lower-cased, with its position.
#[derive(Clone, Debug)]
pub struct Name {
    /// Lower-cased.
    pub name: String,
    /// Where.
    pub span: Span,
}

/// A source waveform as written (defaults filled in by the elaborator, which knows `.tran`).
#[derive(Clone, Debug)]
pub enum WaveSyn {
    /// `DC v` or `v`.
    Dc(Val),
    /// `SIN(...)` arguments.
    Sin(Vec<Val>),
    /// `PULSE(...)` arguments.
    Pulse(Vec<Val>),
    /// `PWL(...)` arguments and `r=`.
    Pwl(Vec<Val>, Option<Val>),
}

/// The kinds of `.emt` elements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EmtKind {
    /// `.emt vsrc3`
    Vsrc3,
    /// `.emt xfmr`
    Xfmr,
    /// `.emt xfmr3`
    Xfmr3,
    /// `.emt breaker`
    Breaker,
    /// `.emt switch` (gate-controlled by a Rust controller)
    Switch,
    /// `.emt igbt`
    Igbt,
    /// `.emt vext`
    Vext,
    /// `.emt iext`
    Iext,
}

impl EmtKind {
    fn from_name(s: &str) -> Option<EmtKind> {
        Some(match s {
            "vsrc3" => EmtKind::Vsrc3,
            "xfmr" => EmtKind::Xfmr,
            "xfmr3" => EmtKind::Xfmr3,
            "breaker" => EmtKind::Breaker,
            "switch" => EmtKind::Switch,
            "igbt" => EmtKind::Igbt,
            "vext" => EmtKind::Vext,
            "iext" => EmtKind::Iext,
            _ => return None,
        })
    }

    /// Allowed node counts.
    fn node_counts(self) -> &'static [usize] {
        match self {
            EmtKind::Vsrc3 => &[4],
            EmtKind::Xfmr => &[4, 6],
            EmtKind::Xfmr3 => &[6],
            EmtKind::Breaker | EmtKind::Switch | EmtKind::Igbt | EmtKind::Vext | EmtKind::Iext => {
                &[2]
            }
        }
    }
}

/// The element kinds as written.
#[derive(Clone, Debug)]
pub enum ElemSyn {
    /// `R n1 n2 value`
    R([Name; 2], Val),
    /// `L n1 n2 value [IC=]`
    L([Name; 2], Val, Option<Val>),
    /// `C n1 n2 value [IC=]`
    C([Name; 2], Val, Option<Val>),
    /// `K L1 L2 k`
    K(Name, Name, Val),
    /// `V n+ n- waveform`
    V([Name; 2], WaveSyn),
    /// `I n+ n- waveform`
    I([Name; 2], WaveSyn),
    /// `S n1 n2 nc+ nc- model [ON|OFF]`
    S([Name; 4], Name, bool),
    /// `D anode cathode model`
    D([Name; 2], Name),
    /// `X nodes... subckt params`
    X(Vec<Name>, Name, Vec<(Name, Val)>),
    /// `.emt KIND NAME nodes... key=list... flags...`
    Emt {
        kind: EmtKind,
        nodes: Vec<Name>,
        params: Vec<(Name, Vec<Token>)>,
        flags: Vec<Name>,
    },
}

/// An element statement.
#[derive(Clone, Debug)]
pub struct ElemStmt {
    /// The element name, lower-cased (with its letter).
    pub name: Name,
    /// What it is.
    pub syn: ElemSyn,
}

/// A `.subckt` definition.
#[derive(Clone, Debug)]
pub struct Subckt {
    /// Its name.
    pub name: Name,
    /// Port node names.
    pub ports: Vec<Name>,
    /// Parameter defaults.
    pub params: Vec<(Name, Val)>,
    /// The body.
    pub body: Vec<Stmt>,
}

/// Model types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelType {
    /// Voltage-controlled switch.
    Sw,
    /// Diode.
    D,
}

/// A `.model` card.
#[derive(Clone, Debug)]
pub struct ModelSyn {
    /// Model name.
    pub name: Name,
    /// Type.
    pub mtype: ModelType,
    /// Parameters, names lower-cased.
    pub params: Vec<(Name, Val)>,
}

/// `.tran` as written.
#[derive(Clone, Debug)]
pub struct TranSyn {
    /// Where.
    pub span: Span,
    /// TSTEP, TSTOP, TSTART, TMAX.
    pub vals: Vec<Val>,
    /// `UIC` given.
    pub uic: bool,
}

/// What a probe measures.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ProbeWhat {
    /// `v(a)` or `v(a,b)`.
    V(String, Option<String>),
    /// `i(name)`.
    I(String),
}

/// A probe request as written.
#[derive(Clone, Debug)]
pub struct ProbeSyn {
    /// The label (the text as written, lower-cased).
    pub label: String,
    /// The measurement.
    pub what: ProbeWhat,
    /// Where.
    pub span: Span,
}

/// A statement.
#[derive(Clone, Debug)]
pub enum Stmt {
    /// An element.
    Elem(Box<ElemStmt>),
    /// `.param` definitions.
    Param(Vec<(Name, Val)>),
    /// A subcircuit definition.
    Subckt(Rc<Subckt>),
    /// A model.
    Model(Rc<ModelSyn>),
    /// `.tran`.
    Tran(TranSyn),
    /// `.save`/`.probe`/`.print`; `None` entries mean `all`.
    Save(Vec<ProbeSyn>, Option<Span>),
    /// `.if (cond) ... [.elseif (cond) ...]... [.else ...] .endif` (ngspice): the branches in order, each
    /// with its condition (`None` for `.else`); the first whose condition is non-zero is elaborated.
    If(Vec<(Option<Val>, Vec<Stmt>)>),
}

/// A parsed file tree.
#[derive(Debug, Default)]
pub struct Parsed {
    /// The title line.
    pub title: String,
    /// The top-level statements (includes spliced in).
    pub stmts: Vec<Stmt>,
}

/// Parse a probe expression `v(a)`, `v(a,b)`, `i(x)` (case-insensitive; whitespace allowed).
pub fn parse_probe(s: &str) -> Result<ProbeWhat, String> {
    let t: String = s
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect::<String>()
        .to_ascii_lowercase();
    let bad = || format!("bad probe `{s}`: expected v(node), v(node1,node2) or i(element)");
    let (kind, rest) = t.split_at(t.find('(').ok_or_else(bad)?);
    let inner = rest
        .strip_prefix('(')
        .and_then(|r| r.strip_suffix(')'))
        .ok_or_else(bad)?;
    let args: Vec<&str> = inner.split(',').collect();
    if args
        .iter()
        .any(|a| a.is_empty() || a.contains('(') || a.contains(')'))
    {
        return Err(bad());
    }
    match (kind, args.len()) {
        ("v", 1) => Ok(ProbeWhat::V(args[0].into(), None)),
        ("v", 2) => Ok(ProbeWhat::V(args[0].into(), Some(args[1].into()))),
        ("i", 1) => Ok(ProbeWhat::I(args[0].into())),
        _ => Err(bad()),
    }
}

/// File access for the parser (the real file system, or a map in tests).
pub trait Files {
    /// Read a file's text.
    fn read(&self, path: &Path) -> std::io::Result<String>;
    /// A canonical key for recursion detection.
    fn canonical(&self, path: &Path) -> PathBuf;
}

/// The real file system.
pub struct RealFiles;

impl Files for RealFiles {
    fn read(&self, path: &Path) -> std::io::Result<String> {
        std::fs::read_to_string(path)
    }
    fn canonical(&self, path: &Path) -> PathBuf {
        path.canonicalize().unwrap_or_else(|_| path.to_path_buf())
    }
}

/// The parser state.
pub struct Parser<'a> {
    files: &'a dyn Files,
    diags: &'a mut Diagnostics,
    stack: Vec<PathBuf>,
    /// Depth of `.if` blocks being read (a block returns at `.elseif`/`.else`/`.endif` when > 0).
    if_depth: usize,
}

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
    "temp",
    "tnom",
    "maxord",
    "noacct",
    "nopage",
    "acct",
    "interp",
    "keepopinfo",
    "savecurrents",
];

impl<'a> Parser<'a> {
    /// A parser reading through `files` and reporting into `diags`.
    pub fn new(files: &'a dyn Files, diags: &'a mut Diagnostics) -> Self {
        Parser {
            files,
            diags,
            stack: Vec::new(),
            if_depth: 0,
        }
    }

    /// Parse the top file from its text.
    pub fn parse_top(&mut self, path: &Path, text: &str) -> Parsed {
        let file: Arc<str> = Arc::from(path.display().to_string());
        self.stack.push(self.files.canonical(path));
        let lexed = lex::lex(&file, text, true, self.diags);
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut i = 0;
        let stmts = self.block(&lexed.lines, &mut i, None, &dir);
        self.stack.pop();
        Parsed {
            title: lexed.title.unwrap_or_default(),
            stmts,
        }
    }

    fn include(&mut self, line: &Line, dir: &Path, out: &mut Vec<Stmt>) {
        let Some(t) = line.tokens.get(1) else {
            self.diags.error(&line.span, "`.include` needs a file name");
            return;
        };
        let path = dir.join(&t.text);
        let canon = self.files.canonical(&path);
        if self.stack.contains(&canon) {
            self.diags
                .error(&t.span, format!("recursive include of `{}`", t.text));
            return;
        }
        let text = match self.files.read(&path) {
            Ok(s) => s,
            Err(e) => {
                self.diags.error(
                    &t.span,
                    format!("cannot read include file `{}`: {e}", path.display()),
                );
                return;
            }
        };
        let file: Arc<str> = Arc::from(path.display().to_string());
        self.stack.push(canon);
        let lexed = lex::lex(&file, &text, false, self.diags);
        let sub = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut i = 0;
        let stmts = self.block(&lexed.lines, &mut i, None, &sub);
        out.extend(stmts);
        self.stack.pop();
    }

    /// Parse lines from `*i` until the end, or `.ends` when inside the subcircuit `sub`.
    fn block(
        &mut self,
        lines: &[Line],
        i: &mut usize,
        sub: Option<&Name>,
        dir: &Path,
    ) -> Vec<Stmt> {
        let mut out = Vec::new();
        while *i < lines.len() {
            let line = &lines[*i];
            *i += 1;
            let first = &line.tokens[0];
            let kw = first.lower();
            if kw.starts_with('.') {
                if self.if_depth > 0 {
                    match kw.as_str() {
                        ".elseif" | ".else" | ".endif" => {
                            *i -= 1; // the caller reads the terminator
                            return out;
                        }
                        ".param" | ".subckt" | ".model" | ".include" | ".inc" | ".tran"
                        | ".save" | ".probe" | ".print" | ".plot" | ".ends" => {
                            self.diags.error(
                                &first.span,
                                format!(
                                    "`{kw}` inside `.if` is not supported by emt (only elements, \
                                     instances, `.emt` lines and nested `.if` blocks)"
                                ),
                            );
                            if kw == ".subckt" {
                                // consume the body so that its `.ends` is not reported again
                                let depth = std::mem::replace(&mut self.if_depth, 0);
                                let _ = self.subckt(lines, i, line, dir);
                                self.if_depth = depth;
                            }
                            continue;
                        }
                        _ => {}
                    }
                }
                match kw.as_str() {
                    ".if" => {
                        if let Some(st) = self.conditional(lines, i, line, dir) {
                            out.push(st);
                        }
                    }
                    ".elseif" | ".else" | ".endif" => self
                        .diags
                        .error(&first.span, format!("`{kw}` without `.if`")),
                    ".ends" => {
                        match sub {
                            None => self.diags.error(&first.span, "`.ends` without `.subckt`"),
                            Some(n) => {
                                if let Some(t) = line.tokens.get(1) {
                                    if t.lower() != n.name {
                                        self.diags.error(
                                            &t.span,
                                            format!(
                                                "`.ends {}` closes subcircuit `{}`",
                                                t.text, n.name
                                            ),
                                        );
                                    }
                                }
                                return out;
                            }
                        }
                        continue;
                    }
                    ".subckt" => {
                        if let Some(s) = self.subckt(lines, i, line, dir) {
                            out.push(Stmt::Subckt(Rc::new(s)));
                        }
                    }
                    ".include" | ".inc" => self.include(line, dir, &mut out),
                    ".param" => out.push(Stmt::Param(self.assignments(line, 1, true))),
                    ".model" => {
                        if let Some(m) = self.model(line) {
                            out.push(Stmt::Model(Rc::new(m)));
                        }
                    }
                    ".tran" => out.push(Stmt::Tran(self.tran(line))),
                    ".save" | ".probe" | ".print" | ".plot" => {
                        let (p, all) = self.probes(line);
                        out.push(Stmt::Save(p, all));
                    }
                    ".options" | ".option" | ".opt" => self.options(line),
                    ".emt" => {
                        if let Some(e) = self.emt(line) {
                            out.push(Stmt::Elem(Box::new(e)));
                        }
                    }
                    ".op" | ".ac" | ".dc" | ".four" | ".fourier" | ".meas" | ".measure"
                    | ".temp" | ".width" => self.diags.warning(
                        &first.span,
                        format!("`{kw}` is not supported by emt and is ignored"),
                    ),
                    ".endc" => self.diags.error(&first.span, "`.endc` without `.control`"),
                    _ => self.diags.error(
                        &first.span,
                        format!("unknown or unsupported directive `{}`", first.text),
                    ),
                }
                continue;
            }
            if let Some(e) = self.element(line) {
                out.push(Stmt::Elem(Box::new(e)));
            }
        }
        if let Some(n) = sub {
            self.diags
                .error(&n.span, format!("subcircuit `{}` has no `.ends`", n.name));
        }
        out
    }

    /// The condition of a `.if`/`.elseif` line: the rest of the line as an expression (`(a == 1)`,
    /// `{a == 1}` or bare).
    fn condition(&mut self, line: &Line) -> Option<Val> {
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

    /// A `.if` block whose `.if` line is `line` (already consumed), up to and including its `.endif`.
    fn conditional(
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

    fn name(t: &Token) -> Name {
        Name {
            name: t.lower(),
            span: t.span.clone(),
        }
    }

    /// A value token (number or expression); reports and returns `None` otherwise.
    fn value(&mut self, t: &Token) -> Option<Val> {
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

    fn expr_val(&mut self, text: &str, span: &Span) -> Option<Val> {
        match expr::parse(text) {
            Ok(e) => Some(Val {
                kind: ValueKind::Expr(e),
                span: span.clone(),
            }),
            Err(e) => {
                let col = text[..e.offset.min(text.len())].chars().count();
                self.diags.error(
                    &span.shifted(col),
                    format!("in expression `{text}`: {}", e.message),
                );
                None
            }
        }
    }

    fn is_value(t: &Token) -> bool {
        t.kind == TokKind::Expr
            || (t.kind == TokKind::Word && lex::number_prefix(&t.text).is_some())
    }

    /// `name=value` pairs from token `from` on. With `bare_expr`, a value may be an unbraced expression
    /// spanning tokens up to the next `name =`.
    fn assignments(&mut self, line: &Line, from: usize, bare_expr: bool) -> Vec<(Name, Val)> {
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
            // the value runs to the next `word =`
            while i < toks.len()
                && !(toks[i].kind == TokKind::Word
                    && toks.get(i + 1).map(|x| x.kind) == Some(TokKind::Eq))
            {
                i += 1;
            }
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

    fn subckt(&mut self, lines: &[Line], i: &mut usize, line: &Line, dir: &Path) -> Option<Subckt> {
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
        let body = self.block(lines, i, Some(&name), dir);
        Some(Subckt {
            name,
            ports,
            params,
            body,
        })
    }

    fn model(&mut self, line: &Line) -> Option<ModelSyn> {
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
            _ => {
                self.diags.error(
                    &ty.span,
                    format!("model type `{}` is not supported (SW and D are)", ty.text),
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

    fn tran(&mut self, line: &Line) -> TranSyn {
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

    fn probes(&mut self, line: &Line) -> (Vec<ProbeSyn>, Option<Span>) {
        let toks = &line.tokens;
        let mut out = Vec::new();
        let mut all = None;
        let mut k = 1;
        if toks.get(1).is_some_and(|t| t.is_word("tran")) {
            k = 2;
        }
        while k < toks.len() {
            let t = &toks[k];
            if t.is_word("all") {
                all = Some(t.span.clone());
                k += 1;
                continue;
            }
            if t.kind == TokKind::Word && toks.get(k + 1).map(|x| x.kind) == Some(TokKind::LParen) {
                let close = (k + 2..toks.len()).find(|&j| toks[j].kind == TokKind::RParen);
                let Some(close) = close else {
                    self.diags
                        .error(&t.span, format!("probe `{}(` has no `)`", t.text));
                    return (out, all);
                };
                let text = line.text[t.range.0..toks[close].range.1].to_string();
                match parse_probe(&text) {
                    Ok(what) => out.push(ProbeSyn {
                        label: text.to_ascii_lowercase(),
                        what,
                        span: t.span.clone(),
                    }),
                    Err(e) => self.diags.error(&t.span, e),
                }
                k = close + 1;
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
        (out, all)
    }

    fn options(&mut self, line: &Line) {
        let toks = &line.tokens;
        let mut k = 1;
        while k < toks.len() {
            let t = &toks[k];
            if t.kind == TokKind::Word {
                let key = t.lower();
                if !KNOWN_OPTIONS.contains(&key.as_str()) {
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
    }

    fn nodes<const N: usize>(&mut self, toks: &[&Token], name: &Token) -> Option<[Name; N]> {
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

    fn element(&mut self, line: &Line) -> Option<ElemStmt> {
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
            'r' | 'l' | 'c' => {
                let n: [Name; 2] = self.nodes(&toks, first)?;
                // value, possibly `r=value`, then key=value options
                let mut k = 3;
                let mut val = None;
                let mut ic = None;
                while k < toks.len() {
                    let t = toks[k];
                    if t.kind == TokKind::Word
                        && toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq)
                    {
                        let key = t.lower();
                        let v = toks.get(k + 2).and_then(|v| self.value(v));
                        if toks.get(k + 2).is_none() {
                            self.diags
                                .error(&t.span, format!("`{}=` has no value", t.text));
                        }
                        match key.as_str() {
                            "ic" if letter != 'r' => ic = v,
                            k1 if k1 == letter.to_string() => val = val.or(v),
                            _ => self.diags.warning(
                                &t.span,
                                format!("instance parameter `{}` ignored", t.text),
                            ),
                        }
                        k += 3;
                    } else if val.is_none() {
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
                let Some(val) = val else {
                    self.diags
                        .error(&first.span, format!("`{}` has no value", first.text));
                    return None;
                };
                match letter {
                    'r' => ElemSyn::R(n, val),
                    'l' => ElemSyn::L(n, val, ic),
                    _ => ElemSyn::C(n, val, ic),
                }
            }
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
                ElemSyn::K(Self::name(toks[1]), Self::name(toks[2]), k)
            }
            'v' | 'i' => {
                let n: [Name; 2] = self.nodes(&toks, first)?;
                let w = self.wave(&toks[3..], first)?;
                if letter == 'v' {
                    ElemSyn::V(n, w)
                } else {
                    ElemSyn::I(n, w)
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
                ElemSyn::S(n, Self::name(m), on)
            }
            'd' => {
                let n: [Name; 2] = self.nodes(&toks, first)?;
                let Some(m) = toks.get(3) else {
                    self.diags
                        .error(&first.span, format!("`{}` needs a model name", first.text));
                    return None;
                };
                // area factor, `off`, `key=value` instance parameters: accepted (no EMT meaning)
                let mut k = 4;
                while k < toks.len() {
                    let t = toks[k];
                    if t.kind == TokKind::Word
                        && toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq)
                    {
                        k += 3;
                        continue;
                    }
                    if !(Self::is_value(t) || t.is_word("off")) {
                        self.diags
                            .error(&t.span, format!("unexpected `{}`", t.text));
                    }
                    k += 1;
                }
                ElemSyn::D(n, Self::name(m))
            }
            'x' => {
                // nodes... subckt [params:] a=1 ...
                let mut k = 1;
                let mut words = Vec::new();
                while k < toks.len() {
                    let t = toks[k];
                    if t.is_word("params:") || toks.get(k + 1).map(|x| x.kind) == Some(TokKind::Eq)
                    {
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
                ElemSyn::X(words, sub, params)
            }
            'e' | 'f' | 'g' | 'h' | 'b' | 'j' | 'm' | 'q' | 't' | 'w' | 'u' | 'o' | 'a' | 'y'
            | 'z' | 'p' | 'n' => {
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

    fn wave(&mut self, toks: &[&Token], elem: &Token) -> Option<WaveSyn> {
        let mut k = 0;
        let mut dc = None;
        let mut tran = None;
        let mut ok = true;
        while k < toks.len() {
            let t = toks[k];
            let kw = t.lower();
            if t.kind == TokKind::Word && matches!(kw.as_str(), "sin" | "pulse" | "pwl") {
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
                    _ => (2, usize::MAX),
                };
                if args.len() < lo || args.len() > hi {
                    self.diags.error(
                        &t.span,
                        format!(
                            "`{}` takes {lo} to {} values, got {}",
                            t.text,
                            hi.min(7),
                            args.len()
                        ),
                    );
                    ok = false;
                }
                let mut r = None;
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
                    _ => WaveSyn::Pwl(args, r),
                };
                if tran.is_some() {
                    self.diags
                        .error(&t.span, "a source has only one transient waveform");
                }
                tran = Some(w);
                continue;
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
            (None, None) => {
                self.diags
                    .error(&elem.span, format!("source `{}` has no value", elem.text));
                None
            }
        }
    }

    fn emt(&mut self, line: &Line) -> Option<ElemStmt> {
        let toks: Vec<&Token> = line.tokens.iter().collect();
        let Some(kt) = toks.get(1) else {
            self.diags.error(
                &line.span,
                "`.emt` needs an element kind (vsrc3, xfmr, xfmr3, breaker, switch, igbt, vext, iext)",
            );
            return None;
        };
        let Some(kind) = EmtKind::from_name(&kt.lower()) else {
            self.diags.error(&kt.span, format!("unknown `.emt` element kind `{}` (vsrc3, xfmr, xfmr3, breaker, switch, igbt, vext, iext)", kt.text));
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
                if let Some(v) = toks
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
