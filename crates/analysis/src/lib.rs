//! emt-analysis: waveform analysis (FFT/THD in the MATLAB powergui way and the IEEE 519 harmonic
//! way, RMS, IEEE 1159 events) and waveform files (CSV, COMTRADE).
//!
//! Works on any waveform, ours or imported; does no printing. Writers stream through [`RowSink`].

pub mod atomic;
pub mod comtrade;
pub mod csvio;
pub mod error;
pub mod metrics;
pub mod resample;
pub mod thd;
pub mod waveform;
pub mod writer;

pub use comtrade::{
    read_comtrade, write_comtrade, ComtradeOptions, ComtradeWriter, DataFormat, Revision, Timestamp,
};
pub use csvio::{read_csv, write_csv, CsvWriter};
pub use error::{Error, Result};
pub use metrics::{detect_events, sliding_rms, DurationClass, Event, EventKind, RmsSeries};
pub use thd::{analyse, Harmonic, SpectrumBin, ThdConfig, ThdMode, ThdResult};
pub use waveform::{Channel, Waveform};
pub use writer::{create_writer, read_waveform, write_waveform, ChannelSpec, FileFormat, RowSink};
