//! The default job (`emt` with no arguments): the thesis reproduction report.

use crate::exit::CmdResult;
use std::process::ExitCode;

/// Run the reproduction report.
pub fn run() -> CmdResult {
    println!("emt: the thesis reproduction report is not built yet; see `emt --help`.");
    Ok(ExitCode::SUCCESS)
}
