//! Rows in blocks for writer threads: the producer collects rows (time first) into blocks of
//! [`block_rows`] rows (at most [`BLOCK_ROWS`], at most [`BLOCK_BYTES`] of values) and hands them, in
//! turn, to one or more receiving threads. No formatting and no files: only the hand-over (channels
//! and recycled buffers).

use crate::error::{Error, Result};
use crate::waveform::check_row;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender};
use std::sync::Arc;

/// Most rows per block handed to a receiving thread.
pub(crate) const BLOCK_ROWS: usize = 4096;

/// Most bytes of values (`f64`) in one block: a row of `width` values gets
/// `BLOCK_BYTES / (8 width)` rows per block (at most [`BLOCK_ROWS`], at least one), so that a wide
/// row (10 000 probes) does not make each of the few blocks in flight hundreds of MB. Up to 256 values
/// per row the block is [`BLOCK_ROWS`] rows, as before the bound. The bytes written do not depend on it.
pub(crate) const BLOCK_BYTES: usize = 8 << 20;

/// Rows per block for rows of `width` values: within [`BLOCK_BYTES`], at most [`BLOCK_ROWS`], at
/// least 1.
pub(crate) fn block_rows(width: usize) -> usize {
    let row_bytes = width.max(1).saturating_mul(std::mem::size_of::<f64>());
    (BLOCK_BYTES / row_bytes).clamp(1, BLOCK_ROWS)
}

/// The producing side: rows of `width` values (time first) collected in a block and sent, when full,
/// to the receivers in turn (block k to receiver k mod n), so that receivers taking turns in the
/// same order see the rows in order. Emptied blocks come back through `back` and are reused, so the
/// producer does not allocate once warm.
pub(crate) struct Blocks {
    /// The block being filled: whole rows, `width` values each.
    block: Vec<f64>,
    /// Values per full block: the row width (the time and the channels) times the block's rows.
    cap: usize,
    /// The receivers, in turn; empty once closed.
    tx: Vec<SyncSender<Vec<f64>>>,
    /// Blocks sent so far.
    sent: usize,
    /// Emptied blocks coming back from the receivers.
    back: Receiver<Vec<f64>>,
}

impl Blocks {
    /// Rows of `width` values, `rows` per block (at least 1), sent to `tx` in turn; emptied blocks
    /// come back through `back`.
    pub(crate) fn new(
        width: usize,
        rows: usize,
        tx: Vec<SyncSender<Vec<f64>>>,
        back: Receiver<Vec<f64>>,
    ) -> Self {
        let cap = width.saturating_mul(rows.max(1));
        Blocks {
            block: Vec::with_capacity(cap),
            cap,
            tx,
            sent: 0,
            back,
        }
    }

    /// Append one row (`t`, then `values`: `width - 1` of them); `false` when a full block could
    /// not be sent because its receiver has stopped.
    #[inline]
    pub(crate) fn push(&mut self, t: f64, values: &[f64]) -> bool {
        self.block.push(t);
        self.block.extend_from_slice(values);
        if self.block.len() >= self.cap {
            return self.send();
        }
        true
    }

    /// Append whole rows (`width` values each); `false` when a full block could not be sent
    /// because its receiver has stopped. The blocks are the ones row-by-row [`Blocks::push`]
    /// makes.
    #[inline]
    pub(crate) fn extend(&mut self, mut rows: &[f64]) -> bool {
        while !rows.is_empty() {
            // whole rows (a block holds whole rows: `cap` is a multiple of the width)
            let room = if self.block.len() < self.cap {
                self.cap - self.block.len()
            } else {
                rows.len()
            };
            let (now, rest) = rows.split_at(room.min(rows.len()));
            self.block.extend_from_slice(now);
            rows = rest;
            if self.block.len() >= self.cap && !self.send() {
                return false;
            }
        }
        true
    }

    /// Send the block filled so far (if any) to the next receiver; `false` if it has stopped.
    fn send(&mut self) -> bool {
        if self.block.is_empty() || self.tx.is_empty() {
            return true;
        }
        let next = self
            .back
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(self.cap));
        let full = std::mem::replace(&mut self.block, next);
        let k = self.sent % self.tx.len();
        self.sent += 1;
        self.tx[k].send(full).is_ok()
    }

    /// Send the last block and close the channels: the receivers end once they have drained them.
    pub(crate) fn close(&mut self) {
        let _ = self.send();
        self.tx.clear();
    }
}

/// The producer's side of a threaded writer (the CSV writer, [`crate::Background`]): checks each
/// row (its number, its time after the last, its width), appends it to the blocks and counts it.
/// The receiving threads set `stop` when they fail.
pub(crate) struct Producer {
    /// The blocks being filled; `None` once closed.
    blocks: Option<Blocks>,
    /// Set by a receiving thread on an error.
    stop: Arc<AtomicBool>,
    /// Channels per row.
    n: usize,
    /// Rows passed on so far.
    rows: usize,
    /// The last row's time, s.
    last_t: Option<f64>,
}

impl Producer {
    /// Rows of `n` channels into `blocks`; `stop` is the receivers' error flag.
    pub(crate) fn new(blocks: Blocks, stop: Arc<AtomicBool>, n: usize) -> Self {
        Producer {
            blocks: Some(blocks),
            stop,
            n,
            rows: 0,
            last_t: None,
        }
    }

    /// Check and append one row. `Ok(false)` when `stop` is set or a receiver has stopped: the
    /// caller then reports its worker's error.
    #[inline]
    pub(crate) fn push(&mut self, t: f64, values: &[f64]) -> Result<bool> {
        check_row(self.rows + 1, self.last_t, t, values, self.n)?;
        let Some(b) = self.blocks.as_mut() else {
            return Err(Error::BadSample {
                row: self.rows + 1,
                message: "write after the end of the rows".into(),
            });
        };
        if self.stop.load(Ordering::Relaxed) || !b.push(t, values) {
            return Ok(false);
        }
        self.rows += 1;
        self.last_t = Some(t);
        Ok(true)
    }

    /// Check and append whole rows (`n + 1` values each: the time, then the channels), as
    /// [`Producer::push`] of each would: the rows before the first bad one are appended, that
    /// one's error returned. `Ok(false)` when `stop` is set or a receiver has stopped.
    pub(crate) fn push_rows(&mut self, n: usize, rows: &[f64]) -> Result<bool> {
        let w = n + 1;
        if n != self.n || self.blocks.is_none() {
            // (the width's or the closed writer's error, from the row-by-row check)
            for r in rows.chunks_exact(w) {
                if !self.push(r[0], &r[1..])? {
                    return Ok(false);
                }
            }
            return Ok(true);
        }
        // the rows whose times are finite and increasing
        let mut good = 0;
        let mut last = self.last_t;
        for r in rows.chunks_exact(w) {
            let t = r[0];
            if !t.is_finite() || last.is_some_and(|p| t <= p) {
                break;
            }
            last = Some(t);
            good += 1;
        }
        if good > 0 {
            let Some(b) = self.blocks.as_mut() else {
                return Ok(true);
            };
            if self.stop.load(Ordering::Relaxed) || !b.extend(&rows[..good * w]) {
                return Ok(false);
            }
            self.rows += good;
            self.last_t = last;
        }
        match rows.chunks_exact(w).nth(good) {
            // its error (`push` checks it again)
            Some(r) => self.push(r[0], &r[1..]),
            None => Ok(true),
        }
    }

    /// Send the last block and close the channels (the receivers end once they have drained
    /// them); `false` if already closed.
    pub(crate) fn close(&mut self) -> bool {
        match self.blocks.take() {
            Some(mut b) => {
                b.close();
                true
            }
            None => false,
        }
    }

    /// Rows passed on so far.
    pub(crate) fn rows(&self) -> usize {
        self.rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A producer of rows of `n` channels, blocks of `rows` rows, and the receiving end.
    fn producer(n: usize, rows: usize) -> (Producer, std::sync::mpsc::Receiver<Vec<f64>>) {
        let (tx, rx) = std::sync::mpsc::sync_channel(64);
        let (_back_tx, back_rx) = std::sync::mpsc::channel();
        let blocks = Blocks::new(n + 1, rows, vec![tx], back_rx);
        (
            Producer::new(blocks, Arc::new(AtomicBool::new(false)), n),
            rx,
        )
    }

    /// `push_rows` makes the blocks that `push` of each row makes, and fails at the same row with
    /// the same error, the rows before it passed on.
    #[test]
    fn rows_in_blocks_make_the_blocks_of_rows_one_by_one() {
        let n = 3;
        let rows: Vec<f64> = (0..50)
            .flat_map(|k| {
                let t = if k == 41 { 0.5 } else { k as f64 };
                [t, k as f64, -(k as f64), 0.25 * k as f64]
            })
            .collect();
        let (mut one, rx1) = producer(n, 7);
        let mut e1 = None;
        for r in rows.chunks_exact(n + 1) {
            if let Err(e) = one.push(r[0], &r[1..]) {
                e1 = Some(e.to_string());
                break;
            }
        }
        let (mut blk, rx2) = producer(n, 7);
        let mut e2 = None;
        for part in rows.chunks(9 * (n + 1)) {
            if let Err(e) = blk.push_rows(n, part) {
                e2 = Some(e.to_string());
                break;
            }
        }
        assert!(
            e1.as_deref().is_some_and(|e| e.contains("row 42")),
            "{e1:?}"
        );
        assert_eq!(e1, e2);
        assert_eq!(one.rows(), 41);
        assert_eq!(blk.rows(), 41);
        one.close();
        blk.close();
        let b1: Vec<Vec<f64>> = rx1.iter().collect();
        let b2: Vec<Vec<f64>> = rx2.iter().collect();
        assert_eq!(b1.len(), 6);
        assert_eq!(b1, b2);
    }

    /// Narrow rows keep 4096-row blocks; wider ones get fewer rows, never more than
    /// `BLOCK_BYTES` of values, never none.
    #[test]
    fn block_rows_stay_within_the_byte_budget() {
        assert_eq!(block_rows(1), BLOCK_ROWS);
        assert_eq!(block_rows(9), BLOCK_ROWS);
        assert_eq!(block_rows(256), BLOCK_ROWS);
        assert_eq!(block_rows(257), 4080);
        assert_eq!(block_rows(10_001), 104);
        assert_eq!(block_rows(BLOCK_BYTES / 8), 1);
        assert_eq!(block_rows(BLOCK_BYTES), 1);
        assert_eq!(block_rows(usize::MAX), 1);
        assert_eq!(block_rows(0), BLOCK_ROWS);
        for w in [1, 2, 100, 256, 257, 1000, 10_001, 100_000, 1 << 20, 1 << 21] {
            let r = block_rows(w);
            assert!((1..=BLOCK_ROWS).contains(&r), "{w}: {r}");
            assert!(r == 1 || r * w * 8 <= BLOCK_BYTES, "{w}: {r} rows");
        }
    }
}
