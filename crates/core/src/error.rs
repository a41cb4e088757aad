//! Error types of the core: [`CoreError`] for building a circuit or simulation, [`SimError`] for a failing run.

/// An error while building a [`crate::Circuit`] or preparing a [`crate::Simulation`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CoreError {
    /// An element parameter is out of range (non-finite, zero or negative where that is not allowed).
    #[error("element `{element}`: invalid {what} = {value}")]
    InvalidValue {
        /// Element name.
        element: String,
        /// Which parameter.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A saturable inductor's flux-current curve is unusable (too few points, not monotone, a zero
    /// slope, not through the origin, not finite, too many points).
    #[error("element `{element}`: flux-current curve: {reason}")]
    SaturationCurve {
        /// Element name.
        element: String,
        /// What is wrong with the curve.
        reason: String,
    },
    /// Two elements with the same name.
    #[error("duplicate element name `{name}`")]
    DuplicateName {
        /// The repeated name.
        name: String,
    },
    /// An element id used in a call refers to an element of the wrong kind.
    #[error("element `{element}`: {reason}")]
    WrongElement {
        /// Element name.
        element: String,
        /// What was expected.
        reason: String,
    },
    /// An element id or node id that does not belong to this circuit.
    #[error("unknown {what} id {index}")]
    UnknownId {
        /// "node" or "element".
        what: &'static str,
        /// The raw index.
        index: usize,
    },
    /// Nodes without any conducting path to ground (the nodal matrix would be singular).
    #[error("floating node(s) without a path to ground: {}", nodes.join(", "))]
    FloatingNodes {
        /// Names of the floating nodes.
        nodes: Vec<String>,
    },
    /// Ideal voltage sources forming a loop (or two sources in parallel).
    #[error("loop of ideal voltage sources: {}", elements.join(", "))]
    VoltageSourceLoop {
        /// Names of the sources in the loop.
        elements: Vec<String>,
    },
    /// The conductance matrix is numerically singular.
    #[error("singular conductance matrix at node(s) {}", nodes.join(", "))]
    Singular {
        /// Names of the nodes (or branch unknowns) where the pivot vanished.
        nodes: Vec<String>,
    },
    /// A line mode's travel time is shorter than one time step (a Bergeron line cannot
    /// represent it).
    #[error(
        "line `{element}`: travel time {tau:e} s is shorter than the time step {dt:e} s; \
         use a pi-section (or a smaller step)"
    )]
    LineTooShort {
        /// Element name.
        element: String,
        /// The mode's travel time, s.
        tau: f64,
        /// The time step, s.
        dt: f64,
    },
    /// The lines' history buffers (two values per mode and step of travel time) would exceed
    /// their limit.
    #[error(
        "line `{element}`: its travel times of up to {steps:e} steps take the lines' history \
         buffers beyond limit MAX_LINE_HISTORY = {limit} values (a larger step, or shorter lines)"
    )]
    LineTooLong {
        /// Element name.
        element: String,
        /// Its longest travel time in steps.
        steps: f64,
        /// The limit, values.
        limit: u64,
    },
    /// The phasor nodal matrix of a frequency scan is singular at a frequency.
    #[error(
        "the phasor nodal matrix is singular at {freq_hz} Hz: a node without a path to ground at \
         that frequency (only current sources or ideal open switches), or a loop of voltage sources"
    )]
    SingularAt {
        /// The frequency, Hz.
        freq_hz: f64,
    },
    /// The circuit cannot start in its periodic steady state (`--init steady`).
    #[error("cannot start in the steady state: element `{element}`: {reason}")]
    SteadyState {
        /// The element that prevents it.
        element: String,
        /// Why.
        reason: String,
    },
    /// A snapshot does not fit the network it is loaded into.
    #[error("cannot load the snapshot: {reason}")]
    Snapshot {
        /// Why.
        reason: String,
    },
    /// The DC operating point (the start of a `.tran` without `UIC`, `--init op`) cannot be
    /// found.
    #[error("no DC operating point: `{name}`: {reason}")]
    OperatingPoint {
        /// The node(s) or element that prevents it.
        name: String,
        /// Why.
        reason: String,
    },
    /// A simulation option is out of range.
    #[error("invalid option {what}: {reason}")]
    InvalidOption {
        /// Option name.
        what: &'static str,
        /// Why.
        reason: String,
    },
}

/// An error during [`crate::Simulation::run`]; always says when (simulated time, s) and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The conductance matrix of a switching state is singular (e.g. a node isolated by open ideal switches).
    #[error("t = {t:.9e} s: singular conductance matrix at node(s) {}", nodes.join(", "))]
    Singular {
        /// Simulated time, s.
        t: f64,
        /// Offending node names.
        nodes: Vec<String>,
    },
    /// Switch/diode states did not settle within the re-solve bound.
    #[error("t = {t:.9e} s: switching chatter, `{element}` toggled {count} times without a consistent state")]
    Chatter {
        /// Simulated time, s.
        t: f64,
        /// The element that kept toggling.
        element: String,
        /// Number of re-solves at this time point.
        count: u32,
    },
    /// The Newton iteration of a solve with nonlinear devices did not converge.
    #[error(
        "t = {t:.9e} s: Newton iteration did not converge at element `{element}` after \
         {iterations} iterations (last voltage change {dv:e} V)"
    )]
    NoConvergence {
        /// Simulated time, s (the start of the failing solve).
        t: f64,
        /// The device with the largest voltage change in the last iteration.
        element: String,
        /// Iterations made.
        iterations: u32,
        /// Its last voltage change, V (NaN: a singular port system).
        dv: f64,
    },
    /// A node voltage, branch current or recorded probe value became NaN or infinite.
    #[error("t = {t:.9e} s: non-finite value at {location}")]
    NonFinite {
        /// Simulated time, s.
        t: f64,
        /// The node or element.
        location: Location,
    },
    /// A controller addressed an element that cannot take that command.
    #[error("t = {t:.9e} s: controller error: {message}")]
    Control {
        /// Simulated time, s.
        t: f64,
        /// What went wrong.
        message: String,
    },
    /// The sink failed.
    #[error("t = {t:.9e} s: output sink failed: {source}")]
    Sink {
        /// Simulated time, s.
        t: f64,
        /// The sink's error.
        source: SinkError,
    },
}

/// Where a non-finite value appeared ([`SimError::NonFinite`]); displayed as `node <name>`
/// (with ` (elements <e1>, <e2>)` when elements touch it), `element <name>` (a recorded current
/// probe too), `probe v(<a>,<b>)` or `element <name> winding <k>`.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Location {
    /// A node voltage (or a branch unknown, named `I(<source>)`, or a supernode offset).
    Node {
        /// The node's name.
        name: String,
        /// Up to four elements touching the node, in element order.
        elements: Vec<String>,
    },
    /// The current of an inductive element.
    Element {
        /// The element's name.
        name: String,
    },
    /// An inductive branch that belongs to no single element.
    InductiveBranch,
    /// A recorded voltage probe v(a, b) (an overflowing difference of finite node voltages).
    NodePair {
        /// The first node's name.
        a: String,
        /// The second node's name.
        b: String,
    },
    /// A recorded winding-current probe of a transformer.
    Winding {
        /// The transformer's name.
        name: String,
        /// The winding, 1-based.
        winding: usize,
    },
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::Node { name, elements } if elements.is_empty() => write!(f, "node {name}"),
            Location::Node { name, elements } => {
                write!(f, "node {name} (elements {})", elements.join(", "))
            }
            Location::Element { name } => write!(f, "element {name}"),
            Location::InductiveBranch => write!(f, "element an inductive branch"),
            Location::NodePair { a, b } => write!(f, "probe v({a},{b})"),
            Location::Winding { name, winding } => write!(f, "element {name} winding {winding}"),
        }
    }
}

/// Error returned by a [`crate::Sink`]: why the output of a run could not take a row.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SinkError {
    /// Writing an output file or stream failed.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file being written.
        path: std::path::PathBuf,
        /// The kind of the I/O error (`StorageFull`, `BrokenPipe`, ...).
        kind: std::io::ErrorKind,
        /// The I/O error's message.
        message: String,
    },
    /// The output refused the row: a time not after the previous row's, a wrong number of
    /// values, a row after the output was finished.
    #[error("{message}")]
    Rejected {
        /// What the output said.
        message: String,
    },
}

impl SinkError {
    /// The error of a failed write of `path`.
    pub fn io(path: impl Into<std::path::PathBuf>, e: &std::io::Error) -> Self {
        SinkError::Io {
            path: path.into(),
            kind: e.kind(),
            message: e.to_string(),
        }
    }

    /// A row the output refused, with its message.
    pub fn rejected(message: impl Into<String>) -> Self {
        SinkError::Rejected {
            message: message.into(),
        }
    }
}
