//! Snapshots of a netlist run (`emt sim --save-state FILE --at T`, `--load-state FILE`): the
//! core's [`Snapshot`] of the network and the netlist controller's state in a state file
//! ([`emt_analysis::state_file`]), and back. A resumed run continues the saved one bit for bit;
//! its `.meas` measurements see only the rows from the snapshot's time on.

use std::path::Path;

use emt_analysis::state_file::{StateFile, StateSection, FORMAT, VERSION};
use emt_core::{Section, Snapshot};

use crate::setup::{Prepared, SetupError};

/// The state file of a core snapshot, with `controllers` (JSON) and `source` (what was run).
pub fn to_file(snap: &Snapshot, source: &str, controllers: serde_json::Value) -> StateFile {
    StateFile {
        format: FORMAT.into(),
        version: VERSION,
        source: source.into(),
        time: snap.time(),
        time_bits: snap.time_bits,
        step: snap.step,
        engines: snap
            .engines
            .iter()
            .map(|e| {
                e.iter()
                    .map(|s| StateSection {
                        name: s.name.clone(),
                        values: s.values.clone(),
                    })
                    .collect()
            })
            .collect(),
        controllers,
    }
}

/// The core snapshot of a state file.
pub fn from_file(f: &StateFile) -> Snapshot {
    Snapshot {
        time_bits: f.time_bits,
        step: f.step,
        engines: f
            .engines
            .iter()
            .map(|e| {
                e.iter()
                    .map(|s| Section {
                        name: s.name.clone(),
                        values: s.values.clone(),
                    })
                    .collect()
            })
            .collect(),
    }
}

impl Prepared {
    /// The run state now (after a [`Prepared::run_until`]): network and netlist controller.
    pub fn save_state(&mut self, source: &str) -> StateFile {
        let snap = self.sim.save_state();
        let ctl = match &self.control {
            Some(c) => serde_json::json!({ "netlist": c.state() }),
            None => serde_json::Value::Null,
        };
        to_file(&snap, source, ctl)
    }

    /// Continue from a state saved by [`Prepared::save_state`] from the same netlist (element
    /// values may differ: they act from the snapshot's time). `file` is the state file's path,
    /// for the error. Call before the run; the run's first row is the snapshot's time.
    ///
    /// # Errors
    /// [`SetupError::State`] when the state is not one of this netlist's runs (another network,
    /// step or controller), [`SetupError::Core`] when its switching state is singular here.
    pub fn load_state(&mut self, f: &StateFile, file: &Path) -> Result<(), SetupError> {
        let bad = |reason: String| SetupError::State {
            file: file.display().to_string(),
            reason,
        };
        let dt = self.times.dt;
        let expect = (f.time / dt).round() as u64;
        if expect != f.step {
            return Err(bad(format!(
                "it was saved at t = {} s, step {}, of a run with another step ({:e} s; this \
                 run's step is {dt:e} s)",
                f.time,
                f.step,
                f.time / f.step.max(1) as f64
            )));
        }
        if f.time > self.times.tstop {
            return Err(bad(format!(
                "its time {} s is after this run's stop time {} s",
                f.time, self.times.tstop
            )));
        }
        match (&mut self.control, f.controllers.get("netlist")) {
            (Some(c), Some(v)) => {
                let s: Option<Vec<bool>> = serde_json::from_value(v.clone()).ok();
                if !s.is_some_and(|s| c.set_state(&s)) {
                    return Err(bad(
                        "its netlist controller state does not fit this netlist's \
                                    `.emt` switches and gates"
                            .into(),
                    ));
                }
            }
            (None, None) => {}
            (Some(_), None) => {
                return Err(bad(
                    "it has no netlist controller state, and this netlist has `.emt` switches \
                     or gates"
                        .into(),
                ))
            }
            (None, Some(_)) => {
                return Err(bad(
                    "it has a netlist controller state, and this netlist has no `.emt` switches \
                     or gates"
                        .into(),
                ))
            }
        }
        self.sim
            .load_state(&from_file(f), true)
            .map_err(|e| match e {
                emt_core::CoreError::Snapshot { reason } => bad(reason),
                e => SetupError::Core {
                    at: file.display().to_string(),
                    source: e,
                },
            })
    }
}
