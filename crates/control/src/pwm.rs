//! Carrier-based modulators with exact edge times: sine-triangle PWM (bipolar, unipolar),
//! phase-shifted-carrier PWM for N cascaded H-bridges (carriers shifted by 180°/N) and
//! level-shifted PWM (PD, POD, APOD).
//!
//! The reference is linear between two samples; each carrier is a triangle, so every comparator
//! crossing is the root of a linear equation on a piece between carrier vertices and is returned
//! with its exact time, for the core's switching interpolation. Gate `true` = upper switch of a leg on.
//!
//! A sinusoidal reference [`SineRef`], continuous in time, can instead be held for a whole control
//! interval ([`CarrierPwm::start_interval`], [`CarrierPwm::advance_interval`]): each comparator's next
//! crossing is solved once (Newton on the carrier piece) and a step without a crossing costs one
//! comparison, so the edges do not depend on the network step that the modulator is advanced by.

use crate::block::MultiBlock;
use crate::error::{check_pos, check_ts};
use crate::ControlError;

/// A gate edge inside an `advance` interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// Exact time of the edge (s).
    pub t: f64,
    /// Gate index (see [`CarrierPwm`] for the meaning per modulator).
    pub gate: usize,
    /// New gate state.
    pub on: bool,
}

/// A reference `amp sin(w (t - t0) + phase) + offset + ramp (t - t0)`, continuous in time (modulation
/// units). The ramp must stay well below the carriers' slope (`2 fc` per unit of carrier height).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SineRef {
    /// Amplitude.
    pub amp: f64,
    /// Angular frequency, rad/s.
    pub w: f64,
    /// Time origin, s.
    pub t0: f64,
    /// Phase at `t0`, rad.
    pub phase: f64,
    /// Constant offset.
    pub offset: f64,
    /// Slope of the linear term, 1/s.
    pub ramp: f64,
}

impl SineRef {
    /// The reference at `t` (s).
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        let x = t - self.t0;
        self.amp * (self.w * x + self.phase).sin() + self.offset + self.ramp * x
    }

    /// Value and time derivative (1/s) at `t`.
    #[inline]
    fn value_slope(&self, t: f64) -> (f64, f64) {
        let x = t - self.t0;
        let (s, c) = (self.w * x + self.phase).sin_cos();
        (
            self.amp * s + self.offset + self.ramp * x,
            self.amp * self.w * c + self.ramp,
        )
    }
}

/// Level-shifted carrier arrangement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LevelShift {
    /// Phase disposition: all carriers in phase.
    Pd,
    /// Phase opposition disposition: carriers above zero in phase, below zero in opposition.
    Pod,
    /// Alternate phase opposition disposition: adjacent carriers in opposition.
    Apod,
}

/// Which modulator a [`CarrierPwm`] is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PwmKind {
    /// One leg pair: gate 0 = leg A upper switch, leg B is its complement; output ±1.
    Bipolar,
    /// Gate 0 = leg A (`r > c`), gate 1 = leg B (`-r > c`); output `g0 - g1` in {-1, 0, 1}.
    Unipolar,
    /// N unipolar H-bridge cells, cell i's carrier shifted by i·180°/N: gates 2i (leg A) and 2i+1
    /// (leg B); output = Σ cells, 2N+1 levels.
    PhaseShifted {
        /// Number of cells.
        n: usize,
    },
    /// 2N stacked carriers in bands of height 1/N; comparator j = `r > c_j`. Cell i (of N) uses
    /// leg A = gate N+i, leg B = NOT gate N-1-i; output = Σ gates - N, 2N+1 levels.
    LevelShifted {
        /// Number of cells.
        n: usize,
        /// Carrier arrangement.
        shift: LevelShift,
    },
}

/// One comparator: reference (times `sign`) against `offset + scale (tri + 1)/2`, `tri` a unit
/// triangle in [-1, 1] of frequency `fc` starting at -1 at `t = -phase/fc`.
#[derive(Debug, Clone, Copy)]
struct Comparator {
    sign: f64,
    offset: f64,
    scale: f64,
    phase: f64,
}

impl Comparator {
    #[inline]
    fn carrier(&self, t: f64, fc: f64) -> f64 {
        // `x - floor(x)` is `x.rem_euclid(1.0)` bit for bit (both exact, or the same single rounding
        // of `x + 1` for x in (-1, 0)) without the libm `fmod` call
        let x = t * fc + self.phase;
        let u = x - x.floor();
        let tri = 1.0 - 4.0 * (u - 0.5).abs();
        self.offset + self.scale * (tri + 1.0) * 0.5
    }
}

/// A carrier-based modulator; see [`PwmKind`] for the gate layout.
#[derive(Debug, Clone)]
pub struct CarrierPwm {
    kind: PwmKind,
    fc: f64,
    comps: Vec<Comparator>,
    gates: Vec<bool>,
    // MultiBlock use: previous sample time and reference.
    ts: f64,
    t_prev: f64,
    r_prev: f64,
    scratch: Vec<Edge>,
    // Control-interval use: the held reference, the interval's end, each comparator's next crossing
    // in it (infinity: none) and their minimum.
    sref: SineRef,
    horizon: f64,
    next: Vec<f64>,
    next_min: f64,
}

/// Most carrier periods per sample period accepted by [`CarrierPwm::new`]: the crossings of every
/// period inside a sample are resolved one by one.
pub const MAX_PERIODS_PER_SAMPLE: f64 = 1000.0;

impl CarrierPwm {
    /// Build a modulator of `kind` with carrier frequency `fc` (Hz); `ts` (s) is used only by the
    /// [`MultiBlock`] interface.
    pub fn new(kind: PwmKind, fc: f64, ts: f64) -> Result<CarrierPwm, ControlError> {
        check_pos("fc", fc)?;
        check_ts(ts)?;
        if fc * ts > MAX_PERIODS_PER_SAMPLE {
            return Err(ControlError::param(
                "fc",
                fc,
                "more than 1000 carrier periods per sample (MAX_PERIODS_PER_SAMPLE)",
            ));
        }
        let full = |sign: f64, phase: f64| Comparator {
            sign,
            offset: -1.0,
            scale: 2.0,
            phase,
        };
        let comps = match kind {
            PwmKind::Bipolar => vec![full(1.0, 0.0)],
            PwmKind::Unipolar => vec![full(1.0, 0.0), full(-1.0, 0.0)],
            PwmKind::PhaseShifted { n } => {
                if n == 0 {
                    return Err(ControlError::param("n", 0.0, "need at least one cell"));
                }
                // 180°/N shift = half a carrier period over N cells.
                (0..n)
                    .flat_map(|i| {
                        let ph = i as f64 / (2.0 * n as f64);
                        [full(1.0, ph), full(-1.0, ph)]
                    })
                    .collect()
            }
            PwmKind::LevelShifted { n, shift } => {
                if n == 0 {
                    return Err(ControlError::param("n", 0.0, "need at least one cell"));
                }
                let h = 1.0 / n as f64;
                (0..2 * n)
                    .map(|j| {
                        let ph = match shift {
                            LevelShift::Pd => 0.0,
                            LevelShift::Pod => {
                                if j >= n {
                                    0.0
                                } else {
                                    0.5
                                }
                            }
                            LevelShift::Apod => 0.5 * (j % 2) as f64,
                        };
                        Comparator {
                            sign: 1.0,
                            offset: -1.0 + j as f64 * h,
                            scale: h,
                            phase: ph,
                        }
                    })
                    .collect()
            }
        };
        let gates = vec![false; comps.len()];
        let next = vec![f64::INFINITY; comps.len()];
        Ok(CarrierPwm {
            kind,
            fc,
            comps,
            gates,
            ts,
            t_prev: 0.0,
            r_prev: 0.0,
            scratch: Vec::with_capacity(64),
            sref: SineRef::default(),
            horizon: f64::NEG_INFINITY,
            next,
            next_min: f64::INFINITY,
        })
    }

    /// Carrier frequency (Hz).
    pub fn fc(&self) -> f64 {
        self.fc
    }

    /// The modulator kind.
    pub fn kind(&self) -> PwmKind {
        self.kind
    }

    /// Comparator states (see [`PwmKind`]).
    pub fn gates(&self) -> &[bool] {
        &self.gates
    }

    /// Upper-switch states `(leg A, leg B)` of H-bridge cell `i` (bipolar and unipolar: cell 0).
    pub fn cell_gates(&self, i: usize) -> (bool, bool) {
        match self.kind {
            PwmKind::Bipolar => (self.gates[0], !self.gates[0]),
            PwmKind::Unipolar => (self.gates[0], self.gates[1]),
            PwmKind::PhaseShifted { .. } => (self.gates[2 * i], self.gates[2 * i + 1]),
            PwmKind::LevelShifted { n, .. } => (self.gates[n + i], !self.gates[n - 1 - i]),
        }
    }

    /// Output level in units of one cell's DC voltage.
    pub fn level(&self) -> i32 {
        match self.kind {
            PwmKind::Bipolar => {
                if self.gates[0] {
                    1
                } else {
                    -1
                }
            }
            PwmKind::Unipolar | PwmKind::PhaseShifted { .. } => self
                .gates
                .chunks(2)
                .map(|g| g[0] as i32 - g[1] as i32)
                .sum(),
            PwmKind::LevelShifted { n, .. } => {
                self.gates.iter().filter(|&&g| g).count() as i32 - n as i32
            }
        }
    }

    /// Set the gate states for reference `r` at time `t` without reporting edges (initialisation).
    pub fn init(&mut self, t: f64, r: f64) {
        for (g, c) in self.gates.iter_mut().zip(&self.comps) {
            *g = c.sign * r > c.carrier(t, self.fc);
        }
        self.t_prev = t;
        self.r_prev = r;
    }

    /// Advance from `t0` to `t1` (s) with the reference linear from `r0` to `r1`; appends the
    /// edges (sorted by time) to `edges` and leaves the gate states at their value at `t1`.
    pub fn advance(&mut self, t0: f64, t1: f64, r0: f64, r1: f64, edges: &mut Vec<Edge>) {
        let start = edges.len();
        if t1 <= t0 {
            return;
        }
        let fc = self.fc;
        let slope = (r1 - r0) / (t1 - t0);
        for (gi, c) in self.comps.iter().enumerate() {
            let mut state = self.gates[gi];
            // Carrier vertices every half period: u = t fc + phase in multiples of 0.5.
            let mut a = t0;
            let mut vk = ((t0 * fc + c.phase) * 2.0).floor() + 1.0;
            loop {
                let tv = (vk * 0.5 - c.phase) / fc;
                let b = if tv < t1 { tv } else { t1 };
                if b > a {
                    let f = |t: f64| c.sign * (r0 + slope * (t - t0)) - c.carrier(t, fc);
                    let fb = f(b);
                    let new_state = fb > 0.0;
                    if new_state != state {
                        let fa = f(a);
                        // Linear on [a, b]: root of fa + (fb - fa) x = 0.
                        let x = if fb != fa {
                            (-fa / (fb - fa)).clamp(0.0, 1.0)
                        } else {
                            1.0
                        };
                        edges.push(Edge {
                            t: a + x * (b - a),
                            gate: gi,
                            on: new_state,
                        });
                        state = new_state;
                    }
                }
                if tv >= t1 {
                    break;
                }
                a = b;
                vk += 1.0;
            }
            self.gates[gi] = state;
        }
        // In place and allocation-free; (t, gate) is unique, so the order is deterministic.
        edges[start..].sort_unstable_by(|x, y| x.t.total_cmp(&y.t).then(x.gate.cmp(&y.gate)));
        self.t_prev = t1;
        self.r_prev = r1;
    }
}

impl CarrierPwm {
    /// Start a control interval at `t` (s) with the reference `r`, held until `horizon` (s, > `t`):
    /// the comparators that differ for `r` at `t` switch at `t` (edges at `t`, appended to `edges`), and
    /// each comparator's next crossing in `(t, horizon]` is solved once.
    pub fn start_interval(&mut self, t: f64, horizon: f64, r: SineRef, edges: &mut Vec<Edge>) {
        let rt = r.value(t);
        self.sref = r;
        self.horizon = horizon;
        self.next_min = f64::INFINITY;
        for gi in 0..self.comps.len() {
            let c = self.comps[gi];
            let state = c.sign * rt > c.carrier(t, self.fc);
            if state != self.gates[gi] {
                self.gates[gi] = state;
                edges.push(Edge {
                    t,
                    gate: gi,
                    on: state,
                });
            }
            let n = self.next_crossing(gi, state, t);
            self.next[gi] = n;
            self.next_min = self.next_min.min(n);
        }
        self.t_prev = t;
        self.r_prev = rt;
    }

    /// Advance the current control interval to `t1` (s, at most its horizon): appends the edges in
    /// `(t_prev, t1]` (sorted by time) and leaves the gate states at their value at `t1`. Without a
    /// crossing before `t1` this is one comparison.
    pub fn advance_interval(&mut self, t1: f64, edges: &mut Vec<Edge>) {
        if self.next_min > t1 {
            self.t_prev = t1;
            return;
        }
        let start = edges.len();
        self.next_min = f64::INFINITY;
        for gi in 0..self.comps.len() {
            while self.next[gi] <= t1 {
                let te = self.next[gi];
                let state = !self.gates[gi];
                self.gates[gi] = state;
                edges.push(Edge {
                    t: te,
                    gate: gi,
                    on: state,
                });
                self.next[gi] = self.next_crossing(gi, state, te);
            }
            self.next_min = self.next_min.min(self.next[gi]);
        }
        edges[start..].sort_unstable_by(|x, y| x.t.total_cmp(&y.t).then(x.gate.cmp(&y.gate)));
        self.t_prev = t1;
    }

    /// The first time in `(a, horizon]` where comparator `gi`, in `state` at `a`, changes state under
    /// the held reference (infinity: none). The carrier is linear between its vertices and much
    /// steeper than the reference, so each piece holds at most one crossing: the sign at its end
    /// tells, and Newton from the secant estimate finds it.
    fn next_crossing(&self, gi: usize, state: bool, a0: f64) -> f64 {
        let c = self.comps[gi];
        let (fc, h, r) = (self.fc, self.horizon, self.sref);
        let f = |t: f64| c.sign * r.value(t) - c.carrier(t, fc);
        let mut a = a0;
        let mut vk = ((a * fc + c.phase) * 2.0).floor() + 1.0;
        loop {
            let tv = (vk * 0.5 - c.phase) / fc;
            let b = if tv < h { tv } else { h };
            if b > a {
                let fb = f(b);
                if (fb > 0.0) != state {
                    // solved on the whole carrier piece, so that the root does not depend on where
                    // the search started (bit-identical edges whatever step the caller advances by)
                    let p0 = ((vk - 1.0) * 0.5 - c.phase) / fc;
                    let (f0, f1) = (f(p0), f(tv));
                    let mut x = if f1 != f0 {
                        p0 + (-f0 / (f1 - f0)).clamp(0.0, 1.0) * (tv - p0)
                    } else {
                        tv
                    };
                    // the carrier's slope on this piece (rising when the piece's vertex index is odd)
                    let rising = (vk as i64).rem_euclid(2) == 1;
                    let cs = if rising { 2.0 } else { -2.0 } * c.scale * fc;
                    for _ in 0..3 {
                        let (v, dv) = r.value_slope(x);
                        let g = c.sign * v - c.carrier(x, fc);
                        let dg = c.sign * dv - cs;
                        if dg != 0.0 {
                            x = (x - g / dg).clamp(p0, tv);
                        }
                    }
                    let x = x.clamp(a, b);
                    return x;
                }
            }
            if tv >= h {
                return f64::INFINITY;
            }
            a = b;
            vk += 1.0;
        }
    }
}

impl MultiBlock for CarrierPwm {
    fn n_inputs(&self) -> usize {
        1
    }
    /// Outputs: the gate states (1.0/0.0) then the level.
    fn n_outputs(&self) -> usize {
        self.gates.len() + 1
    }
    fn step_multi(&mut self, u: &[f64], y: &mut [f64]) {
        let (t0, r0) = (self.t_prev, self.r_prev);
        let mut e = std::mem::take(&mut self.scratch);
        e.clear();
        self.advance(t0, t0 + self.ts, r0, u[0], &mut e);
        self.scratch = e;
        for (o, g) in y.iter_mut().zip(&self.gates) {
            *o = if *g { 1.0 } else { 0.0 };
        }
        let n = self.gates.len();
        y[n] = self.level() as f64;
    }
    fn reset_multi(&mut self) {
        self.gates.fill(false);
        self.t_prev = 0.0;
        self.r_prev = 0.0;
    }
    fn ts_multi(&self) -> f64 {
        self.ts
    }
}

impl crate::state::Stateful for CarrierPwm {
    fn save_state(&self, out: &mut Vec<f64>) {
        out.extend(self.gates.iter().map(|&g| g as u8 as f64));
        let s = &self.sref;
        out.extend([
            self.t_prev,
            self.r_prev,
            s.amp,
            s.w,
            s.t0,
            s.phase,
            s.offset,
            s.ramp,
        ]);
        out.extend([self.horizon, self.next_min]);
        out.extend(&self.next);
    }
    fn load_state(
        &mut self,
        r: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        for g in &mut self.gates {
            *g = r.bool()?;
        }
        self.t_prev = r.f64()?;
        self.r_prev = r.f64()?;
        let mut s = [0.0; 6];
        r.fill(&mut s)?;
        let [amp, w, t0, phase, offset, ramp] = s;
        self.sref = SineRef {
            amp,
            w,
            t0,
            phase,
            offset,
            ramp,
        };
        self.horizon = r.f64()?;
        self.next_min = r.f64()?;
        r.fill(&mut self.next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;
    use std::f64::consts::TAU;

    /// Run a modulator over `t_end` with a sine reference of index `m` at 50 Hz, sampled every `ts`.
    fn run(
        kind: PwmKind,
        fc: f64,
        m: f64,
        t_end: f64,
        ts: f64,
    ) -> (CarrierPwm, Vec<Edge>, Vec<i32>) {
        let mut p = CarrierPwm::new(kind, fc, ts).unwrap();
        let r = |t: f64| m * (TAU * 50.0 * t).sin();
        p.init(0.0, r(0.0));
        let mut all = Vec::new();
        let mut levels = vec![p.level()];
        let mut edges = Vec::new();
        let n = (t_end / ts).round() as usize;
        for k in 0..n {
            let (t0, t1) = (k as f64 * ts, (k + 1) as f64 * ts);
            edges.clear();
            p.advance(t0, t1, r(t0), r(t1), &mut edges);
            // Replay the edges on a copy of the gate states to get the level sequence.
            all.extend_from_slice(&edges);
        }
        // Rebuild the level sequence from the merged edges.
        let mut q = CarrierPwm::new(kind, fc, ts).unwrap();
        q.init(0.0, r(0.0));
        for e in &all {
            q.gates[e.gate] = e.on;
            levels.push(q.level());
        }
        (p, all, levels)
    }

    #[test]
    fn carrier_phase_matches_rem_euclid() {
        let c = Comparator {
            sign: 1.0,
            offset: -1.0,
            scale: 2.0,
            phase: 1.0 / 6.0,
        };
        let reference = |t: f64, fc: f64| {
            let u = (t * fc + c.phase).rem_euclid(1.0);
            let tri = 1.0 - 4.0 * (u - 0.5).abs();
            c.offset + c.scale * (tri + 1.0) * 0.5
        };
        for k in -2000..200_000 {
            let t = k as f64 * 1e-6 + 3.7e-9 * (k % 7) as f64;
            for fc in [1000.0, 2050.0, 6000.0] {
                assert_eq!(
                    c.carrier(t, fc).to_bits(),
                    reference(t, fc).to_bits(),
                    "t = {t}"
                );
            }
        }
    }

    #[test]
    fn edges_are_exact_crossings() {
        let ts = 1e-4;
        let fc = 2450.0;
        let mut p = CarrierPwm::new(PwmKind::Unipolar, fc, ts).unwrap();
        let r = |t: f64| 0.8 * (TAU * 50.0 * t).sin();
        p.init(0.0, r(0.0));
        let mut edges = Vec::new();
        for k in 0..200 {
            let (t0, t1) = (k as f64 * ts, (k + 1) as f64 * ts);
            let start = edges.len();
            p.advance(t0, t1, r(t0), r(t1), &mut edges);
            for e in &edges[start..] {
                assert!(e.t >= t0 && e.t <= t1);
                // On the linear reference segment the comparator difference vanishes at the edge.
                let rl = r(t0) + (r(t1) - r(t0)) * (e.t - t0) / ts;
                let c = p.comps[e.gate];
                assert!((c.sign * rl - c.carrier(e.t, fc)).abs() < 1e-9, "{e:?}");
            }
        }
        assert!(edges.len() > 50);
    }

    #[test]
    fn phase_shifted_gives_2n_plus_1_levels_and_2n_fc() {
        for n in [1usize, 2, 3, 5] {
            let fc = 1000.0;
            let (_, edges, levels) = run(PwmKind::PhaseShifted { n }, fc, 0.95, 1.0, 1e-4);
            let set: BTreeSet<i32> = levels.iter().copied().collect();
            assert_eq!(set.len(), 2 * n + 1, "n = {n}: levels {set:?}");
            assert_eq!(*set.iter().next().unwrap(), -(n as i32));
            // Each step changes the level by one cell voltage.
            assert!(levels.windows(2).all(|w| (w[0] - w[1]).abs() <= 1));
            // Effective switching frequency of the output: transitions / 2 per second = 2 N fc.
            let changes = levels.windows(2).filter(|w| w[0] != w[1]).count() as f64;
            let f_eff = changes / 2.0;
            let expect = 2.0 * n as f64 * fc;
            assert!(
                (f_eff - expect).abs() / expect < 0.01,
                "n = {n}: f_eff {f_eff} vs {expect}"
            );
            assert_eq!(edges.len() as f64, changes);
        }
    }

    /// The interval mode with a held sine reference: every edge is an exact crossing of the sine (not
    /// of a linearised one), the edges are bit-identical whatever step the modulator is advanced by,
    /// and they agree with the linear-reference `advance` at a fine step.
    #[test]
    fn interval_edges_are_exact_and_step_independent() {
        let fc = 1000.0;
        let kind = PwmKind::PhaseShifted { n: 3 };
        let r = SineRef {
            amp: 0.9,
            w: TAU * 50.0,
            t0: 0.0,
            phase: 0.3,
            offset: 0.05,
            ramp: 0.0,
        };
        let ts_ctl = 1e-5;
        let run_interval = |dt: f64| {
            let mut p = CarrierPwm::new(kind, fc, dt).unwrap();
            let mut edges = Vec::new();
            let per = (ts_ctl / dt).round() as usize;
            for k in 0..4000 * per {
                if k % per == 0 {
                    // the sample instants j ts_ctl, as the DVR controller computes them
                    let j = k / per;
                    p.start_interval(j as f64 * ts_ctl, (j + 1) as f64 * ts_ctl, r, &mut edges);
                }
                p.advance_interval((k + 1) as f64 * dt, &mut edges);
            }
            edges
        };
        let e1 = run_interval(1e-6);
        let e5 = run_interval(5e-6);
        let e_half = run_interval(5e-7);
        // the first interval start switches the gates that start on: drop those edges at t = 0
        let live = |e: &[Edge]| e.iter().filter(|x| x.t > 0.0).copied().collect::<Vec<_>>();
        assert!(live(&e1) == live(&e5), "1 us and 5 us steps differ");
        assert!(live(&e1) == live(&e_half), "1 us and 0.5 us steps differ");
        let p = CarrierPwm::new(kind, fc, 1e-6).unwrap();
        for e in live(&e1) {
            let c = p.comps[e.gate];
            assert!(
                (c.sign * r.value(e.t) - c.carrier(e.t, fc)).abs() < 1e-12,
                "{e:?}"
            );
        }
        // the linear-reference modulator at 0.1 us finds the same edges to within its chord error
        let mut q = CarrierPwm::new(kind, fc, 1e-7).unwrap();
        q.init(0.0, r.value(0.0));
        let mut lin = Vec::new();
        for k in 0..400_000 {
            let (t0, t1) = (k as f64 * 1e-7, (k + 1) as f64 * 1e-7);
            q.advance(t0, t1, r.value(t0), r.value(t1), &mut lin);
        }
        let e1 = live(&e1);
        assert_eq!(lin.len(), e1.len());
        assert!(e1.len() > 400);
        for (a, b) in lin.iter().zip(&e1) {
            assert_eq!((a.gate, a.on), (b.gate, b.on));
            assert!((a.t - b.t).abs() < 1e-11, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn level_shifted_and_bipolar() {
        for shift in [LevelShift::Pd, LevelShift::Pod, LevelShift::Apod] {
            let (p, _, levels) = run(
                PwmKind::LevelShifted { n: 3, shift },
                2000.0,
                0.95,
                0.04,
                1e-4,
            );
            let set: BTreeSet<i32> = levels.iter().copied().collect();
            assert_eq!(set.len(), 7, "{shift:?}: {set:?}");
            // Cell decomposition sums to the level.
            let s: i32 = (0..3)
                .map(|i| {
                    let (a, b) = p.cell_gates(i);
                    a as i32 - b as i32
                })
                .sum();
            assert_eq!(s, p.level());
        }
        let (_, _, levels) = run(PwmKind::Bipolar, 1000.0, 0.8, 0.02, 1e-4);
        let set: BTreeSet<i32> = levels.iter().copied().collect();
        assert_eq!(set, [-1, 1].into_iter().collect());
    }
}
