//! `sim.init = "steady"` in a DVR case (issue 19): case 1 started in the periodic steady state with
//! the DVR idle and every time moved 0.25 s earlier (fault at 0.05 s, 0.85 s simulated instead of
//! 1.1 s) gives the sag results of the thesis's run (0.3 s start-up from rest): THD within 1e-3
//! percentage points, load and PCC voltage within 1e-5 pu, the same response time (0.01 ms). A
//! start that is neither `rest` nor `steady` is bad input (exit 2).

use crate::util::{emt, repo_root, run, scratch};
use serde_json::Value;

fn summary(tag: &str, sets: &[&str]) -> Value {
    let dir = scratch(&format!("case_init_{tag}"));
    let mut c = emt();
    c.current_dir(repo_root())
        .args(["run", "cases/case1_sag_rl.toml", "-o"])
        .arg(&dir);
    for s in sets {
        c.args(["--set", s]);
    }
    let out = run(c);
    assert!(
        out.status.success(),
        "{tag}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join("case1_sag_rl/summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn a_steady_start_gives_the_sag_results_with_a_quarter_second_less() {
    let base = summary("rest", &[]);
    let shifted = summary(
        "steady",
        &[
            "sim.init=steady",
            "fault.start=0.05",
            "fault.end=0.55",
            "thd.start=0.09",
            "sim.t_stop=0.85",
        ],
    );
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k}: {v}"));
    for (k, tol) in [
        ("thd_percent", 1e-3),
        ("load_voltage_pu", 1e-5),
        ("pcc_voltage_pu", 1e-5),
        ("response_time_ms", 1e-2),
    ] {
        let (a, b) = (f(&base, k), f(&shifted, k));
        eprintln!("  {k}: rest, fault at 0.3 s {a}; steady, fault at 0.05 s {b}");
        assert!((a - b).abs() <= tol, "{k}: {a} vs {b}");
    }
    assert_eq!(f(&shifted, "steps"), 850_000.0);
}

#[test]
fn an_unknown_case_start_is_bad_input() {
    let mut c = emt();
    c.current_dir(repo_root()).args([
        "run",
        "cases/case1_sag_rl.toml",
        "--set",
        "sim.init=op",
        "-o",
    ]);
    c.arg(scratch("case_init_bad"));
    let out = run(c);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("sim.init"), "{err}");
}
