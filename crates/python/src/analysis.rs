//! `thd`: `emt_analysis::analyse` (the analysis of `emt thd`) on numpy arrays; the dict has the keys
//! of `emt thd --json`.

use crate::errors::bad_arg;
use emt_analysis::{analyse, ThdConfig, ThdMode};
use numpy::{PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// FFT/THD of `values` sampled at `time`.
#[pyfunction]
#[pyo3(signature = (time, values, f0, cycles, start, mode, max_freq, max_order))]
#[allow(clippy::too_many_arguments)]
pub fn thd<'py>(
    py: Python<'py>,
    time: PyReadonlyArray1<'py, f64>,
    values: PyReadonlyArray1<'py, f64>,
    f0: f64,
    cycles: usize,
    start: Option<f64>,
    mode: &str,
    max_freq: Option<f64>,
    max_order: usize,
) -> PyResult<Bound<'py, PyDict>> {
    if time.len() != values.len() {
        return Err(bad_arg(format!(
            "time has {} samples and values {}",
            time.len(),
            values.len()
        )));
    }
    let t = time.as_slice()?;
    let v = values.as_slice()?;
    let Some(&t0) = t.first() else {
        return Err(bad_arg("no samples"));
    };
    let mode_kind = match mode {
        "powergui" => ThdMode::Powergui,
        "harmonic" => ThdMode::Harmonic,
        m => {
            return Err(bad_arg(format!(
                "mode={m:?}: expected \"powergui\" or \"harmonic\""
            )))
        }
    };
    let cfg = ThdConfig {
        f0,
        start: start.unwrap_or(t0),
        cycles,
        mode: mode_kind,
        max_freq,
        max_order,
    };
    let r = py
        .detach(|| analyse(t, v, &cfg))
        .map_err(|e| bad_arg(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("mode", mode)?;
    d.set_item("f0", f0)?;
    d.set_item("cycles", cycles)?;
    d.set_item("window_start", r.window_start)?;
    d.set_item("window_end", r.window_end)?;
    d.set_item("samples_per_cycle", r.samples_per_cycle)?;
    d.set_item("resampled", r.resampled)?;
    d.set_item("fundamental", r.fundamental)?;
    d.set_item("fundamental_phase_deg", r.fundamental_phase_deg)?;
    d.set_item("thd_percent", r.thd_percent)?;
    d.set_item("dc", r.dc)?;
    let mut harmonics = Vec::with_capacity(r.harmonics.len());
    for h in &r.harmonics {
        let o = PyDict::new(py);
        o.set_item("order", h.order)?;
        o.set_item("frequency_hz", h.frequency_hz)?;
        o.set_item("magnitude", h.magnitude)?;
        o.set_item("percent", h.percent)?;
        harmonics.push(o);
    }
    d.set_item("harmonics", harmonics)?;
    Ok(d)
}
