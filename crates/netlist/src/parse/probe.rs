//! Probe expressions `v(a)`, `v(a,b)`, `i(x)`, `phi(x)`: what a probe measures and its parser. Checks syntax
//! only: whether the node or element exists is the elaborator's (and the lowering's) business.

use super::probe_expr::{parse_expr, ProbeExpr, ProbeFn};
use crate::error::ProbeError;

/// What a probe measures.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ProbeWhat {
    /// `v(a)` or `v(a,b)`.
    V(String, Option<String>),
    /// `i(name)`.
    I(String),
    /// `e(name)`: the energy absorbed by a surge arrester, J.
    E(String),
    /// `phi(name)`: the flux linkage of a saturable inductor (`.emt nlind`, or a transformer's
    /// saturable core `t1.sat`), Wb-turns.
    Phi(String),
    /// A sum, difference, product or quotient of probes and constants (`v(a)-v(b)`, `2*i(r1)`),
    /// evaluated per output row from its leaf probes.
    Expr(ProbeExpr),
}

/// Parse a probe `v(a)`, `v(a,b)`, `i(x)`, `e(x)`, `phi(x)`, or an expression of them and
/// constants with `+ - * /`, parentheses and one-argument functions ([`ProbeFn`]: `int(v(1))`)
/// (case-insensitive; whitespace allowed). One pair of
/// braces around the whole, as Xyce and ngspice write an expression in `.print` (`{v(2)+0.2}`),
/// is the same expression.
pub fn parse_probe(s: &str) -> Result<ProbeWhat, ProbeError> {
    let t: String = s
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect::<String>()
        .to_ascii_lowercase();
    let t = match t.strip_prefix('{').and_then(|r| r.strip_suffix('}')) {
        Some(inner) => inner.to_string(),
        None => t,
    };
    match parse_simple(&t) {
        Ok(w) => Ok(w),
        Err(e) => {
            let call = t
                .split('(')
                .next()
                .is_some_and(|f| ProbeFn::from_name(f).is_some());
            if t.contains(['+', '-', '*', '/']) || t.starts_with('(') || call {
                parse_expr(&t, s).map(ProbeWhat::Expr)
            } else {
                Err(e)
            }
        }
    }
}

/// Parse one simple probe (no operators): `v(a)`, `v(a,b)`, `i(x)`, `e(x)`, `phi(x)`.
pub(super) fn parse_simple(s: &str) -> Result<ProbeWhat, ProbeError> {
    let t: String = s
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect::<String>()
        .to_ascii_lowercase();
    let bad = || ProbeError::Syntax {
        text: s.to_string(),
    };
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
        ("e", 1) => Ok(ProbeWhat::E(args[0].into())),
        ("phi", 1) => Ok(ProbeWhat::Phi(args[0].into())),
        _ => Err(bad()),
    }
}
