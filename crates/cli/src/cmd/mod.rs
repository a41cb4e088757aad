//! One module per subcommand; each exposes `Args` (clap) and `run`.

pub mod check;
pub mod design;
mod meas;
mod outdir;
pub mod report;
pub mod run;
pub mod run_dvr;
pub mod run_tank;
pub mod scan;
pub mod scan_state;
pub mod sim;
pub mod sweep;
mod sweep_merge;
mod sweep_plots;
pub mod thd;
pub mod tune;
