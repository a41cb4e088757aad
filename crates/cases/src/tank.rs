//! The conical-tank study of the second source: PID, IMC-PID and MPC on the level of two interacting
//! conical tanks. This module re-exports the study's API from its submodules (settings, plants,
//! controllers, runner, metrics); no printing and no files: results are returned as data.
//!
//! The controllers: PID (Cohen-Coon gains), IMC-PID (Rivera rules) and a constrained MPC (P = 30,
//! M = 7, w = 0, valve 25-75 %); the plant is taken as (a) the FOPDT `2.688 e^(-40 s)/(115 s + 1)` with
//! an exact delay, (b) the source's state-space (Pade) model, or (c) a nonlinear two-conical-tank model.
//! See `docs/tank.md`.
//!
//! Units and variables: levels in cm, time in s, valve stem lift in %. The models' input is the valve
//! signal in mA of a 4-20 mA loop (1 mA = 6.25 % of stem lift; see `docs/tank.md` for why), in deviation
//! from the operating point (valve 30 %, level 16 cm). Controllers see deviation variables; results are
//! reported in absolute level (cm) and valve position (%).
//!
//! Modules: `params` (the case file's settings), `plant` (the three plants), `controllers` (PID,
//! IMC-PID and MPC as designed for a case), `runner` (the closed-loop runs) and `metrics` (Table
//! 4.1's figures, the source's and ours).

mod controllers;
mod metrics;
mod params;
mod plant;
mod runner;

pub use controllers::Designs;
pub use metrics::{metrics, Metrics, SourceRow, SOURCE_TABLE};
pub use params::{
    Fopdt, ImcPidSettings, MpcSettings, Nonlinear, PidSettings, PlantKind, Scenario, SsModel,
    TankCase,
};
pub use plant::ConicalTanks;
pub use runner::{run, Run, TankResult};

use crate::Error;

/// A case-file setting error naming the key.
fn cfg_err(key: &str, message: impl Into<String>) -> Error {
    Error::TankConfig {
        key: key.to_string(),
        message: message.into(),
    }
}
