//! Device model parameters: switches, diodes, transformer windings and three-phase connections.

use crate::NodeId;

/// Ideal switch: resistance `ron` when closed, `roff` when open (ohm). `roff = f64::INFINITY` is an ideal
/// open circuit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchModel {
    /// On resistance, ohm (> 0).
    pub ron: f64,
    /// Off resistance, ohm (> ron, may be infinite).
    pub roff: f64,
}

impl Default for SwitchModel {
    fn default() -> Self {
        SwitchModel {
            ron: 1e-3,
            roff: 1e6,
        }
    }
}

/// Voltage-controlled switch (SPICE `S` element): turns on when the control voltage exceeds `vt + vh`
/// and off when it falls below `vt - vh` (V).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VSwitchModel {
    /// Threshold voltage, V.
    pub vt: f64,
    /// Hysteresis half-width, V (>= 0).
    pub vh: f64,
    /// On resistance, ohm.
    pub ron: f64,
    /// Off resistance, ohm.
    pub roff: f64,
}

/// Two-state piecewise-linear diode: on `v = vf + ron*i`, off `i = v/roff`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiodeModel {
    /// On resistance, ohm.
    pub ron: f64,
    /// Off resistance, ohm (may be infinite).
    pub roff: f64,
    /// Forward voltage, V.
    pub vf: f64,
}

impl Default for DiodeModel {
    fn default() -> Self {
        DiodeModel {
            ron: 1e-3,
            roff: 1e6,
            vf: 0.0,
        }
    }
}

/// One winding of a single-phase transformer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Winding {
    /// Positive (dotted) terminal.
    pub pos: NodeId,
    /// Negative terminal.
    pub neg: NodeId,
    /// Rated voltage, V; ratios of these set the turns ratios.
    pub v_rated: f64,
    /// Winding resistance, ohm.
    pub r: f64,
    /// Leakage inductance, H (referred to this winding).
    pub l_leak: f64,
}

/// Three-phase winding connection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Connection {
    /// Star with an isolated neutral (an internal node named `<name>.n<k>`, k = winding number from 1).
    Y,
    /// Star with the neutral grounded.
    Yg,
    /// Delta: the phase-a winding spans a->b, b spans b->c, c spans c->a.
    Delta,
}

/// One three-phase winding (side) of a three-phase transformer bank.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreePhaseWinding {
    /// Terminal nodes of phases a, b, c.
    pub abc: [NodeId; 3],
    /// Connection of the three single-phase windings.
    pub conn: Connection,
    /// Rated line-to-line voltage, V rms.
    pub v_ll_rated: f64,
    /// Resistance of each single-phase winding, ohm.
    pub r: f64,
    /// Leakage inductance of each single-phase winding, H.
    pub l_leak: f64,
}

/// One propagation mode of a distributed-parameter line (Bergeron model): surge impedance `zc`
/// (ohm, > 0), travel time `tau` (s, > 0, at least one time step) and the mode's total series
/// resistance `r` (ohm, >= 0), lumped as R/4, R/2, R/4 along the line (EMTP's constant-parameter
/// model; `r = 0` is the exact lossless line).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineMode {
    /// Surge impedance sqrt(L'/C'), ohm.
    pub zc: f64,
    /// Travel time length * sqrt(L' C'), s.
    pub tau: f64,
    /// Total series resistance R' * length, ohm.
    pub r: f64,
}

impl LineMode {
    /// The mode of per-metre series resistance `r` (ohm/m), inductance `l` (H/m) and shunt
    /// capacitance `c` (F/m) over `length` m.
    pub fn from_per_metre(r: f64, l: f64, c: f64, length: f64) -> LineMode {
        LineMode {
            zc: (l / c).sqrt(),
            tau: length * (l * c).sqrt(),
            r: r * length,
        }
    }
}

/// A line's modal data: `n` modes and the real `n x n` current transformation `ti` (row-major):
/// phase currents `i = Ti i_mode`, modal voltages `v_mode = Ti^T v` (so that `Tv = Ti^-T`).
#[derive(Debug, Clone, PartialEq)]
pub struct LineModel {
    /// The modes.
    pub modes: Vec<LineMode>,
    /// The current transformation, row-major `n x n` (row: conductor, column: mode).
    pub ti: Vec<f64>,
}

impl LineModel {
    /// A single conductor (one mode, `Ti = [1]`).
    pub fn single(mode: LineMode) -> LineModel {
        LineModel {
            modes: vec![mode],
            ti: vec![1.0],
        }
    }

    /// A transposed three-phase line from its positive-sequence (`r1`, `l1`, `c1`) and
    /// zero-sequence (`r0`, `l0`, `c0`) data per metre (ohm/m, H/m, F/m) over `length` m: the
    /// ground mode (the zero-sequence data) and two aerial modes (the positive-sequence data),
    /// through the orthonormal Clarke transformation (columns: 0, alpha, beta).
    pub fn transposed_three_phase(pos: [f64; 3], zero: [f64; 3], length: f64) -> LineModel {
        let (s3, s6, s2) = (3f64.sqrt(), 6f64.sqrt(), 2f64.sqrt());
        let m0 = LineMode::from_per_metre(zero[0], zero[1], zero[2], length);
        let m1 = LineMode::from_per_metre(pos[0], pos[1], pos[2], length);
        LineModel {
            modes: vec![m0, m1, m1],
            #[rustfmt::skip]
            ti: vec![
                1.0 / s3, 2.0 / s6, 0.0,
                1.0 / s3, -1.0 / s6, 1.0 / s2,
                1.0 / s3, -1.0 / s6, -1.0 / s2,
            ],
        }
    }

    /// Number of conductors (= modes).
    pub fn conductors(&self) -> usize {
        self.modes.len()
    }
}

/// Why phase matrices have no line model ([`LineModel::from_phase_matrices`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LineMatrixError {
    /// A matrix of the wrong size.
    #[error("{what} needs {n} x {n} = {} entries, got {got}", n * n)]
    Size {
        /// Which matrix.
        what: &'static str,
        /// Conductors.
        n: usize,
        /// Entries given.
        got: usize,
    },
    /// Not symmetric, not finite or not positive definite.
    #[error("{what} is not {why}")]
    Matrix {
        /// Which matrix.
        what: &'static str,
        /// "symmetric", "finite", "positive definite", ...
        why: &'static str,
    },
}

impl LineModel {
    /// The constant-parameter line of `n` conductors from its per-metre phase matrices (`n x n`,
    /// row-major: series resistance `r` ohm/m, inductance `l` H/m, Maxwell capacitance `c` F/m)
    /// over `length` m. The real modal transformation is the lossless one (the eigenvectors of
    /// `C L`, exact when R = 0 and for transposed lines); the modal resistances are the diagonal
    /// of `Ti^T R Ti`. Also returns the largest neglected coupling of that matrix,
    /// `max |Rm_jk| / sqrt(Rm_jj Rm_kk)` over `j != k` (0 when R is diagonal in the modes).
    pub fn from_phase_matrices(
        n: usize,
        (r, l, c): (&[f64], &[f64], &[f64]),
        length: f64,
    ) -> Result<(LineModel, f64), LineMatrixError> {
        use nalgebra::{DMatrix, SymmetricEigen};
        let mat = |what: &'static str, v: &[f64]| -> Result<DMatrix<f64>, LineMatrixError> {
            if v.len() != n * n {
                return Err(LineMatrixError::Size {
                    what,
                    n,
                    got: v.len(),
                });
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(LineMatrixError::Matrix {
                    what,
                    why: "finite",
                });
            }
            let m = DMatrix::from_row_slice(n, n, v);
            if m != m.transpose() {
                return Err(LineMatrixError::Matrix {
                    what,
                    why: "symmetric",
                });
            }
            Ok(m)
        };
        let (rm, lm, cm) = (mat("r", r)?, mat("l", l)?, mat("c", c)?);
        let pd = |what: &'static str, m: &DMatrix<f64>| {
            m.clone().cholesky().ok_or(LineMatrixError::Matrix {
                what,
                why: "positive definite",
            })
        };
        pd("l", &lm)?;
        let lc = pd("c", &cm)?.l();
        if (0..n).any(|k| rm[(k, k)] < 0.0) {
            return Err(LineMatrixError::Matrix {
                what: "r",
                why: "non-negative on its diagonal",
            });
        }
        // C L Ti = Ti diag(lambda) with Ti = Lc Q, Q the eigenvectors of Lc^T L Lc; then
        // Ti^-1 C Ti^-T = I (modal capacitance 1) and Ti^T L Ti = diag(lambda)
        let m = lc.transpose() * &lm * &lc;
        let not_finite = LineMatrixError::Matrix {
            what: "l",
            why: "of a size whose products stay finite",
        };
        if m.iter().any(|x| !x.is_finite()) {
            return Err(not_finite);
        }
        // a bounded iteration (nalgebra's default is unbounded)
        let eig = SymmetricEigen::try_new(m, f64::EPSILON, 1000).ok_or(not_finite)?;
        let mut ti = &lc * &eig.eigenvectors;
        let mut modes = Vec::with_capacity(n);
        let rmod = ti.transpose() * &rm * &ti;
        let mut worst = 0.0f64;
        for j in 0..n {
            for k in 0..n {
                if j != k {
                    let d = (rmod[(j, j)] * rmod[(k, k)]).sqrt();
                    if rmod[(j, k)] != 0.0 {
                        worst = worst.max(rmod[(j, k)].abs() / d);
                    }
                }
            }
        }
        for k in 0..n {
            let lam = eig.eigenvalues[k];
            if !(lam.is_finite() && lam > 0.0) {
                return Err(LineMatrixError::Matrix {
                    what: "l",
                    why: "positive definite with c (an eigenvalue of C L is not positive)",
                });
            }
            // scale column k to a largest entry of 1: Zc and R scale by d^2 (i_m' = i_m / d)
            let d = ti.column(k).amax();
            ti.column_mut(k).scale_mut(1.0 / d);
            let d2 = d * d;
            modes.push(LineMode {
                zc: lam.sqrt() / d2,
                tau: length * lam.sqrt(),
                r: rmod[(k, k)].max(0.0) * length / d2,
            });
        }
        let ti_rows: Vec<f64> = (0..n)
            .flat_map(|p| (0..n).map(move |k| (p, k)))
            .map(|(p, k)| ti[(p, k)])
            .collect();
        Ok((LineModel { modes, ti: ti_rows }, worst))
    }
}

/// What a linear controlled source (SPICE E, F, G, H) reads and what it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Controlled {
    /// E: voltage-controlled voltage source, `v(pos, neg) = gain v(cp, cn)`.
    Vcvs {
        /// Control node +.
        cp: NodeId,
        /// Control node -.
        cn: NodeId,
    },
    /// G: voltage-controlled current source, `gain v(cp, cn)` (S) from pos through the source to neg.
    Vccs {
        /// Control node +.
        cp: NodeId,
        /// Control node -.
        cn: NodeId,
    },
    /// F: current-controlled current source, `gain i(vsrc)` from pos through the source to neg.
    Cccs {
        /// The independent voltage source whose current controls it.
        vsrc: crate::ElementId,
    },
    /// H: current-controlled voltage source, `v(pos, neg) = gain i(vsrc)` (ohm).
    Ccvs {
        /// The independent voltage source whose current controls it.
        vsrc: crate::ElementId,
    },
}
