//! Analytical step responses of first- and second-order circuits.

use emt_core::*;

fn rc_circuit() -> (Circuit, NodeId, ElementId) {
    let mut c = Circuit::new();
    let a = c.node("a");
    let b = c.node("b");
    c.add_voltage_source("V1", a, NodeId::GROUND, Waveform::Dc(1.0))
        .unwrap();
    c.add_resistor("R1", a, b, 1e3).unwrap();
    let cap = c
        .add_capacitor("C1", b, NodeId::GROUND, 1e-6, None)
        .unwrap();
    (c, b, cap)
}

#[test]
fn rc_step_response() {
    // tau = 1 ms; dt = 1 us; v(t) = 1 - exp(-t/tau)
    let (c, b, cap) = rc_circuit();
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    sim.add_probe(Probe::Voltage(b, NodeId::GROUND));
    sim.add_probe(Probe::Current(cap));
    let mut sink = VecSink::new();
    sim.run(5e-3, &mut [], &mut sink).unwrap();
    let mut err = 0.0f64;
    let mut ierr = 0.0f64;
    for (k, &t) in sink.t.iter().enumerate() {
        let want = 1.0 - (-t / 1e-3).exp();
        err = err.max((sink.values[0][k] - want).abs());
        if k > 0 {
            let iw = 1e-3 * (-t / 1e-3).exp();
            ierr = ierr.max((sink.values[1][k] - iw).abs() / 1e-3);
        }
    }
    assert_eq!(sink.t.len(), 5001);
    assert!(err < 1e-6, "max |v - v_exact| = {err:e}");
    assert!(ierr < 1e-3, "max relative current error = {ierr:e}");
}
