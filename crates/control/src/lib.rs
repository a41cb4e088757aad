//! emt-control: see docs/architecture.md.

pub mod mpc;
