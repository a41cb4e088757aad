//! State files (`emt sim --save-state`, `--load-state`): a simulation's run state at a grid time
//! as JSON, written atomically. The network's sections hold their values as the bits of the
//! `f64`s (integers, so that reading them back is exact whatever the float parser); the
//! controllers' state is JSON of their own (their `f64`s round-trip exactly: serde_json's
//! `float_roundtrip`).
//!
//! ```json
//! {"format": "emt-state", "version": 1, "source": "rl.cir", "time": 0.05,
//!  "time_bits": 4587366580439587226, "step": 50000,
//!  "engines": [[{"name": "state.x", "values": [...]}, ...]],
//!  "controllers": {...}}
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{io_err, Error, Result};

/// The `format` value of a state file.
pub const FORMAT: &str = "emt-state";
/// The version this build writes and reads.
pub const VERSION: u32 = 1;

/// A state file's content.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// What was simulated (the netlist or case file as given), for the reader.
    pub source: String,
    /// Simulated time of the state, s (for the reader; `time_bits` is the exact value).
    pub time: f64,
    /// `time` as `f64` bits.
    pub time_bits: u64,
    /// Grid steps taken.
    pub step: u64,
    /// Per engine its sections, in order.
    pub engines: Vec<Vec<StateSection>>,
    /// The controllers' states (`null` without controllers).
    #[serde(default)]
    pub controllers: serde_json::Value,
}

/// One named array of a state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateSection {
    /// Family and field.
    pub name: String,
    /// The values (`f64` bits, integers, 0/1).
    pub values: Vec<u64>,
}

impl StateFile {
    /// Write to `path` atomically.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be written.
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_vec(self).map_err(|e| Error::InvalidParameter {
            name: "state",
            message: e.to_string(),
        })?;
        crate::atomic::write_atomic(path, &text).map_err(io_err(path))
    }

    /// Read a state file.
    ///
    /// # Errors
    /// [`Error::Io`] when it cannot be read, [`Error::Parse`] (with line and column) when it is
    /// not a state file of this version.
    pub fn read(path: &Path) -> Result<StateFile> {
        let text = std::fs::read(path).map_err(io_err(path))?;
        let bad = |line: usize, col: usize, message: String| Error::Parse {
            path: path.to_path_buf(),
            line,
            col,
            message,
        };
        let f: StateFile = serde_json::from_slice(&text)
            .map_err(|e| bad(e.line(), e.column(), format!("not an emt state file: {e}")))?;
        if f.format != FORMAT || f.version != VERSION {
            return Err(bad(
                1,
                1,
                format!(
                    "format `{}` version {}: this build reads `{FORMAT}` version {VERSION}",
                    f.format, f.version
                ),
            ));
        }
        Ok(f)
    }
}
