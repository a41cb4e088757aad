//! emt-cases: case files (TOML) and the study runners that combine the network, the controllers and the
//! analysis (the DVR case studies and their metrics, the conical-tank study, the `emt tune` objective,
//! sweeps of cases and netlists, a netlist's `.meas` results). No printing: results are returned as data.

pub mod case;
pub mod dvr;
pub mod error;
pub mod measure;
pub mod sweep;
pub mod tank;
pub mod tune;

pub use error::Error;
