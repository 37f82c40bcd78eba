//! # drape: the command line
//!
//! `drape run` (and `drape run --resume DIR`), `drape check`, `drape info`, `drape converge` (convergence
//! studies, docs/converge.md) and `drape stability` (stiffness x time-step stability maps and the explicit
//! critical time step, docs/stability.md) on a scene file (docs/cli.md has every option, the output
//! layout, the summary.json schema, the checkpoint format and the exit codes). This binary owns no physics: drape-scene turns the file into a model, drape-integrate (or
//! drape-springs, for the baseline) moves it, drape-mesh writes the frames. What is here is what a person
//! at a terminal, or a script, needs from a research code:
//!
//! **Raw arguments, then a validated configuration.** clap parses the command line into plain structs
//! ([`args`]); [`config`] loads and builds the scene, checks every option against it (`--steps` on a
//! static scene, `--baseline` on a scene that is not springs-only) and checks the output directory, all
//! before anything is created. A broken or missing scene, a bad option or an unusable `--out` therefore
//! leaves the file system untouched and exits with 2; the message is drape-scene's `FILE:LINE:COL`.
//!
//! **One time loop, two pipelines.** [`driver`] steps a [`driver::Stepper`] (the energy pipeline or the
//! mass-spring baseline), polls Ctrl-C between steps, and writes a frame and an energy record every N
//! steps. Both pipelines write the same files, so the baseline can be compared with the energy model
//! frame by frame.
//!
//! **Outputs that are never half-written.** Every file is written atomically (drape-mesh's
//! `atomic_write`), and the PVD index is rewritten after each frame, so whatever stops the run (Ctrl-C,
//! a diverging step, a full disk) leaves an index listing only complete frames and a summary saying why it
//! stopped. An interrupted run exits with 130, a failed one with 1.
//!
//! **Nothing of another run is lost, and a stopped run can go on.** An output directory that holds another
//! run's (or study's) outputs is refused unless `--force`. Each frame is followed by a checkpoint (exact
//! state, integrator history, the scene's hash), and `drape run --resume DIR` continues from it to the
//! same final state, bit for bit, as a run that was never stopped ([`checkpoint`], [`resume`]).
//!
//! **Checks that are honest at rest.** `drape check` runs drape-forces' derivative check at the rest state
//! and at a perturbed state; at rest an elastic gradient is zero and relative gradient errors are
//! round-off over round-off, so there only the Hessians are judged ([`check`]).
//!
//! **Quiet when asked, no terminal noise in logs.** The progress bar is drawn only on a terminal; with
//! `--quiet` a successful run prints nothing at all.

mod args;
mod baseline;
mod check;
mod checkpoint;
mod config;
mod contact;
mod converge;
mod driver;
mod error;
mod info;
mod interrupt;
mod outdir;
mod pipeline;
mod plot;
mod progress;
mod resume;
mod run;
mod stability;
mod summary;

use std::process::ExitCode;

use clap::Parser;

use crate::args::{Cli, Command};
use crate::error::{CliError, exit};

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version are not errors; everything else clap reports is bad usage (2).
            if !e.use_stderr() {
                let _ = e.print();
                return ExitCode::from(exit::OK);
            }
            eprintln!("drape: error: {}", usage_error(&e.render().to_string()));
            return ExitCode::from(exit::INPUT);
        }
    };
    if let Err(e) = check_environment() {
        eprintln!("drape: error: {e}");
        return e.exit_code();
    }
    let result = match cli.command {
        Command::Run(a) => run::run(a),
        Command::Check(a) => check::check(a)
            .map(|passed| ExitCode::from(if passed { exit::OK } else { exit::FAILED })),
        Command::Info(a) => info::info(a).map(|()| ExitCode::SUCCESS),
        Command::Converge(a) => converge::converge(a),
        Command::Stability(a) => stability::stability(a),
    };
    result.unwrap_or_else(|e: CliError| {
        eprintln!("drape: error: {e}");
        e.exit_code()
    })
}

/// clap's report of bad usage as one paragraph, as docs/cli.md promises for every error: its message and
/// tip without the `error:` prefix, the Usage block (which shows one form of the command and can mislead
/// after "cannot be used with") replaced by a pointer to `--help`.
fn usage_error(rendered: &str) -> String {
    let body = rendered.split("\nUsage:").next().unwrap_or(rendered);
    let body = body.split("\nFor more information").next().unwrap_or(body);
    let text = body
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    let text = text.strip_prefix("error: ").unwrap_or(&text);
    format!(
        "{text} (`drape --help` and `drape COMMAND --help` list the commands and their options)"
    )
}

/// Environment variables drape reads, checked before any command starts: a value drape would otherwise
/// have to ignore is bad input.
fn check_environment() -> Result<(), CliError> {
    drape_integrate::memory_override().map(|_| ()).map_err(|v| {
        CliError::Input(format!(
            "DRAPE_MEMORY_AVAILABLE = {v:?} is not a memory size; give the memory `solver = \"auto\"` may \
             plan with in GB (1e9 bytes) as a positive number, e.g. DRAPE_MEMORY_AVAILABLE=8, or unset it to \
             use the machine's available memory"
        ))
    })
}
