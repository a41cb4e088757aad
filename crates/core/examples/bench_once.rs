//! Run the benchmark circuit once (1 s at 1 us) and print the wall time; for `perf stat -e task-clock`.
//! The circuit is the criterion benchmark's (`benches/common/three_phase.rs`).
use emt_core::*;

#[path = "../benches/common/three_phase.rs"]
mod circuit;

fn main() {
    let mut o = SimOptions::new(1e-6);
    // `bench_once nomerge` keeps the series R-L nodes as unknowns (9 unknowns instead of 0)
    o.merge_series = std::env::args().nth(1).as_deref() != Some("nomerge");
    let (mut sim, bus) = circuit::build(o);
    let t0 = std::time::Instant::now();
    let st = sim.run(1.0, &mut [], &mut NullSink).unwrap();
    eprintln!(
        "wall {:.4} s, {} steps, v(a) = {:.3}",
        t0.elapsed().as_secs_f64(),
        st.steps,
        sim.node_voltage(bus[0])
    );
}
