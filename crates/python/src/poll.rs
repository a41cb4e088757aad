//! Polling from inside a run that holds no GIL: every 1024 steps the wall clock is read, and every
//! `PERIOD` the GIL is taken briefly to run Python's signal handlers (Ctrl-C raises
//! `KeyboardInterrupt` there) and the progress callback. The first Python error stops the run and
//! is kept for the caller to raise.

use pyo3::prelude::*;
use std::time::{Duration, Instant};

/// Time between two polls of Python (signals, progress).
const PERIOD: Duration = Duration::from_millis(50);
/// Steps between two reads of the clock.
const STRIDE: u32 = 1024;

/// The poller of one run.
pub struct Poll {
    /// `progress(t, tstop)`, called about every `PERIOD` and once at the end.
    progress: Option<Py<PyAny>>,
    /// The run's stop time, s (the callback's second argument).
    tstop: f64,
    /// Steps since the last clock read.
    count: u32,
    /// The last poll.
    last: Instant,
    /// The first Python error (a `KeyboardInterrupt`, or one the callback raised).
    pub error: Option<PyErr>,
}

impl Poll {
    /// A poller calling `progress` (if any) with simulated times of a run to `tstop`.
    pub fn new(progress: Option<Py<PyAny>>, tstop: f64) -> Poll {
        Poll {
            progress,
            tstop,
            count: 0,
            last: Instant::now(),
            error: None,
        }
    }

    /// Called with the simulated time of every step (or every progress report); false stops the
    /// run (`self.error` says why).
    #[inline]
    pub fn go(&mut self, t: f64) -> bool {
        self.count += 1;
        if self.count < STRIDE {
            return true;
        }
        self.count = 0;
        if self.last.elapsed() < PERIOD {
            return true;
        }
        self.last = Instant::now();
        self.now(t)
    }

    /// Called from a progress report (not every step): polls Python when `PERIOD` has passed;
    /// false stops the run.
    pub fn tick(&mut self, t: f64) -> bool {
        if self.last.elapsed() < PERIOD {
            return true;
        }
        self.last = Instant::now();
        self.now(t)
    }

    /// Poll Python now: signals, then the progress callback.
    pub fn now(&mut self, t: f64) -> bool {
        let r = Python::attach(|py| -> PyResult<()> {
            py.check_signals()?;
            if let Some(cb) = &self.progress {
                cb.call1(py, (t, self.tstop))?;
            }
            Ok(())
        });
        match r {
            Ok(()) => true,
            Err(e) => {
                self.error = Some(e);
                false
            }
        }
    }

    /// At the end of a run that reached `t`: a last progress call (no signal check).
    pub fn finish(&mut self, t: f64) -> PyResult<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        match &self.progress {
            Some(cb) => Python::attach(|py| cb.call1(py, (t, self.tstop)).map(drop)),
            None => Ok(()),
        }
    }
}
