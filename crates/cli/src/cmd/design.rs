//! `emt design`: placeholder until its issue lands.

use crate::exit::{CmdResult, Exit};

/// The design methods.
#[derive(clap::Subcommand)]
pub enum Design {
    /// Internal model control from a rational plant.
    Imc,
}

/// Run `emt design`.
pub fn run(_d: Design) -> CmdResult {
    Err(Exit::failed("`emt design` is not built yet"))
}
