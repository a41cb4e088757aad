//! The condensed QP of the MPC, built once: the prediction matrices (`Psi`, the step coefficients,
//! `Theta`), the Hessian `Theta' Q Theta + W` and the constraint rows. Builds matrices only: no state,
//! no solving.

use super::{MpcConfig, StateSpace};
use nalgebra::{DMatrix, DVector};

/// What a constraint row bounds, to rebuild its right-hand side each sample.
#[derive(Debug, Clone, Copy)]
pub(super) enum Row {
    /// A move of one input at most `du_max`.
    DuMax {
        /// The input.
        input: usize,
    },
    /// A move of one input at least `du_min`.
    DuMin {
        /// The input.
        input: usize,
    },
    /// The input after move `l`, `u_prev + sum_(i<=l) du_i`, at most `u_max`.
    UMax {
        /// The input.
        input: usize,
    },
    /// The input after move `l` at least `u_min`.
    UMin {
        /// The input.
        input: usize,
    },
    /// A predicted output at most its soft upper bound plus the slack.
    YMax {
        /// Prediction row (`j * ny + output`).
        row: usize,
        /// The output.
        output: usize,
    },
    /// A predicted output at least its soft lower bound minus the slack.
    YMin {
        /// Prediction row (`j * ny + output`).
        row: usize,
        /// The output.
        output: usize,
    },
    /// The slack is not negative.
    Slack,
}

/// The prediction `Y = Psi x + Gamma u(k-1) + d + Theta dU` over the horizon and the QP Hessian.
pub(super) struct Prediction {
    /// `[C A; C A^2; ...]` (P ny x nx).
    pub psi: DMatrix<f64>,
    /// Step coefficients `S_1..S_P` stacked (P ny x nu).
    pub gamma: DMatrix<f64>,
    /// `Theta` (P ny x M nu).
    pub theta: DMatrix<f64>,
    /// `Theta' Q` (M nu x P ny).
    pub theta_t_q: DMatrix<f64>,
    /// The QP Hessian `Theta' Q Theta + W`, plus the slack weight when soft bounds are set
    /// (n_var x n_var).
    pub h: DMatrix<f64>,
    /// Input moves in the decision vector (M nu).
    pub n_moves: usize,
    /// Decision variables: the moves and the slack, if any.
    pub n_var: usize,
}

impl Prediction {
    /// The prediction matrices and Hessian of `model` with the (checked) settings `cfg`.
    pub(super) fn new(model: &StateSpace, cfg: &MpcConfig) -> Prediction {
        let (nx, nu, ny) = (model.nx(), model.nu(), model.ny());
        let (p, m) = (cfg.prediction_horizon, cfg.control_horizon);
        let mut psi = DMatrix::<f64>::zeros(p * ny, nx);
        let mut gamma = DMatrix::<f64>::zeros(p * ny, nu);
        let mut ak = model.a.clone(); // A^j
        let mut s_acc = DMatrix::<f64>::zeros(ny, nu); // S_j = sum_{q<j} C A^q B
        let mut cak = model.c.clone(); // C A^(j-1)
        for j in 0..p {
            s_acc += &cak * &model.b;
            cak = &cak * &model.a;
            psi.view_mut((j * ny, 0), (ny, nx))
                .copy_from(&(&model.c * &ak));
            gamma.view_mut((j * ny, 0), (ny, nu)).copy_from(&s_acc);
            ak = &ak * &model.a;
        }
        let n_moves = m * nu;
        let mut theta = DMatrix::<f64>::zeros(p * ny, n_moves);
        for j in 0..p {
            for l in 0..m.min(j + 1) {
                // y(k+j+1) depends on du(k+l) through S_(j+1-l)
                let idx = j - l; // S_(j-l+1) is gamma block j-l
                theta
                    .view_mut((j * ny, l * nu), (ny, nu))
                    .copy_from(&gamma.view((idx * ny, 0), (ny, nu)));
            }
        }
        let qdiag = DVector::from_fn(p * ny, |i, _| cfg.output_weight[i % ny]);
        let theta_t_q = theta.transpose() * DMatrix::from_diagonal(&qdiag);
        let soft = cfg.soft_output.is_some();
        let n_var = n_moves + usize::from(soft);
        let mut h = DMatrix::<f64>::zeros(n_var, n_var);
        h.view_mut((0, 0), (n_moves, n_moves))
            .copy_from(&(&theta_t_q * &theta));
        for i in 0..n_moves {
            h[(i, i)] += cfg.move_weight[i % nu];
        }
        if let Some(s) = &cfg.soft_output {
            h[(n_moves, n_moves)] = s.weight;
        }

        Prediction {
            psi,
            gamma,
            theta,
            theta_t_q,
            h,
            n_moves,
            n_var,
        }
    }
}

/// The constraint rows (finite bounds only) and their matrix `A` of `A dU <= b`, for `n_moves` moves
/// of `nu` inputs (and a slack when `n_var > n_moves`) predicting `ny` outputs through `theta`.
pub(super) fn constraint_rows(
    theta: &DMatrix<f64>,
    cfg: &MpcConfig,
    nu: usize,
    ny: usize,
    n_moves: usize,
    n_var: usize,
) -> (Vec<Row>, DMatrix<f64>) {
    let (p, m) = (cfg.prediction_horizon, cfg.control_horizon);
    let mut rows = Vec::new();
    let mut arows: Vec<Vec<f64>> = Vec::new();
    for l in 0..m {
        for j in 0..nu {
            let col = l * nu + j;
            let mut unit = vec![0.0; n_var];
            unit[col] = 1.0;
            if cfg.du_max[j].is_finite() {
                rows.push(Row::DuMax { input: j });
                arows.push(unit.clone());
            }
            if cfg.du_min[j].is_finite() {
                rows.push(Row::DuMin { input: j });
                arows.push(unit.iter().map(|v| -v).collect());
            }
            let mut cum = vec![0.0; n_var];
            for i in 0..=l {
                cum[i * nu + j] = 1.0;
            }
            if cfg.u_max[j].is_finite() {
                rows.push(Row::UMax { input: j });
                arows.push(cum.clone());
            }
            if cfg.u_min[j].is_finite() {
                rows.push(Row::UMin { input: j });
                arows.push(cum.iter().map(|v| -v).collect());
            }
        }
    }
    if let Some(s) = &cfg.soft_output {
        for j in 0..p {
            for o in 0..ny {
                let r = j * ny + o;
                let mut row: Vec<f64> = (0..n_var)
                    .map(|c| if c < n_moves { theta[(r, c)] } else { -1.0 })
                    .collect();
                if s.y_max[o].is_finite() {
                    rows.push(Row::YMax { row: r, output: o });
                    arows.push(row.clone());
                }
                if s.y_min[o].is_finite() {
                    for (c, v) in row.iter_mut().enumerate() {
                        if c < n_moves {
                            *v = -*v;
                        }
                    }
                    rows.push(Row::YMin { row: r, output: o });
                    arows.push(row);
                }
            }
        }
        let mut row = vec![0.0; n_var];
        row[n_moves] = -1.0;
        rows.push(Row::Slack);
        arows.push(row);
    }
    let amat = DMatrix::from_fn(arows.len(), n_var, |r, c| arows[r][c]);
    (rows, amat)
}
