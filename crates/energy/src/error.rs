//! Errors raised while building an energy term from a mesh and its parameters.

use thiserror::Error;

/// A term could not be built: a parameter out of range, or a mesh that lacks what the term needs.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EnergyError {
    /// A parameter outside its allowed range.
    #[error("{term}: {parameter} = {value} is out of range; allowed: {allowed}")]
    InvalidParameter {
        term: &'static str,
        parameter: &'static str,
        value: f64,
        allowed: &'static str,
    },

    /// The mesh lacks data the term needs (for instance material coordinates).
    #[error("{term}: {what}")]
    MissingData { term: &'static str, what: String },

    /// An element's rest state is unusable (for instance a spring of zero rest length).
    #[error("{term}: element {element} has an invalid rest state: {why}")]
    InvalidRest {
        term: &'static str,
        element: usize,
        why: String,
    },
}
