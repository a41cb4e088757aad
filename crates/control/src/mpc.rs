//! Constrained linear model predictive control: a condensed QP in the input moves solved every sample by
//! an exact, warm-started active-set method ([`qp::DenseQp`]), offset-free through an integrating output
//! disturbance estimated with the model states by a steady-state Kalman filter.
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

pub mod qp;

use nalgebra::{DMatrix, DVector};
pub use qp::{DenseQp, QpInfo};

use crate::ControlError;

/// A discrete-time state-space model `x[k+1] = A x[k] + B u[k]`, `y[k] = C x[k]` with sample time `ts`.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// State matrix (nx x nx).
    pub a: DMatrix<f64>,
    /// Input matrix (nx x nu).
    pub b: DMatrix<f64>,
    /// Output matrix (ny x nx).
    pub c: DMatrix<f64>,
    /// Sample time in s.
    pub ts: f64,
}

impl StateSpace {
    /// A discrete model given directly.
    pub fn discrete(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        ts: f64,
    ) -> Result<Self, ControlError> {
        let nx = a.nrows();
        if nx == 0 || a.ncols() != nx {
            return Err(ControlError::MpcModel(format!(
                "A must be square and non-empty, got {}x{}",
                a.nrows(),
                a.ncols()
            )));
        }
        if b.nrows() != nx || b.ncols() == 0 {
            return Err(ControlError::MpcModel(format!(
                "B must have {nx} rows and at least one column, got {}x{}",
                b.nrows(),
                b.ncols()
            )));
        }
        if c.ncols() != nx || c.nrows() == 0 {
            return Err(ControlError::MpcModel(format!(
                "C must have {nx} columns and at least one row, got {}x{}",
                c.nrows(),
                c.ncols()
            )));
        }
        if !(ts.is_finite() && ts > 0.0) {
            return Err(ControlError::MpcModel(format!(
                "sample time must be positive, got {ts}"
            )));
        }
        if a.iter()
            .chain(b.iter())
            .chain(c.iter())
            .any(|v| !v.is_finite())
        {
            return Err(ControlError::MpcModel(
                "non-finite entry in A, B or C".into(),
            ));
        }
        Ok(StateSpace { a, b, c, ts })
    }

    /// The zero-order-hold discretisation at `ts` (s) of the continuous model `dx/dt = A x + B u`,
    /// `y = C x`: `Ad = e^(A ts)`, `Bd = int_0^ts e^(A s) ds B`, from the exponential of the block matrix
    /// `[[A, B], [0, 0]] ts`.
    pub fn zoh(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        c: &DMatrix<f64>,
        ts: f64,
    ) -> Result<Self, ControlError> {
        // validate shapes with a placeholder discrete model first
        StateSpace::discrete(a.clone(), b.clone(), c.clone(), ts)?;
        let (nx, nu) = (a.nrows(), b.ncols());
        let mut m = DMatrix::<f64>::zeros(nx + nu, nx + nu);
        m.view_mut((0, 0), (nx, nx)).copy_from(&(a * ts));
        m.view_mut((0, nx), (nx, nu)).copy_from(&(b * ts));
        let e = m.exp();
        StateSpace::discrete(
            e.view((0, 0), (nx, nx)).into_owned(),
            e.view((0, nx), (nx, nu)).into_owned(),
            c.clone(),
            ts,
        )
    }

    /// Number of states.
    pub fn nx(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs.
    pub fn nu(&self) -> usize {
        self.b.ncols()
    }
    /// Number of outputs.
    pub fn ny(&self) -> usize {
        self.c.nrows()
    }
}

/// Soft output bounds: violations cost `weight * e^2` with one slack `e` shared by all outputs and samples.
#[derive(Debug, Clone, PartialEq)]
pub struct SoftOutputBounds {
    /// Lower bound per output (`-inf` for none).
    pub y_min: Vec<f64>,
    /// Upper bound per output (`+inf` for none).
    pub y_max: Vec<f64>,
    /// Penalty on the squared slack (positive).
    pub weight: f64,
}

/// Noise intensities of the steady-state Kalman filter on the disturbance-augmented model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverWeights {
    /// Process-noise variance on each model state.
    pub process: f64,
    /// Variance of the random walk driving each output disturbance.
    pub disturbance: f64,
    /// Measurement-noise variance on each output.
    pub measurement: f64,
}

impl Default for ObserverWeights {
    fn default() -> Self {
        ObserverWeights {
            process: 1e-3,
            disturbance: 1.0,
            measurement: 1.0,
        }
    }
}

/// MPC settings. Vectors sized per input (`nu`) or per output (`ny`); bounds may be infinite.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcConfig {
    /// Prediction horizon P (samples).
    pub prediction_horizon: usize,
    /// Control horizon M (samples, 1 <= M <= P).
    pub control_horizon: usize,
    /// Output weight per output (Q diagonal, >= 0, not all zero).
    pub output_weight: Vec<f64>,
    /// Move-suppression weight per input (W diagonal, >= 0; 0 allowed when Theta has full column rank).
    pub move_weight: Vec<f64>,
    /// Input lower bounds per input.
    pub u_min: Vec<f64>,
    /// Input upper bounds per input.
    pub u_max: Vec<f64>,
    /// Input-rate lower bound per input, per sample (<= 0).
    pub du_min: Vec<f64>,
    /// Input-rate upper bound per input, per sample (>= 0).
    pub du_max: Vec<f64>,
    /// Optional soft output bounds.
    pub soft_output: Option<SoftOutputBounds>,
    /// Kalman-filter noise intensities.
    pub observer: ObserverWeights,
}

impl MpcConfig {
    /// A single-input single-output configuration with no constraints.
    pub fn siso(prediction_horizon: usize, control_horizon: usize, move_weight: f64) -> Self {
        MpcConfig {
            prediction_horizon,
            control_horizon,
            output_weight: vec![1.0],
            move_weight: vec![move_weight],
            u_min: vec![f64::NEG_INFINITY],
            u_max: vec![f64::INFINITY],
            du_min: vec![f64::NEG_INFINITY],
            du_max: vec![f64::INFINITY],
            soft_output: None,
            observer: ObserverWeights::default(),
        }
    }
}

/// What a constraint row bounds, to rebuild its right-hand side each sample.
#[derive(Debug, Clone, Copy)]
enum Row {
    DuMax(usize),
    DuMin(usize),
    /// input j, move index l: sum_(i<=l) du_i,j <= u_max - u_prev
    UMax(usize),
    UMin(usize),
    /// prediction row index (j*ny + o), output o
    YMax(usize, usize),
    YMin(usize, usize),
    Slack,
}

/// A constrained MPC controller. Build once with [`Mpc::new`], then call [`Mpc::step`] every sample.
#[derive(Debug, Clone)]
pub struct Mpc {
    model: StateSpace,
    cfg: MpcConfig,
    /// `[C A; C A^2; ...]` (P ny x nx).
    psi: DMatrix<f64>,
    /// step coefficients `S_1..S_P` stacked (P ny x nu).
    gamma: DMatrix<f64>,
    /// `Theta` (P ny x M nu).
    theta: DMatrix<f64>,
    /// `Theta' Q` (M nu x P ny).
    theta_t_q: DMatrix<f64>,
    qp: DenseQp,
    rows: Vec<Row>,
    n_moves: usize,
    n_var: usize,
    /// Kalman gain on the augmented state [x; d] ((nx+ny) x ny).
    kalman: DMatrix<f64>,
    // state
    x_hat: DVector<f64>,
    d_hat: DVector<f64>,
    u_prev: Vec<f64>,
    u: Vec<f64>,
    plan: Vec<f64>,
    have_plan: bool,
    sample: u64,
    info: QpInfo,
    // workspace
    free: Vec<f64>,
    err: Vec<f64>,
    g: Vec<f64>,
    bvec: Vec<f64>,
    x0: Vec<f64>,
    innov: Vec<f64>,
    xz: Vec<f64>,
}

fn config(key: &'static str, message: impl Into<String>) -> ControlError {
    ControlError::MpcConfig {
        key,
        message: message.into(),
    }
}

impl Mpc {
    /// Build the controller: prediction matrices, the QP (Hessian factorised once), the Kalman gain.
    /// The initial estimate is `x = 0`, `d = 0` and the previous input `u = 0` (deviation variables at
    /// the operating point); see [`Mpc::set_state`].
    pub fn new(model: StateSpace, cfg: MpcConfig) -> Result<Self, ControlError> {
        let (nx, nu, ny) = (model.nx(), model.nu(), model.ny());
        let (p, m) = (cfg.prediction_horizon, cfg.control_horizon);
        if p == 0 {
            return Err(config("prediction_horizon", "must be at least 1"));
        }
        if m == 0 || m > p {
            return Err(config(
                "control_horizon",
                format!("must be between 1 and P = {p}, got {m}"),
            ));
        }
        let check_len = |key: &'static str, v: &[f64], n: usize| {
            if v.len() == n {
                Ok(())
            } else {
                Err(config(key, format!("needs {n} values, got {}", v.len())))
            }
        };
        check_len("output_weight", &cfg.output_weight, ny)?;
        check_len("move_weight", &cfg.move_weight, nu)?;
        check_len("u_min", &cfg.u_min, nu)?;
        check_len("u_max", &cfg.u_max, nu)?;
        check_len("du_min", &cfg.du_min, nu)?;
        check_len("du_max", &cfg.du_max, nu)?;
        if cfg
            .output_weight
            .iter()
            .any(|w| !(w.is_finite() && *w >= 0.0))
            || cfg.output_weight.iter().all(|w| *w == 0.0)
        {
            return Err(config(
                "output_weight",
                "must be finite, >= 0 and not all zero",
            ));
        }
        if cfg
            .move_weight
            .iter()
            .any(|w| !(w.is_finite() && *w >= 0.0))
        {
            return Err(config("move_weight", "must be finite and >= 0"));
        }
        for j in 0..nu {
            if cfg.u_min[j].is_nan() || cfg.u_max[j].is_nan() || cfg.u_min[j] >= cfg.u_max[j] {
                return Err(config(
                    "u_min",
                    format!(
                        "input {j}: need u_min < u_max, got {} and {}",
                        cfg.u_min[j], cfg.u_max[j]
                    ),
                ));
            }
            if cfg.du_min[j].is_nan()
                || cfg.du_max[j].is_nan()
                || cfg.du_min[j] > 0.0
                || cfg.du_max[j] < 0.0
                || cfg.du_min[j] == cfg.du_max[j]
            {
                return Err(config(
                    "du_min",
                    format!(
                        "input {j}: need du_min <= 0 <= du_max, du_min < du_max, got {} and {}",
                        cfg.du_min[j], cfg.du_max[j]
                    ),
                ));
            }
        }
        if let Some(s) = &cfg.soft_output {
            check_len("soft_output.y_min", &s.y_min, ny)?;
            check_len("soft_output.y_max", &s.y_max, ny)?;
            if !(s.weight.is_finite() && s.weight > 0.0) {
                return Err(config("soft_output.weight", "must be positive"));
            }
            if (0..ny)
                .any(|o| s.y_min[o].is_nan() || s.y_max[o].is_nan() || s.y_min[o] >= s.y_max[o])
            {
                return Err(config(
                    "soft_output.y_min",
                    "need y_min < y_max for every output",
                ));
            }
        }
        let w = cfg.observer;
        let observer_ok = w.process >= 0.0
            && w.disturbance > 0.0
            && w.measurement > 0.0
            && [w.process, w.disturbance, w.measurement]
                .iter()
                .all(|v| v.is_finite());
        if !observer_ok {
            return Err(config(
                "observer",
                "need process >= 0, disturbance > 0, measurement > 0",
            ));
        }

        // Prediction matrices.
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

        // Constraint rows (finite bounds only).
        let mut rows = Vec::new();
        let mut arows: Vec<Vec<f64>> = Vec::new();
        for l in 0..m {
            for j in 0..nu {
                let col = l * nu + j;
                let mut unit = vec![0.0; n_var];
                unit[col] = 1.0;
                if cfg.du_max[j].is_finite() {
                    rows.push(Row::DuMax(j));
                    arows.push(unit.clone());
                }
                if cfg.du_min[j].is_finite() {
                    rows.push(Row::DuMin(j));
                    arows.push(unit.iter().map(|v| -v).collect());
                }
                let mut cum = vec![0.0; n_var];
                for i in 0..=l {
                    cum[i * nu + j] = 1.0;
                }
                if cfg.u_max[j].is_finite() {
                    rows.push(Row::UMax(j));
                    arows.push(cum.clone());
                }
                if cfg.u_min[j].is_finite() {
                    rows.push(Row::UMin(j));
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
                        rows.push(Row::YMax(r, o));
                        arows.push(row.clone());
                    }
                    if s.y_min[o].is_finite() {
                        for (c, v) in row.iter_mut().enumerate() {
                            if c < n_moves {
                                *v = -*v;
                            }
                        }
                        rows.push(Row::YMin(r, o));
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

        let kalman = kalman_gain(&model, w)?;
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
                Row::DuMax(j) => self.cfg.du_max[j],
                Row::DuMin(j) => -self.cfg.du_min[j],
                Row::UMax(j) => self.cfg.u_max[j] - self.u_prev[j],
                Row::UMin(j) => self.u_prev[j] - self.cfg.u_min[j],
                Row::YMax(r, o) => soft.map_or(f64::INFINITY, |s| s.y_max[o]) - self.free[r],
                Row::YMin(r, o) => self.free[r] - soft.map_or(f64::NEG_INFINITY, |s| s.y_min[o]),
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
                if let Row::YMax(r, _) | Row::YMin(r, _) = *row {
                    let sign = if matches!(row, Row::YMax(..)) {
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

/// Steady-state Kalman gain (filter form, `z+ = z- + K (y - C z-)`) of the model augmented with an
/// integrating output disturbance, from the discrete Riccati equation iterated to convergence.
fn kalman_gain(model: &StateSpace, w: ObserverWeights) -> Result<DMatrix<f64>, ControlError> {
    let (nx, ny) = (model.nx(), model.ny());
    let nz = nx + ny;
    let mut az = DMatrix::<f64>::identity(nz, nz);
    az.view_mut((0, 0), (nx, nx)).copy_from(&model.a);
    let mut cz = DMatrix::<f64>::zeros(ny, nz);
    cz.view_mut((0, 0), (ny, nx)).copy_from(&model.c);
    cz.view_mut((0, nx), (ny, ny))
        .copy_from(&DMatrix::identity(ny, ny));
    let q = DMatrix::from_fn(nz, nz, |i, j| {
        if i != j {
            0.0
        } else if i < nx {
            w.process
        } else {
            w.disturbance
        }
    });
    let r = DMatrix::<f64>::identity(ny, ny) * w.measurement;
    let mut p = q.clone();
    for _ in 0..200_000 {
        let s = &cz * &p * cz.transpose() + &r;
        let s_inv = s
            .try_inverse()
            .ok_or_else(|| ControlError::MpcObserver("innovation covariance is singular".into()))?;
        let k = &p * cz.transpose() * &s_inv;
        let p_post = &p - &k * &cz * &p;
        let p_next = &az * &p_post * az.transpose() + &q;
        let delta = (&p_next - &p).amax();
        let scale = p_next.amax().max(1e-300);
        p = p_next;
        if !delta.is_finite() {
            return Err(ControlError::MpcObserver(
                "the Riccati iteration diverged (is the model detectable?)".into(),
            ));
        }
        if delta <= 1e-13 * scale {
            let s = &cz * &p * cz.transpose() + &r;
            let s_inv = s.try_inverse().ok_or_else(|| {
                ControlError::MpcObserver("innovation covariance is singular".into())
            })?;
            return Ok(&p * cz.transpose() * s_inv);
        }
    }
    Err(ControlError::MpcObserver("the Riccati iteration did not converge (an eigenvalue of A at 1 makes the disturbance unobservable)".into()))
}

#[cfg(test)]
mod tests {
    use super::qp::tests::{clarabel_solve, kkt_enumeration};
    use super::*;

    /// The source's continuous tank model (equations 13-14), used as a realistic test model.
    fn tank_model(ts: f64) -> StateSpace {
        let a = DMatrix::from_row_slice(2, 2, &[-0.0587, -0.0278, 0.0156, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.25, 0.0]);
        let c = DMatrix::from_row_slice(1, 2, &[-0.0935, 0.2992]);
        StateSpace::zoh(&a, &b, &c, ts).unwrap()
    }

    /// Predicted outputs y(k+1..k+P) by direct simulation of the model (independent of Theta/Psi).
    fn simulate(
        model: &StateSpace,
        x0: &[f64],
        d: f64,
        u_prev: f64,
        moves: &[f64],
        p: usize,
    ) -> Vec<f64> {
        let mut x = DVector::from_column_slice(x0);
        let mut u = u_prev;
        let mut y = Vec::new();
        for j in 0..p {
            if j < moves.len() {
                u += moves[j];
            }
            x = &model.a * &x + &model.b * u;
            y.push((&model.c * &x)[0] + d);
        }
        y
    }

    /// The QP of the MPC rebuilt independently from simulated responses: H, g and the hard-constraint
    /// rows A dU <= b for input bounds and rate bounds.
    #[allow(clippy::too_many_arguments)]
    fn reference_qp(
        model: &StateSpace,
        x0: &[f64],
        d: f64,
        u_prev: f64,
        r: f64,
        p: usize,
        m: usize,
        w: f64,
    ) -> (DMatrix<f64>, Vec<f64>, DMatrix<f64>) {
        let free = simulate(model, x0, d, u_prev, &[], p);
        let mut theta = DMatrix::<f64>::zeros(p, m);
        for l in 0..m {
            let mut mv = vec![0.0; m];
            mv[l] = 1.0;
            let yl = simulate(model, x0, d, u_prev, &mv, p);
            for j in 0..p {
                theta[(j, l)] = yl[j] - free[j];
            }
        }
        let e = DVector::from_fn(p, |j, _| r - free[j]);
        let h = theta.transpose() * &theta + DMatrix::<f64>::identity(m, m) * w;
        let g: Vec<f64> = (-(theta.transpose() * e)).iter().copied().collect();
        (h, g, theta)
    }

    #[test]
    fn zoh_of_a_first_order_lag_is_exact() {
        let a = DMatrix::from_element(1, 1, -1.0 / 115.0);
        let b = DMatrix::from_element(1, 1, 2.688 / 115.0);
        let c = DMatrix::from_element(1, 1, 1.0);
        let m = StateSpace::zoh(&a, &b, &c, 10.0).unwrap();
        let ad = (-10.0f64 / 115.0).exp();
        assert!((m.a[(0, 0)] - ad).abs() < 1e-15);
        assert!((m.b[(0, 0)] - 2.688 * (1.0 - ad)).abs() < 1e-14);
        assert!(StateSpace::zoh(&a, &b, &c, 0.0).is_err());
        assert!(StateSpace::discrete(a.clone(), DMatrix::zeros(2, 1), c, 1.0).is_err());
    }

    #[test]
    fn unconstrained_mpc_equals_the_least_squares_solution() {
        let model = tank_model(10.0);
        let (p, m, w) = (12, 4, 0.3);
        let mut mpc = Mpc::new(model.clone(), MpcConfig::siso(p, m, w)).unwrap();
        let (x0, d, u_prev, r) = ([0.4, -1.2], 0.25, 0.7, 4.0);
        let plan = mpc.optimise(&x0, &[d], &[u_prev], &[r]).unwrap().to_vec();
        // min |e - Theta dU|^2 + w |dU|^2 as a stacked least-squares problem, solved by SVD.
        let free = simulate(&model, &x0, d, u_prev, &[], p);
        let (_, _, theta) = reference_qp(&model, &x0, d, u_prev, r, p, m, w);
        let mut big = DMatrix::<f64>::zeros(p + m, m);
        big.view_mut((0, 0), (p, m)).copy_from(&theta);
        big.view_mut((p, 0), (m, m))
            .copy_from(&(DMatrix::<f64>::identity(m, m) * w.sqrt()));
        let mut rhs = DVector::<f64>::zeros(p + m);
        for j in 0..p {
            rhs[j] = r - free[j];
        }
        let ls = big.svd(true, true).solve(&rhs, 1e-14).unwrap();
        for l in 0..m {
            assert!(
                (plan[l] - ls[l]).abs() < 1e-9 * (1.0 + ls[l].abs()),
                "move {l}: mpc {} vs LS {}",
                plan[l],
                ls[l]
            );
        }
        assert_eq!(mpc.last_qp_info().active, 0);
    }

    #[test]
    fn constrained_moves_equal_kkt_enumeration_and_clarabel() {
        let model = tank_model(10.0);
        let (p, m, w) = (15, 3, 0.05);
        let mut cfg = MpcConfig::siso(p, m, w);
        let (u_lo, u_hi, du_lo, du_hi) = (-0.5, 3.0, -1.0, 1.5);
        cfg.u_min = vec![u_lo];
        cfg.u_max = vec![u_hi];
        cfg.du_min = vec![du_lo];
        cfg.du_max = vec![du_hi];
        let mut mpc = Mpc::new(model.clone(), cfg).unwrap();
        let mut actives = 0;
        for (x0, d, u_prev, r) in [
            ([0.0, 0.0], 0.0, 0.0, 4.0),
            ([1.0, -2.0], 0.3, 2.5, 6.0),
            ([0.0, 3.0], -0.2, 0.0, -2.0),
        ] {
            let plan = mpc.optimise(&x0, &[d], &[u_prev], &[r]).unwrap().to_vec();
            actives += mpc.last_qp_info().active;
            let (h, g, _) = reference_qp(&model, &x0, d, u_prev, r, p, m, w);
            // rows: du <= du_hi, -du <= -du_lo, cumulative u <= u_hi - u_prev, -cum <= u_prev - u_lo
            let mut a = DMatrix::<f64>::zeros(4 * m, m);
            let mut b = vec![0.0; 4 * m];
            for l in 0..m {
                a[(4 * l, l)] = 1.0;
                b[4 * l] = du_hi;
                a[(4 * l + 1, l)] = -1.0;
                b[4 * l + 1] = -du_lo;
                for i in 0..=l {
                    a[(4 * l + 2, i)] = 1.0;
                    a[(4 * l + 3, i)] = -1.0;
                }
                b[4 * l + 2] = u_hi - u_prev;
                b[4 * l + 3] = u_prev - u_lo;
            }
            let x_enum = kkt_enumeration(&h, &g, &a, &b);
            let x_cl = clarabel_solve(&h, &g, &a, &b);
            for l in 0..m {
                assert!(
                    (plan[l] - x_enum[l]).abs() < 1e-6,
                    "move {l}: {plan:?} vs enumeration {x_enum:?}"
                );
                assert!(
                    (plan[l] - x_cl[l]).abs() < 1e-6,
                    "move {l}: {plan:?} vs clarabel {x_cl:?}"
                );
            }
        }
        assert!(
            actives >= 3,
            "the test problems must have active constraints, got {actives}"
        );
    }

    #[test]
    fn soft_output_bounds_match_clarabel() {
        let model = tank_model(10.0);
        let (p, m, w, rho) = (10, 3, 0.1, 1.0);
        let mut cfg = MpcConfig::siso(p, m, w);
        cfg.u_max = vec![2.0];
        cfg.soft_output = Some(SoftOutputBounds {
            y_min: vec![-0.5],
            y_max: vec![1.0],
            weight: rho,
        });
        let mut mpc = Mpc::new(model.clone(), cfg).unwrap();
        let (x0, d, u_prev, r) = ([0.0, 0.0], 0.0, 0.0, 3.0);
        let plan = mpc.optimise(&x0, &[d], &[u_prev], &[r]).unwrap().to_vec();
        let free = simulate(&model, &x0, d, u_prev, &[], p);
        let (h0, g0, theta) = reference_qp(&model, &x0, d, u_prev, r, p, m, w);
        let n = m + 1;
        let mut h = DMatrix::<f64>::zeros(n, n);
        h.view_mut((0, 0), (m, m)).copy_from(&h0);
        h[(m, m)] = rho;
        let mut g = g0.clone();
        g.push(0.0);
        let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
        for l in 0..m {
            let mut cum = vec![0.0; n];
            for c in cum.iter_mut().take(l + 1) {
                *c = 1.0;
            }
            rows.push((cum, 2.0 - u_prev));
        }
        for j in 0..p {
            let mut up: Vec<f64> = (0..m).map(|c| theta[(j, c)]).collect();
            up.push(-1.0);
            rows.push((up.clone(), 1.0 - free[j]));
            let mut lo: Vec<f64> = (0..m).map(|c| -theta[(j, c)]).collect();
            lo.push(-1.0);
            rows.push((lo, free[j] + 0.5));
        }
        let mut sl = vec![0.0; n];
        sl[m] = -1.0;
        rows.push((sl, 0.0));
        let a = DMatrix::from_fn(rows.len(), n, |r, c| rows[r].0[c]);
        let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
        let x_cl = clarabel_solve(&h, &g, &a, &b);
        for c in 0..n {
            assert!(
                (plan[c] - x_cl[c]).abs() < 1e-6,
                "var {c}: {plan:?} vs clarabel {x_cl:?}"
            );
        }
        assert!(
            plan[m] > 1e-3,
            "the soft bound should be violated here (slack {})",
            plan[m]
        );
    }

    #[test]
    fn offset_free_under_model_error_and_disturbance_with_bounds_respected() {
        let model = tank_model(10.0);
        let mut cfg = MpcConfig::siso(30, 7, 0.0);
        cfg.u_min = vec![-0.8];
        cfg.u_max = vec![7.2];
        let mut mpc = Mpc::new(model.clone(), cfg).unwrap();
        // plant: the model with 30 % more gain and a 0.5 output disturbance from sample 60
        let mut x = DVector::<f64>::zeros(2);
        let (mut y, r) = (0.0, 4.0);
        let mut iters_warm = 0;
        for k in 0..200 {
            let u = mpc.step(&[y], &[r]).unwrap()[0];
            assert!(
                (-0.8 - 1e-9..=7.2 + 1e-9).contains(&u),
                "sample {k}: u = {u}"
            );
            iters_warm += mpc.last_qp_info().iterations;
            x = &model.a * &x + &model.b * (1.3 * u);
            y = (&model.c * &x)[0] + if k >= 60 { 0.5 } else { 0.0 };
        }
        assert!((y - r).abs() < 1e-6, "offset {}", y - r);
        assert!(
            iters_warm < 200 * 3,
            "warm-started solves took {iters_warm} iterations in 200 samples"
        );
    }

    #[test]
    fn warm_start_gives_the_cold_start_solution() {
        let model = tank_model(10.0);
        let mut cfg = MpcConfig::siso(30, 7, 0.0);
        cfg.u_min = vec![-0.8];
        cfg.u_max = vec![7.2];
        cfg.du_max = vec![3.0];
        cfg.du_min = vec![-3.0];
        let mut mpc = Mpc::new(model.clone(), cfg).unwrap();
        let mut x = DVector::<f64>::zeros(2);
        let mut y = 0.0;
        for k in 0..60 {
            // a cold solve of the same problem by a copy whose plan is discarded
            let mut cold = mpc.clone();
            cold.have_plan = false;
            let u = mpc.step(&[y], &[4.0]).unwrap()[0];
            let uc = cold.step(&[y], &[4.0]).unwrap()[0];
            assert!((u - uc).abs() < 1e-9, "sample {k}: warm {u} vs cold {uc}");
            x = &model.a * &x + &model.b * u;
            y = (&model.c * &x)[0];
        }
    }

    #[test]
    fn bad_settings_are_errors() {
        let model = tank_model(10.0);
        assert!(matches!(
            Mpc::new(model.clone(), MpcConfig::siso(5, 6, 0.0)),
            Err(ControlError::MpcConfig {
                key: "control_horizon",
                ..
            })
        ));
        let mut cfg = MpcConfig::siso(5, 2, 0.0);
        cfg.u_min = vec![1.0];
        cfg.u_max = vec![0.0];
        assert!(matches!(
            Mpc::new(model.clone(), cfg),
            Err(ControlError::MpcConfig { .. })
        ));
        let mut cfg = MpcConfig::siso(5, 2, 0.0);
        cfg.u_min = vec![0.0];
        cfg.u_max = vec![1.0];
        let mut mpc = Mpc::new(model, cfg).unwrap();
        mpc.set_state(&[0.0, 0.0], &[0.0], &[5.0]);
        assert!(
            mpc.step(&[0.0], &[1.0]).is_ok(),
            "unlimited rate: the first move re-enters the box"
        );
        assert!(matches!(
            mpc.step(&[f64::NAN], &[1.0]),
            Err(ControlError::MpcInput { .. })
        ));
    }
}
