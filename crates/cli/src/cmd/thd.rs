//! `emt thd`: placeholder until its issue lands.

use crate::exit::{CmdResult, Exit};

/// Arguments of `emt thd`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `emt thd`.
pub fn run(_args: Args) -> CmdResult {
    Err(Exit::failed("`emt thd` is not built yet"))
}
