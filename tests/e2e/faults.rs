//! Faults mid-run (issue 10, docs/robustness.md): result files appear only complete (temporary name +
//! rename), a full disk (a real 128 KiB tmpfs) is a clear error naming the file with nothing partial
//! left and the previous file untouched, and SIGINT stops `emt sim` (CSV, COMTRADE) and `emt sweep`
//! cleanly with exit code 130 and the partial results marked or resumable.

use crate::util::{emt, run, scratch, tune_lambda, SHORT};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const NETLIST: &str = "netlists/xval/a_rl_load.cir";

/// Names in `dir`, sorted (hidden ones included: temporary files start with a dot).
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn temp_files(dir: &Path) -> Vec<String> {
    listing(dir)
        .into_iter()
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

/// A tmpfs of `size` mounted on a fresh scratch folder, unmounted on drop. Needs root (CI runs as
/// root); fails the test with the reason otherwise, never skips.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(name: &str, size: &str) -> Tmpfs {
        let dir = scratch(name);
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&dir)
            .output()
            .expect("cannot run `mount`");
        assert!(
            out.status.success(),
            "this test simulates a full disk with a {size} tmpfs and needs to mount one (run as root, \
             as CI does): mount said: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        Tmpfs(dir)
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).output();
    }
}

fn sim(out: &Path, tstop: &str) -> Command {
    let mut c = emt();
    c.args([
        "sim", NETLIST, "--tstop", tstop, "--dt", "1u", "--probe", "v(la)", "-o",
    ])
    .arg(out);
    c
}

/// Send SIGINT to a child.
fn sigint(child: &Child) {
    signal(child, "INT");
}

/// Send the signal `name` (`INT`, `TERM`, `HUP`) to a child (the `kill` command: no extra dependency).
fn signal(child: &Child, name: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .expect("cannot run `kill`")
        .success();
    assert!(ok, "kill -{name} failed");
}

/// Wait for `child` to end, killing it (and failing) after `limit`.
fn wait_with_limit(mut child: Child, limit: Duration) -> (Option<i32>, String) {
    let t0 = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            if let Some(mut e) = child.stderr.take() {
                let _ = e.read_to_string(&mut err);
            }
            return (status.code(), err);
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("the run did not stop within {limit:?} of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Wait until `path` exists and holds more than `bytes` bytes (the run is writing).
fn wait_for_bytes(path: &Path, bytes: u64, child: &mut Child) {
    let t0 = Instant::now();
    while std::fs::metadata(path).map_or(0, |m| m.len()) <= bytes {
        if let Some(s) = child.try_wait().unwrap() {
            panic!(
                "the run ended ({s}) before writing {bytes} bytes to {}",
                path.display()
            );
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "{} did not grow past {bytes} bytes within 120 s",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The hidden temporary name `emt` writes `dir/name` under (emt_analysis::atomic::temp_path).
fn temp_of(dir: &Path, name: &str, pid: u32) -> PathBuf {
    let ext = Path::new(name).extension().unwrap().to_string_lossy();
    dir.join(format!(".{name}.tmp-{pid}.{ext}"))
}

/// Rows of a CSV written by `emt sim` (header excluded); every one must have `width` numeric fields.
fn data_rows(text: &str, width: usize) -> Vec<Vec<f64>> {
    text.lines()
        .skip(1)
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .map(|x| x.parse().unwrap_or_else(|_| panic!("bad field in `{l}`")))
                .collect();
            assert_eq!(v.len(), width, "a short row `{l}`");
            v
        })
        .collect()
}

#[test]
fn sim_output_appears_only_complete_and_leaves_no_temporary_file() {
    let dir = scratch("faults-atomic");
    let csv = dir.join("w.csv");
    // 20 ms at 1 us: 20 001 rows.
    let mut child = sim(&csv, "20m").stderr(Stdio::null()).spawn().unwrap();
    let mut polls = 0u32;
    let status = loop {
        // Whenever the final name exists, it is the complete file.
        if let Ok(text) = std::fs::read_to_string(&csv) {
            assert_eq!(
                data_rows(&text, 2).len(),
                20_001,
                "a reader saw a partial w.csv"
            );
        }
        polls += 1;
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    assert!(status.success());
    assert!(polls > 1, "the run ended before the first poll");
    assert_eq!(
        data_rows(&std::fs::read_to_string(&csv).unwrap(), 2).len(),
        20_001
    );
    // COMTRADE: the .cfg/.dat pair, nothing else.
    let out = run(sim(&dir.join("w.cfg"), "20m"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(listing(&dir), ["w.cfg", "w.csv", "w.dat"]);
}

#[test]
fn full_disk_is_a_clear_error_with_no_partial_file_and_the_old_file_intact() {
    let fs = Tmpfs::mount("faults-full-disk", "128k");
    let csv = fs.0.join("w.csv");
    std::fs::write(&csv, "previous result\n").unwrap();
    // 20 ms at 1 us is about 800 kB of CSV: does not fit.
    for (out, old) in [
        (csv.clone(), Some("previous result\n")),
        (fs.0.join("w.cfg"), None),
    ] {
        let o = run(sim(&out, "20m"));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        let name = out.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            err.contains(&format!("writing `{}` failed", out.display()))
                && err.contains("No space left on device"),
            "{err}"
        );
        assert!(temp_files(&fs.0).is_empty(), "{:?}", listing(&fs.0));
        match old {
            Some(text) => assert_eq!(std::fs::read_to_string(&out).unwrap(), text),
            None => assert!(!out.exists(), "{name} written on a full disk"),
        }
    }
    assert_eq!(listing(&fs.0), ["w.csv"]);
    // `emt run` (tank study): summary.json fits, traces.csv (~170 kB) does not.
    let o = run({
        let mut c = emt();
        c.args(["run", "cases/tank.toml", "-o"]).arg(&fs.0);
        c
    });
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("traces.csv") && err.contains("No space left on device"),
        "{err}"
    );
    let case_dir = fs.0.join("tank");
    assert!(temp_files(&case_dir).is_empty(), "{:?}", listing(&case_dir));
    assert!(!case_dir.join("traces.csv").exists());
}

#[test]
fn sigint_stops_sim_with_the_csv_flushed_and_marked_incomplete() {
    let dir = scratch("faults-sigint-csv");
    let csv = dir.join("w.csv");
    std::fs::write(&csv, "previous result\n").unwrap();
    // 30 s at 1 us would take minutes: interrupted long before.
    let mut child = sim(&csv, "30").stderr(Stdio::piped()).spawn().unwrap();
    wait_for_bytes(&temp_of(&dir, "w.csv", child.id()), 100_000, &mut child);
    sigint(&child);
    let (code, err) = wait_with_limit(child, Duration::from_secs(60));
    assert_eq!(code, Some(130), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let partial = dir.join("w.partial.csv");
    assert!(
        err.contains("interrupted (Ctrl-C) at t = ")
            && err.contains(&partial.display().to_string()),
        "{err}"
    );
    // The previous complete result is untouched; the partial one is complete up to its last row.
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "previous result\n");
    assert_eq!(listing(&dir), ["w.csv", "w.partial.csv"]);
    let text = std::fs::read_to_string(&partial).unwrap();
    assert!(text.starts_with("time,v(la)\n"), "{}", &text[..40]);
    let last = text.lines().last().unwrap();
    let rows = data_rows(&text, 2);
    assert!(rows.len() > 1000, "{} rows", rows.len());
    let t_end = rows.last().unwrap()[0];
    assert_eq!(
        last,
        format!("# incomplete: interrupted (Ctrl-C) at t = {t_end} s of 30 s")
    );
    // Rows are consecutive 1 us steps from 0: nothing was lost before the mark.
    assert!(
        (t_end - (rows.len() - 1) as f64 * 1e-6).abs() < 1e-9,
        "t_end {t_end}"
    );
}

/// SIGTERM and SIGHUP (what `timeout`, Slurm and systemd send) stop a run as Ctrl-C does: the rows so
/// far in `<name>.partial.<ext>` marked with the signal's name, no temporary file left, exit 128 + the
/// signal's number (issue 25).
#[test]
fn sigterm_and_sighup_stop_sim_like_sigint() {
    for (name, code) in [("TERM", 143), ("HUP", 129)] {
        let dir = scratch(&format!("faults-sig{}", name.to_lowercase()));
        let csv = dir.join("w.csv");
        let mut child = sim(&csv, "30").stderr(Stdio::piped()).spawn().unwrap();
        wait_for_bytes(&temp_of(&dir, "w.csv", child.id()), 100_000, &mut child);
        signal(&child, name);
        let (got, err) = wait_with_limit(child, Duration::from_secs(60));
        assert_eq!(got, Some(code), "SIG{name}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains(&format!("interrupted (SIG{name}) at t = ")),
            "{err}"
        );
        assert_eq!(listing(&dir), ["w.partial.csv"], "SIG{name}");
        let text = std::fs::read_to_string(dir.join("w.partial.csv")).unwrap();
        let rows = data_rows(&text, 2);
        assert!(rows.len() > 1000, "{} rows", rows.len());
        let t_end = rows.last().unwrap()[0];
        assert_eq!(
            text.lines().last().unwrap(),
            format!("# incomplete: interrupted (SIG{name}) at t = {t_end} s of 30 s")
        );
    }
}

#[test]
fn sigint_stops_sim_with_a_readable_partial_comtrade_record() {
    let dir = scratch("faults-sigint-cfg");
    let cfg = dir.join("w.cfg");
    let mut child = sim(&cfg, "30").stderr(Stdio::piped()).spawn().unwrap();
    // The FLOAT32 records are streamed into the `.dat` under its hidden temporary name.
    let dat = temp_of(&dir, "w.dat", child.id());
    // 1.2 MB of 12-byte records: 100 ms, so that one 50 Hz cycle can be analysed.
    wait_for_bytes(&dat, 1_200_000, &mut child);
    sigint(&child);
    let (code, err) = wait_with_limit(child, Duration::from_secs(60));
    assert_eq!(code, Some(130), "{err}");
    assert_eq!(listing(&dir), ["w.partial.cfg", "w.partial.dat"]);
    let text = std::fs::read_to_string(dir.join("w.partial.cfg")).unwrap();
    assert!(
        text.lines()
            .next()
            .unwrap()
            .contains("INCOMPLETE interrupted (Ctrl-C) at t = "),
        "{text}"
    );
    // The record reads back: as many samples as the .cfg declares, the last one at the time reached.
    let o = run({
        let mut c = emt();
        c.args(["thd", "--signal", "v(la)", "--f0", "50", "--cycles", "1"])
            .arg(dir.join("w.partial.cfg"));
        c
    });
    assert!(
        o.status.success(),
        "the partial COMTRADE record does not read back: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    // FLOAT32 .dat (emt sim's): 4 + 4 + 4 bytes per sample of one channel.
    let n: usize = text
        .lines()
        .nth(5)
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!(n > 70_000, "{n} samples");
    let dat = std::fs::metadata(dir.join("w.partial.dat")).unwrap().len();
    assert_eq!(
        dat,
        12 * n as u64,
        "the .dat does not hold the {n} samples the .cfg declares"
    );
}

#[test]
fn sigint_stops_a_sweep_and_resume_finishes_it() {
    let dir = scratch("faults-sigint-sweep");
    let sweep = |extra: &[&str]| {
        let mut c = emt();
        c.args(["sweep", "cases/case1_sag_rl.toml"])
            .args(["--param", "fault.resistance=0.66,0.5,0.3,0.2,0.1,0.05"])
            .args(SHORT)
            .args(["--jobs", "1"])
            .arg("-o")
            .arg(&dir)
            .args(extra);
        c
    };
    let mut child = sweep(&[]).stderr(Stdio::piped()).spawn().unwrap();
    let partial = dir.join("sweep.partial.csv");
    wait_for_bytes(&partial, 0, &mut child);
    sigint(&child);
    let (code, err) = wait_with_limit(child, Duration::from_secs(120));
    assert_eq!(code, Some(130), "{err}");
    assert!(
        err.contains("interrupted (Ctrl-C)") && err.contains("--resume"),
        "{err}"
    );
    assert!(
        !dir.join("sweep.csv").exists(),
        "an interrupted sweep has no final table"
    );
    let before = std::fs::read_to_string(&partial).unwrap();
    // the first line records the fixed values (`# emt sweep --set: ...`), then the header and rows
    assert!(before.starts_with("# emt sweep --set: "), "{before}");
    let before: String = before
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    let done = before.lines().count() - 1;
    assert!((1..6).contains(&done), "{done} runs done before SIGINT");
    assert!(temp_files(&dir).is_empty(), "{:?}", listing(&dir));
    let o = run(sweep(&["--resume"]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains(&format!("{} to run", 6 - done)), "{err}");
    let after = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    // the finished table too starts with the --set record, then the header and the 6 rows
    assert!(after.starts_with("# emt sweep --set: "), "{after}");
    assert_eq!(after.lines().count(), 8, "{after}");
    // The rows finished before SIGINT are kept as they were.
    for row in before.lines().skip(1) {
        assert!(after.contains(row), "row `{row}` lost on resume");
    }
}

#[test]
fn failed_simulation_keeps_its_rows_marked_incomplete() {
    let dir = scratch("faults-failed-sim");
    // A current ramp to 1e300 A into 1 pF: the node voltage overflows after a few steps.
    let cir = dir.join("runaway.cir");
    std::fs::write(
        &cir,
        "runaway\nI1 0 a PWL(0 0 1m 1e300)\nC1 a 0 1p\nR1 a 0 1e300\n.tran 1u 2m\n.end\n",
    )
    .unwrap();
    let o = run({
        let mut c = emt();
        c.arg("sim").arg(&cir).arg("-o").arg(dir.join("w.csv"));
        c
    });
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("non-finite value at node a"), "{err}");
    assert_eq!(listing(&dir), ["runaway.cir", "w.partial.csv"]);
    let text = std::fs::read_to_string(dir.join("w.partial.csv")).unwrap();
    let rows = data_rows(&text, 2);
    assert!(!rows.is_empty());
    let t_end = rows.last().unwrap()[0];
    let last = text.lines().last().unwrap();
    assert!(
        last.starts_with(&format!(
            "# incomplete: simulation failed after t = {t_end} s: "
        )),
        "{last}"
    );
}

#[test]
fn sigint_stops_a_tune_with_the_best_point_so_far() {
    let dir = scratch("faults-sigint-tune");
    let mut c = tune_lambda(&dir, "4", "200", "1");
    c.stderr(Stdio::piped());
    let child = c.spawn().unwrap();
    // 804 simulations would take minutes: interrupt after a few.
    std::thread::sleep(Duration::from_secs(3));
    sigint(&child);
    let (code, err) = wait_with_limit(child, Duration::from_secs(60));
    assert_eq!(code, Some(130), "{err}");
    assert!(
        err.contains("interrupted (Ctrl-C) after")
            && err.contains("best so far: controller.lambda = "),
        "{err}"
    );
    assert!(listing(&dir).is_empty(), "{:?}", listing(&dir));
}

/// An output path that is the netlist or a file it includes is refused before anything is written
/// (exit 2), for CSV and for COMTRADE's `.dat` beside the `.cfg`; the inputs are left as they were
/// (issue 25: `emt sim net.csv -o net.csv` replaced the netlist with the waveforms and exited 0).
#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let dir = scratch("faults-output-is-input");
    let top = "output is input\n.include parts.csv\nV1 a 0 SIN(0 1 50)\n.tran 1u 100u\n.end\n";
    let parts = "R1 a b 1\nL1 b 0 1m\n";
    let write = || {
        std::fs::write(dir.join("net.csv"), top).unwrap();
        std::fs::write(dir.join("parts.csv"), parts).unwrap();
        std::fs::write(dir.join("parts.dat"), parts).unwrap();
    };
    // the netlist itself, an included file, and a .dat that is an input (as parts.dat)
    for (net, out) in [
        ("net.csv", "net.csv"),
        ("net.csv", "parts.csv"),
        ("parts_top.csv", "parts.cfg"),
    ] {
        write();
        if net == "parts_top.csv" {
            std::fs::write(dir.join(net), top.replace("parts.csv", "parts.dat")).unwrap();
        }
        let mut c = emt();
        c.current_dir(&dir).args(["sim", net, "-o", out]);
        let o = run(c);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{net} -o {out}: {err}");
        assert!(err.contains("is the input"), "{err}");
        assert_eq!(
            std::fs::read_to_string(dir.join("parts.csv")).unwrap(),
            parts
        );
        assert_eq!(
            std::fs::read_to_string(dir.join("parts.dat")).unwrap(),
            parts
        );
        assert_eq!(
            std::fs::read_to_string(dir.join(net)).unwrap(),
            if net == "net.csv" {
                top.to_string()
            } else {
                top.replace("parts.csv", "parts.dat")
            }
        );
    }
    // another output name in the same folder still works
    let mut c = emt();
    c.current_dir(&dir).args(["sim", "net.csv", "-o", "w.csv"]);
    let o = run(c);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
