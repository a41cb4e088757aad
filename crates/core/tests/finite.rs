//! Issue 25: non-finite derived stamps are build errors naming the element and the quantity;
//! a non-finite recorded probe value is a failed run naming the time and the probe.

use emt_core::*;

/// The build error of circuit `c` at step `dt` (panics if it builds).
fn build_err(c: Circuit, dt: f64) -> CoreError {
    match Simulation::new(c, SimOptions::new(dt)) {
        Ok(_) => panic!("built"),
        Err(e) => e,
    }
}

fn assert_invalid(e: CoreError, name: &str, quantity: &str) {
    match e {
        CoreError::InvalidValue { element, what, .. } => {
            assert_eq!(element, name);
            assert!(what.contains(quantity), "{what}");
        }
        e => panic!("{e}"),
    }
}

#[test]
fn resistor_whose_conductance_overflows() {
    let mut c = Circuit::new();
    let a = c.node("a");
    c.add_voltage_source("V1", a, NodeId::GROUND, Waveform::Dc(1.0))
        .unwrap();
    c.add_resistor("R1", a, NodeId::GROUND, 1e-309).unwrap();
    assert_invalid(build_err(c, 1e-6), "R1", "1/R");
}

#[test]
fn inductor_whose_history_constant_overflows() {
    let mut c = Circuit::new();
    let a = c.node("a");
    c.add_voltage_source("V1", a, NodeId::GROUND, Waveform::Dc(1.0))
        .unwrap();
    c.add_resistor("R0", a, NodeId::GROUND, 1.0).unwrap();
    c.add_inductor("L1", a, NodeId::GROUND, 1e308, None)
        .unwrap();
    assert_invalid(build_err(c, 1e-6), "L1", "2L/dt");
}

#[test]
fn inductor_whose_conductance_overflows() {
    let mut c = Circuit::new();
    let a = c.node("a");
    c.add_voltage_source("V1", a, NodeId::GROUND, Waveform::Dc(1.0))
        .unwrap();
    c.add_inductor("L1", a, NodeId::GROUND, 1e-320, None)
        .unwrap();
    assert_invalid(build_err(c, 1.0), "L1", "conductance");
}

#[test]
fn capacitor_whose_conductance_overflows() {
    let mut c = Circuit::new();
    let a = c.node("a");
    c.add_voltage_source("V1", a, NodeId::GROUND, Waveform::Dc(1.0))
        .unwrap();
    c.add_capacitor("C1", a, NodeId::GROUND, 1e308, None)
        .unwrap();
    assert_invalid(build_err(c, 1e-6), "C1", "2C/dt");
}

#[test]
fn coupled_group_whose_matrix_overflows() {
    let mut c = Circuit::new();
    let a = c.node("a");
    let b = c.node("b");
    c.add_voltage_source("V1", a, NodeId::GROUND, Waveform::Dc(1.0))
        .unwrap();
    c.add_resistor("R1", b, NodeId::GROUND, 1.0).unwrap();
    let l1 = c
        .add_inductor("L1", a, NodeId::GROUND, 1e308, None)
        .unwrap();
    let l2 = c
        .add_inductor("L2", b, NodeId::GROUND, 1e308, None)
        .unwrap();
    c.add_coupling("K1", l1, l2, 0.5).unwrap();
    match build_err(c, 1e-6) {
        CoreError::InvalidValue { what, .. } => assert!(what.contains("2L/dt"), "{what}"),
        e => panic!("{e}"),
    }
}

/// Run `c` with `probes` to 10 us; the error and the rows recorded before it.
fn run_err(c: Circuit, probes: &[Probe]) -> (SimError, usize) {
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    for &p in probes {
        sim.add_probe(p).unwrap();
    }
    let mut sink = VecSink::new();
    let e = sim.run(1e-5, &mut [], &mut sink).unwrap_err();
    (e, sink.t.len())
}

#[test]
fn overflowing_current_probe_fails_the_run() {
    let mut c = Circuit::new();
    let a = c.node("a");
    c.add_voltage_source("V1", a, NodeId::GROUND, Waveform::Dc(1e308))
        .unwrap();
    let r = c.add_resistor("R1", a, NodeId::GROUND, 1e-10).unwrap();
    let probes = [Probe::Voltage(a, NodeId::GROUND), Probe::Current(r)];
    let (e, rows) = run_err(c, &probes);
    assert!(rows <= 1, "{rows} rows");
    match &e {
        SimError::NonFinite { t, location } => {
            assert!(*t <= 1e-6, "t = {t}");
            assert_eq!(*location, Location::Element { name: "R1".into() });
        }
        e => panic!("{e}"),
    }
    assert!(
        e.to_string().contains("non-finite value at element R1"),
        "{e}"
    );
}

#[test]
fn overflowing_voltage_difference_fails_the_run() {
    let mut c = Circuit::new();
    let a = c.node("a");
    let b = c.node("b");
    c.add_voltage_source("V1", a, NodeId::GROUND, Waveform::Dc(1e308))
        .unwrap();
    c.add_voltage_source("V2", b, NodeId::GROUND, Waveform::Dc(-1e308))
        .unwrap();
    c.add_resistor("R1", a, NodeId::GROUND, 1.0).unwrap();
    c.add_resistor("R2", b, NodeId::GROUND, 1.0).unwrap();
    let (e, rows) = run_err(c, &[Probe::Voltage(a, b)]);
    assert!(rows <= 1, "{rows} rows");
    match &e {
        SimError::NonFinite { location, .. } => assert_eq!(
            *location,
            Location::NodePair {
                a: "a".into(),
                b: "b".into()
            }
        ),
        e => panic!("{e}"),
    }
    assert!(e.to_string().contains("probe v(a,b)"), "{e}");
}
