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

/// The exact response of `v' = (u - v) / tau` from `v(0) = 0` to an input `u` linear between the
/// `corners` (time, value; constant after the last), at the times `ts` (increasing): on a
/// segment `u = u0 + s (t - t0)`, `v = u - s tau + (v0 - u0 + s tau) e^{-(t - t0)/tau}`.
fn rc_exact(corners: &[(f64, f64)], tau: f64, ts: &[f64]) -> Vec<f64> {
    let on = |(t0, u0): (f64, f64), s: f64, v0: f64, t: f64| {
        let u = u0 + s * (t - t0);
        u - s * tau + (v0 - u0 + s * tau) * (-(t - t0) / tau).exp()
    };
    let slope = |k: usize| match corners.get(k + 1) {
        Some(&(t1, u1)) if t1 > corners[k].0 => (u1 - corners[k].1) / (t1 - corners[k].0),
        _ => 0.0,
    };
    let (mut k, mut v0) = (0usize, 0.0);
    let mut out = Vec::with_capacity(ts.len());
    for &t in ts {
        while k + 1 < corners.len() && corners[k + 1].0 <= t {
            v0 = on(corners[k], slope(k), v0, corners[k + 1].0);
            k += 1;
        }
        out.push(on(corners[k], slope(k), v0, t));
    }
    out
}

/// `PULSE(0 5 td 100n 100n 20u 50u)` into R = 1 kOhm, C = 1 uF (tau = 1 ms) at a step of 0.5 us,
/// 5 ms: the capacitor voltage, its exact value at the same instants, and the run's statistics.
fn pwm_rc(td: f64) -> (Vec<f64>, Vec<f64>, RunStats) {
    let (tr, pw, per, dt) = (100e-9, 20e-6, 50e-6, 0.5e-6);
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    let (v1, v2, tf) = (0.0, 5.0, tr);
    let pulse = Waveform::Pulse {
        v1,
        v2,
        td,
        tr,
        tf,
        pw,
        per,
    };
    c.add_voltage_source("V1", a, NodeId::GROUND, pulse)
        .unwrap();
    c.add_resistor("R1", a, b, 1e3).unwrap();
    c.add_capacitor("C1", b, NodeId::GROUND, 1e-6, Some(0.0))
        .unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(dt)).unwrap();
    sim.add_probe(Probe::Voltage(b, NodeId::GROUND)).unwrap();
    let mut sink = VecSink::new();
    let st = sim.run(5e-3, &mut [], &mut sink).unwrap();
    let mut corners = vec![(0.0, 0.0)];
    for p in 0..101 {
        let t0 = td + p as f64 * per;
        corners.extend([
            (t0, 0.0),
            (t0 + tr, 5.0),
            (t0 + tr + pw, 5.0),
            (t0 + 2.0 * tr + pw, 0.0),
        ]);
    }
    let want = rc_exact(&corners, 1e-3, &sink.t);
    (sink.values[0].clone(), want, st)
}

#[test]
fn pulse_corners_between_grid_points_split_the_step() {
    // Every rise and fall (100 ns) lies inside one 0.5 us step. Sampled only at the grid points,
    // the trapezoidal rule took each edge as a ramp between two grid points, which moved the mean
    // of the capacitor voltage by up to 0.5 V us per period (`td` = 0: 10 mV of its mean 2 V, the
    // `pwm-dac` deck of the held-out suite: 0.50 % from ngspice). Split at the corners, each edge's
    // segment is solved as it is and the state interpolated to its corner: that interpolation over
    // the stretched edge leaves at most dV (h - tr) / (2 tau) = 5 (0.5u - 0.1u) / 2m = 1.0 mV, of
    // opposite signs at a rise and a fall, so the mean does not drift. (td = 0.37 us: the falls
    // end past a grid point, 0.45 us: the rises too; such a corner is split within the step it
    // lies past, and the grid state continued back from after it.)
    for td in [0.0, 0.13e-6, 0.37e-6, 0.45e-6] {
        let (v, want, st) = pwm_rc(td);
        let n = v.len();
        let err = (v.iter().zip(&want))
            .map(|(v, w)| (v - w).abs())
            .fold(0.0, f64::max);
        // the mean over the last millisecond (20 periods)
        let last = n - 2000;
        let mean = |x: &[f64]| x[last..].iter().sum::<f64>() / (n - last) as f64;
        let drift = mean(&v) - mean(&want);
        // 4 corners a period, 100 periods; with td = 0 each period's start is on the grid
        let off_grid = if td == 0.0 { 300 } else { 400 };
        assert_eq!(st.split_corners, off_grid, "td {td:e}: {st:?}");
        assert!(err < 1.01e-3, "td {td:e}: max |v - v_exact| = {err:e} V");
        assert!(
            drift.abs() < 5e-5,
            "td {td:e}: the mean drifts by {drift:e} V"
        );
    }
}
