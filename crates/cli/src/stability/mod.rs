//! `drape stability`: the stiffness x time-step stability study (docs/stability.md).
//!
//! The study (cells, their classification, the critical time steps and their bisection) is
//! drape-study's [`drape_study::stability`]; this module turns the options into a [`StabilitySpec`],
//! checks the output directory before anything runs, draws the progress bar, and writes the outputs
//! (atomic, only at the end): `stability.json` (parameters, scene echo, every cell, every critical row),
//! `stability.csv` (cells), `critical.csv`, `stability.svg` (one panel per integrator). A directory
//! holding an earlier `stability.json` is refused unless `--force`.

mod plot;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use drape_study::SceneSource;
use drape_study::stability::{self, Scheme, StabilitySpec, Sweep};

use crate::args::StabilityArgs;
use crate::error::CliError;
use crate::outdir::{OutputDir, write_text};
use crate::progress::StudyBar;

/// Runs `drape stability`.
///
/// # Errors
/// [`CliError::Input`] (exit 2) for bad input, before anything is run or written; [`CliError::Failed`]
/// (exit 1) if an output cannot be written.
pub fn stability(args: StabilityArgs) -> Result<ExitCode, CliError> {
    let scene_path = args.scene.clone();
    let scene = SceneSource::from_file(&scene_path)?;
    let integrators = match &args.integrators {
        None => None,
        Some(names) => Some(
            names
                .iter()
                .map(|n| {
                    Scheme::parse(n.trim()).ok_or_else(|| {
                        CliError::Input(format!(
                            "--integrators: unknown integrator `{n}`; allowed: forward-euler, \
                             symplectic-euler, backward-euler, baraff-witkin, bdf2, baseline"
                        ))
                    })
                })
                .collect::<Result<Vec<Scheme>, CliError>>()?,
        ),
    };
    let spec = StabilitySpec {
        sweep: match (&args.young, &args.spring_k) {
            (Some(v), _) => Some(Sweep::Young(v.clone())),
            (None, Some(v)) => Some(Sweep::SpringK(v.clone())),
            (None, None) => None,
        },
        dt: args.dt.clone(),
        integrators,
        steps: args.steps,
        perturbation: args.perturbation,
        bisect: args.bisect,
    };
    // The output directory: checked now, created at the end.
    let out = OutputDir::validate(args.out.clone().unwrap_or_else(|| default_out(&scene_path)))?;
    out.refuse_reuse(args.force, OUTPUTS, false)?;
    let bar = StudyBar::new("cell", args.quiet);
    let study = stability::run(&spec, &scene, &bar)?;

    let root = out.root();
    std::fs::create_dir_all(root)
        .map_err(|e| CliError::Failed(format!("cannot create {}: {e}", root.display())))?;
    let json = study.to_json().map_err(CliError::failed)?;
    let svg = plot::svg(&study)?;
    write_text(&root.join("stability.csv"), &study.cells_csv())?;
    write_text(&root.join("critical.csv"), &study.critical_csv())?;
    write_text(&root.join("stability.svg"), &svg)?;
    write_text(&root.join("stability.json"), &json)?;
    if !args.quiet {
        print!("{}", study.table());
        println!(
            "drape: wrote {}/{{stability.json,stability.csv,critical.csv,stability.svg}}",
            root.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// What `drape stability` writes (and, without `--force`, refuses to overwrite).
const OUTPUTS: &[&str] = &[
    "stability.json",
    "stability.csv",
    "critical.csv",
    "stability.svg",
];

fn default_out(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into());
    PathBuf::from("drape-out").join(format!("{stem}-stability"))
}
