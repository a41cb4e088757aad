//! SPICE diodes through the Newton iteration (issue 18) against ngspice: the netlists in
//! `netlists/nonlinear/` (a half-wave rectifier with an RC load, a clipper of two back-to-back
//! zeners with BV = 10 V, a bridge rectifier with a capacitor filter; with the junction and
//! diffusion charge: two reverse-recovery decks, a 1 MHz and a 100 kHz rectifier, a varactor) run
//! unchanged in `ngspice -b` and in `emt sim`; every recorded signal must agree within 1 % RMS (the
//! RMS of the difference over the RMS of ngspice's waveform, on emt's time grid), the issue's
//! target. With the temperature law (ngspice 39's `diotemp.c`): `netlists/spice/diode_temp_*.cir`
//! at four temperatures, `recovery_1n4148_125.cir`.

use crate::xval::{agrees_with_ngspice, rms_error};

const RMS_TOL: f64 = 1e-2;

fn compare(netlist: &str, ng_file: &str) -> (Vec<f64>, Vec<Vec<f64>>) {
    let mut cols = agrees_with_ngspice("nonlinear", netlist, ng_file, RMS_TOL).cols;
    let t = cols.remove(0);
    (t, cols)
}

#[test]
fn spice_diode_half_wave_rectifier_matches_ngspice() {
    let (_, cols) = compare("halfwave.cir", "nl_half.txt");
    // a real forward drop: the capacitor charges to below the 10 V peak by the diode's drop
    let peak = cols[0].iter().fold(0.0f64, |m, &v| m.max(v));
    assert!(peak > 8.5 && peak < 9.5, "v(out) peak {peak}");
}

#[test]
fn zener_clipper_clips_near_bv_plus_a_forward_drop() {
    let (_, cols) = compare("zener_clipper.cir", "nl_zener.txt");
    let (lo, hi) = cols[0]
        .iter()
        .fold((0.0f64, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
    assert!(
        hi > 10.5 && hi < 11.0 && lo < -10.5 && lo > -11.0,
        "{lo} .. {hi}"
    );
}

#[test]
fn spice_diode_bridge_with_capacitor_matches_ngspice() {
    compare("bridge.cir", "nl_bridge.txt");
}

#[test]
fn arrester_clamps_a_capacitor_bank_like_ngspice_with_a_b_source() {
    // emt runs `.emt mov` (arrester_bank.cir); ngspice the same law as a B current source
    // (arrester_bank_ng.cir): 0.5 % RMS and the peaks within 0.3 % (the targets), the
    // absorbed energy e(m1) against ngspice's v i integrated by the trapezoidal rule on its grid
    arrester_matches_ngspice("arrester_bank", "nl_mov.txt");
}

#[test]
fn table_arrester_clamps_a_capacitor_bank_like_ngspice_with_a_pwl_b_source() {
    // the table form (four V-I points, log-log): ngspice runs `exp(pwl(ln|v|, ...))` as a B
    // source (arrester_table_ng.cir); the same targets as the power law
    arrester_matches_ngspice("arrester_table", "nl_movtab.txt");
}

/// `netlists/nonlinear/<stem>.cir` in emt against `<stem>_ng.cir` in ngspice (writing `ng_out`):
/// v(b) and i(m1) within 0.5 % RMS, their peaks within 0.3 %, the absorbed energy within 0.3 %.
fn arrester_matches_ngspice(stem: &str, ng_out: &str) {
    use crate::util::{repo_root, require_tool, run, scratch};
    use crate::xval::{read_table, sim_table};
    require_tool("ngspice", "install ngspice 39");
    let dir = scratch(&format!("nonlinear_{stem}"));
    let folder = repo_root().join("netlists").join("nonlinear");
    let mut ng = std::process::Command::new("ngspice");
    ng.arg("-b")
        .arg(folder.join(format!("{stem}_ng.cir")))
        .current_dir(&dir);
    let out = run(ng);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let et = sim_table(
        &folder.join(format!("{stem}.cir")),
        &[],
        &dir.join("emt.csv"),
    );
    let ngt = read_table(&dir.join(ng_out), false);
    assert_eq!(et.names, ["time", "v(b)", "i(m1)", "e(m1)"]);
    let peak = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for k in 1..=2 {
        let err = rms_error(&et.cols[0], &et.cols[k], &ngt.cols[0], &ngt.cols[k]);
        let (pe, pn) = (peak(&et.cols[k]), peak(&ngt.cols[k]));
        eprintln!(
            "  {}: RMS difference {:.3e} %, peak {pe} (ngspice {pn})",
            et.names[k],
            100.0 * err
        );
        assert!(err <= 0.5e-2, "{}: {:.4} % RMS", et.names[k], 100.0 * err);
        assert!(
            (pe - pn).abs() <= 3e-3 * pn,
            "{}: peak {pe} vs {pn}",
            et.names[k]
        );
    }
    // the arrester conducts: its peak current is far above iref = 1 A
    assert!(peak(&et.cols[2]) > 50.0);
    let (t, v, i) = (&ngt.cols[0], &ngt.cols[1], &ngt.cols[2]);
    let e_ng: f64 = (1..t.len())
        .map(|k| 0.5 * (v[k] * i[k] + v[k - 1] * i[k - 1]) * (t[k] - t[k - 1]))
        .sum();
    let e_emt = *et.cols[3].last().expect("rows");
    eprintln!("  absorbed energy: emt {e_emt} J, ngspice {e_ng} J");
    assert!((e_emt - e_ng).abs() <= 3e-3 * e_ng, "{e_emt} vs {e_ng}");
}

#[test]
fn diode_charge_is_modelled_not_warned_and_a_100khz_rectifier_agrees() {
    // CJO, VJ, M, FC and TT are modelled (no warning)
    compare("rect_100k_charge.cir", "nl_rect100k.txt");
    let path = crate::util::repo_root().join("netlists/nonlinear/reverse_recovery.cir");
    let mut c = crate::util::emt();
    c.arg("sim")
        .arg(&path)
        .arg("-o")
        .arg(crate::util::scratch("nl_rr").join("e.csv"));
    let out = crate::util::run(c);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("ignored"), "{err}");
}

/// The time (s) after `t0` for which `x` stays above `level` on the grid `t`.
fn time_above(t: &[f64], x: &[f64], t0: f64, level: f64) -> f64 {
    let k0 = t.partition_point(|&v| v < t0);
    let n = x[k0..].iter().take_while(|&&v| v > level).count();
    t[k0 + n] - t[k0]
}

#[test]
fn reverse_recovery_of_the_stored_charge_matches_ngspice() {
    // +1 V to -5 V through 100 ohm, TT = 5 ns (without the charge: 19.9 % RMS on i(v1))
    compare("reverse_recovery.cir", "nl_rr.txt");
    // the 1N4148 model (TT = 20 ns, CJO = 4 pF), +-5 V through 100 ohm: after the falling edges
    // at 0.5 us and 1.5 us a reverse current of about 57 mA (i(v1) > 0) for the storage time
    // TT ln(1 + IF / IR) = 20 ns ln(1 + 42 / 57) = 11 ns, then the depletion charge's recovery
    let (t, cols) = compare("recovery_1n4148.cir", "nl_rr4148.txt");
    for t0 in [0.501e-6, 1.501e-6] {
        let ts = time_above(&t, &cols[1], t0, 0.025);
        assert!(ts > 8e-9 && ts < 14e-9, "storage time {ts} s after {t0} s");
    }
    // the same from the DC operating point (no UIC): the charge starts at the operating point's
    let (t, cols) = compare("recovery_1n4148_op.cir", "nl_rr4148op.txt");
    // a steady start: v(a) stays at the operating point's until the first edge (a charge started
    // at 0 instead would pull it to 0.51 V in the first step and recover over ~20 ns)
    let before = t.partition_point(|&v| v < 0.5e-6);
    let drift = cols[0][..before]
        .iter()
        .fold(0.0f64, |m, &v| m.max((v - cols[0][0]).abs()));
    assert!(
        drift < 1e-6,
        "v(a) moved by {drift} V before the first edge"
    );
    let ts = time_above(&t, &cols[1], 0.501e-6, 0.025);
    assert!(
        ts > 8e-9 && ts < 14e-9,
        "storage time {ts} s after the first edge"
    );
}

#[test]
fn a_1n4148_rectifier_at_1mhz_matches_ngspice() {
    // a 1 MHz half-wave rectifier: the recovery current (TT = 20 ns) each cycle, CJO = 4 pF
    let (t, cols) = compare("rect_1meg_1n4148.cir", "nl_rect1meg.txt");
    // the recovery: i(v1) positive (a reverse diode current, 3.4 mA at its largest) after the
    // source's positive half cycles, where the static law's is below 1 uA
    let most = t
        .iter()
        .zip(&cols[2])
        .filter(|(&t, _)| t > 2e-6)
        .fold(0.0f64, |m, (_, &i)| m.max(i));
    assert!(most > 1e-3, "largest reverse current {most} A");
}

#[test]
fn a_reverse_biased_diode_is_a_varactor_like_ngspice() {
    // the depletion charge alone (CJO = 100 pF, VJ = 0.7 V, M = 0.5) charged through 10 kOhm
    let (t, cols) = compare("varactor.cir", "nl_varactor.txt");
    // a capacitance, not a static law: 100 ns after the edge the node is still far below 10 V
    let k = t.partition_point(|&v| v < 0.62e-6);
    assert!(cols[0][k] > 0.5 && cols[0][k] < 5.0, "v(k) {}", cols[0][k]);
}

#[test]
fn the_frequency_scan_sees_a_junction_s_zero_bias_capacitance() {
    // varactor.cir at node k: 10 kOhm (the source a short) // the junction's CJO = 100 pF at 0 V
    // (its conductance Is / Vt + gmin is negligible)
    let dir = crate::util::scratch("nl_scan_varactor");
    let csv = dir.join("scan.csv");
    let mut c = crate::util::emt();
    c.arg("scan")
        .arg(crate::util::repo_root().join("netlists/nonlinear/varactor.cir"))
        .args(["--port", "k", "--from", "1e3", "--to", "1e7", "-o"])
        .arg(&csv);
    let out = crate::util::run(c);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let t = crate::xval::read_table(&csv, true);
    let (mut worst, w) = (0.0f64, 2.0 * std::f64::consts::PI);
    for (f, z) in t.cols[0].iter().zip(&t.cols[1]) {
        let y = (1e-4f64.powi(2) + (w * f * 100e-12).powi(2)).sqrt();
        worst = worst.max((z * y - 1.0).abs());
    }
    assert!(worst < 1e-6, "|Z| against 10 k // 100 pF: {worst}");
}

#[test]
fn a_switch_between_grid_points_interrupts_a_charged_diode_consistently() {
    // recovery_switched.cir: a switch closing half-way between two 0.1 ns grid points reverses the
    // conducting 1N4148; the state (the junction's charge with it) is interpolated to the instant.
    // Against emt at a 5x finer step (ngspice's switch, found at its own time points, is 2.3 % RMS
    // off on i(v2) with and without the charge, so it cannot judge the interpolation)
    use crate::xval::sim_table;
    let dir = crate::util::scratch("nl_recovery_switched");
    let path = crate::util::repo_root().join("netlists/nonlinear/recovery_switched.cir");
    let coarse = sim_table(&path, &[], &dir.join("a.csv"));
    let fine = sim_table(&path, &["--dt", "2e-11"], &dir.join("b.csv"));
    for k in 1..coarse.names.len() {
        let err = rms_error(
            &coarse.cols[0],
            &coarse.cols[k],
            &fine.cols[0],
            &fine.cols[k],
        );
        eprintln!(
            "  {}: {:.3e} % RMS from emt at 0.02 ns",
            coarse.names[k],
            100.0 * err
        );
        assert!(
            err < 0.3e-2,
            "{}: {:.4} % RMS",
            coarse.names[k],
            100.0 * err
        );
    }
    // the recovery: a reverse current above the 0.13 A the static law ends with, just after closing
    let i = &coarse.cols[2];
    let most = i.iter().fold(0.0f64, |m, &v| m.max(v));
    assert!(most > 0.25, "largest i(v2) {most} A");
}

#[test]
fn the_diode_temperature_law_matches_ngspice_from_minus_40_to_125_c() {
    // netlists/spice/diode_temp_*.cir: a 1N4148 rectifier (CJO, TT, BV = 100 V), a clipper of two
    // 5.6 V zeners (TNOM = 25 C, TRS1/TRS2, TCV, TTT1, CJO, TT) and a zener clamp at TEMP + 30 K
    // (dtemp=30) at .temp -40, 27, 85 and 125 C: every node voltage and i(v1) within 0.2 % RMS of
    // ngspice 39 (measured 0.0003-0.009 %; without the law, emt at 27 C: 0.4-5.7 %)
    let mut peaks = Vec::new();
    for t in ["m40", "27", "85", "125"] {
        let et = agrees_with_ngspice(
            "spice",
            &format!("diode_temp_{t}.cir"),
            &format!("sp_dtemp_{t}.txt"),
            2e-3,
        );
        // v(mid): the clipper's zener in breakdown; v(e): the hot clamp's forward drop
        let top = |c: &[f64]| c.iter().fold(0.0f64, |m, &v| m.max(v));
        peaks.push((top(&et.cols[3]), top(&et.cols[4])));
    }
    // the law acts: BV(T) rises (TCV = -2 mV/K), the forward drop falls as the temperature rises
    // (emt: v(mid) 5.52, 5.66, 5.79, 5.88 V; v(e) 0.82, 0.73, 0.64, 0.59 V)
    assert!(
        peaks
            .windows(2)
            .all(|w| w[1].0 > w[0].0 + 0.05 && w[1].1 < w[0].1 - 0.03),
        "peaks of v(mid), v(e): {peaks:?}"
    );
}

#[test]
fn a_1n4148_s_reverse_recovery_at_125_c_and_at_minus_40_c_matches_ngspice() {
    // recovery_1n4148.cir's square wave at .temp 125 (D1) and at 125 - 165 = -40 C (D2,
    // dtemp=-165): within 1 % RMS of ngspice (measured 0.04-0.07 %; without the law 1.4-4.4 %)
    agrees_with_ngspice(
        "spice",
        "recovery_1n4148_125.cir",
        "sp_rr4148_125.txt",
        RMS_TOL,
    );
}

#[test]
fn the_sidewall_current_and_charge_match_ngspice() {
    // diode_sidewall.cir at .temp 85: D1 with JSW and its own NS, CJSW/PHP/MJSW/FCS (pj=4), D2
    // with JSW joined to IS and TLEVC = 1 (area=2 pj=2): 0.2 % RMS (measured 0.001-0.007 %;
    // without the sidewall, emt before: 5.3-38 %)
    agrees_with_ngspice("spice", "diode_sidewall.cir", "sp_sidewall.txt", 2e-3);
}

#[test]
fn the_knees_and_the_recombination_current_match_ngspice() {
    // netlists/spice/diode_knee_fwd.cir (IKF, area=2: a sine through 0.5 Ohm to 50 x IKF),
    // diode_knee_rev.cir (IKR below breakdown on a leaky junction and in a zener's breakdown),
    // diode_isr.cir (ISR/NR on a 0 - 0.62 V ramp, m=2) and diode_hi_rect_85.cir (a rectifier with
    // IKF, ISR/NR, CJO, TT, BV at .temp 85, TNOM 25): 0.1 % RMS of ngspice 39, run live (measured
    // 1e-8 to 5e-3 %; without the knees and ISR, as emt was: 0.6 to 100 %)
    for (deck, ng) in [
        ("diode_knee_fwd.cir", "sp_knee_fwd.txt"),
        ("diode_knee_rev.cir", "sp_knee_rev.txt"),
        ("diode_isr.cir", "sp_isr.txt"),
        ("diode_hi_rect_85.cir", "sp_hi_rect.txt"),
    ] {
        agrees_with_ngspice("spice", deck, ng, 1e-3);
    }
}
