//! `emt scan` of the DVR: one DVR phase with its filter in circuit against its exact impedance
//! (`netlists/scan/dvr_unit.cir`), a DVR case file's network in the two stated switch states (the
//! sparse LU against the dense one, the filter resonance across the DVR), the errors of the switch
//! state, and a network split at its lines started from the DC operating point against one engine.

use crate::util::{emt, repo_root, run, scratch};
use std::f64::consts::PI;
use std::path::Path;

type Z = (f64, f64);

/// The rows `freq, re, im` of a scan CSV.
fn scan_csv(p: &Path) -> Vec<(f64, Z)> {
    let text = std::fs::read_to_string(p).expect("scan csv");
    (text.lines().skip(1))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
            (v[0], (v[3], v[4]))
        })
        .collect()
}

fn scan(args: &[&str], csv: &Path) -> (bool, String) {
    let mut c = emt();
    c.arg("scan").args(args).arg("-o").arg(csv);
    let out = run(c);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

// complex arithmetic on (re, im)
fn add(a: Z, b: Z) -> Z {
    (a.0 + b.0, a.1 + b.1)
}
fn mul(a: Z, b: Z) -> Z {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}
fn inv(a: Z) -> Z {
    let d = a.0 * a.0 + a.1 * a.1;
    (a.0 / d, -a.1 / d)
}
fn norm(a: Z) -> f64 {
    a.0.hypot(a.1)
}

/// The DVR unit of `dvr_unit.cir` (dvr.cir with the thesis values) seen across its series port:
/// the filter capacitor (and the open bypass's 1 Mohm) across Rf + jwLf + the transformer, whose
/// inverter winding is shorted by the three cells (each leg a lower IGBT on, `ron` with its
/// diode's 1 Mohm, in parallel with the upper pair off, 1 Mohm each, through the shorted DC
/// source). The transformer as the scan's T model: R1 + jwL1 + (Rm || jwLm || a^2 (R2 + jwL2 +
/// Zcells)).
fn dvr_unit(f: f64) -> Z {
    let (vph, xs, a) = (11e3 / 3f64.sqrt(), 0.25e6, 6.0);
    let (xpu, rpu, mpu, w0) = (0.002, 0.001, 500.0, 2.0 * PI * 50.0);
    let (lf, rf, cf, ron, roff) = (3e-3, 1.0, 20e-6, 1e-3, 1e6);
    let (zh, zl) = (vph * vph / xs, (vph / a).powi(2) / xs);
    let w = 2.0 * PI * f;
    let leg = 1.0 / (1.0 / ron + 1.0 / roff + 2.0 / roff);
    let zcells = 3.0 * 2.0 * leg;
    let z2 = mul((a * a, 0.0), (rpu * zl + zcells, w * 0.5 * xpu * zl / w0));
    let ym = add(
        add((1.0 / (mpu * zh), 0.0), inv((0.0, w * mpu * zh / w0))),
        inv(z2),
    );
    let zser = add((rf + rpu * zh, w * (lf + 0.5 * xpu * zh / w0)), inv(ym));
    inv(add(add(inv(zser), (0.0, w * cf)), (1.0 / roff, 0.0)))
}

#[test]
fn dvr_unit_with_its_filter_in_circuit_matches_the_exact_impedance() {
    let d = scratch("scan_dvr_unit");
    let csv = d.join("unit.csv");
    let (ok, err) = scan(
        &[
            "netlists/scan/dvr_unit.cir",
            "--port",
            "pcc,load",
            "--off",
            "x1.byp",
            "--on",
            "x1.x*.q?l",
            "--from",
            "10",
            "--to",
            "5000",
            "--points",
            "400",
            "--log",
        ],
        &csv,
    );
    assert!(ok, "{err}");
    let rows = scan_csv(&csv);
    assert_eq!(rows.len(), 400);
    let mut worst = 0.0f64;
    for &(f, z) in &rows {
        let e = dvr_unit(f);
        let rel = norm(add(z, (-e.0, -e.1))) / norm(e);
        assert!(rel < 1e-6, "{f} Hz: {z:?} vs exact {e:?} ({rel:e})");
        worst = worst.max(rel);
    }
    eprintln!("DVR unit, filter in circuit: largest relative error {worst:.2e}");
    // the one resonance: the filter capacitor with Lf and the transformer's leakage referred to
    // the line side (1.027 mH), 1/(2 pi sqrt((Lf + Lleak) Cf)) = 560.80 Hz, within a grid step
    // of the reported maximum (the log grid's ratio, 1.57 %); not the 650 Hz of Lf and Cf alone
    let lleak = 0.002 * (11e3f64 / 3f64.sqrt()).powi(2) / 0.25e6 / (2.0 * PI * 50.0);
    let f0 = 1.0 / (2.0 * PI * ((3e-3 + lleak) * 20e-6).sqrt());
    assert!((f0 - 560.80).abs() < 0.01, "{f0}");
    let line = (err.lines())
        .find(|l| l.contains("maximum (parallel resonance)"))
        .unwrap_or_else(|| panic!("no resonance: {err}"));
    let fr: f64 = line.split_whitespace().next().unwrap().parse().unwrap();
    let step = 500f64.powf(1.0 / 399.0) - 1.0;
    assert!((fr / f0 - 1.0).abs() < step, "{fr} Hz vs {f0} Hz");
    assert!((fr / 649.75 - 1.0).abs() > 0.1, "{fr} Hz");
    assert!(err.contains("1 resonance(s)"), "{err}");
}

#[test]
fn dvr_case_scan_in_both_states_sparse_equals_dense() {
    let d = scratch("scan_dvr_case");
    let grid = ["--from", "10", "--to", "5000", "--points", "300", "--log"];
    for (state, port) in [
        ("idle", "pcc_a"),
        ("zero", "pcc_a"),
        ("zero", "pcc_a,load_a"),
    ] {
        let mut z = Vec::new();
        for solver in ["dense", "sparse"] {
            let csv = d.join(format!("{state}_{solver}.csv"));
            let mut args = vec!["cases/case1_sag_rl.toml", "--dvr", state, "--port", port];
            args.extend(grid);
            args.extend(["--solver", solver]);
            let (ok, err) = scan(&args, &csv);
            assert!(ok, "{err}");
            assert!(err.contains("switch state: DVR"), "{err}");
            if port.contains(',') {
                // across the DVR: the filter's parallel resonance, moved by the network around
                // it from the unit's 560.8 Hz by less than 1 %
                let line = (err.lines())
                    .find(|l| l.contains("maximum (parallel resonance)"))
                    .unwrap_or_else(|| panic!("no resonance: {err}"));
                let fr: f64 = line.split_whitespace().next().unwrap().parse().unwrap();
                assert!((fr / 560.8 - 1.0).abs() < 0.01, "{fr} Hz");
            }
            z.push(scan_csv(&csv));
        }
        let mut worst = 0.0f64;
        for (a, b) in z[0].iter().zip(&z[1]) {
            assert_eq!(a.0, b.0);
            let rel = norm(add(a.1, (-b.1 .0, -b.1 .1))) / norm(a.1);
            worst = worst.max(rel);
        }
        eprintln!("DVR case, {state} at {port}: sparse vs dense {worst:.2e}");
        assert!(
            worst <= 1e-9,
            "{state} at {port}: sparse vs dense {worst:e}"
        );
    }
}

#[test]
fn scan_switch_state_errors() {
    let d = scratch("scan_state_errors");
    let csv = d.join("x.csv");
    let grid = [
        "--port", "pcc_a", "--from", "10", "--to", "100", "--points", "3",
    ];
    let cases: &[(&[&str], &str)] = &[
        (&["cases/case1_sag_rl.toml"], "needs the DVR's switch state"),
        (
            &["netlists/dvr/system.cir", "--dvr", "zero"],
            "only for a DVR case file",
        ),
        (
            &["netlists/dvr/system.cir", "--on", "nosuch*"],
            "--on `nosuch*`: no element",
        ),
        (
            &["netlists/dvr/system.cir", "--off", "xda.lf"],
            "is not a gate switch",
        ),
        (
            &["netlists/dvr/system.cir", "--set", "dvr.lf=1m"],
            "--set: only for a DVR case",
        ),
        (
            &["cases/tank.toml", "--dvr", "idle"],
            "not study = \"tank\"",
        ),
    ];
    for (args, want) in cases {
        let mut a = args.to_vec();
        a.extend(grid);
        let mut c = emt();
        c.arg("scan").args(&a).arg("-o").arg(&csv);
        let out = run(c);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}

#[test]
fn split_network_from_the_operating_point_equals_one_engine() {
    // grid100 (tests/bench/gen_grid.py) split into 11 engines at its lines, started from the DC
    // operating point of the whole network (--init op), before its fault at 10 ms
    let d = scratch("split_op");
    let path = repo_root().join("netlists/grid/grid100.cir");
    let mut tables = Vec::new();
    for split in ["auto", "never"] {
        let csv = d.join(format!("{split}.csv"));
        let mut c = emt();
        c.args([
            "sim", "--init", "op", "--split", split, "--tstop", "4m", "--stats",
        ])
        .arg("-o")
        .arg(&csv)
        .arg(&path);
        let out = run(c);
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{err}");
        assert!(err.contains("DC operating point"), "{err}");
        assert_eq!(split == "auto", err.contains("split at lines"), "{err}");
        tables.push(crate::xval::read_table(&csv, true));
    }
    let (a, b) = (&tables[0], &tables[1]);
    assert_eq!(a.names, b.names);
    assert_eq!(a.cols[0], b.cols[0], "time columns");
    let mut worst = 0.0f64;
    for (x, y) in a.cols.iter().zip(&b.cols).skip(1) {
        let peak = y.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-30);
        for (u, v) in x.iter().zip(y) {
            worst = worst.max((u - v).abs() / peak);
        }
    }
    // the start is the operating point, not rest: the t = 0 row is not zero
    assert!(
        b.cols.iter().skip(1).any(|c| c[0].abs() > 1.0),
        "t = 0 row is zero"
    );
    eprintln!("grid100 from the operating point, 11 engines vs one: {worst:.2e} of the peaks");
    assert!(worst < 1e-12, "split vs one engine: {worst:e}");
}
