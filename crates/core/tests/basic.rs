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
    sim.add_probe(Probe::Voltage(b, NodeId::GROUND)).unwrap();
    sim.add_probe(Probe::Current(cap)).unwrap();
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

#[test]
fn phase_profile_only_when_asked_and_results_unchanged() {
    // the same run with and without SimOptions::profile: bit-identical samples; the estimated phases
    // are 0 without it, and with it about one step in PROFILE_SAMPLE is timed
    let run = |profile: bool| {
        let (c, b, _) = rc_circuit();
        let mut o = SimOptions::new(1e-6);
        o.profile = profile;
        let mut sim = Simulation::new(c, o).unwrap();
        sim.add_probe(Probe::Voltage(b, NodeId::GROUND)).unwrap();
        let mut sink = VecSink::new();
        let st = sim.run(20e-3, &mut [], &mut sink).unwrap();
        (st, sink.values[0].clone())
    };
    let (off, v_off) = run(false);
    let (on, v_on) = run(true);
    assert!(v_off
        .iter()
        .zip(&v_on)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    let p = off.phases;
    assert_eq!(p.sampled_steps, 0);
    assert_eq!(
        [
            p.assembly_ns,
            p.solve_ns,
            p.update_ns,
            p.switching_ns,
            p.controllers_ns,
            p.output_ns
        ],
        [0; 6]
    );
    assert!(p.run_ns > 0);
    let p = on.phases;
    let expect = on.steps / PROFILE_SAMPLE;
    assert!(
        p.sampled_steps + p.dropped_samples > expect / 2 && p.sampled_steps < expect * 2,
        "{} sampled steps of {}",
        p.sampled_steps,
        on.steps
    );
    // the phases are measured (non-zero); how their scaled sum compares with the loop's wall time
    // depends on the machine's load (a preempted sampled step counts PROFILE_SAMPLE times), so it
    // is not asserted: tests assert no wall-clock figures
    assert!(p.assembly_ns > 0 && p.solve_ns > 0, "{p:?}");
}
