//! Interfaces to the outside of the core: the output [`Sink`], the [`Controller`] trait and the
//! [`ControlIo`] view a controller gets each control period.

use crate::sim::{Engine, Partition};
use crate::{ElementId, NodeId, SinkError};

/// Receives `(t, probe values in add_probe order)` every recorded step (see
/// [`crate::SimOptions::record_every`]); returning `Ok(false)` stops the run.
///
/// A sink may take its rows in blocks ([`Sink::block_rows`] above 1): the run then gathers the
/// rows of up to that many recorded steps into one buffer and hands them over together through
/// [`Sink::record_rows`], after those steps were run, and whatever remains when the run ends (at
/// its stop time, at an error, or when the sink stops it). A block sink receives the same rows in
/// the same order as [`Sink::record`] would; a failing run hands over every row before the failing
/// step first. A block sink that stops the run stops it at the end of the block: the rows of the
/// block after the one it stopped at are not recorded, and the run's time is the block's last.
pub trait Sink {
    /// Record one time point; `t` in s, values in V / A / 0-1 as the probes define.
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError>;

    /// Most rows the sink takes in one [`Sink::record_rows`] call; 1 (the default): row by row
    /// through [`Sink::record`]. The run bounds it by the row width (at most
    /// [`MAX_BLOCK_BYTES`] of values per block).
    fn block_rows(&self) -> usize {
        1
    }

    /// Record whole rows: `rows` holds rows of `n + 1` values each, the time (s) then the `n` probe
    /// values, in time order. `Ok(false)` stops the run (no further rows); an error names the time
    /// of the row it failed at. The default passes the rows to [`Sink::record`] one by one, up to
    /// the first that stops the run or fails.
    fn record_rows(&mut self, n: usize, rows: &[f64]) -> Result<bool, RowsError> {
        for r in rows.chunks_exact(n + 1) {
            match self.record(r[0], &r[1..]) {
                Ok(true) => {}
                Ok(false) => return Ok(false),
                Err(source) => return Err(RowsError { t: r[0], source }),
            }
        }
        Ok(true)
    }
}

/// Most bytes of values in one block of rows handed to a block sink ([`Sink::block_rows`]): wide
/// rows get fewer rows per block (at least one).
pub const MAX_BLOCK_BYTES: usize = 64 << 10;

/// The error of [`Sink::record_rows`]: the sink's error at the row of time `t` (s).
#[derive(Debug)]
pub struct RowsError {
    /// Time of the row the sink failed at, s.
    pub t: f64,
    /// The sink's error.
    pub source: SinkError,
}

/// A sink that keeps everything in memory: `t[k]` and `values[probe][k]`.
#[derive(Debug, Default, Clone)]
pub struct VecSink {
    /// Recorded times, s.
    pub t: Vec<f64>,
    /// One column per probe.
    pub values: Vec<Vec<f64>>,
}

impl VecSink {
    /// An empty sink.
    pub fn new() -> Self {
        Self::default()
    }
}

impl Sink for VecSink {
    fn record(&mut self, t: f64, values: &[f64]) -> Result<bool, SinkError> {
        if self.values.len() < values.len() {
            self.values.resize(values.len(), Vec::new());
        }
        self.t.push(t);
        for (c, v) in self.values.iter_mut().zip(values) {
            c.push(*v);
        }
        Ok(true)
    }
}

/// A sink that discards everything (for benchmarks).
#[derive(Debug, Default, Clone, Copy)]
pub struct NullSink;

impl Sink for NullSink {
    fn record(&mut self, _t: f64, _values: &[f64]) -> Result<bool, SinkError> {
        Ok(true)
    }
}

/// A controller outside the core. Every `period_steps` network steps (and once at t = 0) it reads
/// measurements and sets gates and `External` source values; these take effect from the next step
/// (one-step delay, like PSCAD's DSDYN/DSOUT).
pub trait Controller {
    /// Control period as a multiple of the network time step (>= 1).
    fn period_steps(&self) -> u32 {
        1
    }
    /// Called with the accepted solution at time `t` (s).
    fn update(&mut self, t: f64, io: &mut ControlIo<'_>);
}

/// The controller's view of the network at the current time point.
pub struct ControlIo<'a> {
    pub(crate) net: Net<'a>,
}

/// The network a controller sees: one engine, or the parts of a split network.
pub(crate) enum Net<'a> {
    One(&'a mut Engine),
    Many(&'a mut Partition),
}

impl<'a> ControlIo<'a> {
    /// The view of one engine.
    pub(crate) fn one(eng: &'a mut Engine) -> Self {
        ControlIo { net: Net::One(eng) }
    }
    /// The view of a split network.
    pub(crate) fn many(p: &'a mut Partition) -> Self {
        ControlIo { net: Net::Many(p) }
    }
}

impl ControlIo<'_> {
    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        match &self.net {
            Net::One(e) => e.t,
            Net::Many(p) => p.t(),
        }
    }
    /// Network time step, s.
    pub fn dt(&self) -> f64 {
        match &self.net {
            Net::One(e) => e.dt,
            Net::Many(p) => p.engines[0].dt,
        }
    }
    /// Voltage v(a) - v(b), V.
    pub fn voltage(&self, a: NodeId, b: NodeId) -> f64 {
        match &self.net {
            Net::One(e) => e.node_voltage(a) - e.node_voltage(b),
            Net::Many(p) => p.node_voltage(a) - p.node_voltage(b),
        }
    }
    /// Current of element `e` (A, in the element's reference direction; winding 1 for a transformer).
    pub fn current(&self, e: ElementId) -> f64 {
        match &self.net {
            Net::One(eng) => eng.element_current(e, 0),
            Net::Many(p) => p.element_current(e),
        }
    }
    /// Conduction state of a switch, diode or IGBT/diode pair (true = on).
    pub fn switch_state(&self, e: ElementId) -> bool {
        match &self.net {
            Net::One(eng) => eng.switch_state(e),
            Net::Many(p) => p.switch_state(e),
        }
    }
    /// Set the gate of a gate switch or IGBT/diode pair. With `edge_time` (s) inside the next step the
    /// switching instant is placed there exactly (interpolated switching); otherwise it acts at the start
    /// of the next step.
    pub fn set_gate(&mut self, e: ElementId, on: bool, edge_time: Option<f64>) {
        match &mut self.net {
            Net::One(eng) => eng.set_gate(e, on, edge_time),
            Net::Many(p) => p.set_gate(e, on, edge_time),
        }
    }
    /// Set the value (V or A) of a source with an [`crate::Waveform::External`] waveform from the next step.
    pub fn set_source(&mut self, e: ElementId, value: f64) {
        match &mut self.net {
            Net::One(eng) => eng.set_source(e, value),
            Net::Many(p) => p.set_source(e, value),
        }
    }
}
