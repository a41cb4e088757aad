//! SPICE `.meas tran` measurements evaluated while a waveform streams past: every sample is handed
//! to [`Measurer::step`] once, in time order, and each measurement keeps O(1) state (no waveform is
//! stored). The semantics are ngspice's (its manual, chapter `.meas`, and `com_measure2.c`):
//!
//! - `MAX`, `MIN`, `PP`: over the samples with `FROM <= t <= TO` (no interpolation at the edges);
//! - `AVG`: the trapezoidal integral over those samples divided by the time they span;
//! - `INTEG`, `RMS`: the window's edges interpolated linearly, then the integral of `x` (`x^2` for
//!   RMS, whose result is `sqrt(integral / (TO - FROM))`). emt integrates with the trapezoidal
//!   rule; ngspice uses Simpson's rules on runs of equal steps (the same to O(h^2));
//! - crossings of `VAL`: a sample below `VAL` followed by one at or above it is a rise, one at or
//!   above followed by one at or below is a fall; the crossing time is interpolated linearly
//!   between the two samples. `RISE=n`, `FALL=n`, `CROSS=n` (either kind) count from `TD`
//!   (and `FROM`); `LAST` takes the last one; none given means the first crossing of either kind;
//! - `FIND x AT=t`: `x` interpolated linearly at `t`; `FIND x WHEN ...`: `x` interpolated at the
//!   crossing time; `WHEN ...`: the crossing time; `TRIG ... TARG ...`: the target's time minus the
//!   trigger's (each found on its own, from the start or its `TD`).
//!
//! Pure numerics, no I/O: the caller parses the netlist and prints the results.

/// What a statistic measures over its window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stat {
    /// The largest sample.
    Max,
    /// The smallest sample.
    Min,
    /// The largest minus the smallest sample.
    Pp,
    /// Time-weighted average (trapezoidal integral / time spanned).
    Avg,
    /// Root of the time-weighted mean of the square.
    Rms,
    /// Trapezoidal integral.
    Integ,
    /// The time of the largest sample (ngspice's `MAX_AT`; the first one if it repeats).
    MaxAt,
    /// The time of the smallest sample (`MIN_AT`).
    MinAt,
}

impl Stat {
    /// The SPICE keyword.
    pub fn keyword(self) -> &'static str {
        match self {
            Stat::Max => "MAX",
            Stat::Min => "MIN",
            Stat::Pp => "PP",
            Stat::Avg => "AVG",
            Stat::Rms => "RMS",
            Stat::Integ => "INTEG",
            Stat::MaxAt => "MAX_AT",
            Stat::MinAt => "MIN_AT",
        }
    }
}

/// Which crossings count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edge {
    /// Rising crossings (`RISE=`).
    Rise,
    /// Falling crossings (`FALL=`).
    Fall,
    /// Either (`CROSS=`, or nothing given).
    Cross,
}

/// Which crossing of the counted kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Nth {
    /// The n-th (from 1).
    N(u32),
    /// The last one before the end of the window (`LAST`).
    Last,
}

/// A crossing condition `signal = val` (`WHEN`, `TRIG`, `TARG`).
#[derive(Clone, Debug, PartialEq)]
pub struct Cond<S> {
    /// The signal.
    pub signal: S,
    /// The level crossed.
    pub val: f64,
    /// Which crossings count.
    pub edge: Edge,
    /// Which of them.
    pub nth: Nth,
    /// Samples before this time are ignored (`TD=`, `FROM=`), s.
    pub from: f64,
    /// Samples after this time are ignored (`TO=`), s.
    pub to: Option<f64>,
}

/// A trigger or target: a time, or a crossing.
#[derive(Clone, Debug, PartialEq)]
pub enum Trig<S> {
    /// `AT=t`.
    At(f64),
    /// `signal VAL=v [TD=] [RISE|FALL|CROSS=n]`.
    When(Cond<S>),
}

/// What a measurement computes; `S` names a signal (a probe while parsing, a column index here).
#[derive(Clone, Debug, PartialEq)]
pub enum Kind<S> {
    /// `MAX|MIN|PP|AVG|RMS|INTEG signal [FROM=] [TO=]`.
    Stat {
        /// Which statistic.
        stat: Stat,
        /// The signal.
        signal: S,
        /// Window start, s.
        from: f64,
        /// Window end, s (`None`: the end of the run).
        to: Option<f64>,
    },
    /// `FIND signal AT=t`.
    FindAt {
        /// The signal.
        signal: S,
        /// The time, s.
        at: f64,
    },
    /// `FIND signal WHEN cond`.
    FindWhen {
        /// The signal read.
        signal: S,
        /// When.
        when: Cond<S>,
    },
    /// `WHEN cond`: the time of the crossing.
    When(Cond<S>),
    /// `TRIG ... TARG ...`: the target's time minus the trigger's.
    TrigTarg {
        /// The trigger.
        trig: Trig<S>,
        /// The target.
        targ: Trig<S>,
    },
}

impl<S> Kind<S> {
    /// The same measurement with each signal mapped by `f`.
    pub fn map<T>(&self, f: &mut impl FnMut(&S) -> T) -> Kind<T> {
        let cond = |c: &Cond<S>, f: &mut dyn FnMut(&S) -> T| Cond {
            signal: f(&c.signal),
            val: c.val,
            edge: c.edge,
            nth: c.nth,
            from: c.from,
            to: c.to,
        };
        let trig = |t: &Trig<S>, f: &mut dyn FnMut(&S) -> T| match t {
            Trig::At(a) => Trig::At(*a),
            Trig::When(c) => Trig::When(cond(c, f)),
        };
        match self {
            Kind::Stat {
                stat,
                signal,
                from,
                to,
            } => Kind::Stat {
                stat: *stat,
                signal: f(signal),
                from: *from,
                to: *to,
            },
            Kind::FindAt { signal, at } => Kind::FindAt {
                signal: f(signal),
                at: *at,
            },
            Kind::FindWhen { signal, when } => Kind::FindWhen {
                signal: f(signal),
                when: cond(when, f),
            },
            Kind::When(c) => Kind::When(cond(c, f)),
            Kind::TrigTarg { trig: a, targ: b } => Kind::TrigTarg {
                trig: trig(a, f),
                targ: trig(b, f),
            },
        }
    }

    /// Every signal the measurement reads.
    pub fn signals(&self) -> Vec<&S> {
        fn cond<S>(t: &Trig<S>) -> Option<&S> {
            match t {
                Trig::When(c) => Some(&c.signal),
                Trig::At(_) => None,
            }
        }
        let mut out = Vec::new();
        match self {
            Kind::Stat { signal, .. } | Kind::FindAt { signal, .. } => out.push(signal),
            Kind::FindWhen { signal, when } => {
                out.push(signal);
                out.push(&when.signal);
            }
            Kind::When(c) => out.push(&c.signal),
            Kind::TrigTarg { trig, targ } => {
                out.extend(cond(trig));
                out.extend(cond(targ));
            }
        }
        out
    }
}

/// The streaming state of one crossing condition.
#[derive(Clone, Debug)]
struct Crossing {
    cond: Cond<usize>,
    /// The previous sample in the window (t, value).
    prev: Option<(f64, f64)>,
    /// Whether the signal is at or above `val` (after the first sample in the window).
    above: bool,
    /// Crossings counted: rises, falls, either.
    rises: u32,
    falls: u32,
    crosses: u32,
    /// The found crossing: time and the fraction between the previous sample and this one.
    found: Option<(f64, f64)>,
    /// No more samples can change the result.
    done: bool,
}

impl Crossing {
    fn new(cond: Cond<usize>) -> Self {
        Crossing {
            cond,
            prev: None,
            above: false,
            rises: 0,
            falls: 0,
            crosses: 0,
            found: None,
            done: false,
        }
    }

    /// Feed a sample; `Some(fraction)` when it completes a crossing that is the (current) answer:
    /// the crossing lies at `prev.t + fraction * (t - prev.t)`.
    fn step(&mut self, t: f64, values: &[f64]) -> Option<f64> {
        if self.done || t < self.cond.from {
            return None;
        }
        if self.cond.to.is_some_and(|to| t > to) {
            self.done = true;
            return None;
        }
        let v = values[self.cond.signal];
        let val = self.cond.val;
        let Some((pt, pv)) = self.prev.replace((t, v)) else {
            self.above = v >= val;
            return None;
        };
        let edge = if !self.above && v >= val {
            self.above = true;
            self.rises += 1;
            Edge::Rise
        } else if self.above && v <= val {
            self.above = false;
            self.falls += 1;
            Edge::Fall
        } else {
            return None;
        };
        self.crosses += 1;
        let wanted = match self.cond.edge {
            Edge::Cross => true,
            e => e == edge,
        };
        if !wanted {
            return None;
        }
        let count = match self.cond.edge {
            Edge::Rise => self.rises,
            Edge::Fall => self.falls,
            Edge::Cross => self.crosses,
        };
        let hit = match self.cond.nth {
            Nth::N(n) => {
                if count == n {
                    self.done = true;
                    true
                } else {
                    false
                }
            }
            Nth::Last => true,
        };
        if !hit {
            return None;
        }
        let frac = if v == pv { 1.0 } else { (val - pv) / (v - pv) };
        let frac = frac.clamp(0.0, 1.0);
        self.found = Some((pt + frac * (t - pt), frac));
        Some(frac)
    }

    /// Why there is no result.
    fn why_not(&self, label: &str) -> String {
        let c = &self.cond;
        let which = match (c.edge, c.nth) {
            (Edge::Rise, Nth::N(n)) => format!("rising crossing {n} of"),
            (Edge::Fall, Nth::N(n)) => format!("falling crossing {n} of"),
            (Edge::Cross, Nth::N(n)) => format!("crossing {n} of"),
            (Edge::Rise, Nth::Last) => "a rising crossing of".into(),
            (Edge::Fall, Nth::Last) => "a falling crossing of".into(),
            (Edge::Cross, Nth::Last) => "a crossing of".into(),
        };
        format!(
            "{label} has no {which} {} (it rose {} and fell {} times through it)",
            c.val, self.rises, self.falls
        )
    }
}

/// The streaming state of a statistic.
#[derive(Clone, Debug)]
struct StatState {
    stat: Stat,
    signal: usize,
    from: f64,
    to: Option<f64>,
    /// The last sample seen (in the window or before it), for the edge interpolation.
    prev: Option<(f64, f64)>,
    /// The first time in the window.
    start: Option<f64>,
    /// The last time in the window.
    end: f64,
    max: f64,
    min: f64,
    /// The times of `max` and `min`.
    max_t: f64,
    min_t: f64,
    /// Integral of x (x^2 for RMS) so far.
    sum: f64,
    done: bool,
}

impl StatState {
    fn step(&mut self, t: f64, values: &[f64]) {
        if self.done {
            return;
        }
        let v = values[self.signal];
        let prev = self.prev.replace((t, v));
        if t < self.from {
            return;
        }
        let sq = |x: f64| if self.stat == Stat::Rms { x * x } else { x };
        let interp = |at: f64| match prev {
            Some((pt, pv)) if t > pt => pv + (v - pv) * (at - pt) / (t - pt),
            _ => v,
        };
        let edges = matches!(self.stat, Stat::Rms | Stat::Integ);
        if let Some(to) = self.to.filter(|&to| t > to) {
            self.done = true;
            if edges && self.start.is_some() {
                let (pt, pv) = prev.unwrap_or((t, v));
                let y = interp(to);
                self.sum += 0.5 * (sq(pv) + sq(y)) * (to - pt);
                self.end = to;
            }
            return;
        }
        match self.start {
            None => {
                // the first sample in the window: start at FROM exactly (interpolated) for the integrals
                let (t0, y0) = match prev {
                    Some((pt, _))
                        if edges && self.from > 0.0 && pt < self.from && t > self.from =>
                    {
                        (self.from, interp(self.from))
                    }
                    _ => (t, v),
                };
                self.start = Some(t0);
                self.max = v;
                self.min = v;
                self.max_t = t;
                self.min_t = t;
                if t0 < t {
                    self.sum += 0.5 * (sq(y0) + sq(v)) * (t - t0);
                }
            }
            Some(_) => {
                let (pt, pv) = prev.unwrap_or((t, v));
                self.sum += 0.5 * (sq(pv) + sq(v)) * (t - pt);
                if v > self.max {
                    self.max_t = t;
                }
                if v < self.min {
                    self.min_t = t;
                }
                self.max = self.max.max(v);
                self.min = self.min.min(v);
            }
        }
        self.end = t;
    }

    fn result(&self) -> Result<f64, String> {
        let Some(start) = self.start else {
            return Err(match self.to {
                Some(to) => format!("no sample between FROM={} and TO={to} s", self.from),
                None => format!("no sample after FROM={} s", self.from),
            });
        };
        let span = self.end - start;
        match self.stat {
            Stat::Max => Ok(self.max),
            Stat::Min => Ok(self.min),
            Stat::Pp => Ok(self.max - self.min),
            Stat::Integ => Ok(self.sum),
            Stat::MaxAt => Ok(self.max_t),
            Stat::MinAt => Ok(self.min_t),
            Stat::Avg | Stat::Rms if span <= 0.0 => Err(format!(
                "the window holds one sample (at {start} s): no time to average over"
            )),
            Stat::Avg => Ok(self.sum / span),
            Stat::Rms => Ok((self.sum / span).sqrt()),
        }
    }
}

/// One measurement's state.
#[derive(Clone, Debug)]
enum State {
    Stat(StatState),
    FindAt {
        signal: usize,
        at: f64,
        prev: Option<(f64, f64)>,
        value: Option<f64>,
    },
    FindWhen {
        signal: usize,
        when: Crossing,
        /// The read signal's previous and current values.
        prev: f64,
        value: Option<f64>,
    },
    When(Crossing),
    TrigTarg {
        trig: Box<TrigState>,
        targ: Box<TrigState>,
    },
}

/// A trigger or target's state.
#[derive(Clone, Debug)]
enum TrigState {
    At(f64),
    When(Crossing),
}

impl TrigState {
    fn new(t: &Trig<usize>) -> Self {
        match t {
            Trig::At(a) => TrigState::At(*a),
            Trig::When(c) => TrigState::When(Crossing::new(c.clone())),
        }
    }
    fn step(&mut self, t: f64, values: &[f64]) {
        if let TrigState::When(c) = self {
            c.step(t, values);
        }
    }
    fn time(&self, label: &str) -> Result<f64, String> {
        match self {
            TrigState::At(a) => Ok(*a),
            TrigState::When(c) => c.found.map(|f| f.0).ok_or_else(|| c.why_not(label)),
        }
    }
}

/// Measurements evaluated on a streamed waveform (see the module documentation).
#[derive(Clone, Debug)]
pub struct Measurer {
    states: Vec<State>,
    /// Labels of the signals (for the reasons of failed measurements).
    labels: Vec<String>,
}

impl Measurer {
    /// Measurements `kinds` of the columns whose labels are `labels` (signal `i` is `values[i]`).
    pub fn new(kinds: &[Kind<usize>], labels: Vec<String>) -> Self {
        let states = kinds
            .iter()
            .map(|k| match k {
                Kind::Stat {
                    stat,
                    signal,
                    from,
                    to,
                } => State::Stat(StatState {
                    stat: *stat,
                    signal: *signal,
                    from: *from,
                    to: *to,
                    prev: None,
                    start: None,
                    end: 0.0,
                    max: f64::NAN,
                    min: f64::NAN,
                    max_t: f64::NAN,
                    min_t: f64::NAN,
                    sum: 0.0,
                    done: false,
                }),
                Kind::FindAt { signal, at } => State::FindAt {
                    signal: *signal,
                    at: *at,
                    prev: None,
                    value: None,
                },
                Kind::FindWhen { signal, when } => State::FindWhen {
                    signal: *signal,
                    when: Crossing::new(when.clone()),
                    prev: f64::NAN,
                    value: None,
                },
                Kind::When(c) => State::When(Crossing::new(c.clone())),
                Kind::TrigTarg { trig, targ } => State::TrigTarg {
                    trig: Box::new(TrigState::new(trig)),
                    targ: Box::new(TrigState::new(targ)),
                },
            })
            .collect();
        Measurer { states, labels }
    }

    /// Feed one sample: time `t` (increasing from call to call) and every signal's value.
    pub fn step(&mut self, t: f64, values: &[f64]) {
        for s in &mut self.states {
            match s {
                State::Stat(st) => st.step(t, values),
                State::FindAt {
                    signal,
                    at,
                    prev,
                    value,
                } => {
                    let v = values[*signal];
                    if value.is_none() && t >= *at {
                        *value = Some(match *prev {
                            Some((pt, pv)) if t > pt && pt <= *at => {
                                pv + (v - pv) * (*at - pt) / (t - pt)
                            }
                            _ => v,
                        });
                    }
                    *prev = Some((t, v));
                }
                State::FindWhen {
                    signal,
                    when,
                    prev,
                    value,
                } => {
                    let v = values[*signal];
                    if let Some(frac) = when.step(t, values) {
                        let p = if prev.is_nan() { v } else { *prev };
                        *value = Some(p + frac * (v - p));
                    }
                    *prev = v;
                }
                State::When(c) => {
                    c.step(t, values);
                }
                State::TrigTarg { trig, targ } => {
                    trig.step(t, values);
                    targ.step(t, values);
                }
            }
        }
    }

    /// The results in the order of the measurements: the value, or why there is none.
    pub fn results(&self) -> Vec<Result<f64, String>> {
        let label = |c: &Crossing| self.labels.get(c.cond.signal).cloned().unwrap_or_default();
        self.states
            .iter()
            .map(|s| match s {
                State::Stat(st) => st.result(),
                State::FindAt { at, value, .. } => {
                    value.ok_or_else(|| format!("the run ended before AT={at} s"))
                }
                State::FindWhen { when, value, .. } => {
                    value.ok_or_else(|| when.why_not(&label(when)))
                }
                State::When(c) => c.found.map(|f| f.0).ok_or_else(|| c.why_not(&label(c))),
                State::TrigTarg { trig, targ } => {
                    let name = |x: &TrigState| match x {
                        TrigState::When(c) => label(c),
                        TrigState::At(_) => String::new(),
                    };
                    let a = trig.time(&name(trig)).map_err(|e| format!("TRIG: {e}"))?;
                    let b = targ.time(&name(targ)).map_err(|e| format!("TARG: {e}"))?;
                    Ok(b - a)
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests;
