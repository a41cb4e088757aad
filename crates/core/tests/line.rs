//! Distributed-parameter lines (Bergeron model) against closed-form solutions: the travelling-wave
//! staircase of a lossless line (exact at the grid points), a matched line as a delay (linear
//! interpolation of a fractional travel time, its error bound), the Ferranti rise of a lossy line
//! against the exact distributed-line phasor solution (cosh), the three-phase modal line against
//! single-conductor lines of its sequence data, currents and KCL, subnetworks, and bad input.

mod common;
use common::*;
use emt_core::*;
use std::f64::consts::PI;

const G: NodeId = NodeId::GROUND;

/// A source `w` behind `rs` into a line (`zc`, `tau`, `r`) whose far end has `load` (None: open);
/// returns the sink with v(send), v(recv), i(line end 1), i(line end 2).
fn line_circuit(
    w: Waveform,
    rs: f64,
    mode: LineMode,
    load: Option<f64>,
    (dt, t_stop): (f64, f64),
) -> VecSink {
    let mut c = Circuit::new();
    let (s, a, b) = (c.node("s"), c.node("a"), c.node("b"));
    c.add_voltage_source("V1", s, G, w).unwrap();
    c.add_resistor("RS", s, a, rs).unwrap();
    let t = c
        .add_line("T1", (&[a], G), (&[b], G), LineModel::single(mode))
        .unwrap();
    if let Some(rl) = load {
        c.add_resistor("RL", b, G, rl).unwrap();
    }
    let mut sim = Simulation::new(c, SimOptions::new(dt)).unwrap();
    sim.add_probe(Probe::Voltage(a, G)).unwrap();
    sim.add_probe(Probe::Voltage(b, G)).unwrap();
    sim.add_probe(Probe::LineCurrent(t, 0)).unwrap();
    sim.add_probe(Probe::LineCurrent(t, 1)).unwrap();
    let mut sink = VecSink::new();
    sim.run(t_stop, &mut [], &mut sink).unwrap();
    sink
}

#[test]
fn lossless_open_line_is_the_exact_staircase() {
    // E = 1 V behind Rs = 100 ohm into Zc = 400 ohm, tau = 10 steps, open end: v+ = E Zc/(Zc+Rs),
    // source reflection g1 = (Rs - Zc)/(Rs + Zc); receiving end for t in ((2k+1) tau, (2k+3) tau):
    // 2 v+ (1 - g1^(k+1)) / (1 - g1); sending end for t in (2k tau, 2(k+1) tau): v+ plus, for
    // each return j = 1..k, (1 + g1) v+ g1^(j-1).
    let (zc, rs, e) = (400.0, 100.0, 1.0);
    let dt = 1e-6;
    let nd = 10u64;
    let mode = LineMode {
        zc,
        tau: nd as f64 * dt,
        r: 0.0,
    };
    let s = line_circuit(Waveform::Dc(e), rs, mode, None, (dt, 400.0 * dt));
    let vp = e * zc / (zc + rs);
    let g1 = (rs - zc) / (rs + zc);
    let (mut worst2, mut worst1, mut checked) = (0.0f64, 0.0f64, 0);
    for (n, (&v1, &v2)) in s.values[0].iter().zip(&s.values[1]).enumerate() {
        let n = n as u64;
        if n == 0 || n % nd == 0 {
            continue; // the jump instants themselves are either side of the jump
        }
        let trips = n / nd; // whole travel times elapsed
        let k_recv = if trips >= 1 { (trips - 1) / 2 + 1 } else { 0 }; // arrivals at the far end
        let v2_exact = 2.0 * vp * (1.0 - g1.powi(k_recv as i32)) / (1.0 - g1);
        let k_send = trips / 2; // returns to the source
        let mut v1_lattice = vp;
        for j in 1..=k_send {
            v1_lattice += (1.0 + g1) * vp * g1.powi(j as i32 - 1);
        }
        worst2 = worst2.max((v2 - v2_exact).abs());
        worst1 = worst1.max((v1 - v1_lattice).abs());
        checked += 1;
    }
    println!("staircase: {checked} points, max |v2 - exact| = {worst2:.3e} V, max |v1 - exact| = {worst1:.3e} V");
    assert!(checked > 300);
    assert!(
        worst2 < 1e-12,
        "receiving end off the staircase by {worst2:e} V"
    );
    assert!(
        worst1 < 1e-12,
        "sending end off the staircase by {worst1:e} V"
    );
    // the final value: the open line charges to E
    let last = *s.values[1].last().unwrap();
    assert!((last - e).abs() < 0.02, "v2 after 20 round trips {last}");
}

#[test]
fn matched_line_delays_by_the_travel_time_with_interpolation() {
    // a matched line is a pure delay: v2(t) = v1(t - tau); tau = 7.3 steps is interpolated
    // linearly between steps, an error of at most A w^2 dt^2 / 8 for A sin(w t)
    let (zc, dt) = (300.0, 1e-6);
    let (f, amp) = (5e3, 1.0);
    let tau = 7.3 * dt;
    let mode = LineMode { zc, tau, r: 0.0 };
    let w = Waveform::Sin {
        vo: 0.0,
        va: 2.0 * amp,
        freq: f,
        td: 0.0,
        theta: 0.0,
        phase_deg: 0.0,
    };
    let s = line_circuit(w, zc, mode, Some(zc), (dt, 1e-3));
    let om = 2.0 * PI * f;
    let mut worst = 0.0f64;
    for (k, &t) in s.t.iter().enumerate() {
        if t < 2.0 * tau {
            continue;
        }
        let exact = amp * (om * (t - tau)).sin();
        worst = worst.max((s.values[1][k] - exact).abs());
    }
    let bound = amp * om * om * dt * dt / 8.0;
    println!(
        "matched line, tau = 7.3 dt: max |v2 - v1(t - tau)| = {worst:.3e} V (bound {bound:.3e} V)"
    );
    assert!(
        worst <= bound * 1.01 + 1e-12,
        "error {worst:e} above the bound {bound:e}"
    );
    // and the currents: into the line at end 1 = v1/Zc, out at end 2 (i2 = -v2/Zc)
    let k = s.t.len() - 1;
    assert!((s.values[2][k] - s.values[0][k] / zc).abs() < 1e-12);
    assert!((s.values[3][k] + s.values[1][k] / zc).abs() < 1e-12);
}

#[test]
fn ferranti_rise_of_a_lossy_line_matches_the_distributed_solution() {
    // a 300 km line fed by an ideal 50 Hz source, open at the far end: in steady state
    // V2 / V1 = 1 / cosh(gamma l), gamma = sqrt((r + j w l') j w c')
    let (r, l, cap, len) = (0.03e-3, 0.9e-3 * 1e-3, 12.5e-9 * 1e-3, 300e3);
    let f = 50.0;
    let dt = 20e-6;
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    c.add_voltage_source("V1", a, G, sine(1.0, f, 0.0)).unwrap();
    // a damping load, so the energisation transient dies within the run (a 1 Mohm resistor)
    c.add_resistor("RL", b, G, 1e6).unwrap();
    let mode = LineMode::from_per_metre(r, l, cap, len);
    c.add_line("T1", (&[a], G), (&[b], G), LineModel::single(mode))
        .unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(dt)).unwrap();
    sim.add_probe(Probe::Voltage(b, G)).unwrap();
    let mut s = VecSink::new();
    let t_stop = 2.0;
    sim.run(t_stop, &mut [], &mut s).unwrap();
    let (amp, _) = phasor(&s.t, &s.values[0], f, t_stop - 1.0 / f - 1e-9);
    // exact: the line with the 1 Mohm load, V2/V1 = ZL / (ZL cosh + Zc sinh)
    let w = 2.0 * PI * f;
    let z = C(r, w * l);
    let y = C(0.0, w * cap);
    let gam = (z * y).sqrt();
    let zc = (z / y).sqrt();
    let gl = gam * C(len, 0.0);
    let zl = C(1e6, 0.0);
    let ratio = zl / (zl * gl.cosh() + zc * gl.sinh());
    let exact = ratio.abs();
    let err = (amp - exact).abs() / exact;
    println!(
        "Ferranti 300 km: V2/V1 = {amp:.6} (exact {exact:.6}), error {:.4} %",
        err * 100.0
    );
    assert!(
        exact > 1.05,
        "the test line should show a Ferranti rise, got {exact}"
    );
    assert!(err < 3e-3, "Ferranti rise off by {:.3} %", err * 100.0);
}

/// Energise a transposed three-phase line (sequence data per metre, `len` m) from sources
/// `w[0..3]` behind 10 ohm, far end open; returns the far-end phase voltages.
fn three_phase_far_end(w: [Waveform; 3], pos: [f64; 3], zero: [f64; 3], len: f64) -> Vec<Vec<f64>> {
    let mut c = Circuit::new();
    let s: Vec<NodeId> = (0..3).map(|k| c.node(&format!("s{k}"))).collect();
    let a: Vec<NodeId> = (0..3).map(|k| c.node(&format!("a{k}"))).collect();
    let b: Vec<NodeId> = (0..3).map(|k| c.node(&format!("b{k}"))).collect();
    for (k, w) in w.into_iter().enumerate() {
        c.add_voltage_source(&format!("V{k}"), s[k], G, w).unwrap();
        c.add_resistor(&format!("R{k}"), s[k], a[k], 10.0).unwrap();
    }
    let model = LineModel::transposed_three_phase(pos, zero, len);
    c.add_line("L3", (&a, G), (&b, G), model).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    for &n in &b {
        sim.add_probe(Probe::Voltage(n, G)).unwrap();
    }
    let mut sink = VecSink::new();
    sim.run(5e-3, &mut [], &mut sink).unwrap();
    sink.values
}

#[test]
fn three_phase_line_decouples_into_its_sequence_lines() {
    // zero-sequence excitation (the same voltage on all phases) travels on the ground mode alone:
    // each phase is a single line of the zero-sequence data; a (1, -1, 0) excitation is aerial: a
    // single line of the positive-sequence data carries it
    let pos = [0.03e-3, 0.9e-6, 12.7e-12];
    let zero = [0.3e-3, 2.8e-6, 8.0e-12];
    let len = 100e3;
    let step = |a: f64| Waveform::Dc(a);
    let single = |seq: [f64; 3], a: f64| {
        let mode = LineMode::from_per_metre(seq[0], seq[1], seq[2], len);
        let mut c = Circuit::new();
        let (s, x, y) = (c.node("s"), c.node("a"), c.node("b"));
        c.add_voltage_source("V", s, G, step(a)).unwrap();
        c.add_resistor("R", s, x, 10.0).unwrap();
        c.add_line("T", (&[x], G), (&[y], G), LineModel::single(mode))
            .unwrap();
        let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
        sim.add_probe(Probe::Voltage(y, G)).unwrap();
        let mut sink = VecSink::new();
        sim.run(5e-3, &mut [], &mut sink).unwrap();
        sink.values.remove(0)
    };
    let worst = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let v0 = three_phase_far_end([step(1.0), step(1.0), step(1.0)], pos, zero, len);
    let s0 = single(zero, 1.0);
    let e0 = (0..3).map(|k| worst(&v0[k], &s0)).fold(0.0, f64::max);
    let v1 = three_phase_far_end([step(1.0), step(-1.0), step(0.0)], pos, zero, len);
    let s1 = single(pos, 1.0);
    let e1 = worst(&v1[0], &s1).max(worst(&v1[1], &s1.iter().map(|v| -v).collect::<Vec<_>>()));
    let e1c = v1[2].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    println!(
        "three-phase vs sequence lines: zero {e0:.3e} V, aerial {e1:.3e} V, idle phase {e1c:.3e} V"
    );
    assert!(e0 < 1e-9 && e1 < 1e-9 && e1c < 1e-9);
}

#[test]
fn line_currents_balance_at_a_known_node_and_subnetworks_are_counted() {
    // a grounded source directly at the line: its KCL current is the line's, sign flipped
    let mut c = Circuit::new();
    let (a, b, d) = (c.node("a"), c.node("b"), c.node("d"));
    let v = c
        .add_voltage_source("V1", a, G, sine(1.0, 1e3, 0.0))
        .unwrap();
    let mode = LineMode {
        zc: 50.0,
        tau: 5e-6,
        r: 2.0,
    };
    let t = c
        .add_line("T1", (&[a], G), (&[b], G), LineModel::single(mode))
        .unwrap();
    c.add_resistor("R1", b, d, 20.0).unwrap();
    c.add_capacitor("C1", d, G, 1e-6, None).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    sim.add_probe(Probe::Current(v)).unwrap();
    sim.add_probe(Probe::Current(t)).unwrap();
    let mut sink = VecSink::new();
    sim.run(1e-3, &mut [], &mut sink).unwrap();
    let worst = sink.values[0]
        .iter()
        .zip(&sink.values[1])
        .map(|(iv, il)| (iv + il).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-15, "KCL at the source node off by {worst:e}");
    assert!(sink.values[1].iter().any(|i| i.abs() > 1e-3));
    // the known node is not solved; the far end's two nodes are one subnetwork
    let st = sim.stats();
    assert_eq!((st.subnetworks, st.largest_subnetwork), (1, 2));
}

#[test]
fn the_ends_of_a_line_are_separate_subnetworks() {
    let mut c = Circuit::new();
    let (s, a, b) = (c.node("s"), c.node("a"), c.node("b"));
    c.add_voltage_source("V1", s, G, Waveform::Dc(1.0)).unwrap();
    c.add_resistor("R1", s, a, 10.0).unwrap();
    let mode = LineMode {
        zc: 50.0,
        tau: 5e-6,
        r: 0.0,
    };
    c.add_line("T1", (&[a], G), (&[b], G), LineModel::single(mode))
        .unwrap();
    c.add_resistor("R2", b, G, 10.0).unwrap();
    let sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    assert_eq!(sim.stats().subnetworks, 2);
}

#[test]
fn bad_lines_are_refused() {
    let mode = |zc, tau, r| LineModel::single(LineMode { zc, tau, r });
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    for (m, what) in [
        (mode(0.0, 1e-6, 0.0), "surge impedance"),
        (mode(-5.0, 1e-6, 0.0), "surge impedance"),
        (mode(50.0, 0.0, 0.0), "travel time"),
        (mode(50.0, f64::NAN, 0.0), "travel time"),
        (mode(50.0, 1e-6, -1.0), "series resistance"),
    ] {
        let e = c.add_line("T", (&[a], G), (&[b], G), m).unwrap_err();
        assert!(e.to_string().contains(what), "{e}");
    }
    let e = c
        .add_line("T", (&[a], a), (&[b], G), mode(50.0, 1e-6, 0.0))
        .unwrap_err();
    assert!(e.to_string().contains("shorted"), "{e}");
    let e = c
        .add_line("T", (&[a, b], G), (&[b], G), mode(50.0, 1e-6, 0.0))
        .unwrap_err();
    assert!(e.to_string().contains("conductors"), "{e}");
    // a travel time below the step: use a pi-section
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    c.add_voltage_source("V", a, G, Waveform::Dc(1.0)).unwrap();
    c.add_line("T", (&[a], G), (&[b], G), mode(50.0, 0.5e-6, 0.0))
        .unwrap();
    let Err(e) = Simulation::new(c, SimOptions::new(1e-6)) else {
        panic!("a line shorter than a step was accepted");
    };
    assert!(matches!(e, CoreError::LineTooShort { .. }), "{e}");
    assert!(e.to_string().contains("pi-section"), "{e}");
}

#[test]
fn a_breaker_closing_between_steps_onto_a_line_converges_with_the_step() {
    // a switching instant off the grid makes the solves off the grid read the buffers at
    // fractional delays: the far-end voltage converges to the fine-step one as dt shrinks
    let run = |dt: f64| {
        let mut c = Circuit::new();
        let (s, a, b) = (c.node("s"), c.node("a"), c.node("b"));
        c.add_voltage_source("V1", s, G, sine(1.0, 50.0, 30.0))
            .unwrap();
        c.add_time_switch(
            "BRK",
            s,
            a,
            SwitchModel::default(),
            false,
            vec![1.2345e-3],
            false,
        )
        .unwrap();
        c.add_resistor("RA", a, G, 1e5).unwrap();
        let mode = LineMode::from_per_metre(0.03e-3, 0.9e-6, 12.7e-12, 150e3);
        c.add_line("T1", (&[a], G), (&[b], G), LineModel::single(mode))
            .unwrap();
        let mut sim = Simulation::new(c, SimOptions::new(dt)).unwrap();
        sim.add_probe(Probe::Voltage(b, G)).unwrap();
        let mut sink = VecSink::new();
        sim.run(10e-3, &mut [], &mut sink).unwrap();
        // the far-end voltage at 0.1 ms resolution (every run's grid has these points)
        let every = (1e-4 / dt).round() as usize;
        (
            sink.values[0]
                .iter()
                .step_by(every)
                .copied()
                .collect::<Vec<_>>(),
            sim.stats(),
        )
    };
    let (fine, _) = run(0.25e-6);
    let (a, st) = run(2e-6);
    let (b, _) = run(1e-6);
    assert!(st.interpolated_events >= 1);
    let err = |x: &[f64]| {
        let n = x.len().min(fine.len());
        (x[..n]
            .iter()
            .zip(&fine[..n])
            .map(|(p, q)| (p - q).powi(2))
            .sum::<f64>()
            / n as f64)
            .sqrt()
    };
    let (ea, eb) = (err(&a), err(&b));
    println!("breaker onto a line: RMS error vs dt = 0.25 us: {ea:.3e} (2 us), {eb:.3e} (1 us)");
    assert!(eb < ea, "no convergence: {ea:e} then {eb:e}");
    assert!(eb < 0.02, "RMS error {eb:e} at 1 us");
}

#[test]
fn coupled_rl_branches_have_mutual_resistance() {
    // DC steady state of v = R i: branch 1 driven by 1 V, branch 2 shorted, R = [[2, 1], [1, 3]]:
    // i = R^-1 (1, 0) = (3/5, -1/5)
    let mut c = Circuit::new();
    let (s, x) = (c.node("s"), c.node("x"));
    c.add_voltage_source("V", s, G, Waveform::Dc(1.0)).unwrap();
    let r = [2.0, 1.0, 1.0, 3.0];
    let l = [1e-3, 0.4e-3, 0.4e-3, 2e-3];
    let e = c.add_coupled_rl("Z", (&[s, x], &[G, G]), &r, &l).unwrap();
    c.add_resistor("RX", x, G, 1e-9).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-5)).unwrap();
    sim.add_probe(Probe::Current(e)).unwrap();
    sim.add_probe(Probe::WindingCurrent(e, 1)).unwrap();
    let mut sink = VecSink::new();
    sim.run(0.1, &mut [], &mut sink).unwrap();
    let (i1, i2) = (
        *sink.values[0].last().unwrap(),
        *sink.values[1].last().unwrap(),
    );
    assert!(
        (i1 - 0.6).abs() < 1e-6 && (i2 + 0.2).abs() < 1e-6,
        "i = ({i1}, {i2})"
    );
    // a matrix that is not positive definite is refused
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    let err = c
        .add_coupled_rl(
            "Z",
            (&[a, b], &[G, G]),
            &[1.0, 0.0, 0.0, 1.0],
            &[1.0, 2.0, 2.0, 1.0],
        )
        .unwrap_err();
    assert!(err.to_string().contains("positive definite"), "{err}");
}

#[test]
fn phase_matrices_of_a_transposed_line_give_its_sequence_model() {
    // the matrix form of a transposed line (self (X0 + 2 X1)/3, mutual (X0 - X1)/3) must simulate
    // as the Clarke model of its sequence data: the same far-end voltages, to rounding
    let pos = [0.03e-3, 0.9e-6, 12.7e-12];
    let zero = [0.3e-3, 2.8e-6, 8.0e-12];
    let len = 100e3;
    let mat = |x1: f64, x0: f64| -> Vec<f64> {
        let (s, m) = ((x0 + 2.0 * x1) / 3.0, (x0 - x1) / 3.0);
        (0..9).map(|i| if i % 4 == 0 { s } else { m }).collect()
    };
    let (r, l, c) = (
        mat(pos[0], zero[0]),
        mat(pos[1], zero[1]),
        mat(pos[2], zero[2]),
    );
    let (from_mat, coupling) = LineModel::from_phase_matrices(3, (&r, &l, &c), len).unwrap();
    assert!(
        coupling < 1e-9,
        "transposed: the modes decouple R too, got {coupling:e}"
    );
    let run = |model: LineModel| {
        let mut ckt = Circuit::new();
        let s: Vec<NodeId> = (0..3).map(|k| ckt.node(&format!("s{k}"))).collect();
        let a: Vec<NodeId> = (0..3).map(|k| ckt.node(&format!("a{k}"))).collect();
        let b: Vec<NodeId> = (0..3).map(|k| ckt.node(&format!("b{k}"))).collect();
        for k in 0..3 {
            let w = sine(1.0, 50.0, -120.0 * k as f64);
            ckt.add_voltage_source(&format!("V{k}"), s[k], G, w)
                .unwrap();
            ckt.add_resistor(&format!("R{k}"), s[k], a[k], 10.0 + k as f64)
                .unwrap();
            ckt.add_resistor(&format!("RL{k}"), b[k], G, 1e4).unwrap();
        }
        ckt.add_line("L", (&a, G), (&b, G), model).unwrap();
        let mut sim = Simulation::new(ckt, SimOptions::new(2e-6)).unwrap();
        for &n in &b {
            sim.add_probe(Probe::Voltage(n, G)).unwrap();
        }
        let mut sink = VecSink::new();
        sim.run(20e-3, &mut [], &mut sink).unwrap();
        sink.values
    };
    let va = run(from_mat);
    let vb = run(LineModel::transposed_three_phase(pos, zero, len));
    let worst = (0..3)
        .flat_map(|k| va[k].iter().zip(&vb[k]).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    let peak = vb[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    println!("matrix form vs sequence form: max difference {worst:.3e} V (peak {peak:.3} V)");
    assert!(worst < 1e-9 * peak.max(1.0), "difference {worst:e}");
    // bad matrices
    let bad = LineModel::from_phase_matrices(
        2,
        (&[0.0; 4], &[1.0, 2.0, 2.0, 1.0], &[1.0, 0.0, 0.0, 1.0]),
        1.0,
    );
    assert!(bad.unwrap_err().to_string().contains("positive definite"));
    let asym = LineModel::from_phase_matrices(
        2,
        (
            &[0.0, 1.0, 0.0, 0.0],
            &[1.0, 0.0, 0.0, 1.0],
            &[1.0, 0.0, 0.0, 1.0],
        ),
        1.0,
    );
    assert!(asym.unwrap_err().to_string().contains("symmetric"));
}

#[test]
fn phase_matrices_whose_products_overflow_are_refused() {
    let big = [1e300, 0.0, 0.0, 1e300];
    let r = LineModel::from_phase_matrices(2, (&[0.0; 4], &big, &big), 1.0);
    assert!(r.is_err(), "{r:?}");
}

#[test]
fn a_line_too_long_for_its_buffer_is_refused() {
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    c.add_voltage_source("V", a, G, Waveform::Dc(1.0)).unwrap();
    let mode = LineMode {
        zc: 50.0,
        tau: 1.0,
        r: 0.0,
    };
    c.add_line("T", (&[a], G), (&[b], G), LineModel::single(mode))
        .unwrap();
    let Err(e) = Simulation::new(c, SimOptions::new(1e-9)) else {
        panic!("a 1e9-step line was accepted");
    };
    assert!(e.to_string().contains("MAX_LINE_HISTORY"), "{e}");
}
