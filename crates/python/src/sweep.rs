//! `sweep`: a sweep of a DVR case (over its keys) or of a netlist (over its top-level `.param`s,
//! keeping its `.meas tran` results), grid and random (`samples`, `seed`), through the runner of
//! `emt sweep` (`emt_cases::lib::runner`); rows in table order on a rayon pool, the GIL released.

use crate::cases::in_pool;
use crate::errors::from_case;
use emt_cases::sweep::{self as lib, Columns, Row, Sampling};
use pyo3::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// Sweep `path` over `params` (`KEY=SPEC` as `emt sweep --param`) with the fixed `set` overrides
/// (`KEY=VALUE` as `--set`); `samples`/`seed` as `--samples`/`--seed`. Returns the `sweep.json`
/// text of `emt sweep` and the netlist's warnings.
#[pyfunction]
#[pyo3(signature = (path, params, set, jobs, samples, seed, max_steps))]
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    py: Python<'_>,
    path: &str,
    params: Vec<String>,
    set: Vec<String>,
    jobs: Option<usize>,
    samples: Option<usize>,
    seed: Option<u64>,
    max_steps: Option<f64>,
) -> PyResult<(String, Vec<String>)> {
    if jobs == Some(0) {
        return Err(crate::errors::bad_arg("jobs=0: need at least 1"));
    }
    if seed.is_some() && samples.is_none() {
        return Err(crate::errors::bad_arg("seed= needs samples="));
    }
    let path = Path::new(path);
    let case = |e: emt_cases::Error| from_case(py, &e);
    let params = lib::runner::params(path, &params).map_err(case)?;
    let sampling = samples.map(|samples| Sampling {
        samples,
        seed: seed.unwrap_or(0),
    });
    let runs = lib::runs(&params, sampling).map_err(case)?;
    let max_steps = max_steps.unwrap_or(emt_netlist::setup::DEFAULT_MAX_STEPS);
    let (runner, _name) =
        lib::runner::runner(path, &set, &runs.point(0), max_steps).map_err(case)?;
    let warnings = match &runner {
        lib::runner::Runner::Netlist(n) => n.diagnostics.iter().map(|d| d.to_string()).collect(),
        lib::runner::Runner::Case(_) => Vec::new(),
    };
    let cols = Columns {
        params: runs.columns.clone(),
        values: runner.value_columns(),
    };
    let work = |i: usize, stop: &AtomicBool| {
        runner.run(&runs.point(i), runs.points[i].clone(), &|| {
            !stop.load(Ordering::Relaxed)
        })
    };
    let rows: Vec<Row> = in_pool(py, jobs, runs.points.len(), &work)?
        .into_iter()
        .flatten()
        .collect();
    Ok((lib::to_json(&cols, &runs.layout, &rows), warnings))
}
