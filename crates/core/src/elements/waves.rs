//! The ring buffers of the lines' past waves as one flat store of `f64` values that the engines
//! of a split network can share (issue 20): a line cut between two engines then has one ring, not
//! a copy in each engine plus a copy step after every grid step. Each value is an `AtomicU64`
//! holding the `f64`'s bits, read and written with `Relaxed` ordering (plain loads and stores on
//! the usual targets): within a grid step an engine writes only the wave of its own end at the
//! present step and reads only waves at least two steps old (`CUT_MIN_STEPS`), which the other
//! engine finished before the step began (the step's barrier orders them); within a block of
//! steps (`Partition::advance_block`), only waves written before the block. No I/O, no threads.

use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::Arc;

/// A flat store of `f64` values, shared by [`Waves::share`] (a `clone` copies the values).
#[derive(Debug, Default)]
pub(crate) struct Waves(Arc<[AtomicU64]>);

impl Waves {
    /// `n` zeros.
    pub(crate) fn zeros(n: usize) -> Self {
        Waves((0..n).map(|_| AtomicU64::new(0)).collect())
    }

    /// The number of values.
    pub(crate) fn len(&self) -> usize {
        self.0.len()
    }

    /// Value `i`.
    #[inline]
    pub(crate) fn get(&self, i: usize) -> f64 {
        f64::from_bits(self.0[i].load(Relaxed))
    }

    /// Set value `i` to `v`.
    #[inline]
    pub(crate) fn set(&self, i: usize, v: f64) {
        self.0[i].store(v.to_bits(), Relaxed);
    }

    /// The same store (writes through either are seen by both).
    pub(crate) fn share(&self) -> Self {
        Waves(Arc::clone(&self.0))
    }
}

impl Clone for Waves {
    /// A store of its own with the same values.
    fn clone(&self) -> Self {
        Waves(
            (self.0.iter())
                .map(|v| AtomicU64::new(v.load(Relaxed)))
                .collect(),
        )
    }
}
