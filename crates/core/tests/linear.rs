//! Linear circuits against closed-form solutions: RL and RLC steps, LC energy conservation, coupled
#![allow(clippy::needless_range_loop)]
//! inductors, three-phase RL steady state.

mod common;
use common::*;
use emt_core::*;
use std::f64::consts::PI;

const G: NodeId = NodeId::GROUND;

#[test]
fn rl_step_response() {
    // i(t) = V/R (1 - exp(-t R/L)), tau = 1 ms
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    c.add_voltage_source("V1", a, G, Waveform::Dc(10.0))
        .unwrap();
    c.add_resistor("R1", a, b, 10.0).unwrap();
    let l = c.add_inductor("L1", b, G, 10e-3, None).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    sim.add_probe(Probe::Current(l)).unwrap();
    let mut s = VecSink::new();
    sim.run(5e-3, &mut [], &mut s).unwrap();
    let err =
        s.t.iter()
            .zip(&s.values[0])
            .map(|(&t, &i)| (i - (1.0 - (-t / 1e-3).exp())).abs())
            .fold(0.0, f64::max);
    println!("RL step: max |i - i_exact| = {err:.3e} A (of 1 A)");
    assert!(err < 1e-6, "max error {err:e}");
}

fn rlc_error(dt: f64, damping: Damping) -> f64 {
    // vC(t) = 1 - exp(-a t)(cos wd t + a/wd sin wd t), a = R/2L, wd = sqrt(1/LC - a^2)
    let (r, l, cap) = (10.0, 1e-3, 1e-6);
    let mut c = Circuit::new();
    let (n1, n2, n3) = (c.node("1"), c.node("2"), c.node("3"));
    c.add_voltage_source("V1", n1, G, Waveform::Dc(1.0))
        .unwrap();
    c.add_resistor("R1", n1, n2, r).unwrap();
    c.add_inductor("L1", n2, n3, l, None).unwrap();
    c.add_capacitor("C1", n3, G, cap, None).unwrap();
    let mut o = SimOptions::new(dt);
    o.damping = damping;
    let mut sim = Simulation::new(c, o).unwrap();
    sim.add_probe(Probe::Voltage(n3, G)).unwrap();
    let mut s = VecSink::new();
    sim.run(2e-3, &mut [], &mut s).unwrap();
    let a = r / (2.0 * l);
    let wd = (1.0 / (l * cap) - a * a).sqrt();
    s.t.iter()
        .zip(&s.values[0])
        .map(|(&t, &v)| {
            (v - (1.0 - (-a * t).exp() * ((wd * t).cos() + a / wd * (wd * t).sin()))).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn series_rlc_underdamped_step() {
    // trapezoidal rule: global error O(dt^2) (phase error about (w dt)^2/12 per radian)
    let e1 = rlc_error(1e-6, Damping::Cda);
    let e2 = rlc_error(0.5e-6, Damping::Cda);
    let e1n = rlc_error(1e-6, Damping::None);
    println!("RLC step: max |vC - exact| = {e1:.3e} V at dt=1us, {e2:.3e} V at dt=0.5us (ratio {:.2}); {e1n:.3e} V with damping off", e1 / e2);
    assert_eq!(
        e1, e1n,
        "no switching event: the damping option must not matter"
    );
    assert!(e1 < 3e-4, "max error {e1:e}");
    // second-order convergence: halving dt divides the error by about 4
    assert!(
        e1 / e2 > 3.5 && e1 / e2 < 4.5,
        "convergence ratio {}",
        e1 / e2
    );
}

fn lc_tank(damping: Damping) -> (f64, f64) {
    // C charged to 1 V discharging into L: energy 0.5 C v^2 + 0.5 L i^2 must stay constant.
    let (l, cap) = (1e-3, 1e-6);
    let mut c = Circuit::new();
    let a = c.node("a");
    let lid = c.add_inductor("L1", a, G, l, None).unwrap();
    c.add_capacitor("C1", a, G, cap, Some(1.0)).unwrap();
    let mut o = SimOptions::new(1e-6);
    o.damping = damping;
    let mut sim = Simulation::new(c, o).unwrap();
    sim.add_probe(Probe::Voltage(a, G)).unwrap();
    sim.add_probe(Probe::Current(lid)).unwrap();
    let mut s = VecSink::new();
    sim.run(0.1, &mut [], &mut s).unwrap();
    assert_eq!(s.t.len(), 100_001);
    let e = |k: usize| 0.5 * cap * s.values[0][k].powi(2) + 0.5 * l * s.values[1][k].powi(2);
    let e0 = e(1);
    let mut worst = 0.0f64;
    for k in 1..s.t.len() {
        worst = worst.max((e(k) - e0).abs() / e0);
    }
    // amplitude equivalent of the conserved energy
    (worst, (2.0 * e0 / cap).sqrt())
}

#[test]
fn lossless_lc_tank_keeps_amplitude() {
    let (drift, amp) = lc_tank(Damping::None);
    let (drift_cda, amp_cda) = lc_tank(Damping::Cda);
    // the two backward-Euler start-up half steps scale the amplitude by exactly 1/(1 + (w h)^2), h = dt/2;
    // afterwards the trapezoidal rule conserves the energy
    let wh = 0.5e-6 / (1e-3f64 * 1e-6).sqrt();
    let amp_be = 1.0 / (1.0 + wh * wh);
    println!(
        "LC tank, 100000 steps: energy drift {drift:.2e} / {drift_cda:.2e} (no damping / CDA); amplitude {amp:.9} V / {amp_cda:.9} V (expected {amp_be:.9})"
    );
    assert!(
        drift < 1e-9 && drift_cda < 1e-9,
        "energy drift {drift:e} {drift_cda:e}"
    );
    assert!((amp - amp_be).abs() < 1e-9, "amplitude {amp} vs {amp_be}");
    assert!(
        (amp_cda - amp_be).abs() < 1e-9,
        "amplitude {amp_cda} vs {amp_be}"
    );
}

#[test]
fn coupled_inductors_match_phasor_solution() {
    // primary: V -> R1 -> L1; secondary L2 -> Rload; M = k sqrt(L1 L2)
    let (l1, l2, k, r1, rl, f) = (10e-3, 2.5e-3, 0.95, 1.0, 5.0, 50.0);
    let mut c = Circuit::new();
    let (s, p, q) = (c.node("s"), c.node("p"), c.node("q"));
    c.add_voltage_source("V1", s, G, sine(100.0, f, 0.0))
        .unwrap();
    c.add_resistor("R1", s, p, r1).unwrap();
    let a = c.add_inductor("L1", p, G, l1, None).unwrap();
    let b = c.add_inductor("L2", q, G, l2, None).unwrap();
    c.add_coupling("K1", a, b, k).unwrap();
    c.add_resistor("RL", q, G, rl).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    sim.add_probe(Probe::Voltage(q, G)).unwrap();
    let mut sk = VecSink::new();
    sim.run(0.2, &mut [], &mut sk).unwrap();
    let (amp, ph) = phasor(&sk.t, &sk.values[0], f, 0.18);
    // phasor: [V] = [R1 + jwL1, jwM; jwM, jwL2 + RL] [I1; -I2'] with secondary current into RL
    let w = 2.0 * PI * f;
    let m = k * (l1 * l2).sqrt();
    let z11 = C(r1, w * l1);
    let z22 = C(rl, w * l2);
    let zm = C(0.0, w * m);
    // I1 z11 + I2 zm = V ; I1 zm + I2 z22 = 0 (I2 = current in L2 from q to ground, RL carries -I2)
    let v = C(100.0, 0.0);
    let i2 = C(0.0, 0.0) - v * zm / (z11 * z22 - zm * zm);
    let vq = C(0.0, 0.0) - i2 * C(rl, 0.0);
    // sim phasor uses sine reference; the source is a sine at 0 deg, so compare angle to vq.arg()
    let (ea, ep) = ((amp - vq.abs()) / vq.abs(), wrap(ph - vq.arg()));
    println!(
        "coupled L: |Vq| sim {amp:.5} vs phasor {:.5} (rel {ea:.2e}), phase error {:.4} deg",
        vq.abs(),
        ep.to_degrees()
    );
    assert!(ea.abs() < 1e-3 && ep.abs() < 1e-3);
}

#[test]
fn three_phase_rl_steady_state() {
    let (vll, f, rs, ls, rl, ll) = (11e3, 50.0, 0.5, 5e-3, 20.0, 30e-3);
    let mut c = Circuit::new();
    let s = [c.node("sa"), c.node("sb"), c.node("sc")];
    let m = [c.node("ma"), c.node("mb"), c.node("mc")];
    let bus = [c.node("a"), c.node("b"), c.node("c")];
    let ld = [c.node("la"), c.node("lb"), c.node("lc")];
    let n = c.node("n");
    c.add_three_phase_source("VS", s, G, vll, f, 0.0).unwrap();
    let mut il = vec![];
    for p in 0..3 {
        c.add_resistor(&format!("Rs{p}"), s[p], m[p], rs).unwrap();
        c.add_inductor(&format!("Ls{p}"), m[p], bus[p], ls, None)
            .unwrap();
        c.add_resistor(&format!("Rl{p}"), bus[p], ld[p], rl)
            .unwrap();
        il.push(
            c.add_inductor(&format!("Ll{p}"), ld[p], n, ll, None)
                .unwrap(),
        );
    }
    // floating star point: tie it weakly so that the common mode is defined
    c.add_resistor("Rn", n, G, 1e6).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    for p in 0..3 {
        sim.add_probe(Probe::Current(il[p])).unwrap();
        sim.add_probe(Probe::Voltage(bus[p], G)).unwrap();
    }
    let mut sk = VecSink::new();
    sim.run(0.3, &mut [], &mut sk).unwrap();
    let w = 2.0 * PI * f;
    let z = C(rs + rl, w * (ls + ll));
    let vp = vll * (2.0f64 / 3.0).sqrt();
    let mut worst: (f64, f64) = (0.0, 0.0);
    for p in 0..3 {
        let v = C::polar(vp, -(p as f64) * 2.0 * PI / 3.0);
        let i = v / z;
        let vbus = v - i * C(rs, w * ls);
        for (col, want) in [(2 * p, i), (2 * p + 1, vbus)] {
            let (amp, ph) = phasor(&sk.t, &sk.values[col], f, 0.28);
            let ea = (amp - want.abs()) / want.abs();
            let ep = wrap(ph - want.arg());
            worst.0 = worst.0.max(ea.abs());
            worst.1 = worst.1.max(ep.abs());
        }
    }
    println!(
        "three-phase RL: worst amplitude error {:.2e} (relative), worst phase error {:.2e} deg",
        worst.0,
        worst.1.to_degrees()
    );
    assert!(worst.0 < 1e-4 && worst.1 < 1e-4, "{worst:?}");
}

#[test]
fn four_coupled_inductors_match_phasor_solution() {
    // a group of four mutually coupled inductors (the engine's general m-port kernels; two and
    // three ports have unrolled ones): L1 driven through R1, L2..L4 each loaded by a resistor
    use nalgebra::{Complex, Matrix4, Vector4};
    let l = [10e-3, 4e-3, 2.5e-3, 6e-3];
    let kk = [
        (0, 1, 0.9),
        (0, 2, 0.8),
        (0, 3, 0.85),
        (1, 2, 0.7),
        (1, 3, 0.6),
        (2, 3, 0.75),
    ];
    let (r1, rl, f) = (1.0, [0.0, 5.0, 3.0, 8.0], 50.0);
    let mut c = Circuit::new();
    let s = c.node("s");
    let nodes = [c.node("p"), c.node("q2"), c.node("q3"), c.node("q4")];
    c.add_voltage_source("V1", s, G, sine(100.0, f, 0.0))
        .unwrap();
    c.add_resistor("R1", s, nodes[0], r1).unwrap();
    let ids: Vec<_> = (0..4)
        .map(|j| {
            c.add_inductor(&format!("L{}", j + 1), nodes[j], G, l[j], None)
                .unwrap()
        })
        .collect();
    for (n, &(a, b, k)) in kk.iter().enumerate() {
        c.add_coupling(&format!("K{n}"), ids[a], ids[b], k).unwrap();
    }
    for j in 1..4 {
        c.add_resistor(&format!("RL{j}"), nodes[j], G, rl[j])
            .unwrap();
    }
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    for j in 1..4 {
        sim.add_probe(Probe::Voltage(nodes[j], G)).unwrap();
    }
    let mut sk = VecSink::new();
    sim.run(0.2, &mut [], &mut sk).unwrap();
    // phasors: V e1 = (R + jwL) I with I_j the current in L_j to ground; v(q_j) = -RL_j I_j
    let w = 2.0 * PI * f;
    let mut z = Matrix4::<Complex<f64>>::zeros();
    for j in 0..4 {
        z[(j, j)] = Complex::new(if j == 0 { r1 } else { rl[j] }, w * l[j]);
    }
    for &(a, b, k) in &kk {
        let m = Complex::new(0.0, w * k * (l[a] * l[b]).sqrt());
        z[(a, b)] = m;
        z[(b, a)] = m;
    }
    let v = Vector4::new(Complex::new(100.0, 0.0), 0.0.into(), 0.0.into(), 0.0.into());
    let i = z.lu().solve(&v).expect("nonsingular impedance matrix");
    for j in 1..4 {
        let vq = -i[j] * rl[j];
        let (amp, ph) = phasor(&sk.t, &sk.values[j - 1], f, 0.18);
        let (ea, ep) = ((amp - vq.norm()) / vq.norm(), wrap(ph - vq.arg()));
        println!("four coupled L: |Vq{}| sim {amp:.5} vs phasor {:.5} (rel {ea:.2e}), phase {ep:.2e} rad", j + 1, vq.norm());
        assert!(
            ea.abs() < 1e-3 && ep.abs() < 1e-3,
            "q{}: {ea:e} {ep:e}",
            j + 1
        );
    }
}
