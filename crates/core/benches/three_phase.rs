//! Benchmark: three-phase 11 kV 50 Hz source, RL source impedance (0.5 ohm, 5 mH), grounded-star RL load
//! (20 ohm, 30 mH), 1 s simulated at dt = 1 us (one million steps), three bus voltages probed into a
//! null sink. Target: <= 0.1 s wall time on one core. The peers on the same circuit (see
//! /work/shared/PERFORMANCE-FACTS.md): ngspice 39 about 4 s, DPsim about 1 s.

use criterion::{criterion_group, criterion_main, Criterion};
use emt_core::*;

#[path = "common/three_phase.rs"]
mod circuit;

fn build() -> (Simulation, [NodeId; 3]) {
    circuit::build(SimOptions::new(1e-6))
}

fn bench(cr: &mut Criterion) {
    let mut grp = cr.benchmark_group("three_phase_11kV_rl");
    grp.sample_size(10);
    grp.bench_function("1s_at_1us", |b| {
        b.iter_batched(
            || build().0,
            |mut sim| {
                let st = sim.run(1.0, &mut [], &mut NullSink).unwrap();
                assert_eq!(st.steps, 1_000_000);
                sim
            },
            criterion::BatchSize::PerIteration,
        )
    });
    grp.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
