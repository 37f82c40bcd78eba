//! The time loop shared by both pipelines: step, poll Ctrl-C, write a frame and an energy record every
//! N steps, keep the statistics. What a step *is* belongs to a [`Stepper`]: the energy pipeline
//! (drape-integrate) or the mass-spring baseline (drape-springs), so both write exactly the same outputs.

use std::time::{Duration, Instant};

use drape_mesh::TriMesh;
use drape_mesh::io::{Field, PvdIndex, VtuFormat, VtuFrame};
use nalgebra::Vector3;

use crate::contact::{ContactTally, StepContact, progress_detail};
use crate::interrupt;
use crate::outdir::OutputDir;
use crate::progress::Progress;
use crate::summary::{EnergyRecord, FrameRecord, NewtonStats, Timing};

/// What one step reports to the loop. Explicit steppers leave the Newton figures at zero and report
/// `converged = true`.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepStats {
    pub newton_iterations: u64,
    pub line_search_backtracks: u64,
    pub residual: f64,
    pub converged: bool,
    /// Numeric factorisations and CG iterations in the step.
    pub factorizations: u64,
    pub cg_iterations: u64,
    pub assembly: Duration,
    pub factorization: Duration,
    pub solve: Duration,
    /// What the state-dependent terms (contact) reported; all zero and `None` without them.
    pub contact: StepContact,
}

/// A simulation that can be advanced one step at a time and observed between steps.
pub trait Stepper {
    /// Current positions (m), one per mesh vertex.
    fn positions(&self) -> &[Vector3<f64>];
    /// Current velocities (m/s), one per mesh vertex.
    fn velocities(&self) -> &[Vector3<f64>];
    /// The whole state the integrator steps, for a checkpoint: one entry per node (the vertices, then a
    /// midedge shell's director nodes; docs/architecture.md). The vertices' positions by default.
    fn state_positions(&self) -> &[Vector3<f64>] {
        self.positions()
    }
    /// The velocities of every node, as [`Stepper::state_positions`].
    fn state_velocities(&self) -> &[Vector3<f64>] {
        self.velocities()
    }
    /// Current time (s).
    fn time(&self) -> f64;
    /// Advances one time step. On error the run stops; the message is the integrator's.
    fn step(&mut self) -> Result<StepStats, String>;
    /// Kinetic energy and each potential term's energy (J) at the current state.
    fn energies(&mut self) -> Result<(f64, Vec<(String, f64)>), String>;
    /// The total force on each vertex (N) at the current state: minus the gradient of the potential,
    /// plus non-conservative forces (drag, wind) where the model has them.
    fn forces(&mut self) -> Result<Vec<Vector3<f64>>, String>;
    /// Whether the model has state-dependent terms (contact with obstacles), whose figures the run
    /// tallies. `false` by default.
    fn has_contact(&self) -> bool {
        false
    }
    /// The contact force on each vertex (N) at the current state: minus the gradient of the barrier and
    /// friction terms (the potential's state-dependent and dissipative terms). Zero at the initial state,
    /// before a step has chosen the barrier's stiffness and lagged friction, and for a model without
    /// contact.
    fn contact_forces(&mut self) -> Result<Vec<Vector3<f64>>, String>;
    /// What the integrator carries between steps, for a checkpoint
    /// ([`drape_integrate::Integrator::history`]); empty for a one-step scheme.
    fn history(&self) -> Vec<f64> {
        Vec::new()
    }
    /// What the model's state-dependent terms carry between steps, for a checkpoint
    /// ([`drape_forces::Potential::persistent_state`]); empty without contact.
    fn term_state(&self) -> Vec<f64> {
        Vec::new()
    }
    /// Forgets a held Cholesky factor ([`drape_integrate::Model::drop_factor`]): called at every
    /// checkpoint, so that a run resumed there repeats the uninterrupted one bit for bit.
    fn drop_factor(&mut self) {}
    /// The factored linear system, once a Cholesky factorisation has run (`None` otherwise).
    fn factor_info(&self) -> Option<drape_integrate::FactorInfo> {
        None
    }
}

/// A point field a frame can carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointField {
    /// `x - X`, from the mesh's rest positions (m).
    Displacement,
    /// `v` (m/s).
    Velocity,
    /// The total force (N).
    Force,
    /// The barrier and friction force (N), from contact with obstacles.
    ContactForce,
}

impl PointField {
    /// The field's name in the VTU file.
    pub fn name(self) -> &'static str {
        match self {
            PointField::Displacement => "displacement",
            PointField::Velocity => "velocity",
            PointField::Force => "force",
            PointField::ContactForce => "contact-force",
        }
    }

    /// The field for a name, as a scene's output spec writes it.
    pub fn parse(name: &str) -> Option<PointField> {
        match name {
            "displacement" => Some(PointField::Displacement),
            "velocity" => Some(PointField::Velocity),
            "force" => Some(PointField::Force),
            "contact-force" => Some(PointField::ContactForce),
            _ => None,
        }
    }
}

/// How long to run and what to write.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Steps to take.
    pub steps: u64,
    /// A frame and an energy record at step 0, every `every` steps (`>= 1`) and at the last step.
    pub every: u64,
    /// The point fields of each frame.
    pub fields: Vec<PointField>,
    /// How each frame and final.vtu store their arrays.
    pub format: VtuFormat,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    Completed,
    /// Stopped by Ctrl-C after this many complete steps.
    Interrupted(u64),
    /// A step or a write failed.
    Failed(String),
}

impl Status {
    /// The `status` string of summary.json.
    pub fn describe(&self) -> String {
        match self {
            Status::Completed => "completed".into(),
            Status::Interrupted(n) => format!("interrupted at step {n}"),
            Status::Failed(m) => format!("failed: {m}"),
        }
    }
}

/// What the loop produced.
#[derive(Debug)]
pub struct Outcome {
    pub status: Status,
    pub steps_completed: u64,
    pub frames: Vec<FrameRecord>,
    pub energies: Vec<EnergyRecord>,
    pub newton: NewtonStats,
    pub timing: Timing,
    /// The contact figures of every step taken (`None` for a model without contact).
    pub contact: Option<ContactTally>,
}

/// Writes one VTU frame of the mesh at the stepper's state with `fields` in `format`, to `path`
/// (atomic), or through the PVD index when one is given.
pub fn write_frame(
    mesh: &TriMesh,
    stepper: &mut dyn Stepper,
    fields: &[PointField],
    format: VtuFormat,
    target: FrameTarget<'_>,
) -> Result<(), String> {
    let x = stepper.positions().to_vec();
    let displacement: Vec<Vector3<f64>> = if fields.contains(&PointField::Displacement) {
        x.iter()
            .zip(mesh.positions())
            .map(|(p, p0)| p - p0)
            .collect()
    } else {
        Vec::new()
    };
    let velocity = if fields.contains(&PointField::Velocity) {
        stepper.velocities().to_vec()
    } else {
        Vec::new()
    };
    let force = if fields.contains(&PointField::Force) {
        stepper.forces()?
    } else {
        Vec::new()
    };
    let contact_force = if fields.contains(&PointField::ContactForce) {
        stepper.contact_forces()?
    } else {
        Vec::new()
    };
    let mut frame = VtuFrame::from_mesh(mesh, &x).format(format);
    for &f in fields {
        let values = match f {
            PointField::Displacement => &displacement,
            PointField::Velocity => &velocity,
            PointField::Force => &force,
            PointField::ContactForce => &contact_force,
        };
        frame = frame.point_field(Field::vector(f.name(), values));
    }
    match target {
        FrameTarget::File(path) => frame.write(path).map_err(|e| e.to_string()),
        FrameTarget::Series { index, time, file } => index
            .write_frame(time, file, &frame)
            .map_err(|e| e.to_string()),
    }
}

/// Where [`write_frame`] writes.
pub enum FrameTarget<'a> {
    /// A single file.
    File(&'a std::path::Path),
    /// The next frame of a series, at `time`, under `file` relative to the index's directory.
    Series {
        index: &'a mut PvdIndex,
        time: f64,
        file: &'a str,
    },
}

/// Where the loop starts: the stepper is at step `step`, the frames and records before it are in
/// `outcome` (its `newton` not yet finished) and listed in `index`.
pub struct Start {
    pub step: u64,
    pub outcome: Outcome,
    pub index: PvdIndex,
}

impl Start {
    /// A run from step 0: nothing written yet (the loop writes frame 0).
    pub fn fresh(out: &OutputDir) -> Start {
        Start {
            step: 0,
            outcome: Outcome {
                status: Status::Completed,
                steps_completed: 0,
                frames: Vec::new(),
                energies: Vec::new(),
                newton: NewtonStats::default(),
                timing: Timing::default(),
                contact: None,
            },
            index: PvdIndex::new(out.pvd()),
        }
    }
}

/// Called after every frame (the frame and the index are on disk) with the stepper, the frame's step and
/// the outcome so far: writes the checkpoint.
pub type Checkpointer<'a> = dyn FnMut(&dyn Stepper, u64, &Outcome) -> Result<(), String> + 'a;

/// Runs `plan` on `stepper` from `start`, writing frames under `out` (which must exist with its `frames/`)
/// and a checkpoint after each. Never returns early on a failed step or write: the outcome says what
/// happened, and everything written before stays valid.
pub fn run(
    mesh: &TriMesh,
    stepper: &mut dyn Stepper,
    plan: &Plan,
    start: Start,
    checkpoint: &mut Checkpointer<'_>,
    progress: &Progress,
) -> Outcome {
    let Start {
        step: first,
        mut outcome,
        mut index,
    } = start;
    outcome.steps_completed = first;
    if outcome.contact.is_none() && stepper.has_contact() {
        outcome.contact = Some(ContactTally::default());
    }
    // the contact figures of the steps since the last frame (a run starts or resumes at a frame)
    let mut window = outcome.contact.map(|_| ContactTally::default());
    let every = plan.every.max(1);
    let mut output = |step: u64,
                      stepper: &mut dyn Stepper,
                      outcome: &mut Outcome,
                      window: &mut Option<ContactTally>| {
        let start = Instant::now();
        let result = (|| {
            let time = stepper.time();
            let (kinetic, terms) = stepper.energies()?;
            let file = OutputDir::frame_file(step);
            write_frame(
                mesh,
                stepper,
                &plan.fields,
                plan.format,
                FrameTarget::Series {
                    index: &mut index,
                    time,
                    file: &file,
                },
            )?;
            outcome.frames.push(FrameRecord { step, time, file });
            let mut record = EnergyRecord::new(step, time, kinetic, &terms);
            record.contact = window.as_mut().map(std::mem::take);
            outcome.energies.push(record);
            checkpoint(stepper, step, outcome).map_err(|e| format!("checkpoint: {e}"))?;
            // a resumed run starts here without a factor: so does this one
            stepper.drop_factor();
            Ok::<(), String>(())
        })();
        outcome.timing.output += start.elapsed().as_secs_f64();
        result
    };

    if first == 0
        && let Err(e) = output(0, stepper, &mut outcome, &mut window)
    {
        outcome.status = Status::Failed(format!("writing the initial frame: {e}"));
        return outcome;
    }
    progress.step(first, stepper.time(), "");
    for step in first + 1..=plan.steps {
        if interrupt::requested() {
            outcome.status = Status::Interrupted(outcome.steps_completed);
            break;
        }
        let start = Instant::now();
        match stepper.step() {
            Ok(s) => {
                outcome
                    .timing
                    .add_step(start.elapsed(), s.assembly, s.factorization, s.solve);
                outcome.newton.add(
                    s.newton_iterations,
                    s.line_search_backtracks,
                    s.residual,
                    s.converged,
                );
                outcome.newton.add_linear(s.factorizations, s.cg_iterations);
                for tally in [outcome.contact.as_mut(), window.as_mut()]
                    .into_iter()
                    .flatten()
                {
                    tally.add(&s.contact);
                }
                outcome.steps_completed = step;
                let parts: Vec<String> = (s.newton_iterations > 0)
                    .then(|| format!("{} Newton iterations", s.newton_iterations))
                    .into_iter()
                    .chain(progress_detail(&s.contact))
                    .collect();
                let detail = if parts.is_empty() {
                    String::new()
                } else {
                    format!("({})", parts.join(", "))
                };
                progress.step(step, stepper.time(), &detail);
            }
            Err(e) => {
                outcome.status = Status::Failed(format!("{e} (after {} complete steps)", step - 1));
                break;
            }
        }
        if (step % every == 0 || step == plan.steps)
            && let Err(e) = output(step, stepper, &mut outcome, &mut window)
        {
            outcome.status = Status::Failed(format!("writing the frame of step {step}: {e}"));
            break;
        }
    }
    outcome.newton.finish(outcome.steps_completed);
    outcome
}
