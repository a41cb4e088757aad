//! The size of the flat circuit, estimated before any instance is expanded: elements per subcircuit
//! definition (memoised, checked arithmetic, the larger branch of each `.if`), so that a small
//! hierarchical file that expands to billions of elements is refused before allocating. No elements.

use super::Elab;
use crate::limits::{MAX_ELEMENTS, MAX_INSTANCE_DEPTH};
use crate::parse::{ElemSyn, Stmt, Subckt};
use std::collections::{HashMap, HashSet};
use std::rc::Rc;

/// The subcircuits visible in one block: name to definition.
type Defs<'a> = HashMap<&'a str, &'a Rc<Subckt>>;

/// The estimator's state.
#[derive(Default)]
struct Sizer {
    /// Elements of one instance of each definition already counted (`None`: overflowed).
    memo: HashMap<*const Subckt, Option<u64>>,
    /// Definitions being counted (a recursive instance counts 0 here; the elaborator reports it).
    busy: HashSet<*const Subckt>,
}

fn defs(stmts: &[Stmt]) -> Defs<'_> {
    let mut m = HashMap::new();
    for s in stmts {
        if let Stmt::Subckt(sc) = s {
            m.entry(sc.name.name.as_str()).or_insert(sc);
        }
    }
    m
}

impl Sizer {
    fn list<'a>(&mut self, stmts: &'a [Stmt], env: &[Defs<'a>], depth: usize) -> Option<u64> {
        let mut n = 0u64;
        for s in stmts {
            n = n.checked_add(self.stmt(s, env, depth)?)?;
        }
        Some(n)
    }

    fn stmt<'a>(&mut self, s: &'a Stmt, env: &[Defs<'a>], depth: usize) -> Option<u64> {
        match s {
            Stmt::Elem(e) => match &e.syn {
                // the instance itself counts too: a tree of instances whose leaves are unknown
                // (or too deep) would otherwise be expanded, node by node, without a limit
                ElemSyn::X { subckt, .. } => {
                    self.instance(&subckt.name, env, depth)?.checked_add(1)
                }
                _ => Some(1),
            },
            Stmt::If(branches) => {
                let mut m = 0u64;
                for (_, body) in branches {
                    m = m.max(self.list(body, env, depth)?);
                }
                Some(m)
            }
            _ => Some(0),
        }
    }

    fn instance<'a>(&mut self, name: &str, env: &[Defs<'a>], depth: usize) -> Option<u64> {
        // too deep: the elaborator reports it (MAX_INSTANCE_DEPTH) and expands no further
        if depth >= MAX_INSTANCE_DEPTH {
            return Some(0);
        }
        let Some((k, def)) = env
            .iter()
            .enumerate()
            .rev()
            .find_map(|(k, d)| d.get(name).map(|def| (k, *def)))
        else {
            return Some(0); // unknown: reported by the elaborator
        };
        let key = Rc::as_ptr(def);
        if let Some(n) = self.memo.get(&key) {
            return *n;
        }
        if !self.busy.insert(key) {
            return Some(0);
        }
        let mut inner: Vec<Defs<'a>> = env[..=k].to_vec();
        inner.push(defs(&def.body));
        let n = self.list(&def.body, &inner, depth + 1);
        self.busy.remove(&key);
        self.memo.insert(key, n);
        n
    }
}

impl Elab<'_> {
    /// Whether the flat circuit of `stmts` (the top level) stays within [`MAX_ELEMENTS`]; if not,
    /// an error at the top-level statement where the running count passes it.
    pub(super) fn size_ok(&mut self, stmts: &[Stmt]) -> bool {
        let mut sizer = Sizer::default();
        let env = vec![defs(stmts)];
        let mut total = 0u64;
        for s in stmts {
            let n = sizer.stmt(s, &env, 0);
            let sum = n.and_then(|n| total.checked_add(n));
            match sum {
                Some(t) if t <= MAX_ELEMENTS => total = t,
                _ => {
                    let what = match n {
                        Some(n) => format!("{n} elements here, {} in all", total.saturating_add(n)),
                        None => "more than 2^64 elements".to_string(),
                    };
                    let span = match s {
                        Stmt::Elem(e) => e.name.span.clone(),
                        _ => self.first_span(s),
                    };
                    self.diags.error(
                        &span,
                        format!(
                            "the circuit expands to more than limit MAX_ELEMENTS = \
                             {MAX_ELEMENTS} elements and instances ({what})"
                        ),
                    );
                    return false;
                }
            }
        }
        true
    }

    /// Where a statement that is not an element starts (an `.if` block: its first element).
    fn first_span(&self, s: &Stmt) -> crate::diag::Span {
        let mut s = s;
        loop {
            match s {
                Stmt::Elem(e) => return e.name.span.clone(),
                Stmt::If(b) => match b.iter().find_map(|(_, body)| body.first()) {
                    Some(first) => s = first,
                    None => break,
                },
                _ => break,
            }
        }
        crate::diag::Span::new(&std::sync::Arc::from("<netlist>"), 1, 1)
    }
}
