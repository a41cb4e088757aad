//! Floating voltage sources eliminated as supernodes: analytical values, and equality with the plain
//! MNA formulation (`SimOptions::supernodes = false`) for chains of sources, switching devices, current
//! sources and an island coupled only through a transformer.

mod common;
use common::sine;
use emt_core::*;

const G: NodeId = NodeId::GROUND;

#[test]
fn floating_dc_source_between_two_resistors() {
    // 1 ohm from a to ground, 4 ohm from ground to b, v(a) - v(b) = 10 V: the loop current is 2 A out of
    // a through the 1 ohm, so v(a) = 2 V, v(b) = -8 V and the source current (pos->neg inside) is -2 A.
    for supernodes in [true, false] {
        let mut c = Circuit::new();
        let (a, b) = (c.node("a"), c.node("b"));
        c.add_resistor("R1", a, G, 1.0).unwrap();
        c.add_resistor("R2", b, G, 4.0).unwrap();
        let v = c
            .add_voltage_source("V1", a, b, Waveform::Dc(10.0))
            .unwrap();
        let mut o = SimOptions::new(1e-6);
        o.supernodes = supernodes;
        let mut sim = Simulation::new(c, o).unwrap();
        sim.add_probe(Probe::Voltage(a, G)).unwrap();
        sim.add_probe(Probe::Voltage(b, G)).unwrap();
        sim.add_probe(Probe::Current(v)).unwrap();
        let mut sk = VecSink::new();
        let st = sim.run(10e-6, &mut [], &mut sk).unwrap();
        assert_eq!(st.unknowns, if supernodes { 1 } else { 3 });
        let last = |k: usize| *sk.values[k].last().unwrap();
        assert!((last(0) - 2.0).abs() < 1e-12, "v(a) = {}", last(0));
        assert!((last(1) + 8.0).abs() < 1e-12, "v(b) = {}", last(1));
        assert!((last(2) + 2.0).abs() < 1e-12, "i(V1) = {}", last(2));
    }
}

#[test]
fn floating_source_loop_is_still_an_error() {
    let mut c = Circuit::new();
    let (p, n) = (c.node("p"), c.node("n"));
    c.add_resistor("R1", p, G, 1.0).unwrap();
    c.add_voltage_source("V1", p, n, Waveform::Dc(1.0)).unwrap();
    c.add_voltage_source("V2", n, p, Waveform::Dc(2.0)).unwrap();
    match Simulation::new(c, SimOptions::new(1e-6)) {
        Err(CoreError::VoltageSourceLoop { elements }) => {
            assert_eq!(elements, vec!["V1".to_string(), "V2".to_string()]);
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("a source loop was accepted"),
    }
}

/// A grounded sine feeds, through an R-L line, a floating network: a chain of three sources
/// (p -V1- n -V2- q, and p -V3- r), a capacitor across V1, a diode from q to the line node with a
/// resistor, a breaker from r to ground through a resistor, a current source into n. Returns the
/// recorded probes and the number of unknowns.
///
/// The breaker times lie between grid points. (At a state change exactly on a grid point the
/// recorded point carries the new device state with the solution of the old one; an eliminated
/// source's current is then the KCL sum of the device currents at that point, as for a grounded
/// source, while an MNA branch current is that of the old solution. Likewise at the grid point that
/// ends a step with a state change, reached by interpolation across the change: the MNA branch
/// current is interpolated from its value before the change, the recovered current is the KCL sum of
/// the interpolated voltages under the new state, consistent with the device's own current probe.)
fn chain(supernodes: bool) -> (Vec<Vec<f64>>, u64) {
    let mut c = Circuit::new();
    let (s, l, p, n, q, r, t) = (
        c.node("s"),
        c.node("l"),
        c.node("p"),
        c.node("n"),
        c.node("q"),
        c.node("r"),
        c.node("t"),
    );
    c.add_voltage_source("VS", s, G, sine(100.0, 50.0, 10.0))
        .unwrap();
    c.add_resistor("RS", s, l, 0.5).unwrap();
    c.add_inductor("LS", l, p, 2e-3, None).unwrap();
    let v1 = c
        .add_voltage_source("V1", p, n, Waveform::Dc(10.0))
        .unwrap();
    let v2 = c
        .add_voltage_source("V2", q, n, sine(20.0, 150.0, 0.0))
        .unwrap();
    let v3 = c
        .add_voltage_source("V3", p, r, Waveform::Dc(-15.0))
        .unwrap();
    c.add_capacitor("C1", p, n, 10e-6, Some(10.0)).unwrap();
    let d1 = c
        .add_diode(
            "D1",
            q,
            t,
            DiodeModel {
                ron: 0.01,
                roff: 1e6,
                vf: 0.7,
            },
        )
        .unwrap();
    c.add_resistor("RT", t, l, 5.0).unwrap();
    c.add_resistor("RN", n, G, 50.0).unwrap();
    let rb = c.node("rb");
    let s1 = c
        .add_time_switch(
            "S1",
            r,
            rb,
            SwitchModel {
                ron: 0.01,
                roff: 1e7,
            },
            false,
            vec![7.3013e-3, 13.1037e-3],
            false,
        )
        .unwrap();
    c.add_resistor("RB", rb, G, 3.0).unwrap();
    c.add_current_source("I1", G, n, Waveform::Dc(0.1)).unwrap();
    let mut o = SimOptions::new(5e-6);
    o.supernodes = supernodes;
    let mut sim = Simulation::new(c, o).unwrap();
    for nd in [l, p, n, q, r, t, rb] {
        sim.add_probe(Probe::Voltage(nd, G)).unwrap();
    }
    for e in [v1, v2, v3, s1, d1] {
        sim.add_probe(Probe::Current(e)).unwrap();
    }
    for e in [s1, d1] {
        sim.add_probe(Probe::SwitchState(e)).unwrap();
    }
    let mut sk = VecSink::new();
    let st = sim.run(0.03, &mut [], &mut sk).unwrap();
    (sk.values, st.unknowns)
}

fn worst_relative(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let mut worst = 0.0f64;
    for (k, (ca, cb)) in a.iter().zip(b).enumerate() {
        assert_eq!(ca.len(), cb.len());
        let scale = cb.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-30);
        // t = 0 is the (inconsistent, SPICE uic) initial state: unsolved in both formulations
        let w = ca
            .iter()
            .zip(cb)
            .skip(1)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs() / scale));
        println!("probe {k}: scale {scale:.4}, worst relative difference {w:.2e}");
        worst = worst.max(w);
    }
    worst
}

#[test]
fn source_chain_as_supernode_matches_mna() {
    let ((a, na), (b, nb)) = (chain(true), chain(false));
    // three sources: three member nodes and three branch currents fewer
    assert_eq!(na + 6, nb);
    // probes: 0-6 node voltages, 7-9 i(V1), i(V2), i(V3), 10 i(S1), 11 i(D1), 12-13 states of S1, D1
    let w = worst_relative(&a[..7], &b[..7]);
    println!("node voltages, supernode vs MNA: worst difference {w:.2e} of signal scale");
    assert!(w < 1e-9);
    assert_eq!(a[12], b[12]);
    assert_eq!(a[13], b[13]);
    // the recovered source currents are the KCL sums of the device currents at every point: V2 only
    // meets D1 at its positive terminal q (i(V2) = -i(D1)), V3 only S1 at its negative terminal r
    // (i(V3) = i(S1))
    for (src, dev, sign) in [(8, 11, -1.0), (9, 10, 1.0)] {
        for (x, y) in a[src].iter().zip(&a[dev]) {
            assert!(
                (x - sign * y).abs() <= 1e-12 * y.abs().max(1.0),
                "{x} vs {y}"
            );
        }
    }
    // and equal the MNA branch currents except at the grid points that end a step with a state
    // change (see `chain`)
    let changed: Vec<bool> = (0..a[0].len())
        .map(|k| k > 0 && (a[12][k] != a[12][k - 1] || a[13][k] != a[13][k - 1]))
        .collect();
    let n_changed = changed.iter().filter(|&&c| c).count();
    assert!(
        n_changed >= 4,
        "the diode and the breaker switch: {n_changed}"
    );
    let keep = |v: &[Vec<f64>]| -> Vec<Vec<f64>> {
        v[7..10]
            .iter()
            .map(|c| {
                c.iter()
                    .zip(&changed)
                    .filter(|(_, &ch)| !ch)
                    .map(|(x, _)| *x)
                    .collect()
            })
            .collect()
    };
    let w = worst_relative(&keep(&a), &keep(&b));
    println!(
        "source currents, supernode vs MNA, {} points without a state change: worst {w:.2e}",
        a[0].len() - n_changed
    );
    assert!(w < 1e-9);
}

/// A floating DC-bus cell (like an H-bridge cell of the DVR) whose only link to the rest is a
/// transformer: the island is auto-grounded at one of its nodes, which may be a supernode member.
fn island(supernodes: bool) -> (Vec<Vec<f64>>, u64) {
    let mut c = Circuit::new();
    let (s, a, p, n, m) = (
        c.node("s"),
        c.node("a"),
        c.node("p"),
        c.node("n"),
        c.node("m"),
    );
    c.add_voltage_source("VS", s, G, sine(230.0, 50.0, 0.0))
        .unwrap();
    c.add_resistor("RS", s, a, 1.0).unwrap();
    let vdc = c
        .add_voltage_source("VDC", p, n, Waveform::Dc(50.0))
        .unwrap();
    c.add_resistor("RP", p, m, 10.0).unwrap();
    c.add_inductor("LM", m, n, 1e-3, None).unwrap();
    let w = |pos, neg, v| Winding {
        pos,
        neg,
        v_rated: v,
        r: 0.1,
        l_leak: 1e-4,
    };
    c.add_transformer("T1", &[w(a, G, 230.0), w(m, n, 115.0)], 1e5, 10.0)
        .unwrap();
    let mut o = SimOptions::new(10e-6);
    o.supernodes = supernodes;
    let mut sim = Simulation::new(c, o).unwrap();
    for nd in [a, p, n, m] {
        sim.add_probe(Probe::Voltage(nd, G)).unwrap();
    }
    sim.add_probe(Probe::Voltage(m, n)).unwrap();
    sim.add_probe(Probe::Current(vdc)).unwrap();
    let mut sk = VecSink::new();
    let st = sim.run(0.04, &mut [], &mut sk).unwrap();
    (sk.values, st.unknowns)
}

#[test]
fn transformer_coupled_floating_cell_matches_mna() {
    let ((a, na), (b, nb)) = (island(true), island(false));
    assert_eq!(na + 2, nb);
    // v(p) - v(n) is the source value at every recorded point (t = 0 included)
    for (vp, vn) in a[1].iter().zip(&a[2]) {
        assert!((vp - vn - 50.0).abs() < 1e-9);
    }
    // node voltages of the auto-grounded island are referred to a 1e-8 S tie: compare differences
    // across the island (m - n), the grid-side node and the source current
    let pick = |v: &[Vec<f64>]| vec![v[0].clone(), v[4].clone(), v[5].clone()];
    let w = worst_relative(&pick(&a), &pick(&b));
    println!("floating cell vs MNA: worst difference {w:.2e} of signal scale");
    assert!(w < 1e-9);
}
