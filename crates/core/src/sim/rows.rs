//! The recorded rows of a block sink ([`crate::Sink::block_rows`], issue 24): each recorded step's
//! time and probe values gathered into one buffer, handed to the sink once per block instead of
//! through a call chain per step. Plain data; the buffer is sized once per run (no allocation in
//! the step loop).

use crate::MAX_BLOCK_BYTES;

/// Rows of `width` values (the time, then the probe values), `rows` of them filled.
#[derive(Debug, Clone, Default)]
pub(crate) struct RowBlock {
    /// The rows, `cap` of them; the first `rows` filled.
    buf: Vec<f64>,
    /// Values per row: the time and the probes.
    width: usize,
    /// Rows filled.
    rows: usize,
    /// Rows per block; 0 = the sink takes its rows one by one (no block).
    cap: usize,
}

impl RowBlock {
    /// Blocks of at most `want` rows of `n` probes (bounded by [`MAX_BLOCK_BYTES`]); `want` of 1 or
    /// less: no block. Grows the buffer only when a larger block is needed than before.
    pub(crate) fn set_up(&mut self, n: usize, want: usize) {
        debug_assert_eq!(self.rows, 0, "a block left over from the previous run");
        self.width = n + 1;
        let by_bytes = MAX_BLOCK_BYTES / (8 * self.width);
        let cap = want.min(by_bytes);
        self.cap = if cap > 1 { cap } else { 0 };
        self.rows = 0;
        if self.buf.len() < self.cap * self.width {
            self.buf.resize(self.cap * self.width, 0.0);
        }
    }

    /// Whether the rows go to the sink in blocks.
    #[inline]
    pub(crate) fn on(&self) -> bool {
        self.cap > 0
    }

    /// The next row to fill (the time at 0, the probes after it); [`RowBlock::keep`] keeps it.
    #[inline]
    pub(crate) fn next_row(&mut self) -> &mut [f64] {
        let i = self.rows * self.width;
        &mut self.buf[i..i + self.width]
    }

    /// Keep the row filled last; whether the block is now full.
    #[inline]
    pub(crate) fn keep(&mut self) -> bool {
        self.rows += 1;
        self.rows == self.cap
    }

    /// The rows filled so far (emptied: the next row starts a new block), and the probe count.
    #[inline]
    pub(crate) fn take(&mut self) -> (usize, &[f64]) {
        let k = std::mem::take(&mut self.rows);
        (self.width - 1, &self.buf[..k * self.width])
    }

    /// Whether a row is waiting to be handed over.
    #[inline]
    pub(crate) fn pending(&self) -> bool {
        self.rows > 0
    }
}
