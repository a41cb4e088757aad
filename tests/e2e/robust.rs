//! Robustness tests (issue 10, docs/robustness.md): the bad-input catalogue, determinism hashes, faults
//! mid-run (atomic outputs, full disk, SIGINT), output sizes and paths (`outputs.rs`), and
//! regression tests for crashes found by fuzzing (`fuzz/`).

#[path = "bad_inputs.rs"]
mod bad_inputs;
#[path = "determinism.rs"]
mod determinism;
#[path = "faults.rs"]
mod faults;
#[path = "outputs.rs"]
mod outputs;
