//! The raw command line, as clap parses it. Nothing here is validated beyond its type: [`crate::config`]
//! turns it into a configuration that the commands can trust.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// Energy-based cloth and thin-shell simulation on triangle meshes.
#[derive(Debug, Parser)]
#[command(name = "drape", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate a scene and write its frames, final state and summary.
    Run(RunArgs),
    /// Check every term's derivatives: AD against one-ring finite differences, hand-derived and reduced AD.
    Check(CheckArgs),
    /// Print the sizes of a scene: vertices, triangles, hinges, DOFs, terms, mass, critical time step.
    Info(InfoArgs),
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene file (TOML). Without one, runs the embedded default scene (docs/scenes/default.toml).
    pub scene: Option<PathBuf>,

    /// Output directory [default: drape-out/<scene file stem>, or drape-out/default].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Run the springs-only scene through drape-springs' own mass-spring integrator (the baseline)
    /// instead of the energy pipeline.
    #[arg(long)]
    pub baseline: bool,

    /// Take this many time steps instead of the scene's duration / dt (dynamic scenes only).
    #[arg(long, value_name = "N")]
    pub steps: Option<u64>,

    /// Print nothing on success (errors still go to stderr); no progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The scene file (TOML). Without one, checks the embedded default scene.
    pub scene: Option<PathBuf>,

    /// Check at most this many vertices per term (evenly spread over the mesh).
    #[arg(long, value_name = "N", default_value_t = 200)]
    pub max_vertices: usize,

    /// Amplitude of the perturbed state, relative to each vertex's length scale.
    #[arg(long, value_name = "A", default_value_t = 0.05)]
    pub amplitude: f64,

    /// Seed of the perturbation.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,

    /// Pass threshold of the finite-difference comparisons (gradient and Hessian, relative error at
    /// the best step).
    #[arg(long, value_name = "T", default_value_t = 1e-6)]
    pub fd_tolerance: f64,
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The scene file (TOML). Without one, describes the embedded default scene.
    pub scene: Option<PathBuf>,
}
