//! Profiling of the step loop: the public [`PhaseTimes`] and the sampling phase timer that fills
//! them (about one step in [`PROFILE_SAMPLE`]). Reads the clock only; touches no simulation state.

use std::time::Instant;

/// Wall time by phase of the step loop, ns, cumulative over all `run` calls.
///
/// `run_ns` and `factorise_ns` are measured on every call / every factorisation. The other phases are
/// measured only with [`SimOptions::profile`] (else they stay 0), on a pseudo-random sample of about
/// one step in [`PROFILE_SAMPLE`] (a fixed-seed
/// generator: no aliasing with PWM or control periods) and scaled by `steps / sampled_steps`, so that
/// the timing costs two clock reads per phase on sampled steps and one branch elsewhere; they are
/// estimates whose statistical error shrinks with the run length. `run_ns` minus the phases is the
/// loop's own overhead (the finite-value check, step bookkeeping).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PhaseTimes {
    /// Whole `run` calls, ns (measured).
    pub run_ns: u64,
    /// Numeric factorisations on cache misses, with the connectivity check, ns (measured).
    pub factorise_ns: u64,
    /// Source evaluation and history injections (the right-hand side), ns (estimated).
    pub assembly_ns: u64,
    /// Triangular solves, ns (estimated).
    pub solve_ns: u64,
    /// Branch state update from the solution (inductor, capacitor, coupled currents), ns (estimated).
    pub update_ns: u64,
    /// Switching: due commands, event detection, interpolation to event instants, state changes and
    /// factorisation cache look-ups, ns (estimated).
    pub switching_ns: u64,
    /// Controllers, ns (estimated).
    pub controllers_ns: u64,
    /// Probe evaluation and the sink, ns (estimated).
    pub output_ns: u64,
    /// Steps that were timed phase by phase (and kept).
    pub sampled_steps: u64,
    /// Timed steps dropped as outliers (descheduled: more than 20 times the mean sampled step).
    pub dropped_samples: u64,
}

/// About one step in this many is timed phase by phase (see [`PhaseTimes`]).
pub const PROFILE_SAMPLE: u64 = 32;

pub(crate) const PH_ASSEMBLY: usize = 0;
pub(crate) const PH_SOLVE: usize = 1;
pub(crate) const PH_UPDATE: usize = 2;
pub(crate) const PH_SWITCHING: usize = 3;
pub(crate) const PH_CONTROL: usize = 4;
pub(crate) const PH_OUTPUT: usize = 5;
pub(crate) const PH_OTHER: usize = 6;
const NPH: usize = 7;

/// The sampling phase timer. On a sampled step every `lap` adds the time since the previous lap to a
/// phase; on other steps `lap` is a predictable branch. Never allocates.
#[derive(Debug, Clone)]
pub(crate) struct Prof {
    /// Sample steps at all ([`SimOptions::profile`]).
    enabled: bool,
    /// Timing the present step.
    pub on: bool,
    /// The previous lap's clock reading.
    last: Option<Instant>,
    /// Kept laps per phase, ns.
    acc: [u64; NPH],
    /// Laps of the current sampled step, committed at its end unless it was an outlier.
    step_acc: [u64; NPH],
    /// Laps counted per phase (kept ones), each charged one clock read too many.
    laps: [u64; NPH],
    /// Laps per phase of the current sampled step.
    step_laps: [u64; NPH],
    /// xorshift64 state of the sampling.
    rng: u64,
    /// Sampled steps kept.
    sampled: u64,
    /// Sampled steps dropped as outliers (the thread was descheduled within them).
    dropped: u64,
    /// Cost of one clock read, ns, subtracted from every lap.
    overhead: u64,
}

impl Prof {
    /// A timer (sampling only when `enabled`), its clock overhead measured.
    pub(crate) fn new(enabled: bool) -> Self {
        // the clock's own cost: the smallest of a few back-to-back reads
        let mut overhead = u64::MAX;
        let mut prev = Instant::now();
        for _ in 0..64 {
            let now = Instant::now();
            overhead = overhead.min(now.saturating_duration_since(prev).as_nanos() as u64);
            prev = now;
        }
        Prof {
            enabled,
            on: false,
            last: None,
            acc: [0; NPH],
            step_acc: [0; NPH],
            laps: [0; NPH],
            step_laps: [0; NPH],
            rng: 0x9E37_79B9_7F4A_7C15,
            sampled: 0,
            dropped: 0,
            overhead,
        }
    }

    /// Decide whether the coming step is timed (xorshift64, about 1 in `PROFILE_SAMPLE`).
    #[inline]
    pub(crate) fn begin_step(&mut self) {
        if !self.enabled {
            return;
        }
        let mut x = self.rng;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.rng = x;
        self.on = x % PROFILE_SAMPLE == 0;
        if self.on {
            self.step_acc = [0; NPH];
            self.step_laps = [0; NPH];
            self.last = Some(Instant::now());
        }
    }

    /// Whether steps are sampled at all ([`SimOptions::profile`]); if not, `on` stays false.
    #[inline]
    pub(crate) fn enabled(&self) -> bool {
        self.enabled
    }

    /// Charge the time since the previous lap to `phase`.
    #[inline(always)]
    pub(crate) fn lap(&mut self, phase: usize) {
        if self.on {
            self.lap_on(phase);
        }
    }

    /// [`Prof::lap`] of a sampled step (out of line: the unsampled steps' code stays a branch).
    #[cold]
    #[inline(never)]
    fn lap_on(&mut self, phase: usize) {
        let now = Instant::now();
        if let Some(l) = self.last {
            // (the clock's cost is taken off the phase's sum of laps, not off each lap: a
            // phase shorter than a clock read is not rounded to 0 every time)
            let ns = now.saturating_duration_since(l).as_nanos() as u64;
            self.step_acc[phase] += ns;
            self.step_laps[phase] += 1;
        }
        self.last = Some(now);
    }

    /// Forget the time since the previous lap (it was measured exactly elsewhere).
    #[inline]
    pub(crate) fn skip(&mut self) {
        if self.on {
            self.last = Some(Instant::now());
        }
    }

    /// Close a sampled step. A step that took more than 20 times the mean of the steps kept so far
    /// (after 64 of them) is dropped: the thread was descheduled in it, which would charge the wait
    /// to one phase (steps with many re-solves stay well within that bound).
    #[inline(always)]
    pub(crate) fn end_step(&mut self) {
        if self.on {
            self.end_sampled_step();
        }
    }

    /// [`Prof::end_step`] of a sampled step.
    #[cold]
    #[inline(never)]
    fn end_sampled_step(&mut self) {
        self.lap(PH_OUTPUT);
        self.on = false;
        let total: u64 = self.step_acc.iter().sum();
        let kept: u64 = self.acc.iter().sum();
        if self.sampled >= 64 && total > 20 * kept / self.sampled {
            self.dropped += 1;
            return;
        }
        for (a, s) in self.acc.iter_mut().zip(&self.step_acc) {
            *a += s;
        }
        for (a, s) in self.laps.iter_mut().zip(&self.step_laps) {
            *a += s;
        }
        self.sampled += 1;
    }

    /// The estimated phase times, scaled from the sampled steps to `steps`.
    pub(crate) fn fill(&self, steps: u64, p: &mut PhaseTimes) {
        let scale = |ns: u64| -> u64 {
            if self.sampled == 0 {
                0
            } else {
                (ns as f64 * steps as f64 / self.sampled as f64).round() as u64
            }
        };
        let net = |ph: usize| scale(self.acc[ph].saturating_sub(self.laps[ph] * self.overhead));
        p.assembly_ns = net(PH_ASSEMBLY);
        p.solve_ns = net(PH_SOLVE);
        p.update_ns = net(PH_UPDATE);
        p.switching_ns = net(PH_SWITCHING);
        p.controllers_ns = net(PH_CONTROL);
        p.output_ns = net(PH_OUTPUT);
        p.sampled_steps = self.sampled;
        p.dropped_samples = self.dropped;
    }
}
