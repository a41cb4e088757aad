//! One whole run of a netlist with top-level parameter overrides to its `.meas tran` results (what
//! a netlist sweep keeps of a run; no waveform is stored), through the one netlist-to-simulation
//! path `emt sim` takes (`emt_netlist::setup`: the same times, automatic step, controller and
//! measurements).

use crate::Error;
use emt_netlist::{setup, Netlist};
use std::path::Path;

/// One measurement's result: its value, or why it has none.
pub type MeasResult = (String, Result<f64, String>);

/// Load `path` with the top-level parameter overrides `params` (the netlist's own output selection
/// skipped: a sweep records only what its measurements read).
pub fn load(path: &Path, params: &[(&str, f64)]) -> Result<emt_netlist::Loaded, Error> {
    let opts = emt_netlist::LoadOptions {
        params,
        own_probes: false,
    };
    emt_netlist::load_with(path, &opts).map_err(|source| Error::SweepNetlistInvalid { source })
}

/// Discards the output rows (a sweep keeps only the measurements).
struct Discard;

impl emt_core::Sink for Discard {
    fn record(&mut self, _t: f64, _values: &[f64]) -> Result<bool, emt_core::SinkError> {
        Ok(true)
    }
}

/// Run the netlist `nl` (read from `path`) over its `.tran` and return its measurements. A netlist
/// without `.tran` or `.meas tran`, or one that needs more than `max_steps` steps, is an error.
/// It starts as `emt sim` does by default (the DC operating point for a `.tran` without UIC).
pub fn run(path: &Path, nl: &Netlist, max_steps: f64) -> Result<Vec<MeasResult>, Error> {
    let fail = |message: String| Error::SweepNetlist {
        path: path.to_path_buf(),
        message,
    };
    if nl.meas.is_empty() {
        return Err(fail(
            "no `.meas tran` in the netlist: a netlist sweep keeps only the measurements".into(),
        ));
    }
    if nl.tran.is_none() {
        return Err(fail("no `.tran` in the netlist".into()));
    }
    let times = setup::times(nl, None, None, max_steps).map_err(|e| fail(e.to_string()))?;
    let steps = times.tstop / times.dt;
    if steps.is_nan() || steps > max_steps {
        return Err(fail(format!(
            "{} s at {} s is {steps:.3e} steps, more than the limit {max_steps:.3e}",
            times.tstop, times.dt
        )));
    }
    let opts = emt_core::SimOptions::new(times.dt);
    // as `emt sim`: a `.tran` without UIC starts from the DC operating point
    let init = setup::Init::Auto;
    let mut p = setup::prepare(nl, path, &[], times, opts).map_err(|e| fail(e.to_string()))?;
    p.start(nl, path, init).map_err(|e| fail(e.to_string()))?;
    p.run(&mut Discard, &mut |_| true)
        .map_err(|e| fail(format!("simulation failed: {e}")))?;
    Ok(p.meas_results(nl))
}
