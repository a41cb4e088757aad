//! Stop requests by signal (SIGINT, SIGTERM, SIGHUP): a process-wide "stop requested" flag that long
//! runs poll between steps. Knows nothing of what is running: the commands poll [`requested`] and
//! decide how to stop.
//!
//! [`install`] starts, once per process, a thread that receives the three signals (`signal-hook`).
//! The first one only sets the flag, so the running command can stop at the next step, flush what it
//! has, mark it incomplete (naming the signal, [`reason`]) and exit with [`exit_code`], 128 + the
//! signal's number (130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP: what `timeout`, Slurm and
//! systemd send is treated like Ctrl-C). A second signal while the first is being honoured ends the
//! process at once with the same code (the user insists; temporary files may then remain, final
//! files are never half written because every result file is renamed into place only when complete).

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::OnceLock;

use signal_hook::consts::signal::{SIGHUP, SIGINT, SIGTERM};

static REQUESTED: AtomicBool = AtomicBool::new(false);
/// The signal that set [`REQUESTED`] (0 before any).
static SIGNAL: AtomicI32 = AtomicI32::new(0);
static INSTALLED: OnceLock<Result<(), String>> = OnceLock::new();

/// Install the signal handling (once per process; later calls return the first call's result). An
/// error (the signals cannot be registered, or the thread cannot start) is returned as text for the
/// caller to report or ignore: without the handler a signal simply ends the process as before.
pub fn install() -> Result<(), String> {
    INSTALLED
        .get_or_init(|| {
            let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])
                .map_err(|e| format!("cannot install the signal handler: {e}"))?;
            std::thread::Builder::new()
                .name("emt-signals".into())
                .spawn(move || {
                    for sig in signals.forever() {
                        if REQUESTED.load(Ordering::SeqCst) {
                            std::process::exit(128 + sig);
                        }
                        // The signal first, so that a poller that sees the flag finds its name.
                        SIGNAL.store(sig, Ordering::SeqCst);
                        REQUESTED.store(true, Ordering::SeqCst);
                    }
                })
                .map(drop)
                .map_err(|e| format!("cannot start the signal thread: {e}"))
        })
        .clone()
}

/// Whether a stop signal has arrived since the process started (polled by long loops; one
/// relaxed-cost atomic load).
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// The exit code of a run stopped by a signal: 128 + its number (130 when none was recorded, as for
/// [`request`]).
pub fn exit_code() -> u8 {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => 128 + 2,
        s => u8::try_from(128 + s).unwrap_or(130),
    }
}

/// How the stop is named in messages and incomplete-file marks: `Ctrl-C` for SIGINT, else the
/// signal's name (`SIGTERM`, `SIGHUP`).
pub fn reason() -> &'static str {
    match SIGNAL.load(Ordering::SeqCst) {
        SIGTERM => "SIGTERM",
        SIGHUP => "SIGHUP",
        _ => "Ctrl-C",
    }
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
        assert_eq!(exit_code(), 130);
        assert_eq!(reason(), "Ctrl-C");
    }
}
