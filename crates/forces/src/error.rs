//! Errors of evaluation and of construction, each naming the term and the element or parameter at fault.

use std::fmt;

use thiserror::Error;

/// Which derivative order an evaluation was computing when it met a non-finite number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// The element energy itself.
    Energy,
    /// The element gradient (for finite differences: the energy at a perturbed configuration).
    Gradient,
    /// The element Hessian.
    Hessian,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Quantity::Energy => "energy",
            Quantity::Gradient => "gradient",
            Quantity::Hessian => "Hessian",
        })
    }
}

/// An evaluation failed. Nothing is summed past the failing element: a caller never receives a total that
/// silently contains an infinity or a NaN.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum EvalError {
    /// An element's energy, gradient or Hessian is not finite. A kernel returns `+inf` for a configuration
    /// outside its domain (a collapsed or inverted triangle under a barrier law); NaN means a kernel met
    /// an undefined operation (for instance the derivative of a length at zero length).
    #[error(
        "{term}: element {element} (vertices {vertices:?}) has a non-finite {what}; the configuration is \
         outside the term's domain (collapsed or inverted element?) or the input positions are not finite: \
         take a shorter step or check the positions of these vertices"
    )]
    NonFinite {
        term: &'static str,
        element: usize,
        vertices: Vec<u32>,
        what: Quantity,
    },

    /// The positions do not cover every vertex the term's elements reference.
    #[error(
        "{term}: its elements reference vertex {needed_max}, but only {found} positions were given: pass \
         the positions of the whole mesh the term was built on"
    )]
    TooFewVertices {
        term: &'static str,
        needed_max: u32,
        found: usize,
    },

    /// An output buffer has the wrong length.
    #[error("{term}: {what} has length {found}, expected {expected}")]
    LengthMismatch {
        term: &'static str,
        what: &'static str,
        expected: usize,
        found: usize,
    },

    /// A state the term does not admit: a vertex at or inside an obstacle, primitives closer than the
    /// contact thickness. A line search treats it as a rejected trial; at the start of a step it is the
    /// caller's error.
    #[error("{term}: {reason}")]
    Inadmissible {
        term: &'static str,
        /// The nodes concerned (the cloth's side of the offending pair).
        vertices: Vec<u32>,
        reason: String,
    },

    /// An element index beyond the term's element count.
    #[error("{term}: element {element} does not exist (the term has {count} elements)")]
    NoSuchElement {
        term: &'static str,
        element: usize,
        count: usize,
    },
}

/// A sum of terms, a Hessian pattern or an adapter could not be built.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum BuildError {
    /// An element references a vertex outside the mesh.
    #[error(
        "{term}: element {element} references vertex {vertex}, but the mesh has {num_vertices} vertices: \
         build the term on the same mesh as the sum it is added to"
    )]
    VertexOutOfRange {
        term: &'static str,
        element: usize,
        vertex: u32,
        num_vertices: usize,
    },

    /// The Hessian would have more stored entries than a `u32` index can address.
    #[error(
        "the Hessian pattern would hold {entries} entries, more than u32 indices address (4.29e9): split \
         the mesh or use fewer coupling terms"
    )]
    PatternTooLarge { entries: u64 },

    /// A numerical option out of range.
    #[error("{what} = {value} is out of range; allowed: {allowed}")]
    InvalidOption {
        what: &'static str,
        value: f64,
        allowed: &'static str,
    },

    /// A Hessian sink was asked to combine element offsets and a matrix from different patterns.
    #[error("{term}: its element block offsets were built for another Hessian pattern")]
    PatternMismatch { term: &'static str },
}
