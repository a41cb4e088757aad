//! The recorded probe row (the compiled probe program of a one-engine network, `sim/gather.rs`)
//! carries the same bits as `Simulation::probe_value`, which evaluates each probe through its own
//! look-ups: every kind of compiled probe (node difference, merged chain's inner node, R-L
//! branch current, a grounded source's KCL current of one chain, of one resistor and of several
//! branches) and some that go through the generic plan (capacitor and resistor currents), at
//! every step of a run with damped sines of two frequencies (two rotation groups, two sources
//! sharing one).

use emt_core::*;

fn sin(va: f64, freq: f64, theta: f64, phase_deg: f64) -> Waveform {
    Waveform::Sin {
        vo: 0.0,
        va,
        freq,
        td: 0.0,
        theta,
        phase_deg,
    }
}

#[test]
fn recorded_row_equals_probe_values_bit_for_bit() {
    let g = NodeId::GROUND;
    let mut c = Circuit::new();
    let n = |c: &mut Circuit, s: &str| c.node(s);
    let (sa, sb, sc) = (n(&mut c, "sa"), n(&mut c, "sb"), n(&mut c, "sc"));
    let (ma, la, na, nl) = (
        n(&mut c, "ma"),
        n(&mut c, "la"),
        n(&mut c, "na"),
        n(&mut c, "nl"),
    );
    let (lb, lc, cx) = (n(&mut c, "lb"), n(&mut c, "lc"), n(&mut c, "cx"));
    let sd = n(&mut c, "sd");
    let vsa = c
        .add_voltage_source("VSA", sa, g, sin(9e3, 50.0, 0.0, 0.0))
        .unwrap();
    let vsb = c
        .add_voltage_source("VSB", sb, g, sin(9e3, 50.0, 0.0, -120.0))
        .unwrap();
    let vsc = c
        .add_voltage_source("VSC", sc, g, sin(9e3, 250.0, 20.0, 120.0))
        .unwrap();
    // phase a: a merged chain sa - ma - la - na - nl (inner nodes derived)
    c.add_resistor("RSA", sa, ma, 0.5).unwrap();
    c.add_inductor("LSA", ma, la, 5e-3, None).unwrap();
    c.add_resistor("RLA", la, na, 10.0).unwrap();
    let lla = c.add_inductor("LLA", na, nl, 20e-3, None).unwrap();
    // phases b and c: the source node feeds two branches each (a KCL sum of several terms)
    c.add_inductor("LSB", sb, lb, 5e-3, None).unwrap();
    let rpb = c.add_resistor("RPB", sb, g, 100.0).unwrap();
    c.add_inductor("LSC", sc, lc, 5e-3, None).unwrap();
    let cpc = c.add_capacitor("CPC", sc, cx, 1e-6, None).unwrap();
    c.add_resistor("RCX", cx, g, 50.0).unwrap();
    c.add_resistor("RLB", lb, nl, 10.0).unwrap();
    c.add_resistor("RLC", lc, nl, 10.0).unwrap();
    // a source node feeding one resistor (a KCL sum of one resistor current)
    let vsd = c
        .add_voltage_source("VSD", sd, g, sin(5e3, 50.0, 0.0, 60.0))
        .unwrap();
    c.add_resistor("RD", sd, nl, 30.0).unwrap();
    let dt = 1e-6;
    let mut sim = Simulation::new(c, SimOptions::new(dt)).unwrap();
    let probes = [
        Probe::Voltage(la, g),
        Probe::Voltage(na, nl),
        Probe::Voltage(lb, lc),
        Probe::Voltage(nl, g),
        Probe::Voltage(cx, g),
        Probe::Current(vsa),
        Probe::Current(vsb),
        Probe::Current(vsc),
        Probe::Current(vsd),
        Probe::Current(lla),
        Probe::Current(rpb),
        Probe::Current(cpc),
    ];
    for p in probes {
        sim.add_probe(p).unwrap();
    }
    let mut sink = VecSink::new();
    for k in 1..=2000u32 {
        sim.run(f64::from(k) * dt, &mut [], &mut sink).unwrap();
        for (j, p) in probes.iter().enumerate() {
            let rec = *sink.values[j].last().unwrap();
            let direct = sim.probe_value(*p);
            assert_eq!(
                rec.to_bits(),
                direct.to_bits(),
                "probe {j} ({p:?}) at step {k}: recorded {rec}, probe_value {direct}"
            );
        }
    }
    // the run moved: the probes are not all zero
    assert!(sink.values.iter().all(|v| v.iter().any(|x| *x != 0.0)));
}
