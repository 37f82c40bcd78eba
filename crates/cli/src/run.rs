//! `drape run`: validate, create the output directory, step (or solve), write the final state and the
//! summary, and choose the exit code. `--resume DIR` goes to [`crate::resume`], which shares the time loop
//! and the ending with a fresh run ([`run_dynamic`], [`finish`]).

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use drape_integrate::solve_static;
use drape_mesh::TriMesh;
use drape_springs::{MassSpring, SymplecticEuler, SymplecticEulerParams};

use crate::args::RunArgs;
use crate::baseline::SpringsStepper;
use crate::checkpoint::{self, Checkpoint, Exact, FORMAT_VERSION, Header, RecordLog, SceneId};
use crate::config::{LoadedScene, Pipeline, RunConfig};
use crate::contact::{ContactTally, StepContact};
use crate::driver::{self, FrameTarget, Outcome, Plan, PointField, Start, Status, Stepper};
use crate::error::{CliError, exit};
use crate::interrupt;
use crate::outdir::OutputDir;
use crate::pipeline::EnergyStepper;
use crate::progress::Progress;
use crate::resume;
use crate::summary::{
    self, EnergyRecord, LinearSystemRecord, NewtonStats, SceneRecord, Summary, Timing,
};

/// What a pipeline produced, before the summary is assembled.
pub struct Ran {
    pipeline: &'static str,
    integrator: Option<String>,
    dt: Option<f64>,
    time: f64,
    pub outcome: Outcome,
    static_report: Option<serde_json::Value>,
    linear_system: Option<LinearSystemRecord>,
    final_written: bool,
}

/// Runs `drape run`.
///
/// # Errors
/// [`CliError::Input`] before anything is written; [`CliError::Failed`] if the output directory or the
/// summary cannot be written. A failed or interrupted run is not an `Err`: it writes its summary, says
/// what happened on stderr and returns exit code 1 or 130.
pub fn run(args: RunArgs) -> Result<ExitCode, CliError> {
    if let Some(dir) = args.resume {
        return resume::resume(&dir, args.steps, args.quiet);
    }
    let start = Instant::now();
    let RunConfig {
        mut loaded,
        pipeline,
        steps,
        every,
        fields,
        format,
        out,
        quiet,
    } = RunConfig::new(args)?;
    if let Err(e) = interrupt::install()
        && !quiet
    {
        eprintln!("drape: warning: {e}; Ctrl-C will end the run without a summary");
    }
    let is_static = matches!(pipeline, Pipeline::Static);
    out.create(!is_static)?;
    let plan = Plan {
        steps,
        every,
        fields,
        format,
    };
    let mesh = loaded.scene.mesh().clone();
    let progress = Progress::new(steps, !quiet);
    let ran = match pipeline {
        Pipeline::Static => run_static(&mut loaded, &mesh, &plan, &out),
        Pipeline::Energy { dt } => {
            let scene = &mut loaded.scene;
            let state = scene.initial_state();
            let integrator = scene.integrator().ok_or_else(|| {
                CliError::Failed("the scene's dynamic solve has no integrator".into())
            })?;
            let name = integrator.name().to_string();
            let ident = scene_id(&loaded.file, scene.echo(), scene.mesh());
            let mut stepper = EnergyStepper::new(scene.model_mut(), Some(integrator), state, dt);
            let ckpt = CheckpointPlan::new("energy", name, dt, steps, ident, start);
            let log = RecordLog::fresh(out.record_log(), stepper.has_contact())
                .map_err(CliError::Failed)?;
            run_dynamic(
                &mesh,
                &mut stepper,
                &plan,
                &out,
                Start::fresh(&out),
                log,
                &ckpt,
                &progress,
            )
        }
        Pipeline::Baseline { system, dt } => {
            let ident = scene_id(&loaded.file, loaded.scene.echo(), loaded.scene.mesh());
            let mut stepper = baseline_stepper(*system, &loaded, dt)?;
            let ckpt = CheckpointPlan::new("baseline", BASELINE.into(), dt, steps, ident, start);
            run_dynamic(
                &mesh,
                &mut stepper,
                &plan,
                &out,
                Start::fresh(&out),
                RecordLog::fresh(out.record_log(), false).map_err(CliError::Failed)?,
                &ckpt,
                &progress,
            )
        }
    };
    progress.finish();
    finish(
        &loaded,
        ran,
        steps,
        (!is_static).then_some(every),
        &out,
        start,
        None,
        quiet,
    )
}

/// The integrator name the baseline pipeline reports.
pub const BASELINE: &str = "drape-springs symplectic-euler";

/// Assembles and writes the summary of a run (fresh or resumed), says what happened and picks the exit
/// code.
#[allow(clippy::too_many_arguments)]
pub fn finish(
    loaded: &LoadedScene,
    ran: Ran,
    steps: u64,
    output_every: Option<u64>,
    out: &OutputDir,
    start: Instant,
    resumed_from_step: Option<u64>,
    quiet: bool,
) -> Result<ExitCode, CliError> {
    let is_static = output_every.is_none();

    let mut timing = ran.outcome.timing.clone();
    timing.total += start.elapsed().as_secs_f64();
    let status = ran.outcome.status.clone();
    let record = Summary {
        drape_version: env!("CARGO_PKG_VERSION"),
        command: "run",
        scene: SceneRecord {
            name: loaded.short_name(),
            file: loaded.file.as_ref().map(|f| f.display().to_string()),
            echo: serde_json::Value::String(loaded.scene.echo().to_string()),
        },
        pipeline: ran.pipeline,
        integrator: ran.integrator,
        status: status.describe(),
        dt: ran.dt,
        steps_planned: steps,
        steps_completed: ran.outcome.steps_completed,
        time: ran.time,
        output_every,
        frames: ran.outcome.frames,
        energies: ran.outcome.energies,
        newton: ran.outcome.newton,
        timing,
        static_report: ran.static_report,
        contact: ran.outcome.contact.map(|t| t.run_record()),
        linear_system: ran.linear_system,
        final_state: ran.final_written.then(|| "final.vtu".to_string()),
        resumed_from_step,
    };
    summary::write(&out.summary(), &record)?;

    let dir = out.root().display();
    Ok(match status {
        Status::Completed => {
            if !quiet {
                if is_static {
                    println!(
                        "drape: solved {} statically; wrote {dir}",
                        record.scene.name
                    );
                } else if let Some(k) = resumed_from_step {
                    println!(
                        "drape: resumed {} from step {k} and ran it to step {} ({} frames in all); wrote {dir}",
                        record.scene.name,
                        record.steps_completed,
                        record.frames.len()
                    );
                } else {
                    println!(
                        "drape: ran {} for {} steps ({} frames); wrote {dir}",
                        record.scene.name,
                        record.steps_completed,
                        record.frames.len()
                    );
                }
            }
            ExitCode::SUCCESS
        }
        Status::Interrupted(n) => {
            eprintln!(
                "drape: interrupted at step {n} of {steps}; {} complete frames, final.vtu and summary.json \
                 are in {dir}; continue it with drape run --resume {dir}",
                record.frames.len()
            );
            ExitCode::from(exit::INTERRUPTED)
        }
        Status::Failed(m) => {
            eprintln!(
                "drape: error: the run failed: {m}\n  the frames finished before it and summary.json are in {dir}"
            );
            ExitCode::from(exit::FAILED)
        }
    })
}

/// The baseline's stepper: the scene's cloth as drape-springs builds it, from the scene's initial state.
pub fn baseline_stepper(
    system: MassSpring,
    loaded: &LoadedScene,
    dt: f64,
) -> Result<SpringsStepper, CliError> {
    let euler = SymplecticEuler::new(SymplecticEulerParams { h: dt }).map_err(CliError::input)?;
    let initial = loaded.scene.initial_state();
    let state = drape_springs::State {
        x: initial.x,
        v: initial.v,
        t: initial.t,
    };
    Ok(SpringsStepper::new(system, euler, state))
}

/// The fields of final.vtu: `displacement` first, then the scene's others.
fn final_fields(fields: &[PointField]) -> Vec<PointField> {
    let mut all = vec![PointField::Displacement];
    all.extend(fields.iter().filter(|&&f| f != PointField::Displacement));
    all
}

/// What every checkpoint of a run repeats: which run it is.
pub struct CheckpointPlan {
    pipeline: &'static str,
    integrator: String,
    dt: f64,
    steps_planned: u64,
    scene: SceneId,
    /// When this process started (the wall time of earlier parts is in the outcome's `timing.total`).
    start: Instant,
}

impl CheckpointPlan {
    pub fn new(
        pipeline: &'static str,
        integrator: String,
        dt: f64,
        steps_planned: u64,
        scene: SceneId,
        start: Instant,
    ) -> CheckpointPlan {
        CheckpointPlan {
            pipeline,
            integrator,
            dt,
            steps_planned,
            scene,
            start,
        }
    }

    /// The checkpoint of `stepper` at `step`, with the totals of `outcome` so far and the records of
    /// `log`.
    fn checkpoint(
        &self,
        stepper: &dyn Stepper,
        step: u64,
        outcome: &Outcome,
        log: &RecordLog,
    ) -> Checkpoint {
        let history = stepper.history();
        let terms = stepper.term_state();
        let mut timing = outcome.timing.clone();
        timing.total += self.start.elapsed().as_secs_f64();
        Checkpoint {
            header: Header {
                format_version: FORMAT_VERSION,
                drape_version: env!("CARGO_PKG_VERSION").into(),
                pipeline: self.pipeline.into(),
                integrator: self.integrator.clone(),
                step,
                time: Exact(stepper.time()),
                dt: Exact(self.dt),
                steps_planned: self.steps_planned,
                vertices: stepper.state_positions().len(),
                scene: self.scene.clone(),
                history_len: history.len(),
                terms_len: terms.len(),
                record: log.record(&outcome.newton, &timing),
                auto_picked: stepper
                    .factor_info()
                    .and_then(|i| i.auto)
                    .map(|a| if a.picked_cholesky { "cholesky" } else { "pcg" }.into()),
            },
            x: stepper.state_positions().to_vec(),
            v: stepper.state_velocities().to_vec(),
            history,
            terms,
        }
    }
}

/// The identity of the scene a run is of: its file (as given and absolute), and the hashes of its text
/// and its mesh.
pub fn scene_id(file: &Option<std::path::PathBuf>, text: &str, mesh: &TriMesh) -> SceneId {
    let absolute = |p: &Path| {
        std::fs::canonicalize(p)
            .or_else(|_| std::env::current_dir().map(|d| d.join(p)))
            .unwrap_or_else(|_| p.to_path_buf())
    };
    SceneId {
        file: file.as_ref().map(|f| f.display().to_string()),
        path: file.as_ref().map(|f| absolute(f).display().to_string()),
        text_hash: checkpoint::text_hash(text),
        mesh_hash: checkpoint::mesh_hash(mesh),
    }
}

/// The time loop from `start`, with a record appended to `log` and a checkpoint after each frame, then
/// final.vtu.
#[allow(clippy::too_many_arguments)]
pub fn run_dynamic(
    mesh: &TriMesh,
    stepper: &mut dyn Stepper,
    plan: &Plan,
    out: &OutputDir,
    start: Start,
    mut log: RecordLog,
    ckpt: &CheckpointPlan,
    progress: &Progress,
) -> Ran {
    let path = out.checkpoint();
    let mut write_checkpoint = |s: &dyn Stepper, step: u64, o: &Outcome| {
        let last = o.energies.last().ok_or("no energy record for the frame")?;
        log.append(last)?;
        ckpt.checkpoint(s, step, o, &log).write(&path)
    };
    let mut outcome = driver::run(mesh, stepper, plan, start, &mut write_checkpoint, progress);
    let mut final_written = false;
    if !matches!(outcome.status, Status::Failed(_)) {
        let start = Instant::now();
        match driver::write_frame(
            mesh,
            stepper,
            &final_fields(&plan.fields),
            plan.format,
            FrameTarget::File(&out.final_vtu()),
        ) {
            Ok(()) => final_written = true,
            Err(e) => outcome.status = Status::Failed(format!("writing final.vtu: {e}")),
        }
        outcome.timing.output += start.elapsed().as_secs_f64();
    }
    Ran {
        pipeline: ckpt.pipeline,
        integrator: Some(ckpt.integrator.clone()),
        dt: Some(ckpt.dt),
        time: stepper.time(),
        outcome,
        static_report: None,
        linear_system: stepper.factor_info().map(LinearSystemRecord::new),
        final_written,
    }
}

fn run_static(loaded: &mut LoadedScene, mesh: &TriMesh, plan: &Plan, out: &OutputDir) -> Ran {
    let scene = &mut loaded.scene;
    let params = scene.static_params().unwrap_or_default();
    let mut state = scene.initial_state();
    let mut outcome = Outcome {
        status: Status::Completed,
        steps_completed: 0,
        frames: Vec::new(),
        energies: Vec::new(),
        newton: NewtonStats::default(),
        timing: Timing::default(),
        contact: scene
            .model()
            .potential()
            .has_state_dependent()
            .then(ContactTally::default),
    };
    let start = Instant::now();
    let result = solve_static(scene.model_mut(), &mut state, &params);
    let mut static_report = None;
    match result {
        Ok(r) => {
            outcome.timing.add_step(
                start.elapsed(),
                r.timings.assembly,
                r.timings.factorization,
                r.timings.solve,
            );
            outcome.newton.add(
                r.newton_iterations as u64,
                r.line_search_backtracks as u64,
                r.residual,
                r.converged,
            );
            outcome
                .newton
                .add_linear(r.factorizations as u64, r.linear_iterations as u64);
            outcome.newton.finish(r.load_steps as u64);
            // the solve counts as one step of the run's contact figures
            if let Some(tally) = &mut outcome.contact {
                tally.add(&StepContact {
                    bounded_steps: r.bounded_steps as u64,
                    smallest_bound: r.smallest_bound,
                    active_set: r.active_set,
                });
            }
            static_report = Some(serde_json::json!({
                // a linear analysis: one solve, `residual` that of the nonlinear equations at its answer
                "linear": params.linear,
                "load_steps": r.load_steps,
                "load_cuts": r.load_cuts,
                "exact_retries": r.exact_retries,
                "load_fraction": r.load_fraction,
                "newton_iterations": r.newton_iterations,
                "residual": r.residual,
                "converged": r.converged,
                "regularizations": r.regularizations,
                "line_search_backtracks": r.line_search_backtracks,
                "factorizations": r.factorizations,
                "cg_iterations": r.linear_iterations,
                "contact": outcome.contact.and_then(|t| t.frame_record()),
            }));
            if !r.converged {
                outcome.status = Status::Failed(format!(
                    "the static solve did not converge: relative residual {:.3e} after {} Newton \
                     iterations over {} load steps ({} cut), at {:.6} of the load; raise `[solve] \
                     max_iterations` or `load_steps`",
                    r.residual, r.newton_iterations, r.load_steps, r.load_cuts, r.load_fraction
                ));
            }
        }
        Err(e) => outcome.status = Status::Failed(format!("static solve: {e}")),
    }
    let t = state.t;
    let linear_system = scene.model_mut().factor_info().map(LinearSystemRecord::new);
    let mut final_written = false;
    if outcome.status == Status::Completed {
        let start = Instant::now();
        let mut stepper = EnergyStepper::new(scene.model_mut(), None, state, 0.0);
        let written = stepper.energies().and_then(|(kinetic, terms)| {
            let mut record = EnergyRecord::new(0, t, kinetic, &terms);
            record.contact = outcome.contact;
            outcome.energies.push(record);
            driver::write_frame(
                mesh,
                &mut stepper,
                &final_fields(&plan.fields),
                plan.format,
                FrameTarget::File(&out.final_vtu()),
            )
        });
        match written {
            Ok(()) => final_written = true,
            Err(e) => outcome.status = Status::Failed(format!("writing final.vtu: {e}")),
        }
        outcome.timing.output += start.elapsed().as_secs_f64();
    }
    Ran {
        pipeline: "static",
        integrator: None,
        dt: None,
        time: t,
        outcome,
        static_report,
        linear_system,
        final_written,
    }
}
