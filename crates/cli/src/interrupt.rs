//! Ctrl-C: the first SIGINT asks the run to stop between two steps; a second one ends the process.
//!
//! The handler only sets an [`AtomicBool`] that the time loop polls after every step, so a frame being
//! written is always finished (and every write is atomic anyway). A second Ctrl-C while the run is
//! finishing exits at once with code 130: an impatient user is never trapped by a slow step.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::exit;

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Installs the handler. Failure to install (another handler already set) is reported, not fatal:
/// the run then simply cannot be stopped gracefully.
pub fn install() -> Result<(), String> {
    ctrlc::set_handler(|| {
        if REQUESTED.swap(true, Ordering::SeqCst) {
            std::process::exit(i32::from(exit::INTERRUPTED));
        }
    })
    .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))
}

/// Whether Ctrl-C was pressed since the program started.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}
