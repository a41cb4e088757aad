//! The MPC's per-sample work (observer update, QP assembly and the warm-started active-set solve)
//! allocates nothing once the controller is built: counted by dhat's global allocator (testing mode)
//! over a closed-loop run with active constraints. No libtest harness (its threads would be counted).

use emt_control::mpc::{Mpc, MpcConfig, StateSpace};
use nalgebra::DMatrix;

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

fn count() -> u64 {
    dhat::HeapStats::get().total_blocks
}

fn main() {
    let _profiler = dhat::Profiler::builder().testing().build();
    let a = DMatrix::from_row_slice(2, 2, &[-0.0587, -0.0278, 0.0156, 0.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.25, 0.0]);
    let c = DMatrix::from_row_slice(1, 2, &[-0.0935, 0.2992]);
    let model = StateSpace::zoh(&a, &b, &c, 10.0).unwrap();
    let mut cfg = MpcConfig::siso(30, 7, 0.0);
    cfg.u_min = vec![-0.8];
    cfg.u_max = vec![7.2];
    cfg.du_min = vec![-3.0];
    cfg.du_max = vec![3.0];
    let mut mpc = Mpc::new(model.clone(), cfg).unwrap();
    let (mut x0, mut x1, mut y) = (0.0, 0.0, 0.0);
    let mut active = 0;
    let before = count();
    for _ in 0..150 {
        let u = mpc.step(&[y], &[4.0]).unwrap()[0];
        active += mpc.last_qp_info().active;
        let n0 = model.a[(0, 0)] * x0 + model.a[(0, 1)] * x1 + model.b[(0, 0)] * u;
        let n1 = model.a[(1, 0)] * x0 + model.a[(1, 1)] * x1 + model.b[(1, 0)] * u;
        (x0, x1) = (n0, n1);
        y = model.c[(0, 0)] * x0 + model.c[(0, 1)] * x1;
    }
    let allocs = count() - before;
    assert!(active > 0, "the run must exercise active constraints");
    assert_eq!(allocs, 0, "{allocs} allocations in 150 MPC samples");
    println!("mpc_step_allocates_nothing: 150 samples, {active} active constraints in total, 0 allocations");
}
