//! COMTRADE (IEEE C37.111-1999 and -2013) files, `.cfg` + `.dat` (ASCII, BINARY; 2013 also BINARY32,
//! FLOAT32): the types writing and reading share; `time`, `spool`, `write` and `read` do the work.
//! Knows nothing of simulations.
//!
//! # Writing (streaming)
//! [`ComtradeWriter`] accepts one row at a time. Because the integer encodings need each channel's
//! scaling (`a`, `b`) before the first sample can be encoded, rows are spooled as raw `f64`: in
//! memory up to 1 MiB, beyond that in a temporary file `.<name>.dat.tmp-<pid>.spool` beside the
//! output, written 1 MiB at a time (on this project's 2-core VM a 64 MiB spool in memory was no
//! faster than the file and cost more CPU time in page faults); [`RowSink::finish`]
//! then computes, per channel, `b = (max + min) / 2` and `a = (max - min) / (2 * IMAX)` from the
//! observed range, encodes the `.dat` from the spool (a block of rows at a time), writes the `.cfg`
//! (sample count, scaling, rates) and removes the spool. The quantisation error is therefore at most `a / 2` = range / (4 * IMAX):
//! IMAX = 99 998 (ASCII), 32 767 (BINARY), 2 147 483 647 (BINARY32); FLOAT32 stores `f32` with a = 1.
//! Non-finite values are written as the standard's "missing" code and read back as NaN.
//!
//! FLOAT32 needs no range: given the record's expected duration ([`ComtradeOptions::span`]) the
//! writer streams, encoding each row as it comes and writing the `.dat` 1 MiB at a time, so that
//! `finish` only writes the `.cfg` and renames (a run ends when its last row is written).
//!
//! Times: if the steps are uniform (relative spread below 1e-6) the `.cfg` declares one sample
//! rate (`nrates = 1`); otherwise `nrates = 0` and the per-sample timestamps are critical. Timestamps
//! count from the first sample in units of `timemult` microseconds, `timemult` being the smallest
//! power of ten that keeps the last timestamp below 4e9 (never below 1e-3, i.e. 1 ns).
//! The start timestamp is `options.start + t_first`; the trigger timestamp is `options.start`
//! (our t = 0), so [`read_comtrade`] restores absolute times as `(start - trigger) + time`.

mod read;
mod spool;
mod time;
mod write;

pub use read::{read_cfg, read_comtrade, AnalogInfo, ComtradeHeader};
pub use time::Timestamp;
pub use write::{write_comtrade, ComtradeWriter};

use std::path::{Path, PathBuf};

/// The standard revision written in the `.cfg`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Revision {
    /// IEEE C37.111-1999.
    R1999,
    /// IEEE C37.111-2013 (IEC 60255-24:2013).
    #[default]
    R2013,
}

impl Revision {
    pub(crate) fn year(self) -> &'static str {
        match self {
            Revision::R1999 => "1999",
            Revision::R2013 => "2013",
        }
    }
}

/// The `.dat` encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DataFormat {
    /// Comma-separated text, integer values.
    Ascii,
    /// Little-endian binary, 16-bit signed values.
    #[default]
    Binary,
    /// Little-endian binary, 32-bit signed values (2013 only).
    Binary32,
    /// Little-endian binary, IEEE 754 single-precision values (2013 only).
    Float32,
}

impl DataFormat {
    pub(crate) fn name(self) -> &'static str {
        match self {
            DataFormat::Ascii => "ASCII",
            DataFormat::Binary => "BINARY",
            DataFormat::Binary32 => "BINARY32",
            DataFormat::Float32 => "FLOAT32",
        }
    }
    /// The largest integer magnitude used for encoded values (FLOAT32: not applicable, 0).
    pub fn imax(self) -> f64 {
        match self {
            DataFormat::Ascii => 99_998.0,
            DataFormat::Binary => 32_767.0,
            DataFormat::Binary32 => 2_147_483_647.0,
            DataFormat::Float32 => 0.0,
        }
    }
    pub(crate) fn value_bytes(self) -> usize {
        match self {
            DataFormat::Binary => 2,
            _ => 4,
        }
    }
}

/// Header fields and encoding of a COMTRADE file to write.
#[derive(Debug, Clone, PartialEq)]
pub struct ComtradeOptions {
    /// Station name (`.cfg` line 1; no commas).
    pub station: String,
    /// Recording device id (`.cfg` line 1; no commas).
    pub device: String,
    /// Standard revision.
    pub revision: Revision,
    /// `.dat` encoding.
    pub format: DataFormat,
    /// Nominal line frequency, Hz.
    pub line_frequency: f64,
    /// The calendar time of t = 0 s (the trigger timestamp).
    pub start: Timestamp,
    /// The record's expected duration, s (a simulation's stop time minus its first row's time).
    /// With it a FLOAT32 record is streamed: each row is encoded and written while the rows come
    /// (no spool, nothing left to encode at `finish`), the timestamp unit fixed from this span;
    /// a row whose timestamp would not fit the unit is an error. Without it, or for the integer
    /// encodings (which need every sample's range), the rows are spooled.
    pub span: Option<f64>,
}

impl Default for ComtradeOptions {
    fn default() -> Self {
        ComtradeOptions {
            station: "emt".into(),
            device: "emt-sim".into(),
            revision: Revision::R2013,
            format: DataFormat::Binary,
            line_frequency: 50.0,
            start: Timestamp::default(),
            span: None,
        }
    }
}

/// The `.dat` path beside a `.cfg` path (extension case follows the `.cfg`'s).
pub fn dat_path(cfg: &Path) -> PathBuf {
    let upper = cfg
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e == "CFG");
    cfg.with_extension(if upper { "DAT" } else { "dat" })
}

#[cfg(test)]
mod tests;
