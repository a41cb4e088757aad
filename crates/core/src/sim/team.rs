//! The workers of a split network run in parallel (issue 20): jobs started once on the rayon pool
//! the run is called in and kept for the network's life, met at every grid step (or block of steps,
//! `Partition::advance_block`) by a barrier of
//! atomics that spins briefly and then parks, instead of a rayon fork-join per step (whose
//! wake-ups cost futex and `sched_yield` calls every step: measured, `docs/performance.md`, issue
//! 20). No I/O.
//!
//! A step: the caller hands the engines, in runs of consecutive ones ("chunks"), to the team
//! (each chunk a `Mutex`, uncontended: the hand-off itself orders the memory), publishes the step,
//! and advances chunks itself like any worker. A chunk is claimed once per step (an atomic holding
//! the last step it was claimed for), each thread first its own (the caller the first chunk,
//! worker k chunk k + 1, so an engine stays in one core's cache from step to step), then any left;
//! whoever claims a chunk advances its engines. The caller waits until every chunk is done and
//! takes the engines back before the probes, controllers and sink run on its thread. Which thread
//! advances which engine changes nothing in the results: an engine's step reads only its own state
//! and the lines' ring entries of finished steps (`elements::waves`). The caller never waits for a
//! worker to start: a worker that the pool does not run (its threads busy) leaves its chunk to
//! the caller, which is slower but finishes.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::SeqCst};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock, PoisonError};
use std::thread::Thread;
use std::time::{Duration, Instant};

use super::Engine;
use crate::SimError;

/// How long a thread waiting at the barrier spins before it parks: longer than the caller's
/// work between two steps (probes, controllers, sink) on the grids that run in parallel, shorter
/// than a scheduler's time slice, so that a descheduled partner does not cost more than this.
const SPIN: Duration = Duration::from_micros(50);

/// Spins between two reads of the clock.
const SPINS_PER_CLOCK: u32 = 64;

/// A run of consecutive engines and their errors of the present step.
#[derive(Debug, Default)]
struct Chunk {
    engines: Vec<Box<Engine>>,
    errs: Vec<Option<SimError>>,
}

impl Chunk {
    /// Advance every engine one grid step (`steps` = 0) or a block of `steps` on its tape, each
    /// error kept at its engine.
    fn advance(&mut self, steps: u64) {
        for (e, err) in self.engines.iter_mut().zip(self.errs.iter_mut()) {
            e.advance_part(steps, err);
        }
    }
}

/// A value on a cache line of its own (no false sharing between the threads' own words).
#[derive(Debug, Default)]
#[repr(align(128))]
struct Line<T>(T);

/// A chunk and the last step it was claimed for.
#[derive(Debug, Default)]
struct Place {
    chunk: Mutex<Chunk>,
    claimed: AtomicU64,
}

/// A worker's parking place.
#[derive(Debug, Default)]
struct Slot {
    /// Set while the worker parks (or is about to).
    sleeping: AtomicBool,
    /// The worker's thread, once it runs.
    thread: OnceLock<Thread>,
}

/// What the caller and the workers share.
#[derive(Debug)]
struct Shared {
    places: Vec<Line<Place>>,
    /// The steps published so far (a step's chunks are claimed with its number, from 1).
    epoch: Line<AtomicU64>,
    /// The chunks done over all steps: step `e` is done at `e` times the chunk count.
    done: Line<AtomicU64>,
    /// What a published epoch advances: one step (0) or a block of that many steps.
    steps: AtomicU64,
    /// Set when the network is dropped: the workers return.
    stop: AtomicBool,
    slots: Vec<Line<Slot>>,
    /// Set while the caller parks (or is about to).
    caller_sleeping: Line<AtomicBool>,
    /// The caller's thread, set before it parks.
    caller: Mutex<Option<Thread>>,
}

/// A lock that a panic elsewhere does not make unusable (a chunk holds no invariant across it).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Shared {
    /// Claim and advance the chunks of step `e` not yet claimed, chunk `home` first.
    fn run_claims(&self, e: u64, home: usize) {
        let n = self.places.len();
        for k in (home..n).chain(0..home) {
            let p = &self.places[k].0;
            if p.claimed.load(SeqCst) >= e || p.claimed.fetch_max(e, SeqCst) >= e {
                continue;
            }
            lock(&p.chunk).advance(self.steps.load(SeqCst));
            self.done.0.fetch_add(1, SeqCst);
            if self.caller_sleeping.0.load(SeqCst) {
                if let Some(t) = lock(&self.caller).as_ref() {
                    t.unpark();
                }
            }
        }
    }

    /// Worker `me`'s loop: the chunks of every step published, its own chunk `me + 1` first,
    /// until `stop`.
    fn work(&self, me: usize) {
        let slot = &self.slots[me].0;
        let _ = slot.thread.set(std::thread::current());
        // a step published before the worker ran: claimed by then or still open, either is right
        let mut seen = 0;
        while let Some(e) = self.wait_epoch(seen, slot) {
            self.run_claims(e, me + 1);
            seen = e;
        }
    }

    /// Wait until a step after `seen` is published (`None`: stop).
    fn wait_epoch(&self, seen: u64, slot: &Slot) -> Option<u64> {
        let ready = || {
            let e = self.epoch.0.load(SeqCst);
            match self.stop.load(SeqCst) {
                true => Some(None),
                false => (e != seen).then_some(Some(e)),
            }
        };
        let t0 = Instant::now();
        let mut i = 0u32;
        loop {
            if let Some(r) = ready() {
                return r;
            }
            i = i.wrapping_add(1);
            if i % SPINS_PER_CLOCK != 0 || t0.elapsed() < SPIN {
                std::hint::spin_loop();
                continue;
            }
            // park: the flag first, then one more look (the caller stores the epoch, then reads
            // the flag; in the one order of `SeqCst` one of the two sees the other's store)
            slot.sleeping.store(true, SeqCst);
            if ready().is_none() {
                std::thread::park();
            }
            slot.sleeping.store(false, SeqCst);
        }
    }

    /// Wait until `done` reaches `target`.
    fn wait_done(&self, target: u64) {
        let done = || self.done.0.load(SeqCst) >= target;
        let t0 = Instant::now();
        let mut i = 0u32;
        while !done() {
            i = i.wrapping_add(1);
            if i % SPINS_PER_CLOCK != 0 || t0.elapsed() < SPIN {
                std::hint::spin_loop();
                continue;
            }
            *lock(&self.caller) = Some(std::thread::current());
            self.caller_sleeping.0.store(true, SeqCst);
            while !done() {
                std::thread::park();
            }
            self.caller_sleeping.0.store(false, SeqCst);
        }
    }
}

/// The workers of a split network and the chunks it hands them.
#[derive(Debug)]
pub(crate) struct Team {
    shared: Arc<Shared>,
    /// Engines per chunk (the last may have fewer).
    per: usize,
}

impl Team {
    /// A team for `n` engines on the present rayon pool (`threads` its size, at least 2): chunks
    /// of `ceil(n / threads)` consecutive engines, one worker job per chunk but the caller's.
    pub(crate) fn start(n: usize, threads: usize) -> Self {
        let per = n.div_ceil(threads.max(1)).max(1);
        let nchunks = n.div_ceil(per);
        let places = (0..nchunks)
            .map(|k| {
                let len = per.min(n - k * per);
                Line(Place {
                    chunk: Mutex::new(Chunk {
                        engines: Vec::with_capacity(len),
                        errs: (0..len).map(|_| None).collect(),
                    }),
                    claimed: AtomicU64::new(0),
                })
            })
            .collect();
        let workers = nchunks.saturating_sub(1);
        let shared = Arc::new(Shared {
            places,
            epoch: Line(AtomicU64::new(0)),
            done: Line(AtomicU64::new(0)),
            steps: AtomicU64::new(0),
            stop: AtomicBool::new(false),
            slots: (0..workers).map(|_| Line(Slot::default())).collect(),
            caller_sleeping: Line(AtomicBool::new(false)),
            caller: Mutex::new(None),
        });
        for me in 0..workers {
            let s = Arc::clone(&shared);
            rayon::spawn(move || s.work(me));
        }
        Team { shared, per }
    }

    /// Advance `engines` one grid step (`steps` = 0) or a block of `steps` on the team; their
    /// errors go to `errs` (same order).
    pub(crate) fn advance(
        &self,
        engines: &mut Vec<Box<Engine>>,
        errs: &mut [Option<SimError>],
        steps: u64,
    ) {
        let sh = &*self.shared;
        // (stored before the epoch is published: a worker that sees the epoch sees this)
        sh.steps.store(steps, SeqCst);
        let n = sh.places.len() as u64;
        // the engines to the chunks, the last chunk first (each takes the tail)
        for (k, p) in sh.places.iter().enumerate().rev() {
            lock(&p.0.chunk)
                .engines
                .extend(engines.drain(k * self.per..));
        }
        let e = sh.epoch.0.fetch_add(1, SeqCst) + 1;
        for s in &sh.slots {
            if s.0.sleeping.load(SeqCst) {
                if let Some(t) = s.0.thread.get() {
                    t.unpark();
                }
            }
        }
        sh.run_claims(e, 0);
        sh.wait_done(e * n);
        for (k, p) in sh.places.iter().enumerate() {
            let mut g = lock(&p.0.chunk);
            engines.append(&mut g.engines);
            for (to, from) in errs[k * self.per..].iter_mut().zip(g.errs.iter_mut()) {
                *to = from.take();
            }
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.stop.store(true, SeqCst);
        for s in &self.shared.slots {
            if let Some(t) = s.0.thread.get() {
                t.unpark();
            }
        }
    }
}
