//! Distributed-parameter lines, Bergeron model with the series resistance lumped as R/4, R/2, R/4
//! (EMTP's constant-parameter line), multi-conductor through a constant real modal
//! transformation. Each end of each mode is a conductance `1/Z` (`Z = Zc + R/4`) in parallel with
//! a history current taken from ring buffers of the past wave quantities `w = v/Z + h i` of both
//! ends, read one travel time back (linear interpolation between steps). No stamps between the two
//! ends (the ends are independent subnetworks within a step); no I/O; the buffers are allocated at
//! compile, so the step loop allocates nothing.

use super::waves::Waves;
use super::ElemRef;
use crate::sim::compile::stamps::Stamper;
use crate::{CoreError, LineModel};

/// The most values in all lines' history buffers together (two per mode and step of travel time;
/// 800 MB at the limit).
pub const MAX_LINE_HISTORY: u64 = 100_000_000;

/// All lines, struct-of-arrays. Line `l` has `n[l]` conductors; its ports (a conductor at an
/// end) are `port0[l]..port0[l] + 2 n[l]` (end 1's, then end 2's); its modes are
/// `mode0[l]..mode0[l] + n[l]`; its transformation `Ti` is the `n x n` block of `ti` from `t0[l]`
/// (row: conductor, column: mode). Mode `k`'s end `e` is entry `2 k + e` of the per-mode-end
/// arrays (`ihm`, `State::ln_i`).
#[derive(Debug, Clone, Default)]
pub(crate) struct Lines {
    /// Conductors per line.
    pub n: Vec<u32>,
    /// First port of each line.
    pub port0: Vec<u32>,
    /// First mode of each line.
    pub mode0: Vec<u32>,
    /// First entry of each line's transformation in `ti`.
    pub t0: Vec<u32>,
    /// Current transformations, row-major blocks.
    pub ti: Vec<f64>,
    /// Per port: the conductor's terminal (MNA index).
    pub a: Vec<u32>,
    /// Per port: the end's reference terminal (MNA index).
    pub b: Vec<u32>,
    /// Per port: the solved row of `a` (a supernode member's root), `u32::MAX` if not solved.
    pub ra: Vec<u32>,
    /// Per port: the solved row of `b`, `u32::MAX` if not solved.
    pub rb: Vec<u32>,
    /// Per port: its line.
    pub line: Vec<u32>,
    /// Per mode: `1/Z`, S.
    pub g: Vec<f64>,
    /// Per mode: `h = (Zc - R/4) / (Zc + R/4)`.
    pub h: Vec<f64>,
    /// Per mode: `(1 + h) / 2`, the weight of the far end's wave.
    pub cf: Vec<f64>,
    /// Per mode: `(1 - h) / 2`, the weight of the near end's wave.
    pub cn: Vec<f64>,
    /// Per mode: the travel time in steps, `tau / dt` (>= 1).
    pub d: Vec<f64>,
    /// Per mode: whole steps of the travel time.
    pub nd: Vec<u64>,
    /// Per mode: the fraction of a step beyond `nd` (0 when the travel time is a multiple of it).
    pub frac: Vec<f64>,
    /// Per mode: the travel time, s.
    pub tau: Vec<f64>,
    /// Per mode: ring length (entries of two values, end 1 and end 2).
    pub cap: Vec<u64>,
    /// Per mode: first value in `buf`.
    pub boff: Vec<usize>,
    /// The values the compiled modes' rings take together (`buf` is allocated by `finish`).
    pub buf_len: usize,
    /// Per mode-end: the wave value before the start (the initial state's).
    pub w0: Vec<f64>,
    /// Whether the buffers hold the waves of the steps before the start too (a steady start,
    /// [`Lines::prefill_mode`]); else those read as `w0`.
    pub prefilled: bool,
    /// The ring buffers of the past wave values `w` at the grid steps: mode `m`'s entry `slot`
    /// is `buf[boff[m] + 2 slot + e]` for end `e`. In a split network one store shared by all
    /// engines, a cut line's ring in it once (`sim::partition`).
    pub buf: Waves,
    /// Per mode-end: the modal history current of the present solve (set by `inject`).
    pub ihm: Vec<f64>,
    /// Per line: the ends it steps, `0..2`, or one end (`0..1`, `1..2`) for a line cut between
    /// subnetworks, whose far end's waves the other part writes (`Lines::near_end_only`).
    pub ends: Vec<(u8, u8)>,
}

/// The grid position of a solve and the present state, for reading the delayed waves.
#[derive(Clone, Copy)]
pub(crate) struct At<'a> {
    /// The solve's target time, s.
    pub t_to: f64,
    /// Its grid step, when it is one.
    pub grid: Option<u64>,
    /// The last recorded grid step (the newest buffer entry).
    pub step: u64,
    /// Its time, s.
    pub t_step: f64,
    /// The time of the present state, s (>= `t_step`).
    pub t_cur: f64,
    /// The present state's solution.
    pub x: &'a [f64],
    /// The present state's modal end currents.
    pub ln_i: &'a [f64],
    /// The time step, s.
    pub dt: f64,
}

impl Lines {
    /// Number of mode-ends (the length of `State::ln_i`).
    pub(crate) fn mode_ends(&self) -> usize {
        2 * self.g.len()
    }

    /// The line of mode `m` (global).
    pub(crate) fn mode_line(&self, m: usize) -> usize {
        self.mode0.partition_point(|&m0| m0 as usize <= m) - 1
    }

    /// Whether there are no lines.
    pub(crate) fn is_empty(&self) -> bool {
        self.n.is_empty()
    }

    /// The ends line `l` steps.
    #[inline]
    fn ends_of(&self, l: usize) -> std::ops::Range<usize> {
        let (lo, hi) = self.ends[l];
        lo as usize..hi as usize
    }

    /// Step only end `e` (0 or 1) of line `l` from now on: a line cut between subnetworks, whose
    /// other end's nodes are grounded in this part and whose other end's waves the other part
    /// writes into this part's buffer (`sim::partition`). Its far end's history current, modal
    /// current and recorded waves are then not computed here (they would be discarded).
    pub(crate) fn near_end_only(&mut self, l: usize, e: usize) {
        debug_assert!(e < 2);
        self.ends[l] = (e as u8, e as u8 + 1);
    }

    /// Compile a line of `model` between ports `ports` (conductor, reference; MNA indices; end
    /// 1's, then end 2's) at step `dt`: its conductance stamps (`Ti diag(1/Z) Ti^T` at each end),
    /// one topology edge per port, and its buffers. `row` maps an MNA index to its solved row
    /// (`u32::MAX` when it has none). Errors: a travel time below one step, a non-finite `1/Z`.
    pub(crate) fn compile(
        &mut self,
        st: &mut Stamper,
        (name, model): (&str, &LineModel),
        ports: &[(u32, u32)],
        row: impl Fn(u32) -> u32,
        dt: f64,
    ) -> Result<ElemRef, CoreError> {
        let n = model.conductors();
        let li = self.n.len() as u32;
        let port0 = self.a.len() as u32;
        let mode0 = self.g.len() as u32;
        let t0 = self.ti.len() as u32;
        for m in &model.modes {
            let d = m.tau / dt;
            if d.is_nan() || d < 1.0 - 1e-9 {
                return Err(CoreError::LineTooShort {
                    element: name.to_string(),
                    tau: m.tau,
                    dt,
                });
            }
            if d + (self.buf_len / 2) as f64 > (MAX_LINE_HISTORY / 2 - 3) as f64 {
                return Err(CoreError::LineTooLong {
                    element: name.to_string(),
                    steps: d,
                    limit: MAX_LINE_HISTORY,
                });
            }
            let z = m.zc + 0.25 * m.r;
            let g = 1.0 / z;
            if !(g.is_finite() && g > 0.0) {
                return Err(CoreError::InvalidValue {
                    element: name.to_string(),
                    what: "conductance 1/(Zc + R/4)",
                    value: g,
                });
            }
            let h = (m.zc - 0.25 * m.r) / z;
            // a travel time within 1e-9 steps of a whole number is that number (no interpolation)
            let (nd, frac) = if (d - d.round()).abs() <= 1e-9 * d {
                (d.round() as u64, 0.0)
            } else {
                (d.floor() as u64, d - d.floor())
            };
            self.g.push(g);
            self.h.push(h);
            self.cf.push(0.5 * (1.0 + h));
            self.cn.push(0.5 * (1.0 - h));
            self.d.push(nd as f64 + frac);
            self.nd.push(nd);
            self.frac.push(frac);
            self.tau.push(m.tau);
            // entries from step - nd - 1 to step are read; one more for the entry being written
            let cap = nd + 3;
            self.cap.push(cap);
            self.boff.push(self.buf_len);
            self.buf_len += 2 * cap as usize;
            self.w0.extend([0.0, 0.0]);
            self.ihm.extend([0.0, 0.0]);
        }
        self.ti.extend_from_slice(&model.ti);
        for &(a, b) in ports {
            self.a.push(a);
            self.b.push(b);
            self.ra.push(row(a));
            self.rb.push(row(b));
            self.line.push(li);
            st.edges.push((a, b));
        }
        self.n.push(n as u32);
        self.ends.push((0, 2));
        self.port0.push(port0);
        self.mode0.push(mode0);
        self.t0.push(t0);
        // the conductance matrix of each end, Ti diag(g) Ti^T, between its conductors and references
        let ti = &model.ti;
        for e in 0..2 {
            let ends = &ports[e * n..(e + 1) * n];
            for (p, &(ap, bp)) in ends.iter().enumerate() {
                for (q, &(aq, bq)) in ends.iter().enumerate() {
                    let mut gpq = 0.0;
                    for k in 0..n {
                        gpq += ti[p * n + k] * self.g[mode0 as usize + k] * ti[q * n + k];
                    }
                    st.stamp(ap, aq, gpq);
                    st.stamp(ap, bq, -gpq);
                    st.stamp(bp, aq, -gpq);
                    st.stamp(bp, bq, gpq);
                }
            }
        }
        Ok(ElemRef::Line {
            port0,
            ports: 2 * n as u32,
        })
    }

    /// Allocate the ring buffers of the compiled lines (zeros), after the last `compile`.
    pub(crate) fn finish(&mut self) {
        self.buf = Waves::zeros(self.buf_len);
    }

    /// Mode `k`'s voltage at end `e` of line `l` in solution `x`: `sum_p Ti[p][k] (x[a_p] - x[b_p])`.
    #[inline]
    fn modal_voltage(&self, l: usize, k: usize, e: usize, x: &[f64]) -> f64 {
        let n = self.n[l] as usize;
        let (p0, t0) = (self.port0[l] as usize + e * n, self.t0[l] as usize);
        let mut v = 0.0;
        for p in 0..n {
            let vp = x[self.a[p0 + p] as usize] - x[self.b[p0 + p] as usize];
            v += self.ti[t0 + p * n + k] * vp;
        }
        v
    }

    /// The buffer entry of mode `m` (global), end `e`, at grid step `i` (the initial state's before 0).
    #[inline]
    fn at(&self, m: usize, e: usize, i: i64) -> f64 {
        self.entry(m, e, self.slot(m, i))
    }

    /// The ring slot of mode `m`'s grid step `i`; `None` before the start unless prefilled (the
    /// initial state's `w0` then).
    #[inline]
    fn slot(&self, m: usize, i: i64) -> Option<usize> {
        (i >= 0 || self.prefilled).then(|| i.rem_euclid(self.cap[m] as i64) as usize)
    }

    /// The slot of grid step `i - 1` from step `i`'s `slot` (no second division).
    #[inline]
    fn slot_before(&self, m: usize, i: i64, slot: Option<usize>) -> Option<usize> {
        match slot {
            Some(s) if i >= 1 || self.prefilled => Some(if s == 0 {
                self.cap[m] as usize - 1
            } else {
                s - 1
            }),
            _ => None,
        }
    }

    /// Mode `m`'s entry of end `e` in `slot` (`None`: the initial state's).
    #[inline]
    fn entry(&self, m: usize, e: usize, slot: Option<usize>) -> f64 {
        match slot {
            Some(s) => self.buf.get(self.boff[m] + 2 * s + e),
            None => self.w0[2 * m + e],
        }
    }

    /// The line and local mode of the first port `port0` of a line and its mode `k`: the global
    /// mode index.
    pub(crate) fn mode_of(&self, port0: u32, k: usize) -> usize {
        let l = self.line[port0 as usize] as usize;
        self.mode0[l] as usize + k
    }

    /// Fill mode `m`'s buffer with the waves of the grid steps `1 - cap ..= 0` (times `i dt`) of a
    /// known past, `vi(e, t)` giving end `e`'s modal voltage and current at time `t`; the reads
    /// before the start then use them instead of `w0`.
    pub(crate) fn prefill_mode(
        &mut self,
        m: usize,
        dt: f64,
        vi: impl Fn(usize, f64) -> (f64, f64),
    ) {
        let cap = self.cap[m] as i64;
        for i in 1 - cap..=0 {
            let slot = i.rem_euclid(cap) as usize;
            for e in 0..2 {
                let (v, c) = vi(e, i as f64 * dt);
                (self.buf).set(self.boff[m] + 2 * slot + e, self.g[m] * v + self.h[m] * c);
            }
        }
        self.prefilled = true;
    }

    /// The wave values (end 1, end 2) of mode `m` (global, of line `l`, local mode `k`) one travel
    /// time before `at.t_to`.
    #[inline]
    fn delayed(&self, (l, k, m): (usize, usize, usize), at: &At<'_>) -> [f64; 2] {
        let mut w = [0.0; 2];
        if let Some(n) = at.grid {
            // a grid step: whole entries, interpolated by the constant fraction
            // (the slots found once for both ends: a ring index is a division)
            let i = n as i64 - self.nd[m] as i64;
            let f = self.frac[m];
            let s = self.slot(m, i);
            if f == 0.0 {
                for (e, w) in w.iter_mut().enumerate() {
                    *w = self.entry(m, e, s);
                }
            } else {
                let sb = self.slot_before(m, i, s);
                for (e, w) in w.iter_mut().enumerate() {
                    *w = self.entry(m, e, s) * (1.0 - f) + self.entry(m, e, sb) * f;
                }
            }
            return w;
        }
        // off the grid (after a switching instant or in a damping half step)
        let s = at.t_to - self.tau[m];
        let u = at.t_to / at.dt - self.d[m];
        let i0 = u.floor() as i64;
        if i0 >= at.step as i64 {
            // between the newest entry and the present state
            let span = at.t_cur - at.t_step;
            let f = if span > 0.0 {
                ((s - at.t_step) / span).clamp(0.0, 1.0)
            } else {
                0.0
            };
            for (e, w) in w.iter_mut().enumerate() {
                let wb = self.at(m, e, at.step as i64);
                let wc =
                    self.g[m] * self.modal_voltage(l, k, e, at.x) + self.h[m] * at.ln_i[2 * m + e];
                *w = wb + (wc - wb) * f;
            }
        } else {
            let f = (u - i0 as f64).clamp(0.0, 1.0);
            for (e, w) in w.iter_mut().enumerate() {
                let (w0, w1) = (self.at(m, e, i0), self.at(m, e, i0 + 1));
                *w = w0 + (w1 - w0) * f;
            }
        }
        w
    }

    /// The history currents of a solve to `at.t_to` into the right-hand side `inj` (the current
    /// into each conductor is `G v + I`, so `-I` goes to its row and `+I` to its reference's).
    #[inline]
    pub(crate) fn inject(&mut self, at: &At<'_>, inj: &mut [f64]) {
        // Two passes: first every mode's delayed waves (short independent iterations, so the
        // processor has many of the rings' cache misses in flight at once: a ring's entry was
        // written one travel time ago, megabytes of other rings back), then the ports.
        for l in 0..self.n.len() {
            let m0 = self.mode0[l] as usize;
            for k in 0..self.n[l] as usize {
                let m = m0 + k;
                let [w1, w2] = self.delayed((l, k, m), at);
                self.ihm[2 * m] = -(self.cf[m] * w2 + self.cn[m] * w1);
                self.ihm[2 * m + 1] = -(self.cf[m] * w1 + self.cn[m] * w2);
            }
        }
        for l in 0..self.n.len() {
            let n = self.n[l] as usize;
            let m0 = self.mode0[l] as usize;
            let ends = self.ends_of(l);
            let (p0, t0) = (self.port0[l] as usize, self.t0[l] as usize);
            for e in ends {
                for p in 0..n {
                    let mut ip = 0.0;
                    for k in 0..n {
                        ip += self.ti[t0 + p * n + k] * self.ihm[2 * (m0 + k) + e];
                    }
                    let port = p0 + e * n + p;
                    let (ra, rb) = (self.ra[port], self.rb[port]);
                    if ra != u32::MAX {
                        inj[ra as usize] -= ip;
                    }
                    if rb != u32::MAX {
                        inj[rb as usize] += ip;
                    }
                }
            }
        }
    }

    /// The modal end currents after a solve: `i = g v + ihm` from the solution `xn`.
    #[inline]
    pub(crate) fn update(&self, xn: &[f64], ln_i: &mut [f64]) {
        for l in 0..self.n.len() {
            let m0 = self.mode0[l] as usize;
            for k in 0..self.n[l] as usize {
                let m = m0 + k;
                for e in self.ends_of(l) {
                    let v = self.modal_voltage(l, k, e, xn);
                    ln_i[2 * m + e] = self.g[m] * v + self.ihm[2 * m + e];
                }
            }
        }
    }

    /// Record the wave values of the state (`x`, `ln_i`) at grid step `step` (the state before
    /// the start too, when `initial`).
    #[inline]
    pub(crate) fn record(&mut self, step: u64, x: &[f64], ln_i: &[f64], initial: bool) {
        for l in 0..self.n.len() {
            let m0 = self.mode0[l] as usize;
            for k in 0..self.n[l] as usize {
                let m = m0 + k;
                let slot = (step % self.cap[m]) as usize;
                for e in self.ends_of(l) {
                    let w =
                        self.g[m] * self.modal_voltage(l, k, e, x) + self.h[m] * ln_i[2 * m + e];
                    self.buf.set(self.boff[m] + 2 * slot + e, w);
                    if initial {
                        self.w0[2 * m + e] = w;
                    }
                }
            }
        }
    }

    /// The current into the line at port `port` (global), A: `sum_k Ti[p][k] i_mode[k]`.
    #[inline]
    pub(crate) fn current(&self, port: usize, ln_i: &[f64]) -> f64 {
        let l = self.line[port] as usize;
        let n = self.n[l] as usize;
        let local = port - self.port0[l] as usize;
        let (e, p) = (local / n, local % n);
        let (m0, t0) = (self.mode0[l] as usize, self.t0[l] as usize);
        let mut i = 0.0;
        for k in 0..n {
            i += self.ti[t0 + p * n + k] * ln_i[2 * (m0 + k) + e];
        }
        i
    }
}

impl Lines {
    /// The run state for a snapshot (`sim::snapshot`): the ring buffers of the past waves and
    /// whether they hold the steps before the start.
    pub(crate) fn visit_state(&mut self, v: &mut dyn crate::sim::snapshot::Visitor) {
        let params: Vec<f64> = (0..self.g.len())
            .flat_map(|m| [self.g[m], self.h[m], self.nd[m] as f64, self.frac[m]])
            .collect();
        v.fixed("lines.params", &params);
        let mut flags = [self.prefilled];
        v.bools("lines.prefilled", &mut flags);
        self.prefilled = flags[0];
        // the waves at t = 0 (read for the steps before the start while the buffers are young)
        v.f64s("lines.w0", &mut self.w0);
        // the rings of this engine's modes, in mode order (one engine: the whole store)
        let ring = |m: usize| self.boff[m]..self.boff[m] + 2 * self.cap[m] as usize;
        let mut buf: Vec<f64> = (0..self.g.len())
            .flat_map(|m| ring(m).map(|i| self.buf.get(i)))
            .collect();
        v.f64s("lines.buf", &mut buf);
        let mut vals = buf.into_iter();
        for m in 0..self.g.len() {
            for i in ring(m) {
                self.buf.set(i, vals.next().unwrap_or(0.0));
            }
        }
        v.f64s("lines.ihm", &mut self.ihm);
    }
}
