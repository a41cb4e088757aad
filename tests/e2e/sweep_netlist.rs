//! `emt sweep NETLIST` and random sampling: a three-phase RL load swept over its resistance against
//! the exact phasor amplitude (0.2 %), a failing run isolated, the Monte-Carlo table identical on
//! `--jobs 1`, `--jobs 2` and two shards merged, another seed giving other samples, samples inside
//! their bounds, the statistics of `sweep.json`, random sampling of a case, and the bad inputs
//! (unknown parameter, bad SPEC, `--samples` without a random SPEC and the reverse).

use crate::util::{emt, run, scratch, SHORT};
use std::path::Path;
use std::process::Command;

const RL: &str = "netlists/sweeps/rl3_load.cir";

fn sweep(file: &str, dir: &Path, params: &[&str], extra: &[&str]) -> Command {
    let mut c = emt();
    c.args(["sweep", file]);
    for p in params {
        c.args(["--param", p]);
    }
    c.arg("-o").arg(dir).args(extra);
    c
}

/// The header and rows of a sweep table (comment lines skipped).
fn read(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let body: String = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    let mut r = csv::Reader::from_reader(body.as_bytes());
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

/// The rows without the wall-time column.
fn without_wall(path: &Path) -> Vec<Vec<String>> {
    let (h, rows) = read(path);
    let w = h.iter().position(|c| c == "wall_time_s").unwrap();
    rows.into_iter()
        .map(|mut r| {
            r.remove(w);
            r
        })
        .collect()
}

fn col(h: &[String], name: &str) -> usize {
    h.iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {h:?}"))
}

fn ok(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The exact phasor amplitude of the RL netlist's phase current (its data: 400 V, 50 Hz, source
/// 0.1 ohm + 1 mH, load rl + ll).
fn exact_amplitude(rl: f64, ll: f64, f: f64) -> f64 {
    let vpk = 400.0 * (2.0f64 / 3.0).sqrt();
    let w = 2.0 * std::f64::consts::PI * f;
    vpk / ((0.1 + rl).powi(2) + (w * (1e-3 + ll)).powi(2)).sqrt()
}

#[test]
fn rl_load_sweep_matches_the_phasor_amplitude_and_isolates_a_failing_run() {
    let dir = scratch("nsweep-rl");
    let out = run(sweep(RL, &dir, &["rl=0.5,1,-1,2,5,10"], &["--jobs", "2"]));
    assert_eq!(out.status.code(), Some(1), "one run fails: {}", ok(&out));
    let (h, rows) = read(&dir.join("sweep.csv"));
    assert_eq!(
        h.join(","),
        "rl,ia,ib,ic,vn,status,error,wall_time_s",
        "columns named as the parameters and measurements"
    );
    assert_eq!(rows.len(), 6);
    let mut worst: f64 = 0.0;
    for r in &rows {
        let rl: f64 = r[0].parse().unwrap();
        if rl < 0.0 {
            assert_eq!(r[col(&h, "status")], "error", "{r:?}");
            assert!(
                r[col(&h, "error")].contains("ra"),
                "names the element: {r:?}"
            );
            assert!(r[1..5].iter().all(String::is_empty), "{r:?}");
            continue;
        }
        assert_eq!(r[col(&h, "status")], "ok", "{r:?}");
        let want = exact_amplitude(rl, 10e-3, 50.0);
        for p in ["ia", "ib", "ic"] {
            let got: f64 = r[col(&h, p)].parse().unwrap();
            let e = (got / want - 1.0).abs();
            worst = worst.max(e);
            assert!(e < 2e-3, "rl = {rl}: {p} = {got}, exact {want} ({e:e})");
        }
        let vn: f64 = r[col(&h, "vn")].parse().unwrap();
        assert!(vn.abs() < 1e-3, "balanced: star point at 0 V, got {vn}");
    }
    eprintln!("RL sweep: worst amplitude error {worst:e} relative");
    assert!(dir.join("sweep_ia_rl.png").exists());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(json[2]["status"], "error");
    assert_eq!(json[0]["rl"], 0.5);
}

const MC: [&str; 3] = [
    "rl=uniform:1:10",
    "ll=normal:10e-3:2e-3:6e-3:12e-3",
    "f=choice:50,60",
];

#[test]
fn monte_carlo_tables_are_reproducible_and_inside_their_bounds() {
    let (d1, d2, d3, ds) = (
        scratch("nsweep-mc1"),
        scratch("nsweep-mc2"),
        scratch("nsweep-mc3"),
        scratch("nsweep-mcs"),
    );
    let args = |seed: &'static str, jobs: &'static str| {
        ["--samples", "16", "--seed", seed, "--jobs", jobs]
    };
    for (d, seed, jobs) in [(&d1, "3", "1"), (&d2, "3", "2"), (&d3, "4", "2")] {
        let out = run(sweep(RL, d, &MC, &args(seed, jobs)));
        assert_eq!(out.status.code(), Some(0), "{}", ok(&out));
    }
    for k in ["1/2", "2/2"] {
        let mut c = sweep(RL, &ds, &MC, &args("3", "1"));
        c.args(["--shard", k]);
        let out = run(c);
        assert_eq!(out.status.code(), Some(0), "{}", ok(&out));
    }
    let mut m = emt();
    m.args(["sweep", "merge"]).arg(&ds);
    let out = run(m);
    assert_eq!(out.status.code(), Some(0), "{}", ok(&out));

    let t1 = without_wall(&d1.join("sweep.csv"));
    assert_eq!(
        t1,
        without_wall(&d2.join("sweep.csv")),
        "--jobs 1 and 2 differ"
    );
    assert_eq!(
        t1,
        without_wall(&ds.join("sweep.csv")),
        "merged shards differ"
    );
    let t3 = without_wall(&d3.join("sweep.csv"));
    assert_eq!(t3.len(), 16);
    assert!(
        t1.iter().zip(&t3).all(|(a, b)| a[1..4] != b[1..4]),
        "another seed must give other samples"
    );
    let (h, _) = read(&d1.join("sweep.csv"));
    assert_eq!(h[..4], ["sample", "rl", "ll", "f"]);
    let mut freqs = std::collections::BTreeSet::new();
    for r in t1.iter().chain(&t3) {
        let (rl, ll): (f64, f64) = (r[1].parse().unwrap(), r[2].parse().unwrap());
        assert!((1.0..10.0).contains(&rl), "{r:?}");
        assert!((6e-3..=12e-3).contains(&ll), "{r:?}");
        // netlist values are written as numbers (shortest round trip)
        assert!(r[3] == "50.0" || r[3] == "60.0", "{r:?}");
        freqs.insert(r[3].clone());
        // each sample is a run of the netlist at its values: the exact amplitude again
        let f: f64 = r[3].parse().unwrap();
        let ia: f64 = r[4].parse().unwrap();
        let want = exact_amplitude(rl, ll, f);
        assert!((ia / want - 1.0).abs() < 2e-3, "{r:?}: exact {want}");
    }
    assert_eq!(freqs.len(), 2, "both choices drawn in 32 samples");
    for (i, r) in t1.iter().enumerate() {
        assert_eq!(r[0], i.to_string(), "sample index column");
    }

    // the statistics of sweep.json, recomputed from the table
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d1.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(json["seed"], 3);
    assert_eq!(json["rows"].as_array().map(Vec::len), Some(16));
    let st = json["statistics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["measurement"] == "ia")
        .expect("ia statistics");
    let mut ia: Vec<f64> = t1.iter().map(|r| r[4].parse().unwrap()).collect();
    ia.sort_by(f64::total_cmp);
    let mean = ia.iter().sum::<f64>() / 16.0;
    // type 7: h = 15 * 0.98 = 14.7
    let q98 = ia[14] + 0.7 * (ia[15] - ia[14]);
    let q02 = ia[0] + 0.3 * (ia[1] - ia[0]);
    for (k, want) in [("mean", mean), ("q98", q98), ("q02", q02), ("max", ia[15])] {
        let got = st[k].as_f64().unwrap();
        assert!(
            (got - want).abs() <= 1e-12 * want.abs(),
            "{k}: {got} vs {want}"
        );
    }
    assert_eq!(st["n"], 16);
    assert!(d1.join("dist_ia.png").exists());
    assert!(ds.join("dist_ia.png").exists(), "merge draws the figures");

    // --resume with another seed is refused, with the same one it reruns nothing
    let mut c = sweep(RL, &d1, &MC, &args("5", "1"));
    c.arg("--resume");
    let out = run(c);
    assert_eq!(out.status.code(), Some(2));
    assert!(ok(&out).contains("seed=3"), "{}", ok(&out));
    let mut c = sweep(RL, &d1, &MC, &args("3", "1"));
    c.arg("--resume");
    let out = run(c);
    assert_eq!(out.status.code(), Some(0));
    assert!(ok(&out).contains(", 0 to run"), "{}", ok(&out));
}

#[test]
fn a_case_sweep_samples_too() {
    let dir = scratch("nsweep-case");
    let mut c = sweep(
        "cases/case1_sag_rl.toml",
        &dir,
        &[
            "fault.resistance=uniform:0.3:0.9",
            "controller.kind=choice:pi,imc",
        ],
        &["--samples", "2", "--seed", "11", "--jobs", "2"],
    );
    c.args(SHORT);
    let out = run(c);
    assert_eq!(out.status.code(), Some(0), "{}", ok(&out));
    let (h, rows) = read(&dir.join("sweep.csv"));
    assert_eq!(
        h[..4],
        [
            "sample",
            "fault.resistance",
            "controller.kind",
            "thd_percent"
        ]
    );
    for r in &rows {
        let rf: f64 = r[1].parse().unwrap();
        assert!(
            (0.3..0.9).contains(&rf) && (r[2] == "pi" || r[2] == "imc"),
            "{r:?}"
        );
        assert_eq!(r[col(&h, "status")], "ok");
    }
    assert!(dir.join("dist_thd_percent.png").exists());
}

#[test]
fn bad_netlist_sweeps_are_exit_2_naming_the_problem() {
    let dir = scratch("nsweep-bad");
    for (params, extra, needle) in [
        (&["rload=1,2"][..], &[][..], "rload"),
        (
            &["rl=uniform:2:1"],
            &["--samples", "2"],
            "--param rl=uniform:2:1",
        ),
        (&["rl=normal:1:0"], &["--samples", "2"], "SD > 0"),
        (&["rl=uniform:1:2"], &[], "needs --samples"),
        (&["rl=1,2"], &["--samples", "2"], "no random parameter"),
        (
            &["rl=choice:a,b"],
            &["--samples", "2"],
            "`a` is not a number",
        ),
        (&["rl=1,2"], &["--set", "ll=x"], "--set ll=x"),
        (&["rl=1,2"], &["--seed", "3"], "--samples"),
    ] {
        let out = run(sweep(RL, &dir, params, extra));
        let err = ok(&out);
        assert_eq!(out.status.code(), Some(2), "{params:?} {extra:?}: {err}");
        assert!(err.contains(needle), "{params:?} {extra:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let out = run(sweep("netlists/xval/a_rl_load.cir", &dir, &["rl=1,2"], &[]));
    let err = ok(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("no `.meas tran`"), "{err}");
}
