//! [`run`]: a loop of steps with a per-step callback, and [`StepView`], what the callback sees.

use std::ops::ControlFlow;

use crate::error::IntegrateError;
use crate::model::{Energies, Model};
use crate::report::{Integrator, StepReport, Timings};
use crate::state::State;

/// What a [`run`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// Steps completed.
    pub steps: usize,
    /// Whether the callback stopped the run early.
    pub stopped: bool,
    /// Newton iterations over all steps.
    pub newton_iterations: usize,
    /// Steps whose Newton iteration did not meet the stopping criterion.
    pub unconverged_steps: usize,
    /// Regularised retries over all steps.
    pub regularizations: usize,
    /// Where the time went, over all steps.
    pub timings: Timings,
}

/// What a [`run`]'s callback sees after a step: the step's index and [`StepReport`] (Newton iterations,
/// residual, timings, ...), the state it reached, and the model, read-only, with its energies.
///
/// The run holds the model and the state mutably, so a callback cannot borrow them itself (E0499); this
/// view lends them for the duration of the call.
///
/// ```
/// use std::ops::ControlFlow;
/// # mod drape { pub use {drape_energy as energy, drape_forces as forces, drape_integrate as integrate, drape_mesh as mesh}; }
/// use drape::integrate::{BackwardEuler, Model, State, run};
/// use drape::{energy::lumped_masses, forces::Potential, mesh::Grid};
///
/// let mesh = Grid::new([2, 2], [1.0, 1.0]).build()?;
/// let potential = Potential::new(mesh.num_vertices(), Vec::new())?;
/// let mut model = Model::new(lumped_masses(&mesh, 0.1)?, potential)?;
/// let mut state = State::at_rest(&mesh);
/// let mut kinetic = Vec::new();
/// run(&mut model, &mut state, &mut BackwardEuler::default(), 0.01, 3, |step| {
///     assert!(step.report.converged);
///     kinetic.push(step.energies().map(|e| e.kinetic).unwrap_or(f64::NAN));
///     ControlFlow::Continue(())
/// })?;
/// assert_eq!(kinetic, [0.0; 3]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct StepView<'a> {
    /// The step just taken (0-based within this run).
    pub index: usize,
    /// What the step did.
    pub report: &'a StepReport,
    /// The state at the end of the step.
    pub state: &'a State,
    model: &'a mut Model,
}

impl StepView<'_> {
    /// The model being run (masses, potential, gravity, pins, the solver's factor information, ...).
    pub fn model(&self) -> &Model {
        self.model
    }

    /// The energies of the state just reached, per term and summed ([`Model::energies`]): kinetic,
    /// elastic, external, gravity, total (J).
    ///
    /// # Errors
    /// [`IntegrateError::Eval`] when a term cannot be evaluated at the state.
    pub fn energies(&mut self) -> Result<Energies, IntegrateError> {
        self.model.energies(self.state)
    }
}

/// Takes up to `steps` steps of `dt` (s) with `integrator`, calling `on_step(&mut view)` after each step
/// with a [`StepView`]: the step's index (0-based), its [`StepReport`], the state and the model (read-only,
/// with [`StepView::energies`]). The callback returns `ControlFlow::Break(())` to stop (to write frames,
/// to honour Ctrl-C). The first error stops the run and is returned; `state` then holds the last good
/// state (the start of the failed step), so nothing past a failure is ever written.
///
/// # Errors
/// Whatever [`Integrator::step`] returns.
pub fn run(
    model: &mut Model,
    state: &mut State,
    integrator: &mut dyn Integrator,
    dt: f64,
    steps: usize,
    mut on_step: impl FnMut(&mut StepView<'_>) -> ControlFlow<()>,
) -> Result<RunSummary, IntegrateError> {
    let mut summary = RunSummary::default();
    for k in 0..steps {
        let report = integrator.step(model, state, dt)?;
        summary.steps += 1;
        summary.newton_iterations += report.newton_iterations;
        summary.unconverged_steps += usize::from(!report.converged);
        summary.regularizations += report.regularizations;
        summary.timings += report.timings;
        let mut view = StepView {
            index: k,
            report: &report,
            state,
            model,
        };
        if on_step(&mut view).is_break() {
            summary.stopped = true;
            break;
        }
    }
    Ok(summary)
}
