//! emt-analysis: see docs/architecture.md.
