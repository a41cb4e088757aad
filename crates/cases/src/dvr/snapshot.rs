//! Snapshots of a DVR case run (`sim.save_state`/`sim.save_at`, `sim.load_state` in the case file,
//! `emt run CASE --set sim.save_state=FILE --set sim.save_at=T`): the network's state, the two
//! controllers' (the netlist's breakers and the DVR controller) and the recorder's (the running
//! waveform hash, the THD window so far, the response-time and ITIC trackers) in one state file,
//! so that a resumed case ends with the same summary (`waveform_hash` included) as the
//! uninterrupted run. The figures of a resumed run show only what it simulated.

use std::path::Path;

use emt_analysis::state_file::StateFile;
use emt_control::state::{StateReader, Stateful};
use emt_core::{Controller, RunStats, Simulation};
use emt_netlist::NetlistControl;
use serde::{Deserialize, Serialize};

use super::controller::DvrController;
use super::itic::Tracker;
use super::{DvrCase, Recorder};
use crate::Error;

/// What the recorder accumulates while the run goes.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct RecorderState {
    count: u64,
    rows: u64,
    hash: u64,
    win_t: Vec<f64>,
    win_v: [Vec<f64>; 6],
    last_out: Option<f64>,
    in_band_at_end: bool,
    next_progress: f64,
    itic_sv: Tracker,
    itic_ph: [Tracker; 3],
    half_count: u64,
    sq_prev: [f64; 3],
    sq_cur: [f64; 3],
    halves: u64,
}

impl Recorder<'_> {
    fn state(&self) -> RecorderState {
        RecorderState {
            count: self.count,
            rows: self.rows,
            hash: self.hash,
            win_t: self.win_t.clone(),
            win_v: self.win_v.clone(),
            last_out: self.last_out,
            in_band_at_end: self.in_band_at_end,
            next_progress: self.next_progress,
            itic_sv: self.itic_sv.clone(),
            itic_ph: self.itic_ph.clone(),
            half_count: self.half_count,
            sq_prev: self.sq_prev,
            sq_cur: self.sq_cur,
            halves: self.halves,
        }
    }

    fn set_state(&mut self, s: RecorderState) {
        self.count = s.count;
        self.rows = s.rows;
        self.hash = s.hash;
        // keep the reserved capacity of the window buffers (no growth in the step loop)
        self.win_t.clear();
        self.win_t.extend_from_slice(&s.win_t);
        for (w, v) in self.win_v.iter_mut().zip(&s.win_v) {
            w.clear();
            w.extend_from_slice(v);
        }
        self.last_out = s.last_out;
        self.in_band_at_end = s.in_band_at_end;
        self.next_progress = s.next_progress;
        self.itic_sv = s.itic_sv;
        self.itic_ph = s.itic_ph;
        self.half_count = s.half_count;
        self.sq_prev = s.sq_prev;
        self.sq_cur = s.sq_cur;
        self.halves = s.halves;
    }
}

/// The parts of a case run that hold state.
pub(super) struct Parts<'a, 'p> {
    pub sim: &'a mut Simulation,
    pub net_ctl: &'a mut NetlistControl,
    pub ctl: &'a mut DvrController,
    pub rec: &'a mut Recorder<'p>,
}

/// The settings the controller's state depends on: a state is loaded only into a run with the
/// same (another controller kind or tuning would continue from a state it did not make).
fn settings(c: &DvrCase) -> serde_json::Value {
    serde_json::json!({ "controller": c.controller, "detector": c.detector })
}

/// Run the case to its stop time: from its `sim.load_state` when it has one, saving at
/// `sim.save_at` when it asks.
pub(super) fn run(name: &str, case: &DvrCase, p: Parts<'_, '_>) -> Result<RunStats, Error> {
    let Parts {
        sim,
        net_ctl,
        ctl,
        rec,
    } = p;
    if let Some(f) = &case.sim.load_state {
        let p = Parts {
            sim: &mut *sim,
            net_ctl: &mut *net_ctl,
            ctl: &mut *ctl,
            rec: &mut *rec,
        };
        load(name, case, Path::new(f), p)?;
    }
    let sim_err = |source| Error::DvrSim {
        case: name.into(),
        source,
    };
    if let (Some(f), Some(at)) = (&case.sim.save_state, case.sim.save_at) {
        let mut ctls: [&mut dyn Controller; 2] = [&mut *net_ctl, &mut *ctl];
        sim.run(at, &mut ctls, &mut *rec).map_err(sim_err)?;
        if rec.stopped_at.is_none() {
            let p = Parts {
                sim: &mut *sim,
                net_ctl: &mut *net_ctl,
                ctl: &mut *ctl,
                rec: &mut *rec,
            };
            save(name, case, Path::new(f), p)?;
        }
    }
    let mut ctls: [&mut dyn Controller; 2] = [net_ctl, ctl];
    sim.run(case.sim.t_stop, &mut ctls, rec).map_err(sim_err)
}

/// Save the run state now to `path`.
fn save(case: &str, c: &DvrCase, path: &Path, p: Parts<'_, '_>) -> Result<(), Error> {
    let mut dvr = Vec::new();
    p.ctl.save_state(&mut dvr);
    let controllers = serde_json::json!({
        "netlist": p.net_ctl.state(),
        "dvr": dvr.iter().map(|x| x.to_bits()).collect::<Vec<u64>>(),
        "recorder": p.rec.state(),
        "settings": settings(c),
    });
    let snap = p.sim.save_state();
    emt_netlist::snapshot::to_file(&snap, case, controllers)
        .write(path)
        .map_err(|e| state_error(case, path, e.to_string()))
}

/// Continue from the state file `path`.
fn load(case: &str, c: &DvrCase, path: &Path, p: Parts<'_, '_>) -> Result<(), Error> {
    let bad = |reason: String| state_error(case, path, reason);
    let f = StateFile::read(path).map_err(|e| bad(e.to_string()))?;
    let part = |name: &str| {
        f.controllers.get(name).cloned().ok_or_else(|| {
            bad(format!(
                "it has no `{name}` controller state: not a DVR case's"
            ))
        })
    };
    let net: Vec<bool> =
        serde_json::from_value(part("netlist")?).map_err(|e| bad(e.to_string()))?;
    let dvr: Vec<u64> = serde_json::from_value(part("dvr")?).map_err(|e| bad(e.to_string()))?;
    let rec: RecorderState =
        serde_json::from_value(part("recorder")?).map_err(|e| bad(e.to_string()))?;
    let (saved, now) = (part("settings")?, settings(c));
    if saved != now {
        let differs = ["controller", "detector"]
            .into_iter()
            .flat_map(|s| {
                let (a, b) = (&saved[s], &now[s]);
                let keys: Vec<String> = b.as_object().map_or_else(Vec::new, |o| {
                    o.keys()
                        .filter(|k| a.get(*k) != b.get(*k))
                        .cloned()
                        .collect()
                });
                keys.into_iter().map(move |k| format!("{s}.{k}"))
            })
            .collect::<Vec<_>>()
            .join(", ");
        return Err(bad(format!(
            "the controller settings differ from the saved run's ({differs}): the controller \
             would continue from a state it did not make"
        )));
    }
    if !p.net_ctl.set_state(&net) {
        return Err(bad(
            "its breaker states do not fit this case's network".into()
        ));
    }
    let dvr: Vec<f64> = dvr.into_iter().map(f64::from_bits).collect();
    let mut r = StateReader::new(&dvr);
    p.ctl
        .load_state(&mut r)
        .and_then(|()| r.done())
        .map_err(|e| {
            bad(format!(
                "the DVR controller: {e} (another controller or cell count)"
            ))
        })?;
    if rec.win_v.iter().any(|v| v.len() != rec.win_t.len()) {
        return Err(bad("its THD window is not one of this build's".into()));
    }
    p.rec.set_state(rec);
    p.sim
        .load_state(&emt_netlist::snapshot::from_file(&f), false)
        .map_err(|e| bad(e.to_string()))
}

fn state_error(case: &str, path: &Path, reason: String) -> Error {
    Error::State {
        case: case.into(),
        file: path.display().to_string(),
        reason,
    }
}
