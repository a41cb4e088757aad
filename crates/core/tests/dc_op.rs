//! The DC operating-point start (`Simulation::start_op`): every node and branch at the analytic
//! DC solution at t = 0, and a DC network stays there (the first steps continue it); two-state
//! diodes settle to their conduction state, SPICE junctions to the Newton solution of their
//! exponential law (checked against bisection), saturable inductors to the segment of their DC
//! current; a node reached only through capacitors
//! takes its capacitive divider's voltage; one fed by a current source is an error naming it.

use emt_core::*;

const G: NodeId = NodeId::GROUND;

/// Run `c` from its operating point for `steps` steps of `dt`, probing `probes`.
fn run_op(c: Circuit, probes: &[Probe], dt: f64, steps: usize) -> (VecSink, scan::OpStats) {
    let mut sim = Simulation::new(c, SimOptions::new(dt)).unwrap();
    for p in probes {
        sim.add_probe(*p).unwrap();
    }
    let st = sim.start_op().unwrap();
    let mut sink = VecSink::new();
    sim.run(steps as f64 * dt, &mut [], &mut sink).unwrap();
    (sink, st)
}

/// The largest deviation of column `k` from `want` over every recorded row.
fn worst(s: &VecSink, k: usize, want: f64) -> f64 {
    s.values[k]
        .iter()
        .fold(0.0f64, |m, v| m.max((v - want).abs()))
}

#[test]
fn an_rlc_network_with_dc_bias_starts_and_stays_at_its_dc_solution() {
    // V1 5 V - R1 1k - b; C1 b-0 1u, R2 b-0 1k, L1 b-c 10m, R3 c-0 500: v(b) = 5 (1k||500)/(1k + 1k||500)
    let mut c = Circuit::new();
    let (a, b, cc) = (c.node("a"), c.node("b"), c.node("c"));
    c.add_voltage_source("V1", a, G, Waveform::Dc(5.0)).unwrap();
    c.add_resistor("R1", a, b, 1e3).unwrap();
    c.add_capacitor("C1", b, G, 1e-6, None).unwrap();
    c.add_resistor("R2", b, G, 1e3).unwrap();
    let l1 = c.add_inductor("L1", b, cc, 10e-3, None).unwrap();
    c.add_resistor("R3", cc, G, 500.0).unwrap();
    let rp = 1e3 * 500.0 / 1500.0;
    let vb = 5.0 * rp / (1e3 + rp);
    let probes = [
        Probe::Voltage(b, G),
        Probe::Current(l1),
        Probe::Voltage(cc, G),
    ];
    let (s, st) = run_op(c, &probes, 1e-6, 2000);
    assert_eq!(st.newton_iterations, 1);
    assert!(worst(&s, 0, vb) < 1e-9 * vb, "v(b) {:?}", &s.values[0][..3]);
    assert!(
        worst(&s, 1, vb / 500.0) < 1e-9,
        "i(L1) {:?}",
        &s.values[1][..3]
    );
    assert!(worst(&s, 2, vb) < 1e-9 * vb);
}

#[test]
fn two_state_diodes_settle_to_a_consistent_conduction_state() {
    // V1 10 V feeds D1 (vf 0.7, ron 10 m) into R1 1k; D2 reversed across R1's far node: off
    let mut c = Circuit::new();
    let (a, k) = (c.node("a"), c.node("k"));
    c.add_voltage_source("V1", a, G, Waveform::Dc(10.0))
        .unwrap();
    let m = DiodeModel {
        ron: 0.01,
        roff: 1e6,
        vf: 0.7,
    };
    c.add_diode("D1", a, k, m).unwrap();
    let d2 = c.add_diode("D2", k, a, m).unwrap();
    let r1 = c.add_resistor("R1", k, G, 1e3).unwrap();
    // off D2 in parallel: 1e-6 S across the diode
    let i = (10.0 - 0.7) / (1e3 + 0.01 + 0.01 * 1e3 * 1e-6);
    let probes = [Probe::Current(r1), Probe::SwitchState(d2)];
    let (s, st) = run_op(c, &probes, 1e-6, 100);
    assert_eq!(st.diodes_on, 1);
    assert!(worst(&s, 0, i) < 1e-6 * i, "{} vs {i}", s.values[0][0]);
    assert!(s.values[1].iter().all(|&x| x == 0.0));
}

/// The junction's current at `v`: ngspice's forward law plus gmin.
fn junction(is: f64, n: f64, v: f64) -> f64 {
    is * ((v / (n * VT_27C)).exp() - 1.0) + 1e-12 * v
}

#[test]
fn a_spice_diode_bias_point_is_the_newton_solution_of_its_law() {
    // V1 5 V - R1 1k - D1 (IS 1e-14, N 1) - ground: 5 = 1000 i + v, i = junction(v)
    let mut c = Circuit::new();
    let (a, k) = (c.node("a"), c.node("k"));
    c.add_voltage_source("V1", a, G, Waveform::Dc(5.0)).unwrap();
    c.add_resistor("R1", a, k, 1e3).unwrap();
    c.add_capacitor("C1", k, G, 1e-6, None).unwrap();
    c.add_spice_diode("D1", k, G, SpiceDiode::default())
        .unwrap();
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if junction(1e-14, 1.0, m) > (5.0 - m) / 1e3 {
            hi = m;
        } else {
            lo = m;
        }
    }
    let (s, st) = run_op(c, &[Probe::Voltage(k, G)], 1e-6, 500);
    assert!(st.newton_iterations > 2 && !st.source_stepping, "{st:?}");
    assert!(worst(&s, 0, lo) < 1e-9, "{} vs {lo}", s.values[0][0]);
}

#[test]
fn a_transformer_with_dc_is_a_short_of_its_windings() {
    // DC into winding 1 through R1: the winding is a short (R only): i = 10 / (R1 + r1); the
    // secondary's loop sees no voltage
    let mut c = Circuit::new();
    let (a, p, s2) = (c.node("a"), c.node("p"), c.node("s2"));
    c.add_voltage_source("V1", a, G, Waveform::Dc(10.0))
        .unwrap();
    let r1 = c.add_resistor("R1", a, p, 5.0).unwrap();
    let w = |pos, v| Winding {
        pos,
        neg: G,
        v_rated: v,
        r: 0.1,
        l_leak: 1e-3,
    };
    c.add_transformer("T1", &[w(p, 230.0), w(s2, 115.0)], 1e5, 10.0)
        .unwrap();
    c.add_resistor("RL", s2, G, 10.0).unwrap();
    let probes = [Probe::Current(r1), Probe::Voltage(s2, G)];
    let (s, _) = run_op(c, &probes, 1e-5, 1000);
    let i = 10.0 / 5.1;
    assert!(worst(&s, 0, i) < 1e-6 * i, "{} vs {i}", s.values[0][0]);
    assert!(worst(&s, 1, 0.0) < 1e-9, "{}", s.values[1][0]);
}

#[test]
fn a_capacitor_only_node_takes_its_capacitive_divider_and_a_fed_one_is_an_error() {
    // V1 1 V - C1 1u - mid - C2 3u - ground: mid has no DC path; charged from zero it sits at
    // C1 / (C1 + C2) = 0.25 V (ngspice's transient-op fallback gives the same)
    let mut c = Circuit::new();
    let (a, m) = (c.node("a"), c.node("mid"));
    c.add_voltage_source("V1", a, G, Waveform::Dc(1.0)).unwrap();
    c.add_capacitor("C1", a, m, 1e-6, None).unwrap();
    c.add_capacitor("C2", m, G, 3e-6, None).unwrap();
    let mut fed = c.clone();
    let (s, _) = run_op(c, &[Probe::Voltage(m, G)], 1e-6, 100);
    assert!(worst(&s, 0, 0.25) < 1e-12, "{}", s.values[0][0]);
    fed.add_current_source("I1", G, m, Waveform::Dc(1e-3))
        .unwrap();
    let mut sim = Simulation::new(fed, SimOptions::new(1e-6)).unwrap();
    let e = sim.start_op().expect_err("no DC path").to_string();
    assert!(e.contains("`mid`") && e.contains("I1"), "{e}");
}
