//! Benchmark: three-phase 11 kV 50 Hz source, RL source impedance (0.5 ohm, 5 mH), grounded-star RL load
#![allow(clippy::needless_range_loop)]
//! (20 ohm, 30 mH), 1 s simulated at dt = 1 us (one million steps), three bus voltages probed into a
//! null sink. Target: <= 0.1 s wall time on one core. The peers on the same circuit (see
//! /work/shared/PERFORMANCE-FACTS.md): ngspice 39 about 4 s, DPsim about 1 s.

use criterion::{criterion_group, criterion_main, Criterion};
use emt_core::*;

fn build() -> (Simulation, [NodeId; 3]) {
    let g = NodeId::GROUND;
    let mut c = Circuit::new();
    let s = [c.node("sa"), c.node("sb"), c.node("sc")];
    let m = [c.node("ma"), c.node("mb"), c.node("mc")];
    let bus = [c.node("a"), c.node("b"), c.node("c")];
    let ld = [c.node("la"), c.node("lb"), c.node("lc")];
    c.add_three_phase_source("VS", s, g, 11e3, 50.0, 0.0)
        .unwrap();
    for p in 0..3 {
        c.add_resistor(&format!("Rs{p}"), s[p], m[p], 0.5).unwrap();
        c.add_inductor(&format!("Ls{p}"), m[p], bus[p], 5e-3, None)
            .unwrap();
        c.add_resistor(&format!("Rl{p}"), bus[p], ld[p], 20.0)
            .unwrap();
        c.add_inductor(&format!("Ll{p}"), ld[p], g, 30e-3, None)
            .unwrap();
    }
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    for b in bus {
        sim.add_probe(Probe::Voltage(b, g));
    }
    (sim, bus)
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
