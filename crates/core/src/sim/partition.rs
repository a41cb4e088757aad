//! Subnetworks (issue 20): a circuit split at its lines (`Circuit::split`) runs as one [`Engine`]
//! per part, each with its own pattern, ordering, factorisation cache, switching events and
//! interpolation. Every grid step advances all parts (without controllers, every block of up to
//! [`Partition::lookahead`] steps, each part's probe values on its [`Tape`]): in order, or, when [`SimOptions::parallel`]
//! and the network is large enough, on the rayon pool the run is called in. There, on a machine
//! with more than one core, the parts run on worker jobs started at the first parallel step and
//! kept until the network is dropped, met at each step or block by a spin-then-park barrier (`sim::team`:
//! a rayon fork-join per step cost more than a 2-thread run saves on a 400-bus grid); on one core,
//! by rayon's parallel iterator. The lines' ring buffers of all parts are one store
//! (`elements::waves`), a cut line's ring in it once: each part writes its own end's wave of the
//! step there, and reads a cut line's history at least [`CUT_MIN_STEPS`] back, so only from
//! finished grid steps, also when it interpolates a switching instant of its own
//! (`docs/models.md`, Subnetworks). No I/O; no threads but the pool's.

use rayon::prelude::*;

use super::probes::ProbePlan;
use super::team::Team;
use super::{Engine, Probe, RunStats, SimOptions};
use crate::circuit::split::{CutLine, Grouping, Split, CUT_MIN_STEPS};
use crate::elements::waves::Waves;
use crate::elements::ElemRef;
use crate::{Circuit, ControlIo, Controller, CoreError, ElementId, NodeId, SimError};

/// The nodes an engine of a split network has at least: below it an engine's fixed cost per step
/// outweighs its solve (measured, `docs/performance.md`, Subnetworks).
pub const SPLIT_NODES: usize = 64;

/// The most engines of an automatic split ([`SplitMode::Auto`]): the parts between lines are
/// grouped in node order into this many engines of about equal node counts. Every cut line costs
/// memory traffic that a line inside an engine does not (measured, `docs/performance.md`,
/// Subnetworks), so a few large engines beat many small ones on any thread count; the count does
/// not depend on the threads, so that the results do not either.
pub const SPLIT_ENGINES: usize = 8;

/// Run the parts that meet every step (a run with controllers) in parallel only when their solved
/// unknowns add up to at least this many (below it the dispatch costs more than it saves:
/// `docs/performance.md`).
pub const PARALLEL_MIN_UNKNOWNS: u64 = 300;

/// The most grid steps of a block between two meetings of the parts ([`Partition::lookahead`]):
/// the tapes hold this many rows of probe values, and a cut line's ring this many more entries.
/// A block of 149 steps already runs a 2 000-bus grid's part in its core's cache (measured,
/// `docs/performance.md`, issue 20, round 7); longer ones would only cost memory.
pub(crate) const MAX_BLOCK_STEPS: u64 = 1024;

/// Run the parts of a split network that advance in blocks of steps (a run without controllers)
/// in parallel when their solved unknowns add up to at least this many: a block is up to
/// hundreds of steps of work per meeting. Measured (`docs/performance.md`, issue 20, round 7):
/// 2 threads against 1, 16 unknowns in 3 engines 1.2x, 31 in 6 engines 1.5x, 61 (the 20-bus grid)
/// 1.6-1.9x; 2 unknowns in 2 engines 0.8-1.0x.
pub const PARALLEL_MIN_UNKNOWNS_BLOCKS: u64 = 16;

/// Whether and how finely to split a circuit into subnetworks at its lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SplitMode {
    /// At most [`SPLIT_ENGINES`] engines of about equal node counts, each of at least
    /// [`SPLIT_NODES`] nodes (one engine when that leaves one).
    Auto,
    /// Never: one engine.
    Never,
    /// Every part between lines its own engine.
    Always,
    /// Engines of at least this many nodes.
    MinNodes(usize),
}

impl SplitMode {
    /// How the parts are grouped into engines, `None` for no split.
    pub(crate) fn grouping(self) -> Option<Grouping> {
        match self {
            SplitMode::Auto => Some(Grouping::Balanced {
                engines: SPLIT_ENGINES,
                min_nodes: SPLIT_NODES,
            }),
            SplitMode::Never => None,
            SplitMode::Always => Some(Grouping::MinNodes(1)),
            SplitMode::MinNodes(n) => Some(Grouping::MinNodes(n.max(1))),
        }
    }
}

/// One mode of a cut line: where its waves live in the two parts' buffers.
#[derive(Debug, Clone, Copy)]
struct Link {
    /// The part of end 1 and of end 2.
    parts: [u32; 2],
    /// The mode (global index) in each part's lines.
    mode: [u32; 2],
}

/// The parts of a split network and the lines between them.
#[derive(Debug)]
pub(crate) struct Partition {
    /// One engine per part (boxed: a parallel step hands them to the team and back).
    pub engines: Vec<Box<Engine>>,
    /// The split (node and element maps, cut lines).
    split: Split,
    /// The cut lines' modes.
    links: Vec<Link>,
    /// Each part's error of the present step.
    errs: Vec<Option<SimError>>,
    /// Run the parts on the rayon pool when they meet every step ...
    parallel: bool,
    /// ... and when they advance in blocks ([`PARALLEL_MIN_UNKNOWNS_BLOCKS`]).
    parallel_blocks: bool,
    /// ... on worker jobs kept across meetings (on a machine of more than one core).
    keep_workers: bool,
    /// Those workers, from the first parallel step on.
    team: Option<Team>,
    /// The first controller error of the present control call.
    ctrl_err: Option<SimError>,
    /// Whether the first `run` has recorded t = 0.
    pub started: bool,
    /// Wall time of the `run` calls, ns.
    pub run_ns: u64,
    /// The grid steps every part can take before it needs another part's result: one less than
    /// the shortest cut line's whole steps of travel time (1: the parts meet every step).
    pub lookahead: u64,
    /// Each planned probe's place on the tapes ([`Partition::prepare_tapes`]).
    tape_map: Vec<TapeRef>,
    /// While a block's rows are handed over: the step of the block whose values `t`, `step` and
    /// the probes read (from the tapes).
    cursor: Option<usize>,
    /// The grid steps taken before the present block.
    block_base: u64,
    /// The times the parts met (`advance` and `advance_block` calls).
    meetings: u64,
}

/// A simulation's network: one engine, or the parts of a split network.
#[derive(Debug)]
pub(crate) enum Net {
    One(Box<Engine>),
    Many(Box<Partition>),
}

/// How a probe is evaluated in either kind of network.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Plan {
    One(ProbePlan),
    Many(MultiPlan),
}

impl Net {
    /// The one engine (only called on the path of an unsplit network).
    #[inline]
    pub(crate) fn one(&mut self) -> &mut Engine {
        match self {
            Net::One(e) => e,
            Net::Many(_) => unreachable!("the one-engine path of a split network"),
        }
    }

    /// The parts (only called on the path of a split network).
    #[inline]
    pub(crate) fn many(&mut self) -> &mut Partition {
        match self {
            Net::Many(m) => m,
            Net::One(_) => unreachable!("the split path of a one-engine network"),
        }
    }

    /// The value of a planned probe.
    #[inline]
    pub(crate) fn plan_value(&self, p: &Plan) -> f64 {
        match (self, p) {
            (Net::One(e), Plan::One(q)) => e.plan_value(q),
            (Net::Many(m), Plan::Many(q)) => m.plan_value(q),
            _ => f64::NAN,
        }
    }
}

/// How a probe of a split network is evaluated.
#[derive(Debug, Clone, Copy)]
pub(crate) enum MultiPlan {
    /// In one part.
    One(u32, ProbePlan),
    /// A voltage between nodes of two parts: the first node's voltage minus the second's.
    Diff(u32, ProbePlan, u32, ProbePlan),
}

/// One part's probe values over the steps of a block: a split network without controllers
/// advances each part several grid steps before the parts meet ([`Partition::lookahead`]), and
/// the rows of those steps are assembled from the tapes afterwards ([`Partition::tape_row`]).
#[derive(Debug, Default)]
pub(crate) struct Tape {
    /// The part's plans, in the order of their values in a step's entry.
    plans: Vec<ProbePlan>,
    /// The time of each step of the block, s.
    t: Vec<f64>,
    /// Step `j`'s values: `vals[j * plans.len()..][..plans.len()]`.
    vals: Vec<f64>,
    /// The steps of the present block done.
    done: usize,
}

impl Engine {
    /// Advance up to `steps` grid steps (at most the tape's length), each step's time and probe
    /// values onto the tape; at the first error, the tape holds the steps before it.
    fn advance_block(&mut self, steps: u64) -> Result<(), SimError> {
        self.tape.done = 0;
        let np = self.tape.plans.len();
        for j in 0..(steps as usize).min(self.tape.t.len()) {
            self.advance::<true>()?;
            self.check_finite()?;
            self.tape.t[j] = self.t;
            for a in 0..np {
                let p = self.tape.plans[a];
                let v = self.plan_value(&p);
                self.tape.vals[j * np + a] = v;
            }
            self.tape.done = j + 1;
        }
        Ok(())
    }

    /// One grid step (`steps` = 0) or a block of `steps` on the tape; an error to `err`.
    #[inline]
    pub(super) fn advance_part(&mut self, steps: u64, err: &mut Option<SimError>) {
        let r = match steps {
            0 => self.advance::<true>().and_then(|()| self.check_finite()),
            n => self.advance_block(n),
        };
        if let Err(x) = r {
            *err = Some(x);
        }
    }
}

/// Where a planned probe's values are on the tapes: the part and the entry, or two of them for a
/// voltage between parts.
#[derive(Debug, Clone, Copy)]
enum TapeRef {
    One(u32, u32),
    Diff(u32, u32, u32, u32),
}

/// The mode of line `id` (of `eng`) at local mode `k`.
fn line_mode(eng: &Engine, id: ElementId, k: usize) -> u32 {
    match eng.elem[id.index()] {
        ElemRef::Line { port0, .. } => {
            let l = eng.lines.line[port0 as usize] as usize;
            eng.lines.mode0[l] + k as u32
        }
        _ => unreachable!("a cut line compiles to a line"),
    }
}

impl Partition {
    /// Compile every part of `split` (of `c`) with `opts` and exchange the initial waves.
    pub(crate) fn build(c: &Circuit, split: Split, opts: SimOptions) -> Result<Self, CoreError> {
        // the whole circuit's floating nodes and islands, as one engine would report them
        super::compile::topology::auto_ground(c)?;
        let mut o = opts.clone();
        o.profile = false;
        let mut engines = (split.parts.iter())
            .map(|p| Engine::build(p, o.clone()).map(Box::new))
            .collect::<Result<Vec<_>, _>>()?;
        // each part steps only its own end of a cut line (the other end's waves come from
        // `exchange`), so a cut line costs what it costs in one engine
        for c in &split.cuts {
            for (e, (part, id)) in [c.end1, c.end2].into_iter().enumerate() {
                let eng = &mut engines[part as usize];
                let l = line_index(eng, id);
                eng.lines.near_end_only(l, e);
            }
        }
        let mut links = Vec::new();
        for &CutLine { elem, end1, end2 } in &split.cuts {
            let crate::ElementKind::Line { model, .. } = &c.elements[elem.index()].kind else {
                unreachable!("only lines are cut")
            };
            for k in 0..model.modes.len() {
                links.push(Link {
                    parts: [end1.0, end2.0],
                    mode: [
                        line_mode(&engines[end1.0 as usize], end1.1, k),
                        line_mode(&engines[end2.0 as usize], end2.1, k),
                    ],
                });
            }
        }
        // a part may run `lookahead` steps ahead of another: it reads a cut line's far-end waves
        // of at least `nd - lookahead` steps back, which the other part wrote before the block
        let lookahead = (links.iter())
            .map(|l| engines[l.parts[0] as usize].lines.nd[l.mode[0] as usize])
            .min()
            .map_or(1, |nd| nd.saturating_sub(1).clamp(1, MAX_BLOCK_STEPS));
        // ... and the far end, that far ahead, must not overwrite them: its ring longer by as much
        share_rings(&mut engines, &links, lookahead);
        let nu: u64 = engines.iter().map(|e| e.nu as u64).sum();
        let parallel = opts.parallel && nu >= PARALLEL_MIN_UNKNOWNS;
        let parallel_blocks = opts.parallel && nu >= PARALLEL_MIN_UNKNOWNS_BLOCKS;
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let mut p = Partition {
            errs: (0..engines.len()).map(|_| None).collect(),
            engines,
            split,
            links,
            parallel,
            parallel_blocks,
            keep_workers: (parallel || parallel_blocks) && cores > 1,
            team: None,
            ctrl_err: None,
            started: false,
            run_ns: 0,
            lookahead,
            tape_map: Vec::new(),
            cursor: None,
            block_base: 0,
            meetings: 0,
        };
        p.exchange_initial();
        Ok(p)
    }

    /// Copy each cut line's initial end waves (read for the steps before the start) into the
    /// other part: end 1's from its part into end 2's, and back.
    fn exchange_initial(&mut self) {
        let engines = &mut self.engines;
        for l in &self.links {
            let [pa, pb] = l.parts.map(|p| p as usize);
            let [ma, mb] = l.mode.map(|m| m as usize);
            let w1 = engines[pa].lines.w0[2 * ma];
            let w2 = engines[pb].lines.w0[2 * mb + 1];
            engines[pa].lines.w0[2 * ma + 1] = w2;
            engines[pb].lines.w0[2 * mb] = w1;
        }
    }

    /// Each part's nodes and elements as the whole circuit's (`whole`, the circuit split).
    pub(crate) fn in_whole<'a>(&self, whole: &'a Circuit) -> Vec<super::init::InWhole<'a>> {
        let mut maps: Vec<super::init::InWhole<'a>> = (self.split.parts.iter())
            .map(|p| super::init::InWhole {
                whole,
                node: vec![NodeId::GROUND; p.node_count()],
                elem: vec![ElementId(0); p.element_count()],
            })
            .collect();
        for (n, &(p, id)) in self.split.node.iter().enumerate().skip(1) {
            maps[p as usize].node[id.index()] = NodeId(n as u32);
        }
        for (e, &(p, id)) in self.split.elem.iter().enumerate() {
            maps[p as usize].elem[id.index()] = ElementId(e as u32);
        }
        // a cut line's copy in the part of its end 2
        for c in &self.split.cuts {
            maps[c.end2.0 as usize].elem[c.end2.1.index()] = c.elem;
        }
        maps
    }

    /// The present time, s.
    pub(crate) fn t(&self) -> f64 {
        match self.cursor {
            Some(j) => self.engines[0].tape.t[j],
            None => self.engines[0].t,
        }
    }

    /// Grid steps taken.
    pub(crate) fn step(&self) -> u64 {
        match self.cursor {
            Some(j) => self.block_base + j as u64 + 1,
            None => self.engines[0].step,
        }
    }

    /// Settle the initial states of every part (due commands at t = 0).
    pub(crate) fn start(&mut self) -> Result<(), SimError> {
        for e in &mut self.engines {
            e.started = true;
            e.apply_due(true).map_err(|er| er.at(0.0))?;
        }
        Ok(())
    }

    /// Advance every part one grid step (the cut lines' waves go through their shared rings). A
    /// failure is the earliest one (the lowest part at equal times), so it does not depend on the
    /// thread count.
    pub(crate) fn advance(&mut self) -> Result<(), SimError> {
        self.advance_parts(0);
        if self.errs.iter().any(Option::is_some) {
            return Err(self.first_error());
        }
        Ok(())
    }

    /// Advance every part `steps` grid steps (at most the tapes' length, `prepare_tapes`) without
    /// meeting, each step's probe values onto its tape: the steps whose rows are on every tape,
    /// and the earliest error (the lowest part at equal times), after which no part went on.
    /// The same states, bit for bit, as that many calls of `advance`: a part reads another's
    /// waves only at least `lookahead` steps old, written before the block.
    pub(crate) fn advance_block(&mut self, steps: u64) -> (usize, Option<SimError>) {
        debug_assert!(steps >= 1 && steps <= self.lookahead);
        self.block_base = self.step();
        self.advance_parts(steps);
        let rows = self.engines.iter().map(|e| e.tape.done).min().unwrap_or(0);
        match self.errs.iter().any(Option::is_some) {
            true => (rows, Some(self.first_error())),
            false => (rows, None),
        }
    }

    /// Every part one step (`steps` = 0) or a block of `steps`: on the team, the pool or in order.
    fn advance_parts(&mut self, steps: u64) {
        self.meetings += 1;
        let parallel = match steps {
            0 => self.parallel,
            _ => self.parallel_blocks,
        };
        if parallel && self.keep_workers && self.team.is_none() {
            match rayon::current_num_threads() {
                t if t > 1 => self.team = Some(Team::start(self.engines.len(), t)),
                _ => self.keep_workers = false,
            }
        }
        let one = |(e, err): (&mut Box<Engine>, &mut Option<SimError>)| e.advance_part(steps, err);
        match (parallel, &self.team) {
            (true, Some(team)) => team.advance(&mut self.engines, &mut self.errs, steps),
            (true, None) => {
                let per = self
                    .engines
                    .len()
                    .div_ceil(rayon::current_num_threads().max(1));
                (self.engines.par_iter_mut().zip(self.errs.par_iter_mut()))
                    .with_min_len(per.max(1))
                    .for_each(one)
            }
            (false, _) => self
                .engines
                .iter_mut()
                .zip(self.errs.iter_mut())
                .for_each(one),
        }
    }

    /// Put the probes of `plans` on the parts' tapes, for blocks of up to `lookahead` steps
    /// (allocates only when they need more room than a previous run's).
    pub(crate) fn prepare_tapes(&mut self, plans: &[Plan]) {
        let steps = self.lookahead as usize;
        for e in &mut self.engines {
            e.tape.plans.clear();
        }
        self.tape_map.clear();
        let put = |engines: &mut [Box<Engine>], k: u32, q: ProbePlan| {
            let plans = &mut engines[k as usize].tape.plans;
            plans.push(q);
            plans.len() as u32 - 1
        };
        for p in plans {
            let r = match p {
                Plan::Many(MultiPlan::One(k, q)) => {
                    TapeRef::One(*k, put(&mut self.engines, *k, *q))
                }
                Plan::Many(MultiPlan::Diff(ka, qa, kb, qb)) => {
                    let a = put(&mut self.engines, *ka, *qa);
                    TapeRef::Diff(*ka, a, *kb, put(&mut self.engines, *kb, *qb))
                }
                Plan::One(_) => unreachable!("a split network's plans are `Many`"),
            };
            self.tape_map.push(r);
        }
        for e in &mut self.engines {
            e.tape.t.resize(steps, 0.0);
            e.tape.vals.resize(steps * e.tape.plans.len(), 0.0);
            e.tape.done = 0;
        }
    }

    /// Read the tapes at step `j` of the present block (`Some`) or the present state (`None`):
    /// [`Partition::t`], [`Partition::step`] and the row of [`Partition::tape_row`].
    pub(crate) fn set_cursor(&mut self, j: Option<usize>) {
        self.cursor = j;
    }

    /// Whether the probes read the tapes ([`Partition::set_cursor`]).
    #[inline]
    pub(crate) fn on_tape(&self) -> bool {
        self.cursor.is_some()
    }

    /// The probe values of step `cursor` of the block (as `plan_value` of each plan of
    /// `prepare_tapes` would have given after that step) into `out`.
    pub(crate) fn tape_row(&self, out: &mut [f64]) {
        let j = self.cursor.unwrap_or(0);
        let val = |k: u32, a: u32| {
            let t = &self.engines[k as usize].tape;
            t.vals[j * t.plans.len() + a as usize]
        };
        for (v, r) in out.iter_mut().zip(&self.tape_map) {
            *v = match *r {
                TapeRef::One(k, a) => val(k, a),
                TapeRef::Diff(ka, a, kb, b) => val(ka, a) - val(kb, b),
            };
        }
    }

    /// The earliest error of the step (cold path: takes them all).
    #[cold]
    fn first_error(&mut self) -> SimError {
        let mut best: Option<SimError> = None;
        for e in self.errs.iter_mut().filter_map(Option::take) {
            let t = |e: &SimError| match e {
                SimError::Singular { t, .. }
                | SimError::Chatter { t, .. }
                | SimError::NonFinite { t, .. }
                | SimError::Control { t, .. }
                | SimError::Sink { t, .. } => *t,
                #[allow(unreachable_patterns)]
                _ => f64::INFINITY,
            };
            if best.as_ref().is_none_or(|b| t(&e) < t(b)) {
                best = Some(e);
            }
        }
        best.expect("an error was recorded")
    }

    /// The evaluation plan of probe `p` (an id of the whole circuit, checked by the caller).
    pub(crate) fn plan(&self, p: Probe) -> MultiPlan {
        let node = |n: NodeId| self.split.node[n.index()];
        let one = |(k, q): (u32, Probe)| MultiPlan::One(k, self.engines[k as usize].plan(q));
        match p {
            Probe::Voltage(a, b) => {
                let ((pa, a), (pb, b)) = (node(a), node(b));
                if pa == pb || b == NodeId::GROUND {
                    one((pa, Probe::Voltage(a, b)))
                } else if a == NodeId::GROUND {
                    one((pb, Probe::Voltage(a, b)))
                } else {
                    let g = NodeId::GROUND;
                    let ea = &self.engines[pa as usize];
                    let eb = &self.engines[pb as usize];
                    MultiPlan::Diff(
                        pa,
                        ea.plan(Probe::Voltage(a, g)),
                        pb,
                        eb.plan(Probe::Voltage(b, g)),
                    )
                }
            }
            Probe::Current(e) => {
                let (part, id) = self.elem_of(e, 0);
                one((part, Probe::Current(id)))
            }
            Probe::LineCurrent(e, k) => {
                let (part, id) = self.elem_of(e, k);
                one((part, Probe::LineCurrent(id, k)))
            }
            Probe::WindingCurrent(e, k) => {
                let (part, id) = self.split.elem[e.index()];
                one((part, Probe::WindingCurrent(id, k)))
            }
            Probe::SwitchState(e) => {
                let (part, id) = self.split.elem[e.index()];
                one((part, Probe::SwitchState(id)))
            }
            Probe::Energy(e) => {
                let (part, id) = self.split.elem[e.index()];
                one((part, Probe::Energy(id)))
            }
            Probe::Flux(e) => {
                let (part, id) = self.split.elem[e.index()];
                one((part, Probe::Flux(id)))
            }
        }
    }

    /// The part and id of element `e`'s terminal `k` (a cut line's end 2 is in its own part).
    fn elem_of(&self, e: ElementId, k: usize) -> (u32, ElementId) {
        match self.split.cuts.binary_search_by_key(&e, |c| c.elem) {
            Ok(i) => {
                let c = &self.split.cuts[i];
                let n = self.engines[c.end1.0 as usize].lines.n
                    [line_index(&self.engines[c.end1.0 as usize], c.end1.1)]
                    as usize;
                if k < n {
                    c.end1
                } else {
                    c.end2
                }
            }
            Err(_) => self.split.elem[e.index()],
        }
    }

    /// The value of a planned probe.
    #[inline]
    pub(crate) fn plan_value(&self, p: &MultiPlan) -> f64 {
        match p {
            MultiPlan::One(k, q) => self.engines[*k as usize].plan_value(q),
            MultiPlan::Diff(ka, qa, kb, qb) => {
                self.engines[*ka as usize].plan_value(qa)
                    - self.engines[*kb as usize].plan_value(qb)
            }
        }
    }

    /// The value of probe `p` now.
    pub(crate) fn probe(&self, p: Probe) -> f64 {
        self.plan_value(&self.plan(p))
    }

    /// The statistics of all parts: counts summed, the largest part's figures as maxima.
    pub(crate) fn stats(&self) -> RunStats {
        let mut s = RunStats::default();
        for e in &self.engines {
            let f = &e.fact;
            let st = &e.stats;
            s.resolves += st.resolves;
            s.factorisations += st.factorisations;
            s.cache_hits += st.cache_hits;
            s.cached_states += f.cache.len() as u64;
            s.interpolated_events += st.interpolated_events;
            s.placed_driven_events += st.placed_driven_events;
            s.damped_corners += st.damped_corners;
            s.split_corners += st.split_corners;
            s.max_resolves_in_step = s.max_resolves_in_step.max(st.max_resolves_in_step);
            s.unknowns += e.nu as u64;
            s.lu_nonzeros += f.cache.factors[f.active].nonzeros() as u64;
            let cp = f.cache.factors[f.active].critical_path() as u64;
            s.solve_critical_path = s.solve_critical_path.max(cp);
            s.solves += st.solves;
            s.subnetworks += st.subnetworks;
            s.largest_subnetwork = s.largest_subnetwork.max(st.largest_subnetwork);
            s.phases.factorise_ns += st.phases.factorise_ns;
        }
        s.steps = self.engines[0].stats.steps;
        s.parts = self.engines.len() as u64;
        s.block_steps = self.lookahead;
        s.meetings = self.meetings;
        s
    }

    /// Call the controllers due at this step (all when `first`); the first controller error
    /// fails the run.
    pub(crate) fn call_controllers(
        &mut self,
        controllers: &mut [&mut dyn Controller],
        first: bool,
    ) -> Result<(), SimError> {
        let step = self.step();
        for c in controllers.iter_mut() {
            let p = c.period_steps().max(1) as u64;
            if first || step % p == 0 {
                let t = self.t();
                let mut io = ControlIo::many(self);
                c.update(t, &mut io);
            }
        }
        match self.ctrl_err.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Move a part's new controller error to the network's (the first one kept).
    fn take_ctrl_err(&mut self, part: u32) {
        if let Some(super::ControlError { t, message }) =
            self.engines[part as usize].ctrl_err.take()
        {
            if self.ctrl_err.is_none() {
                self.ctrl_err = Some(SimError::Control { t, message });
            }
        }
    }

    /// Voltage of node `n`, V.
    pub(crate) fn node_voltage(&self, n: NodeId) -> f64 {
        match self.split.node.get(n.index()) {
            Some(&(p, m)) => self.engines[p as usize].node_voltage(m),
            None => f64::NAN,
        }
    }

    /// Current of element `e`, A (terminal 0 of a line).
    pub(crate) fn element_current(&self, e: ElementId) -> f64 {
        match self.split.elem.get(e.index()) {
            Some(&(p, m)) => self.engines[p as usize].element_current(m, 0),
            None => f64::NAN,
        }
    }

    /// Whether switch `e` conducts.
    pub(crate) fn switch_state(&self, e: ElementId) -> bool {
        match self.split.elem.get(e.index()) {
            Some(&(p, m)) => self.engines[p as usize].switch_state(m),
            None => false,
        }
    }

    /// A gate command for element `e` (see `Engine::set_gate`).
    pub(crate) fn set_gate(&mut self, e: ElementId, on: bool, edge_time: Option<f64>) {
        let (p, m) = self.lookup(e);
        self.engines[p as usize].set_gate(m, on, edge_time);
        self.take_ctrl_err(p);
    }

    /// The value of an External source `e` (see `Engine::set_source`).
    pub(crate) fn set_source(&mut self, e: ElementId, value: f64) {
        let (p, m) = self.lookup(e);
        self.engines[p as usize].set_source(m, value);
        self.take_ctrl_err(p);
    }

    /// The part and id of `e`; an id not of the circuit goes to part 0 unchanged (it is not of
    /// that part either, which reports it under its own index).
    fn lookup(&self, e: ElementId) -> (u32, ElementId) {
        (self.split.elem.get(e.index()).copied()).unwrap_or((0, e))
    }
}

/// Put the ring buffers of all engines' lines into one store, in engine order and each engine's
/// modes in order, a cut line's ring once (where its first engine has it), with the values the
/// engines hold (each the waves of the ends it steps), and point every engine at it. A cut line's
/// ring is `grow` entries longer than its compile made it (a part may run that far ahead).
fn share_rings(engines: &mut [Box<Engine>], links: &[Link], grow: u64) {
    // per engine and mode: the cut link it is an end of
    let mut link_of: Vec<Vec<Option<usize>>> = (engines.iter())
        .map(|e| vec![None; e.lines.g.len()])
        .collect();
    for (k, l) in links.iter().enumerate() {
        for e in 0..2 {
            link_of[l.parts[e] as usize][l.mode[e] as usize] = Some(k);
        }
    }
    let mut link_off: Vec<Option<usize>> = vec![None; links.len()];
    let mut boffs: Vec<Vec<usize>> = Vec::with_capacity(engines.len());
    let mut len = 0usize;
    for (eng, links_here) in engines.iter().zip(&link_of) {
        let mut b = Vec::with_capacity(links_here.len());
        for (m, link) in links_here.iter().enumerate() {
            let fresh = |len: &mut usize, grow: u64| {
                let at = *len;
                *len += 2 * (eng.lines.cap[m] + grow) as usize;
                at
            };
            b.push(match *link {
                Some(k) => *link_off[k].get_or_insert_with(|| fresh(&mut len, grow)),
                None => fresh(&mut len, 0),
            });
        }
        boffs.push(b);
    }
    let store = Waves::zeros(len);
    for ((eng, boff), links_here) in engines.iter_mut().zip(boffs).zip(&link_of) {
        let lines = &mut eng.lines;
        for (m, &to) in boff.iter().enumerate() {
            let (lo, hi) = lines.ends[lines.mode_line(m)];
            for slot in 0..lines.cap[m] as usize {
                for e in lo as usize..hi as usize {
                    let v = lines.buf.get(lines.boff[m] + 2 * slot + e);
                    store.set(to + 2 * slot + e, v);
                }
            }
        }
        lines.boff = boff;
        for (m, link) in links_here.iter().enumerate() {
            if link.is_some() {
                lines.cap[m] += grow;
            }
        }
        lines.buf_len = store.len();
        lines.buf = store.share();
    }
}

/// The line index of line element `id` in `eng`.
fn line_index(eng: &Engine, id: ElementId) -> usize {
    match eng.elem[id.index()] {
        ElemRef::Line { port0, .. } => eng.lines.line[port0 as usize] as usize,
        _ => unreachable!("a cut line compiles to a line"),
    }
}

const _: () = assert!(CUT_MIN_STEPS >= 2.0);
