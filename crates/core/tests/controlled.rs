//! Linear controlled sources (SPICE E, F, G, H) against their defining equations, with the
//! controlling source grounded, floating (an ammeter) and feeding other elements; KCL currents.

use emt_core::*;

const G: NodeId = NodeId::GROUND;

fn sine(a: f64) -> Waveform {
    Waveform::Sin {
        vo: 0.0,
        va: a,
        freq: 50.0,
        td: 0.0,
        theta: 0.0,
        phase_deg: 0.0,
    }
}

/// Run `c` for 40 ms at 10 us with `probes`; the recorded columns.
fn run(c: Circuit, probes: &[Probe]) -> Vec<Vec<f64>> {
    let mut sim = Simulation::new(c, SimOptions::new(1e-5)).unwrap();
    for &p in probes {
        sim.add_probe(p).unwrap();
    }
    let mut sink = VecSink::new();
    sim.run(40e-3, &mut [], &mut sink).unwrap();
    sink.values
}

fn worst(a: &[f64], b: &[f64], k: f64) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - k * y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn voltage_controlled_sources() {
    // E: v(out) = 10 v(in, m); G: i = 0.02 v(in) from o2 through the source to ground, so
    // v(o2) = -0.02 * 50 * v(in)
    let mut c = Circuit::new();
    let (inp, m, out, o2) = (c.node("in"), c.node("m"), c.node("out"), c.node("o2"));
    let v = c.add_voltage_source("V1", inp, G, sine(1.0)).unwrap();
    c.add_resistor("R0", inp, m, 1e3).unwrap();
    c.add_resistor("R1", m, G, 1e3).unwrap();
    let e = c
        .add_controlled_source("E1", (out, G), Controlled::Vcvs { cp: inp, cn: m }, 10.0)
        .unwrap();
    c.add_resistor("RL", out, G, 100.0).unwrap();
    let g = c
        .add_controlled_source("G1", (o2, G), Controlled::Vccs { cp: inp, cn: G }, 0.02)
        .unwrap();
    c.add_resistor("RG", o2, G, 50.0).unwrap();
    let p = [
        Probe::Voltage(inp, m),
        Probe::Voltage(out, G),
        Probe::Voltage(inp, G),
        Probe::Voltage(o2, G),
        Probe::Current(e),
        Probe::Current(g),
        Probe::Current(v),
    ];
    let s = run(c, &p);
    assert!(worst(&s[1], &s[0], 10.0) < 1e-12, "E");
    assert!(worst(&s[3], &s[2], -1.0) < 1e-12, "G");
    // i(E1): into its + terminal through the source: -v(out)/RL; i(G1) = 0.02 v(in)
    assert!(worst(&s[4], &s[1], -0.01) < 1e-12);
    assert!(worst(&s[5], &s[2], 0.02) < 1e-15);
    // the grounded source's KCL current: only the divider (controls draw nothing)
    assert!(worst(&s[6], &s[2], -0.5e-3) < 1e-15);
}

#[test]
fn current_controlled_sources_read_their_source_grounded_or_floating() {
    // a floating 0 V ammeter (a supernode without control) and a grounded source both control:
    // F: i = 3 i(VAM) from o1 through the source to ground -> v(o1) = -3 i(VAM) * 10;
    // H: v(o2) = 200 i(V1)
    let mut c = Circuit::new();
    let (s, x, o1, o2) = (c.node("s"), c.node("x"), c.node("o1"), c.node("o2"));
    let v1 = c.add_voltage_source("V1", s, G, sine(2.0)).unwrap();
    let vam = c
        .add_voltage_source("VAM", s, x, Waveform::Dc(0.0))
        .unwrap();
    c.add_resistor("R1", x, G, 100.0).unwrap();
    c.add_controlled_source("F1", (o1, G), Controlled::Cccs { vsrc: vam }, 3.0)
        .unwrap();
    c.add_resistor("R2", o1, G, 10.0).unwrap();
    c.add_controlled_source("H1", (o2, G), Controlled::Ccvs { vsrc: v1 }, 200.0)
        .unwrap();
    c.add_resistor("R3", o2, G, 1e3).unwrap();
    let p = [
        Probe::Voltage(s, G),
        Probe::Current(vam),
        Probe::Voltage(o1, G),
        Probe::Current(v1),
        Probe::Voltage(o2, G),
    ];
    let out = run(c, &p);
    // i(VAM) = v(s)/100 (into + at s, out at x); i(V1) = -i(VAM) (it delivers it)
    assert!(worst(&out[1], &out[0], 0.01) < 1e-15);
    assert!(worst(&out[2], &out[1], -30.0) < 1e-12);
    assert!(worst(&out[3], &out[1], -1.0) < 1e-15);
    assert!(worst(&out[4], &out[3], 200.0) < 1e-12);
    assert!(out[4].iter().any(|v| v.abs() > 3.0));
}

#[test]
fn bad_controlled_sources_are_refused() {
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    let r = c.add_resistor("R1", a, b, 1.0).unwrap();
    let e = c
        .add_controlled_source("F1", (a, G), Controlled::Cccs { vsrc: r }, 1.0)
        .unwrap_err();
    assert!(
        e.to_string().contains("not an independent voltage source"),
        "{e}"
    );
    let e = c
        .add_controlled_source("E1", (a, G), Controlled::Vcvs { cp: b, cn: G }, f64::NAN)
        .unwrap_err();
    assert!(e.to_string().contains("gain"), "{e}");
}

#[test]
fn current_controlled_switch_follows_its_source_current() {
    // i(VAM) = v(s)/1k = 10 mA sin(w t); W is on above 5 + 1 mA and off below 5 - 1 mA
    let mut c = Circuit::new();
    let (s, x, o) = (c.node("s"), c.node("x"), c.node("o"));
    c.add_voltage_source("V1", s, G, sine(10.0)).unwrap();
    let vam = c
        .add_voltage_source("VAM", s, x, Waveform::Dc(0.0))
        .unwrap();
    c.add_resistor("R1", x, G, 1e3).unwrap();
    let m = VSwitchModel {
        vt: 5e-3,
        vh: 1e-3,
        ron: 1.0,
        roff: 1e9,
    };
    let w = c.add_current_switch("W1", (s, o), vam, m, false).unwrap();
    c.add_resistor("RO", o, G, 100.0).unwrap();
    let out = run(c, &[Probe::Current(vam), Probe::SwitchState(w)]);
    let (i, on) = (&out[0], &out[1]);
    // every sample: on above 6 mA, off below 4 mA; between them it keeps its state
    let mut changes = 0;
    for k in 1..i.len() {
        if i[k] > 6.0001e-3 {
            assert_eq!(on[k], 1.0, "sample {k}: i = {} but off", i[k]);
        }
        if i[k] < 3.9999e-3 {
            assert_eq!(on[k], 0.0, "sample {k}: i = {} but on", i[k]);
        }
        if on[k] != on[k - 1] {
            changes += 1;
        }
    }
    // two cycles of 50 Hz: on and off twice
    assert_eq!(changes, 4);
}
