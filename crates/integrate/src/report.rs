//! [`Integrator`], [`StepReport`] and [`Timings`].

use std::ops::AddAssign;
use std::time::Duration;

use crate::error::IntegrateError;
use crate::model::Model;
use crate::state::State;

/// Where a step's time went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    /// Energy, gradient and Hessian evaluation, the free-DOF matrix refill, external forces and the
    /// line search's energy evaluations.
    pub assembly: Duration,
    /// Numeric Cholesky factorisations (including failed ones that triggered regularisation). The
    /// symbolic analysis, done once per model, is not included ([`Model::symbolic_time`]).
    pub factorization: Duration,
    /// Triangular solves, or the conjugate-gradient iterations.
    pub solve: Duration,
}

impl Timings {
    /// The sum of the three.
    pub fn total(&self) -> Duration {
        self.assembly + self.factorization + self.solve
    }
}

impl AddAssign for Timings {
    fn add_assign(&mut self, o: Timings) {
        self.assembly += o.assembly;
        self.factorization += o.factorization;
        self.solve += o.solve;
    }
}

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepReport {
    /// The time at the end of the step (s).
    pub t: f64,
    /// Newton iterations (linear solves); 1 for Baraff-Witkin, 0 for explicit schemes.
    pub newton_iterations: usize,
    /// Line-search halvings, over all iterations.
    pub line_search_backtracks: usize,
    /// The relative residual `|grad Phi| / F` (see [`crate::NewtonParams`]) of the last iterate Newton
    /// evaluated: when the step stops on its step criterion, the one before its last Newton step (the
    /// returned state is closer to balance; evaluating it would cost a gradient per step). 0 for
    /// explicit schemes and Baraff-Witkin.
    pub residual: f64,
    /// Whether the stopping criterion was met (always `true` for explicit schemes and Baraff-Witkin).
    pub converged: bool,
    /// Factorisations retried with a larger diagonal shift after a non-positive pivot.
    pub regularizations: usize,
    /// Element Hessians changed by the PSD projection, over all iterations.
    pub projected: usize,
    /// Conjugate-gradient iterations, over all Newton iterations (0 with Cholesky): Jacobi CG's, or
    /// those run on a reused factor ([`crate::SolverKind::ReusedCholesky`]).
    pub linear_iterations: usize,
    /// Numeric Cholesky factorisations, failed ones (that triggered regularisation) included: one per
    /// Newton iteration with [`crate::SolverKind::Cholesky`], fewer when the factor is reused, 0 with CG.
    pub factorizations: usize,
    /// Line searches whose start a state-dependent term (contact) cut below the full Newton step, so
    /// that no iterate passes through an obstacle.
    pub bounded_steps: usize,
    /// The smallest such cut: the fraction of the Newton step the line search started from (`None`
    /// when no line search was cut).
    pub smallest_bound: Option<f64>,
    /// The state-dependent terms' element set over the step (active collisions, the smallest distance,
    /// the barrier stiffness); `None` for a model without such terms.
    pub active_set: Option<drape_forces::ActiveSetStats>,
    /// Where the time went.
    pub timings: Timings,
}

/// A time integrator: advances a [`State`] of a [`Model`] by one step.
///
/// Implementations are plain values with a params struct (`Default`) and whatever history they need
/// (BDF2 keeps the previous state). Everything built once per model (the free-DOF pattern, the
/// symbolic factorisation, the step counter) lives in the [`Model`].
pub trait Integrator: Send {
    /// A short name (`"backward-euler"`).
    fn name(&self) -> &'static str;

    /// Advances `state` by `dt` (s).
    ///
    /// # Errors
    /// [`IntegrateError::NonFinite`] naming the step, the vertex and the term for a non-finite state
    /// or evaluation; [`IntegrateError::Unstable`] for an explicit run whose energy grows without bound;
    /// [`IntegrateError::Solver`] when a linear solve fails; [`IntegrateError::InvalidParameter`] for
    /// `dt <= 0`. On error `state` is left as it was at the start of the step.
    fn step(
        &mut self,
        model: &mut Model,
        state: &mut State,
        dt: f64,
    ) -> Result<StepReport, IntegrateError>;

    /// What this integrator carries from one step to the next, as plain numbers, so that a run can be
    /// checkpointed and continued bit for bit ([`Integrator::set_history`]). Empty for one-step schemes,
    /// which read nothing but the state and the model (the default); [`crate::Bdf2`] documents its
    /// layout. The numbers are opaque to the caller: store them exactly (as f64 bits) and give them back
    /// to an integrator of the same name.
    fn history(&self) -> Vec<f64> {
        Vec::new()
    }

    /// Restores what [`Integrator::history`] returned; an empty slice clears the history.
    ///
    /// # Errors
    /// [`IntegrateError::SizeMismatch`] when the numbers are not a history of this integrator (the
    /// default accepts only an empty slice); the integrator is then unchanged.
    fn set_history(&mut self, history: &[f64]) -> Result<(), IntegrateError> {
        if history.is_empty() {
            Ok(())
        } else {
            Err(IntegrateError::SizeMismatch {
                what: "integrator history",
                found: history.len(),
                expected: 0,
                fix: "give a one-step integrator no history (this one keeps none between steps)",
            })
        }
    }
}
