//! The limits of the netlist reader: every bound on the size or depth of hostile input, in one
//! place. Constants only: each check names its constant in its error message (`limit NAME = value`).
//! See "Limits of the netlist reader" in `docs/robustness.md`.

/// Largest netlist or include file read, bytes (256 MiB); checked while reading, so `/dev/zero` or
/// an endless pipe fails at once.
pub const MAX_FILE_BYTES: u64 = 256 * 1024 * 1024;

/// Most `.include` files read for one netlist (all levels together).
pub const MAX_INCLUDES: usize = 1000;

/// Deepest nesting of `.include`, `.subckt` definitions and `.if` blocks (all together).
pub const MAX_NESTING: usize = 100;

/// Deepest nesting of parentheses, function calls and unary operators in one expression.
pub const MAX_EXPR_DEPTH: usize = 100;

/// Most operators and operands (tree nodes) in one expression.
pub const MAX_EXPR_NODES: usize = 1000;

/// Longest chain of parameters defined from one another (`.param a={b}`, `b={c}`, ...).
pub const MAX_PARAM_DEPTH: usize = 200;

/// Deepest subcircuit instance hierarchy (`x1.x2.x3...`).
pub const MAX_INSTANCE_DEPTH: usize = 100;

/// Most elements of the elaborated (flat) circuit: estimated with checked arithmetic before any
/// instance is expanded.
pub const MAX_ELEMENTS: u64 = 1_000_000;

/// Most probes (`.save`/`.probe`/`.print`/`.plot` entries, all lines together).
pub const MAX_PROBES: usize = 10_000;

/// Most `.meas tran` lines (each is evaluated at every step).
pub const MAX_MEAS: usize = 10_000;

/// Most diagnostics kept for one netlist (beyond it they are counted, not stored).
pub const MAX_DIAGNOSTICS: usize = 1000;
