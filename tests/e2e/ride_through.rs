//! The DVR's ride-through at fault clearing (issue 21): the release on the measured recovery
//! (`detector.release_step_pu`) measured on a short case-1 run, against the same run without it.

use crate::util::{emt, run, scratch};
use serde_json::Value;

/// Case 1 shortened (a 0.1-0.3 s sag, 0.35 s at the case's 1 us step, a 2-cycle THD window), with
/// `detector.release_step_pu` set to `step` (`None`: the default); the parsed `summary.json`.
fn short_case1(step: Option<&str>) -> Value {
    let out = scratch(&format!("ride_through_{}", step.unwrap_or("default")));
    let mut c = emt();
    c.args(["run", "cases/case1_sag_rl.toml", "-o"]).arg(&out);
    let mut sets = vec![
        "sim.t_stop=0.35".to_string(),
        "fault.start=0.1".into(),
        "fault.end=0.3".into(),
        "thd.start=0.2".into(),
        "thd.cycles=2".into(),
    ];
    sets.extend(step.map(|s| format!("detector.release_step_pu={s}")));
    for s in &sets {
        c.args(["--set", s]);
    }
    let o = run(c);
    assert!(
        o.status.success(),
        "emt run (release_step_pu={step:?}) failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(out.join("case1_sag_rl/summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The largest load space-vector magnitude (pu, every network step) of the excursions above
/// 1.1 pu that start at or after `from` s, from the summary's ITIC events.
fn swell_peak_after(s: &Value, from: f64) -> f64 {
    s["itic_events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["signal"] == "sv" && e["kind"] == "swell")
        .filter(|e| e["start_s"].as_f64().unwrap() >= from)
        .map(|e| e["extreme_pu"].as_f64().unwrap())
        .fold(0.0, f64::max)
}

#[test]
fn the_release_on_the_pcc_step_keeps_the_clearing_swell_below_1_25_pu() {
    // the poles open at their current zeros from 0.3 s; the swell excursions of the clearing start
    // there (the last one ends within a few ms)
    let clearing = 0.3;
    // off, and the default (0.3 since issue 21); measured 2026-12-17: 1.315 and 1.168 pu
    let off = short_case1(Some("0"));
    let on = short_case1(None);
    let (p_off, p_on) = (
        swell_peak_after(&off, clearing),
        swell_peak_after(&on, clearing),
    );
    // without the release the later poles add their recovery to an injection that is still full
    assert!(
        p_off > 1.25,
        "without the release: clearing peak {p_off} pu"
    );
    // with it the first pole's step releases the DVR before the later poles open
    assert!(
        p_on > 1.0 && p_on <= 1.25,
        "with the release: clearing peak {p_on} pu (without: {p_off} pu)"
    );
    // the sag itself is compensated as before: the same THD window's load voltage and criteria
    for s in [&off, &on] {
        assert_eq!(s["passed"], Value::Bool(true), "{s}");
        let v = s["load_voltage_pu"].as_f64().unwrap();
        assert!((v - 1.0).abs() < 0.01, "load voltage {v} pu");
    }
    assert_eq!(off["thd_percent"], on["thd_percent"]);
}
