//! The crate's one error type: case files, the DVR and tank studies, the tuning objective and sweeps;
//! every variant names the file and position, the case, the key or the argument it is about.

use emt_control::ControlError;
use std::path::PathBuf;

/// What can go wrong in emt-cases.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    // --- Case files: loading and `--set` overrides.
    /// The file cannot be read.
    #[error("{path}: cannot read case file: {source}")]
    CaseIo {
        /// The case file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A syntax or schema error at a position in the file.
    #[error("{}:{line}:{col}: {message}", path.display())]
    CaseAt {
        /// The case file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What is wrong (names the key).
        message: String,
    },
    /// A `--set key=value` argument that is malformed or does not fit the case.
    #[error("--set {arg}: {message}")]
    CaseOverride {
        /// The argument as given.
        arg: String,
        /// What is wrong.
        message: String,
    },
    // --- The DVR case studies.
    /// A parameter is out of range (names the key).
    #[error("{case}: `{key}` = {value}: {reason}")]
    DvrParam {
        /// Case name.
        case: String,
        /// Dotted key.
        key: &'static str,
        /// The value.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A probe names an unknown node or element, or is malformed.
    #[error("{case}: probe `{probe}`: {reason}")]
    DvrProbe {
        /// Case name.
        case: String,
        /// The probe text.
        probe: String,
        /// What is wrong.
        reason: String,
    },
    /// The case's netlist cannot be read, is invalid, or rejects a parameter override (positions inside).
    #[error("{case}: {source}")]
    DvrNetlistInvalid {
        /// Case name.
        case: String,
        /// The netlist front end's error (every diagnostic, file:line:col).
        source: emt_netlist::NetlistError,
    },
    /// The netlist lacks a node or element the runner needs, or does not use a case parameter.
    #[error("{case}: netlist {}: {message}", path.display())]
    DvrNetlist {
        /// Case name.
        case: String,
        /// The netlist file.
        path: std::path::PathBuf,
        /// What is missing or inconsistent (names the node, element or key).
        message: String,
    },
    /// The controller's blocks reject a parameter (names it).
    #[error("{case}: building the controller: {source}")]
    DvrController {
        /// Case name.
        case: String,
        /// The block's error.
        source: emt_control::ControlError,
    },
    /// The selective harmonic compensation's loop is unstable or has too small margins.
    #[error("{case}: `controller.harmonics` = {orders}: {reason}")]
    DvrHarmonicDesign {
        /// Case name.
        case: String,
        /// The orders as given.
        orders: String,
        /// The margins found and what to change.
        reason: String,
    },
    /// Building the network failed.
    #[error("{case}: building the test system: {source}")]
    DvrBuild {
        /// Case name.
        case: String,
        /// The core's error.
        source: emt_core::CoreError,
    },
    /// The simulation failed (time and element inside).
    #[error("{case}: simulation failed: {source}")]
    DvrSim {
        /// Case name.
        case: String,
        /// The core's error.
        source: emt_core::SimError,
    },
    /// A state file (`sim.load_state`, `sim.save_state`) that cannot be read, written or
    /// continued from.
    #[error("{case}: state file {file}: {reason}")]
    State {
        /// Case name.
        case: String,
        /// The state file.
        file: String,
        /// Why.
        reason: String,
    },
    /// The THD analysis failed.
    #[error("{case}: THD of {signal}: {source}")]
    DvrThd {
        /// Case name.
        case: String,
        /// The signal.
        signal: String,
        /// The analyser's error.
        source: emt_analysis::Error,
    },
    /// The waveforms or times given to the DVR metrics do not fit (lengths, base, event window).
    #[error("DVR metrics: `{key}`: {message}")]
    DvrMetricsInput {
        /// The input at fault.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The THD analysis inside the DVR metrics failed.
    #[error("DVR metrics: THD of {signal}: {source}")]
    DvrMetricsThd {
        /// The signal, e.g. `v(load_a)`.
        signal: String,
        /// The analyser's error.
        source: emt_analysis::Error,
    },
    // --- The conical-tank study.
    /// A setting is out of range (names the case-file key).
    #[error("tank case: `{key}`: {message}")]
    TankConfig {
        /// Dotted case-file key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A controller could not be built.
    #[error("tank case: controller `{controller}`: {source}")]
    TankControl {
        /// `pid` or `imc_pid`.
        controller: &'static str,
        /// The block's error.
        source: ControlError,
    },
    /// The MPC failed to build or to solve at a sample.
    #[error("tank case: MPC at t = {time} s: {source}")]
    TankMpc {
        /// Simulation time, s.
        time: f64,
        /// The MPC's error.
        source: ControlError,
    },
    /// The simulated plant left its physical range (a tank emptied or a non-finite level).
    #[error("tank case: controller `{controller}`, plant `{plant}`: {message} at t = {time} s")]
    TankDiverged {
        /// Which controller was running.
        controller: &'static str,
        /// Which plant.
        plant: &'static str,
        /// Simulation time, s.
        time: f64,
        /// What happened.
        message: String,
    },
    /// Table 4.1's figures cannot be computed from the traces given (empty or of unequal lengths).
    #[error("tank case: metrics: {message}")]
    TankMetrics {
        /// What is wrong with the traces.
        message: String,
    },
    // --- The tuning objective.
    /// The objective cannot be computed from a run (a missing signal, too few samples in the event).
    #[error("{case}: tuning objective: {message}")]
    TuneObjective {
        /// Case name.
        case: String,
        /// What is wrong.
        message: String,
    },
    // --- Sweep arguments and result tables.
    /// A `--param KEY=SPEC` that cannot be parsed.
    #[error("--param {arg}: {message}")]
    SweepParam {
        /// The argument as given.
        arg: String,
        /// What is wrong.
        message: String,
    },
    /// A `--shard K/N` that cannot be parsed.
    #[error("--shard {arg}: {message}")]
    SweepShard {
        /// The argument as given.
        arg: String,
        /// What is wrong.
        message: String,
    },
    /// `--samples`/`--seed` that do not fit the parameters.
    #[error("--samples: {message}")]
    SweepSamples {
        /// What is wrong.
        message: String,
    },
    /// A swept netlist cannot be read, is invalid, or rejects a parameter (positions inside).
    #[error("{source}")]
    SweepNetlistInvalid {
        /// The netlist front end's error (every diagnostic, file:line:col).
        source: emt_netlist::NetlistError,
    },
    /// A swept netlist cannot be run or measured (no `.tran`, no `.meas`, a build or run error).
    #[error("{}: {message}", path.display())]
    SweepNetlist {
        /// The netlist file.
        path: PathBuf,
        /// What is wrong (the element, time or measurement named).
        message: String,
    },
    /// A case of another study than `dvr` given to a sweep.
    #[error("{}: emt sweep runs `study = \"dvr\"` cases, this one is `{study}`", path.display())]
    SweepStudy {
        /// The case file.
        path: PathBuf,
        /// Its study.
        study: String,
    },
    /// A result table that does not fit the sweep (resume, merge).
    #[error("{file}: {message}")]
    SweepTable {
        /// The table's file name.
        file: String,
        /// What is wrong.
        message: String,
    },
}
