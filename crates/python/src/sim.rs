//! `simulate` and `load`: a netlist (file or text) through `emt_netlist::setup`, the same path as
//! `emt sim`, with the rows recorded into one `Vec<f64>` per column (handed to numpy without a
//! copy).

use crate::errors::{bad_arg, from_netlist, from_panic, from_setup, from_sim};
use crate::poll::Poll;
use emt_core::{RunStats, SimOptions, Sink, SinkError};
use emt_netlist::setup::{self, Source};
use emt_netlist::{LoadOptions, Loaded};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::Path;
use std::time::Instant;

/// Rows reserved up front at most (the vectors grow past it as needed).
const MAX_RESERVE: usize = 1 << 22;

/// Read and validate a netlist (`is_text`: `source` is the netlist text, else a file path).
fn read(
    py: Python<'_>,
    source: &str,
    is_text: bool,
    params: &[(String, f64)],
    own_probes: bool,
) -> PyResult<Loaded> {
    let params: Vec<(&str, f64)> = params.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    let opts = LoadOptions {
        params: &params,
        own_probes,
    };
    let src = if is_text {
        Source::Text {
            name: Path::new("<string>"),
            text: source,
        }
    } else {
        Source::File(Path::new(source))
    };
    setup::load(src, &opts).map_err(|e| from_netlist(py, &e))
}

/// The loading warnings (notes, e.g. a skipped `.control` block, are left out).
fn warnings_of(loaded: &Loaded) -> Vec<String> {
    loaded
        .diagnostics
        .iter()
        .filter(|d| d.severity == emt_netlist::Severity::Warning)
        .map(|d| d.to_string())
        .collect()
}

/// The recorded rows: the time and one vector per output column.
struct Columns {
    time: Vec<f64>,
    cols: Vec<Vec<f64>>,
}

impl Sink for Columns {
    #[inline]
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError> {
        self.time.push(t);
        for (c, v) in self.cols.iter_mut().zip(values) {
            c.push(*v);
        }
        Ok(true)
    }
}

fn positive(what: &str, v: Option<f64>) -> PyResult<Option<f64>> {
    match v {
        Some(x) if !(x > 0.0 && x.is_finite()) => Err(bad_arg(format!(
            "{what}={x} is not a positive time in seconds"
        ))),
        v => Ok(v),
    }
}

fn stats_dict<'py>(py: Python<'py>, s: &RunStats, wall: f64) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("steps", s.steps)?;
    d.set_item("resolves", s.resolves)?;
    d.set_item("factorisations", s.factorisations)?;
    d.set_item("cache_hits", s.cache_hits)?;
    d.set_item("interpolated_events", s.interpolated_events)?;
    d.set_item("damped_corners", s.damped_corners)?;
    d.set_item("split_corners", s.split_corners)?;
    d.set_item("unknowns", s.unknowns)?;
    d.set_item("wall_time_s", wall)?;
    Ok(d)
}

/// Simulate a netlist; returns a dict (`time`, `names`, `columns`, `stats`, `meas`, `warnings`)
/// that the Python `Result` wraps.
#[pyfunction]
#[pyo3(signature = (source, is_text, probes, tstop, dt, params, init, progress, every_step))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    source: &str,
    is_text: bool,
    probes: Vec<String>,
    tstop: Option<f64>,
    dt: Option<f64>,
    params: Vec<(String, f64)>,
    init: Vec<(String, f64)>,
    progress: Option<Py<PyAny>>,
    every_step: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let tstop = positive("tstop", tstop)?;
    let dt = positive("dt", dt)?;
    let mut loaded = read(py, source, is_text, &params, probes.is_empty())?;
    let mut warnings = warnings_of(&loaded);
    let nl = &mut loaded.netlist;
    setup::set_initial_voltages(nl, &init).map_err(|e| from_setup(py, &e))?;
    let mut times =
        setup::times(nl, tstop, dt, setup::DEFAULT_MAX_STEPS).map_err(|e| from_setup(py, &e))?;
    // as `emt sim --every-step`: a row at every step, else the warning of rows that alias
    if every_step {
        times.every = 1;
        times.alias = None;
    }
    let selected = setup::select_probes(nl, &probes).map_err(|e| from_setup(py, &e))?;
    let file = Path::new(if is_text { "<string>" } else { source });
    // the start `emt sim` gives the netlist (`--init auto`): the DC operating point for a `.tran`
    // without UIC; given initial voltages are UIC's
    let start = match init.is_empty() {
        true => setup::Init::Auto.resolve(nl),
        false => setup::Init::Rest,
    };
    let opts = SimOptions::new(times.dt);
    let mut p =
        setup::prepare(nl, file, &selected, times.clone(), opts).map_err(|e| from_setup(py, &e))?;
    p.start(nl, file, start).map_err(|e| from_setup(py, &e))?;
    warnings.extend(times.note.clone());
    warnings.extend(times.alias.clone());
    warnings.append(&mut p.warnings);
    let rows = ((times.tstop - times.tstart) / times.dt).ceil() + 2.0;
    let reserve = if rows.is_finite() && rows > 0.0 {
        (rows as usize).min(MAX_RESERVE)
    } else {
        0
    };
    let mut out = Columns {
        time: Vec::with_capacity(reserve),
        cols: (0..selected.len())
            .map(|_| Vec::with_capacity(reserve))
            .collect(),
    };
    let mut poll = Poll::new(progress, times.tstop);
    let t0 = Instant::now();
    let result = py.detach(|| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            p.run(&mut out, &mut |t| poll.go(t))
        }))
    });
    let wall = t0.elapsed().as_secs_f64();
    let stats = match result {
        Err(panic) => return Err(from_panic(py, panic)),
        Ok(Err(e)) => return Err(from_sim(py, &file.display().to_string(), &e)),
        Ok(Ok(s)) => s,
    };
    poll.finish(times.tstop)?;
    let d = PyDict::new(py);
    let names: Vec<&str> = selected.iter().map(|p| p.0.as_str()).collect();
    d.set_item("names", names)?;
    d.set_item("time", PyArray1::from_vec(py, out.time))?;
    let cols: Vec<_> = out
        .cols
        .into_iter()
        .map(|c| PyArray1::from_vec(py, c))
        .collect();
    d.set_item("columns", cols)?;
    d.set_item("stats", stats_dict(py, &stats, wall)?)?;
    let meas = PyDict::new(py);
    for (name, r) in p.meas_results(nl) {
        meas.set_item(name, r.ok())?;
    }
    d.set_item("meas", meas)?;
    d.set_item("warnings", warnings)?;
    Ok(d)
}

/// Read a netlist: a dict (`title`, `nodes`, `all_nodes`, `elements`, `tran`, `probes`,
/// `warnings`).
#[pyfunction]
#[pyo3(signature = (source, is_text, params))]
pub fn load<'py>(
    py: Python<'py>,
    source: &str,
    is_text: bool,
    params: Vec<(String, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    let loaded = read(py, source, is_text, &params, true)?;
    let nl = &loaded.netlist;
    let d = PyDict::new(py);
    d.set_item("title", &nl.title)?;
    d.set_item("nodes", &nl.top_nodes)?;
    let mut all: Vec<&String> = nl.nodes.iter().collect();
    all.sort();
    d.set_item("all_nodes", all)?;
    let elements: Vec<&str> = nl.elements.iter().map(|e| e.name.as_str()).collect();
    d.set_item("elements", elements)?;
    match &nl.tran {
        Some(t) => {
            let tran = PyDict::new(py);
            tran.set_item("tstep", t.tstep)?;
            tran.set_item("tstop", t.tstop)?;
            tran.set_item("tstart", t.tstart)?;
            tran.set_item("tmax", t.tmax)?;
            tran.set_item("dt", t.dt())?;
            d.set_item("tran", tran)?;
        }
        None => d.set_item("tran", py.None())?,
    }
    let probes: Vec<&str> = nl.probes.iter().map(|p| p.label.as_str()).collect();
    d.set_item("probes", probes)?;
    let warnings = warnings_of(&loaded);
    d.set_item("warnings", warnings)?;
    Ok(d)
}
