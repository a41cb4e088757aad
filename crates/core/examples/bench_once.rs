//! Run the benchmark circuit once (1 s at 1 us) and print the wall time; for `perf stat -e task-clock`.
use emt_core::*;
fn main() {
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
    let mut o = SimOptions::new(1e-6);
    // `bench_once nomerge` keeps the series R-L nodes as unknowns (9 unknowns instead of 0)
    o.merge_series = std::env::args().nth(1).as_deref() != Some("nomerge");
    let mut sim = Simulation::new(c, o).unwrap();
    for b in bus {
        sim.add_probe(Probe::Voltage(b, g));
    }
    let t0 = std::time::Instant::now();
    let st = sim.run(1.0, &mut [], &mut NullSink).unwrap();
    eprintln!(
        "wall {:.4} s, {} steps, v(a) = {:.3}",
        t0.elapsed().as_secs_f64(),
        st.steps,
        sim.node_voltage(bus[0])
    );
}
