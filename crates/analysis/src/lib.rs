//! emt-analysis: waveform analysis (FFT/THD in the MATLAB powergui way and the IEEE 519 harmonic
//! way, RMS, space vectors, IEEE 1159 events, DVR metrics) and waveform files (CSV, COMTRADE).
//!
//! Works on any waveform, ours or imported; does no printing. Writers stream through [`RowSink`].

pub mod atomic;
pub mod background;
pub mod comtrade;
pub mod csvio;
pub mod error;
pub mod metrics;
pub mod resample;
mod rowblocks;
pub mod thd;
pub mod waveform;
pub mod writer;

pub use comtrade::{
    read_comtrade, write_comtrade, ComtradeOptions, ComtradeWriter, DataFormat, Revision, Timestamp,
};
pub use csvio::{format_number, read_csv, write_csv, CsvWriter, NumberStyle};
pub use error::{Error, Result};
pub use metrics::{
    detect_events, dvr_metrics, sliding_rms, space_vector_magnitude, DurationClass, DvrInput,
    DvrMetrics, Event, EventKind, RmsSeries,
};
pub use thd::{analyse, Harmonic, SpectrumBin, ThdConfig, ThdMode, ThdResult};
pub use waveform::{Channel, Waveform};
pub use writer::{
    create_writer, create_writer_with, read_waveform, write_waveform, ChannelSpec, FileFormat,
    RowSink, WriterOptions,
};
