//! The step loop allocates nothing: a counting global allocator (dhat, testing mode) around a switching run (H-bridge of
//! IGBT/diode pairs with PWM from a controller, a diode rectifier, a transformer, a saturable inductor)
//! after warm-up; the Newton path; and a network split at its lines (issue 20), serial and on a
//! two-thread rayon pool.

use emt_core::*;
use std::f64::consts::PI;

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

fn count() -> u64 {
    dhat::HeapStats::get().total_blocks
}

struct Pwm([ElementId; 4]);
impl Controller for Pwm {
    fn update(&mut self, t: f64, io: &mut ControlIo<'_>) {
        let d = |t: f64| {
            let ph = (t * 2050.0).fract();
            let car = if ph < 0.5 {
                -1.0 + 4.0 * ph
            } else {
                3.0 - 4.0 * ph
            };
            0.8 * (2.0 * PI * 50.0 * t).sin() - car
        };
        let (d0, d1) = (d(t), d(t + io.dt()));
        let edge = if (d0 > 0.0) != (d1 > 0.0) {
            Some(t + io.dt() * d0 / (d0 - d1))
        } else {
            None
        };
        let on = d1 > 0.0;
        io.set_gate(self.0[0], on, edge);
        io.set_gate(self.0[3], on, edge);
        io.set_gate(self.0[1], !on, edge);
        io.set_gate(self.0[2], !on, edge);
    }
}

fn main() {
    step_loop_does_not_allocate();
    println!("test step_loop_does_not_allocate ... ok");
}

fn step_loop_does_not_allocate() {
    let _profiler = dhat::Profiler::builder().testing().build();
    let g = NodeId::GROUND;
    let mut c = Circuit::new();
    let (p, a, b, m) = (c.node("p"), c.node("a"), c.node("b"), c.node("m"));
    c.add_voltage_source("VDC", p, g, Waveform::Dc(400.0))
        .unwrap();
    let swm = SwitchModel {
        ron: 1e-3,
        roff: 1e6,
    };
    let dm = DiodeModel {
        ron: 1e-3,
        roff: 1e6,
        vf: 0.8,
    };
    let s: Vec<ElementId> = [(p, a), (a, g), (p, b), (b, g)]
        .iter()
        .enumerate()
        .map(|(k, &(x, y))| {
            c.add_igbt_diode(&format!("S{}", k + 1), x, y, swm, dm)
                .unwrap()
        })
        .collect();
    c.add_resistor("RL", a, m, 5.0).unwrap();
    c.add_inductor("LL", m, b, 10e-3, None).unwrap();
    // a transformer-fed diode rectifier on the side
    let (h, l, k) = (c.node("h"), c.node("l"), c.node("k"));
    c.add_voltage_source(
        "VS",
        h,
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
    let w = |pos, v| Winding {
        pos,
        neg: g,
        v_rated: v,
        r: 0.01,
        l_leak: 1e-4,
    };
    c.add_transformer("T1", &[w(h, 230.0), w(l, 115.0)], 1e5, 10.0)
        .unwrap();
    c.add_diode("D1", l, k, dm).unwrap();
    c.add_capacitor("CF", k, g, 1e-3, None).unwrap();
    c.add_resistor("RD", k, g, 20.0).unwrap();
    // a saturable inductor on the secondary through a resistor, passing its knee every half cycle
    let q = c.node("q");
    c.add_resistor("RQ", l, q, 2.0).unwrap();
    let knee = [(0.5, 0.4), (5.0, 0.5), (50.0, 0.6)];
    c.add_saturable_inductor("LQ", q, g, &knee, 0.0).unwrap();
    // a floating source (a supernode: k carries kf at 12 V), its current recovered by KCL when probed
    let kf = c.node("kf");
    let vf = c
        .add_voltage_source("VF", k, kf, Waveform::Dc(12.0))
        .unwrap();
    c.add_resistor("RF", kf, g, 50.0).unwrap();
    // a three-phase line (travel times not multiples of the step: interpolated buffer reads, also
    // off the grid at the switching instants) from the rectifier's DC node to a resistive load
    let ends: Vec<NodeId> = (0..3).map(|j| c.node(&format!("ln{j}"))).collect();
    let model = LineModel::transposed_three_phase(
        [0.03e-3, 0.9e-6, 12.7e-12],
        [0.3e-3, 2.8e-6, 8.0e-12],
        20e3,
    );
    c.add_line("TL", (&[k, k, kf], g), (&ends, g), model)
        .unwrap();
    for (j, &e) in ends.iter().enumerate() {
        c.add_resistor(&format!("RLN{j}"), e, g, 100.0).unwrap();
    }
    let mut sim = Simulation::new(c, SimOptions::new(5e-6)).unwrap();
    sim.add_probe(Probe::Current(vf)).unwrap();
    sim.add_probe(Probe::Voltage(a, b)).unwrap();
    sim.add_probe(Probe::Current(s[0])).unwrap();
    sim.add_probe(Probe::Voltage(k, g)).unwrap();
    sim.add_probe(Probe::Voltage(ends[2], g)).unwrap();
    let mut ctl = Pwm([s[0], s[1], s[2], s[3]]);
    // warm-up: every switching state is visited and factorised
    sim.run(0.04, &mut [&mut ctl], &mut NullSink).unwrap();
    let before_stats = sim.stats();
    let n0 = count();
    let st = sim.run(0.1, &mut [&mut ctl], &mut NullSink).unwrap();
    let n1 = count();
    println!(
        "allocations during 12000 steps with {} switching re-solves: {} (factorisations {} -> {})",
        st.resolves - before_stats.resolves,
        n1 - n0,
        before_stats.factorisations,
        st.factorisations
    );
    assert!(
        st.resolves - before_stats.resolves > 200,
        "the measured window must switch"
    );
    assert_eq!(
        st.factorisations, before_stats.factorisations,
        "new states after warm-up"
    );
    assert_eq!(n1 - n0, 0, "the step loop allocated");
    // the same network into a block sink (rows gathered in the run's buffer)
    let mut blk = BlockSum(0.0);
    sim.run(0.11, &mut [&mut ctl], &mut blk).unwrap();
    let n0 = count();
    sim.run(0.14, &mut [&mut ctl], &mut blk).unwrap();
    let n1 = count();
    println!(
        "allocations during 6000 steps into a block sink: {}",
        n1 - n0
    );
    assert!(blk.0 != 0.0);
    assert_eq!(n1 - n0, 0, "the step loop allocated (block sink)");
    plain_step_loop_does_not_allocate();
    nonlinear_step_loop_does_not_allocate();
    split_step_loop_does_not_allocate();
}

/// A block sink that sums what it gets (allocates nothing).
struct BlockSum(f64);
impl Sink for BlockSum {
    fn record(&mut self, _t: f64, _values: &[f64]) -> Result<bool, SinkError> {
        unreachable!("rows come in blocks")
    }
    fn block_rows(&self) -> usize {
        256
    }
    fn record_rows(&mut self, _n: usize, rows: &[f64]) -> Result<bool, RowsError> {
        self.0 += rows.iter().sum::<f64>();
        Ok(true)
    }
}

/// The plain step (sources, R, L, C, a transformer; nothing switches) into a block sink.
fn plain_step_loop_does_not_allocate() {
    let g = NodeId::GROUND;
    let mut c = Circuit::new();
    let (s, a, b, h, l) = (
        c.node("s"),
        c.node("a"),
        c.node("b"),
        c.node("h"),
        c.node("l"),
    );
    let sine = Waveform::Sin {
        vo: 0.0,
        va: 100.0,
        freq: 50.0,
        td: 0.0,
        theta: 0.0,
        phase_deg: 0.0,
    };
    c.add_voltage_source("V1", s, g, sine).unwrap();
    c.add_resistor("R1", s, a, 1.0).unwrap();
    c.add_inductor("L1", a, b, 1e-3, None).unwrap();
    c.add_capacitor("C1", b, g, 10e-6, None).unwrap();
    c.add_resistor("R2", b, h, 1.0).unwrap();
    let w = |pos, v| Winding {
        pos,
        neg: g,
        v_rated: v,
        r: 0.01,
        l_leak: 1e-4,
    };
    c.add_transformer("T1", &[w(h, 100.0), w(l, 50.0)], 1e5, 10.0)
        .unwrap();
    c.add_resistor("RL", l, g, 10.0).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(5e-6)).unwrap();
    sim.add_probe(Probe::Voltage(b, g)).unwrap();
    sim.add_probe(Probe::Voltage(l, g)).unwrap();
    let mut blk = BlockSum(0.0);
    sim.run(0.01, &mut [], &mut blk).unwrap();
    let n0 = count();
    sim.run(0.05, &mut [], &mut blk).unwrap();
    let n1 = count();
    println!(
        "allocations during 8000 plain steps into a block sink: {}",
        n1 - n0
    );
    assert!(blk.0.is_finite() && blk.0 != 0.0);
    assert_eq!(n1 - n0, 0, "the plain step loop allocated");
}

/// The Newton path: a SPICE-diode bridge with a capacitor, a surge arrester and two behavioural
/// sources (one of them a `ddt()` capacitor) on the DC side.
fn nonlinear_step_loop_does_not_allocate() {
    let g = NodeId::GROUND;
    let mut c = Circuit::new();
    let (s, a, p, n) = (c.node("s"), c.node("a"), c.node("p"), c.node("n"));
    let sine = Waveform::Sin {
        vo: 0.0,
        va: 40.0,
        freq: 50.0,
        td: 0.0,
        theta: 0.0,
        phase_deg: 0.0,
    };
    c.add_voltage_source("V1", s, g, sine).unwrap();
    c.add_resistor("RS", s, a, 1.0).unwrap();
    let d = SpiceDiode {
        is: 1e-9,
        n: 1.9,
        rs: 0.02,
        ..Default::default()
    };
    for (k, (x, y)) in [(a, p), (n, a), (g, p), (n, g)].into_iter().enumerate() {
        c.add_spice_diode(&format!("D{k}"), x, y, d).unwrap();
    }
    c.add_capacitor("CL", p, n, 220e-6, None).unwrap();
    c.add_resistor("RL", p, n, 500.0).unwrap();
    let law = ArresterLaw::Power {
        vref: 30.0,
        iref: 1.0,
        alpha: 25.0,
    };
    let m = c.add_arrester("M1", (p, n), law).unwrap();
    // a behavioural source: (v(p) - v(n)) * v(a) / 1e4 + 1e-3 sin(2 pi 50 t), p -> n
    use emt_core::behav::{Expr, Op};
    let ops = vec![
        Op::Input(1),
        Op::Input(2),
        Op::Mul,
        Op::Const(1e4),
        Op::Div,
        Op::Const(1e-3),
        Op::Input(0),
        Op::Const(2.0 * PI * 50.0),
        Op::Mul,
        Op::Sin,
        Op::Mul,
        Op::Add,
    ];
    let law = BehavLaw {
        expr: Expr::new(ops, 3).unwrap(),
        sense: vec![(p, n), (a, g)],
    };
    c.add_behavioural_current("B1", (p, n), law).unwrap();
    // a capacitor written with ddt(): 1 uF ddt(v(p) - v(n)), p -> n
    let law = BehavLaw {
        expr: Expr::new(vec![Op::Const(1e-6), Op::Input(1), Op::Ddt(0), Op::Mul], 2).unwrap(),
        sense: vec![(p, n)],
    };
    c.add_behavioural_current("B2", (p, n), law).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(5e-6)).unwrap();
    sim.add_probe(Probe::Voltage(p, n)).unwrap();
    sim.add_probe(Probe::Energy(m)).unwrap();
    sim.run(0.02, &mut [], &mut NullSink).unwrap();
    let n0 = count();
    let st = sim.run(0.06, &mut [], &mut NullSink).unwrap();
    let n1 = count();
    println!(
        "allocations during 8000 steps with {} Newton iterations: {}",
        st.newton_iterations,
        n1 - n0
    );
    assert!(st.newton_iterations > 8000);
    assert_eq!(n1 - n0, 0, "the Newton step loop allocated");
}

/// A ring of 320 buses split at its lines into engines of 16 nodes: a diode rectifier in one part
/// switches every cycle, a line travel time off the grid (interpolated reads, also off the
/// grid at the diodes' instants); serial and on a rayon pool of two threads.
fn split_step_loop_does_not_allocate() {
    for parallel in [false, true] {
        let g = NodeId::GROUND;
        let mut c = Circuit::new();
        // enough unknowns for the parts to run on the pool (PARALLEL_MIN_UNKNOWNS)
        let n = 320;
        let bus: Vec<NodeId> = (0..n).map(|i| c.node(&format!("b{i}"))).collect();
        let sine = Waveform::Sin {
            vo: 0.0,
            va: 10e3,
            freq: 1000.0,
            td: 0.0,
            theta: 0.0,
            phase_deg: 0.0,
        };
        let s = c.node("s");
        let vs = c.add_voltage_source("VS", s, g, sine).unwrap();
        c.add_resistor("RS", s, bus[0], 5.0).unwrap();
        for (i, &b) in bus.iter().enumerate() {
            c.add_resistor(&format!("RL{i}"), b, g, 500.0).unwrap();
            c.add_capacitor(&format!("C{i}"), b, g, 20e-9, None)
                .unwrap();
            let tau = 150e-6 + 37e-6 * (i % 7) as f64 + 0.3e-6;
            let m = LineModel::single(LineMode {
                zc: 350.0,
                tau,
                r: 1.0,
            });
            let j = bus[(i + 1) % n];
            c.add_line(&format!("T{i}"), (&[b], g), (&[j], g), m)
                .unwrap();
        }
        let dm = DiodeModel {
            ron: 1e-3,
            roff: 1e6,
            vf: 0.8,
        };
        let k = c.node("k");
        c.add_diode("D1", bus[4], k, dm).unwrap();
        c.add_capacitor("CK", k, g, 10e-6, None).unwrap();
        c.add_resistor("RK", k, g, 200.0).unwrap();
        let mut o = SimOptions::new(1e-6);
        o.split = SplitMode::MinNodes(16);
        o.parallel = parallel;
        let mut sim = Simulation::new(c, o).unwrap();
        sim.add_probe(Probe::Voltage(bus[4], g)).unwrap();
        sim.add_probe(Probe::Voltage(bus[0], bus[5])).unwrap();
        sim.add_probe(Probe::Current(vs)).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let (before, st, n0, n1) = pool.install(|| {
            sim.run(0.005, &mut [], &mut NullSink).unwrap();
            let before = sim.stats();
            let n0 = count();
            let st = sim.run(0.01, &mut [], &mut NullSink).unwrap();
            (before, st, n0, count())
        });
        println!(
            "split into {} parts (parallel: {parallel}): allocations during 5000 steps with {} \
             switching re-solves: {}",
            st.parts,
            st.resolves - before.resolves,
            n1 - n0
        );
        assert!(st.parts >= 4, "not split: {} parts", st.parts);
        assert!(
            st.unknowns >= PARALLEL_MIN_UNKNOWNS,
            "{} unknowns",
            st.unknowns
        );
        assert!(st.resolves > before.resolves, "the window must switch");
        assert_eq!(n1 - n0, 0, "the split step loop allocated");
    }
}
