//! Frequency scan: the complex (phasor) nodal solution of a [`Circuit`] at given frequencies and
//! the impedances seen from a port. Independent voltage sources are shorts (a branch row at value
//! 0), current sources open, switches and diodes in their initial state (time switches and
//! S switches as given, gate switches, IGBTs and diodes off: `Roff`), inductors, coupled groups,
//! transformers and controlled sources exactly as in their equations, and lines as the exact
//! distributed model of each mode (`docs/models.md`, "Frequency scan"). The matrix is solved by
//! faer's sparse LU (`sparse.rs`: the symbolic LU once per scan, the numeric one per point), or
//! on request by its dense LU; either with one step of iterative refinement.

pub(crate) mod assemble;
mod dc_op;
mod sparse;
mod steady;

pub use dc_op::{OpStats, OperatingPoint};
pub use nalgebra::Complex;
pub use steady::SteadyState;

use crate::{Circuit, CoreError, ElementId, NodeId};
use assemble::Layout;

/// Check the frequencies (finite, > 0) and a pair of nodes.
fn check(c: &Circuit, ports: &[(NodeId, NodeId)], freqs: &[f64]) -> Result<(), CoreError> {
    if let Some(f) = freqs.iter().find(|f| !(f.is_finite() && **f > 0.0)) {
        return Err(CoreError::InvalidOption {
            what: "frequency",
            reason: format!("{f} Hz: a scan frequency must be finite and > 0"),
        });
    }
    for &(a, b) in ports {
        for x in [a, b] {
            if x.index() >= c.node_count() {
                return Err(CoreError::UnknownId {
                    what: "node",
                    index: x.index(),
                });
            }
        }
    }
    Ok(())
}

/// How the scan solves each frequency point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Solver {
    /// The sparse LU: measured no slower than the dense one from 6 unknowns up (`docs/validation.md`,
    /// "Frequency scan"), so there is no size below which the dense LU is chosen.
    #[default]
    Auto,
    /// faer's dense LU with partial pivoting at every point, one step of iterative refinement
    /// (the reference the sparse path is tested against).
    Dense,
    /// faer's sparse LU: the symbolic factorisation once, the numeric one per point (partial
    /// pivoting), one step of iterative refinement.
    Sparse,
}

/// For each frequency of `freqs` (Hz), the voltages `v(o1) - v(o2)` of each pair of `outs` per
/// ampere injected into `port.0` and drawn from `port.1` (through the network outside): the
/// driving-point impedance when an output pair is the port itself, a transfer impedance
/// otherwise. Result: `[frequency][output]`, ohm. Gate switches and IGBTs are off.
///
/// # Errors
/// A frequency that is not finite and positive, a node that is not in the circuit, a port of
/// one node twice, or a matrix
/// that is singular at a frequency ([`CoreError::SingularAt`]: nodes without a path to ground
/// at that frequency, or a loop of voltage sources).
pub fn impedances(
    c: &Circuit,
    port: (NodeId, NodeId),
    outs: &[(NodeId, NodeId)],
    freqs: &[f64],
) -> Result<Vec<Vec<Complex<f64>>>, CoreError> {
    impedances_with(c, port, outs, freqs, &[], Solver::Auto)
}

/// [`impedances`] with the gate switches and IGBTs of `closed` conducting (`Ron`; the others
/// off), solved by `solver`.
///
/// # Errors
/// As [`impedances`], and an element of `closed` that is not in the circuit.
pub fn impedances_with(
    c: &Circuit,
    port: (NodeId, NodeId),
    outs: &[(NodeId, NodeId)],
    freqs: &[f64],
    closed: &[ElementId],
    solver: Solver,
) -> Result<Vec<Vec<Complex<f64>>>, CoreError> {
    check(c, &[port], freqs)?;
    if port.0 == port.1 {
        return Err(CoreError::InvalidOption {
            what: "port",
            reason: "its two nodes are the same".to_string(),
        });
    }
    check(c, outs, &[])?;
    let mut on = vec![false; c.elements.len()];
    for id in closed {
        match on.get_mut(id.index()) {
            Some(x) => *x = true,
            None => {
                return Err(CoreError::UnknownId {
                    what: "element",
                    index: id.index(),
                })
            }
        }
    }
    let lay = Layout::new(c);
    let mut rhs0 = faer::Mat::<Complex<f64>>::zeros(lay.dim, 1);
    if let Some(a) = lay.node(port.0) {
        rhs0[(a, 0)] += 1.0;
    }
    if let Some(b) = lay.node(port.1) {
        rhs0[(b, 0)] -= 1.0;
    }
    let at = |x: &faer::Mat<Complex<f64>>, n: NodeId| {
        lay.node(n).map_or(Complex::new(0.0, 0.0), |k| x[(k, 0)])
    };
    let dense = solver == Solver::Dense;
    let mut entries = Vec::new();
    let mut lu: Option<sparse::SparseLu> = None;
    let mut x = rhs0.clone();
    let mut res = Vec::with_capacity(freqs.len());
    for &f in freqs {
        let w = 2.0 * std::f64::consts::PI * f;
        let mut ok = true;
        if dense {
            let y = assemble::matrix(c, &lay, w, &on);
            // faer's blocked dense LU (partial pivoting; an exactly singular matrix gives
            // non-finite entries) and one step of iterative refinement, as the sparse path
            let lu = y.partial_piv_lu();
            x = faer::linalg::solvers::Solve::solve(&lu, &rhs0);
            let r = &rhs0 - &y * &x;
            x += faer::linalg::solvers::Solve::solve(&lu, &r);
        } else {
            assemble::entries(c, &lay, w, &on, &mut entries);
            if !lu.as_ref().is_some_and(|l| l.fits(&entries)) {
                lu = sparse::SparseLu::new(lay.dim, &entries);
            }
            x.as_mut().copy_from(rhs0.as_ref());
            ok = match lu.as_mut() {
                Some(l) => l.solve(&entries, &mut x),
                None => false,
            };
        }
        let finite = (0..lay.dim).all(|i| x[(i, 0)].re.is_finite() && x[(i, 0)].im.is_finite());
        if !(ok && finite) {
            return Err(CoreError::SingularAt { freq_hz: f });
        }
        res.push(outs.iter().map(|&(a, b)| at(&x, a) - at(&x, b)).collect());
    }
    Ok(res)
}

/// The driving-point impedance (ohm) seen between `port.0` and `port.1` at each frequency (Hz).
///
/// # Errors
/// As [`impedances`].
pub fn driving_point(
    c: &Circuit,
    port: (NodeId, NodeId),
    freqs: &[f64],
) -> Result<Vec<Complex<f64>>, CoreError> {
    Ok(impedances(c, port, &[port], freqs)?
        .into_iter()
        .map(|z| z[0])
        .collect())
}

/// The transfer impedance (ohm): `v(out.0) - v(out.1)` per ampere injected at `port`.
///
/// # Errors
/// As [`impedances`].
pub fn transfer(
    c: &Circuit,
    port: (NodeId, NodeId),
    out: (NodeId, NodeId),
    freqs: &[f64],
) -> Result<Vec<Complex<f64>>, CoreError> {
    Ok(impedances(c, port, &[out], freqs)?
        .into_iter()
        .map(|z| z[0])
        .collect())
}

/// A local extremum of |Z| on the scan grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resonance {
    /// The grid frequency, Hz.
    pub freq_hz: f64,
    /// |Z| there, ohm.
    pub z_mag: f64,
    /// `true`: a maximum of |Z| (parallel resonance); `false`: a minimum (series resonance).
    pub parallel: bool,
}

/// The interior local maxima and minima of |Z| over the grid `freqs` (strict on one side, so a
/// flat stretch gives one), in order of frequency.
pub fn resonances(freqs: &[f64], z: &[Complex<f64>]) -> Vec<Resonance> {
    let m: Vec<f64> = z.iter().map(|z| z.norm()).collect();
    let mut out = Vec::new();
    for i in 1..m.len().saturating_sub(1) {
        let (l, x, r) = (m[i - 1], m[i], m[i + 1]);
        let parallel = if x > l && x >= r {
            true
        } else if x < l && x <= r {
            false
        } else {
            continue;
        };
        out.push(Resonance {
            freq_hz: freqs[i],
            z_mag: x,
            parallel,
        });
    }
    out
}

/// `n >= 2` frequencies from `from` to `to` (Hz), evenly spaced or (with `log`) geometrically.
pub fn grid(from: f64, to: f64, n: usize, log: bool) -> Vec<f64> {
    let n = n.max(2);
    let d = (n - 1) as f64;
    (0..n)
        .map(|i| {
            let t = i as f64 / d;
            if i == n - 1 {
                to
            } else if log {
                from * (to / from).powf(t)
            } else {
                from + (to - from) * t
            }
        })
        .collect()
}
