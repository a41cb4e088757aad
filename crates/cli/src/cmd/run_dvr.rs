//! `emt run` for `study = "dvr"` cases: runs the study and writes its outputs.
//! (Owned by the issue-7 (DVR case-study) engineer; placeholder until it lands.)

use super::run::Args;
use crate::exit::{CmdResult, Exit};
use emt_cases::case::CaseFile;

/// Run a `study = "dvr"` case.
pub fn run(case: &CaseFile, _args: &Args) -> CmdResult {
    Err(Exit::failed(format!(
        "{case}: the dvr study runner is not built yet"
    )))
}
