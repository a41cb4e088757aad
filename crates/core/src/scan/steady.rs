//! The periodic steady state of a circuit driven by its sources: one complex nodal solution per
//! source frequency (DC offsets and DC sources as the 0 Hz solution), superposed in time,
//! `x(t) = sum_f Re(X_f e^{j w_f t})`. The same matrix as the frequency scan (`assemble`), so
//! every element is in it as in the scan: switches in their initial state, diodes and gated
//! devices off (checked afterwards: a diode that the steady state would forward-bias is an error).

use super::assemble::{self, Layout};
use super::Complex;
use crate::{Circuit, CoreError, ElementKind, NodeId, Waveform};

type C = Complex<f64>;

/// Conductance from every node to ground in the 0 Hz solution (SPICE's GMIN), S: a node reached
/// only through capacitors has a defined DC voltage (0 V) instead of a singular matrix.
const GMIN: f64 = 1e-12;

/// The steady state: per source frequency, the solution vector of the scan's unknowns.
pub struct SteadyState {
    lay: Layout,
    /// (angular frequency rad/s, solution) per frequency present in the sources.
    parts: Vec<(f64, Vec<C>)>,
}

/// The phasor of a source's waveform at each of its frequencies: (Hz, phasor of
/// `Re(X e^{j w t})`), or why it has no steady state.
fn phasors(w: &Waveform) -> Result<Vec<(f64, C)>, String> {
    match w {
        Waveform::Dc(v) => Ok(vec![(0.0, C::new(*v, 0.0))]),
        Waveform::Sin {
            vo,
            va,
            freq,
            td,
            theta,
            phase_deg,
        } => {
            if *td != 0.0 || *theta != 0.0 {
                return Err(format!(
                    "its SIN has a delay ({td} s) or damping ({theta} 1/s): not periodic from t = 0"
                ));
            }
            // va sin(w t + phi) = Re(va e^{j (phi - pi/2)} e^{j w t})
            let ph = phase_deg.to_radians() - std::f64::consts::FRAC_PI_2;
            let mut out = vec![(*freq, C::from_polar(*va, ph))];
            if *freq == 0.0 {
                out[0] = (0.0, C::new(va * phase_deg.to_radians().sin(), 0.0));
            }
            if *vo != 0.0 {
                out.push((0.0, C::new(*vo, 0.0)));
            }
            Ok(out)
        }
        // a controller's source is 0 until the controller sets it
        Waveform::External => Ok(vec![]),
        Waveform::Pulse { .. } | Waveform::Pwl { .. } | Waveform::Exp { .. } => {
            Err("its waveform (PULSE, PWL or EXP) is not a sinusoid or DC".into())
        }
    }
}

/// Why `c` cannot start in the steady state, naming element `ei`.
fn refuse(c: &Circuit, ei: usize, reason: impl Into<String>) -> CoreError {
    CoreError::SteadyState {
        element: c.elements[ei].name.clone(),
        reason: reason.into(),
    }
}

impl SteadyState {
    /// Solve the steady state of `c`.
    ///
    /// # Errors
    /// [`CoreError::SteadyState`] naming the element: a source that is not a sinusoid (without
    /// delay or damping) or DC, or a diode that the steady state forward-biases (the scan's
    /// diodes are off); [`CoreError::SingularAt`] for a matrix singular at one of the frequencies.
    pub fn solve(c: &Circuit) -> Result<SteadyState, CoreError> {
        Self::solve_with(c, &[], &[])
    }

    /// [`SteadyState::solve`] with the gate switches and IGBTs of `closed` conducting and the
    /// controller-set sources of `external` at those constant values (what a controller sets at
    /// t = 0, e.g. a netlist's `.emt switch ... closed` and `.emt vext ... init=`).
    ///
    /// # Errors
    /// As [`SteadyState::solve`].
    pub fn solve_with(
        c: &Circuit,
        closed: &[crate::ElementId],
        external: &[(crate::ElementId, f64)],
    ) -> Result<SteadyState, CoreError> {
        let lay = Layout::new(c);
        let mut on = vec![false; c.elements.len()];
        for id in closed {
            if let Some(x) = on.get_mut(id.index()) {
                *x = true;
            }
        }
        // the frequencies (Hz) present, in order of first appearance, and each source's share
        let mut freqs: Vec<f64> = Vec::new();
        let mut inj: Vec<(usize, f64, C)> = Vec::new(); // (element, Hz, phasor)
        for (ei, e) in c.elements.iter().enumerate() {
            match &e.kind {
                ElementKind::VoltageSource { w, .. } | ElementKind::CurrentSource { w, .. } => {
                    let set = external.iter().find(|(id, _)| id.index() == ei);
                    let w = match (w, set) {
                        (Waveform::External, Some(&(_, v))) => &Waveform::Dc(v),
                        _ => w,
                    };
                    for (f, x) in phasors(w).map_err(|r| refuse(c, ei, r))? {
                        if !freqs.contains(&f) {
                            freqs.push(f);
                        }
                        inj.push((ei, f, x));
                    }
                }
                ElementKind::SaturableInductor { .. } => {
                    return Err(refuse(
                        c,
                        ei,
                        "a saturable inductor has no phasor steady state (its segments switch); start from rest",
                    ))
                }
                ElementKind::Nonlinear { .. } => {
                    return Err(refuse(
                        c,
                        ei,
                        "a nonlinear device (SPICE diode, arrester, B source) has no phasor steady state; start from rest",
                    ))
                }
                _ => {}
            }
        }
        let mut parts = Vec::with_capacity(freqs.len());
        for &f in &freqs {
            let w = 2.0 * std::f64::consts::PI * f;
            let mut y = assemble::matrix(c, &lay, w, &on);
            if f == 0.0 {
                for n in 1..c.node_count() {
                    let k = n - 1;
                    y[(k, k)] += C::new(GMIN, 0.0);
                }
            }
            let mut rhs = faer::Mat::<C>::zeros(lay.dim, 1);
            for &(ei, fi, x) in &inj {
                if fi != f {
                    continue;
                }
                match &c.elements[ei].kind {
                    ElementKind::VoltageSource { .. } => rhs[(lay.first(ei), 0)] += x,
                    ElementKind::CurrentSource { pos, neg, .. } => {
                        // w(t) flows from pos through the source to neg: into node neg
                        if let Some(k) = lay.node(*neg) {
                            rhs[(k, 0)] += x;
                        }
                        if let Some(k) = lay.node(*pos) {
                            rhs[(k, 0)] -= x;
                        }
                    }
                    _ => {}
                }
            }
            let sol = faer::linalg::solvers::Solve::solve(&y.partial_piv_lu(), &rhs);
            let v: Vec<C> = (0..lay.dim).map(|i| sol[(i, 0)]).collect();
            if !v.iter().all(|x| x.re.is_finite() && x.im.is_finite()) {
                return Err(CoreError::SingularAt { freq_hz: f });
            }
            parts.push((w, v));
        }
        let ss = SteadyState { lay, parts };
        ss.check_diodes(c)?;
        Ok(ss)
    }

    /// A DC-only state: the 0 Hz solution `v` (real values) of the layout `lay` (the DC operating
    /// point, `dc_op`).
    pub(super) fn dc(lay: Layout, v: Vec<C>) -> SteadyState {
        SteadyState {
            lay,
            parts: vec![(0.0, v)],
        }
    }

    /// The solutions: (angular frequency, rad/s; the unknowns' phasors).
    pub(crate) fn parts(&self) -> impl Iterator<Item = (f64, &[C])> {
        self.parts.iter().map(|(w, v)| (*w, v.as_slice()))
    }

    /// Node `n`'s phasor in the solution `v` of one frequency (0 for ground).
    pub(crate) fn node_phasor(&self, v: &[C], n: NodeId) -> C {
        self.lay.node(n).map_or(C::new(0.0, 0.0), |k| v[k])
    }

    /// Unknown `k` at time `t`, s.
    fn at(&self, k: usize, t: f64) -> f64 {
        self.parts
            .iter()
            .map(|(w, v)| (v[k] * C::from_polar(1.0, w * t)).re)
            .sum()
    }

    /// The time derivative of unknown `k` at time `t`, per second.
    fn rate(&self, k: usize, t: f64) -> f64 {
        self.parts
            .iter()
            .map(|(w, v)| (v[k] * C::new(0.0, *w) * C::from_polar(1.0, w * t)).re)
            .sum()
    }

    /// The node voltage `v(n)` at time `t`, V (0 for ground).
    pub fn voltage(&self, n: NodeId, t: f64) -> f64 {
        self.lay.node(n).map_or(0.0, |k| self.at(k, t))
    }

    /// `d v(n) / dt` at time `t`, V/s.
    pub(crate) fn voltage_rate(&self, n: NodeId, t: f64) -> f64 {
        self.lay.node(n).map_or(0.0, |k| self.rate(k, t))
    }

    /// Branch current `j` of element `ei` (an inductor's current a -> b, a voltage source's, the
    /// `j`-th branch of coupled R-L branches) at time `t`, A.
    pub(crate) fn branch_current(&self, ei: usize, j: usize, t: f64) -> f64 {
        self.at(self.lay.first(ei) + j, t)
    }

    /// The lowest nonzero frequency's period, s (`None` for a DC-only state).
    fn period(&self) -> Option<f64> {
        self.parts
            .iter()
            .map(|(w, _)| *w)
            .filter(|w| *w > 0.0)
            .min_by(f64::total_cmp)
            .map(|w| 2.0 * std::f64::consts::PI / w)
    }

    /// Every diode (off in the solution) must stay below its forward voltage over a period.
    fn check_diodes(&self, c: &Circuit) -> Result<(), CoreError> {
        let period = self.period().unwrap_or(0.0);
        for (ei, e) in c.elements.iter().enumerate() {
            let (a, k, vf) = match &e.kind {
                ElementKind::Diode { anode, cathode, m } => (*anode, *cathode, m.vf),
                ElementKind::IgbtDiode {
                    collector,
                    emitter,
                    d,
                    ..
                } => (*emitter, *collector, d.vf),
                _ => continue,
            };
            for s in 0..256 {
                let t = period * f64::from(s) / 256.0;
                let v = self.voltage(a, t) - self.voltage(k, t);
                if v > vf.max(0.0) {
                    return Err(refuse(
                        c,
                        ei,
                        format!(
                            "it would conduct in the steady state ({v:.6e} V forward at t = {t:.6e} s); \
                             the steady start needs the diodes off"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}
