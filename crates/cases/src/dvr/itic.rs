//! The ITI (CBEMA) curve as data and the check of a load voltage against it.
//!
//! The curve is the Information Technology Industry Council's "ITI (CBEMA) Curve" (application note,
//! ITIC 2000): the voltage (pu of nominal) a piece of equipment tolerates for a given duration. Upper
//! envelope: 5 pu falling to 2 pu between 0.1 ms and 1 ms (a straight line on the curve's own axes,
//! logarithmic duration and linear percent), 1.4 pu to 3 ms, 1.2 pu to 0.5 s, 1.1 pu beyond. Lower
//! envelope: any voltage (even zero) for up to 20 ms, 0.7 pu to 0.5 s, 0.8 pu to 10 s, 0.9 pu beyond.
//!
//! Checked against two published reproductions of the 2000 curve (Kusko and Thompson, *Power Quality
//! in Electrical Systems*, Fig. 8.2; Fluke, *Power Quality Troubleshooting* application note, the
//! voltage-tolerance envelope figure): their levels (500, 200, 140, 120, 110 % above; 90, 80, 70, 0 %
//! below) and durations (1 ms, 3 ms, 20 ms, 0.5 s, 10 s) are the ones here. Both are figures, and the
//! text available of them does not give the duration at which the 500 % line starts to fall: 0.1 ms
//! is kept, not confirmed. The sloped piece is straight on the figure's semi-logarithmic axes (it was
//! interpolated log-log here before, 0.34 pu lower at mid-slope).
//!
//! The 0.9-1.1 pu band is the steady-state range: an *excursion* is a maximal stretch of samples
//! outside it.
//!
//! An excursion's magnitude varies over its duration, so it is checked at every level: for a swell,
//! the longest time the magnitude stays at or above a level V must be shorter than the duration the
//! upper envelope allows at V (for a sag, at or below V against the lower one). Because the envelopes
//! are steps (and one sloped piece), it suffices to check a finite set of durations D: for each, the
//! highest level held for D without a break (the largest sliding-window minimum over windows of length
//! D; for a sag the smallest sliding-window maximum) against the envelope at D. The margin of the
//! excursion is the smallest (envelope - level) over those durations, in pu (positive: inside the
//! curve), and its point on the ITIC figure is the (D, level) pair that sets it.

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Upper envelope breakpoints (duration s, pu): linear in log(duration) from the first to the second, then
/// steps (each value holds up to and including its duration; beyond the last, 1.1 pu).
pub const UPPER: [(f64, f64); 5] = [
    (1e-4, 5.0),
    (1e-3, 2.0),
    (3e-3, 1.4),
    (0.5, 1.2),
    (f64::INFINITY, 1.1),
];

/// Lower envelope steps (duration s up to which, pu).
pub const LOWER: [(f64, f64); 4] = [(0.02, 0.0), (0.5, 0.7), (10.0, 0.8), (f64::INFINITY, 0.9)];

/// The steady-state band, pu: an excursion is a stretch of samples outside it.
pub const BAND: (f64, f64) = (0.9, 1.1);

/// The highest voltage (pu) the upper envelope allows for a duration `d` (s).
pub fn upper_limit(d: f64) -> f64 {
    let (d0, v0) = UPPER[0];
    let (d1, v1) = UPPER[1];
    if d <= d0 {
        v0
    } else if d <= d1 {
        v0 + (v1 - v0) * (d / d0).log10() / (d1 / d0).log10()
    } else {
        UPPER[2..]
            .iter()
            .find(|(dd, _)| d <= *dd)
            .map_or(1.1, |(_, v)| *v)
    }
}

/// The lowest voltage (pu) the lower envelope allows for a duration `d` (s).
pub fn lower_limit(d: f64) -> f64 {
    LOWER
        .iter()
        .find(|(dd, _)| d <= *dd)
        .map_or(0.9, |(_, v)| *v)
}

/// Swell (above the band) or sag (below it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Above 1.1 pu.
    Swell,
    /// Below 0.9 pu.
    Sag,
}

/// One excursion of a magnitude outside the band, checked against the curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// `"sv"` (space-vector magnitude, every step) or `"a"`, `"b"`, `"c"` (per-phase one-cycle RMS
    /// refreshed every half cycle, IEC 61000-4-30's Urms(1/2)).
    pub signal: String,
    /// Swell or sag.
    pub kind: Kind,
    /// Start time, s.
    pub start_s: f64,
    /// Duration of the whole excursion, s.
    pub duration_s: f64,
    /// Extreme magnitude (largest for a swell, smallest for a sag), pu.
    pub extreme_pu: f64,
    /// The point that sets the margin: duration s ...
    pub point_duration_s: f64,
    /// ... and the level held for it, pu.
    pub point_pu: f64,
    /// Envelope minus level (swell) or level minus envelope (sag) at that point, pu: positive inside;
    /// infinite (`null` in JSON) for a sag shorter than 20 ms, which no level of the curve limits (its
    /// point is then its whole duration and its extreme).
    #[serde(deserialize_with = "infinite_if_null")]
    pub margin_pu: f64,
}

/// `margin_pu` read back: `null` is the infinite margin it was written from.
fn infinite_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

/// Durations (s) at which an excursion is checked: just past each step of the envelopes, and a log
/// grid over the sloped piece (the margin there is checked at these points only).
fn check_durations(kind: Kind, dt: f64) -> Vec<f64> {
    let mut d = Vec::new();
    match kind {
        Kind::Swell => {
            d.push(dt);
            for k in 0..=20 {
                d.push(UPPER[0].0 * 10f64.powf(k as f64 / 20.0));
            }
            for (dd, _) in &UPPER[1..UPPER.len() - 1] {
                d.push(dd + dt);
            }
        }
        Kind::Sag => {
            // up to 20 ms any voltage is tolerated: a shorter sag cannot reach the curve
            for (dd, _) in &LOWER[..LOWER.len() - 1] {
                d.push(dd + dt);
            }
        }
    }
    d
}

/// The largest sliding-window minimum (swell) or smallest sliding-window maximum (sag) of `x` over
/// windows of `n` samples; `None` if `x` is shorter than `n`.
fn held_level(x: &[f64], n: usize, kind: Kind) -> Option<f64> {
    if n == 0 || x.len() < n {
        return None;
    }
    // monotone deque of indices: the window's minimum (swell) or maximum (sag) at its front
    let worse = |a: f64, b: f64| match kind {
        Kind::Swell => a <= b,
        Kind::Sag => a >= b,
    };
    let mut q: VecDeque<usize> = VecDeque::new();
    let mut best: Option<f64> = None;
    for i in 0..x.len() {
        while q.back().is_some_and(|&j| worse(x[i], x[j])) {
            q.pop_back();
        }
        q.push_back(i);
        if q.front().is_some_and(|&j| j + n <= i) {
            q.pop_front();
        }
        if i + 1 >= n {
            let v = x[q[0]];
            best = Some(match (best, kind) {
                (None, _) => v,
                (Some(b), Kind::Swell) => b.max(v),
                (Some(b), Kind::Sag) => b.min(v),
            });
        }
    }
    best
}

/// Check one excursion: samples `x` (pu) every `dt` seconds, all outside the band on the `kind` side.
pub fn check(signal: &str, kind: Kind, start_s: f64, dt: f64, x: &[f64]) -> Event {
    let extreme = match kind {
        Kind::Swell => x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        Kind::Sag => x.iter().copied().fold(f64::INFINITY, f64::min),
    };
    let mut ev = Event {
        signal: signal.into(),
        kind,
        start_s,
        duration_s: x.len() as f64 * dt,
        extreme_pu: extreme,
        point_duration_s: x.len() as f64 * dt,
        point_pu: extreme,
        margin_pu: f64::INFINITY,
    };
    for d in check_durations(kind, dt) {
        let n = ((d / dt) - 1e-9).ceil().max(1.0) as usize;
        let Some(level) = held_level(x, n, kind) else {
            continue;
        };
        let dur = n as f64 * dt;
        let margin = match kind {
            Kind::Swell => upper_limit(dur) - level,
            Kind::Sag => level - lower_limit(dur),
        };
        if margin < ev.margin_pu {
            ev.margin_pu = margin;
            ev.point_duration_s = dur;
            ev.point_pu = level;
        }
    }
    ev
}

/// Splits a sampled magnitude into excursions outside the band, one sample at a time.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Tracker {
    signal: String,
    dt: f64,
    kind: Option<Kind>,
    start: f64,
    buf: Vec<f64>,
    /// The checked excursions so far.
    pub events: Vec<Event>,
}

impl Tracker {
    /// A tracker for `signal` sampled every `dt` s; `reserve` samples of excursion buffer are reserved.
    pub fn new(signal: &str, dt: f64, reserve: usize) -> Tracker {
        Tracker {
            signal: signal.into(),
            dt,
            kind: None,
            start: 0.0,
            buf: Vec::with_capacity(reserve),
            events: Vec::new(),
        }
    }

    /// Add the sample `v` (pu) at time `t` (s).
    pub fn push(&mut self, t: f64, v: f64) {
        let kind = if v > BAND.1 {
            Some(Kind::Swell)
        } else if v < BAND.0 {
            Some(Kind::Sag)
        } else {
            None
        };
        if kind != self.kind {
            self.finish();
            self.kind = kind;
            self.start = t;
        }
        if kind.is_some() {
            self.buf.push(v);
        }
    }

    /// Close the excursion in progress (at the end of the data).
    pub fn finish(&mut self) {
        if let Some(k) = self.kind.take() {
            if !self.buf.is_empty() {
                let ev = check(&self.signal, k, self.start, self.dt, &self.buf);
                self.events.push(ev);
            }
            self.buf.clear();
        }
    }
}

/// The worst event (smallest margin) of a set.
pub fn worst(events: &[Event]) -> Option<&Event> {
    events
        .iter()
        .min_by(|a, b| a.margin_pu.total_cmp(&b.margin_pu))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelopes_at_their_published_points() {
        assert_eq!(upper_limit(5e-5), 5.0);
        assert!((upper_limit(1e-3) - 2.0).abs() < 1e-12);
        // half a decade down the sloped piece: half way from 5 to 2 pu (straight on the figure's axes)
        assert!((upper_limit(10f64.powf(-3.5)) - 3.5).abs() < 1e-12);
        assert_eq!(upper_limit(2e-3), 1.4);
        assert_eq!(upper_limit(0.1), 1.2);
        assert_eq!(upper_limit(0.6), 1.1);
        assert_eq!(lower_limit(0.01), 0.0);
        assert_eq!(lower_limit(0.3), 0.7);
        assert_eq!(lower_limit(5.0), 0.8);
        assert_eq!(lower_limit(20.0), 0.9);
    }

    #[test]
    fn a_rectangular_swell_is_judged_at_its_duration() {
        let dt = 1e-4;
        // 1.3 pu for 10 ms: above the 1.2 pu allowed beyond 3 ms, margin -0.1 at 3.1 ms
        let ev = check("sv", Kind::Swell, 0.0, dt, &[1.3; 100]);
        assert!((ev.margin_pu + 0.1).abs() < 1e-12, "{ev:?}");
        assert!((ev.point_duration_s - 3.1e-3).abs() < 1e-9);
        // 1.3 pu for 2 ms: inside (1.4 pu allowed up to 3 ms), margin 0.1
        let ev = check("sv", Kind::Swell, 0.0, dt, &[1.3; 20]);
        assert!((ev.margin_pu - 0.1).abs() < 1e-12, "{ev:?}");
    }

    #[test]
    fn a_short_spike_on_a_long_swell_is_judged_by_the_longest_held_level() {
        // 1.15 pu for 100 ms with a 2.5 pu spike of 0.2 ms: the spike is inside (about 3.3 pu at 0.2
        // ms), the 1.15 pu is inside too (1.2 allowed): margin 0.05 at 3 ms, not the spike's
        let dt = 1e-5;
        let mut x = vec![1.15; 10_000];
        for v in &mut x[100..120] {
            *v = 2.5;
        }
        let ev = check("sv", Kind::Swell, 0.0, dt, &x);
        assert!((ev.margin_pu - 0.05).abs() < 1e-9, "{ev:?}");
        assert_eq!(ev.extreme_pu, 2.5);
    }

    #[test]
    fn sags_and_the_tracker() {
        let dt = 1e-3;
        let mut t = Tracker::new("a", dt, 16);
        for k in 0..200 {
            // 0.5 pu from 50 to 150 ms: 100 ms at 0.5 < 0.7: margin -0.2
            let v = if (50..150).contains(&k) { 0.5 } else { 1.0 };
            t.push(k as f64 * dt, v);
        }
        t.finish();
        assert_eq!(t.events.len(), 1);
        let e = &t.events[0];
        assert_eq!(e.kind, Kind::Sag);
        assert!((e.start_s - 0.05).abs() < 1e-12 && (e.duration_s - 0.1).abs() < 1e-12);
        assert!((e.margin_pu + 0.2).abs() < 1e-12, "{e:?}");
        // 15 ms at zero: inside (the lower envelope allows zero for 20 ms), no finite margin
        let ev = check("a", Kind::Sag, 0.0, dt, &[0.0; 15]);
        assert!(ev.margin_pu.is_infinite() && ev.margin_pu > 0.0, "{ev:?}");
        assert!((ev.point_duration_s - 0.015).abs() < 1e-12 && ev.point_pu == 0.0);
    }
}
