//! emt-control: discrete controller blocks, modulators, three-phase signal blocks, controller design
//! (IMC, IMC-PID, Cohen-Coon), continuous-time linear analysis and a particle-swarm optimiser.
//!
//! Everything here is plain state machines over `f64` with a sample period `ts` (s); the crate does
//! not depend on `emt-core`: a consumer wires blocks into a simulation through the core's
//! `Controller` trait. See `docs/control.md` for the equations and discretisations.

pub mod analysis;
pub mod block;
pub mod blocks;
pub mod design;
pub mod design_summary;
pub mod error;
pub mod imc;
pub mod mpc;
pub mod pid;
pub mod poly;
pub mod pso;
pub mod pwm;
pub mod signal;
pub mod spec;
pub mod state;
pub mod tf;
pub mod tuning;

pub use block::{Block, MultiBlock};
pub use error::ControlError;
pub use poly::Poly;
pub use tf::Tf;
