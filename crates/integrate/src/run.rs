//! [`run`]: a loop of steps with a per-step callback.

use std::ops::ControlFlow;

use crate::error::IntegrateError;
use crate::model::Model;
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

/// Takes up to `steps` steps of `dt` (s) with `integrator`, calling `on_step(k, &state, &report)` after
/// step `k` (0-based); the callback returns `ControlFlow::Break(())` to stop (to write frames, to honour
/// Ctrl-C). The first error stops the run and is returned; `state` then holds the last good state
/// (the start of the failed step), so nothing past a failure is ever written.
///
/// # Errors
/// Whatever [`Integrator::step`] returns.
pub fn run(
    model: &mut Model,
    state: &mut State,
    integrator: &mut dyn Integrator,
    dt: f64,
    steps: usize,
    mut on_step: impl FnMut(usize, &State, &StepReport) -> ControlFlow<()>,
) -> Result<RunSummary, IntegrateError> {
    let mut summary = RunSummary::default();
    for k in 0..steps {
        let report = integrator.step(model, state, dt)?;
        summary.steps += 1;
        summary.newton_iterations += report.newton_iterations;
        summary.unconverged_steps += usize::from(!report.converged);
        summary.regularizations += report.regularizations;
        summary.timings += report.timings;
        if on_step(k, state, &report).is_break() {
            summary.stopped = true;
            break;
        }
    }
    Ok(summary)
}
