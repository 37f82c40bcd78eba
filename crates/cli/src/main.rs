//! # drape: the command line
//!
//! (essay written below once the commands exist)

mod args;
mod baseline;
mod driver;
mod error;
mod interrupt;
mod outdir;
mod progress;
mod summary;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let _cli = args::Cli::parse();
    ExitCode::SUCCESS
}
