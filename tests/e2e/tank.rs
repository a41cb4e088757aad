//! End-to-end tests of the conical-tank study: `emt run cases/tank.toml` on the FOPDT and the nonlinear
//! plant, the summary's fields, the valve constraint of the MPC, the figures, and bad input.

use crate::util::{emt, run, scratch};
use serde_json::Value;
use std::path::Path;

const FIELDS: [&str; 9] = [
    "steady_state",
    "offset",
    "rise_time_s",
    "settling_time_s",
    "iae",
    "ise",
    "itae",
    "u_min",
    "u_max",
];

fn run_case(name: &str, sets: &[&str]) -> (Value, String, std::path::PathBuf) {
    let out = scratch(name);
    let mut c = emt();
    c.args(["run", "cases/tank.toml", "-o"]).arg(&out);
    for s in sets {
        c.args(["--set", s]);
    }
    let o = run(c);
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "emt run failed: {}\n{stdout}",
        String::from_utf8_lossy(&o.stderr)
    );
    let dir = out.join("tank");
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    (
        serde_json::from_str(&text).expect("summary.json is JSON"),
        stdout,
        dir,
    )
}

fn assert_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.len() > 10_000,
        "{} is only {} bytes",
        path.display(),
        bytes.len()
    );
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
}

fn check_summary(s: &Value, plant: &str) {
    assert_eq!(s["plant"], plant);
    for c in ["pid", "imc_pid", "mpc"] {
        let m = &s["controllers"][c];
        for f in FIELDS {
            assert!(
                m[f].is_number(),
                "controllers.{c}.{f} missing or not a number: {m}"
            );
        }
        // every controller has integral action: the level reaches the 20 cm set point
        let ss = m["steady_state"].as_f64().unwrap();
        assert!((ss - 20.0).abs() < 0.05, "{plant} {c}: steady state {ss}");
        assert!(m["iae"].as_f64().unwrap() > 0.0);
    }
    let mpc = &s["controllers"]["mpc"];
    let (lo, hi) = (
        mpc["u_min"].as_f64().unwrap(),
        mpc["u_max"].as_f64().unwrap(),
    );
    assert!(
        lo >= 25.0 - 1e-9 && hi <= 75.0 + 1e-9,
        "{plant}: MPC valve {lo}..{hi} % outside 25..75 %"
    );
    assert!(
        hi > 75.0 - 1e-6,
        "{plant}: the valve bound should be reached during the step (max {hi} %)"
    );
}

#[test]
fn tank_case_on_the_fopdt_plant_writes_table_summary_and_figures() {
    let (s, stdout, dir) = run_case("tank_fopdt", &[]);
    check_summary(&s, "fopdt");
    // the printed table carries the source's figures beside ours
    for needle in [
        "Table 4.1",
        "PID",
        "IMC-PID",
        "MPC",
        "(18.7)",
        "(19.2)",
        "(19.9)",
        "(805)",
        "(11.213)",
    ] {
        assert!(stdout.contains(needle), "table lacks `{needle}`:\n{stdout}");
    }
    assert_png(&dir.join("levels.png"));
    assert_png(&dir.join("valves.png"));
    // the trace file: the MPC valve column honours the bounds at every second
    let csv = std::fs::read_to_string(dir.join("traces.csv")).unwrap();
    let mut rows = 0;
    for line in csv
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("t_s"))
    {
        let v: f64 = line.split(',').nth(7).unwrap().parse().unwrap();
        assert!(
            (25.0 - 1e-9..=75.0 + 1e-9).contains(&v),
            "MPC valve {v} % in {line}"
        );
        rows += 1;
    }
    assert_eq!(rows, 1501);
    // IMC-PID design reproduced from lambda = 32 s
    let kc = s["designs"]["imc_pid"]["kc"].as_f64().unwrap();
    assert!((kc - 0.9658).abs() < 1e-4, "Kc {kc}");
}

#[test]
fn tank_case_runs_on_the_nonlinear_plant() {
    let (s, _, dir) = run_case("tank_nonlinear", &["plant=nonlinear"]);
    check_summary(&s, "nonlinear");
    let h0 = s["initial_level_cm"].as_f64().unwrap();
    assert!(
        (h0 - 16.0).abs() < 0.01,
        "nonlinear plant starts at {h0} cm"
    );
    assert_png(&dir.join("levels.png"));
}

#[test]
fn tank_case_bad_input_exits_2_with_the_key() {
    let out = scratch("tank_bad");
    let mut c = emt();
    c.args(["run", "cases/tank.toml", "-o"])
        .arg(&out)
        .args(["--set", "plant=pump"]);
    let o = run(c);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("plant=pump"), "{err}");

    let mut c = emt();
    c.args(["run", "cases/tank.toml", "-o"])
        .arg(&out)
        .args(["--set", "mpc.control_horizon=40"]);
    let o = run(c);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("control_horizon"), "{err}");

    let bad = out.join("bad.toml");
    std::fs::write(&bad, "study = \"tank\"\n[mpc]\nts_s = 10.0\nhorizon = 30\n").unwrap();
    let mut c = emt();
    c.arg("run").arg(&bad).arg("-o").arg(&out);
    let o = run(c);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("bad.toml:4:1") && err.contains("horizon"),
        "{err}"
    );
}

fn require_python_module(m: &str) {
    crate::util::require_tool("python3", "install Python 3");
    let ok = std::process::Command::new("python3")
        .args(["-c", &format!("import {m}")])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    assert!(
        ok,
        "python3 module `{m}` is needed: python3 -m pip install -r tests/requirements.txt"
    );
}

/// The MPC closed loop against the independent python reference (scipy DARE, simulated prediction,
/// BVLS on the input levels) on the two linear plants: the valve at every MPC sample to 1e-6 %.
#[test]
fn tank_mpc_closed_loop_matches_the_python_reference() {
    require_python_module("numpy");
    require_python_module("scipy");
    for plant in ["state_space", "fopdt"] {
        let (_, _, dir) = run_case(&format!("tank_ref_{plant}"), &[&format!("plant={plant}")]);
        let csv = std::fs::read_to_string(dir.join("traces.csv")).unwrap();
        let ours: Vec<(f64, f64)> = csv
            .lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("t_s"))
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[0].parse().unwrap(), f[7].parse().unwrap())
            })
            .collect();
        let mut c = std::process::Command::new("python3");
        c.current_dir(crate::util::repo_root()).args([
            "tests/reference/tank_mpc_reference.py",
            "--plant",
            plant,
        ]);
        let o = run(c);
        assert!(
            o.status.success(),
            "reference script failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        let mut n = 0;
        let mut worst: f64 = 0.0;
        for line in text.lines() {
            let mut it = line.split_whitespace();
            let t: f64 = it.next().unwrap().parse().unwrap();
            let v: f64 = it.next().unwrap().parse().unwrap();
            let (_, ov) = ours
                .iter()
                .find(|(ot, _)| (ot - t).abs() < 1e-9)
                .expect("sample time in traces.csv");
            worst = worst.max((ov - v).abs());
            n += 1;
        }
        assert_eq!(n, 151, "{plant}: reference samples");
        assert!(
            worst < 1e-6,
            "{plant}: MPC valve differs from the python reference by {worst} %"
        );
    }
}
