//! Switches, diodes and IGBTs: two-state conductances (struct-of-arrays over all devices), their
//! compile step, the switching-state key, event detection (crossings between two solutions),
//! due commands and state changes. Does not factorise: the engine looks the key up.

use super::ElemRef;
use crate::circuit::ElementKind;
use crate::sim::compile::stamps::Stamper;
use crate::{NodeId, VSwitchModel};

/// What makes a device change state.
#[derive(Debug, Clone)]
pub(crate) enum SwKind {
    /// A breaker toggling at given times (optionally opening at the next current zero).
    Time {
        /// Toggle times, s.
        times: Vec<f64>,
        /// Next entry of `times`.
        next: usize,
        /// Open only at a current zero after the toggle time.
        at_zero: bool,
    },
    /// A voltage-controlled switch with hysteresis.
    VSwitch {
        /// Control voltage positive node (MNA index).
        cp: u32,
        /// Control voltage negative node (MNA index).
        cn: u32,
        /// Turn-on threshold, V.
        von: f64,
        /// Turn-off threshold, V.
        voff: f64,
    },
    /// A gate-controlled switch (or an IGBT): the pending command (state, time in s).
    Gate {
        /// The command not yet applied.
        pending: Option<(bool, f64)>,
    },
    /// A diode: on while forward-biased, off when its current reverses.
    Diode,
}

/// A diode's event-search data: device index, terminals (a -> b, MNA indices), forward voltage (V) and
/// on-conductance (S), copies of the device arrays.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DiodeChk {
    /// Device index.
    k: u32,
    /// Anode (MNA index).
    a: u32,
    /// Cathode (MNA index).
    b: u32,
    /// Forward voltage, V.
    vf: f64,
    /// On-conductance, S.
    gon: f64,
}

/// All switching devices, struct-of-arrays, one entry per device a -> b (an IGBT/diode pair is two).
#[derive(Debug, Clone, Default)]
pub(crate) struct Switches {
    /// Terminal a (MNA index).
    pub a: Vec<u32>,
    /// Terminal b (MNA index).
    pub b: Vec<u32>,
    /// On-conductance, S.
    pub gon: Vec<f64>,
    /// Off-conductance, S.
    pub goff: Vec<f64>,
    /// Forward voltage while on, V (diodes; 0 for the others).
    pub vf: Vec<f64>,
    /// Conducting now.
    pub on: Vec<bool>,
    /// What changes the state.
    pub kind: Vec<SwKind>,
    /// The circuit element of each device.
    pub owner: Vec<u32>,
    /// Per device, the value slots of its conductance stamp with their signs.
    pub slots: Vec<Vec<(usize, f64)>>,
    /// The switching state as bits (`on`), the factorisation cache's key.
    pub key: Vec<u64>,
    /// Event fractions of the devices in `ev` after the last [`Switches::find_events`].
    alpha: Vec<f64>,
    /// Devices with a finite event fraction after the last [`Switches::find_events`].
    ev: Vec<u32>,
    /// The diodes with their (constant) terminals and parameters side by side, read together on
    /// every step (devices by kind: event detection does not dispatch per device).
    diodes: Vec<DiodeChk>,
    /// The gate-controlled devices.
    gates: Vec<u32>,
    /// The other devices (breakers, voltage-controlled switches).
    others: Vec<u32>,
    /// False only when no gate has a pending command (set by `set_gate`, cleared by the event scan
    /// when it finds none), so that the scan skips the gates on most steps.
    pub gates_pending: bool,
    /// Lower bound of the earliest pending gate command or breaker time (s); `apply_due` scans the
    /// devices only once the time reaches it.
    pub next_due: f64,
    /// Devices with a forward voltage (an injection while on).
    pub vf_list: Vec<u32>,
    /// Per device with an event after the last [`Switches::find_events`]: how far its present state
    /// is from agreeing with the new solution (relative, see [`violation`]).
    viol: Vec<f64>,
    /// Per device, the violation of the state it left at its last change (see
    /// [`Switches::record_left`]).
    left: Vec<f64>,
    /// The switching key before the application before the last one, and before the last one (see
    /// [`Switches::cycled`]).
    key0: Vec<u64>,
    /// See `key0`.
    key1: Vec<u64>,
    /// Devices held in their state for the rest of the grid step (a resolved cycle): their events
    /// are not searched.
    held: Vec<bool>,
    /// The devices with `held` set.
    held_list: Vec<u32>,
}

/// The largest relative violation of a device state (see [`violation`]) that still counts as
/// agreeing with its current or voltage when devices cycle between two switching states at one
/// instant: both states then sit on the boundary within rounding, and the better one is kept.
pub(crate) const CYCLE_TOL: f64 = 1e-6;

/// How far a device state is from agreeing with the solution: the amount `d` (V, a diode's voltage
/// beyond its forward voltage in the wrong direction, or a switch's control beyond its threshold;
/// for an on diode its current over its on-conductance) relative to `1 V + |va| + |vb|`, the
/// terminal (or control) voltages.
#[inline]
fn violation(d: f64, va: f64, vb: f64) -> f64 {
    d.max(0.0) / (1.0 + va.abs() + vb.abs())
}

/// Whether a voltage-controlled switch (`on`, thresholds `(von, voff)`) changes state when its
/// control moves from `q0` to `q1` over a solve: the fraction of the solve at which it crosses
/// (linear in between) and how far `q1` is beyond the threshold. Without hysteresis (ngspice
/// 39's `SWvHysteresis > 0` is false, its SW and CSW loads) a control arriving exactly at the
/// threshold from beyond it changes the state (on -> off from above, off -> on from below) and
/// one that stays there keeps it, as a 0/1 gate on `vt=0` does.
#[inline]
pub(crate) fn vswitch_crossing(
    on: bool,
    (von, voff): (f64, f64),
    q0: f64,
    q1: f64,
) -> Option<(f64, f64)> {
    let th = if on { voff } else { von };
    let (d0, d1) = (q0 - th, q1 - th);
    let exact = von == voff && d1 == 0.0 && if on { d0 > 0.0 } else { d0 < 0.0 };
    let crossed = exact || if on { d1 < 0.0 } else { d1 > 0.0 };
    if !crossed {
        return None;
    }
    let a = if (on && d0 <= 0.0) || (!on && d0 >= 0.0) {
        0.0
    } else {
        d0 / (d0 - d1)
    };
    Some((a, if on { -d1 } else { d1 }))
}

/// A voltage-controlled switch's event of the last search ([`Switches::vswitch_event`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct VSwitchEvent {
    /// The event fraction of the solve.
    pub alpha: f64,
    /// The switch's state.
    pub on: bool,
    /// Its thresholds `(von, voff)`, V.
    pub th: (f64, f64),
    /// Its control pair (MNA indices).
    pub ctrl: (usize, usize),
}

impl Switches {
    /// Number of devices.
    pub(crate) fn len(&self) -> usize {
        self.a.len()
    }

    /// Whether there are no devices.
    pub(crate) fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// Add a device of element `owner` between `a` and `b` with on/off resistances (ohm), forward
    /// voltage (V) and initial state; returns its index.
    fn push(
        &mut self,
        owner: usize,
        (a, b): (u32, u32),
        (ron, roff, vf): (f64, f64, f64),
        on: bool,
        kind: SwKind,
    ) -> u32 {
        let k = self.a.len() as u32;
        self.a.push(a);
        self.b.push(b);
        self.gon.push(1.0 / ron);
        self.goff.push(1.0 / roff);
        self.vf.push(vf);
        self.on.push(on);
        self.kind.push(kind);
        self.owner.push(owner as u32);
        k
    }

    /// A threshold switch of element `ei` between `a` and `b` whose control is `x[cp] - x[cn]`
    /// (a current-controlled switch: `cp` its source's branch current, `cn` ground).
    pub(crate) fn push_controlled(
        &mut self,
        ei: usize,
        ab: (u32, u32),
        sm: &VSwitchModel,
        on: bool,
        (cp, cn): (u32, u32),
    ) -> u32 {
        let kind = SwKind::VSwitch {
            cp,
            cn,
            von: sm.vt + sm.vh,
            voff: sm.vt - sm.vh,
        };
        self.push(ei, ab, (sm.ron, sm.roff, 0.0), on, kind)
    }

    /// Compile switching element `ei` (a switch, diode or IGBT/diode pair; `None` for other kinds),
    /// node indices by `m`.
    pub(crate) fn compile(
        &mut self,
        ei: usize,
        kind: &ElementKind,
        m: impl Fn(NodeId) -> u32,
    ) -> Option<ElemRef> {
        let r = match kind {
            ElementKind::TimeSwitch {
                a,
                b,
                m: sm,
                initially_closed,
                toggle_times,
                open_at_current_zero,
            } => ElemRef::Switch(self.push(
                ei,
                (m(*a), m(*b)),
                (sm.ron, sm.roff, 0.0),
                *initially_closed,
                SwKind::Time {
                    times: toggle_times.clone(),
                    next: 0,
                    at_zero: *open_at_current_zero,
                },
            )),
            ElementKind::VoltageSwitch {
                a,
                b,
                ctrl_pos,
                ctrl_neg,
                m: sm,
                initially_on,
            } => ElemRef::Switch(self.push(
                ei,
                (m(*a), m(*b)),
                (sm.ron, sm.roff, 0.0),
                *initially_on,
                SwKind::VSwitch {
                    cp: m(*ctrl_pos),
                    cn: m(*ctrl_neg),
                    von: sm.vt + sm.vh,
                    voff: sm.vt - sm.vh,
                },
            )),
            ElementKind::GateSwitch { a, b, m: sm } => ElemRef::Switch(self.push(
                ei,
                (m(*a), m(*b)),
                (sm.ron, sm.roff, 0.0),
                false,
                SwKind::Gate { pending: None },
            )),
            ElementKind::Diode {
                anode,
                cathode,
                m: dm,
            } => ElemRef::Switch(self.push(
                ei,
                (m(*anode), m(*cathode)),
                (dm.ron, dm.roff, dm.vf),
                false,
                SwKind::Diode,
            )),
            ElementKind::IgbtDiode {
                collector,
                emitter,
                sw,
                d,
            } => {
                let (c, e) = (m(*collector), m(*emitter));
                let s = self.push(
                    ei,
                    (c, e),
                    (sw.ron, sw.roff, 0.0),
                    false,
                    SwKind::Gate { pending: None },
                );
                let d = self.push(ei, (e, c), (d.ron, d.roff, d.vf), false, SwKind::Diode);
                ElemRef::Igbt { sw: s, d }
            }
            _ => return None,
        };
        Some(r)
    }

    /// After all devices are compiled: their conductance slots, the key, the per-kind lists.
    pub(crate) fn finish(&mut self, st: &mut Stamper) {
        let nsw = self.len();
        self.slots = (0..nsw)
            .map(|k| st.conductance_slots(self.a[k], self.b[k]))
            .collect();
        self.key = vec![0; nsw.div_ceil(64).max(1)];
        self.vf_list = (0..nsw as u32)
            .filter(|&k| self.vf[k as usize] != 0.0)
            .collect();
        self.alpha = vec![f64::INFINITY; nsw];
        self.diodes = (0..nsw)
            .filter(|&k| matches!(self.kind[k], SwKind::Diode))
            .map(|k| DiodeChk {
                k: k as u32,
                a: self.a[k],
                b: self.b[k],
                vf: self.vf[k],
                gon: self.gon[k],
            })
            .collect();
        self.gates = (0..nsw as u32)
            .filter(|&k| matches!(self.kind[k as usize], SwKind::Gate { .. }))
            .collect();
        self.gates_pending = false;
        self.others = (0..nsw as u32)
            .filter(|&k| !matches!(self.kind[k as usize], SwKind::Diode | SwKind::Gate { .. }))
            .collect();
        self.ev = Vec::with_capacity(nsw);
        self.viol = vec![0.0; nsw];
        self.left = vec![0.0; nsw];
        self.key0 = vec![u64::MAX; self.key.len()];
        self.key1 = vec![u64::MAX; self.key.len()];
        self.held = vec![false; nsw];
        self.held_list = Vec::with_capacity(nsw);
        self.next_due = f64::NEG_INFINITY;
        for k in 0..nsw {
            self.set_key_bit(k);
        }
    }

    /// The conductance of device `k` in its present state, S.
    #[inline]
    pub(crate) fn conductance(&self, k: usize) -> f64 {
        if self.on[k] {
            self.gon[k]
        } else {
            self.goff[k]
        }
    }

    /// Add the conductances of the present states to the matrix values `vals`.
    pub(crate) fn stamp_values(&self, vals: &mut [f64]) {
        for k in 0..self.len() {
            let g = self.conductance(k);
            for &(sl, sign) in &self.slots[k] {
                vals[sl] += sign * g;
            }
        }
    }

    /// The forward-voltage injections of the conducting diodes.
    #[inline]
    pub(crate) fn inject_vf(&self, inj: &mut [f64]) {
        for &k in &self.vf_list {
            let k = k as usize;
            if self.on[k] {
                let i = self.gon[k] * self.vf[k];
                inj[self.a[k] as usize] += i;
                inj[self.b[k] as usize] -= i;
            }
        }
    }

    /// Current a -> b of device `k` at node voltages `x`, A.
    #[inline]
    pub(crate) fn current(&self, x: &[f64], k: usize) -> f64 {
        let v = x[self.a[k] as usize] - x[self.b[k] as usize];
        if self.on[k] {
            self.gon[k] * (v - self.vf[k])
        } else {
            self.goff[k] * v
        }
    }

    fn set_key_bit(&mut self, k: usize) {
        let (w, b) = (k / 64, k % 64);
        if self.on[k] {
            self.key[w] |= 1 << b;
        } else {
            self.key[w] &= !(1 << b);
        }
    }

    /// Set device `k`'s state before the first step (the DC operating-point start).
    pub(crate) fn set_state(&mut self, k: usize, on: bool) {
        self.toggle(k, on);
    }

    fn toggle(&mut self, k: usize, on: bool) -> bool {
        if self.on[k] == on {
            return false;
        }
        self.on[k] = on;
        self.set_key_bit(k);
        true
    }

    /// Earliest state-change fraction in (t_cur, t_cur + h] between the solutions `x0` (at t_cur)
    /// and `x1`; the devices with a finite fraction go to `ev`, their fractions to `alpha`. Without
    /// `interpolation` every change acts at the end of the step.
    #[inline]
    pub(crate) fn find_events(
        &mut self,
        (x0, x1): (&[f64], &[f64]),
        t_cur: f64,
        h: f64,
        interpolation: bool,
    ) -> f64 {
        let mut amin = f64::INFINITY;
        self.ev.clear();
        let held = (!self.held_list.is_empty()).then_some(&self.held[..]);
        let mut push = |(alpha, viol): (&mut [f64], &mut [f64]),
                        ev: &mut Vec<u32>,
                        k: u32,
                        mut a: f64,
                        v: f64| {
            viol[k as usize] = v;
            if !interpolation {
                // without interpolation every change acts at the end of the step
                a = if a <= 1.0 { 1.0 } else { a };
            }
            alpha[k as usize] = a;
            ev.push(k);
            if a < amin {
                amin = a;
            }
        };
        for d in &self.diodes {
            let k = d.k;
            if held.is_some_and(|h| h[k as usize]) {
                continue;
            }
            let (sa, sb) = (d.a as usize, d.b as usize);
            let (v0, v1) = (x0[sa] - x0[sb], x1[sa] - x1[sb]);
            let vf = d.vf;
            if self.on[k as usize] {
                let g = d.gon;
                let (i0, i1) = (g * (v0 - vf), g * (v1 - vf));
                if i1 < 0.0 {
                    let a = if i0 <= 0.0 { 0.0 } else { i0 / (i0 - i1) };
                    let v = violation(vf - v1, x1[sa], x1[sb]);
                    push((&mut self.alpha, &mut self.viol), &mut self.ev, k, a, v);
                }
            } else {
                let (q0, q1) = (v0 - vf, v1 - vf);
                if q1 > 0.0 {
                    let a = if q0 >= 0.0 { 0.0 } else { q0 / (q0 - q1) };
                    let v = violation(q1, x1[sa], x1[sb]);
                    push((&mut self.alpha, &mut self.viol), &mut self.ev, k, a, v);
                }
            }
        }
        if self.gates_pending {
            let mut any = false;
            for &k in &self.gates {
                if let SwKind::Gate {
                    pending: Some((_, te)),
                } = &self.kind[k as usize]
                {
                    any = true;
                    let a = ((te - t_cur) / h).max(0.0);
                    push((&mut self.alpha, &mut self.viol), &mut self.ev, k, a, 0.0);
                }
            }
            self.gates_pending = any;
        }
        for &k in &self.others {
            let ku = k as usize;
            if held.is_some_and(|h| h[ku]) {
                continue;
            }
            let mut a = f64::INFINITY;
            let mut v = 0.0;
            let on = self.on[ku];
            match &self.kind[ku] {
                SwKind::VSwitch { cp, cn, von, voff } => {
                    let q0 = x0[*cp as usize] - x0[*cn as usize];
                    let q1 = x1[*cp as usize] - x1[*cn as usize];
                    if let Some((af, d)) = vswitch_crossing(on, (*von, *voff), q0, q1) {
                        let (c0, c1) = (x1[*cp as usize], x1[*cn as usize]);
                        v = violation(d, c0, c1);
                        a = af;
                    }
                }
                SwKind::Time {
                    times,
                    next,
                    at_zero,
                } => {
                    if let Some(&tt) = times.get(*next) {
                        if on && *at_zero {
                            if tt <= t_cur + h {
                                let (i0, i1) = (self.current(x0, ku), self.current(x1, ku));
                                if i0 == 0.0 || i0 * i1 <= 0.0 {
                                    let az = if i0 == 0.0 { 0.0 } else { i0 / (i0 - i1) };
                                    let ta = ((tt - t_cur) / h).max(0.0);
                                    if az >= ta - 1e-12 {
                                        a = az;
                                    }
                                }
                            }
                        } else {
                            a = ((tt - t_cur) / h).max(0.0);
                        }
                    }
                }
                SwKind::Diode | SwKind::Gate { .. } => {}
            }
            if a.is_finite() {
                push((&mut self.alpha, &mut self.viol), &mut self.ev, k, a, v);
            }
        }
        amin
    }

    /// The event fraction of voltage-controlled switch `k` found by the last
    /// [`Switches::find_events`], with its state, thresholds `(von, voff)` and control pair (MNA
    /// indices) (`None` when it has no event or is no voltage-controlled switch).
    pub(crate) fn vswitch_event(&self, k: usize) -> Option<VSwitchEvent> {
        let SwKind::VSwitch { cp, cn, von, voff } = self.kind[k] else {
            return None;
        };
        let a = self.alpha[k];
        (self.ev.contains(&(k as u32)) && a.is_finite()).then_some(VSwitchEvent {
            alpha: a,
            on: self.on[k],
            th: (von, voff),
            ctrl: (cp as usize, cn as usize),
        })
    }

    /// Move the event of device `k` (one of the last search's) to fraction `a`; returns the
    /// earliest event fraction of the search after the change.
    pub(crate) fn move_event(&mut self, k: usize, a: f64) -> f64 {
        self.alpha[k] = a;
        self.ev
            .iter()
            .map(|&e| self.alpha[e as usize])
            .fold(f64::INFINITY, f64::min)
    }

    /// Hold device `k` in its state for the rest of the grid step (its events are not searched).
    pub(crate) fn hold(&mut self, k: usize) {
        if !self.held[k] {
            self.held[k] = true;
            self.held_list.push(k as u32);
        }
    }

    /// Apply the changes of all devices in `ev` whose event fraction is within `amax`; returns whether
    /// the switching state changed and the last (highest-numbered) device changed.
    pub(crate) fn apply_events(&mut self, amax: f64) -> (bool, usize) {
        let mut changed = false;
        let mut last = usize::MAX;
        for i in 0..self.ev.len() {
            let k = self.ev[i] as usize;
            if self.alpha[k] > amax {
                continue;
            }
            let on = self.on[k];
            let new_on = match &mut self.kind[k] {
                SwKind::Diode | SwKind::VSwitch { .. } => !on,
                SwKind::Gate { pending } => {
                    let s = pending.map(|p| p.0).unwrap_or(on);
                    *pending = None;
                    self.next_due = f64::NEG_INFINITY;
                    s
                }
                SwKind::Time { next, .. } => {
                    *next += 1;
                    self.next_due = f64::NEG_INFINITY;
                    !on
                }
            };
            if self.toggle(k, new_on) {
                changed = true;
                if last == usize::MAX || k > last {
                    last = k;
                }
            }
        }
        (changed, last)
    }

    /// Before [`Switches::apply_events`]: remember the switching states of the last two
    /// applications (for [`Switches::cycled`]).
    #[inline]
    pub(crate) fn begin_apply(&mut self) {
        std::mem::swap(&mut self.key0, &mut self.key1);
        self.key1.copy_from_slice(&self.key);
    }

    /// Whether the last application returned to the switching state before the one it left (a
    /// cycle of two states).
    #[inline]
    pub(crate) fn cycled(&self) -> bool {
        self.key == self.key0
    }

    /// After an application that did not cycle: remember the violations of the states the devices
    /// changed (within `amax`) left.
    #[inline]
    pub(crate) fn record_left(&mut self, amax: f64) {
        for &k in &self.ev {
            let k = k as usize;
            if self.alpha[k] <= amax {
                self.left[k] = self.viol[k];
            }
        }
    }

    /// Settle a cycle of two switching states (see [`Switches::cycled`]) between which the devices
    /// within `amax` flipped: keep the state whose devices agree better with their solution (the
    /// sum of their violations, see [`violation`]), held there for the rest of the grid step
    /// (their events are not searched, see [`Switches::release`]). Returns whether the state
    /// changed (back to the later one), and a device of the cycle (the highest-numbered) if
    /// neither state agrees within [`CYCLE_TOL`]: a genuinely oscillating switch.
    pub(crate) fn settle_cycle(&mut self, amax: f64) -> (bool, Option<usize>) {
        let (mut now, mut back) = (0.0, 0.0);
        let (mut now_max, mut back_max) = (0.0f64, 0.0f64);
        let mut last = None;
        for &k in &self.ev {
            let k = k as usize;
            if self.alpha[k] <= amax {
                // the present (just re-entered) state is the earlier one, `left` its violations
                now += self.left[k];
                back += self.viol[k];
                now_max = now_max.max(self.left[k]);
                back_max = back_max.max(self.viol[k]);
                last = Some(k);
            }
        }
        let oscillating = if now_max.min(back_max) > CYCLE_TOL {
            last
        } else {
            None
        };
        let keep_later = back < now;
        for i in 0..self.ev.len() {
            let k = self.ev[i] as usize;
            if self.alpha[k] <= amax {
                if keep_later {
                    let on = self.on[k];
                    self.toggle(k, !on);
                }
                if !self.held[k] {
                    self.held[k] = true;
                    self.held_list.push(k as u32);
                }
            }
        }
        (keep_later, oscillating)
    }

    /// At the start of a grid step: release the held devices.
    #[inline]
    pub(crate) fn release(&mut self) {
        for &k in &self.held_list {
            self.held[k as usize] = false;
        }
        self.held_list.clear();
    }

    /// Apply commands due at or before `t` (s; gate commands, breaker toggles) within `eps` (s);
    /// returns whether the switching state changed.
    #[inline]
    pub(crate) fn apply_due(&mut self, t: f64, eps: f64) -> bool {
        if t + eps < self.next_due {
            return false;
        }
        let mut changed = false;
        let mut next_due = f64::INFINITY;
        for k in 0..self.len() {
            let on = self.on[k];
            let mut new_on = on;
            match &mut self.kind[k] {
                SwKind::Gate { pending } => {
                    if let Some((s, te)) = *pending {
                        if te <= t + eps {
                            new_on = s;
                            *pending = None;
                        } else {
                            next_due = next_due.min(te);
                        }
                    }
                }
                SwKind::Time {
                    times,
                    next,
                    at_zero,
                } => {
                    while let Some(&tt) = times.get(*next) {
                        if tt > t + eps || (new_on && *at_zero) {
                            break;
                        }
                        new_on = !new_on;
                        *next += 1;
                    }
                    // a breaker waiting for its current zero acts through the event search only
                    if let Some(&tt) = times.get(*next) {
                        if !(new_on && *at_zero) {
                            next_due = next_due.min(tt);
                        }
                    }
                }
                _ => {}
            }
            if self.toggle(k, new_on) {
                changed = true;
            }
        }
        self.next_due = next_due;
        changed
    }

    /// A gate command for device `k` (a gate switch or an IGBT): state `on` from `te` (s).
    pub(crate) fn command(&mut self, k: usize, on: bool, te: f64) {
        let cur_on = self.on[k];
        if let SwKind::Gate { pending } = &mut self.kind[k] {
            if on == cur_on {
                *pending = None;
            } else {
                *pending = Some((on, te));
                self.gates_pending = true;
                self.next_due = self.next_due.min(te);
            }
        }
    }
}

impl Switches {
    /// The run state for a snapshot (`sim::snapshot`): conduction states and key, the pending
    /// commands (breaker schedule positions, gate commands) and the cycle bookkeeping.
    pub(crate) fn visit_state(&mut self, v: &mut dyn crate::sim::snapshot::Visitor) {
        v.bools("switches.on", &mut self.on);
        v.u64s("switches.key", &mut self.key);
        // per device: [schedule position | gate command pending, its state, its time bits]
        let mut cmd: Vec<u64> = Vec::with_capacity(3 * self.kind.len());
        for k in &self.kind {
            match k {
                SwKind::Time { next, .. } => cmd.extend([*next as u64, 0, 0]),
                SwKind::Gate { pending } => match pending {
                    Some((on, t)) => cmd.extend([1, *on as u64, t.to_bits()]),
                    None => cmd.extend([0, 0, 0]),
                },
                SwKind::VSwitch { .. } | SwKind::Diode => cmd.extend([0, 0, 0]),
            }
        }
        v.u64s("switches.commands", &mut cmd);
        for (k, c) in self.kind.iter_mut().zip(cmd.chunks_exact(3)) {
            match k {
                SwKind::Time { next, .. } => *next = c[0] as usize,
                SwKind::Gate { pending } => {
                    *pending = (c[0] != 0).then(|| (c[1] != 0, f64::from_bits(c[2])));
                }
                SwKind::VSwitch { .. } | SwKind::Diode => {}
            }
        }
        let mut flags = [self.gates_pending];
        v.bools("switches.gates_pending", &mut flags);
        self.gates_pending = flags[0];
        v.f64s(
            "switches.next_due",
            std::slice::from_mut(&mut self.next_due),
        );
        v.f64s("switches.left", &mut self.left);
        v.u64s("switches.key0", &mut self.key0);
        v.u64s("switches.key1", &mut self.key1);
    }
}
