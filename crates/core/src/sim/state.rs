//! The interpolatable state of the network at one time point (solution vector and the branch
//! families' currents, voltages and history currents), and its linear interpolation. Plain data.

/// Interpolatable state at one time point.
#[derive(Debug, Clone)]
pub(crate) struct State {
    /// Solved unknowns, then known node voltages, then ground (0).
    pub x: Vec<f64>,
    /// R-L branch currents, A.
    pub rl_i: Vec<f64>,
    /// Capacitor currents, A.
    pub cap_i: Vec<f64>,
    /// Capacitor voltages, V.
    pub cap_v: Vec<f64>,
    /// Coupled-group port currents, A.
    pub grp_i: Vec<f64>,
    /// Line modal end currents, A (mode `k`, end `e` at `2 k + e`; see `elements::line`).
    pub ln_i: Vec<f64>,
    /// Nonlinear device voltages (V), currents (A) and absorbed energies (J).
    pub nl_v: Vec<f64>,
    pub nl_i: Vec<f64>,
    pub nl_e: Vec<f64>,
    /// Nonlinear device charges (C) and their currents (A), one per device when some device
    /// stores charge (a SPICE junction with `CJO` or `TT`), else empty.
    pub nl_q: Vec<f64>,
    pub nl_iq: Vec<f64>,
    /// Saturable-inductor currents, A.
    pub sat_i: Vec<f64>,
    /// Saturable-inductor voltages, V.
    pub sat_v: Vec<f64>,
    /// The arguments of the behavioural sources' `ddt()` occurrences at this point (their
    /// previous values for the next solve; `Newton::ddt_off`).
    pub dd_x: Vec<f64>,
    /// History currents of this state for the next trapezoidal step (R-L branches, then capacitors,
    /// then coupled groups; see `Engine::solve`), valid when `ih_ok`: the update phase that makes a
    /// state computes them while its branch voltages are at hand, so the next step only reads them.
    pub ih: Vec<f64>,
    /// Whether `ih` holds the trapezoidal history currents of this state.
    pub ih_ok: bool,
}

impl State {
    /// `a + (b - a) f`, entry by entry; the history currents are not interpolated (their bits would
    /// differ from the ones computed from the interpolated state) but recomputed by the next step.
    #[inline]
    pub(crate) fn lerp(&mut self, a: &State, b: &State, f: f64) {
        fn l(o: &mut [f64], a: &[f64], b: &[f64], f: f64) {
            for ((o, &a), &b) in o.iter_mut().zip(a).zip(b) {
                *o = a + (b - a) * f;
            }
        }
        l(&mut self.x, &a.x, &b.x, f);
        l(&mut self.rl_i, &a.rl_i, &b.rl_i, f);
        l(&mut self.cap_i, &a.cap_i, &b.cap_i, f);
        l(&mut self.cap_v, &a.cap_v, &b.cap_v, f);
        l(&mut self.grp_i, &a.grp_i, &b.grp_i, f);
        l(&mut self.ln_i, &a.ln_i, &b.ln_i, f);
        l(&mut self.nl_v, &a.nl_v, &b.nl_v, f);
        l(&mut self.nl_i, &a.nl_i, &b.nl_i, f);
        l(&mut self.nl_e, &a.nl_e, &b.nl_e, f);
        l(&mut self.nl_q, &a.nl_q, &b.nl_q, f);
        l(&mut self.nl_iq, &a.nl_iq, &b.nl_iq, f);
        l(&mut self.sat_i, &a.sat_i, &b.sat_i, f);
        l(&mut self.sat_v, &a.sat_v, &b.sat_v, f);
        l(&mut self.dd_x, &a.dd_x, &b.dd_x, f);
        self.ih_ok = false;
    }
}
