//! Ctrl-C (SIGINT) handling: a process-wide "stop requested" flag that long runs poll between steps.
//!
//! [`install`] sets the handler once (idempotent, cheap to call from every subcommand); afterwards the
//! first SIGINT only sets the flag, so the running command can stop at the next step, flush what it
//! has, mark it incomplete and exit with [`EXIT_CODE`] (130, the shell convention 128 + SIGINT). A
//! second SIGINT while the first is being honoured ends the process at once with the same code (the
//! user insists; temporary files may then remain, final files are never half written because every
//! result file is renamed into place only when complete).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

/// Exit code of a run stopped by SIGINT: 128 + 2.
pub const EXIT_CODE: u8 = 130;

static REQUESTED: AtomicBool = AtomicBool::new(false);
static INSTALLED: OnceLock<Result<(), String>> = OnceLock::new();

/// Install the SIGINT handler (once per process; later calls return the first call's result).
/// An error (another handler already installed by a library) is returned as text for the caller to
/// report or ignore: without the handler Ctrl-C simply kills the process as before.
pub fn install() -> Result<(), String> {
    INSTALLED
        .get_or_init(|| {
            ctrlc::set_handler(|| {
                if REQUESTED.swap(true, Ordering::SeqCst) {
                    std::process::exit(i32::from(EXIT_CODE));
                }
            })
            .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))
        })
        .clone()
}

/// Whether a SIGINT has arrived since the process started (polled by long loops; one relaxed-cost
/// atomic load).
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// Set the flag as a SIGINT would (unit tests and in-process callers that want the same clean stop).
#[cfg(test)]
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn install_is_idempotent_and_request_sets_the_flag() {
        assert!(install().is_ok());
        assert!(install().is_ok());
        assert!(!requested());
        request();
        assert!(requested());
    }
}
