//! The step kernels: one solve (sources, history currents, right-hand side, triangular solves,
//! the families' update phase), the grid step with switching events, interpolation and critical
//! damping, and the finite-value check. Calls the families in a fixed order; allocates nothing.

use super::dense::all_finite;
use super::profile::{PH_ASSEMBLY, PH_SOLVE, PH_SWITCHING, PH_UPDATE};
use super::state::State;
use super::{Damping, Engine, Method};
use crate::elements::line::At;
use crate::elements::source::{inject_current_sources, inject_mna_sources};
use crate::elements::{Cur, ElemRef};
use crate::{Location, SimError};

/// With Newton devices in the network, the most a source's segment before a corner is stretched
/// over a step to split it there (`Sources::extend_segments`): the iteration sees the stretched
/// values, so a steep edge early in a step is sampled as before rather than extrapolated far.
const MAX_STRETCH_NEWTON: f64 = 4.0;

impl Engine {
    /// The solve of the assembled rows `inj` into `next.x`: the known node values (sources to
    /// ground, ground) and, with `members`, the supernode members' offsets; the known columns'
    /// terms moved to the rows; the factorisation's solve; with `members`, the members' voltages
    /// from their roots'. Shared by the general step and the plain kernel, so both are the same
    /// operations on the same values (`members` false only where there are none).
    /// `P`: the profiler may sample (its laps are taken; else they are left out, as it is off).
    #[inline(always)]
    pub(super) fn solve_rows<const P: bool>(&mut self, members: bool) {
        let (val, inj) = (&self.sources.val, &mut self.inj);
        let xn = &mut self.next.x;
        self.known.set(val, xn);
        xn[self.ng] = 0.0;
        if members {
            self.supernodes.set_offsets(val, xn);
        }
        let f = self.fact.active();
        for &(r, c, v) in &f.uk {
            inj[r as usize] -= v * xn[c as usize];
        }
        if P {
            self.prof.lap(PH_ASSEMBLY);
        }
        if self.nu > 0 {
            // (a network whose nodes are all known, e.g. grounded sources behind R-L branches,
            // has nothing to solve)
            f.solve(&inj[..self.nu], &mut self.ysc, &mut xn[..self.nu]);
        }
        if P {
            self.prof.lap(PH_SOLVE);
        }
        self.stats.solves += 1;
        if members {
            self.supernodes.set_voltages(xn);
        }
    }
}

impl Engine {
    /// The history currents of the present state into `cur.ih`: trapezoidal (`trap`) or backward
    /// Euler at half a step (the same conductances); only the former are valid for reuse.
    pub(super) fn history(&mut self, trap: bool) {
        let State {
            x,
            rl_i,
            cap_i,
            cap_v,
            grp_i,
            ih,
            ih_ok,
            ..
        } = &mut *self.cur;
        let (rl_ih, rest) = ih.split_at_mut(self.inc.ih_cap0);
        let (cap_ih, grp_ih) = rest.split_at_mut(self.inc.ih_grp0 - self.inc.ih_cap0);
        self.rl.history(x, rl_i, rl_ih, trap);
        self.caps.history(cap_v, cap_i, cap_ih, trap);
        self.groups.history(x, grp_i, grp_ih, trap);
        *ih_ok = trap;
    }

    /// One solve from `cur` (at time `t_cur`) to `t_to`, writing `next`.
    pub(super) fn solve(&mut self, t_cur: f64, t_to: f64, grid: Option<u64>, method: Method) {
        self.sources.eval(t_to, grid, self.dt);
        let eps = 1e-9 * self.dt;
        if self.sources.next_split < t_to - eps {
            // a corner inside: the sources that have it as if it were not there (`advance`
            // interpolates the state to the corner and goes on from there); with Newton devices
            // a steep edge is stretched at most 4 times (their iteration sees the values)
            let stretch = if self.nl.dev.is_empty() {
                f64::INFINITY
            } else {
                MAX_STRETCH_NEWTON
            };
            self.sources.extend_segments(t_cur, t_to, eps, stretch);
        } else {
            self.sources.split_at = f64::INFINITY;
        }
        let trap = method == Method::Trap;
        // the history currents of the present state: made by the update phase that produced it
        // (trapezoidal, the same expressions on the same values) unless it was interpolated since
        if !(trap && self.cur.ih_ok) {
            self.history(trap);
        }
        // the history currents into the rows: every row from +0.0, its terms in the stamping order
        let inj = &mut self.inj;
        let nu = self.nu;
        self.inc.inject(&self.cur.ih, inj, nu);
        // the rows past `nu` (supernode members) only carry current-source and forward-voltage
        // injections; with none, they stay +0.0 and moving them to the root rows (below) is the
        // identity (the summed rows are never -0.0: each sum starts from +0.0)
        let member_inj = !self.isrc.is_empty() || !self.switches.vf_list.is_empty();
        // (the lines inject into solved rows only: their members' rows are folded at compile)
        if member_inj {
            inj[nu..].fill(0.0);
        }
        let val = &self.sources.val;
        inject_current_sources(&self.isrc, val, inj);
        self.switches.inject_vf(inj);
        if !self.sat.is_empty() {
            let iv = (&self.cur.sat_i[..], &self.cur.sat_v[..]);
            self.sat.inject(iv, trap, inj);
        }
        inject_mna_sources(&self.mna, val, inj);
        if !self.lines.is_empty() {
            let at = At {
                t_to,
                grid,
                step: self.step,
                t_step: self.t,
                t_cur,
                x: &self.cur.x,
                ln_i: &self.cur.ln_i,
                dt: self.dt,
            };
            self.lines.inject(&at, inj);
        }
        // current-source and forward-voltage injections into supernode members go to the root rows
        if member_inj {
            self.supernodes.fold_rows(inj);
        }
        self.solve_rows::<true>(true);
        if !self.nl.dev.is_empty() {
            self.newton(t_cur, t_to, method);
        }
        // the branch states at `t_to`, and their history currents for the next trapezoidal step
        // (the expressions of `history` on the same values, so the bits are the same)
        let (ih, next) = (&self.cur.ih, &mut self.next);
        let (ih_cap0, ih_grp0) = (self.inc.ih_cap0, self.inc.ih_grp0);
        let xn = &next.x;
        let (rl_ih, rest) = next.ih.split_at_mut(ih_cap0);
        let (cap_ih, grp_ih) = rest.split_at_mut(ih_grp0 - ih_cap0);
        // (only the families the network has: no pass over an empty one)
        self.rl.update(xn, &ih[..ih_cap0], &mut next.rl_i, rl_ih);
        if ih_grp0 > ih_cap0 {
            let cap_out = (&mut next.cap_v[..], &mut next.cap_i[..]);
            self.caps.update(xn, &ih[ih_cap0..ih_grp0], cap_out, cap_ih);
        }
        if !grp_ih.is_empty() {
            self.groups
                .update(xn, &ih[ih_grp0..], &mut next.grp_i, grp_ih);
        }
        if !self.lines.is_empty() {
            self.lines.update(xn, &mut next.ln_i);
        }
        if !self.sat.is_empty() {
            let iv = (&self.cur.sat_i[..], &self.cur.sat_v[..]);
            let out = (&mut next.sat_i[..], &mut next.sat_v[..]);
            self.sat.update(xn, iv, trap, out);
        }
        next.ih_ok = true;
        self.prof.lap(PH_UPDATE);
    }

    /// Advance one grid step, handling switching events and the corners of source waveforms
    /// inside it (`#[inline]`: called once per step from the run loop in another module, into
    /// which it was inlined when they shared one).
    /// `P`: the profiler may sample (false only when it is disabled: its laps are left out of the
    /// plain step).
    #[inline(always)]
    pub(super) fn advance<const P: bool>(&mut self) -> Result<(), SimError> {
        let dt = self.dt;
        let target = grid_time(self.step + 1, dt);
        let eps = 1e-9 * dt;
        if self.sources.next_corner < target - eps {
            // a corner of the waveform of a source that forces a storage element (the damped
            // ones of `Sources`, `compile/forced.rs`) in this step: backward-Euler half steps from
            // its start, as after a switching event (the trapezoidal rule would carry the jump of
            // di/dt or dv/dt on as an undamped alternation; ngspice restarts at first order)
            let need = self.sources.pass_corners(self.t, target, eps);
            self.damp_left = self.damp_left.max(need);
            self.stats.damped_corners += 1;
        }
        // a corner of a source waveform inside the step (one passed on the grid point the step
        // starts from, or within rounding after it, is passed first)
        let split = self.sources.next_split < target - eps && {
            if self.sources.next_split <= self.t + eps {
                self.sources.pass_split(self.t, eps);
            }
            self.sources.next_split < target - eps
        };
        if self.kern.plain && self.damp_left == 0 && !split {
            self.advance_plain::<P>(target);
            return Ok(());
        }
        self.advance_events(target, eps)
    }

    /// The rest of [`Engine::advance`] when the step is not a plain one (switches, due commands,
    /// damping half steps, a source corner inside): the grid step to `target` with its events.
    #[inline(never)]
    fn advance_events(&mut self, target: f64, eps: f64) -> Result<(), SimError> {
        let dt = self.dt;
        if self.apply_due(false).map_err(|e| e.at(self.t))? && self.opts.damping == Damping::Cda {
            self.damp_left = 2;
        }
        if !self.switches.is_empty() {
            self.switches.release();
        }
        let mut t_cur = self.t;
        let mut resolves = 0u32;
        // the element of the last device (switch or saturable inductor) that changed state
        let mut last_elem = usize::MAX;
        // the solve method of the last application's events, if it changed states without moving
        // in time (a repeated switching state then repeats forever: a cycle to settle)
        let mut still: Option<Method> = None;
        loop {
            let (h, method) = if self.damp_left > 0 {
                (dt * 0.5, Method::BeHalf)
            } else {
                (dt, Method::Trap)
            };
            let on_grid = t_cur == self.t && method == Method::Trap;
            let t_to = if on_grid { target } else { t_cur + h };
            self.prof.lap(PH_SWITCHING);
            self.solve(
                t_cur,
                t_to,
                if on_grid { Some(self.step + 1) } else { None },
                method,
            );
            if let Some(e) = self.nl.failed.take() {
                return Err(self.newton_error(t_cur, e));
            }
            let mut amin = if self.switches.is_empty() {
                f64::INFINITY
            } else {
                let xs = (&self.cur.x[..], &self.next.x[..]);
                self.switches
                    .find_events(xs, t_cur, h, self.opts.interpolation)
            };
            if !self.driven.is_empty() && amin <= 1.0 && self.opts.interpolation {
                amin = self.place_driven_events((t_cur, t_to), amin);
            }
            if !self.sat.is_empty() {
                let is = (&self.cur.sat_i[..], &self.next.sat_i[..]);
                amin = amin.min(self.sat.find_events(is, self.opts.interpolation));
            }
            let t_ev = t_cur + amin * h;
            let corner = self.sources.split_at;
            if corner < t_ev {
                // a corner of a source waveform first (PULSE, PWL, a delayed SIN's start): the
                // solve saw its segment before the corner extended, so the state interpolated to
                // the corner is the state there; go on from the corner, as after a switching
                // event that changed nothing (no damping: the network is the same). A corner
                // past the grid point but inside this solve is taken here too: the grid state is
                // then continued back from after it (docs/models.md: its rows hold the values
                // after the edge; interpolating forward over the stretched edge instead was
                // measured worse for the states)
                self.move_toward_next((corner - t_cur) / h);
                t_cur = corner;
                self.sources.pass_split(corner, eps);
                self.stats.split_corners += 1;
                still = None;
                continue;
            }
            if amin <= 1.0 && t_ev <= target + eps {
                resolves += 1;
                self.stats.resolves += 1;
                if resolves > self.opts.max_resolves {
                    let e = if last_elem == usize::MAX {
                        self.switches.owner.first().copied().unwrap_or(0) as usize
                    } else {
                        last_elem
                    };
                    return Err(SimError::Chatter {
                        t: t_ev,
                        element: self.elem_names[e].clone(),
                        count: resolves,
                    });
                }
                let tol = amin + 1e-9;
                let moved = amin > 1e-12;
                if moved {
                    // move to the event instant
                    self.move_toward_next(amin);
                    t_cur = t_ev;
                    if amin < 1.0 - 1e-12 {
                        self.stats.interpolated_events += 1;
                    }
                }
                self.switches.begin_apply();
                // a switch driven by a behavioural source keeps the state its event gives for the
                // rest of the grid step: the interpolated state at the event holds a blend of the
                // source's two values, not its value after the edge
                for d in &self.driven {
                    let k = d.sw as usize;
                    if self
                        .switches
                        .vswitch_event(k)
                        .is_some_and(|e| e.alpha <= tol)
                    {
                        self.switches.hold(k);
                    }
                }
                let (mut changed, dev) = self.switches.apply_events(tol);
                if dev != usize::MAX {
                    last_elem = self.switches.owner[dev] as usize;
                }
                let damped = changed && self.opts.damping == Damping::Cda;
                let next_method = if damped || self.damp_left > 0 {
                    Method::BeHalf
                } else {
                    Method::Trap
                };
                if !moved && still == Some(next_method) && self.switches.cycled() {
                    // back to the switching state of two applications ago, from the same state
                    // with the same method: without settling it would repeat until the bound
                    let (back, osc) = self.switches.settle_cycle(tol);
                    if let Some(k) = osc {
                        return Err(SimError::Chatter {
                            t: t_cur,
                            element: self.elem_names[self.switches.owner[k] as usize].clone(),
                            count: resolves,
                        });
                    }
                    self.stats.settled_cycles += 1;
                    changed = back;
                } else {
                    self.switches.record_left(tol);
                }
                still = if moved { None } else { Some(method) };
                // a segment change of a saturable inductor: a new conductance, no damping (its
                // current and voltage stay continuous)
                let (seg_changed, sat_elem) = if self.sat.is_empty() {
                    (false, usize::MAX)
                } else {
                    self.sat.apply_events(tol)
                };
                if sat_elem != usize::MAX {
                    last_elem = sat_elem;
                }
                if changed || seg_changed {
                    self.ensure_factor().map_err(|e| e.at(t_cur))?;
                    if changed && self.opts.damping == Damping::Cda {
                        self.damp_left = 2;
                    }
                } else if amin <= 1e-12 {
                    // a non-switching event (e.g. arming); avoid an endless loop
                    continue;
                }
                if (t_cur - target).abs() <= eps {
                    break;
                }
                continue;
            }
            if t_to >= target - eps {
                if t_to > target + eps {
                    let f = (target - t_cur) / h;
                    self.move_toward_next(f);
                } else {
                    std::mem::swap(&mut self.cur, &mut self.next);
                }
                if method == Method::BeHalf {
                    self.damp_left -= 1;
                }
                break;
            }
            std::mem::swap(&mut self.cur, &mut self.next);
            t_cur = t_to;
            still = None;
            if method == Method::BeHalf {
                self.damp_left -= 1;
            }
        }
        self.prof.lap(PH_SWITCHING);
        self.step += 1;
        self.t = target;
        if !self.lines.is_empty() {
            self.lines
                .record(self.step, &self.cur.x, &self.cur.ln_i, false);
        }
        self.stats.steps += 1;
        if resolves > self.stats.max_resolves_in_step {
            self.stats.max_resolves_in_step = resolves;
        }
        Ok(())
    }

    /// The events of the switches driven by behavioural sources (`driven`) placed where the
    /// source's expression, along the solve from `t_cur` to `t_to` (its sensed voltages and the
    /// time linear between the solve's ends), first takes the switch across its threshold: by
    /// bisection to 1e-12 of the solve, between the start (no crossing) and the fraction the
    /// linear interpolation of the output found (one; else the solve's end). A PWM comparator's output jumps from one
    /// value to the other at the crossing of its inputs, which the interpolation of the output
    /// puts at the end of the solve (a threshold equal to the low value) or half-way; this puts
    /// it at the inputs' crossing. Returns the earliest event fraction after the change.
    #[inline(never)]
    fn place_driven_events(&mut self, (t_cur, t_to): (f64, f64), mut amin: f64) -> f64 {
        let h = t_to - t_cur;
        for i in 0..self.driven.len() {
            let d = self.driven[i];
            let k = d.sw as usize;
            let Some(ev) = self.switches.vswitch_event(k) else {
                continue;
            };
            let (a_lin, on, th, (cp, cn)) = (ev.alpha, ev.on, ev.th, ev.ctrl);
            let (x0, x1) = (&self.cur.x[..], &self.next.x[..]);
            let q0 = x0[cp] - x0[cn];
            let j = d.dev as usize;
            let (known, src) = (&self.known, &self.sources);
            let crosses = |nl: &mut super::newton::Newton, f: f64| {
                let t = if f >= 1.0 { t_to } else { t_cur + f * h };
                // a node a source fixes: its waveform at `t` (exact, and across a corner at the
                // solve's start, where the interpolation would stretch its jump over the solve)
                let node = |i: usize| match known.pos.get(i) {
                    Some(&p) if p != u32::MAX && !src.ext[known.list[p as usize].src as usize] => {
                        let kn = known.list[p as usize];
                        kn.sign * src.w[kn.src as usize].eval(t)
                    }
                    _ => x0[i] + f * (x1[i] - x0[i]),
                };
                let q = d.sign * nl.behav_at(j, t, node);
                crate::elements::switch::vswitch_crossing(on, th, q0, q).is_some()
            };
            // the bracket: no crossing at the start, one at the fraction found, else at the end
            // (a control that sits on the threshold at the start, as a 0/1 gate on `vt=0` does,
            // gives the linear fraction 0: the whole solve is searched)
            let mut hi = if a_lin > 0.0 { a_lin.min(1.0) } else { 1.0 };
            if !crosses(&mut self.nl, hi) {
                if hi == 1.0 || !crosses(&mut self.nl, 1.0) {
                    continue;
                }
                hi = 1.0;
            }
            let mut lo = 0.0;
            if crosses(&mut self.nl, 0.0) {
                hi = 0.0;
            }
            while hi - lo > 1e-12 {
                let mid = 0.5 * (lo + hi);
                if crosses(&mut self.nl, mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            if hi != a_lin {
                amin = self.switches.move_event(k, hi);
                self.stats.placed_driven_events += 1;
            }
        }
        amin
    }

    /// The present state moved the fraction `f` of the way to `next` (linearly; the previous
    /// present state is kept in `tmp`): to an event, a corner or the grid point inside a solve.
    #[inline]
    fn move_toward_next(&mut self, f: f64) {
        std::mem::swap(&mut self.tmp, &mut self.cur);
        self.cur.lerp(&self.tmp, &self.next, f);
    }

    /// Fail with the first non-finite node voltage or inductive current of the present state.
    #[inline(always)]
    pub(super) fn check_finite(&self) -> Result<(), SimError> {
        // (only the families the network has)
        let k = &self.kern;
        if all_finite(&self.cur.x)
            && (!k.rl || all_finite(&self.cur.rl_i))
            && (!k.groups || all_finite(&self.cur.grp_i))
            && (!k.caps || all_finite(&self.cur.cap_i))
            && (!k.lines || all_finite(&self.cur.ln_i))
            && (!k.sat || all_finite(&self.cur.sat_i))
        {
            return Ok(());
        }
        Err(self.non_finite_state())
    }

    /// The error of [`Engine::check_finite`]: the first non-finite node voltage, else the element
    /// of the first non-finite inductive current.
    #[cold]
    #[inline(never)]
    fn non_finite_state(&self) -> SimError {
        let location = if let Some(i) = self.cur.x.iter().position(|v| !v.is_finite()) {
            Location::Node {
                name: self.names[i].clone(),
                elements: Vec::new(),
            }
        } else {
            let i = self.cur.rl_i.iter().position(|v| !v.is_finite());
            let i2 = self.cur.grp_i.iter().position(|v| !v.is_finite());
            // the line whose modes hold the first non-finite modal current
            let i3 = (self.cur.ln_i.iter().position(|v| !v.is_finite()))
                .map(|me| self.lines.mode_line(me / 2));
            let i4 = self.cur.sat_i.iter().position(|v| !v.is_finite());
            self.elem
                .iter()
                .position(|e| {
                    matches!(e, ElemRef::Cur(Cur::Rl(k)) if Some(*k as usize) == i)
                        || matches!(e, ElemRef::Cur(Cur::Grp(k)) if Some(*k as usize) == i2)
                        || matches!(e, ElemRef::Cur(Cur::Sat(k)) if Some(*k as usize) == i4)
                        || matches!(e, ElemRef::Group { grp_off, m }
                            if i2.is_some_and(|p| (*grp_off as usize..(grp_off + m) as usize).contains(&p)))
                        || matches!(e, ElemRef::Line { port0, .. }
                            if i3.is_some() && i3 == Some(self.lines.line[*port0 as usize] as usize))
                })
                .map(|e| Location::Element {
                    name: self.elem_names[e].clone(),
                })
                .unwrap_or(Location::InductiveBranch)
        };
        SimError::NonFinite {
            t: self.t,
            location,
        }
    }
}

/// The time of grid step `step` (s): `step as f64 * dt`, converted through `i64` (the same value
/// for every step count below 2^63, and a shorter conversion than the unsigned one).
#[inline(always)]
pub(super) fn grid_time(step: u64, dt: f64) -> f64 {
    debug_assert!(step < 1 << 63);
    step as i64 as f64 * dt
}

#[cfg(test)]
mod tests {
    use super::grid_time;

    /// The grid time through `i64` is the unsigned conversion's value, bit for bit, on both sides
    /// of 2^53 (where `f64` stops holding every integer) and up to 2^63 - 1.
    #[test]
    fn grid_time_is_the_unsigned_conversion() {
        let steps = [
            0u64,
            1,
            2,
            1023,
            1024,
            1_100_000,
            (1 << 53) - 1,
            1 << 53,
            (1 << 53) + 1,
        ]
        .into_iter()
        .chain([(1 << 53) + 3, (1 << 62) + 12_345, (1 << 63) - 1]);
        for n in steps {
            for dt in [1e-6, 0.37e-6, 5e-5, 1.0] {
                assert_eq!(
                    grid_time(n, dt).to_bits(),
                    (n as f64 * dt).to_bits(),
                    "{n} {dt}"
                );
            }
        }
    }
}
