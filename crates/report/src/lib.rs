//! emt-report: the result files of a case run, written by `emt run` and by the Python package's
//! `emt.run_case(..., outdir=...)` (one code path): for a DVR case `summary.json`, the waveforms
//! (`waveforms.csv`, COMTRADE `waveforms.cfg`/`.dat`) and the figures (`load_voltage.png`,
//! `spectrum.png`, `itic.png`, `phase_a.png`, `inverter_dc.png`); for a tank case `summary.json`,
//! `traces.csv`, `levels.png` and `valves.png`. Every file is written atomically.

pub mod dvr;
pub mod tank;

use std::path::{Path, PathBuf};

/// A result file that cannot be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Writing (or drawing) the file failed.
    #[error("{}: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The run's waveforms lack a channel a figure needs.
    #[error("{0}")]
    Channel(#[from] emt_analysis::Error),
    /// The run itself failed (bad case, failed simulation).
    #[error(transparent)]
    Case(#[from] emt_cases::Error),
    /// The summary cannot be serialised.
    #[error("summary.json: {0}")]
    Json(#[from] serde_json::Error),
}

fn write_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Create `dir` (and its parents).
fn create_dir(dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|e| write_err(dir, e))
}

/// Write `text` to `path` atomically.
fn write_text(path: &Path, text: &str) -> Result<(), Error> {
    emt_analysis::atomic::write_atomic(path, text.as_bytes()).map_err(|e| write_err(path, e))
}
