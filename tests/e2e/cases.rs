//! The thesis's four DVR case studies (`cases/case*.toml`) run end to end in the release build: every
//! acceptance criterion is re-checked here from `summary.json` against the case file's limits, the
//! output files are checked, and bad case input must give exit code 2 with a position.
//!
//! Determinism as a tested contract: each case's `summary.json` `waveform_hash` (FNV-1a 64 of the
//! `f64::to_bits` of every written waveform sample) must equal the golden value below, under the
//! default rayon thread count and (case 3) under one thread; case 1's hash is recomputed here from
//! `waveforms.csv`. To regenerate after an intended change of the numerics:
//! `EMT_BLESS=1 cargo test -p emt-cli --release --test e2e cases -- --nocapture` prints the new values
//! (and skips only the golden comparison); paste them below and say why in the commit.

use crate::util::{emt, fnv1a, repo_root, run, scratch, FNV_OFFSET};
use serde_json::Value;
use std::path::Path;

/// (case, `waveform_hash` of `emt run cases/<case>.toml`). Generated with `EMT_BLESS=1` on 2026-12-13
/// (x86_64 Linux, release build, main at 92398b7: the DVR controller's fixed 10 us sample period with
/// continuous-time PWM references (8f4e078), which changes every DVR waveform, and emt-core's
/// supernode elimination of the cells' floating DC sources (92398b7), which changes the last bits).
/// Regenerated 2026-12-17 on branch dvr (issue 21): the delta scheme's PCC feed-forward and outer
/// magnitude loop change every DVR case's controller and so its waveforms (taken from the IMC runs of
/// the default `emt` job, which are `emt run cases/<case>.toml`).
/// Regenerated 2026-12-17 on branch dvr4 (issue 21) with `EMT_BLESS=1`: `detector.release_step_pu`
/// is 0.3 by default (was 0, off), which changes every case's waveforms from the first breaker pole
/// opening at the fault's end (nothing before it); each new value equals the hash of the old binary
/// run with `--set detector.release_step_pu=0.3` (was 0x1bb7f59b787eda0b, 0x3a1579e16faf2d4f,
/// 0x54d3bf845921976d, 0x511b9bea3a32caf8).
const GOLDEN: &[(&str, &str)] = &[
    ("case1_sag_rl", "0x3c768d95b4f2951b"),
    ("case2_sag_rectifier", "0x745d407983afa4d6"),
    ("case3_interruption_rl", "0x4ce6ef29ef59a9d9"),
    ("case4_interruption_rectifier", "0x02b8288d9e94abe3"),
];

/// The summary's waveform hash against the golden table (printed instead under `EMT_BLESS`).
fn assert_golden_hash(case: &str, s: &Value) {
    let h = s["waveform_hash"]
        .as_str()
        .expect("waveform_hash is a string");
    if std::env::var_os("EMT_BLESS").is_some() {
        eprintln!("EMT_BLESS: (\"{case}\", \"{h}\"),");
        return;
    }
    let g = GOLDEN
        .iter()
        .find(|g| g.0 == case)
        .unwrap_or_else(|| panic!("{case}: no golden hash"));
    assert_eq!(
        h, g.1,
        "{case}: waveform hash {h} differs from the golden {}; if the numerics changed on purpose, \
         regenerate with EMT_BLESS=1",
        g.1
    );
}

/// FNV-1a (64 bit) of the `f64::to_bits` of every sample of a CSV written by `emt run`, row by row.
fn csv_hash(path: &Path) -> u64 {
    let text = std::fs::read_to_string(path).expect("read waveforms.csv");
    let mut h = FNV_OFFSET;
    for (k, line) in text.lines().enumerate().skip(1) {
        for f in line.split(',') {
            let v: f64 = f
                .parse()
                .unwrap_or_else(|e| panic!("{}: row {}: `{f}`: {e}", path.display(), k + 1));
            fnv1a(&mut h, &v.to_bits().to_le_bytes());
        }
    }
    h
}

/// Run `emt run CASE -o DIR [--set ...]` and return the parsed summary.json.
fn run_case(case: &str, sets: &[&str], tag: &str) -> (Value, std::path::PathBuf) {
    run_case_env(case, sets, tag, &[])
}

/// [`run_case`] with extra environment variables.
fn run_case_env(
    case: &str,
    sets: &[&str],
    tag: &str,
    env: &[(&str, &str)],
) -> (Value, std::path::PathBuf) {
    let out = scratch(&format!("cases_{tag}"));
    let mut c = emt();
    c.envs(env.iter().copied());
    c.args(["run", &format!("cases/{case}.toml"), "-o"])
        .arg(&out);
    for s in sets {
        c.args(["--set", s]);
    }
    let o = run(c);
    assert!(
        o.status.success(),
        "emt run {case} failed: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let dir = out.join(case);
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    (
        serde_json::from_str(&text).expect("summary.json is JSON"),
        dir,
    )
}

fn limits(case: &str) -> toml::Table {
    let text = std::fs::read_to_string(repo_root().join(format!("cases/{case}.toml"))).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    t["criteria"].as_table().unwrap().clone()
}

/// Assert the criteria from the summary's measured values (not from its `passed` flags).
fn assert_criteria(case: &str, s: &Value) {
    let lim = limits(case);
    let thd_max = lim["thd_percent_max"].as_float().unwrap();
    let v_min = lim["load_voltage_pu_min"].as_float().unwrap();
    let t_max = lim["response_time_ms_max"].as_float().unwrap();
    let phases: Vec<f64> = s["thd_percent_phases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(phases.len(), 3);
    for (k, thd) in phases.iter().enumerate() {
        assert!(
            *thd > 0.0 && *thd < thd_max,
            "{case}: THD of phase {k} = {thd} %, limit {thd_max} %"
        );
    }
    let v = s["load_voltage_pu"].as_f64().unwrap();
    assert!(v >= v_min, "{case}: load voltage {v} pu < {v_min} pu");
    let r = s["response_time_ms"].as_f64();
    assert!(
        r.is_some_and(|r| r < t_max),
        "{case}: response time {r:?} ms, limit {t_max} ms"
    );
    assert_eq!(s["passed"], Value::Bool(true), "{case}: {s}");
    // the ITI curve: the criterion is there, met, with its worst event
    let itic = s["criteria"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "itic")
        .unwrap_or_else(|| panic!("{case}: no itic criterion"));
    assert_eq!(itic["passed"], Value::Bool(true), "{case}: {itic}");
    assert!(
        itic["value"].as_f64().is_some_and(|m| m >= 0.0),
        "{case}: {itic}"
    );
    assert!(itic["event"]["signal"].is_string(), "{case}: {itic}");
}

#[test]
fn case1_sag_rl_meets_its_criteria() {
    let (s, dir) = run_case("case1_sag_rl", &[], "case1");
    assert_criteria("case1_sag_rl", &s);
    // the sag itself: the PCC retains about half its voltage, as the thesis's Rf = 0.66 ohm does
    let pcc = s["pcc_voltage_pu"].as_f64().unwrap();
    assert!((0.4..0.6).contains(&pcc), "PCC {pcc} pu");
    // exactly the summary fields
    let mut keys: Vec<&str> = s.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "case",
            "complete",
            "controller",
            "criteria",
            "fundamental_pu",
            "itic_events",
            "load_voltage_pu",
            "passed",
            "pcc_voltage_pu",
            "reference",
            "response_time_ms",
            "steps",
            "thd_percent",
            "thd_percent_phases",
            "wall_time_s",
            "waveform_hash"
        ]
    );
    assert_eq!(s["controller"], "imc");
    assert_eq!(s["reference"], false);
    assert_eq!(s["complete"], true);
    assert_eq!(s["steps"].as_u64(), Some(1_100_000));
    for f in [
        "waveforms.csv",
        "waveforms.cfg",
        "waveforms.dat",
        "load_voltage.png",
        "spectrum.png",
        "phase_a.png",
        "inverter_dc.png",
    ] {
        let m = std::fs::metadata(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(m.len() > 1000, "{f} is only {} bytes", m.len());
    }
    let csv = std::fs::read_to_string(dir.join("waveforms.csv")).unwrap();
    assert!(
        csv.lines().next().unwrap().contains("v(load_a)"),
        "CSV header"
    );
    // the summary's hash is the hash of what was written
    assert_eq!(
        s["waveform_hash"].as_str().unwrap(),
        format!("0x{:016x}", csv_hash(&dir.join("waveforms.csv"))),
        "summary.json waveform_hash vs the hash of waveforms.csv"
    );
    assert_golden_hash("case1_sag_rl", &s);
    // the response time against the DVR metrics computed afterwards from the written waveforms
    // (emt_cases::dvr::metrics; every 20th step: 20 us resolution)
    let w = emt_analysis::read_csv(&dir.join("waveforms.csv")).unwrap();
    let sig = |n: &str| w.signal(n).unwrap();
    let m = emt_cases::dvr::metrics::dvr_metrics(&emt_cases::dvr::metrics::DvrInput {
        time: &w.time,
        pcc: [sig("v(pcc_a)"), sig("v(pcc_b)"), sig("v(pcc_c)")],
        load: [sig("v(load_a)"), sig("v(load_b)"), sig("v(load_c)")],
        f0: 50.0,
        base_peak: 11e3 * (2.0f64 / 3.0).sqrt(),
        fault_start: 0.3,
        fault_end: 0.8,
    })
    .unwrap();
    let ours = s["response_time_ms"].as_f64().unwrap();
    let theirs = m.response_time.expect("recovers") * 1e3;
    assert!(
        (ours - theirs).abs() < 0.05,
        "summary {ours} ms, from the waveforms {theirs} ms"
    );
}

#[test]
fn case2_sag_rectifier_meets_its_criteria() {
    let (s, _) = run_case("case2_sag_rectifier", &[], "case2");
    assert_criteria("case2_sag_rectifier", &s);
    assert_golden_hash("case2_sag_rectifier", &s);
}

#[test]
fn case3_interruption_rl_meets_its_criteria() {
    // one rayon thread here, the default (all cores) for the other cases: same golden contract
    let (s, _) = run_case_env(
        "case3_interruption_rl",
        &[],
        "case3",
        &[("RAYON_NUM_THREADS", "1")],
    );
    assert_criteria("case3_interruption_rl", &s);
    assert_golden_hash("case3_interruption_rl", &s);
    let pcc = s["pcc_voltage_pu"].as_f64().unwrap();
    assert!(pcc < 0.1, "an interruption: PCC {pcc} pu");
}

#[test]
fn case4_interruption_rectifier_meets_its_criteria() {
    let (s, _) = run_case("case4_interruption_rectifier", &[], "case4");
    assert_criteria("case4_interruption_rectifier", &s);
    assert_golden_hash("case4_interruption_rectifier", &s);
}

#[test]
fn the_reference_scheme_and_the_pi_run_through_overrides() {
    // a short sag (0.25 s simulated) with the in-phase reference scheme and the tuned PI
    let sets = [
        "controller.kind=pi",
        "controller.scheme=reference",
        "sim.t_stop=0.25",
        "fault.start=0.1",
        "fault.end=0.25",
        "thd.start=0.15",
        "thd.cycles=4",
    ];
    let (s, _) = run_case("case1_sag_rl", &sets, "reference_pi");
    assert_eq!(s["controller"], "pi");
    assert_eq!(s["reference"], true);
    let v = s["load_voltage_pu"].as_f64().unwrap();
    assert!((0.95..1.05).contains(&v), "load voltage {v} pu");
}

#[test]
fn bad_case_input_is_exit_2_with_position() {
    let dir = scratch("cases_bad");
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(repo_root().join("cases/case1_sag_rl.toml")).unwrap();
    std::fs::write(
        &bad,
        text.replace("resistance = 0.66", "resistance = 0.66\nresistanse = 1"),
    )
    .unwrap();
    let o = run({
        let mut c = emt();
        c.arg("run").arg(&bad);
        c
    });
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("bad.toml:") && err.contains("resistanse"),
        "{err}"
    );
    // a value out of range names its key
    let o = run({
        let mut c = emt();
        c.args(["run", "cases/case1_sag_rl.toml", "--set", "dvr.vdc=-5"]);
        c
    });
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("dvr.vdc"), "{err}");
    // check refuses a case of another study, exit 2
    let tank = dir.join("t.toml");
    std::fs::write(&tank, "study = \"tank\"\n").unwrap();
    let o = run({
        let mut c = emt();
        c.arg("check").arg(Path::new(&tank));
        c
    });
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The fundamental (V peak) of `signal` in a CSV over `cycles` cycles from `start`, by `emt thd --json`.
fn fundamental(csv: &Path, signal: &str, start: f64, cycles: u32) -> f64 {
    let o = run({
        let mut c = emt();
        c.arg("thd").arg(csv).args([
            "--signal",
            signal,
            "--start",
            &start.to_string(),
            "--cycles",
            &cycles.to_string(),
            "--json",
        ]);
        c
    });
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    v["fundamental"].as_f64().unwrap()
}

#[test]
fn netlist_under_emt_sim_and_the_case_runner_agree() {
    // netlists/dvr/system.cir (subcircuits, .include, .if, the DVR idle) under `emt sim` with its own
    // .param defaults, against the case runner reading the same netlist with the case's parameters as
    // overrides and the detector disabled, and against the phasor calculation of docs/test-system.md
    // (0.498 pu retained at the PCC for Rf = 0.66 ohm, 0.991 pu before the fault)
    let dir = scratch("cases_netlist");
    let csv = dir.join("system.csv");
    let o = run({
        let mut c = emt();
        c.args(["sim", "netlists/dvr/system.cir", "--tstop", "0.2", "-o"])
            .arg(&csv);
        c
    });
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let vnom = 11e3 * (2.0f64 / 3.0).sqrt();
    let sag_netlist = fundamental(&csv, "v(pcc_a)", 0.14, 3) / vnom;
    let pre_netlist = fundamental(&csv, "v(pcc_a)", 0.06, 2) / vnom;
    let sets = [
        "detector.threshold=0",
        "sim.t_stop=0.2",
        "fault.start=0.1",
        "fault.end=0.2",
        "thd.start=0.14",
        "thd.cycles=3",
        "sim.decimation=1",
    ];
    let (s, dir) = run_case("case1_sag_rl", &sets, "idle");
    let sag_runner = s["pcc_voltage_pu"].as_f64().unwrap();
    let pre_runner = fundamental(&dir.join("waveforms.csv"), "v(pcc_a)", 0.06, 2) / vnom;
    assert!(
        (sag_netlist - sag_runner).abs() < 2e-3,
        "netlist {sag_netlist} pu, runner {sag_runner} pu"
    );
    assert!(
        (pre_netlist - pre_runner).abs() < 2e-3,
        "netlist {pre_netlist} pu, runner {pre_runner} pu"
    );
    assert!(
        (sag_runner - 0.498).abs() < 0.01,
        "phasor 0.498 pu, simulated {sag_runner} pu"
    );
    assert!(
        (pre_runner - 0.991).abs() < 0.01,
        "phasor 0.991 pu, simulated {pre_runner} pu"
    );
}

#[test]
fn ctrl_c_stops_emt_run_with_the_partial_waveforms_and_exit_130() {
    use std::process::Stdio;
    use std::time::{Duration, Instant};
    let out = scratch("cases_sigint");
    // a 30 s run (about a minute of CPU): it is stopped long before its end
    let mut child = emt()
        .args([
            "run",
            "cases/case1_sag_rl.toml",
            "--set",
            "sim.t_stop=30",
            "-o",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn emt");
    let dir = out.join("case1_sag_rl");
    let tmp = dir.join(format!(".waveforms.csv.tmp-{}.csv", child.id()));
    // the waveforms stream to their temporary file while the run goes on
    let t0 = Instant::now();
    while std::fs::metadata(&tmp).map_or(0, |m| m.len()) < 200_000 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before streaming to {}",
            tmp.display()
        );
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no streaming to {}",
            tmp.display()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let ok = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("cannot run `kill`")
        .success();
    assert!(ok, "kill -INT failed");
    let t1 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t1.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("emt run did not stop within 60 s of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    use std::io::Read;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["complete"], false);
    assert_eq!(s["passed"], false);
    let steps = s["steps"].as_u64().unwrap();
    assert!(steps > 0 && steps < 30_000_000, "steps {steps}");
    // the partial waveforms: whole rows up to the stop, every 20th step
    assert!(
        !dir.join("waveforms.csv").exists() && !dir.join("waveforms.cfg").exists(),
        "an interrupted run leaves no complete-looking waveform file"
    );
    let csv = std::fs::read_to_string(dir.join("waveforms.partial.csv")).unwrap();
    let mark = csv.lines().last().unwrap();
    assert!(
        mark.starts_with("# incomplete: interrupted (Ctrl-C) at t = "),
        "{mark}"
    );
    let w = emt_analysis::read_csv(&dir.join("waveforms.partial.csv")).unwrap();
    let last = *w.time.last().unwrap();
    assert!(last > 0.0 && last < 30.0, "last row at {last} s");
    assert!(
        (w.time.len() as f64 - (steps as f64 / 20.0)).abs() < 2.0,
        "{} rows",
        w.time.len()
    );
    let cfg = std::fs::read_to_string(dir.join("waveforms.partial.cfg")).unwrap();
    assert!(
        cfg.lines().next().unwrap().contains("INCOMPLETE"),
        "{}",
        cfg.lines().next().unwrap()
    );
    emt_analysis::read_comtrade(&dir.join("waveforms.partial.cfg")).unwrap();
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(names.is_empty(), "temporary files left: {names:?}");
}
