//! The simulation: compiles a [`Circuit`] into flat struct-of-arrays companion models, runs the
//! fixed-step trapezoidal step loop with interpolated switching, critical damping adjustment, the
//! factorisation cache, controllers and sinks.

use std::collections::HashMap;
use std::time::Instant;

use crate::circuit::ElementKind;
use crate::solver::{Factor, FactorCache, FactorError, Pattern, PatternBuilder};
use crate::{
    Circuit, ControlIo, Controller, CoreError, ElementId, NodeId, SimError, Sink, Waveform,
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
    /// 1 if the switch / diode / IGBT pair conducts, else 0.
    SwitchState(ElementId),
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
    /// Largest number of re-solves within one step.
    pub max_resolves_in_step: u32,
    /// Solved unknowns of the nodal system (free nodes and source branch currents).
    pub unknowns: u64,
    /// Nonzeros of L + U of the active factorisation (diagonal included).
    pub lu_nonzeros: u64,
    /// Longest chain of dependent updates in a forward + backward substitution of the active
    /// factorisation (the latency bound of one solve, in multiply-subtract operations).
    pub solve_critical_path: u64,
    /// Solves (grid steps, half steps of damping and re-solves after switching).
    pub solves: u64,
    /// Where the time went (see [`PhaseTimes`]).
    pub phases: PhaseTimes,
}

/// Wall time by phase of the step loop, ns, cumulative over all `run` calls.
///
/// `run_ns` and `factorise_ns` are measured on every call / every factorisation. The other phases are
/// measured only with [`SimOptions::profile`] (else they stay 0), on a pseudo-random sample of about
/// one step in [`PROFILE_SAMPLE`] (a fixed-seed
/// generator: no aliasing with PWM or control periods) and scaled by `steps / sampled_steps`, so that
/// the timing costs two clock reads per phase on sampled steps and one branch elsewhere; they are
/// estimates whose statistical error shrinks with the run length. `run_ns` minus the phases is the
/// loop's own overhead (the finite-value check, step bookkeeping).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PhaseTimes {
    /// Whole `run` calls, ns (measured).
    pub run_ns: u64,
    /// Numeric factorisations on cache misses, with the connectivity check, ns (measured).
    pub factorise_ns: u64,
    /// Source evaluation and history injections (the right-hand side), ns (estimated).
    pub assembly_ns: u64,
    /// Triangular solves, ns (estimated).
    pub solve_ns: u64,
    /// Branch state update from the solution (inductor, capacitor, coupled currents), ns (estimated).
    pub update_ns: u64,
    /// Switching: due commands, event detection, interpolation to event instants, state changes and
    /// factorisation cache look-ups, ns (estimated).
    pub switching_ns: u64,
    /// Controllers, ns (estimated).
    pub controllers_ns: u64,
    /// Probe evaluation and the sink, ns (estimated).
    pub output_ns: u64,
    /// Steps that were timed phase by phase (and kept).
    pub sampled_steps: u64,
    /// Timed steps dropped as outliers (descheduled: more than 20 times the mean sampled step).
    pub dropped_samples: u64,
}

/// About one step in this many is timed phase by phase (see [`PhaseTimes`]).
pub const PROFILE_SAMPLE: u64 = 32;

const PH_ASSEMBLY: usize = 0;
const PH_SOLVE: usize = 1;
const PH_UPDATE: usize = 2;
const PH_SWITCHING: usize = 3;
const PH_CONTROL: usize = 4;
const PH_OUTPUT: usize = 5;
const PH_OTHER: usize = 6;
const NPH: usize = 7;

/// The sampling phase timer. On a sampled step every `lap` adds the time since the previous lap to a
/// phase; on other steps `lap` is a predictable branch. Never allocates.
#[derive(Debug, Clone)]
struct Prof {
    /// Sample steps at all ([`SimOptions::profile`]).
    enabled: bool,
    on: bool,
    last: Option<Instant>,
    acc: [u64; NPH],
    /// Laps of the current sampled step, committed at its end unless it was an outlier.
    step_acc: [u64; NPH],
    rng: u64,
    sampled: u64,
    /// Sampled steps dropped as outliers (the thread was descheduled within them).
    dropped: u64,
    /// Cost of one clock read, ns, subtracted from every lap.
    overhead: u64,
}

impl Prof {
    fn new(enabled: bool) -> Self {
        // the clock's own cost: the smallest of a few back-to-back reads
        let mut overhead = u64::MAX;
        let mut prev = Instant::now();
        for _ in 0..64 {
            let now = Instant::now();
            overhead = overhead.min(now.saturating_duration_since(prev).as_nanos() as u64);
            prev = now;
        }
        Prof {
            enabled,
            on: false,
            last: None,
            acc: [0; NPH],
            step_acc: [0; NPH],
            rng: 0x9E37_79B9_7F4A_7C15,
            sampled: 0,
            dropped: 0,
            overhead,
        }
    }

    /// Decide whether the coming step is timed (xorshift64, about 1 in `PROFILE_SAMPLE`).
    #[inline]
    fn begin_step(&mut self) {
        if !self.enabled {
            return;
        }
        let mut x = self.rng;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.rng = x;
        self.on = x % PROFILE_SAMPLE == 0;
        if self.on {
            self.step_acc = [0; NPH];
            self.last = Some(Instant::now());
        }
    }

    /// Charge the time since the previous lap to `phase`.
    #[inline]
    fn lap(&mut self, phase: usize) {
        if self.on {
            let now = Instant::now();
            if let Some(l) = self.last {
                let ns = now.saturating_duration_since(l).as_nanos() as u64;
                self.step_acc[phase] += ns.saturating_sub(self.overhead);
            }
            self.last = Some(now);
        }
    }

    /// Forget the time since the previous lap (it was measured exactly elsewhere).
    #[inline]
    fn skip(&mut self) {
        if self.on {
            self.last = Some(Instant::now());
        }
    }

    /// Close a sampled step. A step that took more than 20 times the mean of the steps kept so far
    /// (after 64 of them) is dropped: the thread was descheduled in it, which would charge the wait
    /// to one phase (steps with many re-solves stay well within that bound).
    #[inline]
    fn end_step(&mut self) {
        if !self.on {
            return;
        }
        self.lap(PH_OUTPUT);
        self.on = false;
        let total: u64 = self.step_acc.iter().sum();
        let kept: u64 = self.acc.iter().sum();
        if self.sampled >= 64 && total > 20 * kept / self.sampled {
            self.dropped += 1;
            return;
        }
        for (a, s) in self.acc.iter_mut().zip(&self.step_acc) {
            *a += s;
        }
        self.sampled += 1;
    }

    /// The estimated phase times, scaled from the sampled steps to `steps`.
    fn fill(&self, steps: u64, p: &mut PhaseTimes) {
        let scale = |ns: u64| -> u64 {
            if self.sampled == 0 {
                0
            } else {
                (ns as f64 * steps as f64 / self.sampled as f64).round() as u64
            }
        };
        p.assembly_ns = scale(self.acc[PH_ASSEMBLY]);
        p.solve_ns = scale(self.acc[PH_SOLVE]);
        p.update_ns = scale(self.acc[PH_UPDATE]);
        p.switching_ns = scale(self.acc[PH_SWITCHING]);
        p.controllers_ns = scale(self.acc[PH_CONTROL]);
        p.output_ns = scale(self.acc[PH_OUTPUT]);
        p.sampled_steps = self.sampled;
        p.dropped_samples = self.dropped;
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Method {
    Trap,
    BeHalf,
}

/// Interpolatable state at one time point.
#[derive(Debug, Clone)]
struct State {
    /// Solved unknowns, then known node voltages, then ground (0).
    x: Vec<f64>,
    rl_i: Vec<f64>,
    cap_i: Vec<f64>,
    cap_v: Vec<f64>,
    grp_i: Vec<f64>,
    /// History currents of this state for the next trapezoidal step (R-L branches, then capacitors,
    /// then coupled groups; see [`Engine::solve`]), valid when `ih_ok`: the update phase that makes a
    /// state computes them while its branch voltages are at hand, so the next step only reads them.
    ih: Vec<f64>,
    ih_ok: bool,
}

impl State {
    /// `a + (b - a) f`, entry by entry; the history currents are not interpolated (their bits would
    /// differ from the ones computed from the interpolated state) but recomputed by the next step.
    fn lerp(&mut self, a: &State, b: &State, f: f64) {
        fn l(o: &mut [f64], a: &[f64], b: &[f64], f: f64) {
            for ((o, &a), &b) in o.iter_mut().zip(a).zip(b) {
                *o = a + (b - a) * f;
            }
        }
        l(&mut self.x, &a.x, &b.x, f);
        l(&mut self.rl_i, &a.rl_i, &b.rl_i, f);
        l(&mut self.cap_i, &a.cap_i, &b.cap_i, f);
        l(&mut self.cap_v, &a.cap_v, &b.cap_v, f);
        l(&mut self.grp_i, &a.grp_i, &b.grp_i, f);
        self.ih_ok = false;
    }
}

#[derive(Debug, Clone)]
enum SwKind {
    Time {
        times: Vec<f64>,
        next: usize,
        at_zero: bool,
    },
    VSwitch {
        cp: u32,
        cn: u32,
        von: f64,
        voff: f64,
    },
    Gate {
        pending: Option<(bool, f64)>,
    },
    Diode,
}

/// Sine sources sharing frequency, delay and damping share one sin/cos evaluation; on consecutive grid
/// steps it is advanced by an exact rotation (re-evaluated every 1024 steps to bound round-off).
#[derive(Debug, Clone)]
struct SinGroup {
    freq: f64,
    td: f64,
    theta: f64,
    rot_c: f64,
    rot_s: f64,
    grid: u64,
    s: f64,
    c: f64,
}

impl SinGroup {
    fn exact(&self, t: f64) -> (f64, f64) {
        let tt = t - self.td;
        if tt <= 0.0 {
            return (0.0, 1.0);
        }
        let ph = (self.freq * tt).fract() * (2.0 * std::f64::consts::PI);
        ph.sin_cos()
    }

    /// (sin, cos) of the sine argument at `t`, `grid` = Some(n) when t = n dt exactly.
    #[inline]
    fn at(&mut self, t: f64, grid: Option<u64>, dt: f64) -> (f64, f64) {
        match grid {
            Some(n) if n == self.grid => (self.s, self.c),
            Some(n) => {
                let (s, c) = if n == self.grid.wrapping_add(1)
                    && n % 1024 != 0
                    && (n - 1) as f64 * dt > self.td
                {
                    (
                        self.s * self.rot_c + self.c * self.rot_s,
                        self.c * self.rot_c - self.s * self.rot_s,
                    )
                } else {
                    self.exact(t)
                };
                self.grid = n;
                self.s = s;
                self.c = c;
                (s, c)
            }
            None => self.exact(t),
        }
    }
}

/// A diode's event-search data: device index, terminals (a -> b, MNA indices), forward voltage (V) and
/// on-conductance (S), copies of `sw_*[k]`.
#[derive(Debug, Clone, Copy)]
struct DiodeChk {
    k: u32,
    a: u32,
    b: u32,
    vf: f64,
    gon: f64,
}

/// Elementary branch currents (a->b) used to evaluate element and source currents.
#[derive(Debug, Clone, Copy)]
enum Cur {
    Res { a: u32, b: u32, g: f64 },
    Rl(u32),
    Cap(u32),
    Grp(u32),
    Mna(u32),
    Isrc { src: u32 },
    Sw(u32),
}

#[derive(Debug, Clone)]
enum ElemRef {
    None,
    Cur(Cur),
    Chain {
        cur: Cur,
        sign: f64,
    },
    KnownSrc {
        node: u32,
        sign: f64,
    },
    /// A voltage source eliminated into a supernode: `off[k]`.
    OffSrc {
        k: u32,
    },
    Igbt {
        sw: u32,
        d: u32,
    },
    Switch(u32),
    Transformer {
        w1: Cur,
        rm: Option<Cur>,
        grp_off: u32,
        m: u32,
        series: bool,
    },
}

/// The compiled network and its run state.
#[derive(Debug)]
pub(crate) struct Engine {
    pub t: f64,
    pub dt: f64,
    step: u64,
    opts: SimOptions,
    node_map: Vec<u32>,
    derived: Vec<Option<Derived>>,
    names: Vec<String>,
    elem_names: Vec<String>,
    nu: usize,
    ng: usize,
    // companion models
    rl_a: Vec<u32>,
    rl_b: Vec<u32>,
    rl_g: Vec<f64>,
    rl_kt: Vec<f64>,
    rl_kb: Vec<f64>,
    /// Where the capacitors' and the coupled-group ports' history currents start in `State::ih`
    /// (after the R-L branches': one flat array so that the right-hand side is summed row by row
    /// from `inc_class`).
    ih_cap0: usize,
    ih_grp0: usize,
    /// The history currents flowing into the solved rows, grouped by the rows' number of terms:
    /// class `(k, m)` of `inc_class` is the next `m` rows of `inc_rows` with `k` terms each, the next
    /// `k m` entries `(index into State::ih, sign)` of `inc_terms` (+1 into the row, -1 out of it), row
    /// by row in the order the stamps were made. Every row sums its terms from +0.0 in that order; the
    /// inner loop runs the same number of times through a class, so it is predicted.
    inc_class: Vec<(u32, u32)>,
    inc_rows: Vec<u32>,
    inc_terms: Vec<(u32, f64)>,
    cap_a: Vec<u32>,
    cap_b: Vec<u32>,
    cap_g: Vec<f64>,
    grp_m: Vec<u32>,
    grp_off: Vec<u32>,
    grp_moff: Vec<u32>,
    grp_pa: Vec<u32>,
    grp_pb: Vec<u32>,
    grp_y: Vec<f64>,
    grp_ykt: Vec<f64>,
    grp_ylh: Vec<f64>,
    /// Scratch for the coupled groups' port voltages and currents of more than three ports (two
    /// halves of `grp_pa.len()`, indexed like the ports).
    grp_v: Vec<f64>,
    // sources
    src_w: Vec<Waveform>,
    src_ext: Vec<bool>,
    src_val: Vec<f64>,
    /// Sources evaluated generically (not sine, not external).
    src_generic: Vec<u32>,
    sin_groups: Vec<SinGroup>,
    /// (source, group, vo, va, cos(phase), sin(phase)).
    sin_src: Vec<(u32, u32, f64, f64, f64, f64)>,
    known: Vec<(u32, u32, f64)>,
    /// Supernode members in topological order (parents first), see [`Off`].
    off: Vec<Off>,
    /// Per member of `off`: the currents leaving its node through the other elements (`Cur`, sign),
    /// and its child sources (index into `off`).
    off_inc: Vec<Vec<(Cur, f64)>>,
    off_children: Vec<Vec<u32>>,
    /// Range of the offset-value indices in `x` (not nodes).
    offval_range: (u32, u32),
    mna: Vec<(u32, u32)>,
    isrc: Vec<(u32, u32, u32)>,
    // switches
    sw_a: Vec<u32>,
    sw_b: Vec<u32>,
    sw_gon: Vec<f64>,
    sw_goff: Vec<f64>,
    sw_vf: Vec<f64>,
    sw_on: Vec<bool>,
    sw_kind: Vec<SwKind>,
    sw_owner: Vec<u32>,
    /// Per switch, the value slots of its conductance stamp with their signs.
    sw_slots: Vec<Vec<(usize, f64)>>,
    sw_alpha: Vec<f64>,
    /// Devices by kind, so that event detection does not dispatch per device; the diodes with their
    /// (constant) terminals and parameters side by side, read together on every step.
    sw_diodes: Vec<DiodeChk>,
    sw_gates: Vec<u32>,
    sw_others: Vec<u32>,
    /// False only when no gate has a pending command (set by `set_gate`, cleared by the event scan
    /// when it finds none), so that the scan skips the gates on most steps.
    gates_pending: bool,
    /// Devices with a finite event fraction after the last `find_events`.
    ev: Vec<u32>,
    /// Lower bound of the earliest pending gate command or breaker time (s); `apply_due` scans the
    /// devices only once the time reaches it.
    next_due: f64,
    vf_list: Vec<u32>,
    // matrix
    pattern: Pattern,
    base_vals: Vec<f64>,
    vals: Vec<f64>,
    edges: Vec<(u32, u32)>,
    cache: FactorCache,
    active: usize,
    key: Vec<u64>,
    active_key: Vec<u64>,
    // buffers
    cur: State,
    next: State,
    tmp: State,
    inj: Vec<f64>,
    ysc: Vec<f64>,
    elem: Vec<ElemRef>,
    known_inc: Vec<Vec<(Cur, f64)>>,
    /// Known-node index -> position in `known` (u32::MAX for other nodes).
    known_pos: Vec<u32>,
    damp_left: u32,
    ctrl_err: Option<String>,
    pub stats: RunStats,
    prof: Prof,
    started: bool,
}

/// A prepared simulation of a circuit.
pub struct Simulation {
    eng: Engine,
    probes: Vec<Probe>,
    plans: Vec<ProbePlan>,
    pvals: Vec<f64>,
    circuit: Circuit,
}

struct Uf(Vec<usize>);
impl Uf {
    fn new(n: usize) -> Self {
        Uf((0..n).collect())
    }
    fn find(&mut self, mut a: usize) -> usize {
        while self.0[a] != a {
            self.0[a] = self.0[self.0[a]];
            a = self.0[a];
        }
        a
    }
    fn union(&mut self, a: usize, b: usize) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        self.0[ra.max(rb)] = ra.min(rb);
        true
    }
}

/// Invert a small dense matrix (row-major, m x m) by Gauss-Jordan with partial pivoting.
fn invert(m: usize, a: &[f64]) -> Option<Vec<f64>> {
    let mut a = a.to_vec();
    let mut inv = vec![0.0; m * m];
    for i in 0..m {
        inv[i * m + i] = 1.0;
    }
    let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    for c in 0..m {
        let p = (c..m).max_by(|&i, &j| a[i * m + c].abs().total_cmp(&a[j * m + c].abs()))?;
        if a[p * m + c].abs() <= 1e-14 * scale || a[p * m + c].is_nan() {
            return None;
        }
        for k in 0..m {
            a.swap(c * m + k, p * m + k);
            inv.swap(c * m + k, p * m + k);
        }
        let d = 1.0 / a[c * m + c];
        for k in 0..m {
            a[c * m + k] *= d;
            inv[c * m + k] *= d;
        }
        for r in 0..m {
            if r != c {
                let f = a[r * m + c];
                if f != 0.0 {
                    for k in 0..m {
                        a[r * m + k] -= f * a[c * m + k];
                        inv[r * m + k] -= f * inv[c * m + k];
                    }
                }
            }
        }
    }
    Some(inv)
}

fn matmul(m: usize, a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut o = vec![0.0; m * m];
    for i in 0..m {
        for k in 0..m {
            for j in 0..m {
                o[i * m + j] += a[i * m + k] * b[k * m + j];
            }
        }
    }
    o
}

/// A series chain of resistors and uncoupled inductors through nodes that touch nothing else; it is
/// simulated as one R-L branch from `a` to `b` and its inner node voltages are derived.
struct Chain {
    a: usize,
    b: usize,
    /// (element, +1 if oriented a->b along the chain).
    elems: Vec<(usize, f64)>,
    /// (inner node, resistance between a and the node, inductance between a and the node).
    inner: Vec<(usize, f64, f64)>,
    r: f64,
    l: f64,
    ic: f64,
}

fn element_nodes(k: &ElementKind) -> Vec<usize> {
    match k {
        ElementKind::Resistor { a, b, .. }
        | ElementKind::Inductor { a, b, .. }
        | ElementKind::Capacitor { a, b, .. }
        | ElementKind::VoltageSource { pos: a, neg: b, .. }
        | ElementKind::CurrentSource { pos: a, neg: b, .. }
        | ElementKind::TimeSwitch { a, b, .. }
        | ElementKind::GateSwitch { a, b, .. }
        | ElementKind::Diode {
            anode: a,
            cathode: b,
            ..
        }
        | ElementKind::IgbtDiode {
            collector: a,
            emitter: b,
            ..
        } => vec![a.index(), b.index()],
        ElementKind::VoltageSwitch {
            a,
            b,
            ctrl_pos,
            ctrl_neg,
            ..
        } => {
            vec![a.index(), b.index(), ctrl_pos.index(), ctrl_neg.index()]
        }
        ElementKind::Transformer { windings, mid, .. } => {
            let mut v: Vec<usize> = windings
                .iter()
                .flat_map(|w| [w.pos.index(), w.neg.index()])
                .collect();
            v.push(mid.index());
            v.push(mid.index());
            v
        }
        ElementKind::Coupling { .. } => vec![],
    }
}

type ChainEnds = (usize, usize, f64, f64, Option<f64>);

fn find_chains(c: &Circuit, keep: &[bool], coupled: &[bool]) -> Vec<Chain> {
    let elems = &c.elements;
    let nn = c.node_names.len();
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); nn];
    for (ei, e) in elems.iter().enumerate() {
        for n in element_nodes(&e.kind) {
            adj[n].push(ei);
        }
    }
    let ends = |ei: usize| -> Option<ChainEnds> {
        match &elems[ei].kind {
            ElementKind::Resistor { a, b, ohm } => Some((a.index(), b.index(), *ohm, 0.0, None)),
            ElementKind::Inductor { a, b, henry, ic } if !coupled[ei] => {
                Some((a.index(), b.index(), 0.0, *henry, *ic))
            }
            _ => None,
        }
    };
    let candidate = |n: usize| -> bool {
        n != 0
            && !keep[n]
            && adj[n].len() == 2
            && adj[n][0] != adj[n][1]
            && ends(adj[n][0]).is_some()
            && ends(adj[n][1]).is_some()
    };
    let other_at = |n: usize, e: usize| if adj[n][0] == e { adj[n][1] } else { adj[n][0] };
    let mut visited = vec![false; elems.len()];
    let mut chains = Vec::new();
    for ei in 0..elems.len() {
        let Some((p, q, ..)) = ends(ei) else { continue };
        if visited[ei] || (!candidate(p) && !candidate(q)) {
            continue;
        }
        // walk back through p to the chain end
        let (mut e, mut n) = (ei, p);
        let mut steps = 0;
        while candidate(n) && steps <= elems.len() {
            e = other_at(n, e);
            let (ep, eq, ..) = ends(e).expect("chainable");
            n = if ep == n { eq } else { ep };
            steps += 1;
        }
        if steps > elems.len() {
            visited[ei] = true;
            continue;
        }
        let a = n;
        let mut ch = Chain {
            a,
            b: a,
            elems: vec![],
            inner: vec![],
            r: 0.0,
            l: 0.0,
            ic: 0.0,
        };
        let mut ic: Option<f64> = None;
        let mut ok = true;
        let mut cur = a;
        loop {
            let (ep, eq, r, l, eic) = ends(e).expect("chainable");
            let (sign, next) = if ep == cur { (1.0, eq) } else { (-1.0, ep) };
            visited[e] = true;
            ch.elems.push((e, sign));
            ch.r += r;
            ch.l += l;
            if l > 0.0 {
                let v = eic.unwrap_or(0.0) * sign;
                match ic {
                    None => ic = Some(v),
                    Some(x) if x != v => ok = false,
                    _ => {}
                }
            }
            if !candidate(next) || ch.elems.len() > elems.len() {
                ch.b = next;
                break;
            }
            ch.inner.push((next, ch.r, ch.l));
            e = other_at(next, e);
            cur = next;
        }
        ch.ic = ic.unwrap_or(0.0);
        if ok && ch.a != ch.b && !ch.inner.is_empty() {
            chains.push(ch);
        }
    }
    chains
}

/// An eliminated inner node of a series chain: v = v(a) - r_before i - lfrac (v(a) - v(b) - r i).
#[derive(Debug, Clone, Copy)]
struct Derived {
    a: u32,
    b: u32,
    cur: Cur,
    r_before: f64,
    lfrac: f64,
    r: f64,
}

/// A node eliminated into a supernode: v(node) = v(root) + x[val], x[val] = x[parent_val] + sign V,
/// V the value of source `src` between the node and its parent (`parent_val` = the ground index when
/// the parent is the root, whose x is 0). All indices are into `x`.
#[derive(Debug, Clone, Copy)]
struct Off {
    node: u32,
    root: u32,
    val: u32,
    parent_val: u32,
    src: u32,
    /// +1 if `node` is the source's positive terminal, -1 if its negative one.
    sign: f64,
}

/// Whether every value is finite: `v * 0` is 0 for finite `v` and NaN otherwise; eight independent
/// accumulators keep the loop free of a serial dependency chain (it vectorises).
#[inline]
fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 8];
    let mut it = v.chunks_exact(8);
    for c in &mut it {
        for k in 0..8 {
            acc[k] += c[k] * 0.0;
        }
    }
    let mut r = 0.0;
    for &x in it.remainder() {
        r += x * 0.0;
    }
    (acc.iter().sum::<f64>() + r) == 0.0
}

/// Auto-ground conductance for islands coupled to the rest only magnetically, S.
const AUTO_GROUND_G: f64 = 1e-8;

impl Simulation {
    /// Compile `circuit` for time step `opts.dt`. Fails on floating nodes, voltage-source loops and a
    /// singular initial matrix, naming the nodes or elements.
    pub fn new(circuit: Circuit, opts: SimOptions) -> Result<Simulation, CoreError> {
        let eng = Engine::build(&circuit, opts)?;
        Ok(Simulation {
            eng,
            probes: Vec::new(),
            plans: Vec::new(),
            pvals: Vec::new(),
            circuit,
        })
    }

    /// The circuit this simulation was built from.
    pub fn circuit(&self) -> &Circuit {
        &self.circuit
    }

    /// Add a recorded quantity; returns its column index in the sink's value slice.
    pub fn add_probe(&mut self, p: Probe) -> usize {
        self.probes.push(p);
        let plan = match p {
            Probe::Voltage(a, b) => ProbePlan::Voltage(self.eng.node_ref(a), self.eng.node_ref(b)),
            Probe::Current(e) => match self.eng.elem.get(e.index()) {
                Some(ElemRef::Cur(c)) => ProbePlan::Current(*c, None),
                Some(ElemRef::Chain { cur, sign }) => ProbePlan::Current(*cur, Some(*sign)),
                Some(ElemRef::KnownSrc { node, sign }) => {
                    ProbePlan::KnownSrc(self.eng.known_pos[*node as usize], *sign)
                }
                _ => ProbePlan::Other(p),
            },
            _ => ProbePlan::Other(p),
        };
        self.plans.push(plan);
        self.pvals.push(0.0);
        self.probes.len() - 1
    }

    /// Current simulated time, s.
    pub fn time(&self) -> f64 {
        self.eng.t
    }

    /// Statistics so far.
    pub fn stats(&self) -> RunStats {
        let mut s = self.eng.stats;
        s.cached_states = self.eng.cache.len() as u64;
        s.unknowns = self.eng.nu as u64;
        s.lu_nonzeros = self.eng.cache.factors[self.eng.active].nonzeros() as u64;
        s.solve_critical_path = self.eng.cache.factors[self.eng.active].critical_path() as u64;
        self.eng.prof.fill(s.steps, &mut s.phases);
        s
    }

    /// Voltage of node `n` at the current time point, V.
    pub fn node_voltage(&self, n: NodeId) -> f64 {
        self.eng.node_voltage(n)
    }

    /// Current of element `e` at the current time point, A (see [`Probe::Current`]).
    pub fn element_current(&self, e: ElementId) -> f64 {
        self.eng.element_current(e, 0)
    }

    /// Evaluate one probe at the current time point.
    pub fn probe_value(&self, p: Probe) -> f64 {
        self.eng.probe(p)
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
        let r = self.run_inner(t_stop, controllers, sink);
        self.eng.prof.on = false;
        self.eng.stats.phases.run_ns += t0.elapsed().as_nanos() as u64;
        r.map(|()| self.stats())
    }

    fn run_inner(
        &mut self,
        t_stop: f64,
        controllers: &mut [&mut dyn Controller],
        sink: &mut dyn Sink,
    ) -> Result<(), SimError> {
        let n_end = (t_stop / self.eng.dt).round().max(0.0) as u64;
        let k = self.eng.opts.record_every.max(1) as u64;
        if !self.eng.started {
            self.eng.started = true;
            self.eng.apply_due(true).map_err(|e| e.at(0.0))?;
            self.call_controllers(controllers, true)?;
            if !self.record(sink)? {
                return Ok(());
            }
        }
        while self.eng.step < n_end {
            self.eng.prof.begin_step();
            self.eng.advance()?;
            self.eng.check_finite().map_err(|e| self.name_elements(e))?;
            self.eng.prof.lap(PH_OTHER);
            self.call_controllers(controllers, false)?;
            self.eng.prof.lap(PH_CONTROL);
            if self.eng.step % k == 0 && !self.record(sink)? {
                self.eng.prof.end_step();
                break;
            }
            self.eng.prof.end_step();
        }
        Ok(())
    }

    /// Add the elements touching a non-finite node to the error.
    fn name_elements(&self, e: SimError) -> SimError {
        match e {
            SimError::NonFinite { t, location } if location.starts_with("node ") => {
                let node = &location[5..];
                let names: Vec<&str> = self
                    .circuit
                    .elements
                    .iter()
                    .filter(|el| {
                        crate::sim::element_nodes(&el.kind)
                            .iter()
                            .any(|&n| self.circuit.node_names[n] == node)
                    })
                    .map(|el| el.name.as_str())
                    .take(4)
                    .collect();
                let location = if names.is_empty() {
                    location
                } else {
                    format!("{location} (elements {})", names.join(", "))
                };
                SimError::NonFinite { t, location }
            }
            e => e,
        }
    }

    fn call_controllers(
        &mut self,
        controllers: &mut [&mut dyn Controller],
        first: bool,
    ) -> Result<(), SimError> {
        for c in controllers.iter_mut() {
            let p = c.period_steps().max(1) as u64;
            if first || self.eng.step % p == 0 {
                let t = self.eng.t;
                let mut io = ControlIo { eng: &mut self.eng };
                c.update(t, &mut io);
            }
        }
        if let Some(m) = self.eng.ctrl_err.take() {
            return Err(SimError::Control {
                t: self.eng.t,
                message: m,
            });
        }
        Ok(())
    }

    fn record(&mut self, sink: &mut dyn Sink) -> Result<bool, SimError> {
        for (v, p) in self.pvals.iter_mut().zip(&self.plans) {
            *v = match p {
                ProbePlan::Voltage(a, b) => self.eng.node_ref_value(a) - self.eng.node_ref_value(b),
                ProbePlan::Current(c, None) => self.eng.cur_value(*c),
                ProbePlan::Current(c, Some(sign)) => sign * self.eng.cur_value(*c),
                ProbePlan::KnownSrc(k, sign) => self.eng.known_src_current(*k as usize, *sign),
                ProbePlan::Other(p) => self.eng.probe(*p),
            };
        }
        sink.record(self.eng.t, &self.pvals)
            .map_err(|e| SimError::Sink {
                t: self.eng.t,
                source: e,
            })
    }
}

/// Where a node voltage comes from, resolved once per probe.
#[derive(Debug, Clone, Copy)]
enum NodeRef {
    Index(u32),
    Derived(Derived),
    Invalid,
}

/// How a probe is evaluated, resolved once in [`Simulation::add_probe`] (the same arithmetic as
/// [`Engine::probe`], without its look-ups).
#[derive(Debug, Clone, Copy)]
enum ProbePlan {
    Voltage(NodeRef, NodeRef),
    /// An elementary branch current, times the sign of a merged chain's member.
    Current(Cur, Option<f64>),
    /// The current of the known-node source `known[k]`, with the element's sign.
    KnownSrc(u32, f64),
    Other(Probe),
}

/// Errors inside a step before the time is attached.
enum StepErr {
    Singular(Vec<String>),
}
impl StepErr {
    fn at(self, t: f64) -> SimError {
        match self {
            StepErr::Singular(nodes) => SimError::Singular { t, nodes },
        }
    }
}

/// The trapezoidal history current of an R-L branch (conductance `g`, constant `kt`) with voltage
/// `v` and current `i`: one expression for the update phase and [`Engine::history`], whose bits must
/// agree.
#[inline(always)]
fn rl_trap_history(g: f64, kt: f64, v: f64, i: f64) -> f64 {
    g * (v + kt * i)
}

/// The coupled-group kernels for a group of `m` ports, always inlined: called from `by_ports!`
/// with `m` a literal and stack arrays for the scratch (2 and 3 ports: the transformers), the
/// compiler unrolls them and keeps the scratch in registers. Each sum runs from left to right; `y`,
/// `ykt`, `ylh` are the group's m x m matrices, row-major.
mod group {
    /// The update phase: the port voltages `v` at `x`, the port currents after the step
    /// `i[p] = ih[p] + sum_q y[p][q] v[q]`, and their trapezoidal history currents for the next
    /// step (see [`trap`]). `v` and `iv` are scratch of at least `m` values.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn update(
        m: usize,
        (x, pa, pb): (&[f64], &[u32], &[u32]),
        (y, ykt): (&[f64], &[f64]),
        ih: &[f64],
        mut v: impl AsMut<[f64]>,
        mut iv: impl AsMut<[f64]>,
        i_out: &mut [f64],
        ih_out: &mut [f64],
    ) {
        let (v, iv) = (&mut v.as_mut()[..m], &mut iv.as_mut()[..m]);
        voltages(m, x, pa, pb, v);
        let (y, ih) = (&y[..m * m], &ih[..m]);
        for p in 0..m {
            let mut s = ih[p];
            for q in 0..m {
                s += y[p * m + q] * v[q];
            }
            iv[p] = s;
        }
        trap(m, y, ykt, v, iv, ih_out);
        i_out[..m].copy_from_slice(iv);
    }

    /// The trapezoidal history currents of the state with node voltages `x` and port currents `i`
    /// (see [`trap`]); `v` is scratch of at least `m` values.
    #[inline(always)]
    pub(super) fn history(
        m: usize,
        (x, pa, pb): (&[f64], &[u32], &[u32]),
        (y, ykt): (&[f64], &[f64]),
        i: &[f64],
        mut v: impl AsMut<[f64]>,
        ih_out: &mut [f64],
    ) {
        let v = &mut v.as_mut()[..m];
        voltages(m, x, pa, pb, v);
        trap(m, y, ykt, v, i, ih_out);
    }

    /// `v[q] = x[pa[q]] - x[pb[q]]`.
    #[inline(always)]
    fn voltages(m: usize, x: &[f64], pa: &[u32], pb: &[u32], v: &mut [f64]) {
        let (pa, pb, v) = (&pa[..m], &pb[..m], &mut v[..m]);
        for q in 0..m {
            v[q] = x[pa[q] as usize] - x[pb[q] as usize];
        }
    }

    /// The trapezoidal history currents, `ih[p] = sum_q y[p][q] v[q] + ykt[p][q] i[q]` from +0.0.
    #[inline(always)]
    fn trap(m: usize, y: &[f64], ykt: &[f64], v: &[f64], i: &[f64], ih: &mut [f64]) {
        let (y, ykt, v, i, ih) = (&y[..m * m], &ykt[..m * m], &v[..m], &i[..m], &mut ih[..m]);
        for p in 0..m {
            let mut s = 0.0;
            for q in 0..m {
                s += y[p * m + q] * v[q] + ykt[p * m + q] * i[q];
            }
            ih[p] = s;
        }
    }

    /// The backward-Euler (half-step) history currents, `ih[p] = sum_q ylh[p][q] i[q]` from +0.0.
    #[inline(always)]
    pub(super) fn be(m: usize, ylh: &[f64], i: &[f64], ih: &mut [f64]) {
        let (ylh, i, ih) = (&ylh[..m * m], &i[..m], &mut ih[..m]);
        for p in 0..m {
            let mut s = 0.0;
            for q in 0..m {
                s += ylh[p * m + q] * i[q];
            }
            ih[p] = s;
        }
    }
}

/// Run `$body` with `$k` bound to the number of ports `$m` and `$a`, `$b` to scratch of that size:
/// literals and stack arrays for two and three ports (so that the inlined kernels are unrolled),
/// else `$m` and the slices `$va`, `$vb`.
macro_rules! by_ports {
    ($m:expr, $va:expr, $vb:expr, |$k:ident, $a:ident, $b:ident| $body:expr) => {
        match $m {
            2 => {
                let ($k, $a, $b) = (2, [0.0f64; 2], [0.0f64; 2]);
                $body
            }
            3 => {
                let ($k, $a, $b) = (3, [0.0f64; 3], [0.0f64; 3]);
                $body
            }
            m => {
                let ($k, $a, $b) = (m, $va, $vb);
                $body
            }
        }
    };
}

impl Engine {
    fn build(c: &Circuit, opts: SimOptions) -> Result<Engine, CoreError> {
        let profile = opts.profile;
        let dt = opts.dt;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(CoreError::InvalidOption {
                what: "dt",
                reason: format!("time step must be > 0, got {dt}"),
            });
        }
        if opts.cache_size == 0 {
            return Err(CoreError::InvalidOption {
                what: "cache_size",
                reason: "must be >= 1".into(),
            });
        }
        let nn_all = c.node_names.len();
        let elems = &c.elements;
        // ---- voltage source placement: eliminate sources to ground, MNA for the rest; detect loops
        let mut known_of: Vec<Option<(usize, f64)>> = vec![None; nn_all]; // (element index, sign)
        let mut mna_src: Vec<usize> = Vec::new();
        let mut uf = Uf::new(nn_all);
        let mut vs_members: Vec<usize> = Vec::new();
        for (ei, e) in elems.iter().enumerate() {
            if let ElementKind::VoltageSource { pos, neg, .. } = &e.kind {
                if !uf.union(pos.index(), neg.index()) {
                    let root = uf.find(pos.index());
                    let mut names: Vec<String> = vs_members
                        .iter()
                        .filter(|&&k| match &elems[k].kind {
                            ElementKind::VoltageSource { pos, .. } => uf.find(pos.index()) == root,
                            _ => false,
                        })
                        .map(|&k| elems[k].name.clone())
                        .collect();
                    names.push(e.name.clone());
                    return Err(CoreError::VoltageSourceLoop { elements: names });
                }
                vs_members.push(ei);
                if *neg == NodeId::GROUND && known_of[pos.index()].is_none() {
                    known_of[pos.index()] = Some((ei, 1.0));
                } else if *pos == NodeId::GROUND && known_of[neg.index()].is_none() {
                    known_of[neg.index()] = Some((ei, -1.0));
                } else {
                    mna_src.push(ei);
                }
            }
        }
        // ---- sources in components of the source graph without ground become supernodes: the
        // component's lowest node is the root, every other node hangs off its parent by one source
        // (breadth-first, sources in element order): (node, parent, element, sign)
        let mut off_tree: Vec<(usize, usize, usize, f64)> = Vec::new();
        if opts.supernodes {
            let g0 = uf.find(0);
            let floating: Vec<usize> = mna_src
                .iter()
                .copied()
                .filter(|&ei| match &elems[ei].kind {
                    ElementKind::VoltageSource { pos, .. } => uf.find(pos.index()) != g0,
                    _ => false,
                })
                .collect();
            mna_src.retain(|ei| !floating.contains(ei));
            let ends = |ei: usize| match &elems[ei].kind {
                ElementKind::VoltageSource { pos, neg, .. } => (pos.index(), neg.index()),
                _ => (0, 0),
            };
            let mut placed = vec![false; nn_all];
            let mut used = vec![false; elems.len()];
            let mut roots: Vec<usize> = floating
                .iter()
                .flat_map(|&ei| {
                    let (p, n) = ends(ei);
                    [p, n]
                })
                .collect();
            roots.sort_unstable();
            for r in roots {
                if placed[r] {
                    continue;
                }
                placed[r] = true;
                let mut queue = vec![r];
                let mut qi = 0;
                while qi < queue.len() {
                    let u = queue[qi];
                    qi += 1;
                    for &ei in &floating {
                        if used[ei] {
                            continue;
                        }
                        let (p, n) = ends(ei);
                        let (child, sign) = if p == u {
                            (n, -1.0)
                        } else if n == u {
                            (p, 1.0)
                        } else {
                            continue;
                        };
                        used[ei] = true;
                        if !placed[child] {
                            placed[child] = true;
                            off_tree.push((child, u, ei, sign));
                            queue.push(child);
                        }
                    }
                }
            }
        }
        let mut off_of: Vec<Option<usize>> = vec![None; nn_all]; // position in off_tree
        for (k, t) in off_tree.iter().enumerate() {
            off_of[t.0] = Some(k);
        }
        // ---- connectivity (optimistic: every switch conducting), islands coupled only magnetically
        let mut galv = Uf::new(nn_all);
        let mut mag_links: Vec<(usize, usize)> = Vec::new();
        let mut edge_nodes: Vec<(usize, usize)> = Vec::new();
        for e in elems {
            match &e.kind {
                ElementKind::Resistor { a, b, .. }
                | ElementKind::Inductor { a, b, .. }
                | ElementKind::Capacitor { a, b, .. }
                | ElementKind::VoltageSource { pos: a, neg: b, .. }
                | ElementKind::TimeSwitch { a, b, .. }
                | ElementKind::VoltageSwitch { a, b, .. }
                | ElementKind::GateSwitch { a, b, .. }
                | ElementKind::Diode {
                    anode: a,
                    cathode: b,
                    ..
                }
                | ElementKind::IgbtDiode {
                    collector: a,
                    emitter: b,
                    ..
                } => edge_nodes.push((a.index(), b.index())),
                ElementKind::Transformer { windings, mid, .. } => {
                    edge_nodes.push((windings[0].pos.index(), mid.index()));
                    edge_nodes.push((mid.index(), windings[0].neg.index()));
                    for w in &windings[1..] {
                        edge_nodes.push((w.pos.index(), w.neg.index()));
                        mag_links.push((mid.index(), w.pos.index()));
                    }
                }
                _ => {}
            }
        }
        for &(a, b) in &edge_nodes {
            galv.union(a, b);
        }
        let mut magn = Uf::new(nn_all);
        for &(a, b) in edge_nodes.iter().chain(&mag_links) {
            magn.union(a, b);
        }
        let mut auto_ground: Vec<usize> = Vec::new();
        let mut floating: Vec<String> = Vec::new();
        let groot = galv.find(0);
        let mroot = magn.find(0);
        let mut seen_island: HashMap<usize, ()> = HashMap::new();
        for n in 1..nn_all {
            let r = galv.find(n);
            if r == groot {
                continue;
            }
            if magn.find(n) == mroot {
                if seen_island.insert(r, ()).is_none() {
                    auto_ground.push(n);
                }
            } else {
                floating.push(c.node_names[n].clone());
            }
        }
        if !floating.is_empty() {
            return Err(CoreError::FloatingNodes { nodes: floating });
        }
        for &n in &auto_ground {
            galv.union(n, 0);
            edge_nodes.push((n, 0));
        }
        // ---- series R-L chains through otherwise unconnected nodes become single branches
        let mut coupled = vec![false; elems.len()];
        for e in elems {
            if let ElementKind::Coupling { l1, l2, .. } = &e.kind {
                coupled[l1.index()] = true;
                coupled[l2.index()] = true;
            }
        }
        let mut keep: Vec<bool> = known_of.iter().map(|k| k.is_some()).collect();
        for &n in &auto_ground {
            keep[n] = true;
        }
        let chains = if opts.merge_series {
            find_chains(c, &keep, &coupled)
        } else {
            Vec::new()
        };
        let mut eliminated = vec![false; nn_all];
        let mut merged = vec![false; elems.len()];
        for ch in &chains {
            for &(n, _, _) in &ch.inner {
                eliminated[n] = true;
            }
            for &(e, _) in &ch.elems {
                merged[e] = true;
            }
        }
        // ---- internal index order: free nodes, MNA branches, known nodes, ground
        let mut node_map = vec![0u32; nn_all];
        let mut names: Vec<String> = Vec::new();
        for n in 1..nn_all {
            if known_of[n].is_none() && !eliminated[n] && off_of[n].is_none() {
                node_map[n] = names.len() as u32;
                names.push(c.node_names[n].clone());
            }
        }
        let nfree = names.len();
        for &ei in &mna_src {
            names.push(format!("I({})", elems[ei].name));
        }
        let nu = names.len();
        let mut known = Vec::new();
        let mut src_index: HashMap<usize, u32> = HashMap::new();
        let mut src_w = Vec::new();
        for (ei, e) in elems.iter().enumerate() {
            if let ElementKind::VoltageSource { w, .. } | ElementKind::CurrentSource { w, .. } =
                &e.kind
            {
                src_index.insert(ei, src_w.len() as u32);
                src_w.push(w.clone());
            }
        }
        let mut known_pos = HashMap::new();
        for n in 1..nn_all {
            if let Some((ei, sign)) = known_of[n] {
                node_map[n] = names.len() as u32;
                known_pos.insert(names.len() as u32, known.len());
                known.push((names.len() as u32, src_index[&ei], sign));
                names.push(c.node_names[n].clone());
            }
        }
        // supernode members: their voltages (derived after each solve), then their offsets from the
        // root (known before each solve)
        for &(n, ..) in &off_tree {
            node_map[n] = names.len() as u32;
            names.push(c.node_names[n].clone());
        }
        let offval0 = names.len();
        for &(n, ..) in &off_tree {
            names.push(format!("{}#offset", c.node_names[n]));
        }
        let ng = names.len();
        node_map[0] = ng as u32;
        names.push("0".into());
        let mut off: Vec<Off> = Vec::with_capacity(off_tree.len());
        for (k, &(n, parent, ei, sign)) in off_tree.iter().enumerate() {
            let (root, parent_val) = match off_of[parent] {
                Some(pk) => (off[pk].root, (offval0 + pk) as u32),
                None => (node_map[parent], ng as u32),
            };
            off.push(Off {
                node: node_map[n],
                root,
                val: (offval0 + k) as u32,
                parent_val,
                src: src_index[&ei],
                sign,
            });
        }
        // stamps on a supernode member's row go to its root's row; on its column, to the root's
        // column and (times the offset) to the right-hand side
        let mut row_to: Vec<u32> = (0..=ng as u32).collect();
        let mut col_off: Vec<u32> = vec![u32::MAX; ng + 1];
        for o in &off {
            row_to[o.node as usize] = o.root;
            col_off[o.node as usize] = o.val;
        }
        let nfull = ng; // matrix columns excluding ground
        let mut pb = PatternBuilder::new(nu, nfull);
        let mut stamps: Vec<(usize, f64)> = Vec::new();
        let stamp2 =
            |pb: &mut PatternBuilder, st: &mut Vec<(usize, f64)>, r: u32, cc: u32, v: f64| {
                let r = row_to[r as usize] as usize;
                let co = col_off[cc as usize];
                if co == u32::MAX {
                    if let Some(s) = pb.slot(r, cc as usize) {
                        st.push((s, v));
                    }
                } else {
                    if let Some(s) = pb.slot(r, row_to[cc as usize] as usize) {
                        st.push((s, v));
                    }
                    if let Some(s) = pb.slot(r, co as usize) {
                        st.push((s, v));
                    }
                }
            };
        let stamp_g =
            |pb: &mut PatternBuilder, st: &mut Vec<(usize, f64)>, a: u32, b: u32, g: f64| {
                stamp2(pb, st, a, a, g);
                stamp2(pb, st, a, b, -g);
                stamp2(pb, st, b, a, -g);
                stamp2(pb, st, b, b, g);
            };
        // diagonal of every free unknown exists structurally
        for i in 0..nfree as u32 {
            stamp2(&mut pb, &mut stamps, i, i, 0.0);
        }
        let m = |n: NodeId| node_map[n.index()];
        let mut eng_edges: Vec<(u32, u32)> = Vec::new();
        let mut rl = (vec![], vec![], vec![], vec![], vec![], vec![]); // a b g kt kb ic
        let mut cap = (vec![], vec![], vec![], vec![]); // a b g ic
        let mut elem: Vec<ElemRef> = vec![ElemRef::None; elems.len()];
        let mut mna = Vec::new();
        let mut isrc = Vec::new();
        // switches
        let mut sw_a = vec![];
        let mut sw_b = vec![];
        let mut sw_gon = vec![];
        let mut sw_goff = vec![];
        let mut sw_vf = vec![];
        let mut sw_on = vec![];
        let mut sw_kind = vec![];
        let mut sw_owner = vec![];
        // coupled inductor groups
        let mut kuf = Uf::new(elems.len());
        for e in elems {
            if let ElementKind::Coupling { l1, l2, .. } = &e.kind {
                kuf.union(l1.index(), l2.index());
            }
        }
        // groups: (ports a,b, L matrix, R diag, initial currents, owner)
        struct G {
            pa: Vec<u32>,
            pb: Vec<u32>,
            l: Vec<f64>,
            r: Vec<f64>,
            ic: Vec<f64>,
            name: String,
        }
        let mut groups: Vec<G> = Vec::new();
        let mut group_of_root: HashMap<usize, (usize, Vec<usize>)> = HashMap::new();
        for (ei, &is_coupled) in coupled.iter().enumerate() {
            if is_coupled {
                let r = kuf.find(ei);
                group_of_root
                    .entry(r)
                    .or_insert_with(|| (0, Vec::new()))
                    .1
                    .push(ei);
            }
        }
        let mut roots: Vec<usize> = group_of_root.keys().copied().collect();
        roots.sort_unstable();
        for r in roots {
            let members = group_of_root[&r].1.clone();
            let mm = members.len();
            let mut g = G {
                pa: vec![],
                pb: vec![],
                l: vec![0.0; mm * mm],
                r: vec![0.0; mm],
                ic: vec![],
                name: elems[members[0]].name.clone(),
            };
            for (p, &ei) in members.iter().enumerate() {
                if let ElementKind::Inductor { a, b, henry, ic } = &elems[ei].kind {
                    g.pa.push(m(*a));
                    g.pb.push(m(*b));
                    g.l[p * mm + p] = *henry;
                    g.ic.push(ic.unwrap_or(0.0));
                }
            }
            for e in elems {
                if let ElementKind::Coupling { l1, l2, k } = &e.kind {
                    if kuf.find(l1.index()) == r {
                        let p = members.iter().position(|&x| x == l1.index()).unwrap_or(0);
                        let q = members.iter().position(|&x| x == l2.index()).unwrap_or(0);
                        let mv = k * (g.l[p * mm + p] * g.l[q * mm + q]).sqrt();
                        g.l[p * mm + q] = mv;
                        g.l[q * mm + p] = mv;
                    }
                }
            }
            let gi = groups.len();
            let mut off = 0u32;
            for g2 in &groups {
                off += g2.pa.len() as u32;
            }
            for (p, &ei) in members.iter().enumerate() {
                elem[ei] = ElemRef::Cur(Cur::Grp(off + p as u32));
            }
            let _ = gi;
            groups.push(g);
        }
        for (ei, e) in elems.iter().enumerate() {
            if merged[ei] {
                continue;
            }
            match &e.kind {
                ElementKind::Resistor { a, b, ohm } => {
                    stamp_g(&mut pb, &mut stamps, m(*a), m(*b), 1.0 / ohm);
                    eng_edges.push((m(*a), m(*b)));
                    elem[ei] = ElemRef::Cur(Cur::Res {
                        a: m(*a),
                        b: m(*b),
                        g: 1.0 / ohm,
                    });
                }
                ElementKind::Inductor { a, b, henry, ic } => {
                    eng_edges.push((m(*a), m(*b)));
                    if coupled[ei] {
                        continue;
                    }
                    let g = dt / (2.0 * henry);
                    stamp_g(&mut pb, &mut stamps, m(*a), m(*b), g);
                    elem[ei] = ElemRef::Cur(Cur::Rl(rl.0.len() as u32));
                    rl.0.push(m(*a));
                    rl.1.push(m(*b));
                    rl.2.push(g);
                    rl.3.push(2.0 * henry / dt);
                    rl.4.push(2.0 * henry / dt);
                    rl.5.push(ic.unwrap_or(0.0));
                }
                ElementKind::Capacitor { a, b, farad, ic } => {
                    let g = 2.0 * farad / dt;
                    stamp_g(&mut pb, &mut stamps, m(*a), m(*b), g);
                    eng_edges.push((m(*a), m(*b)));
                    elem[ei] = ElemRef::Cur(Cur::Cap(cap.0.len() as u32));
                    cap.0.push(m(*a));
                    cap.1.push(m(*b));
                    cap.2.push(g);
                    cap.3.push(ic.unwrap_or(0.0));
                }
                ElementKind::Coupling { .. } => {}
                ElementKind::VoltageSource { pos, neg, .. } => {
                    eng_edges.push((m(*pos), m(*neg)));
                    let src = src_index[&ei];
                    if let Some(bi) = mna_src.iter().position(|&k| k == ei) {
                        let br = (nfree + bi) as u32;
                        stamp2(&mut pb, &mut stamps, m(*pos), br, 1.0);
                        stamp2(&mut pb, &mut stamps, m(*neg), br, -1.0);
                        stamp2(&mut pb, &mut stamps, br, m(*pos), 1.0);
                        stamp2(&mut pb, &mut stamps, br, m(*neg), -1.0);
                        mna.push((br, src));
                        elem[ei] = ElemRef::Cur(Cur::Mna(br));
                    } else if let Some(k) = off_tree.iter().position(|t| t.2 == ei) {
                        elem[ei] = ElemRef::OffSrc { k: k as u32 };
                    } else {
                        let (node, sign) = if *neg == NodeId::GROUND {
                            (m(*pos), 1.0)
                        } else {
                            (m(*neg), -1.0)
                        };
                        elem[ei] = ElemRef::KnownSrc { node, sign };
                    }
                }
                ElementKind::CurrentSource { pos, neg, .. } => {
                    let src = src_index[&ei];
                    isrc.push((m(*pos), m(*neg), src));
                    elem[ei] = ElemRef::Cur(Cur::Isrc { src });
                }
                ElementKind::TimeSwitch {
                    a,
                    b,
                    m: sm,
                    initially_closed,
                    toggle_times,
                    open_at_current_zero,
                } => {
                    elem[ei] = ElemRef::Switch(sw_a.len() as u32);
                    sw_a.push(m(*a));
                    sw_b.push(m(*b));
                    sw_gon.push(1.0 / sm.ron);
                    sw_goff.push(1.0 / sm.roff);
                    sw_vf.push(0.0);
                    sw_on.push(*initially_closed);
                    sw_kind.push(SwKind::Time {
                        times: toggle_times.clone(),
                        next: 0,
                        at_zero: *open_at_current_zero,
                    });
                    sw_owner.push(ei as u32);
                }
                ElementKind::VoltageSwitch {
                    a,
                    b,
                    ctrl_pos,
                    ctrl_neg,
                    m: sm,
                    initially_on,
                } => {
                    elem[ei] = ElemRef::Switch(sw_a.len() as u32);
                    sw_a.push(m(*a));
                    sw_b.push(m(*b));
                    sw_gon.push(1.0 / sm.ron);
                    sw_goff.push(1.0 / sm.roff);
                    sw_vf.push(0.0);
                    sw_on.push(*initially_on);
                    sw_kind.push(SwKind::VSwitch {
                        cp: m(*ctrl_pos),
                        cn: m(*ctrl_neg),
                        von: sm.vt + sm.vh,
                        voff: sm.vt - sm.vh,
                    });
                    sw_owner.push(ei as u32);
                }
                ElementKind::GateSwitch { a, b, m: sm } => {
                    elem[ei] = ElemRef::Switch(sw_a.len() as u32);
                    sw_a.push(m(*a));
                    sw_b.push(m(*b));
                    sw_gon.push(1.0 / sm.ron);
                    sw_goff.push(1.0 / sm.roff);
                    sw_vf.push(0.0);
                    sw_on.push(false);
                    sw_kind.push(SwKind::Gate { pending: None });
                    sw_owner.push(ei as u32);
                }
                ElementKind::Diode {
                    anode,
                    cathode,
                    m: dm,
                } => {
                    elem[ei] = ElemRef::Switch(sw_a.len() as u32);
                    sw_a.push(m(*anode));
                    sw_b.push(m(*cathode));
                    sw_gon.push(1.0 / dm.ron);
                    sw_goff.push(1.0 / dm.roff);
                    sw_vf.push(dm.vf);
                    sw_on.push(false);
                    sw_kind.push(SwKind::Diode);
                    sw_owner.push(ei as u32);
                }
                ElementKind::IgbtDiode {
                    collector,
                    emitter,
                    sw,
                    d,
                } => {
                    let s = sw_a.len() as u32;
                    elem[ei] = ElemRef::Igbt { sw: s, d: s + 1 };
                    sw_a.push(m(*collector));
                    sw_b.push(m(*emitter));
                    sw_gon.push(1.0 / sw.ron);
                    sw_goff.push(1.0 / sw.roff);
                    sw_vf.push(0.0);
                    sw_on.push(false);
                    sw_kind.push(SwKind::Gate { pending: None });
                    sw_owner.push(ei as u32);
                    sw_a.push(m(*emitter));
                    sw_b.push(m(*collector));
                    sw_gon.push(1.0 / d.ron);
                    sw_goff.push(1.0 / d.roff);
                    sw_vf.push(d.vf);
                    sw_on.push(false);
                    sw_kind.push(SwKind::Diode);
                    sw_owner.push(ei as u32);
                }
                ElementKind::Transformer {
                    windings,
                    rm,
                    lm,
                    mid,
                } => {
                    let w1 = windings[0];
                    let series = mid.index() != w1.pos.index();
                    let w1cur = if series {
                        eng_edges.push((m(w1.pos), m(*mid)));
                        if w1.l_leak > 0.0 {
                            let z = w1.r + 2.0 * w1.l_leak / dt;
                            let k = rl.0.len() as u32;
                            stamp_g(&mut pb, &mut stamps, m(w1.pos), m(*mid), 1.0 / z);
                            rl.0.push(m(w1.pos));
                            rl.1.push(m(*mid));
                            rl.2.push(1.0 / z);
                            rl.3.push(2.0 * w1.l_leak / dt - w1.r);
                            rl.4.push(2.0 * w1.l_leak / dt);
                            rl.5.push(0.0);
                            Cur::Rl(k)
                        } else {
                            stamp_g(&mut pb, &mut stamps, m(w1.pos), m(*mid), 1.0 / w1.r);
                            Cur::Res {
                                a: m(w1.pos),
                                b: m(*mid),
                                g: 1.0 / w1.r,
                            }
                        }
                    } else {
                        Cur::Res { a: 0, b: 0, g: 0.0 }
                    };
                    let rmc = if rm.is_finite() {
                        stamp_g(&mut pb, &mut stamps, m(*mid), m(w1.neg), 1.0 / rm);
                        Some(Cur::Res {
                            a: m(*mid),
                            b: m(w1.neg),
                            g: 1.0 / rm,
                        })
                    } else {
                        None
                    };
                    let mm = windings.len();
                    let u: Vec<f64> = windings.iter().map(|w| w1.v_rated / w.v_rated).collect();
                    // u[k] = N1/Nk; port k inductance Lm/(a_j a_k) with a = N1/Nk
                    let mut l = vec![0.0; mm * mm];
                    let mut r = vec![0.0; mm];
                    for j in 0..mm {
                        for k in 0..mm {
                            l[j * mm + k] = lm / (u[j] * u[k]);
                        }
                        if j > 0 {
                            l[j * mm + j] += windings[j].l_leak;
                            r[j] = windings[j].r;
                        }
                    }
                    let mut g = G {
                        pa: vec![],
                        pb: vec![],
                        l,
                        r,
                        ic: vec![0.0; mm],
                        name: e.name.clone(),
                    };
                    g.pa.push(m(*mid));
                    g.pb.push(m(w1.neg));
                    eng_edges.push((m(*mid), m(w1.neg)));
                    for w in &windings[1..] {
                        g.pa.push(m(w.pos));
                        g.pb.push(m(w.neg));
                        eng_edges.push((m(w.pos), m(w.neg)));
                    }
                    let off: u32 = groups.iter().map(|g| g.pa.len() as u32).sum();
                    elem[ei] = ElemRef::Transformer {
                        w1: w1cur,
                        rm: rmc,
                        grp_off: off,
                        m: mm as u32,
                        series,
                    };
                    groups.push(g);
                }
            }
        }
        let mut derived: Vec<Option<Derived>> = vec![None; nn_all];
        let mut chain_curs: Vec<(u32, u32, Cur)> = Vec::new();
        for ch in &chains {
            let (a, b) = (node_map[ch.a], node_map[ch.b]);
            let cur = if ch.l == 0.0 {
                stamp_g(&mut pb, &mut stamps, a, b, 1.0 / ch.r);
                Cur::Res {
                    a,
                    b,
                    g: 1.0 / ch.r,
                }
            } else {
                let z = ch.r + 2.0 * ch.l / dt;
                stamp_g(&mut pb, &mut stamps, a, b, 1.0 / z);
                let k = rl.0.len() as u32;
                rl.0.push(a);
                rl.1.push(b);
                rl.2.push(1.0 / z);
                rl.3.push(2.0 * ch.l / dt - ch.r);
                rl.4.push(2.0 * ch.l / dt);
                rl.5.push(ch.ic);
                Cur::Rl(k)
            };
            eng_edges.push((a, b));
            chain_curs.push((a, b, cur));
            for &(e, sign) in &ch.elems {
                elem[e] = ElemRef::Chain { cur, sign };
            }
            for &(n, rb, lb) in &ch.inner {
                let lfrac = if ch.l > 0.0 { lb / ch.l } else { 0.0 };
                derived[n] = Some(Derived {
                    a,
                    b,
                    cur,
                    r_before: rb,
                    lfrac,
                    r: ch.r,
                });
            }
        }
        for &n in &auto_ground {
            let a = node_map[n];
            stamp_g(&mut pb, &mut stamps, a, ng as u32, AUTO_GROUND_G);
            eng_edges.push((a, ng as u32));
        }
        // group matrices
        let mut grp_m = vec![];
        let mut grp_off = vec![];
        let mut grp_moff = vec![];
        let mut grp_pa = vec![];
        let mut grp_pb = vec![];
        let mut grp_y = vec![];
        let mut grp_ykt = vec![];
        let mut grp_ylh = vec![];
        let mut grp_ic = vec![];
        for g in &groups {
            let mm = g.pa.len();
            let mut z = vec![0.0; mm * mm];
            let mut kt = vec![0.0; mm * mm];
            let mut lh = vec![0.0; mm * mm];
            for j in 0..mm {
                for k in 0..mm {
                    let l2 = 2.0 * g.l[j * mm + k] / dt;
                    z[j * mm + k] = l2;
                    kt[j * mm + k] = l2;
                    lh[j * mm + k] = l2;
                }
                z[j * mm + j] += g.r[j];
                kt[j * mm + j] -= g.r[j];
            }
            let y = invert(mm, &z).ok_or_else(|| CoreError::InvalidValue {
                element: g.name.clone(),
                what: "inductance matrix (not positive definite)",
                value: f64::NAN,
            })?;
            grp_m.push(mm as u32);
            grp_off.push(grp_pa.len() as u32);
            grp_moff.push(grp_y.len() as u32);
            for j in 0..mm {
                for k in 0..mm {
                    let yv = y[j * mm + k];
                    stamp2(&mut pb, &mut stamps, g.pa[j], g.pa[k], yv);
                    stamp2(&mut pb, &mut stamps, g.pa[j], g.pb[k], -yv);
                    stamp2(&mut pb, &mut stamps, g.pb[j], g.pa[k], -yv);
                    stamp2(&mut pb, &mut stamps, g.pb[j], g.pb[k], yv);
                }
            }
            grp_ykt.extend(matmul(mm, &y, &kt));
            grp_ylh.extend(matmul(mm, &y, &lh));
            grp_y.extend(y);
            grp_pa.extend(&g.pa);
            grp_pb.extend(&g.pb);
            grp_ic.extend(&g.ic);
        }
        // switch slots
        let mut sw_slots = Vec::new();
        for k in 0..sw_a.len() {
            let (a, b) = (sw_a[k], sw_b[k]);
            let mut l = Vec::new();
            stamp2(&mut pb, &mut l, a, a, 1.0);
            stamp2(&mut pb, &mut l, a, b, -1.0);
            stamp2(&mut pb, &mut l, b, a, -1.0);
            stamp2(&mut pb, &mut l, b, b, 1.0);
            sw_slots.push(l);
        }
        let pattern = pb.finish().map_err(|c0| CoreError::FloatingNodes {
            nodes: vec![names[c0].clone()],
        })?;
        let mut base_vals = vec![0.0; pattern.nslots];
        for (s, v) in stamps {
            base_vals[s] += v;
        }
        // incidence of known nodes (for their source currents)
        let mut known_inc: Vec<Vec<(Cur, f64)>> = vec![Vec::new(); known.len()];
        let mut off_inc: Vec<Vec<(Cur, f64)>> = vec![Vec::new(); off.len()];
        let mut off_children: Vec<Vec<u32>> = vec![Vec::new(); off.len()];
        for (k, &(_, parent, ..)) in off_tree.iter().enumerate() {
            if let Some(pk) = off_of[parent] {
                off_children[pk].push(k as u32);
            }
        }
        {
            let off_first = off.first().map(|o| o.node).unwrap_or(u32::MAX);
            let noff = off.len() as u32;
            let mut add = |node: u32, cur: Cur, sign: f64| {
                if let Some(&k) = known_pos.get(&node) {
                    known_inc[k].push((cur, sign));
                } else if node >= off_first && node < off_first + noff {
                    off_inc[(node - off_first) as usize].push((cur, sign));
                }
            };
            for (ei, e) in elems.iter().enumerate() {
                let _ = e;
                match &elem[ei] {
                    ElemRef::Cur(cu) => {
                        let (a, b) = match *cu {
                            Cur::Res { a, b, .. } => (a, b),
                            Cur::Rl(k) => (rl.0[k as usize], rl.1[k as usize]),
                            Cur::Cap(k) => (cap.0[k as usize], cap.1[k as usize]),
                            Cur::Grp(k) => (grp_pa[k as usize], grp_pb[k as usize]),
                            Cur::Mna(_) | Cur::Isrc { .. } => match &elems[ei].kind {
                                ElementKind::VoltageSource { pos, neg, .. }
                                | ElementKind::CurrentSource { pos, neg, .. } => (m(*pos), m(*neg)),
                                _ => (0, 0),
                            },
                            Cur::Sw(k) => (sw_a[k as usize], sw_b[k as usize]),
                        };
                        add(a, *cu, 1.0);
                        add(b, *cu, -1.0);
                    }
                    ElemRef::Switch(k) | ElemRef::Igbt { sw: k, .. } => {
                        add(sw_a[*k as usize], Cur::Sw(*k), 1.0);
                        add(sw_b[*k as usize], Cur::Sw(*k), -1.0);
                        if let ElemRef::Igbt { d, .. } = &elem[ei] {
                            add(sw_a[*d as usize], Cur::Sw(*d), 1.0);
                            add(sw_b[*d as usize], Cur::Sw(*d), -1.0);
                        }
                    }
                    ElemRef::Transformer {
                        w1,
                        rm,
                        grp_off,
                        m: mm,
                        series,
                    } => {
                        if *series {
                            if let Cur::Res { a, b, .. } = w1 {
                                add(*a, *w1, 1.0);
                                add(*b, *w1, -1.0);
                            } else if let Cur::Rl(k) = w1 {
                                add(rl.0[*k as usize], *w1, 1.0);
                                add(rl.1[*k as usize], *w1, -1.0);
                            }
                        }
                        if let Some(r @ Cur::Res { a, b, .. }) = rm {
                            add(*a, *r, 1.0);
                            add(*b, *r, -1.0);
                        }
                        for p in 0..*mm {
                            let k = grp_off + p;
                            add(grp_pa[k as usize], Cur::Grp(k), 1.0);
                            add(grp_pb[k as usize], Cur::Grp(k), -1.0);
                        }
                    }
                    _ => {}
                }
            }
            for &(a, b, cu) in &chain_curs {
                add(a, cu, 1.0);
                add(b, cu, -1.0);
            }
            for &n in &auto_ground {
                let a = node_map[n];
                add(
                    a,
                    Cur::Res {
                        a,
                        b: ng as u32,
                        g: AUTO_GROUND_G,
                    },
                    1.0,
                );
            }
        }
        let nsw = sw_a.len();
        let nwords = nsw.div_ceil(64).max(1);
        let ntot = ng + 1;
        let vf_list: Vec<u32> = (0..nsw as u32)
            .filter(|&k| sw_vf[k as usize] != 0.0)
            .collect();
        let state = State {
            x: vec![0.0; ntot],
            rl_i: rl.5.clone(),
            cap_i: vec![0.0; cap.0.len()],
            cap_v: cap.3.clone(),
            grp_i: grp_ic.clone(),
            ih: vec![0.0; rl.0.len() + cap.0.len() + grp_pa.len()],
            ih_ok: false,
        };
        let nsrc = src_w.len();
        let mut sin_groups: Vec<SinGroup> = Vec::new();
        let mut sin_src = Vec::new();
        let mut src_generic = Vec::new();
        for (k, w) in src_w.iter().enumerate() {
            match w {
                Waveform::Sin {
                    vo,
                    va,
                    freq,
                    td,
                    theta,
                    phase_deg,
                } => {
                    let gi = match sin_groups
                        .iter()
                        .position(|g| g.freq == *freq && g.td == *td && g.theta == *theta)
                    {
                        Some(i) => i,
                        None => {
                            let a = 2.0 * std::f64::consts::PI * freq * dt;
                            sin_groups.push(SinGroup {
                                freq: *freq,
                                td: *td,
                                theta: *theta,
                                rot_c: a.cos(),
                                rot_s: a.sin(),
                                grid: u64::MAX - 1,
                                s: 0.0,
                                c: 1.0,
                            });
                            sin_groups.len() - 1
                        }
                    };
                    let ph = phase_deg.to_radians();
                    sin_src.push((k as u32, gi as u32, *vo, *va, ph.cos(), ph.sin()));
                }
                // constant: evaluated once at build
                Waveform::External | Waveform::Dc(_) => {}
                _ => src_generic.push(k as u32),
            }
        }
        let src_ext: Vec<bool> = src_w
            .iter()
            .map(|w| matches!(w, Waveform::External))
            .collect();
        let elem_names = elems.iter().map(|e| e.name.clone()).collect();
        let mut eng = Engine {
            t: 0.0,
            dt,
            step: 0,
            // the first step always starts with two backward-Euler half steps (no valid history at t = 0)
            damp_left: 2,
            cache: FactorCache::new(opts.cache_size),
            opts,
            node_map,
            derived,
            names,
            elem_names,
            nu,
            ng,
            ih_cap0: rl.0.len(),
            ih_grp0: rl.0.len() + cap.0.len(),
            inc_class: Vec::new(),
            inc_rows: Vec::new(),
            inc_terms: Vec::new(),
            rl_a: rl.0,
            rl_b: rl.1,
            rl_g: rl.2,
            rl_kt: rl.3,
            rl_kb: rl.4,
            cap_a: cap.0,
            cap_b: cap.1,
            cap_g: cap.2,
            grp_v: vec![0.0; 2 * grp_pa.len()],
            grp_m,
            grp_off,
            grp_moff,
            grp_pa,
            grp_pb,
            grp_y,
            grp_ykt,
            grp_ylh,
            src_w,
            src_ext,
            src_val: vec![0.0; nsrc],
            src_generic,
            sin_groups,
            sin_src,
            known,
            offval_range: (offval0 as u32, (offval0 + off.len()) as u32),
            off,
            off_inc,
            off_children,
            mna,
            isrc,
            sw_alpha: vec![f64::INFINITY; nsw],
            sw_diodes: (0..nsw)
                .filter(|&k| matches!(sw_kind[k], SwKind::Diode))
                .map(|k| DiodeChk {
                    k: k as u32,
                    a: sw_a[k],
                    b: sw_b[k],
                    vf: sw_vf[k],
                    gon: sw_gon[k],
                })
                .collect(),
            sw_gates: (0..nsw as u32)
                .filter(|&k| matches!(sw_kind[k as usize], SwKind::Gate { .. }))
                .collect(),
            gates_pending: false,
            sw_others: (0..nsw as u32)
                .filter(|&k| !matches!(sw_kind[k as usize], SwKind::Diode | SwKind::Gate { .. }))
                .collect(),
            ev: Vec::with_capacity(nsw),
            next_due: f64::NEG_INFINITY,
            sw_a,
            sw_b,
            sw_gon,
            sw_goff,
            sw_vf,
            sw_on,
            sw_kind,
            sw_owner,
            sw_slots,
            vf_list,
            vals: vec![0.0; pattern.nslots],
            pattern,
            base_vals,
            edges: eng_edges,
            active: usize::MAX,
            key: vec![0; nwords],
            active_key: vec![u64::MAX; nwords],
            next: state.clone(),
            tmp: state.clone(),
            cur: state,
            inj: vec![0.0; ntot],
            ysc: vec![0.0; nu],
            elem,
            known_inc,
            known_pos: {
                let mut v = vec![u32::MAX; ng + 1];
                for (&node, &k) in &known_pos {
                    v[node as usize] = k as u32;
                }
                v
            },
            ctrl_err: None,
            stats: RunStats::default(),
            prof: Prof::new(profile),
            started: false,
        };
        // initial known voltages and a first factorisation (catches singular circuits at build time)
        eng.build_incidence();
        for (k, w) in eng.src_w.iter().enumerate() {
            if let Waveform::Dc(v) = w {
                eng.src_val[k] = *v;
            }
        }
        eng.eval_sources(0.0, Some(0));
        for &(node, src, sign) in &eng.known {
            eng.cur.x[node as usize] = sign * eng.src_val[src as usize];
        }
        for o in &eng.off {
            let x = &mut eng.cur.x;
            x[o.val as usize] = x[o.parent_val as usize] + o.sign * eng.src_val[o.src as usize];
            x[o.node as usize] = x[o.root as usize] + x[o.val as usize];
        }
        for k in 0..nsw {
            eng.set_key_bit(k);
        }
        eng.ensure_factor()
            .map_err(|StepErr::Singular(nodes)| CoreError::Singular { nodes })?;
        eng.choose_ordering();
        Ok(eng)
    }

    /// Keep COLAMD's column order unless a nested-dissection order makes the initial state's solve
    /// clearly cheaper (chain-like networks of 64 unknowns or more: a shorter chain of dependent
    /// updates; see `Factor::solve_cost`). Decided once, at build.
    fn choose_ordering(&mut self) {
        if self.nu < 64 {
            return;
        }
        let alt = self.pattern.with_nested_dissection();
        let Ok(f) = Factor::new(&alt, &self.vals) else {
            return;
        };
        self.stats.factorisations += 1;
        let cur = self.cache.factors[self.active].solve_cost();
        if 4 * f.solve_cost() < 3 * cur {
            self.pattern = alt;
            self.cache = FactorCache::new(self.opts.cache_size);
            self.active = self.cache.insert(&self.key, f);
        }
    }

    /// The incidence of the history currents on the solved rows (see `inc_class`).
    fn build_incidence(&mut self) {
        let nu = self.nu;
        let mut row_to: Vec<u32> = (0..=self.ng as u32).collect();
        for o in &self.off {
            row_to[o.node as usize] = o.root;
        }
        let mut terms: Vec<(u32, u32, f64)> = Vec::new(); // (row, index into State::ih, sign)
        let mut add = |row: u32, idx: usize, sign: f64| {
            let row = row_to[row as usize];
            if (row as usize) < nu {
                terms.push((row, idx as u32, sign));
            }
        };
        for k in 0..self.rl_a.len() {
            add(self.rl_a[k], k, -1.0);
            add(self.rl_b[k], k, 1.0);
        }
        for k in 0..self.cap_a.len() {
            add(self.cap_a[k], self.ih_cap0 + k, 1.0);
            add(self.cap_b[k], self.ih_cap0 + k, -1.0);
        }
        for k in 0..self.grp_pa.len() {
            add(self.grp_pa[k], self.ih_grp0 + k, -1.0);
            add(self.grp_pb[k], self.ih_grp0 + k, 1.0);
        }
        // stable by row: each row keeps the stamping order
        terms.sort_by_key(|t| t.0);
        let mut count = vec![0u32; nu];
        for t in &terms {
            count[t.0 as usize] += 1;
        }
        let mut start = vec![0usize; nu + 1];
        for r in 0..nu {
            start[r + 1] = start[r] + count[r] as usize;
        }
        // rows by (number of terms, row); rows without terms are only cleared
        let mut rows: Vec<u32> = (0..nu as u32).filter(|&r| count[r as usize] > 0).collect();
        rows.sort_by_key(|&r| (count[r as usize], r));
        self.inc_class.clear();
        self.inc_rows.clear();
        self.inc_terms.clear();
        for &r in &rows {
            let k = count[r as usize];
            match self.inc_class.last_mut() {
                Some((kk, m)) if *kk == k => *m += 1,
                _ => self.inc_class.push((k, 1)),
            }
            self.inc_rows.push(r);
            let (s0, s1) = (start[r as usize], start[r as usize + 1]);
            self.inc_terms
                .extend(terms[s0..s1].iter().map(|t| (t.1, t.2)));
        }
    }

    fn set_key_bit(&mut self, k: usize) {
        let (w, b) = (k / 64, k % 64);
        if self.sw_on[k] {
            self.key[w] |= 1 << b;
        } else {
            self.key[w] &= !(1 << b);
        }
    }

    fn toggle(&mut self, k: usize, on: bool) -> bool {
        if self.sw_on[k] == on {
            return false;
        }
        self.sw_on[k] = on;
        self.set_key_bit(k);
        true
    }

    /// Make the factorisation of the current switching state active (cache lookup or new factorisation).
    fn ensure_factor(&mut self) -> Result<(), StepErr> {
        if self.key == self.active_key {
            return Ok(());
        }
        if let Some(i) = self.cache.get(&self.key) {
            self.active = i;
            self.active_key.copy_from_slice(&self.key);
            self.stats.cache_hits += 1;
            return Ok(());
        }
        // a miss: timed exactly, and excluded from the sampled phases
        self.prof.lap(PH_SWITCHING);
        let t0 = Instant::now();
        let r = self.factorise_current();
        self.stats.phases.factorise_ns += t0.elapsed().as_nanos() as u64;
        self.prof.skip();
        r
    }

    /// Check connectivity and factorise the current switching state into the cache.
    fn factorise_current(&mut self) -> Result<(), StepErr> {
        // connectivity under this state
        let ntot = self.ng + 1;
        let mut uf = Uf::new(ntot);
        for &(a, b) in &self.edges {
            if self.is_node(a) && self.is_node(b) {
                uf.union(a as usize, b as usize);
            }
        }
        for k in 0..self.sw_a.len() {
            let g = if self.sw_on[k] {
                self.sw_gon[k]
            } else {
                self.sw_goff[k]
            };
            if g > 0.0 {
                uf.union(self.sw_a[k] as usize, self.sw_b[k] as usize);
            }
        }
        // known nodes are tied to ground through their sources
        for &(node, _, _) in &self.known {
            uf.union(node as usize, self.ng);
        }
        // supernode members to their roots (also through the source edges; the offsets are no nodes)
        for o in &self.off {
            uf.union(o.node as usize, o.root as usize);
        }
        let gr = uf.find(self.ng);
        let floating: Vec<String> = (0..self.ng)
            .filter(|&i| self.is_node(i as u32) && uf.find(i) != gr)
            .map(|i| self.names[i].clone())
            .collect();
        if !floating.is_empty() {
            return Err(StepErr::Singular(floating));
        }
        self.vals.copy_from_slice(&self.base_vals);
        for k in 0..self.sw_a.len() {
            let g = if self.sw_on[k] {
                self.sw_gon[k]
            } else {
                self.sw_goff[k]
            };
            for &(sl, sign) in &self.sw_slots[k] {
                self.vals[sl] += sign * g;
            }
        }
        let f = Factor::new(&self.pattern, &self.vals)
            .map_err(|FactorError::Singular(i)| StepErr::Singular(vec![self.names[i].clone()]))?;
        self.active = self.cache.insert(&self.key, f);
        self.active_key.copy_from_slice(&self.key);
        self.stats.factorisations += 1;
        Ok(())
    }

    fn is_node(&self, i: u32) -> bool {
        let (o0, o1) = self.offval_range;
        let mna0 = (self.nu - self.mna.len()) as u32;
        !((mna0..self.nu as u32).contains(&i) || (o0..o1).contains(&i))
    }

    /// One solve from `cur` (at time `self.t`-ish) to `t_to`, writing `next`.
    #[inline]
    fn eval_sources(&mut self, t: f64, grid: Option<u64>) {
        for &k in &self.src_generic {
            self.src_val[k as usize] = self.src_w[k as usize].eval(t);
        }
        for &(k, g, vo, va, cph, sph) in &self.sin_src {
            let grp = &mut self.sin_groups[g as usize];
            let (sn, cs) = grp.at(t, grid, self.dt);
            let tt = t - grp.td;
            let damp = if grp.theta != 0.0 && tt > 0.0 {
                (-grp.theta * tt).exp()
            } else {
                1.0
            };
            self.src_val[k as usize] = vo + va * damp * (sn * cph + cs * sph);
        }
    }

    /// The history currents of the present state into `cur.ih`: trapezoidal (`trap`) or backward
    /// Euler at half a step (the same conductances); only the former are valid for reuse.
    fn history(&mut self, trap: bool) {
        let State {
            x,
            rl_i,
            cap_i,
            cap_v,
            grp_i,
            ih,
            ih_ok,
        } = &mut self.cur;
        let (rl_ih, rest) = ih.split_at_mut(self.ih_cap0);
        let (cap_ih, grp_ih) = rest.split_at_mut(self.ih_grp0 - self.ih_cap0);
        // (zipped slices: no bounds checks on the branch arrays; separate loops per method)
        let rl = self
            .rl_a
            .iter()
            .zip(&self.rl_b)
            .zip(&self.rl_g)
            .zip(rl_i.iter().zip(rl_ih.iter_mut()));
        if trap {
            for ((((&a, &b), &g), (&i, ih_out)), &kt) in rl.zip(&self.rl_kt) {
                *ih_out = rl_trap_history(g, kt, x[a as usize] - x[b as usize], i);
            }
        } else {
            for ((((_, _), &g), (&i, ih_out)), &kb) in rl.zip(&self.rl_kb) {
                *ih_out = g * kb * i;
            }
        }
        let caps = self
            .cap_g
            .iter()
            .zip(cap_v.iter().zip(cap_i.iter()))
            .zip(cap_ih.iter_mut());
        for ((&g, (&v, &i)), ih_out) in caps {
            let gv = g * v;
            *ih_out = if trap { gv + i } else { gv };
        }
        for gi in 0..self.grp_m.len() {
            let mm = self.grp_m[gi] as usize;
            let off = self.grp_off[gi] as usize;
            let mo = self.grp_moff[gi] as usize;
            let v = &mut self.grp_v[off..off + mm];
            let (i, ih) = (&grp_i[off..], &mut grp_ih[off..]);
            if trap {
                let (y, ykt) = (&self.grp_y[mo..], &self.grp_ykt[mo..]);
                let (pa, pb) = (&self.grp_pa[off..], &self.grp_pb[off..]);
                by_ports!(mm, &mut *v, (), |m, v, _b| group::history(
                    m,
                    (x, pa, pb),
                    (y, ykt),
                    i,
                    v,
                    ih
                ));
            } else {
                let ylh = &self.grp_ylh[mo..];
                by_ports!(mm, (), (), |m, _a, _b| group::be(m, ylh, i, ih));
            }
        }
        *ih_ok = trap;
    }

    fn solve(&mut self, t_to: f64, grid: Option<u64>, method: Method) {
        self.eval_sources(t_to, grid);
        let trap = method == Method::Trap;
        // the history currents of the present state: made by the update phase that produced it
        // (trapezoidal, the same expressions on the same values) unless it was interpolated since
        if !(trap && self.cur.ih_ok) {
            self.history(trap);
        }
        // the history currents into the rows: every row from +0.0, its terms in the stamping order
        let inj = &mut self.inj;
        let nu = self.nu;
        let ihs = &self.cur.ih;
        inj[..nu].fill(0.0);
        let (mut rows, mut terms) = (&self.inc_rows[..], &self.inc_terms[..]);
        for &(k, m) in &self.inc_class {
            let (k, m) = (k as usize, m as usize);
            let (class_rows, rest_rows) = rows.split_at(m);
            let (class_terms, rest_terms) = terms.split_at(k * m);
            for (&r, row_terms) in class_rows.iter().zip(class_terms.chunks_exact(k)) {
                let mut acc = 0.0;
                for &(i, sg) in row_terms {
                    acc += sg * ihs[i as usize];
                }
                inj[r as usize] = acc;
            }
            (rows, terms) = (rest_rows, rest_terms);
        }
        // the rows past `nu` (supernode members) only carry current-source and forward-voltage
        // injections; with none, they stay +0.0 and moving them to the root rows (below) is the
        // identity (the summed rows are never -0.0: each sum starts from +0.0)
        let member_inj = !self.isrc.is_empty() || !self.vf_list.is_empty();
        if member_inj {
            inj[nu..].fill(0.0);
        }
        for &(a, b, s) in &self.isrc {
            let i = self.src_val[s as usize];
            inj[a as usize] -= i;
            inj[b as usize] += i;
        }
        for &k in &self.vf_list {
            let k = k as usize;
            if self.sw_on[k] {
                let i = self.sw_gon[k] * self.sw_vf[k];
                inj[self.sw_a[k] as usize] += i;
                inj[self.sw_b[k] as usize] -= i;
            }
        }
        for &(br, s) in &self.mna {
            inj[br as usize] = self.src_val[s as usize];
        }
        // current-source and forward-voltage injections into supernode members go to the root rows
        if member_inj {
            for o in &self.off {
                inj[o.root as usize] += inj[o.node as usize];
            }
        }
        let xn = &mut self.next.x;
        for &(node, s, sign) in &self.known {
            xn[node as usize] = sign * self.src_val[s as usize];
        }
        xn[self.ng] = 0.0;
        for o in &self.off {
            xn[o.val as usize] = xn[o.parent_val as usize] + o.sign * self.src_val[o.src as usize];
        }
        let f = &self.cache.factors[self.active];
        for &(r, c, v) in &f.uk {
            inj[r as usize] -= v * xn[c as usize];
        }
        self.prof.lap(PH_ASSEMBLY);
        f.solve(&inj[..self.nu], &mut self.ysc, &mut xn[..self.nu]);
        self.prof.lap(PH_SOLVE);
        self.stats.solves += 1;
        for o in &self.off {
            xn[o.node as usize] = xn[o.root as usize] + xn[o.val as usize];
        }
        // the branch states at `t_to`, and their history currents for the next trapezoidal step
        // (the expressions of `history` on the same values, so the bits are the same)
        let (ih, next) = (&self.cur.ih, &mut self.next);
        let xn = &next.x;
        let (rl_ih, rest) = next.ih.split_at_mut(self.ih_cap0);
        let (cap_ih, grp_ih) = rest.split_at_mut(self.ih_grp0 - self.ih_cap0);
        let rl = self
            .rl_a
            .iter()
            .zip(&self.rl_b)
            .zip(self.rl_g.iter().zip(&self.rl_kt))
            .zip(&ih[..self.ih_cap0])
            .zip(next.rl_i.iter_mut().zip(rl_ih.iter_mut()));
        for ((((&a, &b), (&g, &kt)), &ih), (out, ih_out)) in rl {
            let v = xn[a as usize] - xn[b as usize];
            let i = g * v + ih;
            *out = i;
            *ih_out = rl_trap_history(g, kt, v, i);
        }
        let caps = self
            .cap_a
            .iter()
            .zip(&self.cap_b)
            .zip(&self.cap_g)
            .zip(&ih[self.ih_cap0..self.ih_grp0])
            .zip(next.cap_v.iter_mut().zip(next.cap_i.iter_mut()))
            .zip(cap_ih.iter_mut());
        for (((((&a, &b), &g), &ih), (cv, ci)), ih_out) in caps {
            let v = xn[a as usize] - xn[b as usize];
            let gv = g * v;
            *cv = v;
            *ci = gv - ih;
            *ih_out = gv + *ci;
        }
        for gi in 0..self.grp_m.len() {
            let mm = self.grp_m[gi] as usize;
            let off = self.grp_off[gi] as usize;
            let mo = self.grp_moff[gi] as usize;
            let (va, vb) = self.grp_v.split_at_mut(self.grp_pa.len());
            let (va, vb) = (&mut va[off..off + mm], &mut vb[off..off + mm]);
            let (y, ykt) = (&self.grp_y[mo..], &self.grp_ykt[mo..]);
            let (pa, pb) = (&self.grp_pa[off..], &self.grp_pb[off..]);
            let (i_new, ih_new) = (&mut next.grp_i[off..], &mut grp_ih[off..]);
            let ih = &ih[self.ih_grp0 + off..];
            by_ports!(mm, va, vb, |m, v, iv| group::update(
                m,
                (xn, pa, pb),
                (y, ykt),
                ih,
                v,
                iv,
                i_new,
                ih_new
            ));
        }
        next.ih_ok = true;
        self.prof.lap(PH_UPDATE);
    }

    #[inline]
    fn sw_current(&self, x: &[f64], k: usize) -> f64 {
        let v = x[self.sw_a[k] as usize] - x[self.sw_b[k] as usize];
        if self.sw_on[k] {
            self.sw_gon[k] * (v - self.sw_vf[k])
        } else {
            self.sw_goff[k] * v
        }
    }

    /// Earliest state-change fraction in (t_cur, t_cur + h]; the devices with a finite fraction go to
    /// `ev`, their fractions to `sw_alpha`.
    fn find_events(&mut self, t_cur: f64, h: f64) -> f64 {
        let mut amin = f64::INFINITY;
        self.ev.clear();
        let interpolation = self.opts.interpolation;
        let mut push = |alpha: &mut [f64], ev: &mut Vec<u32>, k: u32, mut a: f64| {
            if !interpolation {
                // without interpolation every change acts at the end of the step
                a = if a <= 1.0 { 1.0 } else { a };
            }
            alpha[k as usize] = a;
            ev.push(k);
            if a < amin {
                amin = a;
            }
        };
        let (x0, x1) = (&self.cur.x, &self.next.x);
        for d in &self.sw_diodes {
            let k = d.k;
            let (sa, sb) = (d.a as usize, d.b as usize);
            let (v0, v1) = (x0[sa] - x0[sb], x1[sa] - x1[sb]);
            let vf = d.vf;
            if self.sw_on[k as usize] {
                let g = d.gon;
                let (i0, i1) = (g * (v0 - vf), g * (v1 - vf));
                if i1 < 0.0 {
                    let a = if i0 <= 0.0 { 0.0 } else { i0 / (i0 - i1) };
                    push(&mut self.sw_alpha, &mut self.ev, k, a);
                }
            } else {
                let (q0, q1) = (v0 - vf, v1 - vf);
                if q1 > 0.0 {
                    let a = if q0 >= 0.0 { 0.0 } else { q0 / (q0 - q1) };
                    push(&mut self.sw_alpha, &mut self.ev, k, a);
                }
            }
        }
        if self.gates_pending {
            let mut any = false;
            for &k in &self.sw_gates {
                if let SwKind::Gate {
                    pending: Some((_, te)),
                } = &self.sw_kind[k as usize]
                {
                    any = true;
                    let a = ((te - t_cur) / h).max(0.0);
                    push(&mut self.sw_alpha, &mut self.ev, k, a);
                }
            }
            self.gates_pending = any;
        }
        for &k in &self.sw_others {
            let ku = k as usize;
            let mut a = f64::INFINITY;
            let on = self.sw_on[ku];
            match &self.sw_kind[ku] {
                SwKind::VSwitch { cp, cn, von, voff } => {
                    let q0 = x0[*cp as usize] - x0[*cn as usize];
                    let q1 = x1[*cp as usize] - x1[*cn as usize];
                    let th = if on { *voff } else { *von };
                    let (d0, d1) = (q0 - th, q1 - th);
                    let crossed = if on { d1 < 0.0 } else { d1 > 0.0 };
                    if crossed {
                        a = if (on && d0 <= 0.0) || (!on && d0 >= 0.0) {
                            0.0
                        } else {
                            d0 / (d0 - d1)
                        };
                    }
                }
                SwKind::Time {
                    times,
                    next,
                    at_zero,
                } => {
                    if let Some(&tt) = times.get(*next) {
                        if on && *at_zero {
                            if tt <= t_cur + h {
                                let (i0, i1) = (self.sw_current(x0, ku), self.sw_current(x1, ku));
                                if i0 == 0.0 || i0 * i1 <= 0.0 {
                                    let az = if i0 == 0.0 { 0.0 } else { i0 / (i0 - i1) };
                                    let ta = ((tt - t_cur) / h).max(0.0);
                                    if az >= ta - 1e-12 {
                                        a = az;
                                    }
                                }
                            }
                        } else {
                            a = ((tt - t_cur) / h).max(0.0);
                        }
                    }
                }
                SwKind::Diode | SwKind::Gate { .. } => {}
            }
            if a.is_finite() {
                push(&mut self.sw_alpha, &mut self.ev, k, a);
            }
        }
        amin
    }

    /// Apply the changes of all devices in `ev` whose event fraction is within `amax`; returns whether
    /// the switching state changed and the last (highest-numbered) device changed.
    fn apply_events(&mut self, amax: f64) -> (bool, usize) {
        let mut changed = false;
        let mut last = usize::MAX;
        for i in 0..self.ev.len() {
            let k = self.ev[i] as usize;
            if self.sw_alpha[k] > amax {
                continue;
            }
            let on = self.sw_on[k];
            let new_on = match &mut self.sw_kind[k] {
                SwKind::Diode | SwKind::VSwitch { .. } => !on,
                SwKind::Gate { pending } => {
                    let s = pending.map(|p| p.0).unwrap_or(on);
                    *pending = None;
                    self.next_due = f64::NEG_INFINITY;
                    s
                }
                SwKind::Time { next, .. } => {
                    *next += 1;
                    self.next_due = f64::NEG_INFINITY;
                    !on
                }
            };
            if self.toggle(k, new_on) {
                changed = true;
                if last == usize::MAX || k > last {
                    last = k;
                }
            }
        }
        (changed, last)
    }

    /// Apply commands due at or before the current time (gate commands, breaker toggles). With
    /// `initial`, also settle the initial states (no damping trigger).
    fn apply_due(&mut self, _initial: bool) -> Result<bool, StepErr> {
        let t = self.t;
        let eps = 1e-9 * self.dt;
        if t + eps < self.next_due {
            return Ok(false);
        }
        let mut changed = false;
        let mut next_due = f64::INFINITY;
        for k in 0..self.sw_a.len() {
            let on = self.sw_on[k];
            let mut new_on = on;
            match &mut self.sw_kind[k] {
                SwKind::Gate { pending } => {
                    if let Some((s, te)) = *pending {
                        if te <= t + eps {
                            new_on = s;
                            *pending = None;
                        } else {
                            next_due = next_due.min(te);
                        }
                    }
                }
                SwKind::Time {
                    times,
                    next,
                    at_zero,
                } => {
                    while let Some(&tt) = times.get(*next) {
                        if tt > t + eps || (new_on && *at_zero) {
                            break;
                        }
                        new_on = !new_on;
                        *next += 1;
                    }
                    // a breaker waiting for its current zero acts through the event search only
                    if let Some(&tt) = times.get(*next) {
                        if !(new_on && *at_zero) {
                            next_due = next_due.min(tt);
                        }
                    }
                }
                _ => {}
            }
            if self.toggle(k, new_on) {
                changed = true;
            }
        }
        self.next_due = next_due;
        if changed {
            self.ensure_factor()?;
        }
        Ok(changed)
    }

    /// Advance one grid step, handling switching events inside it.
    fn advance(&mut self) -> Result<(), SimError> {
        let dt = self.dt;
        let target = (self.step + 1) as f64 * dt;
        let eps = 1e-9 * dt;
        if self.apply_due(false).map_err(|e| e.at(self.t))? && self.opts.damping == Damping::Cda {
            self.damp_left = 2;
        }
        let mut t_cur = self.t;
        let mut resolves = 0u32;
        let mut last_dev = usize::MAX;
        loop {
            let (h, method) = if self.damp_left > 0 {
                (dt * 0.5, Method::BeHalf)
            } else {
                (dt, Method::Trap)
            };
            let on_grid = t_cur == self.t && method == Method::Trap;
            let t_to = if on_grid { target } else { t_cur + h };
            self.prof.lap(PH_SWITCHING);
            self.solve(
                t_to,
                if on_grid { Some(self.step + 1) } else { None },
                method,
            );
            let amin = if self.sw_a.is_empty() {
                f64::INFINITY
            } else {
                self.find_events(t_cur, h)
            };
            let t_ev = t_cur + amin * h;
            if amin <= 1.0 && t_ev <= target + eps {
                resolves += 1;
                self.stats.resolves += 1;
                if resolves > self.opts.max_resolves {
                    let dev = if last_dev == usize::MAX { 0 } else { last_dev };
                    return Err(SimError::Chatter {
                        t: t_ev,
                        element: self.elem_names[self.sw_owner[dev] as usize].clone(),
                        count: resolves,
                    });
                }
                let tol = amin + 1e-9;
                if amin > 1e-12 {
                    // move to the event instant
                    let f = amin;
                    std::mem::swap(&mut self.tmp, &mut self.cur);
                    self.cur.lerp(&self.tmp, &self.next, f);
                    t_cur = t_ev;
                    if amin < 1.0 - 1e-12 {
                        self.stats.interpolated_events += 1;
                    }
                }
                let (changed, dev) = self.apply_events(tol);
                if dev != usize::MAX {
                    last_dev = dev;
                }
                if changed {
                    self.ensure_factor().map_err(|e| e.at(t_cur))?;
                    if self.opts.damping == Damping::Cda {
                        self.damp_left = 2;
                    }
                } else if amin <= 1e-12 && !changed {
                    // a non-switching event (e.g. arming); avoid an endless loop
                    continue;
                }
                if (t_cur - target).abs() <= eps {
                    break;
                }
                continue;
            }
            if t_to >= target - eps {
                if t_to > target + eps {
                    let f = (target - t_cur) / h;
                    std::mem::swap(&mut self.tmp, &mut self.cur);
                    self.cur.lerp(&self.tmp, &self.next, f);
                } else {
                    std::mem::swap(&mut self.cur, &mut self.next);
                }
                if method == Method::BeHalf {
                    self.damp_left -= 1;
                }
                break;
            }
            std::mem::swap(&mut self.cur, &mut self.next);
            t_cur = t_to;
            if method == Method::BeHalf {
                self.damp_left -= 1;
            }
        }
        self.prof.lap(PH_SWITCHING);
        self.step += 1;
        self.t = target;
        self.stats.steps += 1;
        if resolves > self.stats.max_resolves_in_step {
            self.stats.max_resolves_in_step = resolves;
        }
        Ok(())
    }

    fn check_finite(&self) -> Result<(), SimError> {
        if all_finite(&self.cur.x)
            && all_finite(&self.cur.rl_i)
            && all_finite(&self.cur.grp_i)
            && all_finite(&self.cur.cap_i)
        {
            return Ok(());
        }
        let location = if let Some(i) = self.cur.x.iter().position(|v| !v.is_finite()) {
            format!("node {}", self.names[i])
        } else {
            let i = self.cur.rl_i.iter().position(|v| !v.is_finite());
            let i2 = self.cur.grp_i.iter().position(|v| !v.is_finite());
            let name = self
                .elem
                .iter()
                .position(|e| {
                    matches!(e, ElemRef::Cur(Cur::Rl(k)) if Some(*k as usize) == i)
                        || matches!(e, ElemRef::Cur(Cur::Grp(k)) if Some(*k as usize) == i2)
                })
                .map(|e| self.elem_names[e].clone())
                .unwrap_or_else(|| "an inductive branch".into());
            format!("element {name}")
        };
        Err(SimError::NonFinite {
            t: self.t,
            location,
        })
    }

    fn node_ref(&self, n: NodeId) -> NodeRef {
        match (self.derived.get(n.index()), self.node_map.get(n.index())) {
            (Some(Some(d)), _) => NodeRef::Derived(*d),
            (_, Some(&i)) => NodeRef::Index(i),
            _ => NodeRef::Invalid,
        }
    }

    #[inline]
    fn node_ref_value(&self, r: &NodeRef) -> f64 {
        match r {
            NodeRef::Index(i) => self.cur.x[*i as usize],
            NodeRef::Derived(d) => {
                let (va, vb) = (self.cur.x[d.a as usize], self.cur.x[d.b as usize]);
                let i = self.cur_value(d.cur);
                va - d.r_before * i - d.lfrac * (va - vb - d.r * i)
            }
            NodeRef::Invalid => f64::NAN,
        }
    }

    pub(crate) fn node_voltage(&self, n: NodeId) -> f64 {
        if let Some(Some(d)) = self.derived.get(n.index()) {
            let (va, vb) = (self.cur.x[d.a as usize], self.cur.x[d.b as usize]);
            let i = self.cur_value(d.cur);
            return va - d.r_before * i - d.lfrac * (va - vb - d.r * i);
        }
        self.node_map
            .get(n.index())
            .map(|&i| self.cur.x[i as usize])
            .unwrap_or(f64::NAN)
    }

    #[inline]
    fn cur_value(&self, c: Cur) -> f64 {
        let x = &self.cur.x;
        match c {
            Cur::Res { a, b, g } => g * (x[a as usize] - x[b as usize]),
            Cur::Rl(k) => self.cur.rl_i[k as usize],
            Cur::Cap(k) => self.cur.cap_i[k as usize],
            Cur::Grp(k) => self.cur.grp_i[k as usize],
            Cur::Mna(k) => x[k as usize],
            Cur::Isrc { src } => self.src_val[src as usize],
            Cur::Sw(k) => self.sw_current(x, k as usize),
        }
    }

    pub(crate) fn element_current(&self, e: ElementId, port: usize) -> f64 {
        match self.elem.get(e.index()) {
            Some(ElemRef::Cur(c)) => self.cur_value(*c),
            Some(ElemRef::Chain { cur, sign }) => sign * self.cur_value(*cur),
            Some(ElemRef::KnownSrc { node, sign }) => {
                self.known_src_current(self.known_pos[*node as usize] as usize, *sign)
            }
            Some(ElemRef::OffSrc { k }) => self.off_current(*k as usize),
            Some(ElemRef::Switch(k)) => self.sw_current(&self.cur.x, *k as usize),
            Some(ElemRef::Igbt { sw, d }) => {
                self.sw_current(&self.cur.x, *sw as usize)
                    - self.sw_current(&self.cur.x, *d as usize)
            }
            Some(ElemRef::Transformer {
                w1,
                rm,
                grp_off,
                m,
                series,
            }) => {
                if port == 0 {
                    if *series {
                        self.cur_value(*w1)
                    } else {
                        self.cur.grp_i[*grp_off as usize]
                            + rm.map(|r| self.cur_value(r)).unwrap_or(0.0)
                    }
                } else if port < *m as usize {
                    self.cur.grp_i[*grp_off as usize + port]
                } else {
                    f64::NAN
                }
            }
            _ => f64::NAN,
        }
    }

    /// Current of the source fixing known node `known[k]` (KCL over its incident branches), with the
    /// element's `sign`.
    #[inline]
    fn known_src_current(&self, k: usize, sign: f64) -> f64 {
        let s: f64 = self.known_inc[k]
            .iter()
            .map(|&(c, sg)| sg * self.cur_value(c))
            .sum();
        -sign * s
    }

    /// Current pos->neg through the eliminated source of supernode member `k`, A: KCL at its node over
    /// the other elements and the sources hanging off it (recursively).
    fn off_current(&self, k: usize) -> f64 {
        let mut s: f64 = self.off_inc[k]
            .iter()
            .map(|&(c, sg)| sg * self.cur_value(c))
            .sum();
        for &ch in &self.off_children[k] {
            s -= self.off[ch as usize].sign * self.off_current(ch as usize);
        }
        -self.off[k].sign * s
    }

    pub(crate) fn switch_state(&self, e: ElementId) -> bool {
        match self.elem.get(e.index()) {
            Some(ElemRef::Switch(k)) => self.sw_on[*k as usize],
            Some(ElemRef::Igbt { sw, d }) => self.sw_on[*sw as usize] || self.sw_on[*d as usize],
            _ => false,
        }
    }

    pub(crate) fn probe(&self, p: Probe) -> f64 {
        match p {
            Probe::Voltage(a, b) => self.node_voltage(a) - self.node_voltage(b),
            Probe::Current(e) => self.element_current(e, 0),
            Probe::WindingCurrent(e, k) => self.element_current(e, k),
            Probe::SwitchState(e) => f64::from(u8::from(self.switch_state(e))),
        }
    }

    pub(crate) fn set_gate(&mut self, e: ElementId, on: bool, edge_time: Option<f64>) {
        let k = match self.elem.get(e.index()) {
            Some(ElemRef::Switch(k))
                if matches!(self.sw_kind[*k as usize], SwKind::Gate { .. }) =>
            {
                *k
            }
            Some(ElemRef::Igbt { sw, .. }) => *sw,
            _ => {
                let name = self
                    .elem_names
                    .get(e.index())
                    .cloned()
                    .unwrap_or_else(|| format!("#{}", e.index()));
                self.ctrl_err = Some(format!(
                    "set_gate on `{name}`, which is not a gate switch or IGBT"
                ));
                return;
            }
        };
        let te = edge_time.unwrap_or(self.t).max(self.t);
        let cur_on = self.sw_on[k as usize];
        if let SwKind::Gate { pending } = &mut self.sw_kind[k as usize] {
            if on == cur_on {
                *pending = None;
            } else {
                *pending = Some((on, te));
                self.gates_pending = true;
                self.next_due = self.next_due.min(te);
            }
        }
    }

    pub(crate) fn set_source(&mut self, e: ElementId, value: f64) {
        let src = match (self.elem.get(e.index()), self.elem_names.get(e.index())) {
            (Some(ElemRef::Cur(Cur::Isrc { src })), _) => Some(*src),
            (Some(ElemRef::Cur(Cur::Mna(br))), _) => {
                self.mna.iter().find(|m| m.0 == *br).map(|m| m.1)
            }
            (Some(ElemRef::KnownSrc { node, .. }), _) => {
                self.known.iter().find(|k| k.0 == *node).map(|k| k.1)
            }
            (Some(ElemRef::OffSrc { k }), _) => Some(self.off[*k as usize].src),
            _ => None,
        };
        match src {
            Some(s) if self.src_ext[s as usize] => self.src_val[s as usize] = value,
            _ => {
                let name = self
                    .elem_names
                    .get(e.index())
                    .cloned()
                    .unwrap_or_else(|| format!("#{}", e.index()));
                self.ctrl_err = Some(format!(
                    "set_source on `{name}`, which is not a source with an External waveform"
                ));
            }
        }
    }
}
