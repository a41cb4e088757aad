//! Behavioural sources (`B n+ n- I={expr}` and `V={expr}`, `i(vname)` as a control, issue 18)
//! against ngspice: the netlists in `netlists/behavioural/` (a junction law written as a B source,
//! a multiplier with a quadratic B-source load, a B source of `time`, a soft limiter with `? :`;
//! the voltage forms: a clipping amplifier, a floating multiplier with a self-reading square-law
//! source, a function of time; B sources reading voltage-source currents) run unchanged in
//! `ngspice -b` and `emt sim`; every recorded signal within 0.2 % RMS (the RMS of the difference
//! over the RMS of ngspice's waveform, on emt's time grid). The limiter written with `if()`
//! (ngspice 39 has no `if` in B sources) must give emt's `? :` result exactly.

use crate::util::{repo_root, scratch};
use crate::xval::{agrees_with_ngspice, sim_table};

const RMS_TOL: f64 = 2e-3;

fn compare(netlist: &str, ng_file: &str) -> Vec<Vec<f64>> {
    agrees_with_ngspice("behavioural", netlist, ng_file, RMS_TOL).cols
}

#[test]
fn b_source_diode_law_matches_ngspice() {
    let cols = compare("bdiode.cir", "b_diode.txt");
    // clamped at a forward drop of about 0.6 V by the exponential law
    let hi = cols[1].iter().fold(0.0f64, |m, &v| m.max(v));
    assert!(hi > 0.5 && hi < 0.75, "v(a) peak {hi}");
}

#[test]
fn b_source_multiplier_matches_ngspice() {
    compare("bmixer.cir", "b_mixer.txt");
}

#[test]
fn b_source_of_time_matches_ngspice() {
    compare("btime.cir", "b_time.txt");
}

#[test]
fn b_source_soft_limiter_matches_ngspice_and_if_equals_the_ternary() {
    let cols = compare("blimiter.cir", "b_limiter.txt");
    let dir = scratch("behavioural_if");
    let net = repo_root().join("netlists/behavioural/blimiter_if.cir");
    let t = sim_table(&net, &[], &dir.join("if.csv"));
    assert_eq!(t.cols, cols, "if(c, a, b) and c ? a : b give the same run");
}

#[test]
fn b_voltage_limiter_matches_ngspice() {
    let cols = compare("bvlimiter.cir", "bv_limiter.txt");
    // v(lim) clips at 1.5 V exactly (the input reaches about 2.7 V after the gain of 2)
    let hi = cols[2].iter().fold(0.0f64, |m, &v| m.max(v));
    assert!((hi - 1.5).abs() < 1e-9, "v(lim) peak {hi}");
}

#[test]
fn b_voltage_multiplier_matches_ngspice() {
    compare("bvmixer.cir", "bv_mixer.txt");
}

#[test]
fn b_voltage_of_time_matches_ngspice() {
    compare("bvtime.cir", "bv_time.txt");
}

#[test]
fn b_sources_reading_source_currents_match_ngspice() {
    compare("bisense.cir", "b_isense.txt");
}

/// ngspice's formulas for `AM(vo vmo vma fm fc td phasem phasec)` and
/// `SFFM(vo va fc mdi fm td phasem phasec)` (vsrcload.c; 0 until `td`).
fn am(t: f64, p: [f64; 8]) -> f64 {
    use std::f64::consts::PI;
    let tt = t - p[5];
    if tt <= 0.0 {
        return 0.0;
    }
    p[0] + (p[1] + p[2] * (2.0 * PI * p[3] * tt + p[6] * PI / 180.0).sin())
        * (2.0 * PI * p[4] * tt + p[7] * PI / 180.0).sin()
}

fn sffm(t: f64, p: [f64; 8]) -> f64 {
    use std::f64::consts::PI;
    let tt = t - p[5];
    if tt <= 0.0 {
        return 0.0;
    }
    let m = p[3] * (2.0 * PI * p[4] * tt + p[6] * PI / 180.0).sin();
    p[0] + p[1] * (2.0 * PI * p[2] * tt + p[7] * PI / 180.0 + m).sin()
}

#[test]
fn am_and_sffm_sources_follow_ngspice_formulas() {
    let dir = scratch("behavioural_modulated");
    let net = repo_root().join("netlists/behavioural/modulated.cir");
    let t = sim_table(&net, &[], &dir.join("m.csv"));
    let a1 = [0.5, 2.0, 1.8, 1e3, 20e3, 1e-3, 30.0, 45.0];
    let s2 = [0.1, 2.0, 5e3, 0.5, 1e3, 0.5e-3, 10.0, 20.0];
    let a3 = [0.0, 1e-3, 0.5e-3, 500.0, 10e3, 0.0, 0.0, 0.0];
    let mut worst = 0.0f64;
    for (k, &tk) in t.cols[0].iter().enumerate() {
        worst = worst
            .max((t.cols[1][k] - am(tk, a1)).abs())
            .max((t.cols[2][k] - sffm(tk, s2)).abs())
            .max((t.cols[3][k] - 1e3 * am(tk, a3)).abs());
    }
    assert!(t.cols[0].len() > 700, "rows {}", t.cols[0].len());
    assert!(worst < 1e-9, "largest difference {worst} V");
}

#[test]
fn ddt_of_a_capacitor_voltage_a_nonlinear_charge_and_a_ramp_match_ngspice() {
    let cols = compare("bddt.cir", "b_ddt.txt");
    // v(e) = 0.01 ddt(v(r)) of the PWL ramps: 1, 0, -2 and 0, exact on the grid away from the
    // corners (the backward difference of a straight segment)
    let (t, e) = (&cols[0], &cols[5]);
    for (want, a, b) in [(1.0, 1e-3, 9e-3), (0.0, 11e-3, 19e-3), (-2.0, 21e-3, 29e-3)] {
        for (k, &tk) in t.iter().enumerate() {
            if tk > a && tk < b {
                assert!((e[k] - want).abs() < 1e-9, "v(e) = {} at {tk}", e[k]);
            }
        }
    }
}

#[test]
fn ddt_as_a_capacitor_inside_the_newton_iteration_matches_the_rc_solution() {
    // I = C ddt(v(a)) through R from a 1 V 50 Hz sine: v(a) = |H| sin(w t + arg H) + A e^(-t/tau)
    let dir = scratch("behavioural_ddt_cap");
    let net = repo_root().join("netlists/behavioural/bddt_cap.cir");
    let tab = sim_table(&net, &[], &dir.join("cap.csv"));
    let (w, tau) = (2.0 * std::f64::consts::PI * 50.0, 2e-3);
    let (re, im) = (
        1.0 / (1.0 + (w * tau).powi(2)),
        -w * tau / (1.0 + (w * tau).powi(2)),
    );
    let (mag, ph) = ((re * re + im * im).sqrt(), im.atan2(re));
    let a0 = -mag * ph.sin();
    let (mut se, mut sr) = (0.0, 0.0);
    for (k, &t) in tab.cols[0].iter().enumerate() {
        let want = mag * (w * t + ph).sin() + a0 * (-t / tau).exp();
        se += (tab.cols[2][k] - want).powi(2);
        sr += want * want;
        // the B source's current is the resistor's (KCL at a)
        let ir = (tab.cols[1][k] - tab.cols[2][k]) / 1e3;
        assert!((tab.cols[3][k] - ir).abs() < 1e-9, "i(b1) at {t}");
    }
    let err = (se / sr).sqrt();
    eprintln!(
        "  B capacitor v(a): {:.3e} % RMS from the RC solution",
        100.0 * err
    );
    assert!(err < 5e-4, "v(a) {:.4} % RMS", 100.0 * err);
}

#[test]
fn exp_sources_and_further_b_functions_match_ngspice() {
    // EXP into an RC and (as a current) into R || L, and atan/tanh/sinh/log10 of the nodes
    let cols = compare("bexp.cir", "b_exp.txt");
    // the RC's voltage rises towards 2 V after 0.1 ms and falls back after 0.6 ms
    let peak = cols[1].iter().fold(0.0f64, |m, &v| m.max(v));
    assert!(peak > 1.0 && peak < 2.0, "v(a) peak {peak}");
}
