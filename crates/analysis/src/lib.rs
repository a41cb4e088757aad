//! emt-analysis: waveform analysis (FFT/THD in the MATLAB powergui way and the IEEE 519 harmonic
//! way, RMS, IEEE 1159 events), waveform files (CSV, COMTRADE), ours or imported, and state files
//! (snapshots of a run).
//! Does no printing; writers stream through [`RowSink`] and may run threads of their own.

pub mod atomic;
pub mod background;
pub mod comtrade;
pub mod csvio;
pub mod error;
pub mod meas;
pub mod metrics;
pub mod resample;
mod rowblocks;
pub mod state_file;
pub mod thd;
pub mod waveform;
pub mod writer;

pub use comtrade::{
    read_comtrade, write_comtrade, ComtradeOptions, ComtradeWriter, DataFormat, Revision, Timestamp,
};
pub use csvio::{format_number, read_csv, write_csv, CsvWriter};
pub use error::{Error, Result};
pub use metrics::{detect_events, sliding_rms, DurationClass, Event, EventKind, RmsSeries};
pub use thd::{analyse, Harmonic, SpectrumBin, ThdConfig, ThdMode, ThdResult};
pub use waveform::{Channel, Waveform};
pub use writer::{
    create_writer, create_writer_with, read_waveform, write_waveform, ChannelSpec, FileFormat,
    RowSink, WriterOptions,
};
