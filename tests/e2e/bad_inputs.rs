//! The bad-input catalogue (`tests/bad-inputs/catalogue.toml`): every entry runs the built `emt` binary
//! and must give the expected exit code and messages, never panic, never hang (a timeout) and never
//! leave a NaN-filled output file. Entries marked `known_failure` are current defects reported to
//! their owner: they are printed, not counted, and a separate test checks that exactly those fail.

use crate::util::{emt, repo_root, scratch};
use serde::Deserialize;
use std::path::Path;
use std::process::Stdio;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Default per-entry time limit, s.
const DEFAULT_TIMEOUT_S: u64 = 60;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Catalogue {
    entry: Vec<Entry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    name: String,
    #[allow(dead_code)]
    note: String,
    args: Vec<String>,
    code: i32,
    stderr: Vec<String>,
    timeout_s: Option<u64>,
    known_failure: Option<String>,
}

/// What went wrong with one entry (empty: it behaved).
struct Outcome {
    name: String,
    known_failure: Option<String>,
    problems: Vec<String>,
}

fn catalogue() -> Catalogue {
    let p = repo_root().join("tests/bad-inputs/catalogue.toml");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Whether a text contains a NaN or infinite number as a field (CSV/COMTRADE ASCII/JSON output).
fn has_non_finite(text: &str) -> Option<String> {
    text.split(|c: char| {
        c == ',' || c == ';' || c.is_whitespace() || c == ':' || c == '[' || c == ']'
    })
    .map(|t| t.trim_matches('"'))
    .find(|t| {
        let t = t.trim_start_matches(['-', '+']).to_ascii_lowercase();
        t == "nan" || t == "inf" || t == "infinity"
    })
    .map(str::to_string)
}

/// Every file under `dir` (recursively) that is text and holds a non-finite number.
fn nan_files(dir: &Path, out: &mut Vec<String>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            nan_files(&p, out);
        } else if let Ok(text) = std::fs::read_to_string(&p) {
            if let Some(tok) = has_non_finite(&text) {
                out.push(format!("{} contains `{tok}`", p.display()));
            }
        }
    }
}

fn run_entry(e: &Entry) -> Outcome {
    let dir = scratch(&format!("bad-inputs/{}", e.name));
    let work = dir.join("files");
    std::fs::create_dir_all(&work).expect("scratch");
    let scratch_s = work.display().to_string();
    let args: Vec<String> = e
        .args
        .iter()
        .map(|a| a.replace("{scratch}", &scratch_s))
        .collect();
    let out_path = dir.join("stdout.txt");
    let err_path = dir.join("stderr.txt");
    let mut c = emt();
    c.args(&args)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).expect("stdout file"))
        .stderr(std::fs::File::create(&err_path).expect("stderr file"));
    let mut problems = Vec::new();
    let mut child = c
        .spawn()
        .unwrap_or_else(|err| panic!("cannot run emt {args:?}: {err}"));
    let limit = Duration::from_secs(e.timeout_s.unwrap_or(DEFAULT_TIMEOUT_S));
    let t0 = Instant::now();
    let status = loop {
        match child.try_wait().expect("wait") {
            Some(s) => break Some(s),
            None if t0.elapsed() > limit => {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            None => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    let stderr = std::fs::read_to_string(&err_path).unwrap_or_default();
    let stdout = std::fs::read_to_string(&out_path).unwrap_or_default();
    match status {
        None => problems.push(format!("hang: killed after {} s", limit.as_secs())),
        Some(s) => match s.code() {
            Some(code) if code == e.code => {}
            Some(code) => problems.push(format!("exit code {code}, expected {}", e.code)),
            None => problems.push(format!("killed by a signal ({s})")),
        },
    }
    if stderr.contains("panicked") {
        problems.push("panicked".into());
    }
    for want in &e.stderr {
        if !stderr.contains(want.as_str()) {
            problems.push(format!("stderr lacks `{want}`"));
        }
    }
    let mut nan = Vec::new();
    nan_files(&work, &mut nan);
    if let Some(tok) = has_non_finite(&stdout) {
        nan.push(format!("stdout contains `{tok}`"));
    }
    problems.extend(nan.into_iter().map(|n| format!("non-finite output: {n}")));
    if !problems.is_empty() {
        let short: String = stderr.lines().take(6).collect::<Vec<_>>().join(" | ");
        problems.push(format!("stderr was: {short}"));
    }
    // a hanging entry may have written a lot: do not keep it
    let _ = std::fs::remove_dir_all(&work);
    Outcome {
        name: e.name.clone(),
        known_failure: e.known_failure.clone(),
        problems,
    }
}

/// All entries, run once (two workers) and shared by the tests below.
fn outcomes() -> &'static [Outcome] {
    static O: OnceLock<Vec<Outcome>> = OnceLock::new();
    O.get_or_init(|| {
        let cat = catalogue();
        let mut names: Vec<&str> = cat.entry.iter().map(|e| e.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), cat.entry.len(), "entry names must be unique");
        let next = std::sync::atomic::AtomicUsize::new(0);
        let mut all: Vec<(usize, Outcome)> = std::thread::scope(|s| {
            let hs: Vec<_> = (0..2)
                .map(|_| {
                    s.spawn(|| {
                        let mut mine = Vec::new();
                        loop {
                            let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                            let Some(e) = cat.entry.get(i) else { break };
                            mine.push((i, run_entry(e)));
                        }
                        mine
                    })
                })
                .collect();
            hs.into_iter()
                .flat_map(|h| h.join().expect("worker"))
                .collect()
        });
        all.sort_by_key(|(i, _)| *i);
        all.into_iter().map(|(_, o)| o).collect()
    })
}

#[test]
fn catalogue_entries_behave() {
    let mut bad = Vec::new();
    for o in outcomes() {
        match (&o.known_failure, o.problems.is_empty()) {
            (None, true) => {}
            (None, false) => bad.push(format!("{}: {}", o.name, o.problems.join("; "))),
            (Some(why), false) => {
                eprintln!(
                    "known failure {} ({why}): {}",
                    o.name,
                    o.problems.join("; ")
                )
            }
            (Some(_), true) => {} // reported by the test below
        }
    }
    eprintln!(
        "bad-input catalogue: {} entries, {} known failures",
        outcomes().len(),
        outcomes()
            .iter()
            .filter(|o| o.known_failure.is_some())
            .count()
    );
    assert!(
        bad.is_empty(),
        "bad-input entries that misbehave:\n{}",
        bad.join("\n")
    );
}

#[test]
fn known_failures_are_exactly_the_recorded_ones() {
    let recorded: Vec<&str> = outcomes()
        .iter()
        .filter(|o| o.known_failure.is_some())
        .map(|o| o.name.as_str())
        .collect();
    let failing: Vec<&str> = outcomes()
        .iter()
        .filter(|o| !o.problems.is_empty())
        .map(|o| o.name.as_str())
        .collect();
    let fixed: Vec<&&str> = recorded.iter().filter(|n| !failing.contains(n)).collect();
    assert!(
        fixed.is_empty(),
        "these known failures now behave: remove their `known_failure` line: {fixed:?}"
    );
    assert_eq!(
        failing, recorded,
        "the failing entries differ from the recorded known failures"
    );
}
