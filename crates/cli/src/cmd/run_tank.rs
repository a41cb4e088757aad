//! `emt run` for `study = "tank"` cases: runs the study and writes its outputs.
//! (Owned by the issue-5 (MPC/tank) engineer; placeholder until it lands.)

use super::run::Args;
use crate::exit::{CmdResult, Exit};
use emt_cases::case::CaseFile;

/// Run a `study = "tank"` case.
pub fn run(case: &CaseFile, _args: &Args) -> CmdResult {
    Err(Exit::failed(format!(
        "{case}: the tank study runner is not built yet"
    )))
}
