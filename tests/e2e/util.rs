//! Helpers shared by the end-to-end tests: locating the binary and the repository, running commands.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (two levels above the cli crate).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("repo root")
}

/// A `Command` for the `emt` binary built by cargo for this test run, started in the repository root.
pub fn emt() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_emt"));
    c.current_dir(repo_root());
    c
}

/// Run a command and return its output, panicking with context if it cannot be started.
pub fn run(mut c: Command) -> Output {
    c.output()
        .unwrap_or_else(|e| panic!("cannot run {c:?}: {e}"))
}

/// A fresh, empty scratch directory under the cargo target directory, unique to `name`.
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// Require an external tool (ngspice, python3 with a package): fail loudly with the install hint,
/// never skip silently.
pub fn require_tool(program: &str, hint: &str) {
    let ok = Command::new(program).arg("--version").output().is_ok();
    assert!(
        ok,
        "`{program}` is needed by this test and was not found: {hint}"
    );
}

/// A short variant of case 1 (0.35 s at 5 us, a 5-cycle window) so that a run takes well under a second.
pub const SHORT: [&str; 12] = [
    "--set",
    "sim.t_stop=0.35",
    "--set",
    "sim.dt=5e-6",
    "--set",
    "fault.start=0.1",
    "--set",
    "fault.end=0.3",
    "--set",
    "thd.start=0.2",
    "--set",
    "thd.cycles=5",
];

/// `emt tune` of the controller's lambda (2e-5 to 1e-3 s) on the short case 1 ([`SHORT`]), seed 7,
/// results in `dir`.
pub fn tune_lambda(dir: &Path, particles: &str, iterations: &str, jobs: &str) -> Command {
    let mut c = emt();
    c.args([
        "tune",
        "cases/case1_sag_rl.toml",
        "--param",
        "controller.lambda=2e-5:1e-3",
        "--particles",
        particles,
        "--iterations",
        iterations,
        "--seed",
        "7",
        "--jobs",
        jobs,
    ])
    .args(SHORT)
    .arg("-o")
    .arg(dir);
    c
}

/// FNV-1a (64 bit) offset basis: the hash of nothing.
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// Fold `bytes` into the FNV-1a (64 bit) hash `h` (the determinism hashes of the e2e tests; the same
/// hash as `emt_cases::dvr::waveform_hash`, written here independently of the code under test).
pub fn fnv1a(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}
