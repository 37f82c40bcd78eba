//! `drape run --resume DIR [--steps N]`: continue a stopped run from its checkpoint, to the same final
//! state as an uninterrupted run, bit for bit.
//!
//! **Everything is checked before anything is touched.** The directory, its summary (when there is one:
//! a run killed with SIGKILL has none and is still resumable), the checkpoint (magic, format version,
//! checksum, sizes), the drape version that wrote it, the scene (read again from the file the run was
//! started with, which must hash the same: a scene edited since would continue another simulation), the
//! mesh (vertex count and hash), the pipeline, integrator and time step, the integrator history, the
//! records of `record.bin` the checkpoint covers (their hash) and the frames they list. Any mismatch exits with 2 naming the problem and the fix, and leaves the
//! directory as it was.
//!
//! **Then the run is put back exactly as it was at the checkpoint.** Frames newer than the checkpoint
//! are dropped, `record.bin` is cut back to the records it covers and the PVD index is rewritten from
//! them; the stale final.vtu and
//! summary.json go (a run in progress has neither). A step reads the state, the integrator's history and
//! what the model derived from the run's *first* state: the pins' anchors (their positions at `t = 0`)
//! and, for the explicit schemes, the energy monitor's reference. The last two are rebuilt by taking the
//! run's first step again, from the scene's initial state, on a scratch copy: the same code on the same
//! input as the original run, so they are the same bits (restoring them by inverting the pin motions at
//! the checkpoint's time would round). Then the checkpoint's state and history are restored and the
//! time loop continues from the checkpoint's step. Everything else a step uses is rebuilt within the
//! step (Newton starts from `x_n + h v_n`, its regularisation shift is recomputed on the first
//! non-positive pivot of each step, conjugate gradients start from zero), so nothing else carries over.
//!
//! The summary of the resumed run covers the whole run: the frames and energies of both parts, Newton
//! statistics summed over every step, the contact figures (recomputed from the frames' contact tallies
//! in `record.bin`, which cover every step up to the checkpoint: [`crate::contact`]), and
//! `resumed_from_step`. drape-integrate's own step counter (in its
//! error messages) counts from the resumed start; the summary's counts are the run's.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use drape_integrate::{Integrator, State};
use drape_mesh::io::PvdIndex;
use drape_springs::{SymplecticEuler, SymplecticEulerParams};

use crate::args::RunArgs;
use crate::baseline::SpringsStepper;
use crate::checkpoint::{self, Checkpoint, RecordLog};
use crate::config::{Pipeline, RunConfig};
use crate::contact::ContactTally;
use crate::driver::{Outcome, Plan, Start, Status};
use crate::error::CliError;
use crate::interrupt;
use crate::outdir::OutputDir;
use crate::pipeline::EnergyStepper;
use crate::progress::Progress;
use crate::run::{self, BASELINE, CheckpointPlan};

/// Runs `drape run --resume DIR`.
///
/// # Errors
/// [`CliError::Input`] for a directory that cannot be resumed, before anything is touched;
/// [`CliError::Failed`] when the directory cannot be put back or the summary cannot be written.
pub fn resume(dir: &Path, steps: Option<u64>, quiet: bool) -> Result<ExitCode, CliError> {
    let start = Instant::now();
    let ckpt = read_checkpoint(dir)?;
    let h = &ckpt.header;
    let args = RunArgs {
        scene: h.scene.path.as_ref().map(PathBuf::from),
        out: Some(dir.to_path_buf()),
        baseline: h.pipeline == "baseline",
        steps: Some(steps.unwrap_or(h.steps_planned)),
        // the directory is this run's own: the reuse check does not apply
        force: true,
        resume: None,
        quiet,
    };
    let scene_name = h
        .scene
        .path
        .clone()
        .unwrap_or_else(|| "the embedded default scene".into());
    let edited = |now: &str| {
        CliError::Input(format!(
            "{scene_name} changed since the run in {} started (text hash {now}, the checkpoint's {}): \
             restore the scene as it was, or start a new run with drape run SCENE --out {} --force",
            dir.display(),
            h.scene.text_hash,
            dir.display()
        ))
    };
    // The scene's text first, so that an edited scene is reported as such rather than as whatever the
    // edit breaks; the text drape-scene reads is checked again below.
    let text = match &h.scene.path {
        Some(p) => std::fs::read_to_string(p).map_err(|e| {
            CliError::Input(format!(
                "the scene of the run in {}, {p}, cannot be read ({e}): put it back (a resume reads the \
                 scene from where the run found it)",
                dir.display()
            ))
        })?,
        None => crate::config::DEFAULT_SCENE.to_string(),
    };
    let text_hash = checkpoint::text_hash(&text);
    if text_hash != h.scene.text_hash {
        return Err(edited(&text_hash));
    }
    let RunConfig {
        mut loaded,
        pipeline,
        steps: target,
        every,
        fields,
        format,
        out,
        quiet,
    } = RunConfig::new(args)?;
    let text_hash = checkpoint::text_hash(loaded.scene.echo());
    if text_hash != h.scene.text_hash {
        return Err(edited(&text_hash));
    }
    let mesh = loaded.scene.mesh().clone();
    // the checkpoint's state has one entry per node: the vertices, then a midedge shell's directors
    let nodes = loaded.scene.model().num_nodes();
    if nodes != h.vertices || checkpoint::mesh_hash(&mesh) != h.scene.mesh_hash {
        return Err(CliError::Input(format!(
            "the mesh of {scene_name} is not the one the run in {} started with (it has {} nodes now and \
             had {} then, or the same count at other positions): restore the mesh file, or start a new run \
             with --force",
            dir.display(),
            nodes,
            h.vertices
        )));
    }
    let dt = match &pipeline {
        Pipeline::Energy { dt } | Pipeline::Baseline { dt, .. } => *dt,
        Pipeline::Static => unreachable!("RunConfig refuses --steps on a static scene"),
    };
    if dt.to_bits() != h.dt.0.to_bits() {
        return Err(CliError::Input(format!(
            "the checkpoint in {} was written with dt = {:?} s and the scene now has {dt:?} s: start a new run",
            dir.display(),
            h.dt.0
        )));
    }
    let k = h.step;
    if k >= target {
        return Err(CliError::Input(if steps.is_none() {
            format!(
                "the run in {} is complete: it took all {target} planned steps; give --steps N with N > \
                 {target} to continue it further",
                dir.display()
            )
        } else {
            format!(
                "the run in {} is already at step {k} (its checkpoint): give --steps larger than {k} to \
                 continue it",
                dir.display()
            )
        }));
    }
    let (frames, energies) = RecordLog::read(&out.record_log(), &h.record).map_err(|m| {
        CliError::Input(format!(
            "{m}: the run in {} cannot be resumed; start a new run with --force",
            dir.display()
        ))
    })?;
    if frames.last().map(|f| f.step) != Some(k) {
        return Err(CliError::Input(format!(
            "{} does not end at the checkpoint's step {k}: start a new run with --force",
            out.record_log().display()
        )));
    }
    for f in &frames {
        if !out.root().join(&f.file).is_file() {
            return Err(CliError::Input(format!(
                "frame {} of the run in {} is missing: the directory was changed by hand; start a new run \
                 with --force",
                f.file,
                dir.display()
            )));
        }
    }
    // The integrator, its history checked before anything is touched.
    let mut integrator: Option<Box<dyn Integrator>> = None;
    if let Pipeline::Energy { .. } = pipeline {
        let mut i = loaded.scene.integrator().ok_or_else(|| {
            CliError::Failed("the scene's dynamic solve has no integrator".into())
        })?;
        if i.name() != h.integrator {
            return Err(CliError::Input(format!(
                "the checkpoint in {} is of a {} run, and the scene now uses {}: start a new run",
                dir.display(),
                h.integrator,
                i.name()
            )));
        }
        i.set_history(&ckpt.history).map_err(|e| {
            CliError::Input(format!(
                "{}: the integrator history does not fit {}: {e}; start a new run with --force",
                out.checkpoint().display(),
                i.name()
            ))
        })?;
        integrator = Some(i);
    } else if !ckpt.history.is_empty() {
        return Err(CliError::Input(format!(
            "{}: a baseline checkpoint with an integrator history: start a new run with --force",
            out.checkpoint().display()
        )));
    }

    // ---- validated: put the directory back as it was at the checkpoint
    if let Err(e) = interrupt::install()
        && !quiet
    {
        eprintln!("drape: warning: {e}; Ctrl-C will end the run without a summary");
    }
    let failed = |p: &Path, e: std::io::Error| {
        CliError::Failed(format!("cannot prepare {}: {e}", p.display()))
    };
    out.remove_frames_after(k)?;
    for p in [out.final_vtu(), out.summary()] {
        if p.is_file() {
            std::fs::remove_file(&p).map_err(|e| failed(&p, e))?;
        }
    }
    std::fs::create_dir_all(out.frames_dir()).map_err(|e| failed(&out.frames_dir(), e))?;
    let log_error = |e: String| CliError::Failed(format!("preparing the record log: {e}"));
    let (start_at, log) = if k == 0 {
        // nothing but frame 0: the resumed run is the run itself, frame 0 written again
        let contact = loaded.scene.model().potential().has_state_dependent();
        (
            Start::fresh(&out),
            RecordLog::fresh(out.record_log(), contact).map_err(log_error)?,
        )
    } else {
        let mut index = PvdIndex::new(out.pvd());
        for f in &frames {
            index
                .push(f.time, &f.file)
                .map_err(|e| CliError::Failed(format!("rewriting {}: {e}", out.pvd().display())))?;
        }
        let newton = h.record.newton.unpack();
        let timing = h.record.timing.clone();
        // the steps up to the checkpoint, as its frames tallied them
        let contact = h.record.contact.then(|| {
            let mut tally = ContactTally::default();
            for e in &energies {
                tally.merge(&e.contact.unwrap_or_default());
            }
            tally
        });
        let log = RecordLog::reopen(out.record_log(), &h.record).map_err(log_error)?;
        let start = Start {
            step: k,
            outcome: Outcome {
                status: Status::Completed,
                steps_completed: k,
                frames,
                energies,
                newton,
                timing,
                contact,
            },
            index,
        };
        (start, log)
    };
    let plan = Plan {
        steps: target,
        every,
        fields,
        format,
    };
    let state = State {
        x: ckpt.x.clone(),
        v: ckpt.v.clone(),
        t: h.time.0,
    };
    let progress = Progress::new(target, !quiet);
    let ran = match pipeline {
        Pipeline::Energy { dt } => {
            let mut integrator = integrator.expect("built above");
            let scene = &mut loaded.scene;
            if let Some(picked) = &h.auto_picked {
                // solver = "auto" chose by the memory the first run had: keep its choice
                scene.model_mut().set_auto_choice(picked == "cholesky");
            }
            if k > 0 {
                // Rebuild what the model derives from the run's first state (pins' anchors, the
                // explicit energy monitor) by the very step that built it, then restore the history
                // that step overwrote.
                let mut scratch = scene.initial_state();
                integrator
                    .step(scene.model_mut(), &mut scratch, dt)
                    .map_err(|e| {
                        CliError::Failed(format!(
                            "re-taking the run's first step to rebuild its start failed: {e}"
                        ))
                    })?;
                integrator
                    .set_history(&ckpt.history)
                    .map_err(CliError::failed)?;
                // that step left a factor behind; the uninterrupted run dropped its own at this frame
                scene.model_mut().drop_factor();
            }
            // what the contact terms carried to this frame (the barrier's balanced stiffness), which the
            // re-taken step above has just overwritten
            scene
                .model_mut()
                .potential_mut()
                .restore_persistent_state(&ckpt.terms)
                .map_err(|e| {
                    CliError::Input(format!(
                        "{}: the contact terms' state does not fit the scene: {e}; start a new run with --force",
                        out.checkpoint().display()
                    ))
                })?;
            let ident = h.scene.clone();
            let name = integrator.name().to_string();
            let mut stepper = EnergyStepper::new(scene.model_mut(), Some(integrator), state, dt);
            let plan_ckpt = CheckpointPlan::new("energy", name, dt, target, ident, start);
            run::run_dynamic(
                &mesh,
                &mut stepper,
                &plan,
                &out,
                start_at,
                log,
                &plan_ckpt,
                &progress,
            )
        }
        Pipeline::Baseline { system, dt } => {
            let euler =
                SymplecticEuler::new(SymplecticEulerParams { h: dt }).map_err(CliError::input)?;
            let springs_state = drape_springs::State {
                x: state.x,
                v: state.v,
                t: state.t,
            };
            let mut stepper = SpringsStepper::new(*system, euler, springs_state);
            let plan_ckpt = CheckpointPlan::new(
                "baseline",
                BASELINE.into(),
                dt,
                target,
                h.scene.clone(),
                start,
            );
            run::run_dynamic(
                &mesh,
                &mut stepper,
                &plan,
                &out,
                start_at,
                log,
                &plan_ckpt,
                &progress,
            )
        }
        Pipeline::Static => unreachable!("refused above"),
    };
    progress.finish();
    let mut ran = ran;
    if let Status::Failed(m) = &mut ran.outcome.status
        && k > 0
    {
        m.push_str(&format!(
            " [resumed from step {k}: a step number inside the integrator's message counts from the resume]"
        ));
    }
    loaded.file = h.scene.file.as_ref().map(PathBuf::from);
    run::finish(
        &loaded,
        ran,
        target,
        Some(every),
        &out,
        start,
        Some(k),
        quiet,
    )
}

/// The checkpoint of the run in `dir`, after checking the directory and its summary.
fn read_checkpoint(dir: &Path) -> Result<Checkpoint, CliError> {
    if !dir.is_dir() {
        return Err(CliError::Input(format!(
            "--resume {}: no such directory: give the --out directory of the run to continue",
            dir.display()
        )));
    }
    let out = OutputDir::validate(dir.to_path_buf())?;
    let version = env!("CARGO_PKG_VERSION");
    let summary = out.summary();
    if summary.is_file() {
        let text = std::fs::read_to_string(&summary)
            .map_err(|e| CliError::Input(format!("cannot read {}: {e}", summary.display())))?;
        let s: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
            CliError::Input(format!(
                "{} is not valid JSON ({e}): it was not written by drape; start a new run with --force",
                summary.display()
            ))
        })?;
        if s["command"] != "run" {
            return Err(CliError::Input(format!(
                "{} is not the summary of a drape run: give the --out directory of a drape run",
                summary.display()
            )));
        }
        if s["pipeline"] == "static" {
            return Err(CliError::Input(format!(
                "{} holds a static solve, which has no time steps to continue: run it again with drape run \
                 SCENE --out {} --force",
                dir.display(),
                dir.display()
            )));
        }
        if s["drape_version"] != version {
            return Err(CliError::Input(format!(
                "the run in {} was written by drape {}, and this is drape {version}: resume it with that \
                 drape, or start a new run with --force",
                dir.display(),
                s["drape_version"]
            )));
        }
    }
    let path = out.checkpoint();
    if !path.is_file() {
        return Err(CliError::Input(format!(
            "{} has no checkpoint ({}): it is not a drape run directory, or its run wrote no frame; start \
             the run again with drape run SCENE --out {} --force",
            dir.display(),
            crate::outdir::CHECKPOINT,
            dir.display()
        )));
    }
    let ckpt = Checkpoint::read(&path)?;
    if ckpt.header.drape_version != version {
        return Err(CliError::Input(format!(
            "{} was written by drape {}, and this is drape {version}: resume it with that drape, or start \
             a new run with --force",
            path.display(),
            ckpt.header.drape_version
        )));
    }
    if !matches!(ckpt.header.pipeline.as_str(), "energy" | "baseline") {
        return Err(CliError::Input(format!(
            "{}: unknown pipeline {:?}: start a new run with --force",
            path.display(),
            ckpt.header.pipeline
        )));
    }
    Ok(ckpt)
}
