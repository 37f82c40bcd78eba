//! What can go wrong, sorted by who has to act: the user's input (exit 2) or the run itself (exit 1).

use std::fmt;
use std::process::ExitCode;

/// The exit codes of `drape`, as docs/cli.md lists them.
pub mod exit {
    /// Success.
    pub const OK: u8 = 0;
    /// The run failed (a step did not converge or blew up, a file could not be written, a derivative
    /// check disagreed).
    pub const FAILED: u8 = 1;
    /// Bad usage or bad input: unknown option, missing or broken scene file, unusable output directory.
    /// Nothing was written.
    pub const INPUT: u8 = 2;
    /// Interrupted by Ctrl-C (SIGINT): complete frames and a summary were kept. 128 + SIGINT, as shells do.
    pub const INTERRUPTED: u8 = 130;
}

/// An error for the person at the terminal: the message says what, where (file:line when it comes from a
/// file) and how to fix it.
#[derive(Debug)]
pub enum CliError {
    /// Bad input: nothing has been written.
    Input(String),
    /// The command started and failed.
    Failed(String),
}

impl CliError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> ExitCode {
        ExitCode::from(match self {
            CliError::Input(_) => exit::INPUT,
            CliError::Failed(_) => exit::FAILED,
        })
    }

    /// A bad-input error from anything displayable.
    pub fn input(e: impl fmt::Display) -> CliError {
        CliError::Input(e.to_string())
    }

    /// A run failure from anything displayable.
    pub fn failed(e: impl fmt::Display) -> CliError {
        CliError::Failed(e.to_string())
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(m) | CliError::Failed(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for CliError {}

/// A study's bad input is the user's (exit 2), its failure the run's (exit 1).
impl From<drape_study::StudyError> for CliError {
    fn from(e: drape_study::StudyError) -> CliError {
        match e {
            drape_study::StudyError::Input(m) => CliError::Input(m),
            drape_study::StudyError::Failed(m) => CliError::Failed(m),
        }
    }
}
