//! Unit tests of the whole front end: text in, validated netlist or positioned diagnostics out. This
//! module holds the shared helpers (in-memory files, load and error shortcuts); the tests are by topic.

mod diagnostics;
mod elements;
mod emt;
mod limits;
mod lines;
mod lower;
mod meas;
mod params;
mod probes;
mod reactive;
mod saturable;
mod subckt;

use super::*;
use crate::parse::Files;
use std::collections::HashMap;
use std::path::PathBuf;

struct MemFiles(HashMap<PathBuf, String>);

impl Files for MemFiles {
    fn read(&self, path: &Path) -> std::io::Result<String> {
        self.0
            .get(&self.canonical(path))
            .cloned()
            .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"))
    }
    fn canonical(&self, path: &Path) -> PathBuf {
        // normalise `a/./b` and `a/x/../b`
        let mut out = PathBuf::new();
        for c in path.components() {
            match c {
                std::path::Component::CurDir => {}
                std::path::Component::ParentDir => {
                    out.pop();
                }
                c => out.push(c),
            }
        }
        out
    }
}

fn mem(files: &[(&str, &str)]) -> MemFiles {
    MemFiles(
        files
            .iter()
            .map(|(p, t)| (PathBuf::from(p), t.to_string()))
            .collect(),
    )
}

fn ok(text: &str) -> Loaded {
    match load_str(Path::new("t.cir"), text, &mem(&[])) {
        Ok(l) => l,
        Err(e) => panic!("unexpected errors:\n{e}"),
    }
}

fn errs(text: &str) -> Vec<Diagnostic> {
    errs_files("t.cir", text, &mem(&[]))
}

fn errs_files(path: &str, text: &str, files: &MemFiles) -> Vec<Diagnostic> {
    match load_str(Path::new(path), text, files) {
        Ok(_) => panic!("expected errors"),
        Err(NetlistError::Invalid { diagnostics }) => diagnostics
            .into_iter()
            .filter(|d| d.severity == Severity::Error)
            .collect(),
        Err(e) => panic!("{e}"),
    }
}

/// Each diagnostic as `line:col message`.
fn located(e: &[Diagnostic]) -> Vec<String> {
    e.iter()
        .map(|d| format!("{}:{} {}", d.span.line, d.span.col, d.message))
        .collect()
}

fn elem<'a>(n: &'a Netlist, name: &str) -> &'a ElementKind {
    &n.elements
        .iter()
        .find(|e| e.name == name)
        .unwrap_or_else(|| panic!("no element {name}"))
        .kind
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1e-30)
}

fn res(n: &Netlist, name: &str) -> f64 {
    match elem(n, name) {
        ElementKind::Resistor { ohm, .. } => *ohm,
        k => panic!("{name} is {k:?}"),
    }
}
