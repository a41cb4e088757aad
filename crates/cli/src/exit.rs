//! Exit codes and error reporting: 0 success, 1 failed simulation or check, 2 bad input.

use std::fmt::Display;
use std::process::ExitCode;

/// A command's failure: its message and the exit code it maps to.
#[derive(Debug)]
pub struct Exit {
    /// 1 for a failed simulation or check, 2 for bad input.
    pub code: u8,
    /// The message printed on standard error (prefixed by `error: `).
    pub message: String,
}

impl Exit {
    /// Bad input (netlist, case file, argument, waveform file): exit code 2.
    pub fn bad_input(msg: impl Display) -> Self {
        Exit {
            code: 2,
            message: msg.to_string(),
        }
    }

    /// A simulation or check that failed: exit code 1.
    pub fn failed(msg: impl Display) -> Self {
        Exit {
            code: 1,
            message: msg.to_string(),
        }
    }

    /// Print the message on standard error and return the exit code.
    pub fn report(self) -> ExitCode {
        eprintln!("error: {}", self.message);
        ExitCode::from(self.code)
    }
}

/// The result every subcommand returns.
pub type CmdResult = Result<ExitCode, Exit>;
