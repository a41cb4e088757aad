//! Subnetworks (issue 20): a network split at its lines into one engine per part gives the
//! results of the one-engine solution (bit for bit without switching events; with an event, the
//! parts away from it no longer take the event's interpolation and damping steps, so they differ
//! by the interpolation error of those steps), and the same bits serial and on a rayon pool.

use emt_core::*;

const G: NodeId = NodeId::GROUND;

/// A ring of `n` three-phase buses: star R-L loads and delta capacitors at every bus, a
/// three-phase source behind R-L at every third, links alternating between a transposed
/// three-phase line, three single-phase lines and (every fifth) a short R-L link; a phase-a fault
/// through 1 ohm at bus 1 closing at `t_fault` (a time switch, between grid points). Probes:
/// every bus voltage, v(b0a, b2a) across parts, and both ends' currents of the first line.
fn grid(n: usize, t_fault: f64, opts: SimOptions) -> Simulation {
    grid_into(Circuit::new(), n, t_fault, opts)
}

/// [`grid`] added to circuit `c`.
fn grid_into(mut c: Circuit, n: usize, t_fault: f64, opts: SimOptions) -> Simulation {
    let ph = ["a", "b", "c"];
    let bus: Vec<[NodeId; 3]> = (0..n)
        .map(|i| ph.map(|p| c.node(&format!("b{i}{p}"))))
        .collect();
    for (i, b) in bus.iter().enumerate() {
        for (k, p) in ph.iter().enumerate() {
            let m = c.node(&format!("l{i}{p}"));
            c.add_resistor(&format!("rl{i}{p}"), b[k], m, 200.0 + i as f64)
                .unwrap();
            c.add_inductor(&format!("ll{i}{p}"), m, G, 0.2, None)
                .unwrap();
            let q = bus[i][(k + 1) % 3];
            c.add_capacitor(&format!("cd{i}{p}"), b[k], q, 10e-9, None)
                .unwrap();
            if i % 3 == 0 {
                let s = c.node(&format!("s{i}{p}"));
                let m2 = c.node(&format!("m{i}{p}"));
                let w = Waveform::Sin {
                    vo: 0.0,
                    va: 10e3,
                    freq: 50.0,
                    td: 0.0,
                    theta: 0.0,
                    phase_deg: -120.0 * k as f64 + 90.0,
                };
                c.add_voltage_source(&format!("vs{i}{p}"), s, G, w).unwrap();
                c.add_resistor(&format!("rs{i}{p}"), s, m2, 0.5).unwrap();
                c.add_inductor(&format!("ls{i}{p}"), m2, b[k], 10e-3, None)
                    .unwrap();
            }
        }
    }
    for i in 0..n {
        let j = (i + 1) % n;
        let (a, b) = (bus[i], bus[j]);
        let tau = 150e-6 + 37e-6 * (i % 7) as f64 + 0.3e-6;
        if i % 5 == 4 {
            for k in 0..3 {
                let x = c.node(&format!("x{i}{k}"));
                c.add_resistor(&format!("rx{i}{k}"), a[k], x, 0.3).unwrap();
                c.add_inductor(&format!("lx{i}{k}"), x, b[k], 3e-3, None)
                    .unwrap();
            }
        } else if i % 2 == 0 {
            let len = tau / (1.0e-6f64 * 12e-12).sqrt();
            let m = LineModel::transposed_three_phase(
                [0.03e-3, 1.0e-6, 12e-12],
                [0.3e-3, 3.0e-6, 8e-12],
                len,
            );
            c.add_line(&format!("t{i}"), (&a, G), (&b, G), m).unwrap();
        } else {
            for k in 0..3 {
                let m = LineModel::single(LineMode {
                    zc: 350.0,
                    tau,
                    r: 0.0,
                });
                c.add_line(&format!("t{i}_{k}"), (&[a[k]], G), (&[b[k]], G), m)
                    .unwrap();
            }
        }
    }
    let f = c.node("f");
    c.add_resistor("rf", f, G, 1.0).unwrap();
    let sw = SwitchModel::default();
    c.add_time_switch("sf", bus[1][0], f, sw, false, vec![t_fault], false)
        .unwrap();
    let line0 = c.find_element("t0").unwrap();
    let mut sim = Simulation::new(c, opts).unwrap();
    for b in &bus {
        for &x in b {
            sim.add_probe(Probe::Voltage(x, G)).unwrap();
        }
    }
    sim.add_probe(Probe::Voltage(bus[0][0], bus[2][0])).unwrap();
    sim.add_probe(Probe::LineCurrent(line0, 0)).unwrap();
    sim.add_probe(Probe::LineCurrent(line0, 4)).unwrap();
    sim
}

fn opts(split: SplitMode, parallel: bool) -> SimOptions {
    let mut o = SimOptions::new(1e-6);
    o.split = split;
    o.parallel = parallel;
    o
}

fn run(mut sim: Simulation, t: f64) -> (VecSink, RunStats) {
    let mut sink = VecSink::new();
    let st = sim.run(t, &mut [], &mut sink).unwrap();
    (sink, st)
}

/// Largest difference over all values, relative to the largest magnitude of its column.
fn max_rel_diff(a: &VecSink, b: &VecSink) -> f64 {
    assert_eq!(a.t, b.t);
    let mut worst = 0.0f64;
    for (x, y) in a.values.iter().zip(&b.values) {
        let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-30);
        for (u, v) in x.iter().zip(y) {
            worst = worst.max((u - v).abs() / peak);
        }
    }
    worst
}

fn bits(s: &VecSink) -> Vec<u64> {
    s.values.iter().flatten().map(|v| v.to_bits()).collect()
}

#[test]
fn split_network_without_events_matches_one_engine() {
    let (one, s1) = run(grid(12, 1.0, opts(SplitMode::Never, false)), 6e-3);
    let (many, s2) = run(grid(12, 1.0, opts(SplitMode::Always, false)), 6e-3);
    assert_eq!(s1.parts, 0);
    assert!(s2.parts >= 6, "{} parts", s2.parts);
    assert_eq!(s1.unknowns, s2.unknowns);
    let d = max_rel_diff(&one, &many);
    eprintln!(
        "12-bus ring, no events, 6 ms: {} parts, largest relative difference {d:.3e}, bit-identical: {}",
        s2.parts,
        bits(&one) == bits(&many)
    );
    assert!(d <= 1e-12, "split differs from one engine by {d:e}");
}

#[test]
fn split_network_with_a_fault_agrees_with_one_engine() {
    let (one, _) = run(grid(12, 2.5004e-3, opts(SplitMode::Never, false)), 6e-3);
    let (many, st) = run(grid(12, 2.5004e-3, opts(SplitMode::Always, false)), 6e-3);
    assert!(st.interpolated_events >= 1);
    let d = max_rel_diff(&one, &many);
    eprintln!("12-bus ring, fault at 2.5004 ms: largest difference {d:.3e} of the column peaks");
    // the one engine steps every part through the fault's interpolation and damping half steps;
    // that changes the far parts by the interpolation error of a 1 us step, not more
    assert!(d > 0.0 && d < 2e-3, "split and one engine differ by {d:e}");
}

#[test]
fn split_network_is_bit_identical_serial_and_parallel() {
    let (serial, _) = run(grid(110, 2.5004e-3, opts(SplitMode::Always, false)), 3e-3);
    // 2-4 threads: the caller and 1-3 workers kept across steps (`sim/team.rs`), chunks of
    // different lengths, a fault's interpolated event in one part
    for threads in [2, 3, 4] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (par, st) =
            pool.install(|| run(grid(110, 2.5004e-3, opts(SplitMode::Always, true)), 3e-3));
        assert!(
            st.unknowns >= PARALLEL_MIN_UNKNOWNS,
            "{} unknowns",
            st.unknowns
        );
        assert!(st.interpolated_events >= 1);
        assert!(
            bits(&serial) == bits(&par),
            "{threads} threads differ from serial"
        );
    }
}

#[test]
fn split_network_in_parallel_runs_in_segments_and_beside_a_busy_pool() {
    // the run in several `run` calls (the workers wait parked between them), and on a pool whose
    // other thread is busy for the whole run (the caller then advances every chunk itself)
    let (serial, _) = run(grid(110, 2.5004e-3, opts(SplitMode::Always, false)), 3e-3);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let segments = |mut sim: Simulation| {
        let mut sink = VecSink::new();
        for t in [0.4e-3, 1.1e-3, 2.5e-3, 3e-3] {
            sim.run(t, &mut [], &mut sink).unwrap();
        }
        sink
    };
    let par = pool.install(|| segments(grid(110, 2.5004e-3, opts(SplitMode::Always, true))));
    assert!(bits(&serial) == bits(&par), "run in segments differs");
    let busy = std::sync::atomic::AtomicBool::new(true);
    let (par, ()) = pool.install(|| {
        rayon::join(
            || {
                let s = segments(grid(110, 2.5004e-3, opts(SplitMode::Always, true)));
                busy.store(false, std::sync::atomic::Ordering::SeqCst);
                s
            },
            || {
                while busy.load(std::sync::atomic::Ordering::SeqCst) {
                    std::thread::yield_now();
                }
            },
        )
    });
    assert!(
        bits(&serial) == bits(&par),
        "run beside a busy pool differs"
    );
}

#[test]
fn a_line_shorter_than_two_steps_is_not_a_cut() {
    let mut c = Circuit::new();
    let (s, a, b) = (c.node("s"), c.node("a"), c.node("b"));
    c.add_voltage_source("v", s, G, Waveform::Dc(1.0)).unwrap();
    c.add_resistor("r", s, a, 50.0).unwrap();
    c.add_resistor("rl", b, G, 50.0).unwrap();
    let m = |tau| {
        LineModel::single(LineMode {
            zc: 50.0,
            tau,
            r: 0.0,
        })
    };
    c.add_line("t", (&[a], G), (&[b], G), m(1.5e-6)).unwrap();
    let (_, st) = run(
        Simulation::new(c.clone(), opts(SplitMode::Always, false)).unwrap(),
        1e-5,
    );
    assert_eq!(st.parts, 0, "a 1.5-step line must stay inside one engine");
    let mut c2 = Circuit::new();
    let (s, a, b) = (c2.node("s"), c2.node("a"), c2.node("b"));
    c2.add_voltage_source("v", s, G, Waveform::Dc(1.0)).unwrap();
    c2.add_resistor("r", s, a, 50.0).unwrap();
    c2.add_resistor("rl", b, G, 50.0).unwrap();
    c2.add_line("t", (&[a], G), (&[b], G), m(2.0e-6)).unwrap();
    let (_, st) = run(
        Simulation::new(c2, opts(SplitMode::Always, false)).unwrap(),
        1e-5,
    );
    assert_eq!(st.parts, 2);
}

/// Run `sim` from the start `start` gives it.
fn run_from(
    mut sim: Simulation,
    start: fn(&mut Simulation) -> Result<(), CoreError>,
    t: f64,
) -> (VecSink, RunStats) {
    start(&mut sim).unwrap();
    run(sim, t)
}

fn op(s: &mut Simulation) -> Result<(), CoreError> {
    s.start_op().map(|_| ())
}

fn steady(s: &mut Simulation) -> Result<(), CoreError> {
    s.start_steady()
}

#[test]
fn split_network_from_the_operating_point_is_the_one_engine_run() {
    // the whole network's DC operating point (sources at their t = 0 values: the phase-shifted
    // sines are cosines, so every inductor, line and capacitor starts charged) written into the
    // parts; without switching events the parts then step as the one engine, to round-off (as
    // from rest: the engines' column orders differ from the one engine's)
    for (name, start) in [
        ("operating point", op as fn(&mut Simulation) -> _),
        ("steady", steady),
    ] {
        let (one, s1) = run_from(grid(12, 1.0, opts(SplitMode::Never, false)), start, 4e-3);
        let (many, s2) = run_from(grid(12, 1.0, opts(SplitMode::Always, false)), start, 4e-3);
        assert_eq!(s1.parts, 0);
        assert!(s2.parts >= 6, "{} parts", s2.parts);
        let d = max_rel_diff(&one, &many);
        let same = bits(&one) == bits(&many);
        eprintln!("12-bus ring from the {name}: {} parts, largest difference {d:.3e}, bit-identical: {same}", s2.parts);
        assert!(d <= 1e-12, "{name}: split differs from one engine by {d:e}");
        // and the start is not the rest start: the t = 0 row carries the solution
        let (rest, _) = run(grid(12, 1.0, opts(SplitMode::Never, false)), 4e-3);
        assert!(
            max_rel_diff(&one, &rest) > 1e-2,
            "{name}: the start changed nothing"
        );
    }
    // with a fault: the split run agrees with the one engine as from rest
    let (one, _) = run_from(grid(12, 2.5004e-3, opts(SplitMode::Never, false)), op, 4e-3);
    let (many, _) = run_from(
        grid(12, 2.5004e-3, opts(SplitMode::Always, false)),
        op,
        4e-3,
    );
    let d = max_rel_diff(&one, &many);
    eprintln!(
        "12-bus ring from the operating point, fault at 2.5004 ms: largest difference {d:.3e}"
    );
    assert!(d < 2e-3, "split and one engine differ by {d:e}");
}

/// A controller that does nothing: a split network with a controller meets every step.
struct Idle;
impl Controller for Idle {
    fn update(&mut self, _t: f64, _io: &mut ControlIo<'_>) {}
}

/// Run `sim` to `t`, step by step (with a controller that does nothing) or in blocks.
fn run_stepwise(sim: Simulation, t: f64, stepwise: bool) -> (VecSink, Result<(), String>) {
    run_stepwise_with(sim, t, stepwise, 149)
}

/// [`run_stepwise`] of a network whose blocks are `block` steps.
fn run_stepwise_with(
    mut sim: Simulation,
    t: f64,
    stepwise: bool,
    block: u64,
) -> (VecSink, Result<(), String>) {
    let mut sink = VecSink::new();
    let mut idle = Idle;
    let mut ctl: Vec<&mut dyn Controller> = Vec::new();
    if stepwise {
        ctl.push(&mut idle);
    }
    let r = sim
        .run(t, &mut ctl, &mut sink)
        .map(|_| ())
        .map_err(|e| e.to_string());
    let st = sim.stats();
    assert!(st.parts >= 2 && st.block_steps == block, "{st:?}");
    match stepwise {
        true => assert_eq!(st.meetings, st.steps),
        false => assert!(st.meetings <= st.steps / 100 + 1, "{st:?}"),
    }
    (sink, r)
}

#[test]
fn split_network_in_blocks_is_the_step_by_step_run() {
    // without controllers the parts advance in blocks of up to one less than the shortest cut
    // line's travel time in steps (here 149) between meetings: the same rows, bit for bit, as
    // meeting every step; serial, on 2 threads, in segments of a length that is no multiple of a
    // block, and with every third row recorded
    let every3 = |mut o: SimOptions| {
        o.record_every = 3;
        o
    };
    for (par, o) in [
        (false, opts(SplitMode::Always, false)),
        (true, opts(SplitMode::Always, true)),
        (false, every3(opts(SplitMode::Auto, false))),
    ] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(if par { 2 } else { 1 })
            .build()
            .unwrap();
        let (step, r1) = pool.install(|| run_stepwise(grid(60, 2.5004e-3, o.clone()), 3e-3, true));
        let (block, r2) =
            pool.install(|| run_stepwise(grid(60, 2.5004e-3, o.clone()), 3e-3, false));
        r1.unwrap();
        r2.unwrap();
        assert!(step.t.len() > 900, "{} rows", step.t.len());
        assert_eq!(step.t, block.t);
        assert!(
            bits(&step) == bits(&block),
            "blocks differ from steps (parallel: {par})"
        );
        let mut sim = grid(60, 2.5004e-3, o.clone());
        let mut seg = VecSink::new();
        for t in [0.2371e-3, 0.9e-3, 2.5e-3, 3e-3] {
            pool.install(|| sim.run(t, &mut [], &mut seg)).unwrap();
        }
        assert_eq!(step.t, seg.t);
        assert!(
            bits(&step) == bits(&seg),
            "segments differ (parallel: {par})"
        );
    }
}

#[test]
fn a_part_failing_inside_a_block_fails_the_run_where_steps_would() {
    // a current source jumping to 1e300 A into 1e10 ohm at 1.2345 ms, in one part: the node
    // voltage overflows. In blocks the run fails with the error of the step-by-step run, and the
    // rows before it are the same
    let mk = |o: SimOptions| {
        let mut c = Circuit::new();
        let n = c.node("ov");
        c.add_resistor("rov", n, G, 1e10).unwrap();
        let w = Waveform::Pwl {
            points: vec![(0.0, 0.0), (1.2345e-3, 0.0), (1.2355e-3, 1e300)],
            repeat_from: None,
        };
        c.add_current_source("iov", G, n, w).unwrap();
        grid_into(c, 30, 1.0, o)
    };
    for par in [false, true] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(if par { 2 } else { 1 })
            .build()
            .unwrap();
        let o = opts(SplitMode::Always, par);
        let (step, r1) = pool.install(|| run_stepwise(mk(o.clone()), 3e-3, true));
        let (block, r2) = pool.install(|| run_stepwise(mk(o.clone()), 3e-3, false));
        let (e1, e2) = (r1.unwrap_err(), r2.unwrap_err());
        eprintln!(
            "step by step: {e1}; blocks: {e2}; rows {} and {}",
            step.t.len(),
            block.t.len()
        );
        assert_eq!(e1, e2);
        assert!(e1.contains("ov"), "{e1}");
        assert!(
            (1000..1240).contains(&step.t.len()),
            "{} rows",
            step.t.len()
        );
        assert_eq!(step.t, block.t);
        assert!(bits(&step) == bits(&block));
    }
}

#[test]
fn a_long_line_s_blocks_are_capped() {
    // a 5 ms line (5 000 steps): blocks of at most 1 024 steps, the tapes' length; a pulse
    // source's edges travel and reflect through several blocks, the same bits as step by step
    let mk = || {
        let mut c = Circuit::new();
        let (s, a, b) = (c.node("s"), c.node("a"), c.node("b"));
        let w = Waveform::Pulse {
            v1: 0.0,
            v2: 1.0,
            td: 0.1e-3,
            tr: 10e-6,
            tf: 10e-6,
            pw: 1.3e-3,
            per: 4.1e-3,
        };
        c.add_voltage_source("v", s, G, w).unwrap();
        c.add_resistor("r", s, a, 20.0).unwrap();
        c.add_resistor("rl", b, G, 300.0).unwrap();
        let m = LineModel::single(LineMode {
            zc: 100.0,
            tau: 5e-3,
            r: 2.0,
        });
        c.add_line("t", (&[a], G), (&[b], G), m).unwrap();
        let mut sim = Simulation::new(c, opts(SplitMode::Always, false)).unwrap();
        sim.add_probe(Probe::Voltage(a, G)).unwrap();
        sim.add_probe(Probe::Voltage(b, G)).unwrap();
        sim.add_probe(Probe::Voltage(a, b)).unwrap();
        sim
    };
    let (step, r1) = run_stepwise_with(mk(), 21e-3, true, 1024);
    let (block, r2) = run_stepwise_with(mk(), 21e-3, false, 1024);
    r1.unwrap();
    r2.unwrap();
    assert_eq!(step.t, block.t);
    assert!(bits(&step) == bits(&block));
    let peak = block.values[1].iter().fold(0.0f64, |m, v| m.max(*v));
    assert!(peak > 0.5, "the far end saw {peak}");
}
