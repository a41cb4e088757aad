//! `.meas tran` of a netlist run: the plan (the probes the measurements read, as columns of the
//! recorded rows), the results in netlist order (`PARAM=` ones evaluated from the earlier ones), and
//! one whole run of a netlist with top-level parameter overrides to its measurements (what a netlist
//! sweep keeps of a run; no waveform is stored). The numerics are `emt_analysis::meas`.

use crate::Error;
use emt_analysis::meas::{Kind, Measurer};
use emt_core::{Controller, SimOptions, Simulation, Sink, SinkError};
use emt_netlist::{MeasKind, Netlist, ProbeWhat};
use std::path::Path;

/// The measurements of a netlist, their signals as column indices.
pub struct Plan {
    /// The probe measurements, in the order of `Netlist::meas` without the `PARAM=` ones.
    kinds: Vec<Kind<usize>>,
}

impl Plan {
    /// The plan for `nl`'s measurements; `probes` (the output columns) is extended with the probes
    /// the measurements read that are not columns already.
    pub fn new(nl: &Netlist, probes: &mut Vec<(String, ProbeWhat)>) -> Plan {
        let mut kinds = Vec::new();
        for m in &nl.meas {
            if let MeasKind::Probe(k) = &m.kind {
                kinds.push(k.map(
                    &mut |p| match probes.iter().position(|(_, w)| *w == p.what) {
                        Some(i) => i,
                        None => {
                            probes.push((p.label.clone(), p.what.clone()));
                            probes.len() - 1
                        }
                    },
                ));
            }
        }
        Plan { kinds }
    }

    /// The streaming evaluator (`labels`: every column's label), `None` without measurements.
    pub fn measurer(&self, labels: Vec<String>) -> Option<Measurer> {
        (!self.kinds.is_empty()).then(|| Measurer::new(&self.kinds, labels))
    }
}

/// One measurement's result: its value, or why it has none.
pub type MeasResult = (String, Result<f64, String>);

/// Every measurement's result in netlist order (`PARAM=` ones evaluated from the earlier ones).
pub fn results(nl: &Netlist, m: Option<&Measurer>) -> Vec<MeasResult> {
    let mut probe = m.map(Measurer::results).unwrap_or_default().into_iter();
    let mut out: Vec<MeasResult> = Vec::new();
    for meas in &nl.meas {
        let r = match &meas.kind {
            MeasKind::Probe(_) => probe
                .next()
                .unwrap_or_else(|| Err("internal: no result".into())),
            MeasKind::Param(e) => e.eval(&|n| {
                out.iter()
                    .find(|(name, _)| name == n)
                    .map(|(_, r)| r.as_ref().ok().copied())
            }),
        };
        let r = r.and_then(|v| {
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("the value is {v}"))
            }
        });
        out.push((meas.name.clone(), r));
    }
    out
}

/// Feeds every recorded row from TSTART on to the measurements.
struct Feed<'a> {
    tstart: f64,
    meas: Option<&'a mut Measurer>,
}

impl Sink for Feed<'_> {
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError> {
        if t >= self.tstart {
            if let Some(m) = self.meas.as_mut() {
                m.step(t, values);
            }
        }
        Ok(true)
    }
}

/// Load `path` with the top-level parameter overrides `params` (the netlist's own output selection
/// skipped: a sweep records only what its measurements read).
pub fn load(path: &Path, params: &[(&str, f64)]) -> Result<emt_netlist::Loaded, Error> {
    let opts = emt_netlist::LoadOptions {
        params,
        own_probes: false,
    };
    emt_netlist::load_with(path, &opts).map_err(|source| Error::SweepNetlistInvalid { source })
}

/// Run the netlist `nl` (read from `path`) over its `.tran` and return its measurements. A netlist
/// without `.tran` or `.meas tran`, or one that needs more than `max_steps` steps, is an error.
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
    let tran = nl
        .tran
        .as_ref()
        .ok_or_else(|| fail("no `.tran` in the netlist".into()))?;
    let (tstop, dt) = (tran.tstop, tran.dt());
    let steps = tstop / dt;
    if steps.is_nan() || steps > max_steps {
        return Err(fail(format!(
            "{tstop} s at {dt} s is {steps:.3e} steps, more than the limit {max_steps:.3e}"
        )));
    }
    let mut probes = Vec::new();
    let plan = Plan::new(nl, &mut probes);
    let mut measurer = plan.measurer(probes.iter().map(|p| p.0.clone()).collect());
    let built = emt_netlist::build(nl).map_err(|source| Error::SweepNetlistInvalid { source })?;
    let mut core_probes = Vec::with_capacity(probes.len());
    for (label, w) in &probes {
        core_probes.push(
            built
                .probe(w)
                .map_err(|e| fail(format!("probe `{label}`: {e}")))?,
        );
    }
    let mut control = built.control.clone();
    let needed = control.is_needed();
    let mut sim = Simulation::new(built.circuit, SimOptions::new(dt))
        .map_err(|e| fail(format!("building the network: {e}")))?;
    for p in core_probes {
        sim.add_probe(p).map_err(|e| fail(e.to_string()))?;
    }
    let mut controllers: Vec<&mut dyn Controller> = Vec::new();
    if needed {
        controllers.push(&mut control);
    }
    let mut feed = Feed {
        tstart: tran.tstart,
        meas: measurer.as_mut(),
    };
    sim.run(tstop, &mut controllers, &mut feed)
        .map_err(|e| fail(format!("simulation failed: {e}")))?;
    Ok(results(nl, measurer.as_ref()))
}
