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
    /// Convergence study: run the scene at several resolutions and/or time steps, report error against
    /// h and against wall time (docs/converge.md).
    Converge(ConvergeArgs),
    /// Stability study: sweep stiffness against time step for every integrator, record stable / unstable /
    /// failed per cell, and measure the explicit critical time step by bisection (docs/stability.md).
    Stability(StabilityArgs),
}

#[derive(Debug, Args)]
// a negative number is a bad value of its option ("invalid digit"), not an unknown option
#[command(allow_negative_numbers = true)]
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

    /// Overwrite an output directory that already holds another run's outputs (without it, such a
    /// directory is refused and left untouched).
    #[arg(long)]
    pub force: bool,

    /// Continue the stopped run in DIR from its last complete checkpoint (its scene is read from DIR);
    /// the final state equals an uninterrupted run's bit for bit.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "out", "baseline", "force"])]
    pub resume: Option<PathBuf>,

    /// Print nothing on success (errors still go to stderr); no progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Debug, Args)]
// a negative number is a bad value of its option ("invalid digit"), not an unknown option
#[command(allow_negative_numbers = true)]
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

#[derive(Debug, Args)]
// a negative number is a bad value of its option ("invalid digit"), not an unknown option
#[command(allow_negative_numbers = true)]
pub struct ConvergeArgs {
    /// The scene file (TOML); not with --merge.
    #[arg(required_unless_present = "merge", conflicts_with = "merge")]
    pub scene: Option<PathBuf>,

    /// Refinement levels: grid cells along x (cells [a, b] become [n, n*b/a]), e.g. 8,16,32.
    #[arg(
        long,
        value_name = "N,N,...",
        value_delimiter = ',',
        conflicts_with = "merge"
    )]
    pub refine: Vec<usize>,

    /// Time steps (s), e.g. 1e-2,5e-3; with --refine, paired level by level.
    #[arg(
        long,
        value_name = "DT,DT,...",
        value_delimiter = ',',
        conflicts_with = "merge"
    )]
    pub dt: Vec<f64>,

    /// What errors are measured against: analytic (the scene's `[reference] value`) or finest.
    #[arg(
        long,
        value_name = "REF",
        default_value = "finest",
        conflicts_with = "merge"
    )]
    pub reference: String,

    /// The measured quantity: vertex:X,Y,Z, energy, energy:TERM or max-displacement
    /// [default: the scene's `[reference] probe`].
    #[arg(long, value_name = "PROBE", conflicts_with = "merge")]
    pub probe: Option<String>,

    /// Output directory [default: drape-out/<scene file stem>-converge].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Run this many points in parallel (their timings are then marked concurrent).
    #[arg(long, value_name = "N", default_value_t = 1, conflicts_with = "merge")]
    pub jobs: usize,

    /// Run only shard K of N (the points i with i mod N = K) and write a partial study.json.
    #[arg(long, value_name = "K/N", conflicts_with = "merge")]
    pub shard: Option<String>,

    /// Combine the partial studies in these directories into one study (written to --out).
    #[arg(long, value_name = "DIR", num_args = 1..)]
    pub merge: Vec<PathBuf>,

    /// Overwrite an output directory that already holds another study (study.json, .csv, .svg);
    /// without it, such a directory is refused and left untouched.
    #[arg(long)]
    pub force: bool,

    /// Print nothing on success (errors still go to stderr); no progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Debug, Args)]
// a negative number is a bad value of its option ("invalid digit"), not an unknown option
#[command(allow_negative_numbers = true)]
pub struct StabilityArgs {
    /// The scene file (TOML) whose stiffness and time step are swept.
    pub scene: PathBuf,

    /// Young's moduli (Pa) to sweep: set on every `[[energy]]` entry that has `young`
    /// [default: 1e2,1e3,...,1e8 for a scene with `young`].
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "E,E,...",
        conflicts_with = "spring_k"
    )]
    pub young: Option<Vec<f64>>,

    /// Structural spring stiffnesses (N/m) to sweep on the `springs` entry; shear and bend are scaled by
    /// the same factor [default: 1e2,1e3,...,1e8 for a springs-only scene].
    #[arg(long = "spring-k", value_delimiter = ',', value_name = "K,K,...")]
    pub spring_k: Option<Vec<f64>>,

    /// Time steps (s) to sweep [default: 1e-5,1e-4,...,1e-1].
    #[arg(long, value_delimiter = ',', value_name = "DT,...")]
    pub dt: Option<Vec<f64>>,

    /// Integrators to sweep: forward-euler, symplectic-euler, backward-euler, baraff-witkin, bdf2, and
    /// baseline (drape-springs' own symplectic Euler, springs-only scenes) [default: all five, plus
    /// baseline for a springs-only scene].
    #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
    pub integrators: Option<Vec<String>>,

    /// Steps per cell.
    #[arg(long, default_value_t = 200, value_name = "N")]
    pub steps: usize,

    /// Also measure each explicit integrator's critical time step by bisection on log(dt), at every
    /// stiffness, and compare it with the estimate 2 / omega_max.
    #[arg(long)]
    pub bisect: bool,

    /// Amplitude of the seeded initial perturbation of the free vertices, relative to the mean rest
    /// edge length.
    #[arg(long, default_value_t = 1e-3, value_name = "A")]
    pub perturbation: f64,

    /// Output directory [default: drape-out/<scene file stem>-stability].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Overwrite an output directory that already holds another study.
    #[arg(long)]
    pub force: bool,

    /// Print nothing on success (errors still go to stderr); no progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}
