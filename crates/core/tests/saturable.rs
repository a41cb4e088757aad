//! Saturable inductors: energisation inrush against an independent ODE solution (RK4 on the flux,
//! a fine step), a two-point curve equal to a linear inductor, residual flux, the flux probe, the
//! factorisation cache keyed by the segments, and the curve errors.

mod common;
use common::*;
use emt_core::*;
use std::f64::consts::PI;

const G: NodeId = NodeId::GROUND;

/// The test curve (current A, flux Wb-turns) for i >= 0: 1 H to 0.3 Wb, a knee, 11.1 mH beyond.
const CURVE: [(f64, f64); 3] = [(0.3, 0.3), (1.0, 0.35), (10.0, 0.45)];

/// The current on the odd-symmetric curve `c` (origin implied) at flux `phi`, last slope continued.
fn curve_current(c: &[(f64, f64)], phi: f64) -> f64 {
    let (s, p) = (phi.signum(), phi.abs());
    let mut pts = vec![(0.0, 0.0)];
    pts.extend_from_slice(c);
    let n = pts.len();
    for j in 1..n {
        let ((i0, f0), (i1, f1)) = (pts[j - 1], pts[j]);
        if p <= f1 || j == n - 1 {
            return s * (i0 + (p - f0) * (i1 - i0) / (f1 - f0));
        }
    }
    unreachable!()
}

/// `dphi/dt = vp sin(w t) - R i(phi)` by RK4 at step `h` from `phi0`; the current every `every` steps.
fn reference(vp: f64, r: f64, phi0: f64, tstop: f64, h: f64, every: usize) -> Vec<(f64, f64)> {
    let w = 2.0 * PI * 50.0;
    let d = |t: f64, p: f64| vp * (w * t).sin() - r * curve_current(&CURVE, p);
    let n = (tstop / h).round() as usize;
    let (mut p, mut out) = (phi0, vec![(0.0, curve_current(&CURVE, phi0))]);
    for k in 0..n {
        let t = k as f64 * h;
        let k1 = d(t, p);
        let k2 = d(t + h / 2.0, p + h / 2.0 * k1);
        let k3 = d(t + h / 2.0, p + h / 2.0 * k2);
        let k4 = d(t + h, p + h * k3);
        p += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        if (k + 1) % every == 0 {
            out.push(((k + 1) as f64 * h, curve_current(&CURVE, p)));
        }
    }
    out
}

/// Energise the curve through `r` at voltage zero; current and flux at every step of `dt`.
fn emt_run(vp: f64, r: f64, phi0: f64, tstop: f64, dt: f64) -> (VecSink, RunStats) {
    let mut c = Circuit::new();
    let (s, m) = (c.node("s"), c.node("m"));
    c.add_voltage_source("V1", s, G, sine(vp, 50.0, 0.0))
        .unwrap();
    c.add_resistor("R1", s, m, r).unwrap();
    let l = c
        .add_saturable_inductor("LSAT", m, G, &CURVE, phi0)
        .unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(dt)).unwrap();
    sim.add_probe(Probe::Current(l)).unwrap();
    sim.add_probe(Probe::Flux(l)).unwrap();
    let mut sk = VecSink::new();
    let st = sim.run(tstop, &mut [], &mut sk).unwrap();
    (sk, st)
}

/// The largest |value| of `y` at times in [t0, t1).
fn peak(t: &[f64], y: &[f64], t0: f64, t1: f64) -> f64 {
    t.iter()
        .zip(y)
        .filter(|(&t, _)| t >= t0 && t < t1)
        .fold(0.0, |m, (_, &v)| m.max(v.abs()))
}

#[test]
fn inrush_matches_the_ode_solution_in_the_first_and_tenth_cycle() {
    let (vp, r, tstop, dt) = (100.0, 2.0, 0.2, 10e-6);
    let (sk, st) = emt_run(vp, r, 0.0, tstop, dt);
    let rf = reference(vp, r, 0.0, tstop, 1e-7, 100);
    let (tr, ir): (Vec<f64>, Vec<f64>) = rf.into_iter().unzip();
    for (c0, c1) in [(0.0, 0.02), (0.18, 0.2)] {
        let (pe, pr) = (peak(&sk.t, &sk.values[0], c0, c1), peak(&tr, &ir, c0, c1));
        let e = (pe - pr) / pr;
        println!("cycle [{c0}, {c1}): peak {pe:.5} A, ODE {pr:.5} A, rel {e:.2e}");
        // the first cycle saturates deeply, the tenth still passes the knee (0.3 A)
        assert!(pr > if c0 == 0.0 { 5.0 } else { 0.5 }, "peak {pr} A");
        assert!(e.abs() < 2e-3, "peak error {e:.3e}");
    }
    // the waveform, sample by sample (both on the 10 us grid)
    let mut worst = 0.0f64;
    for (k, &t) in sk.t.iter().enumerate() {
        let j = (t / 1e-5).round() as usize;
        assert!((tr[j] - t).abs() < 1e-9);
        worst = worst.max((sk.values[0][k] - ir[j]).abs());
    }
    println!("worst |i - i_ode| = {worst:.3e} A; stats {st:?}");
    assert!(worst < 0.05, "worst deviation {worst} A");
    // the flux probe lies on the curve
    for (k, &i) in sk.values[0].iter().enumerate() {
        let phi = sk.values[1][k];
        assert!((curve_current(&CURVE, phi) - i).abs() <= 1e-9 * (1.0 + i.abs()));
    }
    // at most five segments, each factorised once, the rest from the cache
    assert!(st.interpolated_events > 20);
    assert!(st.factorisations <= 5, "{st:?}");
    assert!(st.cache_hits >= st.interpolated_events - 5, "{st:?}");
}

#[test]
fn the_error_is_second_order_in_the_step() {
    let (vp, r, tstop) = (100.0, 2.0, 0.04);
    let rf = reference(vp, r, 0.0, tstop, 1e-7, 1);
    let at = |t: f64| rf[(t / 1e-7).round() as usize].1;
    let err = |dt: f64| {
        let (sk, _) = emt_run(vp, r, 0.0, tstop, dt);
        sk.t.iter()
            .zip(&sk.values[0])
            .fold(0.0f64, |m, (&t, &i)| m.max((i - at(t)).abs()))
    };
    let e: Vec<f64> = [80e-6, 20e-6, 10e-6].iter().map(|&dt| err(dt)).collect();
    println!("max error at dt = 80, 20, 10 us: {e:?} A");
    // trapezoidal within the segments, the breakpoints placed by linear interpolation (an O(dt^2)
    // error at each of a fixed number of crossings): the error falls as dt^2 once the step is
    // small against the knee's passage (measured 3.49e-3, 4.24e-4, 9.96e-5 A: ratios 8.2, 4.3)
    assert!(e[1] / e[2] > 3.5 && e[0] / e[2] > 25.0, "{e:?}");
}

#[test]
fn residual_flux_starts_on_the_curve_and_matches_the_ode() {
    let (vp, r, tstop, dt, phi0) = (100.0, 2.0, 0.06, 10e-6, 0.32);
    let (sk, _) = emt_run(vp, r, phi0, tstop, dt);
    assert!((sk.values[1][0] - phi0).abs() < 1e-12);
    assert!((sk.values[0][0] - curve_current(&CURVE, phi0)).abs() < 1e-12);
    let rf = reference(vp, r, phi0, tstop, 1e-7, 100);
    let (tr, ir): (Vec<f64>, Vec<f64>) = rf.into_iter().unzip();
    let (pe, pr) = (
        peak(&sk.t, &sk.values[0], 0.0, 0.02),
        peak(&tr, &ir, 0.0, 0.02),
    );
    println!("residual flux {phi0}: first peak {pe:.4} A, ODE {pr:.4} A");
    assert!(((pe - pr) / pr).abs() < 2e-3);
    // a residual flux in the direction of the first half cycle's flux makes the inrush larger
    let (sk0, _) = emt_run(vp, r, 0.0, tstop, dt);
    assert!(pe > 1.5 * peak(&sk0.t, &sk0.values[0], 0.0, 0.02));
}

#[test]
fn a_two_point_curve_is_a_linear_inductor() {
    let (l, r, dt) = (0.2, 5.0, 20e-6);
    let run = |sat: bool| {
        let mut c = Circuit::new();
        let (s, m) = (c.node("s"), c.node("m"));
        c.add_voltage_source("V1", s, G, sine(100.0, 50.0, 30.0))
            .unwrap();
        c.add_resistor("R1", s, m, r).unwrap();
        let e = if sat {
            c.add_saturable_inductor("L1", m, G, &[(0.0, 0.0), (1.0, l)], 0.0)
                .unwrap()
        } else {
            c.add_inductor("L1", m, G, l, None).unwrap()
        };
        let mut o = SimOptions::new(dt);
        o.merge_series = false;
        let mut sim = Simulation::new(c, o).unwrap();
        sim.add_probe(Probe::Current(e)).unwrap();
        sim.add_probe(Probe::Voltage(m, G)).unwrap();
        let mut sk = VecSink::new();
        sim.run(0.1, &mut [], &mut sk).unwrap();
        sk
    };
    let (a, b) = (run(true), run(false));
    for ch in 0..2 {
        for (x, y) in a.values[ch].iter().zip(&b.values[ch]) {
            assert!((x - y).abs() <= 1e-9 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }
}

#[test]
fn the_current_enters_the_kcl_of_a_grounded_source() {
    // the inductor straight across a grounded source: the source's current is the KCL sum
    let mut c = Circuit::new();
    let s = c.node("s");
    let v = c
        .add_voltage_source("V1", s, G, sine(100.0, 50.0, 90.0))
        .unwrap();
    let l = c.add_saturable_inductor("L1", s, G, &CURVE, 0.0).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(10e-6)).unwrap();
    sim.add_probe(Probe::Current(v)).unwrap();
    sim.add_probe(Probe::Current(l)).unwrap();
    let mut sk = VecSink::new();
    sim.run(0.02, &mut [], &mut sk).unwrap();
    for (iv, il) in sk.values[0].iter().zip(&sk.values[1]) {
        assert!((iv + il).abs() < 1e-9, "{iv} {il}");
    }
    assert!(peak(&sk.t, &sk.values[1], 0.0, 0.02) > 0.1);
}

#[test]
fn bad_curves_are_errors_naming_the_element() {
    let mut c = Circuit::new();
    let a = c.node("a");
    let cases: [(&[(f64, f64)], &str); 5] = [
        (&[], "at least 2 points"),
        (&[(0.0, 0.0)], "at least 2 points"),
        (&[(1.0, 1.0), (0.5, 1.2)], "not monotone"),
        (&[(1.0, 1.0), (2.0, 0.9)], "not monotone"),
        (&[(1.0, 1.0), (2.0, 1.0)], "zero slope"),
    ];
    for (pts, what) in cases {
        let e = c
            .add_saturable_inductor("LX", a, G, pts, 0.0)
            .expect_err("a bad curve");
        let msg = e.to_string();
        assert!(msg.contains("`LX`") && msg.contains(what), "{msg}");
    }
    let e = c
        .add_saturable_inductor("LX", a, G, &[(0.0, 0.1), (1.0, 1.0)], 0.0)
        .expect_err("not through the origin");
    assert!(e.to_string().contains("origin"), "{e}");
    let e = c
        .add_saturable_inductor("LX", a, G, &CURVE, f64::NAN)
        .expect_err("a NaN flux");
    assert!(e.to_string().contains("phi0"), "{e}");
    let l = c.add_resistor("R", a, G, 1.0).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-5)).unwrap();
    let e = sim
        .add_probe(Probe::Flux(l))
        .expect_err("not a saturable inductor");
    assert!(e.to_string().contains("saturable"), "{e}");
}
