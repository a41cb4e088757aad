//! emt-core: see docs/architecture.md.
