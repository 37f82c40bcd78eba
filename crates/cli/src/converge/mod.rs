//! `drape converge`: convergence studies that report error against run time (docs/converge.md).
//!
//! The study itself (its points, running them, errors, the Richardson reference, observed orders,
//! merging shards) is drape-study's [`drape_study::converge`]; this module is what a person at a
//! terminal needs around it: the options turned into a [`ConvergeSpec`], the output directory checked
//! before anything runs (and refused if it holds another study, unless `--force`), a progress bar, the
//! files written at the end (study.csv, study.json, study.svg, each atomically, so a failed study
//! leaves nothing behind) and the table printed.
//!
//! **Job arrays.** `--shard K/N` runs the points with `index % N == K` and writes a partial study.json;
//! `--merge DIR...` reads the partial studies and writes the same outputs as an unsharded run, with the
//! same errors bit for bit (values round-trip through JSON exactly: drape-study's `json`).

mod plot;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use drape_study::SceneSource;
use drape_study::converge::{self, ConvergeSpec, ConvergeStudy, Probe, ReferenceChoice, Shard};

use crate::args::ConvergeArgs;
use crate::error::CliError;
use crate::outdir::OutputDir;
use crate::progress::StudyBar;

/// Runs `drape converge`.
///
/// # Errors
/// [`CliError::Input`] (exit 2) for bad options, scenes, probes and references, before anything is run
/// or written; [`CliError::Failed`] (exit 1) when a point's solve fails or an output cannot be written.
pub fn converge(args: ConvergeArgs) -> Result<ExitCode, CliError> {
    if !args.merge.is_empty() {
        return merge(args);
    }
    let scene_path = args
        .scene
        .clone()
        .ok_or_else(|| CliError::Input("give a scene file, or --merge DIR...".into()))?;
    if args.jobs == 0 {
        return Err(CliError::Input(
            "--jobs 0 runs nothing: give --jobs 1 or more".into(),
        ));
    }
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let scene = SceneSource::from_file(&scene_path)?;
    let spec = ConvergeSpec {
        refine: args.refine.clone(),
        dt: args.dt.clone(),
        probe: args.probe.as_deref().map(Probe::parse).transpose()?,
        reference: ReferenceChoice::parse(&args.reference),
        jobs: args.jobs,
        shard,
        ..ConvergeSpec::default()
    };
    let out_dir = args.out.clone().unwrap_or_else(|| default_out(&scene_path));
    let out = OutputDir::validate(out_dir)?;
    out.refuse_reuse(args.force, STUDY_OUTPUTS, false)?;
    let bar = StudyBar::new("point", args.quiet);
    let plan = converge::plan(&spec, &scene, &bar)?;
    let study = plan.run(&bar)?;
    finish(study, &out, args.quiet)
}

/// Writes a study's outputs (a shard's study.json, or a whole study's three files) and prints the table.
fn finish(study: ConvergeStudy, out: &OutputDir, quiet: bool) -> Result<ExitCode, CliError> {
    let dir = out.root();
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::Failed(format!("cannot create {}: {e}", dir.display())))?;
    let json = study.to_json().map_err(CliError::failed)?;
    if let Some(shard) = &study.shard {
        crate::outdir::write_text(&dir.join("study.json"), &json)?;
        if !quiet {
            println!(
                "drape: shard {shard}: ran {} of {} points; wrote {}/study.json (combine the shards \
                 with drape converge --merge)",
                study.points.len(),
                study.header.points_total,
                dir.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let svg = plot::svg(&study)?;
    crate::outdir::write_text(&dir.join("study.csv"), &study.csv())?;
    crate::outdir::write_text(&dir.join("study.json"), &json)?;
    crate::outdir::write_text(&dir.join("study.svg"), &svg)?;
    if !quiet {
        print!("{}", study.table());
        println!("drape: wrote {}/study.{{csv,json,svg}}", dir.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// `drape converge --merge DIR...`.
fn merge(args: ConvergeArgs) -> Result<ExitCode, CliError> {
    let mut parts = Vec::with_capacity(args.merge.len());
    for dir in &args.merge {
        let path = dir.join("study.json");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            CliError::Input(format!(
                "--merge {}: cannot read {}: {e}; give directories written by drape converge",
                dir.display(),
                path.display()
            ))
        })?;
        let part = ConvergeStudy::from_json(&text).map_err(|e| {
            CliError::Input(format!(
                "{}: not a drape converge study: {e}",
                path.display()
            ))
        })?;
        parts.push((path.display().to_string(), part));
    }
    let study = converge::merge(parts)?;
    let out = args
        .out
        .clone()
        .ok_or_else(|| CliError::Input("--merge needs --out DIR for the combined study".into()))?;
    let out = OutputDir::validate(out)?;
    out.refuse_reuse(args.force, STUDY_OUTPUTS, false)?;
    finish(study, &out, args.quiet)
}

/// What a study writes: a directory holding any of them holds another study, refused without `--force`.
const STUDY_OUTPUTS: &[&str] = &["study.json", "study.csv", "study.svg"];

/// `drape-out/<scene stem>-converge`.
fn default_out(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("drape-out").join(format!("{stem}-converge"))
}
