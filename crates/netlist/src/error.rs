//! The crate's error types: a netlist that cannot be read or is invalid ([`NetlistError`], carrying
//! every diagnostic), and a probe that cannot be used ([`ProbeError`]). Formatting only: no checks.

use crate::diag::{Diagnostic, Severity};

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NetlistError {
    /// The netlist file cannot be read.
    #[error("cannot read netlist `{path}`: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The netlist has errors (all of them, with positions, in `diagnostics`; warnings too).
    #[error("{}", render(.diagnostics))]
    Invalid {
        /// Errors and warnings, in the order found.
        diagnostics: Vec<Diagnostic>,
    },
}

fn render(d: &[Diagnostic]) -> String {
    let n = d.iter().filter(|d| d.severity == Severity::Error).count();
    let mut s: Vec<String> = d
        .iter()
        .filter(|d| d.severity == Severity::Error)
        .map(|d| d.to_string())
        .collect();
    s.push(format!("{n} error(s) in the netlist"));
    s.join("\n")
}

/// Why a probe (`v(a)`, `v(a,b)`, `i(x)`) cannot be used: its text is not a probe, or the circuit has
/// no such node or element.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ProbeError {
    /// The text is not `v(node)`, `v(node1,node2)` or `i(element)` (or `phi(element)`).
    #[error("bad probe `{text}`: expected v(node), v(node1,node2), i(element), or sums, differences, products and quotients of them and constants")]
    Syntax {
        /// The probe as given.
        text: String,
    },
    /// A node of a voltage probe does not exist.
    #[error("unknown node `{node}` in probe")]
    UnknownNode {
        /// The node's full name.
        node: String,
    },
    /// The element of a current probe does not exist (or has no current of that name).
    #[error("unknown element `{element}` in probe")]
    UnknownElement {
        /// The element's (or part's) full name.
        element: String,
    },
    /// A flux probe names something that is not a saturable inductor.
    #[error(
        "`phi({element})`: not a saturable inductor (an `.emt nlind`, or a transformer's core `NAME.sat` with `sat=`)"
    )]
    NoFlux {
        /// The name in the probe.
        element: String,
    },
    /// A probe expression where only a simple probe can be used (the lowered circuit measures
    /// simple probes; the output layer evaluates expressions of them).
    #[error("`{text}`: a probe expression, where only v(), i(), e() or phi() can be used")]
    NotSimple {
        /// The expression's label.
        text: String,
    },
}
