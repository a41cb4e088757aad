//! Source positions (file:line:col) and the diagnostics (errors, warnings, notes) that carry them,
//! with their collector. Knows nothing of the netlist language; no I/O.

use std::fmt;
use std::sync::Arc;

/// A position in a netlist file: 1-based line and column (columns count characters).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Span {
    /// The file as it was named (the top file as given, includes as resolved).
    pub file: Arc<str>,
    /// Line number, 1-based.
    pub line: u32,
    /// Column number, 1-based, in characters.
    pub col: u32,
}

impl Span {
    /// A span at `line:col` of `file`.
    pub fn new(file: &Arc<str>, line: u32, col: u32) -> Self {
        Span {
            file: file.clone(),
            line,
            col,
        }
    }

    /// The same position moved `n` characters to the right.
    pub fn shifted(&self, n: usize) -> Self {
        Span {
            file: self.file.clone(),
            line: self.line,
            col: self.col + n as u32,
        }
    }
}

impl fmt::Display for Span {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.col)
    }
}

/// How serious a diagnostic is. Only errors stop a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// Information (for example a skipped `.control` block).
    Note,
    /// Something ignored or suspicious; the run goes on.
    Warning,
    /// Invalid input; nothing is simulated.
    Error,
}

/// One message about the input, with its position.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// Error, warning or note.
    pub severity: Severity,
    /// Where (the offending token).
    pub span: Span,
    /// What, naming the offending token.
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sev = match self.severity {
            Severity::Note => "note",
            Severity::Warning => "warning",
            Severity::Error => "error",
        };
        write!(f, "{sev}: {}: {}", self.span, self.message)
    }
}

/// A collector of diagnostics: parsing goes on after an error so that all of them are reported.
#[derive(Default, Debug, Clone)]
pub(crate) struct Diagnostics {
    /// Everything collected, in the order found (at most `MAX_DIAGNOSTICS`).
    pub items: Vec<Diagnostic>,
    /// Diagnostics beyond `MAX_DIAGNOSTICS`, counted and dropped.
    pub dropped: usize,
    /// Whether an error was among the dropped ones.
    pub dropped_error: bool,
}

impl Diagnostics {
    /// Record an error at `span`.
    pub fn error(&mut self, span: &Span, message: impl Into<String>) {
        self.push(Severity::Error, span, message.into());
    }

    /// Record a warning at `span`.
    pub fn warning(&mut self, span: &Span, message: impl Into<String>) {
        self.push(Severity::Warning, span, message.into());
    }

    /// Record a note at `span`.
    pub fn note(&mut self, span: &Span, message: impl Into<String>) {
        self.push(Severity::Note, span, message.into());
    }

    fn push(&mut self, severity: Severity, span: &Span, message: String) {
        let d = Diagnostic {
            severity,
            span: span.clone(),
            message,
        };
        if self.items.len() >= crate::limits::MAX_DIAGNOSTICS {
            self.dropped += 1;
            self.dropped_error |= severity == Severity::Error;
            return;
        }
        // The same definition elaborated in several instances reports once.
        if !self.items.contains(&d) {
            self.items.push(d);
        }
    }

    /// Whether any error was recorded.
    pub fn has_errors(&self) -> bool {
        self.dropped_error || self.items.iter().any(|d| d.severity == Severity::Error)
    }

    /// The errors only.
    #[cfg(test)]
    pub fn errors(&self) -> impl Iterator<Item = &Diagnostic> {
        self.items.iter().filter(|d| d.severity == Severity::Error)
    }
}
