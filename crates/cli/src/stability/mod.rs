//! `drape stability`: the stiffness x time-step stability study (docs/stability.md).

use std::process::ExitCode;

use crate::args::StabilityArgs;
use crate::error::CliError;

/// Runs `drape stability`.
///
/// # Errors
/// [`CliError::Input`] for bad input, before anything is written.
pub fn stability(args: StabilityArgs) -> Result<ExitCode, CliError> {
    let _ = args;
    Err(CliError::Input("drape stability is being built".into()))
}
