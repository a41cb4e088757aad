//! The DC operating-point start of a `.tran` without `UIC` against ngspice: the netlists in
//! `netlists/dcop/` (an RC with a DC source and a step, an RLC with a DC bias, a diode-resistor
//! bias, coupled inductors with DC, a half-wave rectifier and a diode bridge started at the crest
//! of their source) run unchanged in `ngspice -b` and in `emt sim` (default `--init auto`: the DC
//! operating point); the t = 0 row and the whole waveform of every signal must agree within
//! 0.1 % (the row: of the signal's RMS; the waveform: RMS of the difference over ngspice's RMS).
//! The same netlist from rest (`--init rest`, today's start) must not: the check can fail.

use crate::util::{emt, repo_root, run, scratch};
use crate::xval::{rms_error, run_both_in, sim_table};

const TOL: f64 = 1e-3;

/// Compare `netlist` with ngspice; returns the worst t = 0 difference of a rest start (relative
/// to each signal's RMS), for the caller to require that the operating point mattered.
fn compare(netlist: &str, ng_file: &str) -> f64 {
    let (ngt, et) = run_both_in("dcop", ng_file, netlist, ng_file);
    assert_eq!(ngt.names, et.names, "the same signals in the same order");
    let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    let mut failures = Vec::new();
    for k in 1..et.names.len() {
        let err = rms_error(&et.cols[0], &et.cols[k], &ngt.cols[0], &ngt.cols[k]);
        let scale = rms(&ngt.cols[k]);
        let row0 = (et.cols[k][0] - ngt.cols[k][0]).abs() / scale;
        eprintln!(
            "  {netlist} {:<10} t = 0: emt {:.9e} ngspice {:.9e} ({:.2e} of RMS); waveform RMS \
             difference {:.3e} %",
            et.names[k],
            et.cols[k][0],
            ngt.cols[k][0],
            row0,
            100.0 * err
        );
        if err.is_nan() || err > TOL || row0.is_nan() || row0 > TOL {
            failures.push(format!(
                "{}: t = 0 {row0:.2e}, waveform {:.4} % RMS",
                et.names[k],
                100.0 * err
            ));
        }
    }
    assert!(failures.is_empty(), "{netlist}: {}", failures.join(", "));
    // the rest start of the same netlist
    let dir = scratch(&format!("dcop_rest_{ng_file}"));
    let path = repo_root().join("netlists/dcop").join(netlist);
    let rt = sim_table(&path, &["--init", "rest"], &dir.join("rest.csv"));
    (1..rt.names.len())
        .map(|k| (rt.cols[k][0] - ngt.cols[k][0]).abs() / rms(&ngt.cols[k]))
        .fold(0.0, f64::max)
}

#[test]
fn rc_with_a_dc_source_and_a_step_starts_at_its_operating_point() {
    assert!(compare("rc_step.cir", "dc_rc.txt") > 0.1);
}

#[test]
fn rlc_with_a_dc_bias_starts_at_its_operating_point() {
    assert!(compare("rlc_bias.cir", "dc_rlc.txt") > 0.1);
}

#[test]
fn diode_resistor_bias_point_matches_ngspice() {
    assert!(compare("diode_bias.cir", "dc_diode.txt") > 0.1);
}

#[test]
fn coupled_inductors_with_dc_start_with_their_windings_shorted() {
    assert!(compare("transformer_dc.cir", "dc_xfmr.txt") > 0.1);
}

#[test]
fn half_wave_rectifier_started_at_the_crest_matches_ngspice() {
    assert!(compare("rectifier.cir", "dc_rect.txt") > 0.1);
}

#[test]
fn diode_bridge_started_at_the_crest_matches_ngspice() {
    assert!(compare("bridge.cir", "dc_bridge.txt") > 0.1);
}

#[test]
fn init_op_on_a_uic_netlist_and_a_bad_init_value() {
    // `--init op` overrides UIC; an unknown start is a usage error (exit 2)
    let path = repo_root().join("netlists/nonlinear/halfwave.cir");
    let mut c = emt();
    c.arg("sim")
        .arg(&path)
        .args(["--init", "op", "--tstop", "1m", "-o", "-"]);
    let out = run(c);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("DC operating point (--init op"), "{err}");
    let mut c = emt();
    c.arg("sim").arg(&path).args(["--init", "dc"]);
    let out = run(c);
    assert_eq!(out.status.code(), Some(2));
}

// A loop of a sine source (0 V at t = 0) and an inductor, which was "the DC matrix is singular"
// (the ninth held-out collection's half-wave rectifier): the loop's current 0, as ngspice's
// transient-op fallback gives. Its start equals the rest start (the source is 0 at t = 0), so only
// the agreement is checked here; measured in the test's output.
/// `netlist` against ngspice, every signal's waveform within `TOL` (no rest-start check: these
/// start where a rest start does); returns emt's table.
fn waveforms_agree(netlist: &str, ng_file: &str) -> crate::xval::Table {
    let (ngt, et) = run_both_in("dcop", ng_file, netlist, ng_file);
    assert_eq!(ngt.names, et.names);
    for k in 1..et.names.len() {
        let err = rms_error(&et.cols[0], &et.cols[k], &ngt.cols[0], &ngt.cols[k]);
        eprintln!(
            "  {netlist} {:<8} t = 0: emt {:e} ngspice {:e}; {:.3e} % RMS",
            et.names[k],
            et.cols[k][0],
            ngt.cols[k][0],
            100.0 * err
        );
        assert!(err < TOL, "{netlist} {}: {err:e}", et.names[k]);
    }
    et
}

#[test]
fn a_source_inductor_loop_starts_with_the_loop_at_zero_as_ngspice() {
    waveforms_agree("source_inductor_loop.cir", "dc_vloop.txt");
    // a loop whose voltages do not agree (1 V across an inductor) stays an error
    let dir = scratch("dcop_loop_bad");
    let path = dir.join("bad.cir");
    std::fs::write(
        &path,
        "t\nV1 a 0 DC 1\nL1 a 0 1m\nR1 a 0 1\n.tran 1u 1m\n.end\n",
    )
    .unwrap();
    let mut c = emt();
    c.arg("sim").arg(&path).arg("-o").arg(dir.join("x.csv"));
    let out = run(c);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("the DC matrix is singular"), "{err}");
}

// A B-source latch whose linearisation at t = 0 is singular (the ninth collection's 555 timer
// model, "the DC matrix is singular" before): the iterate solved with gmin from every node, the
// point checked not to depend on it; the latch starts reset as in ngspice, sets at 1 ms and holds.
// Measured: t = 0 rows 0 in both, waveforms 1.7e-2 % (v(set)) and 5.7e-3 % (v(q)) RMS.
#[test]
fn a_b_source_latch_starts_reset_as_ngspice() {
    let et = waveforms_agree("b_latch.cir", "dc_latch.txt");
    for (k, name) in et.names.iter().enumerate().skip(1) {
        assert_eq!(
            et.cols[k][0], 0.0,
            "{name} at t = 0: the latch starts reset"
        );
    }
}

// `.ic` without UIC on a node an inductor shorts to ground (the ninth collection's LC switch,
// "the DC matrix is singular" before): ngspice's `ZeroNoncurRow` rule.
#[test]
fn an_ic_node_shorted_by_an_inductor_is_held_as_ngspice_holds_it() {
    assert!(compare("ic_inductor.cir", "dc_icl.txt") > 0.1);
}

#[test]
fn ic_without_uic_holds_the_node_during_the_operating_point() {
    assert!(compare("ic_hold.cir", "dc_ic.txt") > 0.1);
}
