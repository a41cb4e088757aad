//! emt-netlist: SPICE-compatible netlist text to a spanned syntax tree, a validated flat circuit, and
//! `emt-core` builder calls. Diagnostics carry file:line:col; every error of a file is collected.
//! The passes are private modules (`lex`, `expr`, `parse`, `elab`, `lower`); this file holds the
//! entry points (`load*`) and re-exports what other crates use, no pass logic.
//!
//! The language is described in `docs/netlist.md`.

mod diag;
mod elab;
mod error;
mod expr;
mod func;
mod lex;
pub mod limits;
mod lower;
mod parse;
pub mod setup;
pub mod snapshot;
mod step;

pub use diag::{Diagnostic, Severity, Span};
pub use elab::{
    Conn, Element, ElementKind, Meas, MeasExpr, MeasKind, Netlist, PiSections, ProbeReq, Side3,
    Tran, Winding1,
};
pub use error::{NetlistError, ProbeError};
pub use lex::parse_number;
pub use lower::{build, Built, NetlistControl};
pub use parse::{parse_probe, ExprOp, Files, ProbeExpr, ProbeFn, ProbeWhat};
pub use step::{choose_step, StepChoice, MAX_STEPS_PER_TSTEP};

use diag::Diagnostics;

use std::path::Path;

/// A successfully read netlist and the warnings and notes found while reading it.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The validated netlist.
    pub netlist: Netlist,
    /// Warnings and notes (no errors).
    pub diagnostics: Vec<Diagnostic>,
}

/// Parse and validate netlist text; `path` names it in diagnostics and anchors relative includes.
pub fn load_str(path: &Path, text: &str, files: &dyn parse::Files) -> Result<Loaded, NetlistError> {
    load_str_with_params(path, text, files, &[])
}

/// [`load_str`] with top-level parameter overrides (see [`load_with_params`]).
pub fn load_str_with_params(
    path: &Path,
    text: &str,
    files: &dyn parse::Files,
    params: &[(&str, f64)],
) -> Result<Loaded, NetlistError> {
    let opts = LoadOptions {
        params,
        ..LoadOptions::default()
    };
    load_str_with(path, text, files, &opts)
}

/// How to read a netlist.
#[derive(Debug, Clone, Copy)]
pub struct LoadOptions<'a> {
    /// Top-level parameter overrides (see [`load_with_params`]).
    pub params: &'a [(&'a str, f64)],
    /// Whether to take the netlist's own `.save`/`.probe`/`.print` selection (checking its names).
    /// `false` when the caller gives its own probes (`emt sim --probe`): the netlist's selection
    /// is then neither read nor a reason to refuse the netlist, and `Netlist::probes` is empty.
    pub own_probes: bool,
}

impl Default for LoadOptions<'_> {
    fn default() -> Self {
        LoadOptions {
            params: &[],
            own_probes: true,
        }
    }
}

/// Read, parse and validate a netlist file with `opts`.
pub fn load_with(path: &Path, opts: &LoadOptions<'_>) -> Result<Loaded, NetlistError> {
    let text = parse::read_limited(path).map_err(|e| NetlistError::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    load_str_with(path, &text, &parse::RealFiles, opts)
}

/// Parse and validate netlist text with `opts` (see [`load_str`]).
pub fn load_str_with(
    path: &Path,
    text: &str,
    files: &dyn parse::Files,
    opts: &LoadOptions<'_>,
) -> Result<Loaded, NetlistError> {
    let mut diags = Diagnostics::default();
    let parsed = parse::Parser::new(files, &mut diags).parse_top(path, text);
    let origin = Span::new(&std::sync::Arc::from(path.display().to_string()), 1, 1);
    let netlist = elab::elaborate(
        &parsed,
        opts.params,
        Some(&origin),
        &mut diags,
        opts.own_probes,
    );
    // report in file order (files in order of first mention), then line and column
    let mut order: Vec<std::sync::Arc<str>> = Vec::new();
    for d in &diags.items {
        if !order.contains(&d.span.file) {
            order.push(d.span.file.clone());
        }
    }
    diags.items.sort_by_key(|d| {
        (
            order.iter().position(|f| *f == d.span.file),
            d.span.line,
            d.span.col,
        )
    });
    if diags.dropped > 0 {
        let n = diags.dropped;
        let last = diags.items.last().map(|d| d.span.clone());
        let error = diags.dropped_error;
        let d = Diagnostic {
            severity: if error {
                Severity::Error
            } else {
                Severity::Warning
            },
            span: last.unwrap_or(origin),
            message: format!(
                "{n} more diagnostic(s) not shown (limit MAX_DIAGNOSTICS = {})",
                limits::MAX_DIAGNOSTICS
            ),
        };
        diags.items.push(d);
    }
    if diags.has_errors() {
        return Err(NetlistError::Invalid {
            diagnostics: diags.items,
        });
    }
    Ok(Loaded {
        netlist,
        diagnostics: diags.items,
    })
}

/// Read, parse and validate a netlist file.
pub fn load(path: &Path) -> Result<Loaded, NetlistError> {
    load_with_params(path, &[])
}

/// Read, parse and validate a netlist file with top-level parameter overrides: each `(name, value)`
/// replaces the value of the netlist's top-level `.param name` (names are case-insensitive; parameters
/// and `.if` conditions defined from it follow). A name that is not a top-level parameter is an error
/// at the netlist's `file:1:1` naming the parameter and listing the netlist's top-level parameters.
pub fn load_with_params(path: &Path, params: &[(&str, f64)]) -> Result<Loaded, NetlistError> {
    let opts = LoadOptions {
        params,
        ..LoadOptions::default()
    };
    load_with(path, &opts)
}

#[cfg(test)]
mod tests;
