//! `.meas tran` against ngspice (issue 23): `netlists/meas/rlc_meas.cir`, a plain-SPICE series RLC
//! circuit driven by an offset sine, runs unchanged in `ngspice -b` (which prints the results on
//! standard output) and in `emt sim --meas-out`; every value must agree within 0.5 % and every
//! crossing time within 2 us. The measurement that can never be evaluated (`never`) fails in both:
//! emt names it on standard error, exits 0 and writes `null` for it.

use crate::util::{emt, repo_root, require_tool, run, scratch};
use std::collections::HashMap;
use std::process::Command;

const REL_TOL: f64 = 0.5e-2;
const TIME_TOL: f64 = 2e-6;
/// The results that are times (or time differences), s.
const TIMES: &[&str] = &["tw", "tf", "tl", "tdel", "tat"];

/// ngspice's results: lines `name = value [at= ...]` after "Measurements for Transient Analysis".
fn ngspice_results(stdout: &str) -> HashMap<String, f64> {
    let mut out = HashMap::new();
    let mut on = false;
    for l in stdout.lines() {
        if l.contains("Measurements for Transient Analysis") {
            on = true;
            continue;
        }
        let Some((name, rest)) = l.split_once('=') else {
            continue;
        };
        let name = name.trim();
        // result names are lower-cased; the statistics after them ("Stack = 0 bytes") are not
        let result_name = name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
        if !on || name.is_empty() || !result_name {
            continue;
        }
        if let Some(v) = rest.split_whitespace().next().and_then(|v| v.parse().ok()) {
            out.insert(name.to_string(), v);
        }
    }
    out
}

#[test]
fn rlc_measurements_agree_with_ngspice() {
    require_tool(
        "ngspice",
        "install ngspice 39 (Debian/Ubuntu: `apt-get install ngspice`)",
    );
    let dir = scratch("meas_rlc");
    let path = repo_root().join("netlists/meas/rlc_meas.cir");
    let mut ng = Command::new("ngspice");
    ng.arg("-b")
        .arg(&path)
        .env("NGSPICE_MEAS_PRECISION", "10")
        .current_dir(&dir);
    let out = run(ng);
    let ng_text = String::from_utf8_lossy(&out.stdout).to_string();
    let ngr = ngspice_results(&ng_text);
    assert!(ngr.len() >= 14, "ngspice printed {ngr:?}:\n{ng_text}");

    let json = dir.join("meas.json");
    let mut c = emt();
    c.arg("sim")
        .arg(&path)
        .arg("-o")
        .arg(dir.join("emt.csv"))
        .arg("--meas-out")
        .arg(&json);
    let out = run(c);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "emt sim failed: {stderr}");
    let er: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();

    assert_eq!(er["never"], serde_json::Value::Null);
    assert!(!ngr.contains_key("never"), "ngspice evaluated `never`");
    assert!(
        stderr.contains("never                = failed: ")
            && stderr.contains("rlc_meas.cir:22:1: v(out) has no crossing 1 of 1000"),
        "{stderr}"
    );
    let mut failures = Vec::new();
    for (name, ng) in &ngr {
        let e = er
            .get(name)
            .and_then(serde_json::Value::as_f64)
            .unwrap_or_else(|| panic!("emt has no value for `{name}`: {er:?}"));
        assert!(
            stderr.contains(&format!("{name:<20} = {e:.9e}")),
            "`{name}` not printed: {stderr}"
        );
        let (err, bad) = if TIMES.contains(&name.as_str()) {
            ((e - ng).abs(), (e - ng).abs() > TIME_TOL)
        } else {
            let r = (e - ng).abs() / ng.abs();
            (r, r > REL_TOL)
        };
        eprintln!("  {name:<6} emt {e:<24e} ngspice {ng:<24e} difference {err:.3e}");
        if bad || err.is_nan() {
            failures.push(format!("{name}: emt {e}, ngspice {ng}"));
        }
    }
    assert_eq!(er.len(), ngr.len() + 1, "emt {er:?}, ngspice {ngr:?}");
    assert!(failures.is_empty(), "{}", failures.join("; "));
}
