//! The crate's error type: one `#[non_exhaustive]` enum with the context needed to act on it.

use std::path::PathBuf;

/// Everything that can go wrong in waveform analysis and waveform file I/O.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A waveform file has a syntax or content error at a position.
    #[error("{path}:{line}:{col}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number (for binary files: the 1-based sample row).
        line: usize,
        /// 1-based column (for CSV: the 1-based field number).
        col: usize,
        /// What is wrong.
        message: String,
    },
    /// A file name whose extension does not say which format to use.
    #[error("{path}: unknown waveform format (use .csv, or .cfg for COMTRADE)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// A signal name that is not in the waveform.
    #[error("unknown signal `{name}`; available: {available}")]
    UnknownSignal {
        /// The requested name.
        name: String,
        /// The names present, comma separated.
        available: String,
    },
    /// The analysis window does not fit inside the data.
    #[error("the FFT window {start} s .. {end} s is not inside the data ({data_start} s .. {data_end} s)")]
    WindowOutsideData {
        /// Window start, s.
        start: f64,
        /// Window end, s.
        end: f64,
        /// First sample time, s.
        data_start: f64,
        /// Last sample time, s.
        data_end: f64,
    },
    /// Too few samples per fundamental cycle for the analysis.
    #[error("only {per_cycle} samples per cycle of f0 in the window; at least {min} are needed")]
    TooFewSamples {
        /// Samples per cycle found (after resampling to the median step).
        per_cycle: usize,
        /// The minimum accepted.
        min: usize,
    },
    /// A parameter outside its valid range (f0 <= 0, zero cycles, mismatched lengths, ...).
    #[error("invalid parameter `{name}`: {message}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Why it is invalid.
        message: String,
    },
    /// The signal is so large that its spectrum overflows (|x| near f64::MAX).
    #[error("the spectrum of the window overflows (largest |sample| {max_abs:e}): scale the signal below 1e300")]
    Overflow {
        /// The largest magnitude among the window's samples.
        max_abs: f64,
    },
    /// Samples given to a writer or an analysis are not usable (time not increasing, wrong row length, NaN).
    #[error("bad sample at row {row}: {message}")]
    BadSample {
        /// 1-based row number.
        row: usize,
        /// What is wrong.
        message: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) fn io_err(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}
