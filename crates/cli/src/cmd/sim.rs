//! `emt sim`: placeholder until its issue lands.

use crate::exit::{CmdResult, Exit};

/// Arguments of `emt sim`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `emt sim`.
pub fn run(_args: Args) -> CmdResult {
    Err(Exit::failed("`emt sim` is not built yet"))
}
