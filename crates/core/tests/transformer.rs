//! Transformers against phasor solutions of their T equivalent: ratio, leakage drop under load,
#![allow(clippy::needless_range_loop)]
//! Delta/Yg phase shift, Yg/Delta/Delta bank.

mod common;
use common::*;
use emt_core::*;
use std::f64::consts::PI;

const G: NodeId = NodeId::GROUND;
const F: f64 = 50.0;

/// Single-phase 11 kV / 400 V, 100 kVA-ish: returns (|V2| sim, |V2| phasor, phase error rad).
fn single_phase(r_load: f64) -> (f64, f64, f64) {
    let (v1r, v2r) = (11e3, 400.0);
    let (r1, l1, r2, l2, rm, lm) = (5.0, 0.05, 0.006, 6.6e-5, 2e5, 300.0);
    let mut c = Circuit::new();
    let (p, s) = (c.node("p"), c.node("s"));
    let vpk = v1r * 2f64.sqrt();
    c.add_voltage_source("V1", p, G, sine(vpk, F, 0.0)).unwrap();
    c.add_transformer(
        "T1",
        &[
            Winding {
                pos: p,
                neg: G,
                v_rated: v1r,
                r: r1,
                l_leak: l1,
            },
            Winding {
                pos: s,
                neg: G,
                v_rated: v2r,
                r: r2,
                l_leak: l2,
            },
        ],
        rm,
        lm,
    )
    .unwrap();
    c.add_resistor("RL", s, G, r_load).unwrap();
    let mut sim = Simulation::new(c, SimOptions::new(2e-6)).unwrap();
    sim.add_probe(Probe::Voltage(s, G)).unwrap();
    let mut sk = VecSink::new();
    sim.run(0.4, &mut [], &mut sk).unwrap();
    let (amp, ph) = phasor(&sk.t, &sk.values[0], F, 0.38);
    // T equivalent referred to the primary, a = N1/N2
    let w = 2.0 * PI * F;
    let a = v1r / v2r;
    let z1 = C(r1, w * l1);
    let zm = par(C(rm, 0.0), C(0.0, w * lm));
    let z2 = C(r2, w * l2);
    let zl = C(r_load, 0.0);
    let z2p = C(a * a, 0.0) * (z2 + zl);
    let zpar = par(zm, z2p);
    let vmid = C(vpk, 0.0) * zpar / (z1 + zpar);
    let v2 = vmid / C(a, 0.0) * zl / (z2 + zl);
    (amp, v2.abs(), wrap(ph - v2.arg()))
}

#[test]
fn single_phase_ratio_and_leakage_drop() {
    let (nl, nl_ref, nl_ph) = single_phase(1e6);
    let (fl, fl_ref, fl_ph) = single_phase(1.6);
    let ideal = 400.0 * 2f64.sqrt();
    println!(
        "1-ph transformer: no load |V2| {nl:.3} V (phasor {nl_ref:.3}, ideal ratio {ideal:.3}); loaded 1.6 ohm {fl:.3} V (phasor {fl_ref:.3}), phase errors {:.2e} / {:.2e} deg",
        nl_ph.to_degrees(),
        fl_ph.to_degrees()
    );
    assert!(((nl - nl_ref) / nl_ref).abs() < 2e-4 && nl_ph.abs() < 2e-4);
    assert!(((fl - fl_ref) / fl_ref).abs() < 2e-4 && fl_ph.abs() < 2e-4);
    // the ratio is the rated ratio at no load (within the magnetising-current drop)
    assert!(((nl - ideal) / ideal).abs() < 2e-3);
    // the drop under load (leakage and winding resistance) matches the phasor drop within 0.5 %
    let (drop, drop_ref) = (nl - fl, nl_ref - fl_ref);
    println!("drop under load {drop:.4} V, phasor {drop_ref:.4} V");
    assert!(drop_ref > 1.0 && ((drop - drop_ref) / drop_ref).abs() < 5e-3);
}

fn side(abc: [NodeId; 3], conn: Connection, v: f64, r: f64, l: f64) -> ThreePhaseWinding {
    ThreePhaseWinding {
        abc,
        conn,
        v_ll_rated: v,
        r,
        l_leak: l,
    }
}

#[test]
fn delta_yg_bank_phase_shift_and_ratio() {
    let mut c = Circuit::new();
    let hv = [c.node("A"), c.node("B"), c.node("C")];
    let lv = [c.node("a"), c.node("b"), c.node("c")];
    c.add_three_phase_source("VS", hv, G, 11e3, F, 0.0).unwrap();
    c.add_three_phase_transformer(
        "T",
        &[
            side(hv, Connection::Delta, 11e3, 2.0, 0.02),
            side(lv, Connection::Yg, 400.0, 1e-3, 1e-5),
        ],
        1e6,
        500.0,
    )
    .unwrap();
    for p in 0..3 {
        c.add_resistor(&format!("RL{p}"), lv[p], G, 100.0).unwrap();
    }
    let mut sim = Simulation::new(c, SimOptions::new(2e-6)).unwrap();
    for p in 0..3 {
        sim.add_probe(Probe::Voltage(lv[p], G)).unwrap();
    }
    let mut sk = VecSink::new();
    sim.run(0.3, &mut [], &mut sk).unwrap();
    let want_amp = 400.0 * (2.0f64 / 3.0).sqrt();
    for p in 0..3 {
        let (amp, ph) = phasor(&sk.t, &sk.values[p], F, 0.28);
        // delta winding a spans A->B: V_AB leads V_A by 30 degrees; LV phase p follows
        let want_ph = (30.0 - 120.0 * p as f64).to_radians();
        let e_ph = wrap(ph - want_ph).to_degrees();
        println!("Delta/Yg phase {p}: |V| {amp:.3} V (ratio value {want_amp:.3}), phase {:.4} deg (want {:.1}), error {e_ph:.4} deg", ph.to_degrees(), want_ph.to_degrees());
        assert!(
            ((amp - want_amp) / want_amp).abs() < 2e-3,
            "amplitude {amp}"
        );
        assert!(e_ph.abs() < 0.1, "phase error {e_ph} deg");
        // exact per-phase phasor: the HV winding sees V_AB, T circuit, 100 ohm on the LV winding
        let w = 2.0 * PI * F;
        let vph = 11e3 * (2.0f64 / 3.0).sqrt();
        let vab = C::polar(vph, -(p as f64) * 2.0 * PI / 3.0)
            - C::polar(vph, -((p + 1) as f64) * 2.0 * PI / 3.0);
        let ar = 11e3 / (400.0 / 3f64.sqrt());
        let (z1, z2, rl) = (C(2.0, w * 0.02), C(1e-3, w * 1e-5), C(100.0, 0.0));
        let zm = par(C(1e6, 0.0), C(0.0, w * 500.0));
        let zp = par(zm, C(ar * ar, 0.0) * (z2 + rl));
        let v2 = vab * zp / (z1 + zp) / C(ar, 0.0) * rl / (z2 + rl);
        let (ea, ep) = (
            (amp - v2.abs()) / v2.abs(),
            wrap(ph - v2.arg()).to_degrees(),
        );
        println!("Delta/Yg phase {p} vs phasor: rel {ea:.2e}, {ep:.2e} deg");
        assert!(ea.abs() < 2e-4 && ep.abs() < 1e-2);
    }
}

#[test]
fn yg_delta_delta_bank() {
    let mut c = Circuit::new();
    let hv = [c.node("A"), c.node("B"), c.node("C")];
    let s2 = [c.node("a2"), c.node("b2"), c.node("c2")];
    let s3 = [c.node("a3"), c.node("b3"), c.node("c3")];
    c.add_three_phase_source("VS", hv, G, 11e3, F, 0.0).unwrap();
    c.add_three_phase_transformer(
        "T",
        &[
            side(hv, Connection::Yg, 11e3, 1.0, 0.01),
            side(s2, Connection::Delta, 3.3e3, 0.1, 1e-3),
            side(s3, Connection::Delta, 400.0, 1e-3, 1e-5),
        ],
        1e6,
        500.0,
    )
    .unwrap();
    // delta-connected resistive load on winding 2, tertiary left open
    for p in 0..3 {
        c.add_resistor(&format!("RL{p}"), s2[p], s2[(p + 1) % 3], 500.0)
            .unwrap();
    }
    let mut sim = Simulation::new(c, SimOptions::new(2e-6)).unwrap();
    for p in 0..3 {
        sim.add_probe(Probe::Voltage(s2[p], s2[(p + 1) % 3]))
            .unwrap();
        sim.add_probe(Probe::Voltage(s3[p], s3[(p + 1) % 3]))
            .unwrap();
    }
    let mut sk = VecSink::new();
    sim.run(0.3, &mut [], &mut sk).unwrap();
    // per-phase phasor reference: three-winding T circuit, winding 2 loaded by its own delta resistor
    // (500 ohm across a2-b2 is across winding a), winding 3 open
    let w = 2.0 * PI * F;
    let v1 = 11e3 * (2.0f64 / 3.0).sqrt();
    let (a2r, a3r) = (11e3 / 3f64.sqrt() / 3.3e3, 11e3 / 3f64.sqrt() / 400.0);
    let z1 = C(1.0, w * 0.01);
    let zm = par(C(1e6, 0.0), C(0.0, w * 500.0));
    let z2 = C(0.1, w * 1e-3);
    let rl = C(500.0, 0.0);
    let zp = par(zm, C(a2r * a2r, 0.0) * (z2 + rl));
    let vmid = C(v1, 0.0) * zp / (z1 + zp);
    let v2_ref = vmid / C(a2r, 0.0) * rl / (z2 + rl);
    let v3_ref = vmid / C(a3r, 0.0);
    for p in 0..3 {
        // Yg winding a carries V_A; delta winding a (a->b) is in phase with it, ratio of the winding ratings
        let want_ph = (-120.0 * p as f64).to_radians();
        let (a2, p2) = phasor(&sk.t, &sk.values[2 * p], F, 0.28);
        let (a3, p3) = phasor(&sk.t, &sk.values[2 * p + 1], F, 0.28);
        let (w2, w3) = (3.3e3 * 2f64.sqrt(), 400.0 * 2f64.sqrt());
        println!(
            "Yg/D/D phase {p}: V2 {a2:.2} V (rated {w2:.2}) at {:.3} deg, V3 {a3:.3} V (rated {w3:.3}) at {:.3} deg (want {:.1})",
            p2.to_degrees(),
            p3.to_degrees(),
            want_ph.to_degrees()
        );
        assert!(((a2 - w2) / w2).abs() < 0.01 && ((a3 - w3) / w3).abs() < 0.01);
        assert!(
            wrap(p2 - want_ph).to_degrees().abs() < 0.5
                && wrap(p3 - want_ph).to_degrees().abs() < 0.5
        );
        let e2 = (
            (a2 - v2_ref.abs()) / v2_ref.abs(),
            wrap(p2 - want_ph - v2_ref.arg()).to_degrees(),
        );
        let e3 = (
            (a3 - v3_ref.abs()) / v3_ref.abs(),
            wrap(p3 - want_ph - v3_ref.arg()).to_degrees(),
        );
        println!(
            "Yg/D/D phase {p} vs phasor: V2 rel {:.2e}, {:.2e} deg; V3 rel {:.2e}, {:.2e} deg",
            e2.0, e2.1, e3.0, e3.1
        );
        assert!(e2.0.abs() < 2e-4 && e2.1.abs() < 1e-2 && e3.0.abs() < 2e-4 && e3.1.abs() < 1e-2);
    }
}
