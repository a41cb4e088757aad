//! `emt run CASE [-o DIR] [--set key=value]...`: load a case file, apply overrides, and hand it to the
//! runner of its study (`study = "dvr"` or `study = "tank"`).

use crate::exit::{CmdResult, Exit};
use std::path::PathBuf;

/// Arguments of `emt run`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The case file (TOML), e.g. `cases/case1_sag_rl.toml`.
    pub case: PathBuf,
    /// Output folder; results go to `DIR/<case name>/`.
    #[arg(short = 'o', long = "out", value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Override a case parameter by its dotted key, e.g. `--set fault.resistance=0.66` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print run statistics (steps, factorisations, cache hits, time by phase).
    #[arg(long)]
    pub stats: bool,
    /// Refuse up front a run that needs more time steps than this.
    #[arg(long, value_name = "N", default_value_t = crate::exit::DEFAULT_MAX_STEPS)]
    pub max_steps: f64,
}

/// The files `emt run` writes in `DIR/<case>/` for a DVR case (the waveforms also as `.partial`).
const DVR_FILES: [&str; 11] = [
    "summary.json",
    "waveforms.csv",
    "waveforms.cfg",
    "waveforms.dat",
    "waveforms.partial.csv",
    "waveforms.partial.cfg",
    "waveforms.partial.dat",
    "load_voltage.png",
    "spectrum.png",
    "phase_a.png",
    "inverter_dc.png",
];

/// The files `emt run` writes in `DIR/<case>/` for a tank case.
const TANK_FILES: [&str; 4] = ["summary.json", "traces.csv", "levels.png", "valves.png"];

/// Run `emt run`.
pub fn run(args: Args) -> CmdResult {
    let case = emt_cases::case::load(&args.case)
        .and_then(|c| c.with_overrides(&args.set))
        .map_err(Exit::bad_input)?;
    // the results go to DIR/<case>/: refuse before the run a DIR that is a file or a result name
    // taken by a folder (the run would only fail at the end, renaming its files)
    let dir = args.out.join(&case.name);
    let files: &[&str] = match case.study.as_str() {
        "tank" => &TANK_FILES,
        _ => &DVR_FILES,
    };
    super::outdir::refuse_non_folder("-o", &args.out, &dir)?;
    let files: Vec<_> = files.iter().map(|f| dir.join(f)).collect();
    super::outdir::refuse_folders("-o", &files)?;
    match case.study.as_str() {
        "tank" => super::run_tank::run(&case, &args),
        "dvr" => super::run_dvr::run(&case, &args),
        other => Err(Exit::bad_input(format!(
            "{}: unknown study `{other}` (expected `dvr` or `tank`)",
            args.case.display()
        ))),
    }
}
