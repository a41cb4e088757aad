//! One module per subcommand; each exposes `Args` (clap) and `run`.

pub mod design;
pub mod report;
pub mod sim;
pub mod thd;
