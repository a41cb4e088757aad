//! `emt sweep`: SPEC errors, an isolated failing run, jobs-1 vs jobs-N equality, shard + merge equality,
//! duplicated, overlapping and mismatched shards refused, `--resume` over a finished table with other
//! `--set` values refused, `--resume` after a SIGKILL.

use crate::util::{emt, run, scratch, tune_lambda, SHORT};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

fn sweep(dir: &Path, params: &[&str], extra: &[&str]) -> Command {
    let mut c = emt();
    c.args(["sweep", "cases/case1_sag_rl.toml"]);
    for p in params {
        c.args(["--param", p]);
    }
    c.args(SHORT).arg("-o").arg(dir).args(extra);
    c
}

/// The table without the wall-time column (the only column allowed to differ between runs).
fn table(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    // a partial table starts with the `# emt sweep --set: ...` record of its fixed values
    let text: String = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let wall = header
        .iter()
        .position(|h| *h == "wall_time_s")
        .expect("wall_time_s column");
    let mut rdr = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let mut out = vec![header.join(",")];
    for rec in rdr.records() {
        let rec = rec.expect("csv record");
        out.push(
            rec.iter()
                .enumerate()
                .filter(|(i, _)| *i != wall)
                .map(|(_, v)| v)
                .collect::<Vec<_>>()
                .join(","),
        );
    }
    out
}

#[test]
fn bad_specs_are_exit_2_naming_the_argument() {
    let dir = scratch("sweep-bad");
    for (spec, needle) in [
        ("fault.resistance=1:2", "--param fault.resistance=1:2"),
        ("fault.resistance=a:2:3", "start `a` is not a number"),
        (
            "fault.resistance=log:0:1:3",
            "log sweep needs start and stop > 0",
        ),
        ("fault.resistance=1:2:0", "count must be at least 1"),
        ("nonsense", "expected KEY=SPEC"),
        ("fault.resistence=1,2", "resistence"),
    ] {
        let out = run(sweep(&dir, &[spec], &[]));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{spec}: {err}");
        assert!(err.contains(needle), "{spec}: {err}");
        assert!(!err.contains("panicked"), "{spec}: {err}");
    }
    let out = run(sweep(&dir, &["fault.resistance=1,2"], &["--shard", "3/2"]));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--shard 3/2"));
}

#[test]
fn failing_run_is_isolated_and_jobs_do_not_change_results() {
    let (d1, d2) = (scratch("sweep-j1"), scratch("sweep-j2"));
    let params = ["fault.resistance=0.66,-1,0.001"];
    let out1 = run(sweep(&d1, &params, &["--jobs", "1"]));
    assert_eq!(
        out1.status.code(),
        Some(1),
        "a failed run gives exit 1: {}",
        String::from_utf8_lossy(&out1.stderr)
    );
    let out2 = run(sweep(&d2, &params, &["--jobs", "2"]));
    assert_eq!(out2.status.code(), Some(1));
    let t1 = table(&d1.join("sweep.csv"));
    assert_eq!(t1.len(), 4, "{t1:?}");
    assert!(
        t1[1].starts_with("0.66,") && t1[1].contains(",ok,"),
        "{}",
        t1[1]
    );
    assert!(
        t1[2].starts_with("-1,") && t1[2].contains(",error,") && t1[2].contains("positive"),
        "{}",
        t1[2]
    );
    assert!(
        t1[3].starts_with("0.001,") && t1[3].contains(",ok,"),
        "{}",
        t1[3]
    );
    assert_eq!(
        t1,
        table(&d2.join("sweep.csv")),
        "--jobs 1 and --jobs 2 differ"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d1.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(json[1]["status"], "error");
    assert!(
        json[0]["thd_percent"]
            .as_f64()
            .is_some_and(|t| t > 0.0 && t < 5.0),
        "{}",
        json[0]
    );
    assert!(d1.join("sweep_thd_fault_resistance.png").exists());
}

#[test]
fn shards_merge_to_the_unsharded_table() {
    let (whole, sharded) = (scratch("sweep-whole"), scratch("sweep-sharded"));
    let params = ["fault.resistance=0.66,0.2", "controller.kind=pi,imc"];
    assert_eq!(
        run(sweep(&whole, &params, &["--jobs", "2"])).status.code(),
        Some(0)
    );
    for k in ["1/2", "2/2"] {
        let out = run(sweep(&sharded, &params, &["--shard", k, "--jobs", "1"]));
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert!(
        !sharded.join("sweep.csv").exists(),
        "a shard must not write sweep.csv"
    );
    let mut m = emt();
    m.args(["sweep", "merge"]).arg(&sharded);
    let out = run(m);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        table(&sharded.join("sweep.csv")),
        table(&whole.join("sweep.csv"))
    );
    // The merged table carries the shards' --set record, as the unsharded one does.
    let merged = std::fs::read_to_string(sharded.join("sweep.csv")).unwrap();
    let record = merged.lines().next().unwrap().to_string();
    assert!(
        record.starts_with("# emt sweep --set: sim.t_stop=0.35 "),
        "{record}"
    );
    assert_eq!(
        std::fs::read_to_string(whole.join("sweep.csv"))
            .unwrap()
            .lines()
            .next(),
        Some(record.as_str())
    );
    let shard =
        |k: u32| std::fs::read_to_string(sharded.join(format!("shard-{k}-of-2.csv"))).unwrap();
    let (s1, s2) = (shard(1), shard(2));
    // a folder of shard texts merged: exit 2 with `needle` on standard error and no sweep.csv
    let refused = |name: &str, texts: [&str; 2], needle: &str| {
        let d = scratch(name);
        for (k, t) in texts.iter().enumerate() {
            std::fs::write(d.join(format!("shard-{}-of-2.csv", k + 1)), t).unwrap();
        }
        let mut m = emt();
        m.args(["sweep", "merge"]).arg(&d);
        let out = run(m);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(needle), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(
            !d.join("sweep.csv").exists(),
            "{name}: a sweep.csv was written"
        );
    };
    // The same shard twice (shard 1 copied as shard 2): its runs would be doubled, shard 2's lost.
    refused(
        "sweep-dup-shard",
        [&s1, &s1],
        "shard-2-of-2.csv: the run fault.resistance,controller.kind = [\"0.66\", \"pi\"] is also in \
         another shard (the same shard twice?)",
    );
    // Overlapping shards: shard 2 holds one of its runs and one of shard 1's.
    let rows1: Vec<&str> = s1.lines().collect();
    let rows2: Vec<&str> = s2.lines().collect();
    assert_eq!(
        (rows1.len(), rows2.len()),
        (4, 4),
        "record, header, 2 runs each"
    );
    let overlap = format!("{}\n{}\n{}\n{}\n", rows2[0], rows2[1], rows2[2], rows1[3]);
    refused(
        "sweep-overlap-shard",
        [&s1, &overlap],
        "is also in another shard",
    );
    // Shards computed with other --set values are not one sweep.
    let other = s2.replacen("sim.t_stop=0.35", "sim.t_stop=0.4", 1);
    assert_ne!(other, s2);
    refused(
        "sweep-set-shard",
        [&s1, &other],
        "shard-2-of-2.csv: computed with --set `sim.t_stop=0.4 ",
    );
    // A missing shard is refused.
    let lonely = scratch("sweep-lonely");
    std::fs::copy(
        sharded.join("shard-1-of-2.csv"),
        lonely.join("shard-1-of-2.csv"),
    )
    .unwrap();
    let mut m = emt();
    m.args(["sweep", "merge"]).arg(&lonely);
    let out = run(m);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("need shards 1..2"));
}

#[test]
fn resume_over_a_finished_table_checks_its_set_values() {
    let dir = scratch("sweep-resume-finished");
    let params = ["fault.resistance=0.66"];
    let out = run(sweep(&dir, &params, &["--jobs", "1"]));
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let path = dir.join("sweep.csv");
    let before = std::fs::read_to_string(&path).unwrap();
    assert!(
        before.starts_with("# emt sweep --set: sim.t_stop=0.35 sim.dt=5e-6 "),
        "{before}"
    );
    let kept = dir.join("before.csv");
    std::fs::write(&kept, &before).unwrap();
    // The same --set values: nothing to rerun, the same rows and record.
    let out = run(sweep(&dir, &params, &["--jobs", "1", "--resume"]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        err.contains("1 runs in the grid, 1 in this sweep, 0 to run"),
        "{err}"
    );
    assert_eq!(table(&path), table(&kept));
    let before = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        before.lines().next(),
        std::fs::read_to_string(&kept).unwrap().lines().next()
    );
    // Other --set values: refused, naming both, and the finished table is left as it was.
    let out = run(sweep(
        &dir,
        &params,
        &["--jobs", "1", "--resume", "--set", "sim.dt=4e-6"],
    ));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("sweep.csv: computed with --set `sim.t_stop=0.35 ")
            && err.contains("thd.cycles=5`, not `sim.t_stop=0.35 ")
            && err.contains("thd.cycles=5 sim.dt=4e-6`")
            && err.contains("rerun without --resume"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&path).unwrap(), before);
    // A table without the record (an older emt's): its --set values are unknown, refused.
    let (_, bare) = before.split_once('\n').unwrap();
    std::fs::write(&path, bare).unwrap();
    let out = run(sweep(&dir, &params, &["--jobs", "1", "--resume"]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("sweep.csv: has no `# emt sweep --set:...` first line"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&path).unwrap(), bare);
}

#[test]
fn resume_after_sigkill_gives_the_uninterrupted_table() {
    let (clean, killed) = (scratch("sweep-clean"), scratch("sweep-killed"));
    let params = ["fault.resistance=0.66,0.5,0.3,0.2,0.1,0.05"];
    assert_eq!(
        run(sweep(&clean, &params, &["--jobs", "1"])).status.code(),
        Some(0)
    );
    // Kill the sweep with SIGKILL once it has finished at least one run (and before it finishes all).
    let mut child = sweep(&killed, &params, &["--jobs", "1"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let partial = killed.join("sweep.partial.csv");
    let t0 = Instant::now();
    while !partial.exists() && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    let _ = child.wait();
    assert!(partial.exists(), "no partial table within 120 s");
    assert!(
        !killed.join("sweep.csv").exists(),
        "killed before the end: no final table yet"
    );
    let done_before = table(&partial).len() - 1;
    assert!(
        (1..6).contains(&done_before),
        "{done_before} runs done before the kill"
    );
    let out = run(sweep(&killed, &params, &["--jobs", "1", "--resume"]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        err.contains(&format!("{} to run", 6 - done_before)),
        "{err}"
    );
    assert_eq!(
        table(&killed.join("sweep.csv")),
        table(&clean.join("sweep.csv"))
    );
    assert!(
        !partial.exists(),
        "the partial table is removed once the sweep is complete"
    );
}

#[test]
fn tune_is_deterministic_across_jobs_and_rejects_bad_ranges() {
    let mut outs = Vec::new();
    for jobs in ["1", "2"] {
        let dir = scratch(&format!("tune-j{jobs}"));
        let out = run(tune_lambda(&dir, "3", "2", jobs));
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("tune.json")).unwrap()).unwrap();
        let lambda = v["best"][0].as_f64().unwrap();
        assert!(
            (2e-5..=1e-3).contains(&lambda),
            "best lambda {lambda} outside the range"
        );
        let hist: Vec<f64> = v["history"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(hist.len(), 3);
        assert!(
            hist.windows(2).all(|w| w[1] <= w[0]),
            "best-so-far must not increase: {hist:?}"
        );
        assert_eq!(v["best_summary"]["case"], "case1_sag_rl");
        assert!(dir.join("convergence.png").exists() && dir.join("convergence.csv").exists());
        let hash = &v["best_summary"]["waveform_hash"];
        assert!(
            hash.as_str().is_some_and(|h| h.len() == 18),
            "best_summary.waveform_hash: {hash}"
        );
        outs.push((
            v["best"].clone(),
            v["history"].clone(),
            v["best_value"].clone(),
            hash.clone(),
        ));
    }
    assert_eq!(
        outs[0], outs[1],
        "--jobs 1 and --jobs 2 found different optima or best-run waveforms"
    );
    let mut c = emt();
    c.args([
        "tune",
        "cases/case1_sag_rl.toml",
        "--param",
        "controller.lambda=1e-3:1e-5",
    ]);
    let out = run(c);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--param controller.lambda=1e-3:1e-5"));
}
