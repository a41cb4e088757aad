//! emt-netlist: see docs/architecture.md.
