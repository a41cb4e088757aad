//! Snapshots: the complete run state of a compiled network at a grid time as plain data
//! ([`Snapshot`]), and its restoration into a network compiled from the same circuit (or from a
//! variant with the same elements and other values), so that a resumed run continues the saved one
//! bit for bit.
//!
//! Every family lists its run state once, in `visit_state`, for both directions: the [`Visitor`]
//! either copies the values out (saving) or over them (loading, after checking that the section's
//! name and length match). What a state implies (the active factorisation, the nonlinear devices'
//! response columns) is rebuilt from it after a load: a factorisation of the same matrix gives the
//! same bits.

use super::partition::Net;
use super::{Engine, State};
use crate::{CoreError, Simulation};

/// The run state of a simulation at a grid time: named sections of values, each as the bits of
/// its `f64`s (`f64::to_bits`), integers or booleans (0/1). Written by
/// [`Simulation::save_state`], read by [`Simulation::load_state`]; what it holds is private to
/// the engine (the section names say which family a value belongs to, for diagnostics).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Snapshot {
    /// The simulated time of the state, s (bits of the `f64`).
    pub time_bits: u64,
    /// The grid steps taken.
    pub step: u64,
    /// The engines (one, or the parts of a network split at its lines), each its sections.
    pub engines: Vec<Vec<Section>>,
}

impl Snapshot {
    /// The simulated time of the state, s.
    pub fn time(&self) -> f64 {
        f64::from_bits(self.time_bits)
    }
}

/// One named run-state array of a snapshot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Section {
    /// Family and field, e.g. `switches.on`.
    pub name: String,
    /// The values: `f64` bits, integers, or 0/1.
    pub values: Vec<u64>,
}

/// Walks the run state of an engine (see the module documentation).
pub(crate) trait Visitor {
    /// `f64` values.
    fn f64s(&mut self, name: &'static str, v: &mut [f64]);
    /// Integers.
    fn u64s(&mut self, name: &'static str, v: &mut [u64]);
    /// Flags.
    fn bools(&mut self, name: &'static str, v: &mut [bool]);
    /// Parameters the saved state depends on (a sine's rotation, a line's wave constants): saved,
    /// and on a load compared (never written): a difference is an error naming the section.
    fn fixed(&mut self, name: &'static str, v: &[f64]);
}

/// Copies the state out.
struct Saver(Vec<Section>);

impl Visitor for Saver {
    fn f64s(&mut self, name: &'static str, v: &mut [f64]) {
        self.push(name, v.iter().map(|x| x.to_bits()).collect());
    }
    fn u64s(&mut self, name: &'static str, v: &mut [u64]) {
        self.push(name, v.to_vec());
    }
    fn bools(&mut self, name: &'static str, v: &mut [bool]) {
        self.push(name, v.iter().map(|&b| b as u64).collect());
    }
    fn fixed(&mut self, name: &'static str, v: &[f64]) {
        self.push(name, v.iter().map(|x| x.to_bits()).collect());
    }
}

impl Saver {
    fn push(&mut self, name: &str, values: Vec<u64>) {
        self.0.push(Section {
            name: name.to_string(),
            values,
        });
    }
}

/// Copies a saved state in, section by section; the first mismatch is kept and ends the copying.
struct Loader<'a> {
    sections: std::slice::Iter<'a, Section>,
    err: Option<String>,
}

impl Loader<'_> {
    /// The next section if it is `name` with `n` values.
    fn next(&mut self, name: &str, n: usize) -> Option<&[u64]> {
        if self.err.is_some() {
            return None;
        }
        match self.sections.next() {
            Some(s) if s.name == name && s.values.len() == n => Some(&s.values),
            Some(s) if s.name == name => {
                self.err = Some(format!(
                    "`{name}` has {} values in the snapshot and {n} in this network",
                    s.values.len()
                ));
                None
            }
            Some(s) => {
                self.err = Some(format!(
                    "the snapshot has `{}` where this network has `{name}`",
                    s.name
                ));
                None
            }
            None => {
                self.err = Some(format!("the snapshot ends before `{name}`"));
                None
            }
        }
    }
}

impl Visitor for Loader<'_> {
    fn f64s(&mut self, name: &'static str, v: &mut [f64]) {
        if let Some(s) = self.next(name, v.len()) {
            for (x, &b) in v.iter_mut().zip(s) {
                *x = f64::from_bits(b);
            }
        }
    }
    fn u64s(&mut self, name: &'static str, v: &mut [u64]) {
        if let Some(s) = self.next(name, v.len()) {
            v.copy_from_slice(s);
        }
    }
    fn bools(&mut self, name: &'static str, v: &mut [bool]) {
        if let Some(s) = self.next(name, v.len()) {
            for (x, &b) in v.iter_mut().zip(s) {
                *x = b != 0;
            }
        }
    }
    fn fixed(&mut self, name: &'static str, v: &[f64]) {
        if let Some(s) = self.next(name, v.len()) {
            if v.iter().zip(s).any(|(x, &b)| x.to_bits() != b) {
                self.err = Some(format!(
                    "`{name}` differs from the saved run's: {}",
                    fixed_meaning(name)
                ));
            }
        }
    }
}

/// What a [`Visitor::fixed`] section holds, for its error.
fn fixed_meaning(name: &str) -> &'static str {
    match name {
        "sources.sin_params" => "a sine source's frequency, delay or damping is not the same",
        "lines.params" => "a line's surge impedance, travel time or loss is not the same",
        "saturables.curves" => "a saturable inductor's flux-current curve is not the same",
        _ => "a parameter the saved state depends on is not the same",
    }
}

/// A `u32` field through the integer visitor.
pub(crate) fn visit_u32s(v: &mut dyn Visitor, name: &'static str, x: &mut [u32]) {
    let mut w: Vec<u64> = x.iter().map(|&k| k as u64).collect();
    v.u64s(name, &mut w);
    for (x, w) in x.iter_mut().zip(w) {
        *x = w as u32;
    }
}

impl State {
    fn visit_state(&mut self, v: &mut dyn Visitor) {
        v.f64s("state.x", &mut self.x);
        v.f64s("state.rl_i", &mut self.rl_i);
        v.f64s("state.cap_i", &mut self.cap_i);
        v.f64s("state.cap_v", &mut self.cap_v);
        v.f64s("state.grp_i", &mut self.grp_i);
        v.f64s("state.ln_i", &mut self.ln_i);
        v.f64s("state.nl_v", &mut self.nl_v);
        v.f64s("state.nl_i", &mut self.nl_i);
        v.f64s("state.nl_e", &mut self.nl_e);
        v.f64s("state.sat_i", &mut self.sat_i);
        v.f64s("state.sat_v", &mut self.sat_v);
        if !self.nl_q.is_empty() {
            // (only with junction charge, as `dd_x`)
            v.f64s("state.nl_q", &mut self.nl_q);
            v.f64s("state.nl_iq", &mut self.nl_iq);
        }
        if !self.dd_x.is_empty() {
            // (only with `ddt()`: the saved states of other networks keep their fields)
            v.f64s("state.dd_x", &mut self.dd_x);
        }
        // the history currents `ih` are recomputed from the state by the next step (the same
        // bits), so that a variant with other element values starts from its own histories
    }
}

impl Engine {
    /// The run state: time and step, the accepted solution and the families' states.
    fn visit_state(&mut self, v: &mut dyn Visitor) {
        v.f64s("engine.t", std::slice::from_mut(&mut self.t));
        v.u64s("engine.step", std::slice::from_mut(&mut self.step));
        visit_u32s(
            v,
            "engine.damp_left",
            std::slice::from_mut(&mut self.damp_left),
        );
        let mut flags = [self.started, self.steady_started];
        v.bools("engine.started", &mut flags);
        [self.started, self.steady_started] = flags;
        self.cur.visit_state(v);
        self.sources.visit_state(v);
        self.switches.visit_state(v);
        self.lines.visit_state(v);
        self.sat.visit_state(v);
    }

    /// After a load: the factorisation of the loaded switching state active, the nonlinear
    /// devices' responses to be recomputed from it.
    fn after_load(&mut self) -> Result<(), CoreError> {
        self.fact.active_key.fill(u64::MAX);
        self.nl.invalidate();
        self.cur.ih_ok = false; // see `State::visit_state`
                                // the corners still to come, as a run that had not stopped has them
        self.sources.reset_corners(self.t, 1e-9 * self.dt);
        self.ensure_factor().map_err(|e| match e {
            super::StepErr::Singular(nodes) => CoreError::Singular { nodes },
        })
    }
}

impl Simulation {
    /// The complete run state at the present time: every engine's solution, element states and
    /// histories, switching states and pending commands, source rotations and controller-set
    /// values. Controllers keep their own state (save it beside this). The state after `run`
    /// returns is the state at the last step, after the controllers' call and the recording of
    /// that step.
    pub fn save_state(&mut self) -> Snapshot {
        let (time, step) = (self.time(), self.step());
        let engines = self
            .engines_mut()
            .into_iter()
            .map(|e| {
                let mut s = Saver(Vec::new());
                e.visit_state(&mut s);
                s.0
            })
            .collect();
        Snapshot {
            time_bits: time.to_bits(),
            step,
            engines,
        }
    }

    /// Continue from `snap`, saved by [`Simulation::save_state`] from a simulation of the same
    /// circuit (the same elements, nodes and step; element values may differ, and then take effect
    /// from the snapshot's time). With `record_first`, the next [`Simulation::run`] hands the
    /// snapshot's time point to its sink first (a new output starts there; when it is a recorded
    /// step); without, the sink's own state is restored too and already holds it. The controllers
    /// are not called again at that time: they must be restored to it.
    ///
    /// # Errors
    /// [`CoreError::Snapshot`] when the snapshot does not fit this network (naming the first
    /// section that differs), or when this simulation has already advanced;
    /// [`CoreError::Singular`] when the loaded switching state's matrix is singular.
    pub fn load_state(&mut self, snap: &Snapshot, record_first: bool) -> Result<(), CoreError> {
        let bad = |reason: String| CoreError::Snapshot { reason };
        if self.step() != 0 {
            return Err(bad("this simulation has already advanced".into()));
        }
        let n = self.engines_mut().len();
        if snap.engines.len() != n {
            return Err(bad(format!(
                "the snapshot has {} engines (parts of a split network) and this network {n}: \
                 split both runs the same way (`--split`)",
                snap.engines.len()
            )));
        }
        // check every engine's fit first, so that a mismatch leaves the simulation as it was
        for (e, sections) in self.engines_mut().into_iter().zip(&snap.engines) {
            let mut l = Loader {
                sections: sections.iter(),
                err: None,
            };
            // the names, lengths and fixed parameters only (a visit that writes back what it read)
            let mut shape = Shape(Vec::new());
            e.visit_state(&mut shape);
            for (name, n, fixed) in shape.0 {
                match fixed {
                    Some(v) => l.fixed(name, &v),
                    None => {
                        l.next(name, n);
                    }
                }
                if l.err.is_some() {
                    break;
                }
            }
            if let Some(err) = l.err {
                return Err(bad(err));
            }
            if let Some(s) = l.sections.next() {
                return Err(bad(format!(
                    "the snapshot has `{}` beyond this network's state",
                    s.name
                )));
            }
        }
        for (e, sections) in self.engines_mut().into_iter().zip(&snap.engines) {
            let mut l = Loader {
                sections: sections.iter(),
                err: None,
            };
            e.visit_state(&mut l);
            debug_assert!(l.err.is_none(), "the checked snapshot failed to load");
            e.after_load()?;
        }
        if let Net::Many(m) = &mut self.eng {
            m.started = true;
        }
        self.resumed = record_first;
        Ok(())
    }

    /// Grid steps taken.
    fn step(&self) -> u64 {
        match &self.eng {
            Net::One(e) => e.step,
            Net::Many(m) => m.step(),
        }
    }

    /// The engines, in part order.
    fn engines_mut(&mut self) -> Vec<&mut Engine> {
        match &mut self.eng {
            Net::One(e) => vec![&mut **e],
            Net::Many(m) => m.engines.iter_mut().map(|e| &mut **e).collect(),
        }
    }
}

/// Records the names and lengths of the sections, and the values of the fixed ones.
struct Shape(Vec<(&'static str, usize, Option<Vec<f64>>)>);

impl Visitor for Shape {
    fn f64s(&mut self, name: &'static str, v: &mut [f64]) {
        self.0.push((name, v.len(), None));
    }
    fn u64s(&mut self, name: &'static str, v: &mut [u64]) {
        self.0.push((name, v.len(), None));
    }
    fn bools(&mut self, name: &'static str, v: &mut [bool]) {
        self.0.push((name, v.len(), None));
    }
    fn fixed(&mut self, name: &'static str, v: &[f64]) {
        self.0.push((name, v.len(), Some(v.to_vec())));
    }
}
