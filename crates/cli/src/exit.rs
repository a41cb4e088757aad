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

/// Default for `--max-steps`: a run needing more network steps than this is refused up front
/// (1e9 steps is 1000 s of simulated time at 1 us).
pub const DEFAULT_MAX_STEPS: f64 = emt_netlist::setup::DEFAULT_MAX_STEPS;

/// Refuse, before anything is allocated or simulated, a run of `t_stop / dt` steps above `max_steps`;
/// `what` names the input (file) and the keys the user should change.
pub fn check_steps(what: &str, t_stop: f64, dt: f64, max_steps: f64) -> Result<(), Exit> {
    let steps = (t_stop / dt).ceil();
    if steps.is_finite() && steps <= max_steps {
        return Ok(());
    }
    Err(Exit::bad_input(format!(
        "{what}: the run would take {steps:.3e} steps (stop time {t_stop} s / step {dt} s), more than the limit of {max_steps:.3e} steps; raise it with --max-steps if this is intended"
    )))
}
