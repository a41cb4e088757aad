//! The exceptions of the package and the conversion of the library crates' errors to them:
//! `NetlistError` (a `ValueError`: bad netlist or run settings; `.diagnostics` lists every
//! file:line:col diagnostic), `CaseError` (a `ValueError`: bad case file or `set=` override) and
//! `SimulationError` (a `RuntimeError`: a run that failed; `.time` in s and `.where`, the node or
//! element, when the engine names them).

use emt_core::{Location, SimError};
use emt_netlist::setup::SetupError;
use emt_netlist::{Diagnostic, NetlistError as NlError, Severity};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pyo3::create_exception!(
    emt,
    NetlistError,
    PyValueError,
    "A netlist (or the settings of its run) that cannot be simulated; the message has one \
     file:line:col line per error and `.diagnostics` lists every diagnostic as a dict \
     (file, line, col, severity, message)."
);
pyo3::create_exception!(
    emt,
    CaseError,
    PyValueError,
    "A case file or `set=` override that cannot be run (the message says where)."
);
pyo3::create_exception!(
    emt,
    SimulationError,
    PyRuntimeError,
    "A simulation that failed while running: `.time` is the simulated time (s) and `.where` the \
     node or element, when known (else None)."
);

/// Add the exception types to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("NetlistError", py.get_type::<NetlistError>())?;
    m.add("CaseError", py.get_type::<CaseError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    Ok(())
}

fn diagnostic<'py>(py: Python<'py>, d: &Diagnostic) -> PyResult<Bound<'py, PyDict>> {
    let o = PyDict::new(py);
    o.set_item("file", &*d.span.file)?;
    o.set_item("line", d.span.line)?;
    o.set_item("col", d.span.col)?;
    o.set_item(
        "severity",
        match d.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
            _ => "note",
        },
    )?;
    o.set_item("message", &d.message)?;
    o.set_item("text", d.to_string())?;
    Ok(o)
}

/// A `NetlistError` with `message` and `.diagnostics`.
pub fn netlist_error(py: Python<'_>, message: String, diags: &[Diagnostic]) -> PyErr {
    let e = NetlistError::new_err(message);
    let list: PyResult<Vec<_>> = diags.iter().map(|d| diagnostic(py, d)).collect();
    match list.and_then(|l| e.value(py).setattr("diagnostics", l)) {
        Ok(()) => e,
        Err(err) => err,
    }
}

/// A netlist that cannot be read or is invalid.
pub fn from_netlist(py: Python<'_>, e: &NlError) -> PyErr {
    match e {
        NlError::Invalid { diagnostics } => netlist_error(py, e.to_string(), diagnostics),
        e => netlist_error(py, e.to_string(), &[]),
    }
}

/// A netlist that cannot be set up for a run; `what` names the argument of a probe error.
pub fn from_setup(py: Python<'_>, e: &SetupError) -> PyErr {
    match e {
        SetupError::Netlist(n) => from_netlist(py, n),
        SetupError::NoTran { what } => netlist_error(
            py,
            format!("no `.tran` in the netlist and no {what}= given"),
            &[],
        ),
        e => netlist_error(py, e.to_string(), &[]),
    }
}

/// Where a run failed, when the engine names it.
fn location(e: &SimError) -> (Option<f64>, Option<String>) {
    match e {
        SimError::Singular { t, nodes } => (Some(*t), Some(nodes.join(", "))),
        SimError::Chatter { t, element, .. } => (Some(*t), Some(element.clone())),
        SimError::NonFinite { t, location } => (
            Some(*t),
            Some(match location {
                Location::Node { name, .. } | Location::Element { name } => name.clone(),
                l => l.to_string(),
            }),
        ),
        SimError::Control { t, .. } | SimError::Sink { t, .. } => (Some(*t), None),
        _ => (None, None),
    }
}

/// A `SimulationError` with `message`, `.time` and `.where`.
pub fn simulation_error(
    py: Python<'_>,
    message: String,
    time: Option<f64>,
    place: Option<String>,
) -> PyErr {
    let e = SimulationError::new_err(message);
    let v = e.value(py);
    match v
        .setattr("time", time)
        .and_then(|()| v.setattr("where", place))
    {
        Ok(()) => e,
        Err(err) => err,
    }
}

/// A failed run (`context` leads the message, e.g. the netlist file).
pub fn from_sim(py: Python<'_>, context: &str, e: &SimError) -> PyErr {
    let (t, place) = location(e);
    simulation_error(py, format!("{context}: {e}"), t, place)
}

/// A case-study error: a failed simulation or THD is a `SimulationError`, anything else a
/// `CaseError`.
pub fn from_case(py: Python<'_>, e: &emt_cases::Error) -> PyErr {
    match e {
        emt_cases::Error::DvrSim { source, .. } => {
            let (t, place) = location(source);
            simulation_error(py, e.to_string(), t, place)
        }
        emt_cases::Error::DvrThd { .. }
        | emt_cases::Error::TankMpc { .. }
        | emt_cases::Error::TankDiverged { .. } => simulation_error(py, e.to_string(), None, None),
        e => CaseError::new_err(e.to_string()),
    }
}

/// A panic caught in a run: an internal error, reported as a `SimulationError`.
pub fn from_panic(py: Python<'_>, p: Box<dyn std::any::Any + Send>) -> PyErr {
    let msg = p
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default();
    simulation_error(py, format!("internal error (panic): {msg}"), None, None)
}

/// A bad argument.
pub fn bad_arg(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}
