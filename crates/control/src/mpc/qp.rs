//! Dense, strictly convex quadratic programs `min 1/2 x'Hx + g'x  s.t.  A x <= b` by an exact primal
//! active-set method (range-space form), built once for a fixed `H` and `A` and solved many times for
//! changing `g` and `b`, warm-started from a feasible point (the MPC's shifted previous plan).
//!
//! Why our own solver: the MPC solves the same small dense QP (a handful of variables) every sample with
//! only `g` and `b` changing. An active-set method is exact (the answer satisfies the KKT conditions to
//! round-off, no interior-point tolerance), warm-starts naturally from the previous active set, and with
//! the Cholesky factor of `H` and `L^-1 A'` computed once it allocates nothing per solve. clarabel (an
//! interior-point solver, which cannot be warm-started) is the independent reference in the tests.
//!
//! Method (Nocedal & Wright, *Numerical Optimization*, 2nd ed., Algorithm 16.3): from a feasible `x` and a
//! working set `W` of active, linearly independent constraints, solve the equality-constrained step
//! `min q(x+p) s.t. a_i'p = 0 (i in W)`; with `H = L L'`, `t = L^-1 (Hx+g)` and `v_i = L^-1 a_i` the
//! multipliers solve `S lambda = -V_W' t` with `S = V_W' V_W`, and `p = -L^-T (t + V_W lambda)`. A zero
//! step with all `lambda >= 0` is optimal; a negative multiplier drops its constraint; otherwise the
//! longest feasible step along `p` is taken and the blocking constraint joins `W`.

// Dense numerical kernels read most clearly with explicit indices.
#![allow(clippy::needless_range_loop)]

use crate::ControlError;
use nalgebra::DMatrix;

/// How a solve went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct QpInfo {
    /// Active-set iterations (steps, additions and removals).
    pub iterations: usize,
    /// Constraints active at the optimum.
    pub active: usize,
    /// Constraints taken into the working set at the (warm) start.
    pub initial_active: usize,
}

/// A dense QP with fixed `H` (n x n, symmetric positive definite) and `A` (m x n); `g` and `b` are given
/// per solve. All workspace is allocated at construction; [`DenseQp::solve`] allocates nothing.
#[derive(Debug, Clone)]
pub struct DenseQp {
    n: usize,
    m: usize,
    /// `H`, row-major.
    h: Vec<f64>,
    /// Lower Cholesky factor of `H`, row-major.
    l: Vec<f64>,
    /// Constraint rows `a_i`, row-major m x n.
    a: Vec<f64>,
    /// `v_i = L^-1 a_i`, row-major m x n.
    v: Vec<f64>,
    /// `|v_i|^2`.
    vnorm2: Vec<f64>,
    // workspace
    grad: Vec<f64>,
    t: Vec<f64>,
    p: Vec<f64>,
    work: Vec<usize>,
    in_work: Vec<bool>,
    s_chol: Vec<f64>,
    lambda: Vec<f64>,
    mult: Vec<f64>,
    /// Most iterations per solve.
    pub max_iterations: usize,
    /// Feasibility tolerance on `A x <= b` (absolute, in the units of `b`).
    pub feasibility_tol: f64,
}

impl DenseQp {
    /// Build the solver for Hessian `h` and constraint matrix `a` (may have zero rows).
    pub fn new(h: &DMatrix<f64>, a: &DMatrix<f64>) -> Result<Self, ControlError> {
        let n = h.nrows();
        if h.ncols() != n {
            return Err(ControlError::QpDimension {
                what: "H columns",
                got: h.ncols(),
                expected: n,
            });
        }
        if a.ncols() != n && a.nrows() > 0 {
            return Err(ControlError::QpDimension {
                what: "A columns",
                got: a.ncols(),
                expected: n,
            });
        }
        if h.iter().chain(a.iter()).any(|x| !x.is_finite()) {
            return Err(ControlError::QpNonFinite { what: "H or A" });
        }
        let m = a.nrows();
        let mut hv = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                // symmetrise: the caller's H may carry round-off asymmetry
                hv[i * n + j] = 0.5 * (h[(i, j)] + h[(j, i)]);
            }
        }
        let mut l = hv.clone();
        cholesky_in_place(&mut l, n)?;
        let mut av = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                av[i * n + j] = a[(i, j)];
            }
        }
        let mut v = av.clone();
        for i in 0..m {
            forward_solve(&l, n, &mut v[i * n..(i + 1) * n]);
        }
        let vnorm2 = (0..m)
            .map(|i| dot(&v[i * n..(i + 1) * n], &v[i * n..(i + 1) * n]))
            .collect();
        Ok(DenseQp {
            n,
            m,
            h: hv,
            l,
            a: av,
            v,
            vnorm2,
            grad: vec![0.0; n],
            t: vec![0.0; n],
            p: vec![0.0; n],
            work: Vec::with_capacity(n),
            in_work: vec![false; m],
            s_chol: vec![0.0; n * n],
            lambda: vec![0.0; n],
            mult: vec![0.0; m],
            max_iterations: 50 * (n + m).max(1),
            feasibility_tol: 1e-9,
        })
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of inequality constraints.
    pub fn m(&self) -> usize {
        self.m
    }

    /// The working set at the optimum of the last solve (constraint indices, in the order they joined).
    pub fn active_set(&self) -> &[usize] {
        &self.work
    }

    /// The Lagrange multipliers of the last solve (length m; zero for inactive constraints).
    pub fn multipliers(&self) -> &[f64] {
        &self.mult
    }

    /// Solve for gradient term `g` (length n) and bounds `b` (length m; `+inf` allowed for an inactive
    /// row). `x` holds a feasible starting point on entry (the warm start) and the optimum on return.
    /// Constraints active at the start (within the feasibility tolerance) form the initial working set.
    pub fn solve(&mut self, g: &[f64], b: &[f64], x: &mut [f64]) -> Result<QpInfo, ControlError> {
        let (n, m) = (self.n, self.m);
        if g.len() != n {
            return Err(ControlError::QpDimension {
                what: "g",
                got: g.len(),
                expected: n,
            });
        }
        if b.len() != m {
            return Err(ControlError::QpDimension {
                what: "b",
                got: b.len(),
                expected: m,
            });
        }
        if x.len() != n {
            return Err(ControlError::QpDimension {
                what: "x",
                got: x.len(),
                expected: n,
            });
        }
        if g.iter().chain(x.iter()).any(|v| !v.is_finite()) || b.iter().any(|v| v.is_nan()) {
            return Err(ControlError::QpNonFinite {
                what: "g, b or the start x",
            });
        }
        // Feasibility of the start and the initial working set.
        let mut worst = (0usize, 0.0f64);
        for i in 0..m {
            let r = dot(&self.a[i * n..(i + 1) * n], x) - b[i];
            if r > worst.1 {
                worst = (i, r);
            }
        }
        if m > 0 && worst.1 > self.feasibility_tol * (1.0 + b[worst.0].abs()) {
            return Err(ControlError::QpInfeasibleStart {
                constraint: worst.0,
                violation: worst.1,
            });
        }
        self.work.clear();
        self.in_work.iter_mut().for_each(|w| *w = false);
        for i in 0..m {
            if self.work.len() == n {
                break;
            }
            let r = dot(&self.a[i * n..(i + 1) * n], x) - b[i];
            if r.abs() <= self.feasibility_tol * (1.0 + b[i].abs()) && self.try_append(i) {
                self.work.push(i);
                self.in_work[i] = true;
            }
        }
        let initial_active = self.work.len();
        let mut iterations = 0;
        // True once x minimises q on the current working set (a full step was taken): the multipliers
        // decide, whatever round-off remains in the recomputed step.
        let mut at_eqp_min = false;
        loop {
            if iterations >= self.max_iterations {
                return Err(ControlError::QpIterationLimit { iterations });
            }
            iterations += 1;
            self.step_direction(g, x);
            let pnorm = self.p.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let xnorm = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if !pnorm.is_finite() {
                return Err(ControlError::QpNonFinite { what: "step" });
            }
            if at_eqp_min || pnorm <= 1e-13 * (1.0 + xnorm) {
                // Stationary on the working set: check the multipliers.
                let k = self.work.len();
                let mut most_neg = (usize::MAX, 0.0f64);
                for j in 0..k {
                    if self.lambda[j] < most_neg.1 {
                        most_neg = (j, self.lambda[j]);
                    }
                }
                let scale = 1e-12 * (1.0 + self.grad.iter().fold(0.0f64, |a, v| a.max(v.abs())));
                if most_neg.0 == usize::MAX || most_neg.1 >= -scale {
                    self.mult.iter_mut().for_each(|v| *v = 0.0);
                    for j in 0..k {
                        self.mult[self.work[j]] = self.lambda[j].max(0.0);
                    }
                    return Ok(QpInfo {
                        iterations,
                        active: k,
                        initial_active,
                    });
                }
                let drop = self.work.remove(most_neg.0);
                self.in_work[drop] = false;
                at_eqp_min = false;
                continue;
            }
            // Longest feasible step along p.
            let mut alpha = 1.0;
            let mut blocking = usize::MAX;
            for i in 0..m {
                if self.in_work[i] || b[i] == f64::INFINITY {
                    continue;
                }
                let ai = &self.a[i * n..(i + 1) * n];
                let ap = dot(ai, &self.p);
                if ap > 1e-14 * self.vnorm2[i].sqrt().max(1e-300) * pnorm {
                    let slack = (b[i] - dot(ai, x)).max(0.0);
                    let ai_step = slack / ap;
                    if ai_step < alpha {
                        alpha = ai_step;
                        blocking = i;
                    }
                }
            }
            for (xi, pi) in x.iter_mut().zip(&self.p) {
                *xi += alpha * pi;
            }
            if blocking != usize::MAX {
                if self.work.len() >= n {
                    // n independent constraints already fix x: a further blocking one is degenerate.
                    return Err(ControlError::QpDegenerate { active: n });
                }
                self.work.push(blocking);
                self.in_work[blocking] = true;
            }
            at_eqp_min = blocking == usize::MAX;
        }
    }

    /// Whether constraint `i` is linearly independent of the working set (checked by appending a row to
    /// the Cholesky factor of `S = V_W' V_W`).
    fn try_append(&mut self, i: usize) -> bool {
        let n = self.n;
        let k = self.work.len();
        if k == 0 {
            return self.vnorm2[i] > 1e-24;
        }
        self.factor_s();
        // z = L_S^-1 (V_W' v_i)
        let vi = &self.v[i * n..(i + 1) * n];
        for j in 0..k {
            let wj = self.work[j];
            self.lambda[j] = dot(&self.v[wj * n..(wj + 1) * n], vi);
        }
        forward_solve_k(&self.s_chol, n, k, &mut self.lambda[..k]);
        let z2: f64 = self.lambda[..k].iter().map(|z| z * z).sum();
        self.vnorm2[i] - z2 > 1e-10 * self.vnorm2[i]
    }

    /// Cholesky of `S = V_W' V_W` into `s_chol` (leading k x k block, row stride n).
    fn factor_s(&mut self) {
        let n = self.n;
        let k = self.work.len();
        for r in 0..k {
            for c in 0..=r {
                let (wr, wc) = (self.work[r], self.work[c]);
                self.s_chol[r * n + c] =
                    dot(&self.v[wr * n..(wr + 1) * n], &self.v[wc * n..(wc + 1) * n]);
            }
        }
        for j in 0..k {
            let mut d = self.s_chol[j * n + j];
            for q in 0..j {
                d -= self.s_chol[j * n + q] * self.s_chol[j * n + q];
            }
            // Independence is maintained by construction; guard against round-off anyway.
            let d = d.max(1e-300).sqrt();
            self.s_chol[j * n + j] = d;
            for r in j + 1..k {
                let mut s = self.s_chol[r * n + j];
                for q in 0..j {
                    s -= self.s_chol[r * n + q] * self.s_chol[j * n + q];
                }
                self.s_chol[r * n + j] = s / d;
            }
        }
    }

    /// The equality-constrained step `p` and the working-set multipliers `lambda` at `x`.
    fn step_direction(&mut self, g: &[f64], x: &[f64]) {
        let n = self.n;
        let k = self.work.len();
        for i in 0..n {
            self.grad[i] = dot(&self.h[i * n..(i + 1) * n], x) + g[i];
        }
        self.t.copy_from_slice(&self.grad);
        forward_solve(&self.l, n, &mut self.t);
        if k > 0 {
            self.factor_s();
            for j in 0..k {
                let wj = self.work[j];
                self.lambda[j] = -dot(&self.v[wj * n..(wj + 1) * n], &self.t);
            }
            forward_solve_k(&self.s_chol, n, k, &mut self.lambda[..k]);
            backward_solve_k(&self.s_chol, n, k, &mut self.lambda[..k]);
        }
        // p = -L^-T (t + V_W lambda)
        self.p.copy_from_slice(&self.t);
        for j in 0..k {
            let wj = self.work[j];
            let lj = self.lambda[j];
            for (pi, vi) in self.p.iter_mut().zip(&self.v[wj * n..(wj + 1) * n]) {
                *pi += lj * vi;
            }
        }
        backward_solve_t(&self.l, n, &mut self.p);
        self.p.iter_mut().for_each(|v| *v = -*v);
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// In-place lower Cholesky of a row-major n x n matrix (upper part zeroed).
fn cholesky_in_place(m: &mut [f64], n: usize) -> Result<(), ControlError> {
    let scale = (0..n).fold(0.0f64, |a, i| a.max(m[i * n + i].abs()));
    for j in 0..n {
        let mut d = m[j * n + j];
        for q in 0..j {
            d -= m[j * n + q] * m[j * n + q];
        }
        if d <= 1e-14 * scale || !d.is_finite() {
            return Err(ControlError::QpNotPositiveDefinite { index: j, pivot: d });
        }
        let d = d.sqrt();
        m[j * n + j] = d;
        for r in j + 1..n {
            let mut s = m[r * n + j];
            for q in 0..j {
                s -= m[r * n + q] * m[j * n + q];
            }
            m[r * n + j] = s / d;
        }
        for c in j + 1..n {
            m[j * n + c] = 0.0;
        }
    }
    Ok(())
}

/// Solve `L y = b` in place (L lower, row-major n x n).
fn forward_solve(l: &[f64], n: usize, b: &mut [f64]) {
    forward_solve_k(l, n, n, b);
}

/// Solve `L y = b` in place for the leading k x k block of a row-stride-n lower factor.
fn forward_solve_k(l: &[f64], n: usize, k: usize, b: &mut [f64]) {
    for i in 0..k {
        let mut s = b[i];
        for j in 0..i {
            s -= l[i * n + j] * b[j];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solve `L' y = b` in place for the leading k x k block.
fn backward_solve_k(l: &[f64], n: usize, k: usize, b: &mut [f64]) {
    for i in (0..k).rev() {
        let mut s = b[i];
        for j in i + 1..k {
            s -= l[j * n + i] * b[j];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solve `L' y = b` in place (full n x n).
fn backward_solve_t(l: &[f64], n: usize, b: &mut [f64]) {
    backward_solve_k(l, n, n, b);
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers in [-1, 1) (SplitMix64), so the tests need no extra crate.
    pub(crate) struct Rng(pub u64);
    impl Rng {
        pub(crate) fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    /// Reference by enumeration: every subset of at most n constraints taken as equalities, the
    /// equality-constrained QP solved by LU on its KKT matrix, and the one subset whose point is feasible
    /// with non-negative multipliers returned (unique for a strictly convex QP).
    pub(crate) fn kkt_enumeration(
        h: &DMatrix<f64>,
        g: &[f64],
        a: &DMatrix<f64>,
        b: &[f64],
    ) -> Vec<f64> {
        let n = h.nrows();
        let m = a.nrows();
        let mut best: Option<(f64, Vec<f64>)> = None;
        let mut subset: Vec<usize> = Vec::new();
        fn rec(
            start: usize,
            subset: &mut Vec<usize>,
            n: usize,
            m: usize,
            f: &mut dyn FnMut(&[usize]),
        ) {
            f(subset);
            if subset.len() == n {
                return;
            }
            for i in start..m {
                subset.push(i);
                rec(i + 1, subset, n, m, f);
                subset.pop();
            }
        }
        let mut visit = |w: &[usize]| {
            let k = w.len();
            let mut kkt = DMatrix::<f64>::zeros(n + k, n + k);
            let mut rhs = nalgebra::DVector::<f64>::zeros(n + k);
            kkt.view_mut((0, 0), (n, n)).copy_from(h);
            for (j, &i) in w.iter().enumerate() {
                for c in 0..n {
                    kkt[(n + j, c)] = a[(i, c)];
                    kkt[(c, n + j)] = a[(i, c)];
                }
                rhs[n + j] = b[i];
            }
            for c in 0..n {
                rhs[c] = -g[c];
            }
            let Some(sol) = kkt.lu().solve(&rhs) else {
                return;
            };
            let x: Vec<f64> = (0..n).map(|c| sol[c]).collect();
            let feasible =
                (0..m).all(|i| (0..n).map(|c| a[(i, c)] * x[c]).sum::<f64>() <= b[i] + 1e-9);
            let dual_ok = (0..k).all(|j| sol[n + j] >= -1e-9);
            if feasible && dual_ok {
                let obj: f64 = 0.5
                    * (0..n)
                        .map(|r| x[r] * (0..n).map(|c| h[(r, c)] * x[c]).sum::<f64>())
                        .sum::<f64>()
                    + (0..n).map(|c| g[c] * x[c]).sum::<f64>();
                if best.as_ref().is_none_or(|(o, _)| obj < *o) {
                    best = Some((obj, x));
                }
            }
        };
        rec(0, &mut subset, n, m, &mut visit);
        best.expect("the reference enumeration found no KKT point")
            .1
    }

    /// clarabel (interior point, tight tolerances) on the same QP: an independent solver as reference.
    pub(crate) fn clarabel_solve(
        h: &DMatrix<f64>,
        g: &[f64],
        a: &DMatrix<f64>,
        b: &[f64],
    ) -> Vec<f64> {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::{
            DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
        };
        let n = h.nrows();
        let m = a.nrows();
        // upper triangle of H in CSC
        let mut pcol = vec![0usize];
        let mut prow = Vec::new();
        let mut pval = Vec::new();
        for c in 0..n {
            for r in 0..=c {
                prow.push(r);
                pval.push(0.5 * (h[(r, c)] + h[(c, r)]));
            }
            pcol.push(prow.len());
        }
        let p = CscMatrix::new(n, n, pcol, prow, pval);
        let mut acol = vec![0usize];
        let mut arow = Vec::new();
        let mut aval = Vec::new();
        for c in 0..n {
            for r in 0..m {
                arow.push(r);
                aval.push(a[(r, c)]);
            }
            acol.push(arow.len());
        }
        let amat = CscMatrix::new(m, n, acol, arow, aval);
        let cones = [NonnegativeConeT(m)];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-12)
            .tol_gap_rel(1e-12)
            .tol_feas(1e-12)
            .tol_ktratio(1e-10)
            .max_iter(200)
            .build()
            .unwrap();
        let mut solver = DefaultSolver::new(&p, g, &amat, b, &cones, settings).unwrap();
        solver.solve();
        assert!(
            matches!(
                solver.solution.status,
                SolverStatus::Solved | SolverStatus::AlmostSolved
            ),
            "clarabel: {:?}",
            solver.solution.status
        );
        solver.solution.x.clone()
    }

    fn random_problem(
        rng: &mut Rng,
        n: usize,
        m: usize,
    ) -> (DMatrix<f64>, Vec<f64>, DMatrix<f64>, Vec<f64>) {
        let r = DMatrix::from_fn(n + 2, n, |_, _| rng.next());
        let h = r.transpose() * &r + DMatrix::identity(n, n) * 0.05;
        let g: Vec<f64> = (0..n).map(|_| 3.0 * rng.next()).collect();
        let a = DMatrix::from_fn(m, n, |_, _| rng.next());
        // x = 0 is feasible (b >= 0), and the constraints are tight enough to bind
        let b: Vec<f64> = (0..m).map(|_| 0.1 + 0.5 * (rng.next() + 1.0)).collect();
        (h, g, a, b)
    }

    fn max_diff(x: &[f64], y: &[f64]) -> f64 {
        x.iter()
            .zip(y)
            .fold(0.0f64, |a, (p, q)| a.max((p - q).abs()))
    }

    #[test]
    fn random_qps_match_kkt_enumeration_and_clarabel() {
        let mut rng = Rng(7);
        let mut with_active = 0;
        for case in 0..40 {
            let n = 2 + case % 4;
            let m = 3 + case % 6;
            let (h, g, a, b) = random_problem(&mut rng, n, m);
            let mut qp = DenseQp::new(&h, &a).unwrap();
            let mut x = vec![0.0; n];
            let info = qp.solve(&g, &b, &mut x).unwrap();
            with_active += usize::from(info.active > 0);
            let x_enum = kkt_enumeration(&h, &g, &a, &b);
            let x_cl = clarabel_solve(&h, &g, &a, &b);
            assert!(
                max_diff(&x, &x_enum) < 1e-9,
                "case {case}: active set {x:?} vs enumeration {x_enum:?}"
            );
            assert!(
                max_diff(&x, &x_cl) < 1e-6,
                "case {case}: active set {x:?} vs clarabel {x_cl:?}"
            );
        }
        assert!(
            with_active >= 30,
            "only {with_active} of 40 random problems had active constraints"
        );
    }

    #[test]
    fn unconstrained_optimum_is_minus_h_inverse_g() {
        let h = DMatrix::from_row_slice(2, 2, &[4.0, 1.0, 1.0, 3.0]);
        let a = DMatrix::<f64>::zeros(0, 2);
        let mut qp = DenseQp::new(&h, &a).unwrap();
        let mut x = [10.0, -3.0];
        qp.solve(&[1.0, 2.0], &[], &mut x).unwrap();
        // H^-1 = [3 -1; -1 4]/11
        assert!((x[0] - (-(3.0 - 2.0) / 11.0)).abs() < 1e-14, "{x:?}");
        assert!((x[1] - (-(-1.0 + 8.0) / 11.0)).abs() < 1e-14, "{x:?}");
    }

    #[test]
    fn warm_start_from_the_optimum_takes_one_iteration_and_agrees() {
        let mut rng = Rng(11);
        let (h, g, a, b) = random_problem(&mut rng, 5, 10);
        let mut qp = DenseQp::new(&h, &a).unwrap();
        let mut cold = vec![0.0; 5];
        let ci = qp.solve(&g, &b, &mut cold).unwrap();
        let mut warm = cold.clone();
        let wi = qp.solve(&g, &b, &mut warm).unwrap();
        assert!(ci.active > 0);
        assert_eq!(wi.iterations, 1, "{wi:?}");
        assert!(max_diff(&cold, &warm) < 1e-12);
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let h = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let a = DMatrix::<f64>::zeros(0, 2);
        assert!(matches!(
            DenseQp::new(&h, &a),
            Err(ControlError::QpNotPositiveDefinite { .. })
        ));
        let h = DMatrix::<f64>::identity(2, 2);
        let a = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let mut qp = DenseQp::new(&h, &a).unwrap();
        let mut x = [2.0, 0.0];
        assert!(matches!(
            qp.solve(&[0.0, 0.0], &[1.0], &mut x),
            Err(ControlError::QpInfeasibleStart { constraint: 0, .. })
        ));
        assert!(matches!(
            qp.solve(&[0.0], &[1.0], &mut x),
            Err(ControlError::QpDimension { .. })
        ));
    }
}
