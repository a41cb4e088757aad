//! The block traits: a discrete-time state machine with sample period `ts`, stepped once per sample.
//!
//! [`Block`] is the single-input single-output form used by controllers (PI, PID, IMC, filters);
//! [`MultiBlock`] is the general form with input and output slices used by the case-file
//! [`crate::spec::Diagram`]. Every `Block` is a `MultiBlock` with one input and one output.
//! Stepping never allocates.

/// A single-input single-output discrete block.
///
/// Contract: `step` is called once per sample period `ts()` with the input sampled at the current
/// instant `t_k = k ts` and returns the output at `t_k` (blocks with direct feed-through use `u[k]`).
/// `reset` returns the block to its initial state (the state right after construction).
pub trait Block: Send {
    /// Advance one sample: input `u[k]`, returns `y[k]`.
    fn step(&mut self, u: f64) -> f64;
    /// Return to the initial state.
    fn reset(&mut self);
    /// Sample period (s).
    fn ts(&self) -> f64;
}

/// A discrete block with several inputs and outputs (three-phase transforms, PLL, modulators...).
pub trait MultiBlock: Send {
    /// Number of inputs `step` expects.
    fn n_inputs(&self) -> usize;
    /// Number of outputs `step` writes.
    fn n_outputs(&self) -> usize;
    /// Advance one sample: reads `u` (length `n_inputs`), writes `y` (length `n_outputs`).
    fn step_multi(&mut self, u: &[f64], y: &mut [f64]);
    /// Return to the initial state.
    fn reset_multi(&mut self);
    /// Sample period (s).
    fn ts_multi(&self) -> f64;
}

/// Adapter that makes any [`Block`] a one-input one-output [`MultiBlock`].
pub struct Siso<B: Block>(pub B);

impl<B: Block> MultiBlock for Siso<B> {
    fn n_inputs(&self) -> usize {
        1
    }
    fn n_outputs(&self) -> usize {
        1
    }
    fn step_multi(&mut self, u: &[f64], y: &mut [f64]) {
        y[0] = self.0.step(u[0]);
    }
    fn reset_multi(&mut self) {
        self.0.reset()
    }
    fn ts_multi(&self) -> f64 {
        self.0.ts()
    }
}

impl MultiBlock for Box<dyn Block> {
    fn n_inputs(&self) -> usize {
        1
    }
    fn n_outputs(&self) -> usize {
        1
    }
    fn step_multi(&mut self, u: &[f64], y: &mut [f64]) {
        y[0] = self.step(u[0]);
    }
    fn reset_multi(&mut self) {
        self.reset()
    }
    fn ts_multi(&self) -> f64 {
        self.ts()
    }
}
