//! emt-plot: see docs/architecture.md.
