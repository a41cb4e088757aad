//! emt-core: the EMT simulation engine (modified nodal analysis, trapezoidal companion models, switches,
//! diodes, transformers, a cached sparse LU, controllers and output sinks). No I/O. See
//! `docs/architecture.md` and `docs/models.md`.

pub mod behav;
mod circuit;
mod control;
mod elements;
mod error;
mod ids;
mod model;
mod nonlinear;
pub mod scan;
mod sim;
mod solver;
mod waveform;

pub use circuit::{Circuit, ElementKind};
pub use control::{ControlIo, Controller, NullSink, RowsError, Sink, VecSink, MAX_BLOCK_BYTES};
pub use error::{CoreError, Location, SimError, SinkError};
pub use ids::{ElementId, NodeId};
pub use model::{
    Connection, Controlled, DiodeModel, LineMatrixError, LineMode, LineModel, SwitchModel,
    ThreePhaseWinding, VSwitchModel, Winding,
};
pub use nonlinear::{ArresterLaw, BehavLaw, NlDevice, Sidewall, SpiceDiode, K_OVER_Q, VT_27C};
pub use sim::{
    Damping, PhaseTimes, Probe, RunStats, Section, SimOptions, Simulation, Snapshot, SplitMode,
    PARALLEL_MIN_UNKNOWNS, PARALLEL_MIN_UNKNOWNS_BLOCKS, PROFILE_SAMPLE, SPLIT_ENGINES,
    SPLIT_NODES,
};
pub use waveform::Waveform;
