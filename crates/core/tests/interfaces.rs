//! Errors that name nodes and elements, sinks, controllers, External sources, determinism, series-chain
//! merging equivalence, breaker closing and comparator switching times.

use emt_core::*;
use std::f64::consts::PI;

const G: NodeId = NodeId::GROUND;

#[test]
fn floating_node_is_named() {
    let mut c = Circuit::new();
    let a = c.node("a");
    let (x, y) = (c.node("x"), c.node("y"));
    c.add_voltage_source("V1", a, G, Waveform::Dc(1.0)).unwrap();
    c.add_resistor("R1", a, G, 1.0).unwrap();
    c.add_resistor("R2", x, y, 1.0).unwrap();
    let err = Simulation::new(c, SimOptions::new(1e-6))
        .err()
        .expect("must fail");
    println!("{err}");
    assert_eq!(
        err,
        CoreError::FloatingNodes {
            nodes: vec!["x".into(), "y".into()]
        }
    );
}

#[test]
fn node_with_only_a_current_source_is_floating() {
    let mut c = Circuit::new();
    let a = c.node("a");
    c.add_current_source("I1", G, a, Waveform::Dc(1.0)).unwrap();
    let err = Simulation::new(c, SimOptions::new(1e-6))
        .err()
        .expect("must fail");
    assert_eq!(
        err,
        CoreError::FloatingNodes {
            nodes: vec!["a".into()]
        }
    );
}

#[test]
fn voltage_source_loop_names_the_sources() {
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    c.add_voltage_source("V1", a, G, Waveform::Dc(1.0)).unwrap();
    c.add_voltage_source("V2", a, b, Waveform::Dc(1.0)).unwrap();
    c.add_voltage_source("V3", b, G, Waveform::Dc(1.0)).unwrap();
    let err = Simulation::new(c, SimOptions::new(1e-6))
        .err()
        .expect("must fail");
    println!("{err}");
    match err {
        CoreError::VoltageSourceLoop { elements } => {
            assert!(
                elements.contains(&"V3".to_string()) && elements.contains(&"V1".to_string()),
                "{elements:?}"
            )
        }
        e => panic!("{e}"),
    }
}

#[test]
fn node_isolated_by_ideal_open_switch_fails_with_time_and_node() {
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    c.add_voltage_source("V1", a, G, Waveform::Dc(1.0)).unwrap();
    c.add_time_switch(
        "S1",
        a,
        b,
        SwitchModel {
            ron: 1e-3,
            roff: f64::INFINITY,
        },
        true,
        vec![1e-3],
        false,
    )
    .unwrap();
    c.add_capacitor("C1", b, G, 1e-6, None).unwrap();
    c.add_current_source("I1", G, b, Waveform::Dc(1e-3))
        .unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    // the capacitor keeps b defined; remove it to get a floating node: rebuild without C1
    let _ = sim.run(2e-3, &mut [], &mut NullSink).unwrap();
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    c.add_voltage_source("V1", a, G, Waveform::Dc(1.0)).unwrap();
    c.add_time_switch(
        "S1",
        a,
        b,
        SwitchModel {
            ron: 1e-3,
            roff: f64::INFINITY,
        },
        true,
        vec![1e-3],
        false,
    )
    .unwrap();
    c.add_resistor("R1", b, G, 1.0).unwrap();
    c.add_current_source("I1", G, b, Waveform::Dc(1e-3))
        .unwrap();
    c.add_time_switch(
        "S2",
        b,
        G,
        SwitchModel {
            ron: 1e-3,
            roff: f64::INFINITY,
        },
        true,
        vec![0.5e-3],
        false,
    )
    .unwrap();
    // R1 keeps b grounded; make a node that only the switches hold
    let d = c.node("d");
    c.add_time_switch(
        "S3",
        a,
        d,
        SwitchModel {
            ron: 1e-3,
            roff: f64::INFINITY,
        },
        true,
        vec![0.7e-3],
        false,
    )
    .unwrap();
    c.add_current_source("I2", G, d, Waveform::Dc(1e-3))
        .unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    let err = sim.run(2e-3, &mut [], &mut NullSink).unwrap_err();
    println!("{err}");
    match err {
        SimError::Singular { t, nodes } => {
            assert_eq!(nodes, vec!["d".to_string()]);
            assert!((t - 0.7e-3).abs() < 1.5e-6, "t = {t}");
        }
        e => panic!("{e}"),
    }
}

struct SetSource {
    src: ElementId,
    value: f64,
    at_step: u64,
    calls: Vec<f64>,
    period: u32,
}
impl Controller for SetSource {
    fn period_steps(&self) -> u32 {
        self.period
    }
    fn update(&mut self, t: f64, io: &mut ControlIo<'_>) {
        self.calls.push(t);
        let k = (t / io.dt()).round() as u64;
        io.set_source(self.src, if k >= self.at_step { self.value } else { 0.0 });
    }
}

fn external_circuit() -> (Circuit, ElementId, NodeId) {
    let mut c = Circuit::new();
    let a = c.node("a");
    let v = c
        .add_voltage_source("VX", a, G, Waveform::External)
        .unwrap();
    c.add_resistor("R1", a, G, 1.0).unwrap();
    (c, v, a)
}

#[test]
fn external_source_one_step_delay_and_controller_period() {
    let (c, v, a) = external_circuit();
    let mut sim = Simulation::new(c, SimOptions::new(1e-3)).unwrap();
    sim.add_probe(Probe::Voltage(a, G)).unwrap();
    let mut ctl = SetSource {
        src: v,
        value: 5.0,
        at_step: 10,
        calls: vec![],
        period: 5,
    };
    let mut sk = VecSink::new();
    sim.run(20e-3, &mut [&mut ctl], &mut sk).unwrap();
    // called at t = 0 and every 5 steps
    let want: Vec<f64> = (0..=4).map(|k| k as f64 * 5e-3).collect();
    assert_eq!(ctl.calls.len(), want.len());
    for (a, b) in ctl.calls.iter().zip(&want) {
        assert!((a - b).abs() < 1e-12);
    }
    // set at t = 10 ms, visible from the next step (11 ms) on
    for (k, &t) in sk.t.iter().enumerate() {
        let want = if k >= 11 { 5.0 } else { 0.0 };
        assert_eq!(sk.values[0][k], want, "t = {t}");
    }
}

#[test]
fn non_finite_value_is_reported_with_time_and_node() {
    let (c, v, _) = external_circuit();
    let mut sim = Simulation::new(c, SimOptions::new(1e-3)).unwrap();
    let mut ctl = SetSource {
        src: v,
        value: f64::NAN,
        at_step: 3,
        calls: vec![],
        period: 1,
    };
    let err = sim.run(10e-3, &mut [&mut ctl], &mut NullSink).unwrap_err();
    println!("{err}");
    match err {
        SimError::NonFinite { t, location } => {
            assert!((t - 4e-3).abs() < 1e-12, "t = {t}");
            assert_eq!(location.to_string(), "node a (elements VX, R1)");
            assert_eq!(
                location,
                emt_core::Location::Node {
                    name: "a".into(),
                    elements: vec!["VX".into(), "R1".into()],
                }
            );
        }
        e => panic!("{e}"),
    }
}

#[test]
fn controller_addressing_a_wrong_element_fails_cleanly() {
    struct Bad(ElementId);
    impl Controller for Bad {
        fn update(&mut self, _t: f64, io: &mut ControlIo<'_>) {
            io.set_gate(self.0, true, None);
        }
    }
    let (c, v, _) = external_circuit();
    let mut sim = Simulation::new(c, SimOptions::new(1e-3)).unwrap();
    let err = sim
        .run(1e-3, &mut [&mut Bad(v)], &mut NullSink)
        .unwrap_err();
    assert!(matches!(err, SimError::Control { .. }), "{err}");
    assert!(err.to_string().contains("VX"));
}

#[test]
fn the_first_controller_error_is_kept_with_its_time() {
    struct Two(ElementId, ElementId);
    impl Controller for Two {
        fn update(&mut self, t: f64, io: &mut ControlIo<'_>) {
            if t > 1.5e-3 {
                io.set_gate(self.0, true, None);
                io.set_source(self.1, 1.0);
            }
        }
    }
    let (c, v, _) = external_circuit();
    let r1 = c.find_element("R1").unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-3)).unwrap();
    let err = sim
        .run(5e-3, &mut [&mut Two(v, r1)], &mut NullSink)
        .unwrap_err();
    match &err {
        SimError::Control { t, message } => {
            assert!((t - 2e-3).abs() < 1e-12, "t = {t}");
            assert!(message.starts_with("set_gate on `VX`"), "{message}");
        }
        e => panic!("{e}"),
    }
}

#[test]
fn a_probe_of_a_wrong_id_is_an_error() {
    let (c, v, a) = external_circuit();
    let mut other = Circuit::new();
    for k in 0..5 {
        other.node(&format!("n{k}"));
    }
    let far = other.node("far");
    let mut sim = Simulation::new(c, SimOptions::new(1e-3)).unwrap();
    assert_eq!(sim.add_probe(Probe::Voltage(a, G)), Ok(0));
    assert!(matches!(
        sim.add_probe(Probe::Voltage(far, G)),
        Err(CoreError::UnknownId { what: "node", .. })
    ));
    assert!(matches!(
        sim.add_probe(Probe::WindingCurrent(v, 1)),
        Err(CoreError::WrongElement { .. })
    ));
    assert_eq!(sim.add_probe(Probe::Current(v)), Ok(1));
}

#[test]
fn sink_every_kth_step_and_stop() {
    let mut c = Circuit::new();
    let a = c.node("a");
    c.add_current_source(
        "I1",
        G,
        a,
        Waveform::Pwl {
            points: vec![(0.0, 0.0), (1e-3, 1.0)],
            repeat_from: Some(0.0),
        },
    )
    .unwrap();
    c.add_resistor("R1", a, G, 2.0).unwrap();
    let mut o = SimOptions::new(1e-6);
    o.record_every = 10;
    let mut sim = Simulation::new(c, o).unwrap();
    sim.add_probe(Probe::Voltage(a, G)).unwrap();
    let mut sk = VecSink::new();
    sim.run(3e-3, &mut [], &mut sk).unwrap();
    assert_eq!(sk.t.len(), 301);
    for (k, &t) in sk.t.iter().enumerate() {
        assert!((t - k as f64 * 1e-5).abs() < 1e-15);
        // v = R * I(t), the PWL sawtooth repeating every 1 ms
        let want = 2.0 * ((t / 1e-3) - (t / 1e-3 + 1e-9).floor()).max(0.0);
        let want = if want > 1.999 { 0.0 } else { want };
        assert!(
            (sk.values[0][k] - want).abs() < 1e-6 || (k % 100 == 0 && sk.values[0][k] > 1.99),
            "t = {t}: {} vs {want}",
            sk.values[0][k]
        );
    }
    struct Stop(usize);
    impl Sink for Stop {
        fn record(&mut self, _t: f64, _v: &[f64]) -> Result<bool, SinkError> {
            self.0 += 1;
            Ok(self.0 < 5)
        }
    }
    let mut st = Stop(0);
    let stats = sim.run(10e-3, &mut [], &mut st).unwrap();
    assert_eq!(st.0, 5);
    assert_eq!(stats.steps, 3000 + 50);
}

fn ladder(merge: bool) -> Vec<Vec<f64>> {
    let mut c = Circuit::new();
    let s = c.node("s");
    c.add_voltage_source(
        "V1",
        s,
        G,
        Waveform::Sin {
            vo: 0.0,
            va: 10.0,
            freq: 50.0,
            td: 0.0,
            theta: 0.0,
            phase_deg: 20.0,
        },
    )
    .unwrap();
    let (m1, m2, m3, out) = (c.node("m1"), c.node("m2"), c.node("m3"), c.node("out"));
    let r1 = c.add_resistor("R1", s, m1, 1.0).unwrap();
    c.add_inductor("L1", m2, m1, 2e-3, None).unwrap();
    c.add_resistor("R2", m2, m3, 0.5).unwrap();
    let l2 = c.add_inductor("L2", m3, out, 3e-3, None).unwrap();
    c.add_capacitor("C1", out, G, 100e-6, None).unwrap();
    c.add_resistor("R3", out, G, 20.0).unwrap();
    let mut o = SimOptions::new(5e-6);
    o.merge_series = merge;
    let mut sim = Simulation::new(c, o).unwrap();
    for n in [m1, m2, m3, out] {
        sim.add_probe(Probe::Voltage(n, G)).unwrap();
    }
    sim.add_probe(Probe::Current(r1)).unwrap();
    sim.add_probe(Probe::Current(l2)).unwrap();
    let mut sk = VecSink::new();
    sim.run(0.05, &mut [], &mut sk).unwrap();
    sk.values
}

#[test]
fn series_chain_merging_is_exact() {
    let (a, b) = (ladder(true), ladder(false));
    let mut worst = 0.0f64;
    for (k, (ca, cb)) in a.iter().zip(&b).enumerate() {
        let scale = cb.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut w = 0.0f64;
        // t = 0 is the (inconsistent, SPICE uic) initial state: resistive quantities there are not solved
        for (x, y) in ca.iter().zip(cb).skip(1) {
            w = w.max((x - y).abs() / scale);
        }
        let sa = ca.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        println!("probe {k}: scale {scale:.4} (merged {sa:.4}), worst relative difference {w:.2e}");
        worst = worst.max(w);
    }
    println!("series merge: worst difference {worst:.2e} of signal scale");
    assert!(worst < 1e-9);
}

fn hash_run() -> u64 {
    use std::hash::{Hash, Hasher};
    let v = ladder(true);
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for c in &v {
        for x in c {
            x.to_bits().hash(&mut h);
        }
    }
    h.finish()
}

#[test]
fn results_are_bit_identical_across_runs_and_threads() {
    let h0 = hash_run();
    let hs: Vec<u64> = (0..2)
        .map(|_| std::thread::spawn(hash_run))
        .map(|j| j.join().unwrap())
        .collect();
    assert!(hs.iter().all(|&h| h == h0));
}

#[test]
fn breaker_closing_between_grid_points() {
    // RL closed onto a sine at t_c (not on the 20 us grid): i(t) = Vp/Z [sin(w t - th) - sin(w t_c - th) e^{-(t-t_c)/tau}]
    let (vp, f, r, l, tc, dt) = (100.0, 50.0, 1.0, 5e-3, 5.31e-3, 20e-6);
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    c.add_voltage_source(
        "V1",
        a,
        G,
        Waveform::Sin {
            vo: 0.0,
            va: vp,
            freq: f,
            td: 0.0,
            theta: 0.0,
            phase_deg: 0.0,
        },
    )
    .unwrap();
    c.add_time_switch(
        "BRK",
        a,
        b,
        SwitchModel {
            ron: 1e-6,
            roff: 1e9,
        },
        false,
        vec![tc],
        false,
    )
    .unwrap();
    c.add_resistor("R1", b, c.find_node("0").unwrap(), 1e9)
        .unwrap();
    let m = c.node("m");
    c.add_resistor("R2", b, m, r).unwrap();
    let li = c.add_inductor("L1", m, G, l, None).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(dt)).unwrap();
    sim.add_probe(Probe::Current(li)).unwrap();
    let mut sk = VecSink::new();
    sim.run(0.04, &mut [], &mut sk).unwrap();
    let w = 2.0 * PI * f;
    let z = (r * r + (w * l).powi(2)).sqrt();
    let th = (w * l / r).atan();
    let tau = l / r;
    let exact = |t: f64| {
        if t < tc {
            0.0
        } else {
            vp / z * ((w * t - th).sin() - (w * tc - th).sin() * (-(t - tc) / tau).exp())
        }
    };
    let worst =
        sk.t.iter()
            .zip(&sk.values[0])
            .map(|(&t, &i)| (i - exact(t)).abs())
            .fold(0.0, f64::max);
    println!(
        "breaker closing at 5.31 ms: worst current error {worst:.3e} A (peak {:.2} A)",
        2.0 * vp / z
    );
    assert!(worst < 2e-3 * vp / z, "{worst}");
}

#[test]
fn comparator_switch_instants_follow_the_threshold_with_hysteresis() {
    // S element driven by a 50 Hz sine: on above vt + vh = 0.6, off below vt - vh = 0.4
    let dt = 10e-6;
    let mut c = Circuit::new();
    let (ctl, a, b) = (c.node("ctl"), c.node("a"), c.node("b"));
    c.add_voltage_source(
        "VC",
        ctl,
        G,
        Waveform::Sin {
            vo: 0.0,
            va: 1.0,
            freq: 50.0,
            td: 0.0,
            theta: 0.0,
            phase_deg: 0.0,
        },
    )
    .unwrap();
    c.add_resistor("RC", ctl, G, 1e3).unwrap();
    c.add_voltage_source("V1", a, G, Waveform::Dc(1.0)).unwrap();
    c.add_resistor("R1", a, b, 1.0).unwrap();
    let s = c
        .add_voltage_switch(
            "S1",
            b,
            G,
            ctl,
            G,
            VSwitchModel {
                vt: 0.5,
                vh: 0.1,
                ron: 1e-3,
                roff: 1e6,
            },
            false,
        )
        .unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(dt)).unwrap();
    sim.add_probe(Probe::SwitchState(s)).unwrap();
    let mut sk = VecSink::new();
    sim.run(0.02, &mut [], &mut sk).unwrap();
    let on_k = sk.values[0].iter().position(|&v| v > 0.5).unwrap();
    let off_k = on_k + sk.values[0][on_k..].iter().position(|&v| v < 0.5).unwrap();
    let t_on = 0.6f64.asin() / (2.0 * PI * 50.0);
    let t_off = (PI - 0.4f64.asin()) / (2.0 * PI * 50.0);
    println!(
        "comparator: on at grid {:.6} ms (exact {:.6}), off at grid {:.6} ms (exact {:.6})",
        sk.t[on_k] * 1e3,
        t_on * 1e3,
        sk.t[off_k] * 1e3,
        t_off * 1e3
    );
    assert!(sk.t[on_k] >= t_on && sk.t[on_k] - t_on <= dt);
    assert!(sk.t[off_k] >= t_off && sk.t[off_k] - t_off <= dt);
}
