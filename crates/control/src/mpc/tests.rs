//! Tests of the MPC, through its public API only, against independent references: direct simulation
//! of the model, KKT enumeration and clarabel for the QP, the cold start for the warm start.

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
