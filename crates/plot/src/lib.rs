//! emt-plot: figures drawn with plotters, as PNG or SVG (chosen by the file extension):
//! stacked (three-phase) waveform panels, the powergui-style FFT figure, Bode plots, x-y curves, distributions (histogram and cumulative distribution).
//!
//! Text uses DejaVu Sans embedded in the binary (`fonts/`, licence beside it), so figures render
//! the same on a machine without system fonts.
//!
//! ```
//! use emt_plot::{xy, XyFigure, XySeries};
//! let rf = [0.001, 0.1, 0.66, 1.0];
//! let thd = [1.9, 1.2, 0.26, 0.2];
//! let path = std::env::temp_dir().join(format!("emt-plot-doc-{}.svg", std::process::id()));
//! let fig = XyFigure {
//!     title: "THD against fault resistance".into(),
//!     x_label: "fault resistance (ohm)".into(),
//!     y_label: "THD (%)".into(),
//!     series: vec![XySeries { label: "load voltage", x: &rf, y: &thd }],
//!     log_x: true,
//!     size: (800, 500),
//! };
//! xy(&path, &fig).unwrap();
//! let svg = std::fs::read_to_string(&path).unwrap();
//! assert!(svg.contains("THD against fault resistance"));
//! # std::fs::remove_file(&path).unwrap();
//! ```

mod distribution;
mod figures;
mod font;

pub use distribution::{distribution, DistributionFigure};
pub use figures::{
    bode, curve, heatmap, spectrum, three_phase, waveforms, xy, BodeCurve, CurveFigure, FreqUnit,
    HeatmapFigure, Panel, SpectrumFigure, Trace, WaveformFigure, XyFigure, XySeries,
};

use std::path::{Path, PathBuf};

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The output file's extension is neither `.png` nor `.svg`.
    #[error("{path}: unknown figure format (use .png or .svg)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// The figure data are unusable (empty, mismatched lengths, no finite values).
    #[error("figure `{figure}`: {message}")]
    BadData {
        /// Which figure.
        figure: String,
        /// What is wrong.
        message: String,
    },
    /// Drawing or writing the file failed.
    #[error("{path}: drawing failed: {message}")]
    Draw {
        /// The file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// The image formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// Raster, `.png`.
    Png,
    /// Vector, `.svg`.
    Svg,
}

impl ImageFormat {
    /// The format named by a path's extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("png") => Ok(ImageFormat::Png),
            Some("svg") => Ok(ImageFormat::Svg),
            _ => Err(Error::UnknownFormat {
                path: path.to_path_buf(),
            }),
        }
    }
}
