//! emt-cases: case files (TOML) and the study runners that combine the network, the controllers and the
//! analysis (the DVR case studies, the conical-tank study). No printing: results are returned as data.

pub mod case;
pub mod dvr;
pub mod error;
pub mod sweep;
pub mod tank;

pub use error::Error;
