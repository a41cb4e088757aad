//! Saturable inductors: a single-valued, odd-symmetric, piecewise-linear flux-current curve, each
//! segment a linear inductor of its incremental inductance (trapezoidal companion `dt/(2 L_k)` and a
//! history current), the segment a switching state of the factorisation cache (one key word per
//! element), breakpoint crossings found between two solutions and placed by interpolation like a
//! switch's. Owns its state update and history injection; no I/O, no factorisation.

use super::ElemRef;
use crate::sim::compile::stamps::Stamper;
use crate::CoreError;

/// Most points a curve may have (the segments' tables are sized by it).
pub const MAX_CURVE_POINTS: usize = 1000;

/// Check a flux-current curve given for `i >= 0` as `(current A, flux linkage Wb-turns)` points
/// and return it with the origin first. The origin may be given or is implied; currents and
/// fluxes must rise strictly from point to point (a zero flux step is a zero slope, named as such).
pub(crate) fn check_curve(name: &str, pts: &[(f64, f64)]) -> Result<Vec<(f64, f64)>, CoreError> {
    let bad = |reason: String| CoreError::SaturationCurve {
        element: name.to_string(),
        reason,
    };
    if pts.len() > MAX_CURVE_POINTS {
        return Err(bad(format!(
            "{} points, more than the limit of {MAX_CURVE_POINTS}",
            pts.len()
        )));
    }
    if let Some(p) = pts.iter().find(|p| !(p.0.is_finite() && p.1.is_finite())) {
        return Err(bad(format!("point ({}, {}) is not finite", p.0, p.1)));
    }
    let mut c: Vec<(f64, f64)> = Vec::with_capacity(pts.len() + 1);
    match pts.first() {
        Some(&(0.0, phi)) => {
            if phi != 0.0 {
                return Err(bad(format!(
                    "the curve is odd-symmetric and must pass through the origin, got (0, {phi})"
                )));
            }
        }
        _ => c.push((0.0, 0.0)),
    }
    c.extend_from_slice(pts);
    if c.len() < 2 {
        return Err(bad(
            "needs at least 2 points (the origin and one more), got only the origin".into(),
        ));
    }
    for (k, w) in c.windows(2).enumerate() {
        let ((i0, p0), (i1, p1)) = (w[0], w[1]);
        if i1 <= i0 || p1 < p0 {
            return Err(bad(format!(
                "not monotone: point {} ({i1}, {p1}) does not follow ({i0}, {p0}) with a higher \
                 current and flux",
                k + 1
            )));
        }
        if p1 == p0 {
            return Err(bad(format!(
                "zero slope between ({i0}, {p0}) and ({i1}, {p1}): the flux must rise with the current"
            )));
        }
    }
    Ok(c)
}

/// One linear segment of a curve over all currents: `lo <= i <= hi` (A), flux
/// `phi_ref + l (i - i_ref)` (Wb-turns).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Segment {
    /// Lower current bound, A (`-inf` for the first).
    pub lo: f64,
    /// Upper current bound, A (`+inf` for the last).
    pub hi: f64,
    /// Reference current, A (a finite breakpoint of the segment).
    pub i_ref: f64,
    /// Flux linkage at `i_ref`, Wb-turns.
    pub phi_ref: f64,
    /// Incremental inductance, H.
    pub l: f64,
}

impl Segment {
    /// Flux linkage at current `i`, Wb-turns.
    #[inline]
    pub(crate) fn flux(&self, i: f64) -> f64 {
        self.phi_ref + self.l * (i - self.i_ref)
    }

    /// Current at flux linkage `phi`, A.
    pub(crate) fn current(&self, phi: f64) -> f64 {
        self.i_ref + (phi - self.phi_ref) / self.l
    }
}

/// The segments of a checked curve (origin first, `n + 1` points) over all currents, ascending:
/// the mirrored outer segments, the middle one through the origin, the outer ones; the last
/// slope continued on both sides (`2 n - 1` segments).
pub(crate) fn segments(c: &[(f64, f64)]) -> Vec<Segment> {
    let n = c.len() - 1;
    let slope = |j: usize| (c[j].1 - c[j - 1].1) / (c[j].0 - c[j - 1].0);
    let mut s = Vec::with_capacity(2 * n - 1);
    for j in (2..=n).rev() {
        s.push(Segment {
            lo: if j == n { f64::NEG_INFINITY } else { -c[j].0 },
            hi: -c[j - 1].0,
            i_ref: -c[j - 1].0,
            phi_ref: -c[j - 1].1,
            l: slope(j),
        });
    }
    let outer = |x: f64| if n == 1 { f64::INFINITY } else { x };
    s.push(Segment {
        lo: -outer(c[1].0),
        hi: outer(c[1].0),
        i_ref: 0.0,
        phi_ref: 0.0,
        l: slope(1),
    });
    for j in 2..=n {
        s.push(Segment {
            lo: c[j - 1].0,
            hi: if j == n { f64::INFINITY } else { c[j].0 },
            i_ref: c[j - 1].0,
            phi_ref: c[j - 1].1,
            l: slope(j),
        });
    }
    s
}

/// The segment (index into `s`) holding flux linkage `phi`, and the current there.
pub(crate) fn at_flux(s: &[Segment], phi: f64) -> (usize, f64) {
    let k = s
        .iter()
        .position(|g| phi <= g.flux(g.hi))
        .unwrap_or(s.len() - 1);
    (k, s[k].current(phi))
}

/// All saturable inductors, struct-of-arrays, and their segments in one flat table.
#[derive(Debug, Clone, Default)]
pub(crate) struct Saturables {
    /// Terminal a (MNA index).
    pub a: Vec<u32>,
    /// Terminal b (MNA index).
    pub b: Vec<u32>,
    /// Solved row of a (a supernode member's root; `u32::MAX` for a known node or ground).
    ra: Vec<u32>,
    /// Solved row of b.
    rb: Vec<u32>,
    /// The circuit element of each inductor.
    pub owner: Vec<u32>,
    /// First segment of each inductor in `seg_tab`.
    seg0: Vec<u32>,
    /// The present segment of each inductor (index into `seg_tab`).
    seg: Vec<u32>,
    /// The segments of all inductors.
    seg_tab: Vec<Segment>,
    /// Companion conductance `dt/(2 l)` of each segment, S.
    g: Vec<f64>,
    /// Initial current of each inductor, A.
    pub i0: Vec<f64>,
    /// Per inductor, the value slots of its conductance stamp with their signs.
    slots: Vec<Vec<(usize, f64)>>,
    /// Event fractions after the last [`Saturables::find_events`].
    alpha: Vec<f64>,
    /// Direction of each pending segment change (+1 up, -1 down).
    dir: Vec<i32>,
    /// Inductors with a finite event fraction after the last [`Saturables::find_events`].
    ev: Vec<u32>,
}

impl Saturables {
    /// Number of inductors.
    pub(crate) fn len(&self) -> usize {
        self.a.len()
    }

    /// Whether there are none.
    pub(crate) fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// Compile saturable inductor `ei` between `a` and `b` (MNA indices; `row` maps an index to
    /// its solved row) with the checked curve `c` and initial flux linkage `phi0` (Wb-turns).
    pub(crate) fn compile(
        &mut self,
        st: &mut Stamper,
        (ei, (a, b)): (usize, (u32, u32)),
        (c, phi0): (&[(f64, f64)], f64),
        row: impl Fn(u32) -> u32,
        dt: f64,
    ) -> ElemRef {
        let k = self.a.len() as u32;
        let s = segments(c);
        let (s_init, i_init) = at_flux(&s, phi0);
        let first = self.seg_tab.len() as u32;
        self.a.push(a);
        self.b.push(b);
        self.ra.push(row(a));
        self.rb.push(row(b));
        self.owner.push(ei as u32);
        self.seg0.push(first);
        self.seg.push(first + s_init as u32);
        self.g.extend(s.iter().map(|g| dt / (2.0 * g.l)));
        self.seg_tab.extend(s);
        self.i0.push(i_init);
        self.slots.push(st.conductance_slots(a, b));
        st.edges.push((a, b));
        ElemRef::Cur(super::Cur::Sat(k))
    }

    /// After all inductors are compiled: the event scratch.
    pub(crate) fn finish(&mut self) {
        self.alpha = vec![f64::INFINITY; self.len()];
        self.dir = vec![0; self.len()];
        self.ev = Vec::with_capacity(self.len());
    }

    /// Put inductor `k` on the segment holding current `i` (A) before the first step (the DC
    /// operating-point start).
    pub(crate) fn start_at_current(&mut self, k: usize, i: f64) {
        let s0 = self.seg0[k] as usize;
        let s1 = self
            .seg0
            .get(k + 1)
            .map_or(self.seg_tab.len(), |&x| x as usize);
        let j = self.seg_tab[s0..s1]
            .iter()
            .position(|g| i <= g.hi)
            .unwrap_or(s1 - s0 - 1);
        self.seg[k] = (s0 + j) as u32;
        self.i0[k] = i;
    }

    /// The largest companion conductance of inductor `k`'s segments (for the compile check), S.
    pub(crate) fn max_conductance(&self, k: usize) -> f64 {
        let s0 = self.seg0[k] as usize;
        let s1 = self.seg0.get(k + 1).map_or(self.g.len(), |&x| x as usize);
        self.g[s0..s1].iter().fold(0.0, |m, &g| m.max(g))
    }

    /// The segments' part of the switching key: one word per inductor, its segment number.
    #[inline]
    pub(crate) fn write_key(&self, key: &mut [u64]) {
        for (k, w) in key.iter_mut().enumerate() {
            *w = u64::from(self.seg[k] - self.seg0[k]);
        }
    }

    /// Add the present segments' conductances to the matrix values `vals`.
    pub(crate) fn stamp_values(&self, vals: &mut [f64]) {
        for k in 0..self.len() {
            let g = self.g[self.seg[k] as usize];
            for &(sl, sign) in &self.slots[k] {
                vals[sl] += sign * g;
            }
        }
    }

    /// The history current of inductor `k` at current `i` (A) and voltage `v` (V): trapezoidal
    /// `i + g v`, or backward Euler at half a step `i` (the same conductance).
    #[inline]
    fn ih(&self, k: usize, (i, v): (f64, f64), trap: bool) -> f64 {
        if trap {
            i + self.g[self.seg[k] as usize] * v
        } else {
            i
        }
    }

    /// The history currents of the present state (currents `i`, voltages `v`) into the solved rows.
    #[inline]
    pub(crate) fn inject(&self, (i, v): (&[f64], &[f64]), trap: bool, inj: &mut [f64]) {
        for k in 0..self.len() {
            let h = self.ih(k, (i[k], v[k]), trap);
            let (ra, rb) = (self.ra[k] as usize, self.rb[k] as usize);
            if ra != u32::MAX as usize {
                inj[ra] -= h;
            }
            if rb != u32::MAX as usize {
                inj[rb] += h;
            }
        }
    }

    /// The currents and voltages after the solve `x` from the present ones (`i`, `v`).
    #[inline]
    pub(crate) fn update(
        &self,
        x: &[f64],
        (i, v): (&[f64], &[f64]),
        trap: bool,
        (i1, v1): (&mut [f64], &mut [f64]),
    ) {
        for k in 0..self.len() {
            let vn = x[self.a[k] as usize] - x[self.b[k] as usize];
            let h = self.ih(k, (i[k], v[k]), trap);
            i1[k] = h + self.g[self.seg[k] as usize] * vn;
            v1[k] = vn;
        }
    }

    /// Flux linkage of inductor `k` at current `i`, Wb-turns.
    #[inline]
    pub(crate) fn flux(&self, k: usize, i: f64) -> f64 {
        self.seg_tab[self.seg[k] as usize].flux(i)
    }

    /// Earliest breakpoint crossing in the step from currents `i0` to `i1` (a fraction of it); the
    /// inductors that leave their segment go to `ev`. Without `interpolation` a crossing acts at
    /// the end of the step.
    #[inline]
    pub(crate) fn find_events(&mut self, (i0, i1): (&[f64], &[f64]), interpolation: bool) -> f64 {
        let mut amin = f64::INFINITY;
        self.ev.clear();
        for k in 0..self.len() {
            let s = &self.seg_tab[self.seg[k] as usize];
            let (a, b) = (i0[k], i1[k]);
            let (bound, dir) = if b > s.hi {
                (s.hi, 1)
            } else if b < s.lo {
                (s.lo, -1)
            } else {
                continue;
            };
            let crossed_before = if dir > 0 { a >= bound } else { a <= bound };
            let mut f = if crossed_before {
                0.0
            } else {
                (bound - a) / (b - a)
            };
            if !interpolation {
                f = 1.0;
            }
            self.alpha[k] = f;
            self.dir[k] = dir;
            self.ev.push(k as u32);
            amin = amin.min(f);
        }
        amin
    }

    /// Move every inductor in `ev` whose event fraction is within `amax` one segment on; returns
    /// whether any moved and the element of the last (highest-numbered) one (`usize::MAX`: none).
    pub(crate) fn apply_events(&mut self, amax: f64) -> (bool, usize) {
        let mut last = usize::MAX;
        for &k in &self.ev {
            let k = k as usize;
            if self.alpha[k] > amax {
                continue;
            }
            self.seg[k] = self.seg[k].wrapping_add_signed(self.dir[k]);
            last = self.owner[k] as usize;
        }
        (last != usize::MAX, last)
    }
}

impl Saturables {
    /// The run state for a snapshot (`sim::snapshot`): each inductor's present segment.
    pub(crate) fn visit_state(&mut self, v: &mut dyn crate::sim::snapshot::Visitor) {
        let curves: Vec<f64> = (self.seg_tab.iter())
            .flat_map(|s| [s.lo, s.hi, s.i_ref, s.phi_ref, s.l])
            .chain(self.seg0.iter().map(|&k| k as f64))
            .collect();
        v.fixed("saturables.curves", &curves);
        crate::sim::snapshot::visit_u32s(v, "saturables.segment", &mut self.seg);
    }
}
