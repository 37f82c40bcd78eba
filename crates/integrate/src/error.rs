//! [`IntegrateError`]: every way a step, a static solve or a model construction can fail, for people.

use drape_forces::{BuildError, EvalError};
use thiserror::Error;

/// A model could not be built, or a step or a static solve failed. Nothing is written past a failure:
/// on error the state passed in holds the last good configuration (the step's start).
#[derive(Clone, Debug, PartialEq, Error)]
pub enum IntegrateError {
    /// A position, velocity, force or energy became non-finite.
    #[error(
        "non-finite value at {} in vertex {vertex} (from {term}): the state diverged or left the domain of a \
         term; take a smaller time step, use an implicit integrator, or check the material parameters",
        match step { Some(s) => format!("step {s}"), None => "the initial state".to_string() }
    )]
    NonFinite {
        /// The step (0-based) being taken, `None` before the first step or in a static solve.
        step: Option<usize>,
        /// The first offending vertex.
        vertex: usize,
        /// The term or quantity that produced it (`"position"`, `"velocity"`, a term name, a field name).
        term: String,
    },

    /// An explicit run's energy grew without bound.
    #[error(
        "explicit integration is unstable at step {step}: the total energy grew from {initial_energy:e} J to \
         {energy:e} J with dt = {dt:e} s, above the estimated critical time step {critical_dt:e} s \
         (2 / omega_max); use dt below it or an implicit integrator"
    )]
    Unstable {
        /// The step at which the growth was detected.
        step: usize,
        /// The time step used (s).
        dt: f64,
        /// The estimated critical time step `2 / omega_max` (s).
        critical_dt: f64,
        /// The total energy at the start of the run (J).
        initial_energy: f64,
        /// The total energy when the growth was detected (J).
        energy: f64,
    },

    /// An energy term failed to evaluate (outside a step; inside one it becomes `NonFinite`).
    #[error(transparent)]
    Eval(#[from] EvalError),

    /// A potential could not be built.
    #[error(transparent)]
    Build(#[from] BuildError),

    /// The linear or nonlinear solver failed.
    #[error("{solver} failed{}: {reason}", match step { Some(s) => format!(" at step {s}"), None => String::new() })]
    Solver {
        /// Which solver (`"cholesky"`, `"conjugate gradient"`, `"newton"`, `"static"`).
        solver: &'static str,
        /// The step being taken, if any.
        step: Option<usize>,
        /// What happened and what to try.
        reason: String,
    },

    /// A state that a state-dependent term (contact) does not admit: a vertex at or inside an obstacle
    /// at the start of a step, or a pin's prescribed motion that would move a vertex into one.
    #[error("{} is not admissible: {reason}", match step { Some(s) => format!("the state at step {s}"), None => "the state".to_string() })]
    Inadmissible {
        /// The step being taken, if any.
        step: Option<usize>,
        /// What is wrong (the term, the primitives) and what to do.
        reason: String,
    },

    /// A parameter out of its allowed range.
    #[error("{parameter} = {value} is not allowed; allowed: {allowed}")]
    InvalidParameter {
        /// The parameter's name.
        parameter: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },

    /// Two things that must agree in size do not.
    #[error("{what} has {found} entries, expected {expected}: {fix}")]
    SizeMismatch {
        /// What was measured.
        what: &'static str,
        /// Its size.
        found: usize,
        /// The size expected.
        expected: usize,
        /// How to fix it.
        fix: &'static str,
    },

    /// A pin is invalid.
    #[error("pin {index} (vertex {vertex}): {reason}")]
    InvalidPin {
        /// The pin's index in the list given.
        index: usize,
        /// Its vertex.
        vertex: u32,
        /// What is wrong and how to fix it.
        reason: String,
    },

    /// Gravity is applied twice: by [`crate::Model::with_gravity`] and by a `Gravity` term of the potential.
    #[error(
        "gravity is applied twice: the model has gravity g = {g:?} m/s^2 (Model::with_gravity) and term {term} \
         of its potential is a Gravity term, so the weight would be doubled; remove the Gravity term from the \
         potential (keep with_gravity, which a static solve can ramp and Energies reports as gravity) or drop \
         the with_gravity call"
    )]
    GravityTwice {
        /// The index of the Gravity term in the potential's term list.
        term: usize,
        /// The model's own gravity (m/s^2).
        g: [f64; 3],
    },

    /// The combination asked for is not supported.
    #[error("{what} is not supported: {fix}")]
    Unsupported {
        /// What was asked for.
        what: &'static str,
        /// What to do instead.
        fix: &'static str,
    },
}

/// Checks that `value` is finite and `> 0`.
pub(crate) fn positive(parameter: &'static str, value: f64) -> Result<f64, IntegrateError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(IntegrateError::InvalidParameter {
            parameter,
            value,
            allowed: "finite and > 0",
        })
    }
}

/// Checks that `value` is finite and `>= 0`.
pub(crate) fn non_negative(parameter: &'static str, value: f64) -> Result<f64, IntegrateError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(IntegrateError::InvalidParameter {
            parameter,
            value,
            allowed: "finite and >= 0",
        })
    }
}
