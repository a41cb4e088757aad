//! The benchmark circuit shared by `benches/three_phase.rs` (criterion) and `examples/bench_once.rs`:
//! three-phase 11 kV 50 Hz source, RL source impedance (0.5 ohm, 5 mH), grounded-star RL load
//! (20 ohm, 30 mH), the three bus voltages probed.

// The phase loop indexes three parallel arrays.
#![allow(clippy::needless_range_loop)]

use emt_core::*;

/// The circuit simulated with `opts`; returns the simulation and the bus nodes.
pub fn build(opts: SimOptions) -> (Simulation, [NodeId; 3]) {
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
    let mut sim = Simulation::new(c, opts).unwrap();
    for b in bus {
        sim.add_probe(Probe::Voltage(b, g)).unwrap();
    }
    (sim, bus)
}
