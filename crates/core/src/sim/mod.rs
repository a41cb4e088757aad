//! The simulation engine: [`Engine`] holds the compiled element families by name, the matrix and
//! its factorisation cache, the states and the run bookkeeping; the submodules hold one concern
//! each (public API, compile passes, step kernels, switching, probes, controller I/O, profiling).

mod api;
pub(crate) mod compile;
mod control_io;
mod dc_op;
pub(crate) mod dense;
mod gather;
mod ic_row;
pub(crate) mod init;
pub(crate) mod kernel;
mod newton;
mod partition;
mod probes;
mod profile;
mod rows;
pub(crate) mod snapshot;
mod state;
mod step;
mod switching;
mod team;

pub use api::{Damping, Probe, RunStats, SimOptions, Simulation};
pub(crate) use partition::Partition;
pub use partition::{
    SplitMode, PARALLEL_MIN_UNKNOWNS, PARALLEL_MIN_UNKNOWNS_BLOCKS, SPLIT_ENGINES, SPLIT_NODES,
};
pub use profile::{PhaseTimes, PROFILE_SAMPLE};
pub use snapshot::{Section, Snapshot};

use crate::elements::branch::{Derived, RlBranches};
use crate::elements::capacitor::Capacitors;
use crate::elements::coupled::CoupledGroups;
use crate::elements::line::Lines;
use crate::elements::saturable::Saturables;
use crate::elements::source::{CurrentSource, KnownNodes, MnaBranch, Sources};
use crate::elements::supernode::Supernodes;
use crate::elements::switch::Switches;
use crate::elements::ElemRef;
use crate::SimError;
use compile::incidence::Incidence;
use control_io::ControlError;
use kernel::Kernel;
use profile::Prof;
use state::State;
use switching::Factorisation;

/// The compiled network and its run state.
#[derive(Debug)]
pub(crate) struct Engine {
    /// Present time, s.
    pub t: f64,
    /// Time step, s.
    pub dt: f64,
    /// Grid steps taken.
    step: u64,
    /// The options it was built with.
    opts: SimOptions,
    /// Circuit node -> MNA index (solved, known, supernode member or ground).
    node_map: Vec<u32>,
    /// Circuit node -> its derivation when it is an inner node of a merged chain.
    derived: Vec<Option<Derived>>,
    /// Names of the MNA indices (nodes, `I(<source>)` branch unknowns, offsets, ground).
    names: Vec<String>,
    /// Names of the circuit's elements.
    elem_names: Vec<String>,
    /// Solved unknowns (free nodes, then MNA branch currents).
    nu: usize,
    /// Free nodes (the first unknowns).
    nfree: usize,
    /// Index of ground in `x` (all MNA indices before it).
    ng: usize,
    /// R-L branches.
    rl: RlBranches,
    /// Capacitors.
    caps: Capacitors,
    /// Coupled inductor groups and transformers.
    groups: CoupledGroups,
    /// Source waveforms and values.
    sources: Sources,
    /// Nodes fixed by grounded voltage sources.
    known: KnownNodes,
    /// Voltage sources solved by MNA.
    mna: Vec<MnaBranch>,
    /// Current sources.
    isrc: Vec<CurrentSource>,
    /// Voltage sources eliminated into supernodes.
    supernodes: Supernodes,
    /// Switches, diodes and IGBTs.
    switches: Switches,
    /// The switches whose control is a behavioural voltage source's output, with the source.
    driven: Vec<compile::driven::Driven>,
    /// Distributed-parameter lines.
    lines: Lines,
    /// Nonlinear devices and their Newton iteration.
    nl: newton::Newton,
    /// Saturable inductors.
    sat: Saturables,
    /// The incidence of the history currents on the solved rows.
    inc: Incidence,
    /// The matrix pattern, values and factorisation cache.
    fact: Factorisation,
    /// The state at `t` (boxed, as are the two others: a step swaps the pointers, not the
    /// states' dozen vector headers).
    cur: Box<State>,
    /// The state at the end of the present solve.
    next: Box<State>,
    /// Scratch state for interpolation.
    tmp: Box<State>,
    /// Right-hand side (all MNA indices), A.
    inj: Vec<f64>,
    /// Scratch of the triangular solves.
    ysc: Vec<f64>,
    /// What each circuit element compiled to.
    elem: Vec<ElemRef>,
    /// Backward-Euler half steps still to take (critical damping adjustment).
    damp_left: u32,
    /// The first controller error of the present control call.
    ctrl_err: Option<ControlError>,
    /// Statistics so far.
    pub stats: RunStats,
    /// The phase timer.
    prof: Prof,
    /// Whether the first `run` has recorded t = 0.
    started: bool,
    /// Whether the state was set by the steady start (its t = 0 row is already consistent).
    steady_started: bool,
    /// The passes of a step this network needs.
    kern: Kernel,
    /// The probe values of the steps of a block, for a part of a split network (`partition`).
    tape: partition::Tape,
}

/// The integration rule of one solve.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Method {
    /// Trapezoidal over a full step.
    Trap,
    /// Backward Euler over half a step.
    BeHalf,
}

/// Errors inside a step before the time is attached.
enum StepErr {
    /// A singular matrix at these unknowns.
    Singular(Vec<String>),
}

impl StepErr {
    fn at(self, t: f64) -> SimError {
        match self {
            StepErr::Singular(nodes) => SimError::Singular { t, nodes },
        }
    }
}
