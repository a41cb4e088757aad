//! Switching: diode rectifier, breaker at current zero, damping after current chopping, interpolated
#![allow(clippy::needless_range_loop)]
//! PWM convergence, an H-bridge of IGBT/diode pairs driven by a controller, factorisation counts,
//! chatter reporting.

mod common;
use common::*;
use emt_core::*;
use std::collections::HashSet;
use std::f64::consts::PI;

const G: NodeId = NodeId::GROUND;

#[test]
fn half_wave_rectifier_average_and_conduction_angle() {
    let (vp, f, vf, ron, r) = (100.0, 50.0, 0.7, 0.01, 10.0);
    let mut c = Circuit::new();
    let (a, k) = (c.node("a"), c.node("k"));
    c.add_voltage_source("V1", a, G, sine(vp, f, 0.0)).unwrap();
    let d = c
        .add_diode("D1", a, k, DiodeModel { ron, roff: 1e8, vf })
        .unwrap();
    c.add_resistor("RL", k, G, r).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(10e-6)).unwrap();
    sim.add_probe(Probe::Voltage(k, G)).unwrap();
    sim.add_probe(Probe::SwitchState(d)).unwrap();
    let mut sk = VecSink::new();
    let st = sim.run(0.1, &mut [], &mut sk).unwrap();
    // average over the last 4 cycles (trapezoid rule on samples), conduction fraction from the state
    let (t0, t1) = (0.02, 0.1);
    let idx: Vec<usize> = (0..sk.t.len())
        .filter(|&i| sk.t[i] >= t0 - 1e-12 && sk.t[i] <= t1 + 1e-12)
        .collect();
    let mut avg = 0.0;
    for w in idx.windows(2) {
        avg += 0.5 * (sk.values[0][w[0]] + sk.values[0][w[1]]) * (sk.t[w[1]] - sk.t[w[0]]);
    }
    avg /= t1 - t0;
    let on = idx.iter().filter(|&&i| sk.values[1][i] > 0.5).count() as f64 / (idx.len() - 1) as f64;
    // analytical: conducts for vp sin(th) > vf, v_load = R/(R+ron)(vp sin th - vf)
    let th1 = (vf / vp).asin();
    let avg_ref = r / (r + ron) / (2.0 * PI) * (2.0 * vp * th1.cos() - vf * (PI - 2.0 * th1));
    let ang_ref = (PI - 2.0 * th1).to_degrees();
    let ang = on * 360.0;
    println!(
        "half-wave: average {avg:.5} V (analytical {avg_ref:.5}, rel {:.2e}), conduction angle {ang:.3} deg (analytical {ang_ref:.3}); stats {st:?}",
        (avg - avg_ref) / avg_ref
    );
    assert!(((avg - avg_ref) / avg_ref).abs() < 2e-4);
    // the state is sampled on a 10 us grid (0.18 deg): the angle is known to within one sample per edge
    assert!((ang - ang_ref).abs() < 0.4);
    // two switching states, each factorised once
    assert!(st.factorisations <= 2, "{st:?}");
}

#[test]
fn breaker_opens_at_current_zero() {
    let (vp, f, r, l) = (1000.0, 50.0, 1.0, 10e-3);
    let dt = 20e-6;
    let mut c = Circuit::new();
    let (a, b, m) = (c.node("a"), c.node("b"), c.node("m"));
    c.add_voltage_source("V1", a, G, sine(vp, f, 0.0)).unwrap();
    let brk = c
        .add_time_switch(
            "BRK",
            a,
            b,
            SwitchModel {
                ron: 1e-4,
                roff: 1e9,
            },
            true,
            vec![0.0253],
            true,
        )
        .unwrap();
    c.add_resistor("R1", b, m, r).unwrap();
    c.add_inductor("L1", m, G, l, None).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(dt)).unwrap();
    sim.add_probe(Probe::Current(brk)).unwrap();
    sim.add_probe(Probe::SwitchState(brk)).unwrap();
    let mut sk = VecSink::new();
    sim.run(0.06, &mut [], &mut sk).unwrap();
    // analytic current with the breaker closed since t = 0 (ron neglected: 1e-4 of R)
    let w = 2.0 * PI * f;
    let rt = r + 1e-4;
    let z = (rt * rt + (w * l).powi(2)).sqrt();
    let th = (w * l / rt).atan();
    let tau = l / rt;
    let i = |t: f64| vp / z * ((w * t - th).sin() + th.sin() * (-t / tau).exp());
    // first zero crossing after the opening command
    let (mut lo, mut hi) = (0.0253, 0.0253);
    while i(lo).signum() == i(hi + 1e-5).signum() {
        hi += 1e-5;
    }
    hi += 1e-5;
    lo = hi - 1e-5;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if i(mid).signum() == i(lo).signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t_zero = lo;
    let k_open = sk.values[1]
        .iter()
        .position(|&s| s < 0.5)
        .expect("breaker never opened");
    let t_open = sk.t[k_open];
    let i_before = sk.values[0][k_open - 1].abs();
    let i_after = sk.values[0][k_open..]
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    println!("breaker: command 25.3 ms, analytical current zero {:.6} ms, first open sample {:.6} ms; |i| one sample before {i_before:.3} A, max |i| after {i_after:.2e} A", t_zero * 1e3, t_open * 1e3);
    assert!(
        t_open >= t_zero && t_open - t_zero <= dt + 1e-12,
        "opened at {t_open}, zero at {t_zero}"
    );
    // no chopping: the current in the last closed sample is what the sine gives one step before the zero
    assert!(i_before <= vp / z * w * dt * 1.01);
    assert!(i_after < 1e-4, "residual current {i_after}");
}

/// Current chopping in an inductor: returns the number of step-to-step sign alternations of the branch
/// voltages after the switch opens larger than 0.1 % of the circuit's voltage level (the 100 V across the
/// resistor after opening), and the largest alternation relative to that level.
fn chopping_alternations(damping: Damping) -> (usize, f64) {
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    // 1 A source feeding L through a switch; when it opens the 100 ohm resistor takes the source current
    // and the inductor current is chopped into the switch's 1 Mohm off resistance (tau = 1 ns << dt)
    c.add_current_source("I1", G, a, Waveform::Dc(1.0)).unwrap();
    c.add_resistor("R1", a, G, 100.0).unwrap();
    c.add_time_switch(
        "S1",
        a,
        b,
        SwitchModel {
            ron: 1e-3,
            roff: 1e6,
        },
        true,
        vec![5e-3],
        false,
    )
    .unwrap();
    c.add_inductor("L1", b, G, 1e-3, None).unwrap();
    let mut o = SimOptions::new(10e-6);
    o.damping = damping;
    let mut sim = Simulation::new(c, o).unwrap();
    sim.add_probe(Probe::Voltage(b, G)).unwrap();
    sim.add_probe(Probe::Voltage(a, b)).unwrap();
    sim.add_probe(Probe::Voltage(a, G)).unwrap();
    let mut sk = VecSink::new();
    sim.run(8e-3, &mut [], &mut sk).unwrap();
    let mut alternations = 0;
    let mut worst = 0.0f64;
    let level = 100.0;
    for col in 0..3 {
        let v: Vec<f64> =
            sk.t.iter()
                .zip(&sk.values[col])
                .filter(|(t, _)| **t > 5e-3)
                .map(|(_, v)| *v)
                .collect();
        for w in v.windows(3) {
            let (d1, d2) = (w[1] - w[0], w[2] - w[1]);
            if d1 * d2 < 0.0 {
                let size = d1.abs().min(d2.abs()) / level;
                worst = worst.max(size);
                if size > 1e-3 {
                    alternations += 1;
                }
            }
        }
    }
    (alternations, worst)
}

#[test]
fn no_numerical_oscillation_after_current_chopping() {
    let (alt_trap, w_trap) = chopping_alternations(Damping::None);
    let (alt_cda, w_cda) = chopping_alternations(Damping::Cda);
    println!("chopping: step-to-step alternations > 0.1 % of 100 V: {alt_trap} with plain trapezoidal (largest {w_trap:.2e} of 100 V), {alt_cda} with CDA (largest {w_cda:.2e})");
    // the plain trapezoidal rule rings (this is what the test detects) ...
    assert!(alt_trap > 50);
    // ... CDA does not
    assert_eq!(alt_cda, 0, "{alt_cda} alternations");
}

/// Sine-triangle bipolar PWM of an H-bridge (4 IGBT/diode pairs), switching instants computed exactly
/// by the controller and handed over as edge times.
struct Pwm {
    sw: [ElementId; 4],
    f_ref: f64,
    f_car: f64,
    m: f64,
    use_edges: bool,
    states: HashSet<Vec<bool>>,
    watch: Vec<ElementId>,
}

impl Pwm {
    fn d(&self, t: f64) -> f64 {
        let r = self.m * (2.0 * PI * self.f_ref * t).sin();
        let ph = (t * self.f_car).fract();
        let car = if ph < 0.5 {
            -1.0 + 4.0 * ph
        } else {
            3.0 - 4.0 * ph
        };
        r - car
    }
}

impl Controller for Pwm {
    fn update(&mut self, t: f64, io: &mut ControlIo<'_>) {
        let s: Vec<bool> = self.watch.iter().map(|&e| io.switch_state(e)).collect();
        self.states.insert(s);
        let dt = io.dt();
        let (d0, d1) = (self.d(t), self.d(t + dt));
        let mut on = d1 > 0.0;
        let mut edge = None;
        if self.use_edges && (d0 > 0.0) != (d1 > 0.0) {
            // the crossing inside the next step by bisection
            let (mut lo, mut hi) = (t, t + dt);
            for _ in 0..50 {
                let mid = 0.5 * (lo + hi);
                if (self.d(mid) > 0.0) == (d0 > 0.0) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            edge = Some(0.5 * (lo + hi));
            on = d1 > 0.0;
        }
        if !self.use_edges {
            on = d0 > 0.0;
        }
        io.set_gate(self.sw[0], on, edge);
        io.set_gate(self.sw[3], on, edge);
        io.set_gate(self.sw[1], !on, edge);
        io.set_gate(self.sw[2], !on, edge);
    }
}

/// H-bridge: returns (fundamental amplitude of the load current, stats, distinct states seen).
fn hbridge(dt: f64, use_edges: bool, interpolation: bool) -> (f64, RunStats, usize) {
    let mut c = Circuit::new();
    let (p, a, b, m) = (c.node("p"), c.node("a"), c.node("b"), c.node("m"));
    c.add_voltage_source("VDC", p, G, Waveform::Dc(400.0))
        .unwrap();
    let swm = SwitchModel {
        ron: 1e-3,
        roff: 1e6,
    };
    let dm = DiodeModel {
        ron: 1e-3,
        roff: 1e6,
        vf: 0.8,
    };
    let s1 = c.add_igbt_diode("S1", p, a, swm, dm).unwrap();
    let s2 = c.add_igbt_diode("S2", a, G, swm, dm).unwrap();
    let s3 = c.add_igbt_diode("S3", p, b, swm, dm).unwrap();
    let s4 = c.add_igbt_diode("S4", b, G, swm, dm).unwrap();
    c.add_resistor("RL", a, m, 5.0).unwrap();
    let l = c.add_inductor("LL", m, b, 10e-3, None).unwrap();
    let mut o = SimOptions::new(dt);
    o.interpolation = interpolation;
    let mut sim = Simulation::new(c, o).unwrap();
    sim.add_probe(Probe::Current(l)).unwrap();
    let mut ctl = Pwm {
        sw: [s1, s2, s3, s4],
        f_ref: 50.0,
        f_car: 2050.0,
        m: 0.8,
        use_edges,
        states: HashSet::new(),
        watch: vec![s1, s2, s3, s4],
    };
    let mut sk = VecSink::new();
    let st = sim.run(0.1, &mut [&mut ctl], &mut sk).unwrap();
    let (amp, _) = phasor(&sk.t, &sk.values[0], 50.0, 0.08);
    (amp, st, ctl.states.len())
}

#[test]
fn pwm_fundamental_converges_with_interpolation() {
    let (a5, st5, _) = hbridge(5e-6, true, true);
    let (a05, st05, _) = hbridge(0.5e-6, true, true);
    let (n5, _, _) = hbridge(5e-6, false, false);
    let (n05, _, _) = hbridge(0.5e-6, false, false);
    let e = (a5 - a05).abs() / a05;
    let en = (n5 - n05).abs() / n05;
    // reference: a 400 V bipolar PWM at m = 0.8 has a fundamental of 320 V into 5 + j3.14 ohm
    let want = 320.0 / (25.0f64 + (2.0 * PI * 50.0 * 10e-3f64).powi(2)).sqrt();
    println!(
        "H-bridge PWM fundamental: {a5:.5} A (dt 5 us) vs {a05:.5} A (dt 0.5 us): rel diff {e:.2e}; without interpolation {n5:.5} vs {n05:.5}: {en:.2e}; ideal-averaged {want:.4} A; stats 5us {st5:?}; 0.5us {st05:?}"
    );
    assert!(e < 1e-3, "interpolated PWM differs by {e:e}");
    // the ideal averaged model (no diode drops, no ron) is within 1 %
    assert!(((a05 - want) / want).abs() < 0.01);
}

#[test]
fn factorisations_bounded_by_distinct_states() {
    let (_, st, seen) = hbridge(5e-6, true, true);
    println!("H-bridge: {} factorisations, {} cache hits, {seen} distinct states seen at control instants", st.factorisations, st.cache_hits);
    assert!(
        st.factorisations as usize <= seen.max(1) + 1,
        "{st:?} vs {seen}"
    );
    assert!(st.cache_hits > 100);
}

#[test]
fn chatter_is_reported_with_time_and_element() {
    // a voltage switch controlled by its own terminal voltage with no hysteresis: closing it removes the
    // control voltage, opening it restores it
    let mut c = Circuit::new();
    let (a, b) = (c.node("a"), c.node("b"));
    c.add_voltage_source(
        "V1",
        a,
        G,
        Waveform::Pwl {
            points: vec![(0.0, 0.0), (1e-3, 10.0)],
            repeat_from: None,
        },
    )
    .unwrap();
    c.add_resistor("R1", a, b, 10.0).unwrap();
    c.add_voltage_switch(
        "SW",
        b,
        G,
        b,
        G,
        VSwitchModel {
            vt: 5.0,
            vh: 0.0,
            ron: 0.01,
            roff: 1e6,
        },
        false,
    )
    .unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(1e-6)).unwrap();
    let err = sim.run(2e-3, &mut [], &mut NullSink).unwrap_err();
    println!("chatter: {err}");
    match err {
        SimError::Chatter { t, element, .. } => {
            assert_eq!(element, "SW");
            assert!((t - 0.5e-3).abs() < 2e-6, "t = {t}");
        }
        e => panic!("expected chatter, got {e}"),
    }
}

#[test]
fn six_pulse_diode_bridge_dc_voltage_with_commutation_overlap() {
    // 400 V, 50 Hz source with source inductance Ls feeding a six-diode bridge, large C and R on the DC
    // side. Classical result (continuous conduction, ripple-free Id): Vd = 3 sqrt(2)/pi V_ll - 3 w Ls/pi Id.
    let (vll, f, ls, rdc) = (400.0, 50.0, 0.5e-3, 10.0);
    let mut c = Circuit::new();
    let s = [c.node("sa"), c.node("sb"), c.node("sc")];
    let ac = [c.node("a"), c.node("b"), c.node("c")];
    let (p, n) = (c.node("p"), c.node("n"));
    c.add_three_phase_source("VS", s, G, vll, f, 0.0).unwrap();
    let dm = DiodeModel {
        ron: 1e-4,
        roff: 1e8,
        vf: 0.0,
    };
    for k in 0..3 {
        c.add_inductor(&format!("Ls{k}"), s[k], ac[k], ls, None)
            .unwrap();
        c.add_diode(&format!("DU{k}"), ac[k], p, dm).unwrap();
        c.add_diode(&format!("DL{k}"), n, ac[k], dm).unwrap();
    }
    let q = c.node("q");
    c.add_inductor("LD", p, q, 50e-3, None).unwrap();
    c.add_capacitor("CD", q, n, 5e-3, None).unwrap();
    c.add_resistor("RD", q, n, rdc).unwrap();
    c.add_resistor("RG", n, G, 1e6).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(5e-6)).unwrap();
    sim.add_probe(Probe::Voltage(q, n)).unwrap();
    let mut sk = VecSink::new();
    let st = sim.run(1.0, &mut [], &mut sk).unwrap();
    let tail: Vec<f64> =
        sk.t.iter()
            .zip(&sk.values[0])
            .filter(|(t, _)| **t >= 0.9)
            .map(|(_, v)| *v)
            .collect();
    let vd = tail.iter().sum::<f64>() / tail.len() as f64;
    let id = vd / rdc;
    let w = 2.0 * PI * f;
    let want = 3.0 * 2f64.sqrt() / PI * vll - 3.0 * w * ls / PI * id;
    println!(
        "six-pulse bridge: Vd {vd:.3} V, classical formula {want:.3} V (rel {:.2e}); {st:?}",
        (vd - want) / want
    );
    assert!(((vd - want) / want).abs() < 2e-3);
    // states recur: six-pulse operation with overlap visits at most 12 diode patterns (+ start-up)
    assert!(st.factorisations <= 20, "{st:?}");
}
