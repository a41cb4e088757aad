//! Saturable inductors (issue 18): the inrush of `netlists/saturable/inrush.cir` (a saturable
//! inductor energised at voltage zero through a resistor) against an independent ODE solution of
//! the same flux-current curve (`tests/reference/saturable_ode.py`, scipy's DOP853 segment by
//! segment with the knees as events, rtol 1e-12), without and with residual flux: the current's
//! peak in the first and in the last (tenth) cycle within 1 % (the issue's target), and the whole
//! waveform within 0.1 % of the first peak; ngspice on the same curve (a flux integrator and a `B`
//! source, `inrush_ngspice.cir`) as a second reference. Also the netlist errors of `.emt nlind`
//! and `sat=`.

use crate::util::{emt, repo_root, require_tool, run, scratch};
use crate::xval::{column, read_table, Table};
use std::process::Command;

/// The netlist's values, passed to the reference script (the netlist is the source; the test
/// checks that it still says this).
const CURVE: &str = "0.3,0.3,1,0.35,10,0.45";
const NETLIST_TABLE: &str = "table=(0.3 0.3 1.0 0.35 10 0.45)";
const VP: &str = "100";
const R: &str = "2";

/// The reference solution on the 10 us grid to 0.2 s, with residual flux `phi0`.
fn reference(phi0: f64, dir: &std::path::Path) -> Table {
    let probe = Command::new("python3")
        .args(["-c", "import numpy, scipy"])
        .output();
    let ok = probe.as_ref().map(|o| o.status.success()).unwrap_or(false);
    assert!(
        ok,
        "python3 with numpy and scipy is needed by this test: python3 -m pip install -r tests/requirements.txt"
    );
    let script = repo_root().join("tests/reference/saturable_ode.py");
    let mut c = Command::new("python3");
    c.arg(&script)
        .args(["--vp", VP, "--f", "50", "--r", R, "--curve", CURVE]);
    c.args([
        "--phi0",
        &phi0.to_string(),
        "--tstop",
        "0.2",
        "--dt",
        "1e-5",
    ]);
    let out = run(c);
    assert!(
        out.status.success(),
        "reference script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let path = dir.join("ode.csv");
    std::fs::write(&path, &out.stdout).expect("write the reference");
    read_table(&path, true)
}

/// `emt sim` of the inrush netlist with `.param phi0` set to `phi0` (a copy in `dir`).
fn simulate(phi0: f64, dir: &std::path::Path) -> Table {
    let src = repo_root().join("netlists/saturable/inrush.cir");
    let text = std::fs::read_to_string(&src).expect("read inrush.cir");
    for needle in [
        NETLIST_TABLE,
        "V1 s 0 sin(0 100 50)",
        "R1 s m 2",
        ".param phi0=0\n",
    ] {
        assert!(
            text.contains(needle),
            "inrush.cir no longer says `{needle}`"
        );
    }
    let path = dir.join("inrush.cir");
    let text = text.replace(".param phi0=0\n", &format!(".param phi0={phi0}\n"));
    std::fs::write(&path, text).expect("write the netlist");
    let csv = dir.join("emt.csv");
    let mut c = emt();
    c.arg("sim").arg(&path).arg("-o").arg(&csv);
    let out = run(c);
    assert!(
        out.status.success(),
        "emt sim failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    read_table(&csv, true)
}

/// The largest |x| at times in [t0, t1).
fn peak(t: &[f64], x: &[f64], t0: f64, t1: f64) -> f64 {
    t.iter()
        .zip(x)
        .filter(|(&t, _)| t >= t0 - 1e-12 && t < t1 - 1e-12)
        .fold(0.0, |m, (_, &v)| m.max(v.abs()))
}

fn compare(phi0: f64, name: &str) {
    let dir = scratch(name);
    let (e, r) = (simulate(phi0, &dir), reference(phi0, &dir));
    let (ie, ir) = (
        column(&e.names, "i(lsat)", "emt"),
        column(&r.names, "i", "ode"),
    );
    let (fe, fr) = (
        column(&e.names, "phi(lsat)", "emt"),
        column(&r.names, "phi", "ode"),
    );
    let (te, tr) = (&e.cols[0], &r.cols[0]);
    assert_eq!(te.len(), tr.len(), "the same grid");
    let mut first = 0.0;
    for (c0, c1) in [(0.0, 0.02), (0.18, 0.2)] {
        let pe = peak(te, &e.cols[ie], c0, c1);
        let pr = peak(tr, &r.cols[ir], c0, c1);
        let err = (pe - pr) / pr;
        eprintln!(
            "  phi0 = {phi0}: cycle [{c0}, {c1}) s: peak {pe:.6} A, ODE {pr:.6} A, {:.2e} %",
            100.0 * err
        );
        assert!(err.abs() < 0.01, "peak {pe} A against {pr} A");
        if c0 == 0.0 {
            first = pr;
        }
    }
    assert!(
        first > 10.0,
        "the first cycle must saturate deeply: {first} A"
    );
    let mut worst: f64 = 0.0;
    for k in 0..te.len() {
        assert!((te[k] - tr[k]).abs() < 1e-9);
        worst = worst.max((e.cols[ie][k] - r.cols[ir][k]).abs());
        assert!((e.cols[fe][0] - phi0).abs() < 1e-12 && (r.cols[fr][0] - phi0).abs() < 1e-12);
    }
    eprintln!(
        "  phi0 = {phi0}: worst |i - i_ode| {worst:.3e} A ({:.2e} of the first peak)",
        worst / first
    );
    assert!(worst < 1e-3 * first, "worst deviation {worst} A");
}

#[test]
fn inrush_matches_the_ode_solution() {
    compare(0.0, "saturable_inrush");
}

#[test]
fn inrush_with_residual_flux_matches_the_ode_solution() {
    compare(0.2, "saturable_inrush_residual");
}

#[test]
fn ngspice_with_the_curve_as_a_b_source_agrees() {
    require_tool(
        "ngspice",
        "install ngspice 39 (Debian/Ubuntu: `apt-get install ngspice`)",
    );
    let dir = scratch("saturable_ngspice");
    let path = repo_root().join("netlists/saturable/inrush_ngspice.cir");
    let mut ng = Command::new("ngspice");
    ng.arg("-b").arg(&path).current_dir(&dir);
    let out = run(ng);
    let ng_path = dir.join("ng_inrush.txt");
    assert!(
        out.status.success() && ng_path.exists(),
        "ngspice failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let n = read_table(&ng_path, false);
    let e = simulate(0.0, &dir);
    let (ie, i_ng) = (
        column(&e.names, "i(lsat)", "emt"),
        column(&n.names, "i(v1)", "ngspice"),
    );
    // the source current is minus the inductor's
    let ing: Vec<f64> = n.cols[i_ng].iter().map(|x| -x).collect();
    for (c0, c1) in [(0.0, 0.02), (0.18, 0.2)] {
        let pe = peak(&e.cols[0], &e.cols[ie], c0, c1);
        let pn = peak(&n.cols[0], &ing, c0, c1);
        let err = (pe - pn) / pn;
        eprintln!(
            "  cycle [{c0}, {c1}) s: emt {pe:.6} A, ngspice {pn:.6} A, {:.2e} %",
            100.0 * err
        );
        assert!(err.abs() < 0.01, "peak {pe} A against ngspice {pn} A");
    }
}

/// `emt sim` of `text` (as a file in a scratch folder): its exit code and standard error.
fn sim_text(name: &str, text: &str) -> (Option<i32>, String) {
    let dir = scratch(name);
    let path = dir.join("bad.cir");
    std::fs::write(&path, text).expect("write");
    let mut c = emt();
    c.arg("sim").arg(&path).arg("-o").arg(dir.join("out.csv"));
    let out = run(c);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn bad_curves_and_probes_are_errors_with_positions() {
    let head = "* bad\nV1 s 0 sin(0 100 50)\nR1 s m 2\n";
    let cases = [
        (
            ".emt nlind LX m 0 table=(1 1 0.5 1.2)\n",
            "`lx`: flux-current curve: not monotone",
        ),
        (".emt nlind LX m 0 table=(1 1 2 1)\n", "zero slope"),
        (".emt nlind LX m 0 table=(0 0)\n", "at least 2 points"),
        (
            ".emt nlind LX m 0 table=(1 1 2)\n",
            "needs (current flux) pairs",
        ),
        (".emt nlind LX m 0 table=(1 1\n", "is not closed by `)`"),
        (
            ".emt nlind LX m 0\n",
            "needs `table=(i1 flux1 i2 flux2 ...)`",
        ),
        (
            ".emt xfmr T1 m 0 b 0 v=100,100 l=1m,1m phi0=0.1\nRB b 0 1\n",
            "`phi0=` of `t1` needs a saturation curve",
        ),
        (
            ".emt xfmr T1 m 0 b 0 v=100,100 l=0,1m sat=(1 1 2 1.1)\nRB b 0 1\n",
            "needs a series resistance or leakage inductance on winding 1",
        ),
    ];
    for (k, (line, msg)) in cases.iter().enumerate() {
        let text = format!("{head}{line}.tran 10u 1m uic\n.end\n");
        let (code, err) = sim_text(&format!("saturable_bad_{k}"), &text);
        eprintln!("  {}: {}", line.trim(), err.lines().next().unwrap_or(""));
        assert_eq!(code, Some(2), "{line}: {err}");
        assert!(err.contains(msg), "{line}: expected `{msg}` in {err}");
        assert!(err.contains("bad.cir:4:"), "{line}: no position in {err}");
    }
    // a flux probe of something else
    let text = format!("{head}.tran 10u 1m uic\n.probe phi(r1)\n.end\n");
    let (code, err) = sim_text("saturable_bad_probe", &text);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("not a saturable inductor"), "{err}");
}

#[test]
fn the_t2_energisation_study_runs_and_shows_an_inrush() {
    // netlists/studies/t2_inrush.cir for 0.2 s (docs/inrush.md has the 2 s study): the residual
    // flux at t = 0, a unipolar inrush in phase a (its positive peaks far above its negative
    // ones), and a PCC sag in phase a that recovers
    let dir = scratch("saturable_t2_study");
    let csv = dir.join("t2.csv");
    let mut c = emt();
    c.arg("sim")
        .arg(repo_root().join("netlists/studies/t2_inrush.cir"))
        .args(["--tstop", "0.2", "-o"])
        .arg(&csv);
    for p in ["i(xl1.ra)", "v(pcc_a)", "phi(t2.a.sat)"] {
        c.args(["--probe", p]);
    }
    let out = run(c);
    assert!(
        out.status.success(),
        "emt sim failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let tb = read_table(&csv, true);
    let (t, ia, va, fa) = (&tb.cols[0], &tb.cols[1], &tb.cols[2], &tb.cols[3]);
    let fb = 2f64.sqrt() * 115e3 / (2.0 * std::f64::consts::PI * 50.0);
    assert!(
        (fa[0] / fb - 0.8).abs() < 1e-12,
        "residual flux {} pu",
        fa[0] / fb
    );
    let ipu = 2f64.sqrt() * 15e6 / (3f64.sqrt() * 115e3);
    let first = |s: f64| {
        ia.iter()
            .zip(t)
            .filter(|(_, &t)| t < 0.02)
            .fold(0.0f64, |m, (&i, _)| m.max(s * i))
    };
    let (pos, neg) = (first(1.0) / ipu, first(-1.0) / ipu);
    eprintln!("  T2 inrush, phase a, first cycle: +{pos:.3} pu, -{neg:.3} pu");
    assert!(pos > 2.0 && pos > 5.0 * neg, "+{pos} / -{neg} pu");
    let rms = |t0: f64| {
        let v: Vec<f64> = va
            .iter()
            .zip(t)
            .filter(|(_, &t)| t >= t0 && t < t0 + 0.02)
            .map(|(v, _)| *v)
            .collect();
        (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt() / (11e3 / 3f64.sqrt())
    };
    let (v0, v1) = (rms(0.0), rms(0.18));
    eprintln!("  PCC phase a one-cycle RMS: {v0:.4} pu (first cycle), {v1:.4} pu (at 0.18 s)");
    assert!(v0 < 0.9 && v1 > v0 + 0.05, "{v0} -> {v1}");
}
