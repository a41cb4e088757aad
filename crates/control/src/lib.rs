//! emt-control: see docs/architecture.md.
