//! The steady start (`Simulation::start_steady`): a run started in the periodic steady state is
//! periodic from its first cycle, at the phasor amplitude, and equals the last cycles of a long
//! run started from rest; for an RLC tank, a three-phase RL network with a floating star point and
//! a coupled pair, a transformer feeding a load, and an open lossless line. Refusals name the
//! element.

use emt_core::scan::Complex;
use emt_core::*;
use std::f64::consts::PI;

const G: NodeId = NodeId::GROUND;
const F: f64 = 50.0;

fn sine(va: f64, phase_deg: f64) -> Waveform {
    Waveform::Sin {
        vo: 0.0,
        va,
        freq: F,
        td: 0.0,
        theta: 0.0,
        phase_deg,
    }
}

/// Run `c` with probes `probes` for `t_stop` at `dt`, from rest or from the steady state.
fn run(c: Circuit, probes: &[Probe], dt: f64, t_stop: f64, steady: bool) -> VecSink {
    let mut sim = Simulation::new(c, SimOptions::new(dt)).unwrap();
    for p in probes {
        sim.add_probe(*p).unwrap();
    }
    if steady {
        sim.start_steady().unwrap();
    }
    let mut sink = VecSink::new();
    sim.run(t_stop, &mut [], &mut sink).unwrap();
    sink
}

/// The largest difference between cycle `a` and cycle `b` (0-based, `n` samples a cycle) of
/// `x`, relative to the peak of `x`.
fn cycle_diff(x: &[f64], n: usize, a: usize, b: usize) -> f64 {
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (0..n)
        .map(|k| (x[a * n + k] - x[b * n + k]).abs())
        .fold(0.0, f64::max)
        / peak
}

/// RS-L-C series feeding a parallel RLC tank: the first cycle equals the fifth, the capacitor
/// voltage's amplitude is the phasor's.
#[test]
fn an_rlc_tank_is_periodic_from_the_first_cycle() {
    let dt = 1e-6;
    let mut c = Circuit::new();
    let (s, a, m) = (c.node("s"), c.node("a"), c.node("m"));
    c.add_voltage_source("V1", s, G, sine(100.0, 30.0)).unwrap();
    c.add_resistor("RS", s, a, 2.0).unwrap();
    c.add_inductor("LS", a, m, 10e-3, None).unwrap();
    c.add_resistor("RP", m, G, 50.0).unwrap();
    c.add_inductor("LP", m, G, 40e-3, None).unwrap();
    c.add_capacitor("CP", m, G, 100e-6, None).unwrap();
    // the exact phasor of v(m)
    let w = 2.0 * PI * F;
    let j = |x: f64| Complex::new(0.0, x);
    let zp = 1.0 / (Complex::new(1.0 / 50.0, 0.0) + 1.0 / j(w * 40e-3) + j(w * 100e-6));
    let e = Complex::from_polar(100.0, 30f64.to_radians() - PI / 2.0);
    let vm = e * zp / (Complex::new(2.0, 0.0) + j(w * 10e-3) + zp);
    let probes = [Probe::Voltage(m, G)];
    let s = run(c, &probes, dt, 5.0 / F, true);
    let n = (1.0 / (F * dt)).round() as usize;
    let d = cycle_diff(&s.values[0], n, 0, 4);
    let peak = s.values[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let t0 = s.values[0][0];
    println!(
        "tank: cycle 1 vs 5 {d:.3e} of the peak; peak {peak:.6} V, phasor {:.6} V; v(0) {t0:.6} V, Re(phasor) {:.6} V",
        vm.norm(),
        vm.re
    );
    assert!(d < 1e-4, "cycle 1 vs 5: {d:.3e} of the peak");
    assert!(
        (peak - vm.norm()).abs() < 1e-4 * vm.norm(),
        "{peak} vs {}",
        vm.norm()
    );
    assert!(
        (t0 - vm.re).abs() < 1e-9 * vm.norm(),
        "v(0) {t0} vs {}",
        vm.re
    );
}

/// The steady start equals the last cycle of a run from rest that has settled (10 cycles of the
/// slowest time constant): worst difference over one cycle of each probe, relative to its peak.
fn settled_vs_steady(build: impl Fn() -> (Circuit, Vec<Probe>), t_settle: f64) -> f64 {
    let dt = 1e-6;
    let n = (1.0 / (F * dt)).round() as usize;
    let (c, probes) = build();
    let steady = run(c, &probes, dt, 1.0 / F, true);
    let (c, probes) = build();
    let cycles = (t_settle * F).ceil();
    let rest = run(c, &probes, dt, cycles / F, false);
    let off = rest.t.len() - 1 - n;
    let mut worst = 0.0f64;
    for (p, (a, b)) in steady.values.iter().zip(&rest.values).enumerate() {
        let peak = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut w = 0.0f64;
        for k in 0..=n {
            w = w.max((a[k] - b[off + k]).abs() / peak);
        }
        println!(
            "  probe {p}: {w:.3e} of its peak {peak:.6e}; t=0: steady {:.6e}, settled {:.6e}",
            a[0], b[off]
        );
        worst = worst.max(w);
    }
    worst
}

/// Three-phase source behind coupled R-L, star RL load with a floating neutral: the steady start
/// against the settled run (L/R = 2 ms; 0.2 s from rest).
#[test]
fn three_phase_rl_with_a_floating_star_equals_the_settled_run() {
    let build = || {
        let mut c = Circuit::new();
        let mut probes = Vec::new();
        let nl = c.node("nl");
        let mut ls = Vec::new();
        for (k, ph) in ["a", "b", "c"].iter().enumerate() {
            let s = c.node(&format!("s{ph}"));
            let m = c.node(&format!("m{ph}"));
            let l = c.node(&format!("l{ph}"));
            let na = c.node(&format!("n{ph}"));
            let src = c
                .add_voltage_source(&format!("V{ph}"), s, G, sine(8980.0, -120.0 * k as f64))
                .unwrap();
            c.add_resistor(&format!("RS{ph}"), s, m, 0.5).unwrap();
            ls.push(
                c.add_inductor(&format!("LS{ph}"), m, l, 5e-3, None)
                    .unwrap(),
            );
            c.add_resistor(&format!("RL{ph}"), l, na, 10.0).unwrap();
            c.add_inductor(&format!("LL{ph}"), na, nl, 20e-3, None)
                .unwrap();
            probes.push(Probe::Voltage(l, G));
            probes.push(Probe::Current(src));
        }
        c.add_coupling("K1", ls[0], ls[1], 0.3).unwrap();
        probes.push(Probe::Voltage(nl, G));
        (c, probes)
    };
    let d = settled_vs_steady(build, 0.2);
    println!("three-phase RL: steady start vs settled run {d:.3e} of the peak");
    assert!(d < 1e-4, "{d:.3e}");
}

/// A two-winding transformer (11 kV / 400 V, magnetising Rm 50 kohm and Lm 20 H) feeding an RL
/// load. From rest its magnetising current's offset decays with Lm / 1.5 ohm = 13 s, so instead
/// of a settled run the reference is the T model's phasor solution: the steady start is periodic
/// from the first cycle and at the phasor amplitudes of the source current and the load voltage.
#[test]
fn a_transformer_feeding_a_load_starts_at_its_phasor_solution() {
    let dt = 1e-6;
    let mut c = Circuit::new();
    let (s, p, q, r) = (c.node("s"), c.node("p"), c.node("q"), c.node("r"));
    let vpk = 11e3 * 2f64.sqrt();
    let v = c.add_voltage_source("V1", s, G, sine(vpk, 10.0)).unwrap();
    c.add_resistor("RS", s, p, 1.0).unwrap();
    let w = [
        Winding {
            pos: p,
            neg: G,
            v_rated: 11e3,
            r: 0.5,
            l_leak: 5e-3,
        },
        Winding {
            pos: q,
            neg: G,
            v_rated: 400.0,
            r: 1e-3,
            l_leak: 10e-6,
        },
    ];
    c.add_transformer("T1", &w, 50e3, 20.0).unwrap();
    c.add_resistor("RL", q, r, 1.0).unwrap();
    c.add_inductor("LL", r, G, 2e-3, None).unwrap();
    let probes = [Probe::Current(v), Probe::Voltage(q, G)];
    let sink = run(c, &probes, dt, 5.0 / F, true);
    let n = (1.0 / (F * dt)).round() as usize;
    let d = (0..2)
        .map(|k| cycle_diff(&sink.values[k], n, 0, 4))
        .fold(0.0, f64::max);
    // T model referred to winding 1
    let om = 2.0 * PI * F;
    let j = |x: f64| Complex::new(0.0, x);
    let a = 11e3 / 400.0;
    let z2 = (Complex::new(1e-3 + 1.0, 0.0) + j(om * (10e-6 + 2e-3))) * (a * a);
    let zm = 1.0 / (Complex::new(1.0 / 50e3, 0.0) + 1.0 / j(om * 20.0));
    let zpar = zm * z2 / (zm + z2);
    let zin = Complex::new(1.0 + 0.5, 0.0) + j(om * 5e-3) + zpar;
    let is = vpk / zin.norm();
    let vmid = Complex::new(vpk, 0.0) * zpar / zin;
    let vq = vmid.norm() / a * (Complex::new(1.0, 0.0) + j(om * 2e-3)).norm()
        / (Complex::new(1.0 + 1e-3, 0.0) + j(om * (2e-3 + 10e-6))).norm();
    let peak = |k: usize| sink.values[k].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    println!(
        "transformer: cycle 1 vs 5 {d:.3e}; source current peak {:.6} A (phasor {is:.6}), v(q) peak {:.6} V (phasor {vq:.6})",
        peak(0),
        peak(1)
    );
    assert!(d < 1e-4, "{d:.3e}");
    assert!((peak(0) - is).abs() < 1e-4 * is);
    assert!((peak(1) - vq).abs() < 1e-4 * vq);
}

/// A lossless line (Zc 400 ohm, 1.234 ms: not a multiple of the step) open at its far end, fed
/// through 100 ohm: periodic from the first cycle (the far-end voltage, cycle 1 against cycle 5).
#[test]
fn an_open_lossless_line_is_periodic_from_the_first_cycle() {
    let dt = 1e-6;
    let mut c = Circuit::new();
    let (s, a, b) = (c.node("s"), c.node("a"), c.node("b"));
    c.add_voltage_source("V1", s, G, sine(1000.0, 0.0)).unwrap();
    c.add_resistor("RS", s, a, 100.0).unwrap();
    let mode = LineMode {
        zc: 400.0,
        tau: 1.2345e-3,
        r: 0.0,
    };
    let t = c
        .add_line("T1", (&[a], G), (&[b], G), LineModel::single(mode))
        .unwrap();
    let probes = [
        Probe::Voltage(b, G),
        Probe::Voltage(a, G),
        Probe::LineCurrent(t, 0),
    ];
    let sink = run(c, &probes, dt, 5.0 / F, true);
    let n = (1.0 / (F * dt)).round() as usize;
    let d = (0..probes.len())
        .map(|k| cycle_diff(&sink.values[k], n, 0, 4))
        .fold(0.0, f64::max);
    // the exact far-end phasor: V / cos(w tau) seen through RS (the open line's input impedance
    // is -j Zc cot(w tau))
    let w = 2.0 * PI * F;
    let zin = Complex::new(0.0, -400.0 / (w * mode.tau).tan());
    let va = Complex::new(1000.0, 0.0) * zin / (zin + 100.0);
    let vb = va / (w * mode.tau).cos();
    let peak = sink.values[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    println!(
        "open line: cycle 1 vs 5 {d:.3e} of the peak; far-end peak {peak:.4} V, phasor {:.4} V",
        vb.norm()
    );
    assert!(d < 1e-4, "{d:.3e}");
    assert!((peak - vb.norm()).abs() < 1e-3 * vb.norm());
}

/// What cannot start in the steady state is an error naming the element.
#[test]
fn refusals_name_the_element() {
    let refuse = |c: Circuit| -> String {
        let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
        sim.start_steady().expect_err("no steady state").to_string()
    };
    let mut c = Circuit::new();
    let a = c.node("a");
    c.add_voltage_source(
        "VP",
        a,
        G,
        Waveform::Pulse {
            v1: 0.0,
            v2: 1.0,
            td: 0.0,
            tr: 1e-6,
            tf: 1e-6,
            pw: 1e-3,
            per: 2e-3,
        },
    )
    .unwrap();
    c.add_resistor("R1", a, G, 1.0).unwrap();
    let e = refuse(c);
    assert!(e.contains("`VP`") && e.contains("PULSE"), "{e}");

    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    c.add_voltage_source("V1", a, G, sine(10.0, 0.0)).unwrap();
    c.add_diode("D1", a, b, DiodeModel::default()).unwrap();
    c.add_resistor("R1", b, G, 10.0).unwrap();
    let e = refuse(c);
    assert!(e.contains("`D1`") && e.contains("conduct"), "{e}");

    let mut c = Circuit::new();
    let a = c.node("a");
    let delayed = Waveform::Sin {
        vo: 0.0,
        va: 1.0,
        freq: F,
        td: 1e-3,
        theta: 0.0,
        phase_deg: 0.0,
    };
    c.add_voltage_source("VD", a, G, delayed).unwrap();
    c.add_resistor("R1", a, G, 1.0).unwrap();
    let e = refuse(c);
    assert!(e.contains("`VD`") && e.contains("delay"), "{e}");
}

/// A lossy transposed three-phase line (150 km, 400 kV-like sequence data) behind a three-phase
/// source with an unbalanced load at its far end: periodic from the first cycle (the modal
/// transformation and the line's past waves of all three modes). The residual is the difference
/// between the exact distributed loss of the phasor solution and the lumped R/4, R/2, R/4 of the
/// time-domain model.
#[test]
fn a_lossy_three_phase_line_is_periodic_from_the_first_cycle() {
    let dt = 1e-6;
    let mut c = Circuit::new();
    let model = LineModel::transposed_three_phase(
        [0.03e-3, 0.9e-6, 12.5e-12],
        [0.25e-3, 2.8e-6, 8.0e-12],
        150e3,
    );
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut probes = Vec::new();
    for (k, ph) in ["a", "b", "c"].iter().enumerate() {
        let s = c.node(&format!("s{ph}"));
        let x = c.node(&format!("x{ph}"));
        let y = c.node(&format!("y{ph}"));
        c.add_voltage_source(&format!("V{ph}"), s, G, sine(326e3, -120.0 * k as f64))
            .unwrap();
        c.add_resistor(&format!("RS{ph}"), s, x, 5.0).unwrap();
        c.add_resistor(&format!("RL{ph}"), y, G, 500.0 * (1.0 + k as f64))
            .unwrap();
        probes.push(Probe::Voltage(y, G));
        a.push(x);
        b.push(y);
    }
    let t = c.add_line("L1", (&a, G), (&b, G), model).unwrap();
    for k in 0..3 {
        probes.push(Probe::LineCurrent(t, k));
    }
    let sink = run(c, &probes, dt, 5.0 / F, true);
    let n = (1.0 / (F * dt)).round() as usize;
    let d = (0..probes.len())
        .map(|k| cycle_diff(&sink.values[k], n, 0, 4))
        .fold(0.0, f64::max);
    println!("three-phase lossy line: cycle 1 vs 5 {d:.3e} of the peak");
    assert!(d < 1e-4, "{d:.3e}");
}
