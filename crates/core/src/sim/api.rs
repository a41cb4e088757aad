//! The public API of the simulation: [`Simulation`], [`SimOptions`], [`Damping`], [`Probe`] and
//! [`RunStats`], and the run loop that drives the engine, the controllers and the sink. No
//! numerics of its own: every value comes from the engine.

use std::time::Instant;

use super::dense::all_finite;
use super::gather::Gather;
use super::partition::{Net, Partition, Plan, SplitMode};
use super::profile::{PhaseTimes, PH_CONTROL, PH_OTHER};
use super::rows::RowBlock;
use super::Engine;
use crate::{
    Circuit, Controller, CoreError, ElementId, ElementKind, Location, NodeId, SimError, Sink,
};

/// How numerical oscillation after a discontinuity is suppressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Damping {
    /// Plain trapezoidal rule throughout.
    None,
    /// Critical damping adjustment: after every switching event (and at t = 0) two half steps of
    /// backward Euler (same conductance matrix as the trapezoidal rule at dt).
    Cda,
}

/// Simulation options.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// Time step, s.
    pub dt: f64,
    /// Locate switching instants between grid points and interpolate (PSCAD-style). If false, state
    /// changes act at the grid point where they are detected.
    pub interpolation: bool,
    /// Oscillation suppression after discontinuities.
    pub damping: Damping,
    /// Maximum number of cached factorisations (switching states).
    pub cache_size: usize,
    /// Maximum number of re-solves (switching-state changes) within one time step before the run
    /// fails with [`SimError::Chatter`].
    pub max_resolves: u32,
    /// Hand every k-th step to the sink (1 = every step).
    pub record_every: u32,
    /// Simulate series chains of resistors and inductors through otherwise unconnected nodes as single
    /// branches (exact; the inner node voltages are derived). Off only for testing.
    pub merge_series: bool,
    /// Eliminate ideal voltage sources between nodes that have no voltage-source path to ground as
    /// supernodes (the node at one end carries the other at the source's value: no unknowns for the
    /// source; its current is recovered by KCL). Off only for testing.
    pub supernodes: bool,
    /// Time the phases of about one step in [`PROFILE_SAMPLE`] for [`RunStats::phases`] (`--stats`).
    /// Off by default: the clock reads cost about 5 ns per step, a tenth of a small circuit's step.
    pub profile: bool,
    /// Whether to split the network at its lines into subnetworks, each its own engine
    /// (`docs/models.md`, Subnetworks). The results do not depend on [`SimOptions::parallel`].
    pub split: SplitMode,
    /// Advance the subnetworks of a split network on the rayon pool the run is called in (when
    /// their unknowns add up to [`PARALLEL_MIN_UNKNOWNS`]); false: one after the other. The
    /// results are the same bits either way.
    pub parallel: bool,
}

impl SimOptions {
    /// Defaults with time step `dt` (s): interpolation on, CDA damping, 64 cached states, 64 re-solves,
    /// every step recorded, no phase profile.
    pub fn new(dt: f64) -> Self {
        SimOptions {
            dt,
            interpolation: true,
            damping: Damping::Cda,
            cache_size: 64,
            max_resolves: 64,
            record_every: 1,
            merge_series: true,
            supernodes: true,
            profile: false,
            split: SplitMode::Auto,
            parallel: false,
        }
    }
}

/// A quantity recorded every recorded step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Probe {
    /// v(a) - v(b), V.
    Voltage(NodeId, NodeId),
    /// Current of an element, A: a->b for two-terminal elements, pos->neg through a voltage or current
    /// source (SPICE), collector->emitter for an IGBT/diode pair, winding 1 (into its dotted terminal)
    /// for a transformer. The current of a grounded source or of one eliminated into a supernode is the
    /// KCL sum of the other elements' currents at its node, under the device states in force at the
    /// recorded point (an MNA branch current is the solved one).
    Current(ElementId),
    /// Current of winding k (0-based) of a transformer, A, into the dotted terminal.
    WindingCurrent(ElementId, usize),
    /// Current of a line at terminal `k` (0-based: end 1's conductors, then end 2's), A, into the
    /// line at the conductor (and out at the end's reference). `Current` of a line is terminal 0.
    LineCurrent(ElementId, usize),
    /// 1 if the switch / diode / IGBT pair conducts, else 0.
    SwitchState(ElementId),
    /// Energy absorbed by a nonlinear device (a surge arrester) since t = 0, J: the trapezoidal
    /// integral of `v i` over the solves.
    Energy(ElementId),
    /// Flux linkage of a saturable inductor, Wb-turns (V s): the curve's flux at its current.
    Flux(ElementId),
}

/// Run statistics (cumulative over all `run` calls).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RunStats {
    /// Grid steps taken.
    pub steps: u64,
    /// Extra solves caused by switching-state changes (re-solves).
    pub resolves: u64,
    /// Numeric factorisations performed (cache misses).
    pub factorisations: u64,
    /// Switching-state changes served from the factorisation cache.
    pub cache_hits: u64,
    /// Distinct switching states currently cached.
    pub cached_states: u64,
    /// Switching events that were placed between grid points by interpolation.
    pub interpolated_events: u64,
    /// Events of switches driven by behavioural sources placed where the source's expression
    /// crosses the threshold along the solve (not where the interpolation of its output does).
    pub placed_driven_events: u64,
    /// Steps with a corner of a source waveform (PULSE, PWL, a delayed SIN's start), damped by
    /// backward-Euler half steps as after a switching event.
    pub damped_corners: u64,
    /// Corners of source waveforms between grid points at which a step was split (solved to the
    /// corner and on from there).
    pub split_corners: u64,
    /// Largest number of re-solves within one step.
    pub max_resolves_in_step: u32,
    /// Cycles of two switching states at one instant settled by keeping the state that agrees
    /// better (devices on their boundary within rounding; see `docs/models.md`, switching).
    pub settled_cycles: u64,
    /// Solved unknowns of the nodal system (free nodes and source branch currents).
    pub unknowns: u64,
    /// Nonzeros of L + U of the active factorisation (diagonal included).
    pub lu_nonzeros: u64,
    /// Longest chain of dependent updates in a forward + backward substitution of the active
    /// factorisation (the latency bound of one solve, in multiply-subtract operations).
    pub solve_critical_path: u64,
    /// Solves (grid steps, half steps of damping and re-solves after switching).
    pub solves: u64,
    /// Independent subnetworks of the solved system (connected parts of the matrix over every
    /// switching state; the lines' ends are such cuts: no matrix entries between them).
    pub subnetworks: u64,
    /// Unknowns of the largest subnetwork.
    pub largest_subnetwork: u64,
    /// Newton iterations over all solves (0 without nonlinear devices).
    pub newton_iterations: u64,
    /// Largest number of Newton iterations of one solve.
    pub max_newton_iterations: u32,
    /// Engines the network was split into at its lines (0: not split, one engine).
    pub parts: u64,
    /// A split network: the grid steps its parts take between two meetings, at most (one less
    /// than the shortest cut line's whole steps of travel time; 1: every step). Runs with
    /// controllers meet every step.
    pub block_steps: u64,
    /// A split network: the times its parts met (once per step, or once per block).
    pub meetings: u64,
    /// Where the time went (see [`PhaseTimes`]).
    pub phases: PhaseTimes,
}

/// A prepared simulation of a circuit.
pub struct Simulation {
    /// The compiled network and its run state.
    pub(super) eng: Net,
    /// The probes, in column order.
    probes: Vec<Probe>,
    /// How each probe is evaluated.
    plans: Vec<Plan>,
    /// The probes of a one-engine network compiled into one program (`gather`).
    gather: Gather,
    /// The probe values of the recorded step (the sink's slice).
    pvals: Vec<f64>,
    /// The rows not yet handed to a block sink.
    block: RowBlock,
    /// The circuit the simulation was built from.
    circuit: Circuit,
    /// Loaded from a snapshot and not yet run: the next `run` records the loaded time point first.
    pub(super) resumed: bool,
}

impl Simulation {
    /// Compile `circuit` for time step `opts.dt`. Fails on floating nodes, voltage-source loops and a
    /// singular initial matrix, naming the nodes or elements.
    pub fn new(circuit: Circuit, opts: SimOptions) -> Result<Simulation, CoreError> {
        let split = (opts.split.grouping()).and_then(|g| circuit.split(opts.dt, g));
        let eng = match split {
            Some(s) => Net::Many(Box::new(Partition::build(&circuit, s, opts)?)),
            None => Net::One(Box::new(Engine::build(&circuit, opts)?)),
        };
        Ok(Simulation {
            eng,
            probes: Vec::new(),
            plans: Vec::new(),
            gather: Gather::default(),
            pvals: Vec::new(),
            block: RowBlock::default(),
            circuit,
            resumed: false,
        })
    }

    /// Start from the circuit's periodic steady state instead of from rest: the phasor solution of
    /// every source frequency (DC as 0 Hz), superposed, written into the state at t = 0
    /// (inductor, coupled-port and line currents, capacitor voltages, node voltages, the lines'
    /// past waves). Call before the first step. Switches stay in their initial state; the diodes
    /// must be off in that state.
    ///
    /// # Errors
    /// [`CoreError::SteadyState`] naming the element that prevents it (a PULSE, PWL or EXP source, a
    /// delayed or damped SIN, a diode the steady state would forward-bias),
    /// [`CoreError::SingularAt`], or a simulation that has already advanced.
    pub fn start_steady(&mut self) -> Result<(), CoreError> {
        self.start_steady_with(&[], &[])
    }

    /// [`Simulation::start_steady`] with the gate switches and IGBTs of `closed` conducting and the
    /// controller-set sources of `external` at those values: what the controllers will set at
    /// t = 0 (they must then set exactly that, or the run starts with a switching event).
    ///
    /// # Errors
    /// As [`Simulation::start_steady`].
    pub fn start_steady_with(
        &mut self,
        closed: &[ElementId],
        external: &[(ElementId, f64)],
    ) -> Result<(), CoreError> {
        let ss = crate::scan::SteadyState::solve_with(&self.circuit, closed, external)?;
        match &mut self.eng {
            Net::One(e) => e.start_steady(&super::init::InWhole::identity(&self.circuit), &ss),
            // the whole network's steady state, each part's share written into its engine
            Net::Many(m) => {
                let maps = m.in_whole(&self.circuit);
                for (e, map) in m.engines.iter_mut().zip(&maps) {
                    e.start_steady(map, &ss)?;
                }
                Ok(())
            }
        }
    }

    /// The circuit this simulation was built from.
    pub fn circuit(&self) -> &Circuit {
        &self.circuit
    }

    /// The network (mutable) and the circuit it was built from.
    pub(super) fn net_and_circuit(&mut self) -> (&mut Net, &Circuit) {
        (&mut self.eng, &self.circuit)
    }

    /// Add a recorded quantity; returns its column index in the sink's value slice. A node or
    /// element id not of this circuit is [`CoreError::UnknownId`]; a winding number not of a
    /// transformer's windings is [`CoreError::WrongElement`].
    pub fn add_probe(&mut self, p: Probe) -> Result<usize, CoreError> {
        self.check_probe(p)?;
        let plan = match &self.eng {
            Net::One(e) => {
                let q = e.plan(p);
                self.gather.push(e, q);
                Plan::One(q)
            }
            Net::Many(m) => Plan::Many(m.plan(p)),
        };
        self.probes.push(p);
        self.plans.push(plan);
        self.pvals.push(0.0);
        Ok(self.probes.len() - 1)
    }

    /// Whether probe `p` addresses this circuit's nodes and elements.
    fn check_probe(&self, p: Probe) -> Result<(), CoreError> {
        let node = |n: NodeId| match n.index() < self.circuit.node_names.len() {
            true => Ok(()),
            false => Err(CoreError::UnknownId {
                what: "node",
                index: n.index(),
            }),
        };
        let element = |e: ElementId| match self.circuit.elements.get(e.index()) {
            Some(el) => Ok(el),
            None => Err(CoreError::UnknownId {
                what: "element",
                index: e.index(),
            }),
        };
        match p {
            Probe::Voltage(a, b) => node(a).and(node(b)),
            Probe::Current(e) | Probe::SwitchState(e) => element(e).map(|_| ()),
            Probe::WindingCurrent(e, k) => {
                let el = element(e)?;
                match &el.kind {
                    ElementKind::Transformer { windings, .. } if k < windings.len() => Ok(()),
                    ElementKind::CoupledRl { a, .. } if k < a.len() => Ok(()),
                    _ => Err(CoreError::WrongElement {
                        element: el.name.clone(),
                        reason: format!("no winding {} of a transformer", k + 1),
                    }),
                }
            }
            Probe::Energy(e) => {
                let el = element(e)?;
                match &el.kind {
                    ElementKind::Nonlinear { .. } => Ok(()),
                    _ => Err(CoreError::WrongElement {
                        element: el.name.clone(),
                        reason: "no energy: not a nonlinear device".into(),
                    }),
                }
            }
            Probe::LineCurrent(e, k) => {
                let el = element(e)?;
                match &el.kind {
                    ElementKind::Line { model, .. } if k < 2 * model.conductors() => Ok(()),
                    _ => Err(CoreError::WrongElement {
                        element: el.name.clone(),
                        reason: format!("no terminal {} of a line", k + 1),
                    }),
                }
            }
            Probe::Flux(e) => {
                let el = element(e)?;
                match &el.kind {
                    ElementKind::SaturableInductor { .. } => Ok(()),
                    _ => Err(CoreError::WrongElement {
                        element: el.name.clone(),
                        reason: "a flux probe needs a saturable inductor".into(),
                    }),
                }
            }
        }
    }

    /// Current simulated time, s.
    pub fn time(&self) -> f64 {
        match &self.eng {
            Net::One(e) => e.t,
            Net::Many(m) => m.t(),
        }
    }

    /// Statistics so far.
    pub fn stats(&self) -> RunStats {
        let eng = match &self.eng {
            Net::One(e) => e,
            Net::Many(m) => {
                let mut s = m.stats();
                s.phases.run_ns = m.run_ns;
                return s;
            }
        };
        let mut s = eng.stats;
        let f = &eng.fact;
        s.cached_states = f.cache.len() as u64;
        s.unknowns = eng.nu as u64;
        s.lu_nonzeros = f.cache.factors[f.active].nonzeros() as u64;
        s.solve_critical_path = f.cache.factors[f.active].critical_path() as u64;
        eng.prof.fill(s.steps, &mut s.phases);
        s
    }

    /// Voltage of node `n` at the current time point, V.
    pub fn node_voltage(&self, n: NodeId) -> f64 {
        match &self.eng {
            Net::One(e) => e.node_voltage(n),
            Net::Many(m) => m.node_voltage(n),
        }
    }

    /// Current of element `e` at the current time point, A (see [`Probe::Current`]).
    pub fn element_current(&self, e: ElementId) -> f64 {
        match &self.eng {
            Net::One(eng) => eng.element_current(e, 0),
            Net::Many(m) => m.element_current(e),
        }
    }

    /// Evaluate one probe at the current time point.
    pub fn probe_value(&self, p: Probe) -> f64 {
        match &self.eng {
            Net::One(e) => e.probe(p),
            Net::Many(m) => m.probe(p),
        }
    }

    /// Run from the current time to `t_stop` (s, rounded to the step grid). At the first call the state
    /// at t = 0 is recorded and the controllers are called once at t = 0.
    pub fn run(
        &mut self,
        t_stop: f64,
        controllers: &mut [&mut dyn Controller],
        sink: &mut dyn Sink,
    ) -> Result<RunStats, SimError> {
        let t0 = Instant::now();
        self.block.set_up(self.probes.len(), sink.block_rows());
        let r = self.run_rows(t_stop, controllers, sink);
        // the rows still in the block: before any error of the run (an earlier time), so a sink
        // that fails or stops on one of them ends the run there
        let r = match self.flush(sink) {
            Err(e) => Err(e),
            Ok(false) => Ok(()),
            Ok(true) => r,
        };
        let ns = t0.elapsed().as_nanos() as u64;
        match &mut self.eng {
            Net::One(e) => {
                e.prof.on = false;
                e.stats.phases.run_ns += ns;
            }
            Net::Many(m) => m.run_ns += ns,
        }
        r.map(|()| self.stats())
    }

    /// The recorded rows of `run` from the present time to `t_stop`, without the last block.
    fn run_rows(
        &mut self,
        t_stop: f64,
        controllers: &mut [&mut dyn Controller],
        sink: &mut dyn Sink,
    ) -> Result<(), SimError> {
        if std::mem::take(&mut self.resumed) && self.on_record_grid() {
            // the loaded time point, as the saved run recorded it
            if !self.record(sink)? {
                return Ok(());
            }
        }
        match &mut self.eng {
            Net::One(_) => self.run_inner(t_stop, controllers, sink),
            Net::Many(_) => self.run_many(t_stop, controllers, sink),
        }
    }

    fn run_inner(
        &mut self,
        t_stop: f64,
        controllers: &mut [&mut dyn Controller],
        sink: &mut dyn Sink,
    ) -> Result<(), SimError> {
        let n_end = (t_stop / self.eng.one().dt).round().max(0.0) as u64;
        let k = self.eng.one().opts.record_every.max(1) as u64;
        if !self.eng.one().started {
            let eng = self.eng.one();
            eng.started = true;
            eng.apply_due(true).map_err(|e| e.at(0.0))?;
            eng.call_controllers(controllers, true)?;
            // the t = 0 row from the initial conditions (UIC), the state itself unchanged
            let x0 = if eng.has_initial_conditions() {
                eng.initial_row()
            } else {
                None
            };
            let go_on = match x0 {
                Some(mut x) => {
                    self.eng.one().swap_x(&mut x);
                    let r = self.record(sink);
                    self.eng.one().swap_x(&mut x);
                    r?
                }
                None => self.record(sink)?,
            };
            if !go_on {
                return Ok(());
            }
        }
        let control = !controllers.is_empty();
        if !control && self.block.on() {
            // (without the profiler's laps when it is disabled: its steps are never sampled)
            return if self.eng.one().prof.enabled() {
                self.run_blocks::<true>(n_end, k, sink)
            } else {
                self.run_blocks::<false>(n_end, k, sink)
            };
        }
        // steps to the next recorded one (`step % k == 0`), counted down instead of divided
        let mut left = k - self.eng.one().step % k;
        while self.eng.one().step < n_end {
            let eng = self.eng.one();
            eng.prof.begin_step();
            eng.advance::<true>()?;
            if let Err(e) = eng.check_finite() {
                return Err(self.name_elements(e));
            }
            let eng = self.eng.one();
            eng.prof.lap(PH_OTHER);
            if control {
                eng.call_controllers(controllers, false)?;
            }
            eng.prof.lap(PH_CONTROL);
            left -= 1;
            debug_assert_eq!(left == 0, eng.step % k == 0);
            if left == 0 {
                left = k;
                // (a block sink's row inlined here: no call per recorded step)
                let go_on = if self.block.on() {
                    self.record_in_block(sink)?
                } else {
                    self.record(sink)?
                };
                if !go_on {
                    self.eng.one().prof.end_step();
                    break;
                }
            }
            self.eng.one().prof.end_step();
        }
        Ok(())
    }

    /// `run_inner` without controllers into a block sink (every `emt sim` run of one engine):
    /// the same steps, checks and rows, the engine and the block bound once, the step and the
    /// row's gather inlined into the loop.
    fn run_blocks<const P: bool>(
        &mut self,
        n_end: u64,
        k: u64,
        sink: &mut dyn Sink,
    ) -> Result<(), SimError> {
        let Net::One(eng) = &mut self.eng else {
            unreachable!("the one-engine path of a split network")
        };
        let (block, gather) = (&mut self.block, &self.gather);
        // steps to the next recorded one (`step % k == 0`), counted down instead of divided
        let mut left = k - eng.step % k;
        while eng.step < n_end {
            if P {
                eng.prof.begin_step();
            }
            eng.advance::<P>()?;
            if let Err(e) = eng.check_finite() {
                return Err(self.name_elements(e));
            }
            if P {
                eng.prof.lap(PH_OTHER);
                eng.prof.lap(PH_CONTROL);
            }
            left -= 1;
            debug_assert_eq!(left == 0, eng.step % k == 0);
            if left == 0 {
                left = k;
                // `record_in_block`
                let row = block.next_row();
                row[0] = eng.t;
                eng.gather(gather, &mut row[1..]);
                if !all_finite(&row[1..]) {
                    let i = row[1..].iter().position(|v| !v.is_finite());
                    return Err(self.non_finite_probe(i.unwrap_or(0)));
                }
                if block.keep() {
                    let (n, rows) = block.take();
                    let go_on = sink.record_rows(n, rows).map_err(|e| SimError::Sink {
                        t: e.t,
                        source: e.source,
                    })?;
                    if !go_on {
                        if P {
                            eng.prof.end_step();
                        }
                        break;
                    }
                }
            }
            if P {
                eng.prof.end_step();
            }
        }
        Ok(())
    }

    /// `run_inner` of a split network: every part one grid step, then the controllers and the
    /// sink.
    fn run_many(
        &mut self,
        t_stop: f64,
        controllers: &mut [&mut dyn Controller],
        sink: &mut dyn Sink,
    ) -> Result<(), SimError> {
        let m = self.eng.many();
        let n_end = (t_stop / m.engines[0].dt).round().max(0.0) as u64;
        let k = m.engines[0].opts.record_every.max(1) as u64;
        if !m.started {
            m.started = true;
            m.start()?;
            m.call_controllers(controllers, true)?;
            if !self.record(sink)? {
                return Ok(());
            }
        }
        if controllers.is_empty() && self.eng.many().lookahead > 1 {
            return self.run_many_blocks(n_end, k, sink);
        }
        while self.eng.many().step() < n_end {
            let m = self.eng.many();
            if let Err(e) = m.advance() {
                return Err(self.name_elements(e));
            }
            let m = self.eng.many();
            m.call_controllers(controllers, false)?;
            if m.step() % k == 0 && !self.record(sink)? {
                break;
            }
        }
        Ok(())
    }

    /// `run_many` without controllers: the parts advance in blocks of up to `lookahead` steps
    /// without meeting (`Partition::advance_block`), then the block's rows go to the sink from
    /// the parts' tapes, the same rows as step by step. Should the sink stop the run, the
    /// network has gone on to the block's end (`time` says where).
    fn run_many_blocks(
        &mut self,
        n_end: u64,
        every: u64,
        sink: &mut dyn Sink,
    ) -> Result<(), SimError> {
        self.eng.many().prepare_tapes(&self.plans);
        while self.eng.many().step() < n_end {
            let m = self.eng.many();
            let base = m.step();
            let (rows, err) = m.advance_block(m.lookahead.min(n_end - base));
            for j in 0..rows {
                if (base + j as u64 + 1) % every != 0 {
                    continue;
                }
                self.eng.many().set_cursor(Some(j));
                let go = self.record(sink);
                self.eng.many().set_cursor(None);
                if !go? {
                    return Ok(());
                }
            }
            if let Some(e) = err {
                return Err(self.name_elements(e));
            }
        }
        Ok(())
    }

    /// Whether the present step is one the sink receives ([`SimOptions::record_every`]).
    fn on_record_grid(&self) -> bool {
        let (step, k) = match &self.eng {
            Net::One(e) => (e.step, e.opts.record_every),
            Net::Many(m) => (m.step(), m.engines[0].opts.record_every),
        };
        step % k.max(1) as u64 == 0
    }

    /// Add the elements touching a non-finite node to the error.
    fn name_elements(&self, e: SimError) -> SimError {
        match e {
            SimError::NonFinite {
                t,
                location: Location::Node { name, .. },
            } => {
                let elements: Vec<String> = self
                    .circuit
                    .elements
                    .iter()
                    .filter(|el| {
                        el.kind
                            .nodes()
                            .iter()
                            .any(|&n| self.circuit.node_names[n] == name)
                    })
                    .map(|el| el.name.clone())
                    .take(4)
                    .collect();
                SimError::NonFinite {
                    t,
                    location: Location::Node { name, elements },
                }
            }
            e => e,
        }
    }

    /// Record the present time point: to the sink, or into the block (handed over when full).
    fn record(&mut self, sink: &mut dyn Sink) -> Result<bool, SimError> {
        if self.block.on() {
            return self.record_in_block(sink);
        }
        gather_row(&self.eng, &self.gather, &self.plans, &mut self.pvals);
        let t = self.time();
        // one pass over the row: a non-finite probe value (an overflowing current or difference
        // of finite node voltages) fails the run before the row reaches the sink
        if !all_finite(&self.pvals) {
            let i = self.pvals.iter().position(|v| !v.is_finite());
            return Err(self.non_finite_probe(i.unwrap_or(0)));
        }
        sink.record(t, &self.pvals)
            .map_err(|e| SimError::Sink { t, source: e })
    }

    /// [`Simulation::record`] of a block sink: the row into the block, the block to the sink when
    /// full. The same values, checked the same way, as the row the sink would get.
    #[inline]
    fn record_in_block(&mut self, sink: &mut dyn Sink) -> Result<bool, SimError> {
        let t = self.time();
        let row = self.block.next_row();
        row[0] = t;
        gather_row(&self.eng, &self.gather, &self.plans, &mut row[1..]);
        if !all_finite(&row[1..]) {
            // (not kept: the rows before it are handed over when the run ends)
            let i = row[1..].iter().position(|v| !v.is_finite());
            return Err(self.non_finite_probe(i.unwrap_or(0)));
        }
        if self.block.keep() {
            return self.flush(sink);
        }
        Ok(true)
    }

    /// Hand the rows of the block to the sink; whether to go on.
    fn flush(&mut self, sink: &mut dyn Sink) -> Result<bool, SimError> {
        if !self.block.pending() {
            return Ok(true);
        }
        let (n, rows) = self.block.take();
        sink.record_rows(n, rows).map_err(|e| SimError::Sink {
            t: e.t,
            source: e.source,
        })
    }
}

impl Simulation {
    /// The error for the non-finite value of probe `i` in the recorded row, naming the probe.
    #[cold]
    fn non_finite_probe(&self, i: usize) -> SimError {
        let node = |n: NodeId| self.circuit.node_names[n.index()].clone();
        let element = |e: ElementId| self.circuit.elements[e.index()].name.clone();
        let location = match self.probes[i] {
            Probe::Voltage(a, b) => Location::NodePair {
                a: node(a),
                b: node(b),
            },
            Probe::Current(e) | Probe::SwitchState(e) => Location::Element { name: element(e) },
            Probe::WindingCurrent(e, k) => Location::Winding {
                name: element(e),
                winding: k + 1,
            },
            Probe::LineCurrent(e, _) | Probe::Energy(e) | Probe::Flux(e) => {
                Location::Element { name: element(e) }
            }
        };
        SimError::NonFinite {
            t: self.time(),
            location,
        }
    }
}

/// The probes' values into `out`: one engine's compiled gather, or each probe's plan over the
/// engines of a split network (shared by the row and the block paths of `record`).
#[inline]
fn gather_row(eng: &Net, gather: &Gather, plans: &[Plan], out: &mut [f64]) {
    match eng {
        Net::One(e) => e.gather(gather, out),
        Net::Many(m) if m.on_tape() => m.tape_row(out),
        Net::Many(_) => {
            for (v, p) in out.iter_mut().zip(plans) {
                *v = eng.plan_value(p);
            }
        }
    }
}
