//! The parser: logical lines to a spanned syntax tree (statements), with `.include` and `.subckt`
//! blocks resolved into nested statement lists. Errors are collected; parsing goes on. This module
//! holds the parser state, the file access and the line dispatcher; it evaluates no values.

mod blocks;
mod dot;
mod element;
mod emt;
mod func;
mod meas;
mod probe;
mod probe_expr;
mod syntax;
mod value;

pub(crate) use meas::MeasKindSyn;
pub use probe::{parse_probe, ProbeWhat};
pub use probe_expr::{ExprOp, ProbeExpr, ProbeFn};
pub(crate) use syntax::*;

use crate::diag::Diagnostics;
use crate::lex::{self, Line};
use crate::limits::{MAX_FILE_BYTES, MAX_INCLUDES, MAX_NESTING};
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;

/// File access for the parser (the real file system, or a map in tests).
pub trait Files {
    /// Read a file's text.
    fn read(&self, path: &Path) -> std::io::Result<String>;
    /// A canonical key for recursion detection.
    fn canonical(&self, path: &Path) -> PathBuf;
}

/// The real file system.
pub(crate) struct RealFiles;

impl Files for RealFiles {
    fn read(&self, path: &Path) -> std::io::Result<String> {
        read_limited(path)
    }
    fn canonical(&self, path: &Path) -> PathBuf {
        path.canonicalize().unwrap_or_else(|_| path.to_path_buf())
    }
}

/// Read a file as text, refusing one longer than [`MAX_FILE_BYTES`] while reading (an endless file
/// such as `/dev/zero` fails after that many bytes, not when memory runs out).
pub(crate) fn read_limited(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    let f = std::fs::File::open(path)?;
    let too_big = || {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("file larger than limit MAX_FILE_BYTES = {MAX_FILE_BYTES} bytes (256 MiB)"),
        )
    };
    if f.metadata()
        .is_ok_and(|m| m.is_file() && m.len() > MAX_FILE_BYTES)
    {
        return Err(too_big());
    }
    let mut buf = Vec::new();
    f.take(MAX_FILE_BYTES + 1).read_to_end(&mut buf)?;
    if buf.len() as u64 > MAX_FILE_BYTES {
        return Err(too_big());
    }
    // the same message as `std::fs::read_to_string`
    String::from_utf8(buf).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        )
    })
}

/// The parser state.
pub(crate) struct Parser<'a> {
    /// Where files (the top file's includes) are read from.
    files: &'a dyn Files,
    /// Where errors and warnings go.
    diags: &'a mut Diagnostics,
    /// Canonical keys of the files being read, outermost first (recursive includes are refused).
    stack: Vec<PathBuf>,
    /// Depth of `.if` blocks being read (a block returns at `.elseif`/`.else`/`.endif` when > 0).
    if_depth: usize,
    /// Depth of `.include`, `.subckt` and `.if` nesting being read (bounded by [`MAX_NESTING`]).
    nesting: usize,
    /// Include files read so far (bounded by [`MAX_INCLUDES`]).
    includes: usize,
    /// Probes read so far on `.save`/`.probe`/`.print`/`.plot` lines (bounded by `MAX_PROBES`).
    probes: usize,
    /// The user functions (`.func`) defined so far.
    funcs: crate::func::Funcs,
}

impl<'a> Parser<'a> {
    /// A parser reading through `files` and reporting into `diags`.
    pub fn new(files: &'a dyn Files, diags: &'a mut Diagnostics) -> Self {
        Parser {
            files,
            diags,
            stack: Vec::new(),
            if_depth: 0,
            nesting: 0,
            includes: 0,
            probes: 0,
            funcs: crate::func::Funcs::default(),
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
        if self.includes >= MAX_INCLUDES {
            self.diags.error(
                &t.span,
                format!(
                    "`.include {}`: more than limit MAX_INCLUDES = {MAX_INCLUDES} include files",
                    t.text
                ),
            );
            return;
        }
        if !self.enter(&t.span) {
            return;
        }
        self.includes += 1;
        self.include_file(t, &path, out);
        self.nesting -= 1;
    }

    /// Warn about parameters named like a built-in constant (`pi`): the parameter wins in its scope
    /// (as in ngspice), which was silently the other way round.
    pub(super) fn no_constants(&mut self, list: &[(Name, Val)]) {
        for (n, _) in list {
            if let Some(c) = crate::expr::constant(&n.name) {
                self.diags.warning(
                    &n.span,
                    format!(
                        "parameter `{}` shadows the built-in constant `{}` = {c}: expressions in \
                         its scope use the parameter (as ngspice)",
                        n.name, n.name
                    ),
                );
            }
        }
    }

    /// Enter one level of `.include`/`.subckt`/`.if` nesting; `false` (reported at `at`) beyond
    /// [`MAX_NESTING`]. The caller leaves it (`self.nesting -= 1`) when `true`.
    pub(super) fn enter(&mut self, at: &crate::diag::Span) -> bool {
        if self.nesting >= MAX_NESTING {
            self.diags.error(
                at,
                format!(
                    "`.include`, `.subckt` and `.if` nested deeper than limit MAX_NESTING = \
                     {MAX_NESTING}"
                ),
            );
            return false;
        }
        self.nesting += 1;
        true
    }

    fn include_file(&mut self, t: &lex::Token, path: &Path, out: &mut Vec<Stmt>) {
        let canon = self.files.canonical(path);
        if self.stack.contains(&canon) {
            self.diags
                .error(&t.span, format!("recursive include of `{}`", t.text));
            return;
        }
        let text = match self.files.read(path) {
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
                        ".param" | ".subckt" | ".model" | ".include" | ".inc" | ".tran" | ".ic"
                        | ".save" | ".probe" | ".print" | ".plot" | ".ends" | ".meas"
                        | ".measure" => {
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
                                        // ngspice ignores the name after `.ends`
                                        self.diags.warning(
                                            &t.span,
                                            format!(
                                                "`.ends {}` closes subcircuit `{}` (the name after `.ends` is ignored, as in ngspice)",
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
                    ".param" => {
                        let list = self.assignments(line, 1, true);
                        self.no_constants(&list);
                        out.push(Stmt::Param(list));
                    }
                    ".model" => {
                        if let Some(m) = self.model(line) {
                            out.push(Stmt::Model(Rc::new(m)));
                        }
                    }
                    ".tran" => out.push(Stmt::Tran(self.tran(line))),
                    ".save" | ".probe" | ".print" | ".plot" => {
                        let (probes, all) = self.probes(line);
                        out.push(Stmt::Save { probes, all });
                    }
                    ".meas" | ".measure" => {
                        if let Some(m) = self.meas(line) {
                            out.push(Stmt::Meas(Box::new(m)));
                        }
                    }
                    ".options" | ".option" | ".opt" => out.extend(self.options(line)),
                    ".temp" => out.push(Stmt::Temp {
                        vals: line.tokens[1..]
                            .iter()
                            .filter_map(|t| self.value(t))
                            .collect(),
                        tnom: false,
                        span: first.span.clone(),
                    }),
                    ".func" => self.func(line),
                    ".ic" => out.push(Stmt::Ic(self.ic(line))),
                    ".emt" => {
                        if let Some(e) = self.emt(line) {
                            out.push(Stmt::Elem(Box::new(e)));
                        }
                    }
                    ".op" | ".ac" | ".dc" | ".four" | ".fourier" | ".width" | ".pss" | ".noise"
                    | ".tf" | ".sens" | ".pz" | ".disto" => self.diags.warning(
                        &first.span,
                        format!("`{kw}` is not supported by emt and is ignored"),
                    ),
                    ".endc" => self.diags.error(&first.span, "`.endc` without `.control`"),
                    // ngspice's title line as a directive (KiCad writes it first in the netlists
                    // it exports, which decks then `.include`): a title, nothing to simulate
                    ".title" => {}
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
}
