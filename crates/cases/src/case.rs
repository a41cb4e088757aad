//! Case files: loading TOML with positions, dotted-key overrides (`--set key=value`), and errors that name
//! the file, line, column and key.
