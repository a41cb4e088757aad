//! Output sizes and paths (issue 25): `emt sim` with 10 000 probes (the CSV blocks are bounded in bytes,
//! the text does not depend on the block size), the `--probe` count bounded by `MAX_PROBES`, and output
//! files that are folders or output folders that are files refused before the run (exit 2).

use crate::util::{emt, run, scratch, SHORT};
use std::path::Path;

/// An R-C ladder of `n` sections driven by a sine, run for `steps` steps of 1 us, with `.probe` lines
/// for every node voltage and every resistor current (`2 n` probes) when `probes`.
fn ladder(path: &Path, n: usize, steps: usize, probes: bool) {
    let mut s = String::from("ladder\nV1 n0 0 SIN(0 1 1k)\n");
    for k in 1..=n {
        s.push_str(&format!("R{k} n{} n{k} 10\nC{k} n{k} 0 1u\n", k - 1));
    }
    s.push_str(&format!(".tran 1u {steps}u\n"));
    if probes {
        for chunk in (1..=n).collect::<Vec<_>>().chunks(100) {
            let v: Vec<String> = chunk.iter().map(|k| format!("v(n{k})")).collect();
            let i: Vec<String> = chunk.iter().map(|k| format!("i(r{k})")).collect();
            s.push_str(&format!(".probe {}\n.probe {}\n", v.join(" "), i.join(" ")));
        }
    }
    s.push_str(".end\n");
    std::fs::write(path, s).unwrap();
}

/// The columns `names` of a CSV text, as text (time first).
fn columns(text: &str, names: &[&str]) -> Vec<Vec<String>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| {
            header
                .iter()
                .position(|h| h == n)
                .unwrap_or_else(|| panic!("no column {n}"))
        })
        .collect();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            idx.iter().map(|&i| f[i].to_string()).collect()
        })
        .collect()
}

/// 10 000 probes (the netlist limit): the run completes, and the columns' text is the same as in a
/// run of three probes (4096-row CSV blocks there, 104-row blocks here: the block size changes no
/// byte).
#[test]
fn ten_thousand_probes_give_the_same_text_as_three() {
    let dir = scratch("outputs-wide");
    let cir = dir.join("ladder.cir");
    ladder(&cir, 5000, 300, true);
    let wide = dir.join("wide.csv");
    let mut c = emt();
    c.arg("sim").arg(&cir).arg("-o").arg(&wide);
    let out = run(c);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let text = std::fs::read_to_string(&wide).unwrap();
    let header = text.lines().next().unwrap();
    assert_eq!(header.split(',').count(), 10_001, "time and 10 000 probes");
    assert_eq!(text.lines().count(), 1 + 301, "the header and 301 rows");
    let names = ["time", "v(n17)", "i(r3)", "v(n30)", "i(r5000)"];
    let mut c = emt();
    c.arg("sim").arg(&cir).arg("-o").arg(dir.join("narrow.csv"));
    for n in &names[1..] {
        c.args(["--probe", n]);
    }
    let out = run(c);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let narrow = std::fs::read_to_string(dir.join("narrow.csv")).unwrap();
    assert_eq!(
        narrow.lines().next(),
        Some("time,v(n17),i(r3),v(n30),i(r5000)")
    );
    let (a, b) = (columns(&text, &names), columns(&narrow, &names));
    assert_eq!(a.len(), 301);
    assert_eq!(
        a, b,
        "the wide file's columns differ from the narrow file's"
    );
    // the compared columns carry a signal (the far end, 5000 sections away, stays at 0 in 300 us)
    for c in 1..4 {
        let distinct: std::collections::HashSet<&String> = a.iter().map(|r| &r[c]).collect();
        assert!(
            distinct.len() > 100,
            "{}: {} values",
            names[c],
            distinct.len()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--probe` arguments are bounded by the netlist's `MAX_PROBES` (they replace the netlist's
/// selection): 10 000 run, 10 001 are refused before the run.
#[test]
fn probe_arguments_count_towards_max_probes() {
    let dir = scratch("outputs-probe-limit");
    let cir = dir.join("ladder.cir");
    ladder(&cir, 5000, 2, false);
    let mut probes: Vec<String> = (1..=5000)
        .flat_map(|k| [format!("v(n{k})"), format!("i(r{k})")])
        .collect();
    let sim = |probes: &[String]| {
        let mut c = emt();
        c.arg("sim").arg(&cir).arg("-o").arg(dir.join("out.csv"));
        for p in probes {
            c.args(["--probe", p]);
        }
        run(c)
    };
    let out = sim(&probes);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join("out.csv")).unwrap();
    assert_eq!(text.lines().next().unwrap().split(',').count(), 10_001);
    std::fs::remove_file(dir.join("out.csv")).unwrap();
    probes.push("v(n1)".into());
    let out = sim(&probes);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--probe: 10001 probes given, more than limit MAX_PROBES = 10000"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.join("out.csv").exists());
}

/// Output names that are folders, and output folders that are files, are refused before the run
/// (exit 2, naming `-o` and the path) by `emt sim`, `emt run` and `emt sweep`; nothing is written.
#[test]
fn outputs_that_are_folders_are_refused_before_the_run() {
    let dir = scratch("outputs-folders");
    let file = dir.join("a-file");
    std::fs::write(&file, "not a folder\n").unwrap();
    let check = |what: &str, c: std::process::Command, needle: &str| {
        let out = run(c);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains(needle), "{what}: {err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
        // refused before the run: no run statistics, no result line
        assert!(!err.contains("steps"), "{what}: {err}");
        assert!(
            out.stdout.is_empty(),
            "{what}: {}",
            String::from_utf8_lossy(&out.stdout)
        );
    };
    // emt sim: `-o x.csv` (and the COMTRADE `.dat` beside `x.cfg`) that is a folder
    for (name, folder) in [("w.csv", "w.csv"), ("w.cfg", "w.cfg"), ("v.cfg", "v.dat")] {
        std::fs::create_dir_all(dir.join(folder)).unwrap();
        let mut c = emt();
        c.args(["sim", "tests/bad-inputs/netlists/good.cir", "-o"])
            .arg(dir.join(name));
        let p = dir.join(folder).display().to_string();
        check(
            &format!("sim -o {name}"),
            c,
            &format!("-o: the output file `{p}` is a folder"),
        );
    }
    // emt run: `-o` a file, and a result name in DIR/<case>/ taken by a folder
    let mut c = emt();
    c.args(["run", "cases/case1_sag_rl.toml"])
        .args(SHORT)
        .arg("-o")
        .arg(&file);
    let f = file.display().to_string();
    check(
        "run -o FILE",
        c,
        &format!("-o `{f}`: `{f}` is a file, not a folder"),
    );
    let out_dir = dir.join("run");
    let taken = out_dir.join("case1_sag_rl/summary.json");
    std::fs::create_dir_all(&taken).unwrap();
    let mut c = emt();
    c.args(["run", "cases/case1_sag_rl.toml"])
        .args(SHORT)
        .arg("-o")
        .arg(&out_dir);
    check(
        "run summary.json folder",
        c,
        &format!("-o: the output file `{}` is a folder", taken.display()),
    );
    assert!(!out_dir.join("case1_sag_rl/waveforms.csv").exists());
    // emt sweep: `-o` a file (or below one), and `sweep.csv` taken by a folder
    for o in [file.clone(), file.join("sub")] {
        let mut c = emt();
        c.args([
            "sweep",
            "cases/case1_sag_rl.toml",
            "--param",
            "fault.resistance=0.66",
        ])
        .args(SHORT)
        .arg("-o")
        .arg(&o);
        check(
            "sweep -o FILE",
            c,
            &format!("-o `{}`: `{f}` is a file, not a folder", o.display()),
        );
    }
    let sweep_dir = dir.join("sweep");
    std::fs::create_dir_all(sweep_dir.join("sweep.csv")).unwrap();
    let mut c = emt();
    c.args([
        "sweep",
        "cases/case1_sag_rl.toml",
        "--param",
        "fault.resistance=0.66",
    ])
    .args(SHORT)
    .arg("-o")
    .arg(&sweep_dir);
    check(
        "sweep sweep.csv folder",
        c,
        &format!(
            "-o: the output file `{}` is a folder",
            sweep_dir.join("sweep.csv").display()
        ),
    );
    assert!(!sweep_dir.join("sweep.partial.csv").exists());
}
