//! Constrained linear model predictive control: the controller [`Mpc`] and its per-sample work (estimate,
//! QP data, warm start); the model, settings, condensed QP matrices and observer design are in the
//! submodules. Nothing here allocates once the controller is built; no I/O.
//!
//! A condensed QP in the input moves is solved every sample by an exact, warm-started active-set method
//! ([`qp::DenseQp`]), offset-free through an integrating output disturbance estimated with the model
//! states by a steady-state Kalman filter.
//!
//! Formulation (all quantities in the model's units, usually deviation variables about an operating point):
//!
//! * model `x[k+1] = A x[k] + B u[k]`, `y[k] = C x[k] + d[k]`, `d[k+1] = d[k]` (the output disturbance `d`
//!   absorbs model error and unmeasured disturbances, which gives zero steady-state offset);
//! * decision vector `dU = [du(k), ..., du(k+M-1)]` (the delta-u form, `u(k+i) = u(k-1) + du(k) + ... +
//!   du(k+i)`, held after the control horizon `M`), plus one slack `e >= 0` when soft output bounds are set;
//! * prediction `Y = F + Theta dU` over the prediction horizon `P`, with the free response
//!   `F_j = C A^j x + S_j u(k-1) + d` and `Theta_(j,l) = S_(j-l)` (step-response coefficients `S_i =
//!   sum_(q<i) C A^q B`);
//! * cost `sum_j |r - y(k+j)|^2_Q + sum_l |du(k+l)|^2_W + rho e^2`, i.e. the QP
//!   `min 1/2 dU' H dU + g' dU` with `H = Theta' Q Theta + W`, `g = -Theta' Q (R - F)`;
//! * constraints `du_min <= du <= du_max`, `u_min <= u(k+i) <= u_max` (i < M, hence for all later
//!   samples), and `y_min - e <= y(k+j) <= y_max + e` when soft output bounds are given.
//!
//! The QP is solved exactly (KKT to round-off) every sample, started from the previous plan shifted by one
//! move, which is feasible for the hard constraints by construction; the first move is applied. No
//! unconstrained solution is ever clipped.

// Dense numerical kernels read most clearly with explicit indices.
#![allow(clippy::needless_range_loop)]

mod condense;
mod config;
mod model;
mod observer;
pub mod qp;
#[cfg(test)]
mod tests;

use condense::{constraint_rows, Prediction, Row};
use config::config;
pub use config::{MpcConfig, ObserverWeights, SoftOutputBounds, MAX_HORIZON};
pub use model::StateSpace;
use nalgebra::{DMatrix, DVector};
use observer::kalman_gain;
pub use qp::{DenseQp, QpInfo};

use crate::ControlError;

/// A constrained MPC controller. Build once with [`Mpc::new`], then call [`Mpc::step`] every sample.
#[derive(Debug, Clone)]
pub struct Mpc {
    /// The prediction model.
    model: StateSpace,
    /// The (checked) settings.
    cfg: MpcConfig,
    /// `[C A; C A^2; ...]` (P ny x nx).
    psi: DMatrix<f64>,
    /// Step coefficients `S_1..S_P` stacked (P ny x nu).
    gamma: DMatrix<f64>,
    /// `Theta` (P ny x M nu).
    theta: DMatrix<f64>,
    /// `Theta' Q` (M nu x P ny).
    theta_t_q: DMatrix<f64>,
    /// The QP (Hessian and constraint matrix factorised once).
    qp: DenseQp,
    /// What each constraint row bounds (the rows of the QP's `A`).
    rows: Vec<Row>,
    /// Input moves in the decision vector (M nu).
    n_moves: usize,
    /// Decision variables: the moves, and the slack when soft bounds are set.
    n_var: usize,
    /// Kalman gain on the augmented state [x; d] ((nx+ny) x ny).
    kalman: DMatrix<f64>,
    /// State estimate (nx).
    x_hat: DVector<f64>,
    /// Output-disturbance estimate (ny).
    d_hat: DVector<f64>,
    /// The input applied at the previous sample (nu).
    u_prev: Vec<f64>,
    /// The input of this sample (nu).
    u: Vec<f64>,
    /// The last optimal plan (n_var).
    plan: Vec<f64>,
    /// Whether `plan` can warm-start the next QP.
    have_plan: bool,
    /// Samples taken so far (for error messages).
    sample: u64,
    /// The last QP's statistics.
    info: QpInfo,
    /// Workspace: the free response (P ny).
    free: Vec<f64>,
    /// Workspace: the tracking error of the free response (P ny).
    err: Vec<f64>,
    /// Workspace: the QP's linear term (n_var).
    g: Vec<f64>,
    /// Workspace: the constraints' right-hand sides (one per row).
    bvec: Vec<f64>,
    /// Workspace: the QP's starting point (n_var).
    x0: Vec<f64>,
    /// Workspace: the innovation (ny).
    innov: Vec<f64>,
    /// Workspace: the estimate correction and the time update (nx + ny).
    xz: Vec<f64>,
}

impl Mpc {
    /// Build the controller: prediction matrices, the QP (Hessian factorised once), the Kalman gain.
    /// The initial estimate is `x = 0`, `d = 0` and the previous input `u = 0` (deviation variables at
    /// the operating point); see [`Mpc::set_state`].
    pub fn new(model: StateSpace, cfg: MpcConfig) -> Result<Self, ControlError> {
        let (nx, nu, ny) = (model.nx(), model.nu(), model.ny());
        cfg.check(nu, ny)?;
        let p = cfg.prediction_horizon;
        let Prediction {
            psi,
            gamma,
            theta,
            theta_t_q,
            h,
            n_moves,
            n_var,
        } = Prediction::new(&model, &cfg);
        let (rows, amat) = constraint_rows(&theta, &cfg, nu, ny, n_moves, n_var);
        let qp = DenseQp::new(&h, &amat).map_err(|e| match e {
            ControlError::QpNotPositiveDefinite { .. } => config(
                "move_weight",
                format!("the QP Hessian Theta'Q Theta + W is singular ({e}); raise the move weight or the output weight"),
            ),
            other => ControlError::MpcQp {
                sample: 0,
                source: Box::new(other),
            },
        })?;

        let kalman = kalman_gain(&model, cfg.observer)?;
        let nrows = rows.len();
        Ok(Mpc {
            psi,
            gamma,
            theta,
            theta_t_q,
            qp,
            rows,
            n_moves,
            n_var,
            kalman,
            x_hat: DVector::zeros(nx),
            d_hat: DVector::zeros(ny),
            u_prev: vec![0.0; nu],
            u: vec![0.0; nu],
            plan: vec![0.0; n_var],
            have_plan: false,
            sample: 0,
            info: QpInfo::default(),
            free: vec![0.0; p * ny],
            err: vec![0.0; p * ny],
            g: vec![0.0; n_var],
            bvec: vec![0.0; nrows],
            x0: vec![0.0; n_var],
            innov: vec![0.0; ny],
            xz: vec![0.0; nx + ny],
            model,
            cfg,
        })
    }

    /// The model the controller predicts with.
    pub fn model(&self) -> &StateSpace {
        &self.model
    }

    /// The settings.
    pub fn config(&self) -> &MpcConfig {
        &self.cfg
    }

    /// Set the a-priori state estimate, disturbance estimate and previous input (model units).
    pub fn set_state(&mut self, x: &[f64], d: &[f64], u_prev: &[f64]) {
        self.x_hat.iter_mut().zip(x).for_each(|(a, b)| *a = *b);
        self.d_hat.iter_mut().zip(d).for_each(|(a, b)| *a = *b);
        self.u_prev.copy_from_slice(u_prev);
        self.u.copy_from_slice(u_prev);
        self.have_plan = false;
    }

    /// The state estimate (a priori before [`Mpc::step`], then advanced by it).
    pub fn state_estimate(&self) -> (&[f64], &[f64]) {
        (self.x_hat.as_slice(), self.d_hat.as_slice())
    }

    /// The last optimal move plan `[du(k) .. du(k+M-1)]` (and the slack last, when soft bounds are set).
    pub fn plan(&self) -> &[f64] {
        &self.plan
    }

    /// The active-set statistics of the last QP.
    pub fn last_qp_info(&self) -> QpInfo {
        self.info
    }

    /// The prediction matrix `Theta` (P ny x M nu) and the free-response matrices `[C A^j]`, `[S_j]`.
    pub fn prediction_matrices(&self) -> (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>) {
        (&self.theta, &self.psi, &self.gamma)
    }

    /// One controller sample: correct the estimate with the measurement `y` (ny), solve the QP for the
    /// set point `r` (ny, held over the horizon), advance the estimate, and return the input `u(k)` (nu).
    pub fn step(&mut self, y: &[f64], r: &[f64]) -> Result<&[f64], ControlError> {
        let (nx, ny) = (self.model.nx(), self.model.ny());
        if y.len() != ny || y.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::MpcInput {
                sample: self.sample,
                message: format!("measurement must be {ny} finite values, got {y:?}"),
            });
        }
        // Measurement update of [x; d].
        for o in 0..ny {
            let mut yh = self.d_hat[o];
            for i in 0..nx {
                yh += self.model.c[(o, i)] * self.x_hat[i];
            }
            self.innov[o] = y[o] - yh;
        }
        for i in 0..nx + ny {
            let mut s = 0.0;
            for o in 0..ny {
                s += self.kalman[(i, o)] * self.innov[o];
            }
            self.xz[i] = s;
        }
        for i in 0..nx {
            self.x_hat[i] += self.xz[i];
        }
        for o in 0..ny {
            self.d_hat[o] += self.xz[nx + o];
        }
        self.optimise_current(r)?;
        // Apply the first move; time update.
        let nu = self.model.nu();
        for j in 0..nu {
            self.u[j] = self.u_prev[j] + self.plan[j];
        }
        for i in 0..nx {
            let mut s = 0.0;
            for q in 0..nx {
                s += self.model.a[(i, q)] * self.x_hat[q];
            }
            for j in 0..nu {
                s += self.model.b[(i, j)] * self.u[j];
            }
            self.xz[i] = s;
        }
        for i in 0..nx {
            self.x_hat[i] = self.xz[i];
        }
        self.u_prev.copy_from_slice(&self.u);
        self.sample += 1;
        Ok(&self.u)
    }

    /// Solve the QP for a given (filtered) state `x`, disturbance `d`, previous input `u_prev` and set
    /// point `r`, without touching the observer; returns the move plan. Used by [`Mpc::step`] and tests.
    pub fn optimise(
        &mut self,
        x: &[f64],
        d: &[f64],
        u_prev: &[f64],
        r: &[f64],
    ) -> Result<&[f64], ControlError> {
        self.x_hat.iter_mut().zip(x).for_each(|(a, b)| *a = *b);
        self.d_hat.iter_mut().zip(d).for_each(|(a, b)| *a = *b);
        if u_prev.len() != self.u_prev.len() {
            return Err(ControlError::MpcInput {
                sample: self.sample,
                message: "u_prev has the wrong length".into(),
            });
        }
        if self.u_prev != u_prev {
            self.have_plan = false;
        }
        self.u_prev.copy_from_slice(u_prev);
        self.optimise_current(r)?;
        Ok(&self.plan)
    }

    fn optimise_current(&mut self, r: &[f64]) -> Result<(), ControlError> {
        let (nx, nu, ny) = (self.model.nx(), self.model.nu(), self.model.ny());
        let p = self.cfg.prediction_horizon;
        if r.len() != ny || r.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::MpcInput {
                sample: self.sample,
                message: format!("set point must be {ny} finite values, got {r:?}"),
            });
        }
        // Free response and tracking error.
        for row in 0..p * ny {
            let o = row % ny;
            let mut f = self.d_hat[o];
            for i in 0..nx {
                f += self.psi[(row, i)] * self.x_hat[i];
            }
            for j in 0..nu {
                f += self.gamma[(row, j)] * self.u_prev[j];
            }
            self.free[row] = f;
            self.err[row] = r[o] - f;
        }
        for c in 0..self.n_moves {
            let mut s = 0.0;
            for row in 0..p * ny {
                s += self.theta_t_q[(c, row)] * self.err[row];
            }
            self.g[c] = -s;
        }
        if self.n_var > self.n_moves {
            self.g[self.n_moves] = 0.0;
        }
        // Right-hand sides.
        let soft = self.cfg.soft_output.as_ref();
        for (k, row) in self.rows.iter().enumerate() {
            self.bvec[k] = match *row {
                Row::DuMax { input: j } => self.cfg.du_max[j],
                Row::DuMin { input: j } => -self.cfg.du_min[j],
                Row::UMax { input: j } => self.cfg.u_max[j] - self.u_prev[j],
                Row::UMin { input: j } => self.u_prev[j] - self.cfg.u_min[j],
                Row::YMax { row: r, output: o } => {
                    soft.map_or(f64::INFINITY, |s| s.y_max[o]) - self.free[r]
                }
                Row::YMin { row: r, output: o } => {
                    self.free[r] - soft.map_or(f64::NEG_INFINITY, |s| s.y_min[o])
                }
                Row::Slack => 0.0,
            };
        }
        match self.solve_from(self.have_plan) {
            Err(ControlError::MpcQp { ref source, .. })
                if self.have_plan && matches!(**source, ControlError::QpInfeasibleStart { .. }) =>
            {
                self.solve_from(false)
            }
            other => other,
        }
    }

    /// Build the starting point (warm: the shifted plan; cold: the fastest move into the input box) and
    /// solve the QP whose `g` and `b` are already assembled.
    fn solve_from(&mut self, warm: bool) -> Result<(), ControlError> {
        let (nu, m) = (self.model.nu(), self.cfg.control_horizon);
        // Warm start: the previous plan shifted by one move (feasible for the hard constraints because
        // u_prev is the input that plan applied); else the fastest move into the input box.
        if warm {
            for l in 0..m {
                for j in 0..nu {
                    self.x0[l * nu + j] = if l + 1 < m {
                        self.plan[(l + 1) * nu + j]
                    } else {
                        0.0
                    };
                }
            }
        } else {
            for j in 0..nu {
                let mut level = self.u_prev[j];
                for l in 0..m {
                    let target = level.clamp(self.cfg.u_min[j], self.cfg.u_max[j]);
                    let du = (target - level).clamp(self.cfg.du_min[j], self.cfg.du_max[j]);
                    self.x0[l * nu + j] = du;
                    level += du;
                }
                if level < self.cfg.u_min[j] || level > self.cfg.u_max[j] || {
                    let first = self.u_prev[j] + self.x0[j];
                    first < self.cfg.u_min[j] - 1e-12 || first > self.cfg.u_max[j] + 1e-12
                } {
                    return Err(ControlError::MpcInfeasible {
                        sample: self.sample,
                        u_prev: self.u_prev.clone(),
                    });
                }
            }
        }
        if self.n_var > self.n_moves {
            // the smallest slack that makes the start feasible for the soft rows
            let mut e = 0.0f64;
            for (k, row) in self.rows.iter().enumerate() {
                if let Row::YMax { row: r, .. } | Row::YMin { row: r, .. } = *row {
                    let sign = if matches!(row, Row::YMax { .. }) {
                        1.0
                    } else {
                        -1.0
                    };
                    let mut ty = 0.0;
                    for c in 0..self.n_moves {
                        ty += self.theta[(r, c)] * self.x0[c];
                    }
                    e = e.max(sign * ty - self.bvec[k]);
                }
            }
            self.x0[self.n_moves] = e * (1.0 + 1e-9) + 1e-12;
        }
        let sample = self.sample;
        self.plan.copy_from_slice(&self.x0);
        let info = match self.qp.solve(&self.g, &self.bvec, &mut self.plan) {
            Ok(info) => info,
            Err(e) => {
                return Err(ControlError::MpcQp {
                    sample,
                    source: Box::new(e),
                })
            }
        };
        self.info = info;
        self.have_plan = true;
        Ok(())
    }
}
