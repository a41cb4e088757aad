//! The t = 0 row of a run that starts from initial conditions (capacitor voltages, inductor and
//! winding currents not all zero, SPICE's UIC): the node voltages consistent with them, each
//! capacitor a voltage source at its initial voltage and each inductive branch a current source
//! at its initial current. Only the recorded row uses them: the state the first step starts from
//! is the engine's own (unchanged), so every later row is what it was.

use super::{Engine, Method};

/// Solves at most, and the agreement asked of the constrained quantities (relative to the
/// largest initial value, plus 1e-12 absolute).
const MAX_SOLVES: u32 = 200;
const TOL: f64 = 1e-12;

impl Engine {
    /// Whether the run starts from a state other than rest: some capacitor voltage or inductive
    /// current given (not a steady start, whose node voltages are already consistent).
    pub(super) fn has_initial_conditions(&self) -> bool {
        let nz = |v: &[f64]| v.iter().any(|&x| x != 0.0);
        !self.steady_started && (nz(&self.cur.cap_v) || nz(&self.cur.rl_i) || nz(&self.cur.grp_i))
    }

    /// The unknowns of the t = 0 row consistent with the initial conditions: repeated backward
    /// Euler solves at t = 0 (the present factorisation, sources at t = 0), each capacitor's
    /// history voltage and each inductive branch's history current shifted until the solved
    /// capacitor voltages and branch currents equal the initial ones (the companion conductances
    /// make each shift act almost alone: a few solves). The engine's state is left as it was.
    /// `None` when the shifts do not settle within `MAX_SOLVES` (initial conditions that
    /// contradict each other or a source, e.g. a capacitor loop): the row then stays as before.
    pub(super) fn initial_row(&mut self) -> Option<Vec<f64>> {
        let saved = self.cur.clone();
        let (solves, newton) = (self.stats.solves, self.stats.newton_iterations);
        let max_newton = self.stats.max_newton_iterations;
        let (vc, il, ig) = (saved.cap_v.clone(), saved.rl_i.clone(), saved.grp_i.clone());
        let scale = vc
            .iter()
            .chain(&il)
            .chain(&ig)
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let tol = TOL * (1.0 + scale);
        let mut out = None;
        for _ in 0..MAX_SOLVES {
            self.solve(0.0, 0.0, None, Method::BeHalf);
            if self.nl.failed.take().is_some() {
                break;
            }
            let mut worst = 0.0f64;
            let shift = |src: &mut [f64], got: &[f64], want: &[f64], worst: &mut f64| {
                for ((s, &g), &w) in src.iter_mut().zip(got).zip(want) {
                    *worst = worst.max((w - g).abs());
                    *s += w - g;
                }
            };
            shift(&mut self.cur.cap_v, &self.next.cap_v, &vc, &mut worst);
            shift(&mut self.cur.rl_i, &self.next.rl_i, &il, &mut worst);
            shift(&mut self.cur.grp_i, &self.next.grp_i, &ig, &mut worst);
            self.cur.ih_ok = false;
            if !worst.is_finite() {
                break;
            }
            if worst <= tol {
                out = Some(self.next.x.clone());
                break;
            }
        }
        self.cur = saved;
        self.stats.solves = solves;
        self.stats.newton_iterations = newton;
        self.stats.max_newton_iterations = max_newton;
        out.filter(|x| x.iter().all(|v| v.is_finite()))
    }

    /// Exchange the present unknowns with `x` (of the same length).
    pub(super) fn swap_x(&mut self, x: &mut Vec<f64>) {
        std::mem::swap(&mut self.cur.x, x);
    }
}
