//! The ladder from /work/shared/PERFORMANCE-FACTS.md: single-phase, N sections (R-L series, C shunt, a
//! diode branch every 50th), 20 ms at 1 us. Prints wall time and run statistics. Usage: ladder [N].
use emt_core::*;
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let g = NodeId::GROUND;
    let mut c = Circuit::new();
    let src = c.node("src");
    c.add_voltage_source(
        "VS",
        src,
        g,
        Waveform::Sin {
            vo: 0.0,
            va: 325.0,
            freq: 50.0,
            td: 0.0,
            theta: 0.0,
            phase_deg: 0.0,
        },
    )
    .unwrap();
    let mut prev = src;
    for k in 0..n {
        let m = c.node(&format!("m{k}"));
        let nx = c.node(&format!("n{k}"));
        c.add_resistor(&format!("R{k}"), prev, m, 0.1).unwrap();
        c.add_inductor(&format!("L{k}"), m, nx, 1e-4, None).unwrap();
        c.add_capacitor(&format!("C{k}"), nx, g, 1e-6, None)
            .unwrap();
        if k % 50 == 49 {
            let d = c.node(&format!("d{k}"));
            c.add_diode(
                &format!("D{k}"),
                nx,
                d,
                DiodeModel {
                    ron: 0.01,
                    roff: 1e6,
                    vf: 0.7,
                },
            )
            .unwrap();
            c.add_resistor(&format!("RD{k}"), d, g, 10.0).unwrap();
        }
        prev = nx;
    }
    c.add_resistor("RLOAD", prev, g, 50.0).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    sim.add_probe(Probe::Voltage(prev, g)).unwrap();
    let t0 = std::time::Instant::now();
    let st = sim.run(20e-3, &mut [], &mut NullSink).unwrap();
    eprintln!(
        "{n} sections: wall {:.4} s for 20 ms at 1 us; {st:?}",
        t0.elapsed().as_secs_f64()
    );
}
