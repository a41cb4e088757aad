//! Source waveforms with SPICE semantics (DC, SIN, PULSE, PWL, EXP) and controller-set external
//! values.

use std::f64::consts::PI;

/// Time function of an independent source. Values in V (voltage source) or A (current source); times in s.
#[derive(Debug, Clone, PartialEq)]
pub enum Waveform {
    /// Constant value.
    Dc(f64),
    /// SPICE `SIN(vo va freq td theta phase)`: for t <= td the value is `vo + va*sin(phase)`, afterwards
    /// `vo + va*exp(-theta*(t-td))*sin(2*pi*freq*(t-td) + phase)`.
    Sin {
        /// Offset.
        vo: f64,
        /// Amplitude (peak).
        va: f64,
        /// Frequency, Hz.
        freq: f64,
        /// Delay, s.
        td: f64,
        /// Damping factor, 1/s.
        theta: f64,
        /// Phase, degrees.
        phase_deg: f64,
    },
    /// SPICE `PULSE(v1 v2 td tr tf pw per)`. A rise or fall time of 0 is an ideal step; `per` <= 0 or
    /// infinite means a single pulse.
    Pulse {
        /// Initial value.
        v1: f64,
        /// Pulsed value.
        v2: f64,
        /// Delay, s.
        td: f64,
        /// Rise time, s.
        tr: f64,
        /// Fall time, s.
        tf: f64,
        /// Pulse width (time at v2), s.
        pw: f64,
        /// Period, s.
        per: f64,
    },
    /// SPICE `PWL(t1 v1 t2 v2 ...) [r=repeat_from]`: linear between points, first value before the first
    /// point, last value after the last point unless `repeat_from` is given, in which case the section
    /// from `repeat_from` to the last point repeats forever.
    Pwl {
        /// (time s, value) points, times non-decreasing.
        points: Vec<(f64, f64)>,
        /// Start of the repeated section, s.
        repeat_from: Option<f64>,
    },
    /// SPICE `EXP(v1 v2 td1 tau1 td2 tau2)` (ngspice's `vsrcload.c`): `v1` up to `td1`, then
    /// `v1 + (v2 - v1)(1 - e^(-(t - td1)/tau1))`, after `td2` plus `(v1 - v2)(1 - e^(-(t -
    /// td2)/tau2))`. The netlist resolves SPICE's defaults (TSTEP); the time constants are
    /// positive.
    Exp {
        /// Initial value.
        v1: f64,
        /// Pulsed value.
        v2: f64,
        /// Rise delay, s.
        td1: f64,
        /// Rise time constant, s.
        tau1: f64,
        /// Fall delay, s.
        td2: f64,
        /// Fall time constant, s.
        tau2: f64,
    },
    /// Value set by a [`crate::Controller`] through [`crate::ControlIo::set_source`]; 0 until set.
    External,
}

impl Waveform {
    /// Value of the waveform at time `t` (s). `External` returns 0 (its value lives in the simulation).
    pub fn eval(&self, t: f64) -> f64 {
        match self {
            Waveform::Dc(v) => *v,
            Waveform::Sin {
                vo,
                va,
                freq,
                td,
                theta,
                phase_deg,
            } => {
                let ph = phase_deg * (PI / 180.0);
                let tt = t - td;
                if tt <= 0.0 {
                    vo + va * ph.sin()
                } else if *theta == 0.0 {
                    vo + va * (2.0 * PI * freq * tt + ph).sin()
                } else {
                    vo + va * (-tt * theta).exp() * (2.0 * PI * freq * tt + ph).sin()
                }
            }
            Waveform::Pulse {
                v1,
                v2,
                td,
                tr,
                tf,
                pw,
                per,
            } => {
                if t < *td {
                    return *v1;
                }
                let mut tt = t - td;
                // ngspice wraps only after the period (`time > PER`): the same at `tt = per`
                // unless the pulse is longer than its period, whose first period then holds there
                let overlong = tt == *per && tr + pw + tf > *per;
                if per.is_finite() && *per > 0.0 && !overlong {
                    tt -= (tt / per).floor() * per;
                }
                if tt < *tr {
                    v1 + (v2 - v1) * tt / tr
                } else if tt < tr + pw {
                    *v2
                } else if tt < tr + pw + tf {
                    v2 + (v1 - v2) * (tt - tr - pw) / tf
                } else {
                    *v1
                }
            }
            Waveform::Pwl {
                points,
                repeat_from,
            } => pwl_eval(points, *repeat_from, t),
            Waveform::Exp {
                v1,
                v2,
                td1,
                tau1,
                td2,
                tau2,
            } => {
                // ngspice's expressions and order (`vsrcload.c`, `isrcload.c`)
                if t <= *td1 {
                    *v1
                } else if t <= *td2 {
                    v1 + (v2 - v1) * (1.0 - (-(t - td1) / tau1).exp())
                } else {
                    v1 + (v2 - v1) * (1.0 - (-(t - td1) / tau1).exp())
                        + (v1 - v2) * (1.0 - (-(t - td2) / tau2).exp())
                }
            }
            Waveform::External => 0.0,
        }
    }

    /// The first corner of the waveform after `t` (s; infinite: none): an instant where its value
    /// or its slope jumps, at which ngspice sets a breakpoint and restarts its integration at
    /// first order (`vsrcacct.c`). PULSE: `td` and the ends of the rise, width and fall of every
    /// period; PWL: the points' times, repeated with the section they belong to; SIN: `td`, where
    /// a delayed sine starts; EXP: `td1` and `td2`, where its slope jumps (ngspice's breakpoints
    /// there). The engine damps the steps at these instants
    /// (`Sources::pass_corners`). Always greater than `t`.
    pub(crate) fn next_corner(&self, t: f64) -> f64 {
        match self {
            Waveform::Sin { va, td, .. } if *va != 0.0 && *td > t => *td,
            Waveform::Exp {
                v1, v2, td1, td2, ..
            } if v1 != v2 => [*td1, *td2]
                .into_iter()
                .find(|&c| c > t)
                .unwrap_or(f64::INFINITY),
            Waveform::Pulse {
                td,
                tr,
                tf,
                pw,
                per,
                ..
            } => {
                let offsets = [0.0, *tr, tr + pw, tr + pw + tf];
                if !(per.is_finite() && *per > 0.0) {
                    return offsets
                        .iter()
                        .map(|o| td + o)
                        .find(|&c| c > t)
                        .unwrap_or(f64::INFINITY);
                }
                // the corners of the period containing `t` and of the next two (round-off)
                let k0 = ((t - td) / per).floor().max(0.0);
                (0..3)
                    .flat_map(|j| {
                        let start = td + (k0 + j as f64) * per;
                        offsets
                            .iter()
                            .filter(|&&o| o < *per)
                            .map(move |o| start + o)
                    })
                    .find(|&c| c > t)
                    .unwrap_or(f64::INFINITY)
            }
            Waveform::Pwl {
                points,
                repeat_from,
            } => {
                // (binary searches: a PWL of a million points costs a few dozen compares)
                let k = points.partition_point(|&(tk, _)| tk <= t);
                if k < points.len() {
                    return points[k].0;
                }
                let t_last = points[points.len() - 1].0;
                let Some(r) = repeat_from.filter(|r| *r < t_last) else {
                    return f64::INFINITY;
                };
                // repeated periods of the section from `r`, starting at `t_last + k len`
                let len = t_last - r;
                let section = &points[points.partition_point(|&(tk, _)| tk < r)..];
                let k0 = ((t - t_last) / len).floor().max(0.0);
                (0..3)
                    .find_map(|j| {
                        let start = t_last + (k0 + j as f64) * len;
                        let i = section.partition_point(|&(tk, _)| start + (tk - r) <= t);
                        section.get(i).map(|&(tk, _)| start + (tk - r))
                    })
                    .unwrap_or(f64::INFINITY)
            }
            _ => f64::INFINITY,
        }
    }

    /// Check the parameters; `Err(reason)` names the bad one.
    pub(crate) fn validate(&self) -> Result<(), (&'static str, f64)> {
        let fin = |w: &'static str, v: f64| if v.is_finite() { Ok(()) } else { Err((w, v)) };
        match self {
            Waveform::Dc(v) => fin("dc value", *v),
            Waveform::Sin {
                vo,
                va,
                freq,
                td,
                theta,
                phase_deg,
            } => {
                fin("sin offset", *vo)?;
                fin("sin amplitude", *va)?;
                fin("sin frequency", *freq)?;
                fin("sin delay", *td)?;
                fin("sin damping", *theta)?;
                fin("sin phase", *phase_deg)
            }
            Waveform::Pulse {
                v1,
                v2,
                td,
                tr,
                tf,
                pw,
                per,
            } => {
                fin("pulse v1", *v1)?;
                fin("pulse v2", *v2)?;
                fin("pulse delay", *td)?;
                for (w, v) in [
                    ("pulse rise time", *tr),
                    ("pulse fall time", *tf),
                    ("pulse width", *pw),
                ] {
                    if v.is_nan() || v < 0.0 {
                        return Err((w, v));
                    }
                }
                if per.is_nan() {
                    return Err(("pulse period", *per));
                }
                Ok(())
            }
            Waveform::Pwl {
                points,
                repeat_from,
            } => {
                if points.is_empty() {
                    return Err(("pwl point count", 0.0));
                }
                let mut last = f64::NEG_INFINITY;
                for &(t, v) in points {
                    fin("pwl value", v)?;
                    if !t.is_finite() || t < last {
                        return Err(("pwl time (must be non-decreasing)", t));
                    }
                    last = t;
                }
                if let Some(r) = repeat_from {
                    if !(*r >= points[0].0.min(0.0) && *r < last) {
                        return Err(("pwl repeat time", *r));
                    }
                }
                Ok(())
            }
            Waveform::Exp {
                v1,
                v2,
                td1,
                tau1,
                td2,
                tau2,
            } => {
                fin("exp v1", *v1)?;
                fin("exp v2", *v2)?;
                fin("exp delay td1", *td1)?;
                fin("exp delay td2", *td2)?;
                for (w, v) in [
                    ("exp time constant tau1", *tau1),
                    ("exp time constant tau2", *tau2),
                ] {
                    if !(v.is_finite() && v > 0.0) {
                        return Err((w, v));
                    }
                }
                Ok(())
            }
            Waveform::External => Ok(()),
        }
    }
}

fn pwl_eval(p: &[(f64, f64)], repeat_from: Option<f64>, t: f64) -> f64 {
    let (t_last, v_last) = p[p.len() - 1];
    let mut t = t;
    // an instant within a few ulps of the period's end is on it (`t - td` rounds either way)
    let on_end = |t: f64| (t - t_last).abs() <= 4.0 * f64::EPSILON * t_last.abs();
    if t >= t_last || (repeat_from.is_some() && on_end(t)) {
        match repeat_from {
            // as ngspice: a repeat starts at its period's end, so an instant on the jump (within a
            // few ulps, ngspice's `AlmostEqualUlps`) takes the repeated section's first value
            Some(r) if t_last > r => {
                let len = t_last - r;
                let mut m = (t - t_last).max(0.0) % len;
                if len - m <= 4.0 * f64::EPSILON * t.abs() {
                    m = 0.0;
                }
                t = r + m;
            }
            _ => return v_last,
        }
    }
    if t <= p[0].0 {
        return p[0].1;
    }
    // binary search for the segment containing t
    let k = p.partition_point(|&(tk, _)| tk < t);
    if k >= p.len() {
        return v_last;
    }
    let (t1, v1) = p[k - 1];
    let (t2, v2) = p[k];
    if t2 <= t1 {
        return v2;
    }
    v1 + (v2 - v1) * (t - t1) / (t2 - t1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_spice_semantics() {
        let w = Waveform::Sin {
            vo: 1.0,
            va: 2.0,
            freq: 50.0,
            td: 0.01,
            theta: 0.0,
            phase_deg: 30.0,
        };
        assert!((w.eval(0.0) - (1.0 + 2.0 * 0.5)).abs() < 1e-12);
        let t = 0.013;
        let want = 1.0 + 2.0 * (2.0 * PI * 50.0 * 0.003 + PI / 6.0).sin();
        assert!((w.eval(t) - want).abs() < 1e-12);
    }

    #[test]
    fn pulse_shape() {
        let w = Waveform::Pulse {
            v1: 0.0,
            v2: 5.0,
            td: 1.0,
            tr: 1.0,
            tf: 2.0,
            pw: 1.0,
            per: 10.0,
        };
        assert_eq!(w.eval(0.5), 0.0);
        assert!((w.eval(1.5) - 2.5).abs() < 1e-12);
        assert_eq!(w.eval(2.5), 5.0);
        assert!((w.eval(4.0) - 2.5).abs() < 1e-12);
        assert_eq!(w.eval(6.0), 0.0);
        assert!((w.eval(11.5) - 2.5).abs() < 1e-12);
        assert_eq!(w.eval(11.0), 0.0, "a new period starts at td + per");
        // SPICE's defaults for `pulse(0 1)`, TSTEP 0.1, TSTOP 7: tr = tf = 0.1, pw = per = 7;
        // ngspice holds v2 at t = per (its first period has not ended) and wraps after it
        let d = Waveform::Pulse {
            v1: 0.0,
            v2: 1.0,
            td: 0.0,
            tr: 0.1,
            tf: 0.1,
            pw: 7.0,
            per: 7.0,
        };
        assert_eq!(d.eval(7.0), 1.0);
        assert_eq!(d.eval(6.9), 1.0);
        assert!(d.eval(7.05) < 1.0);
    }

    #[test]
    fn corners() {
        let p = Waveform::Pulse {
            v1: 0.0,
            v2: 5.0,
            td: 1.0,
            tr: 1.0,
            tf: 2.0,
            pw: 1.0,
            per: 10.0,
        };
        let mut t = -1.0;
        let mut got = Vec::new();
        while got.len() < 9 {
            t = p.next_corner(t);
            got.push(t);
        }
        assert_eq!(got, [1.0, 2.0, 3.0, 5.0, 11.0, 12.0, 13.0, 15.0, 21.0]);
        let once = Waveform::Pulse {
            v1: 0.0,
            v2: 1.0,
            td: 0.0,
            tr: 0.5,
            tf: 0.5,
            pw: 1.0,
            per: f64::INFINITY,
        };
        assert_eq!(once.next_corner(0.0), 0.5);
        assert_eq!(once.next_corner(2.0), f64::INFINITY);
        // EXP: td1 and td2, where its slope jumps; none when v1 = v2
        let e = Waveform::Exp {
            v1: 1.0,
            v2: 3.0,
            td1: 2.0,
            tau1: 0.5,
            td2: 5.0,
            tau2: 1.0,
        };
        let c: Vec<f64> = [-1.0, 2.0, 4.0, 5.0].map(|t| e.next_corner(t)).into();
        assert_eq!(c, [2.0, 5.0, 5.0, f64::INFINITY]);
        // the value continuous at both corners, ngspice's expressions between
        assert_eq!(e.eval(2.0), 1.0);
        let at5 = 1.0 + 2.0 * (1.0 - (-6.0f64).exp());
        assert_eq!(e.eval(5.0), at5);
        assert!((e.eval(5.0 + 1e-12) - at5).abs() < 1e-11);
        let exp = |v2: f64, tau2: f64| Waveform::Exp {
            v1: 1.0,
            v2,
            td1: 2.0,
            tau1: 0.5,
            td2: 5.0,
            tau2,
        };
        assert_eq!(exp(1.0, 1.0).next_corner(0.0), f64::INFINITY);
        let bad = exp(3.0, 0.0);
        assert_eq!(bad.validate(), Err(("exp time constant tau2", 0.0)));
        let w = Waveform::Pwl {
            points: vec![(0.0, 0.0), (1.0, 1.0), (2.0, 0.0)],
            repeat_from: Some(1.0),
        };
        let mut t = -1.0;
        let mut got = Vec::new();
        while got.len() < 6 {
            t = w.next_corner(t);
            got.push(t);
        }
        // the repeated section 1..2 has its corners at its start and end: 2, 3, 4, ...
        assert_eq!(got, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        let s = Waveform::Sin {
            vo: 0.0,
            va: 1.0,
            freq: 50.0,
            td: 0.02,
            theta: 0.0,
            phase_deg: 0.0,
        };
        assert_eq!(s.next_corner(0.0), 0.02);
        assert_eq!(s.next_corner(0.02), f64::INFINITY);
        assert_eq!(Waveform::Dc(1.0).next_corner(0.0), f64::INFINITY);
    }

    #[test]
    fn pwl_repeat() {
        let w = Waveform::Pwl {
            points: vec![(0.0, 0.0), (1.0, 1.0), (2.0, 0.0)],
            repeat_from: Some(1.0),
        };
        assert!((w.eval(0.5) - 0.5).abs() < 1e-12);
        assert!((w.eval(1.5) - 0.5).abs() < 1e-12);
        // after t=2 the section 1..2 repeats: t=2.25 -> 1.25 -> 0.75
        assert!((w.eval(2.25) - 0.75).abs() < 1e-12);
        // on a period's end the repeat has started (ngspice: the section's first value), also
        // for an instant a few ulps short of it
        assert_eq!(w.eval(2.0), 1.0);
        assert_eq!(w.eval(3.0), 1.0);
        assert_eq!(w.eval(3.0 - f64::EPSILON), 1.0);
        assert_eq!(w.eval(2.0 - 2.0 * f64::EPSILON), 1.0);
        assert!((w.eval(2.999) - 0.001).abs() < 1e-9);
        let once = Waveform::Pwl {
            points: vec![(0.0, 0.0), (1.0, 1.0)],
            repeat_from: None,
        };
        assert_eq!(once.eval(5.0), 1.0);
    }
}
