//! [`Background`]: any [`RowSink`] moved to a thread of its own, its rows handed over in blocks, so
//! that the producer (a step loop) only copies each row once. Knows no file format: the wrapped
//! sink does the writing.

use crate::error::{Error, Result};
use crate::rowblocks::{block_rows, Blocks, Producer};
use crate::writer::RowSink;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, sync_channel};
use std::sync::Arc;
use std::thread::JoinHandle;

/// The worker thread's result: the sink, and its first error (rows after it were dropped).
type Worker = JoinHandle<(Box<dyn RowSink + Send>, Option<Error>)>;

/// A [`RowSink`] whose rows a worker thread passes to the wrapped sink, a block at a time. A
/// failing `write_row` of the wrapped sink stops the worker: the next [`RowSink::write_row`] (or
/// `end_rows`, `finish`) returns its error, and the wrapped sink is then dropped (no file is left).
pub struct Background {
    /// The producing side (closed once the rows are ended).
    producer: Producer,
    /// The worker; `None` once joined.
    worker: Option<Worker>,
    /// The wrapped sink once the worker has ended without error, until `finish`.
    sink: Option<Box<dyn RowSink + Send>>,
}

impl Background {
    /// Move `sink`, which takes rows of `n` channels, to a worker thread.
    pub fn new(sink: Box<dyn RowSink + Send>, n: usize) -> Result<Self> {
        let width = n + 1;
        let (tx, rx) = sync_channel::<Vec<f64>>(4);
        let (back_tx, back_rx) = channel::<Vec<f64>>();
        let stop = Arc::new(AtomicBool::new(false));
        let stop_w = Arc::clone(&stop);
        let worker = std::thread::Builder::new()
            .name("emt-row-sink".into())
            .spawn(move || {
                let mut sink = sink;
                let mut err = None;
                for mut block in rx {
                    // the whole block in one call (the rows before a failing one are written)
                    if err.is_none() {
                        if let Err(e) = sink.write_rows(n, &block) {
                            err = Some(e);
                            stop_w.store(true, Ordering::Relaxed);
                        }
                    }
                    block.clear();
                    let _ = back_tx.send(block);
                }
                (sink, err)
            })
            .map_err(|source| Error::Io {
                path: "(row sink thread)".into(),
                source,
            })?;
        let blocks = Blocks::new(width, block_rows(width), vec![tx], back_rx);
        Ok(Background {
            producer: Producer::new(blocks, stop, n),
            worker: Some(worker),
            sink: None,
        })
    }

    /// The error to report once the worker has stopped: its own, from [`RowSink::end_rows`].
    fn stopped(&mut self) -> Error {
        match self.end_rows() {
            Err(e) => e,
            Ok(()) => Error::BadSample {
                row: self.producer.rows() + 1,
                message: "the row sink thread stopped".into(),
            },
        }
    }

    /// The wrapped sink after [`RowSink::end_rows`], or the error of a second finish.
    fn ended(&mut self) -> Result<Box<dyn RowSink + Send>> {
        self.end_rows()?;
        self.sink.take().ok_or_else(|| Error::InvalidParameter {
            name: "finish",
            message: "called twice or after a write error".into(),
        })
    }
}

impl RowSink for Background {
    #[inline]
    fn write_row(&mut self, t: f64, values: &[f64]) -> Result<()> {
        if !self.producer.push(t, values)? {
            return Err(self.stopped());
        }
        Ok(())
    }

    fn write_rows(&mut self, n: usize, rows: &[f64]) -> Result<()> {
        if !self.producer.push_rows(n, rows)? {
            return Err(self.stopped());
        }
        Ok(())
    }

    fn end_rows(&mut self) -> Result<()> {
        if !self.producer.close() {
            return Ok(());
        }
        let Some(w) = self.worker.take() else {
            return Ok(());
        };
        let (mut sink, err) = w.join().map_err(|_| Error::BadSample {
            row: self.producer.rows(),
            message: "the row sink thread panicked".into(),
        })?;
        if let Some(e) = err {
            return Err(e);
        }
        sink.end_rows()?;
        self.sink = Some(sink);
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        self.ended()?.finish()
    }

    fn finish_partial(&mut self, path: &Path, note: &str) -> Result<()> {
        self.ended()?.finish_partial(path, note)
    }
}

impl Drop for Background {
    /// Not finished: stop the worker; the wrapped sink is dropped (and removes its files).
    fn drop(&mut self) {
        let _ = self.end_rows();
    }
}
