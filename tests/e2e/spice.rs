//! SPICE fidelity (issue 18): valid diode networks never fail with switching chatter. The netlists
//! in `netlists/spice/` run unchanged in `ngspice -b` (sharp-knee diodes, `N=0.1`) and in `emt sim`
//! (the two-state diode with the same forward drop, `vf=78m`) at several steps, among them the
//! steps at which the event handling used to report chatter; a switch that genuinely oscillates
//! still fails, naming itself and the time. Corners of source waveforms into storage elements the
//! sources force are damped, as ngspice restarts its integration at breakpoints.

use crate::util::{emt, repo_root, require_tool, run, scratch};
use crate::xval::{read_table, rms_error, Table};
use std::path::Path;
use std::process::Command;

/// ngspice's table of `netlist` (in `netlists/spice/`), which its `.control` block writes to `ng_file`.
fn ngspice(netlist: &str, ng_file: &str) -> Table {
    require_tool(
        "ngspice",
        "install ngspice 39 (Debian/Ubuntu: `apt-get install ngspice`)",
    );
    let dir = scratch(&format!("spice_ng_{netlist}"));
    let mut ng = Command::new("ngspice");
    ng.arg("-b")
        .arg(repo_root().join("netlists/spice").join(netlist))
        .current_dir(&dir);
    let out = run(ng);
    let p = dir.join(ng_file);
    assert!(
        out.status.success() && p.exists(),
        "ngspice wrote no {ng_file}: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    read_table(&p, false)
}

/// emt's table of `netlist` run with `args`.
fn emt_sim(netlist: &Path, args: &[&str], tag: &str) -> Table {
    let dir = scratch(&format!("spice_emt_{tag}"));
    let csv = dir.join("emt.csv");
    let mut c = emt();
    c.arg("sim").arg(netlist).args(args).arg("-o").arg(&csv);
    let out = run(c);
    assert!(
        out.status.success(),
        "emt sim {} {args:?} failed: {}",
        netlist.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    read_table(&csv, true)
}

/// emt's run of `netlist` with `args` (`tag` names its scratch folder) against ngspice's table
/// `ngt`, column by column: `tol` is the RMS tolerance (relative to ngspice's RMS) per column, in
/// the columns' order; a column that ngspice writes as zero throughout must be zero in emt too.
/// Returns the failures.
fn compare_run(netlist: &str, ngt: &Table, args: &[&str], tag: &str, tol: &[f64]) -> Vec<String> {
    let path = repo_root().join("netlists/spice").join(netlist);
    let et = emt_sim(&path, args, tag);
    assert_eq!(ngt.names, et.names, "the same signals in the same order");
    let mut failures = Vec::new();
    for k in 1..et.names.len() {
        if ngt.cols[k].iter().all(|x| *x == 0.0) {
            eprintln!("  {netlist} {args:?} {:<8} zero in ngspice", et.names[k]);
            if et.cols[k].iter().any(|x| *x != 0.0) {
                failures.push(format!("{args:?} {}: not zero", et.names[k]));
            }
            continue;
        }
        let err = rms_error(&et.cols[0], &et.cols[k], &ngt.cols[0], &ngt.cols[k]);
        eprintln!(
            "  {netlist} {args:?} {:<8} RMS difference {err:.3e} of ngspice's RMS",
            et.names[k]
        );
        if err.is_nan() || err > tol[k - 1] {
            failures.push(format!("{args:?} {}: {err:.3e} RMS", et.names[k]));
        }
    }
    failures
}

/// Run `netlist` in emt at each step of `dts` and compare every column with ngspice's
/// (`compare_run`).
fn compare_at_steps(netlist: &str, ng_file: &str, dts: &[&str], tol: &[f64]) {
    let ngt = ngspice(netlist, ng_file);
    let mut failures = Vec::new();
    for dt in dts {
        let tag = format!("{netlist}_{dt}");
        failures.extend(compare_run(netlist, &ngt, &["--dt", dt], &tag, tol));
    }
    assert!(failures.is_empty(), "{netlist}: {}", failures.join(", "));
}

/// Run `netlist` in emt as written (its own `.tran`) and compare every column with ngspice's.
fn compare_as_written(netlist: &str, ng_file: &str, tol: &[f64]) {
    let ngt = ngspice(netlist, ng_file);
    let failures = compare_run(netlist, &ngt, &[], netlist, tol);
    assert!(failures.is_empty(), "{netlist}: {}", failures.join(", "));
}

// The tolerances: the voltages within 0.3 % RMS (measured 0.10-0.17 %), the source current within
// 4 % (measured 1.5-2.9 %): ngspice's exponential knee (N = 0.1) rounds the conduction pulses
// that the two-state diode starts and ends sharply (the drop moves by +-6 mV between 10 mA and 1 A).

#[test]
fn a_bridge_rectifier_with_a_capacitor_runs_at_every_step() {
    compare_at_steps(
        "bridge_cap.cir",
        "sp_bridge.txt",
        &["1u", "1.25u", "100n"],
        &[0.3e-2, 4e-2],
    );
}

#[test]
fn a_cockcroft_walton_multiplier_runs_at_every_step() {
    compare_at_steps(
        "cw_multiplier.cir",
        "sp_cw.txt",
        &["10u", "1u", "100n"],
        &[0.3e-2, 0.3e-2, 4e-2],
    );
}

// A current ramp into an inductor and a voltage ramp across a capacitor: the trapezoidal rule
// alone alternates +- after every corner of the ramps, undamped (measured without the damping at
// the corners: v(2) 283 %, i(v2) 104 % RMS); with it emt equals ngspice (0.1 %: measured v(2)
// 3e-11 %, i(v2) 0.039 %, v(4) 0.013 % at 10 us; the corners at 3.055 ms and 2.4213 ms lie off
// the 10 us grid, in the first half of their step or on its middle).
#[test]
fn source_corners_into_forced_storage_are_damped() {
    compare_at_steps(
        "forced_corners.cir",
        "forced_corners.txt",
        &["10u", "5u", "2u"],
        &[1e-3, 1e-3, 1e-3],
    );
}

// An EXP current source into an inductor (`exp_forced_corner.cir`): the corners at td1 and td2
// (off the step grid) damped as PULSE and PWL corners are, against the exact v(b) = R i + L di/dt
// on the rows more than 25 us from a corner. Measured: 2.48 V, 1.3 % of the rows' peak (191 V), at
// the automatic step (2.5 us, a 20th of tau), 9.96 V (5.2 %) at 10 us; as a behavioural source
// (before 2026-12-18 evening, no damping) 94.7 V and 178 V, the trapezoidal rule's undamped
// alternation. What remains is the
// same alternation started by the second half step's average slope (about h / (4 tau) of the
// jump), which the trapezoidal rule then keeps.
#[test]
fn exp_corners_into_an_inductor_are_damped() {
    let (td1, tau1, td2, tau2) = (0.1234e-3, 50e-6, 0.5678e-3, 50e-6);
    let exact = |t: f64| {
        let (mut i, mut di) = (0.0, 0.0);
        if t > td1 {
            i += 1.0 - (-(t - td1) / tau1).exp();
            di += (-(t - td1) / tau1).exp() / tau1;
        }
        if t > td2 {
            i -= 1.0 - (-(t - td2) / tau2).exp();
            di -= (-(t - td2) / tau2).exp() / tau2;
        }
        1e-3 * i + 10e-3 * di
    };
    let net = repo_root().join("netlists/spice/exp_forced_corner.cir");
    for (args, tol) in [(vec![], 0.02), (vec!["--dt", "10u"], 0.07)] {
        let t = emt_sim(&net, &args, &format!("exp_corner_{}", args.len()));
        let (mut worst, mut peak) = (0.0f64, 0.0f64);
        for (&tk, &v) in t.cols[0].iter().zip(&t.cols[1]) {
            peak = peak.max(exact(tk).abs());
            if (tk - td1).abs() > 25e-6 && (tk - td2).abs() > 25e-6 {
                worst = worst.max((v - exact(tk)).abs());
            }
        }
        eprintln!("  exp_forced_corner {args:?}: {worst:.3} V of the peak {peak:.1} V");
        assert!(worst < tol * peak, "{args:?}: {worst} V against {peak} V");
    }
}

// ngspice's semiconductor resistor (`R ... rmodel L= W=`, `.model rmodel R(RSH= NARROW= ...)`)
// with its model's temperature coefficients at `.temp 50`, `m=`, `scale=`, `dtemp=`, TCE and an
// infinite (open) one: the resistances are ngspice's, so the currents agree to the 12 digits
// ngspice writes (measured 7.1e-13 to 8.2e-13 of ngspice's RMS, the RC node among them, at the
// deck's TMAX = TSTEP); 1e-8 allows the two solvers' rounding and nothing more.
#[test]
fn semiconductor_resistors_are_ngspice_s() {
    // i(vr3), the open resistor, carries nothing in either
    compare_as_written("semiconductor_r.cir", "sp_semir.txt", &[1e-8; 8]);
}

// ngspice's capacitor and inductor models (`.model ... C(cap= tc1= tnom=)`, `L(ind= ...)`, the
// passives KiCad exports with temperature data), instance TC1/TC2, `temp=`, `dtemp=`, `m=`,
// `scale=` at `.temp 37`: the eight time constants are ngspice's (1.1 to 3.6 ms, from its
// waveforms); measured 6.5e-6 to 1.8e-5 of ngspice's RMS (its points onto emt's rows at the deck's
// TMAX 1 us). A model's `c=`/`l=` (ngspice's kind flag: 0 F / 0 H) is an error (unit test).
#[test]
fn capacitor_and_inductor_models_are_ngspice_s() {
    compare_as_written("cl_models.cir", "sp_clmod.txt", &[1e-4; 8]);
}

// PSpice-style `E ... VALUE={expr}` / `vol=` and `G ... VALUE={expr}` / `cur=` (as ngspice reads
// them: B sources), and unbraced B expressions with `>=`, `<=`, `!=`, `==` (the ninth held-out
// collection's ADC deck: its `V = (V(vin_adc) >= 2.5 ? 5 : 0)` was cut at the `=` of `>=`).
// Measured 4.7e-8 to 4.1e-6 of ngspice's RMS at the deck's TMAX 0.1 us.
#[test]
fn value_forms_and_unbraced_comparisons_are_ngspice_s() {
    compare_as_written("value_forms.cir", "sp_valforms.txt", &[1e-5; 8]);
}

// EXP's time constants set the automatic step (`.tran 10u 200u`, no TMAX): against ngspice at
// TMAX = 1 ns, v(a) 6.9e-6 and v(in) 5.8e-5 of ngspice's RMS (measured; the R-C's step alone, 3.3 us,
// gave v(a) 0.75 % before EXP was seen by the step choice); 1e-3 leaves the interpolation of
// ngspice's points onto emt's rows.
#[test]
fn exp_time_constants_set_the_automatic_step() {
    compare_as_written("exp_slow_rc.cir", "sp_exp_rc.txt", &[1e-3; 2]);
}

#[test]
fn a_bridge_whose_diodes_graze_zero_current_runs() {
    // ideal diodes (vf = 0, 1 MOhm off) and a floating DC side: the conduction of D1 and D4 ends at
    // the instant the capacitor's decay matches the source's slope; at a 100 ns step D1 used to
    // toggle at that instant until "switching chatter, `d1` toggled 65 times" (t = 5.9819 ms).
    // Both of its states agree with the solution within rounding there; the finer step agrees with
    // the coarser one.
    let dir = scratch("spice_graze");
    let net = dir.join("graze.cir");
    std::fs::write(
        &net,
        "bridge with ideal diodes\nV1 a 0 SIN(0 10 50)\nD1 a p DX\nD2 0 p DX\nD3 n a DX\n\
         D4 n 0 DX\nC1 p n 100u\nRl p n 100\n.model DX D(vf=0 rs=1m roff=1meg)\n\
         .tran 1u 20m 0 1u uic\n.probe v(p,n)\n.end\n",
    )
    .expect("write netlist");
    let fine = emt_sim(&net, &["--dt", "100n"], "graze_fine");
    let coarse = emt_sim(&net, &["--dt", "1u"], "graze_coarse");
    let err = rms_error(
        &fine.cols[0],
        &fine.cols[1],
        &coarse.cols[0],
        &coarse.cols[1],
    );
    eprintln!("  graze: 100 ns against 1 us: {:.4} % RMS", 100.0 * err);
    assert!(err < 1e-3, "100 ns against 1 us: {:.4} % RMS", 100.0 * err);
}

#[test]
fn a_switch_that_opens_its_own_control_is_reported() {
    // S1 closes when v(o) > 5 V, which its own closing pulls to 10 mV: no state agrees with the
    // solution, a genuine oscillation, reported with the switch's name and the time
    let dir = scratch("spice_osc");
    let net = dir.join("osc.cir");
    std::fs::write(
        &net,
        "self-opening switch\nV1 s 0 DC 10\nR1 s o 1k\nS1 o 0 o 0 smod\n\
         .model smod sw(vt=5 vh=0 ron=1 roff=1meg)\n.tran 1u 1m 0 1u uic\n.end\n",
    )
    .expect("write netlist");
    let mut c = emt();
    c.arg("sim").arg(&net).arg("-o").arg(dir.join("o.csv"));
    let out = run(c);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("switching chatter, `s1`") && err.contains("t = "),
        "{err}"
    );
}

// Switches without hysteresis whose control sits exactly on the threshold (ngspice 39's SW/CSW
// rule, `netlists/spice/sw_exact_threshold.cir`): a 0/1 control on VT = 0 opens the switch when it
// returns to 0, a control rising to exactly VT closes it, and the DC start closes a switch whose
// control is exactly VT. Measured at the deck's 0.1 us rows: v(b1) 1.0 %, v(b2) 1.8 %, v(b3) 0.65 %
// (1.6 % before the comparator's edges were placed where its inputs cross, below),
// v(b4) (with hysteresis) 0.12 %, v(bw) 0.39 % of ngspice's RMS, the rest being a row's shift at an
// edge (0.08-0.73 % at `--dt 10n`); holding the state instead, as emt did, gave 100 %, 100 %, 135 %,
// 0.12 % and 100 %.
#[test]
fn a_switch_without_hysteresis_at_its_threshold_is_ngspice_s() {
    compare_as_written(
        "sw_exact_threshold.cir",
        "sp_swexact.txt",
        &[1.5e-2, 2.7e-2, 1e-2, 2e-3, 6e-3],
    );
}

// ngspice's nonlinear capacitor (`C n+ n- c='expr of v()'`, as the eighth held-out collection's
// gyrator-capacitor transformer models saturation), solved as the B-source current C(v) dv/dt:
// measured 1.6e-5 of ngspice's RMS on each of v(a), v(b) (with m=2) and v(d) (a law of another
// node); against scipy's solution of the same ODE (rtol 1e-10) v(a) is 1.6e-5 too, ngspice 3e-7.
#[test]
fn a_capacitance_that_reads_the_circuit_is_ngspice_s_nonlinear_capacitor() {
    compare_as_written("nonlinear_cap.cir", "sp_nlcap.txt", &[3e-5; 3]);
}

// A B-source PWM comparator driving a switch (the eighth held-out collection's converters): the
// switch's events where the comparator's inputs cross along the step, not where the interpolation
// of its 0/1 output puts them (at the end of the step on VT = 0). Against the exact charge after
// ten periods of 37.5 us on: measured 1e-8 relative at the deck's 1 us, 4.7e-7 at 7 us, on VT = 0
// (v(c)) and on VT = 0.5 (v(c2)); with the output interpolated, v(c) 2.1e-2 and 0.17 (a step late at
// each turn-off, and at the turn-ons where the PULSE's restart falls just before a grid point, a
// step early), v(c2) 1.1e-2 and 1.4e-2.
#[test]
fn a_pwm_comparator_s_edges_are_where_its_inputs_cross() {
    let exact = 1.0 - (-375e-6f64 / 1.001).exp();
    let net = repo_root().join("netlists/spice/pwm_comparator_edges.cir");
    for dt in [None, Some("3u"), Some("7u")] {
        let args: Vec<&str> = dt.map(|d| vec!["--dt", d]).unwrap_or_default();
        let t = emt_sim(&net, &args, &format!("pwm_edges_{}", dt.unwrap_or("deck")));
        for (k, name) in [(1, "v(c)"), (2, "v(c2)")] {
            let v = *t.cols[k].last().expect("rows");
            let rel = (v - exact).abs() / exact;
            eprintln!(
                "  pwm_comparator_edges {dt:?}: {name} {v:.10e}, exact {exact:.10e}, {rel:.2e}"
            );
            assert!(
                rel < 1e-5,
                "{dt:?}: {name} {v:e} against {exact:e} ({rel:.2e} relative)"
            );
        }
    }
}

// A SPICE junction left behind an open switch (ROFF 1e12 ohm) beside a conducting one: the Newton
// iteration's port system has rows 12 decades apart; with unscaled pivoting the iteration cycled
// and the run failed at 150 us ("did not converge at `dblock`"). Measured against ngspice past the
// t = 0 row (emt's holds the initial conditions, ngspice's a solution with the inductor's current
// 0): 7.2e-6, 2.0e-5 and 2.6e-7 of ngspice's RMS on v(x), v(out) and v(y) (the same against
// ngspice at TMAX = 10 ns).
#[test]
fn a_junction_behind_an_open_switch_converges() {
    let netlist = "junction_behind_open_switch.cir";
    let ngt = ngspice(netlist, "sp_junction_open_sw.txt");
    let et = emt_sim(
        &repo_root().join("netlists/spice").join(netlist),
        &[],
        netlist,
    );
    assert_eq!(ngt.names, et.names, "the same signals in the same order");
    for k in 1..et.names.len() {
        let err = rms_error(
            &et.cols[0][1..],
            &et.cols[k][1..],
            &ngt.cols[0],
            &ngt.cols[k],
        );
        eprintln!(
            "  {netlist} {:<8} RMS difference {err:.3e} past t = 0",
            et.names[k]
        );
        assert!(err < 1e-4, "{}: {err:.3e} of ngspice's RMS", et.names[k]);
    }
}

// Sources on a floating neutral held by junctions only (the eighth held-out collection's broken
// 3-phase rectifier, reduced): the DC operating point's iteration stalls at 1e-8 V on 300 V, short
// of emt's own 1e-10 relative, and is accepted within SPICE's tolerances (it used to fail, "no DC
// operating point"). Measured 1.7e-6, 1.3e-6 and 1.2e-6 of ngspice's RMS on v(n), v(pa), v(fl).
#[test]
fn sources_on_a_neutral_held_by_junctions_only_have_an_operating_point() {
    compare_as_written(
        "floating_neutral_behind_junctions.cir",
        "sp_floating_neutral.txt",
        &[1e-5; 3],
    );
}
