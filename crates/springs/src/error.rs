//! The ways a mass-spring model can be rejected, each naming the spring, quad, vertex or parameter at
//! fault and the fix.

use thiserror::Error;

use crate::spring::Family;

/// Why a spring set, a mass table, a model or a step was rejected.
///
/// Indices are 0-based, as stored: `spring` indexes [`Springs::as_slice`](crate::Springs::as_slice),
/// `quad` the quad list given to [`Springs::from_quads`](crate::Springs::from_quads), `vertex` the mesh.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpringError {
    /// A family's stiffness or damping is negative or not finite.
    #[error(
        "the {parameter} of the {family} springs is {value}: give a finite value >= 0 \
         (stiffness k in N/m, damping c in N s/m)"
    )]
    InvalidFamilyParameter {
        family: Family,
        parameter: &'static str,
        value: f64,
    },

    /// One spring of an explicit list has a negative or non-finite stiffness or damping.
    #[error(
        "{family} spring {spring} {vertices:?} has {parameter} {value}: give a finite value >= 0 \
         (stiffness k in N/m, damping c in N s/m)"
    )]
    InvalidSpringParameter {
        spring: usize,
        family: Family,
        vertices: [u32; 2],
        parameter: &'static str,
        value: f64,
    },

    /// A spring's rest length is zero, negative or not finite (for built springs: its two end points
    /// coincide in the rest mesh).
    #[error(
        "{family} spring {spring} {vertices:?} has rest length {rest_length}: a spring needs a finite rest \
         length > 0; move its end points apart in the rest mesh or drop the spring"
    )]
    NonPositiveRestLength {
        spring: usize,
        family: Family,
        vertices: [u32; 2],
        rest_length: f64,
    },

    /// A spring refers to a vertex that does not exist.
    #[error(
        "{family} spring {spring} refers to vertex {vertex}, but there are only {vertices} vertices \
         (valid ids are 0..{vertices})"
    )]
    SpringVertexOutOfRange {
        spring: usize,
        family: Family,
        vertex: u32,
        vertices: usize,
    },

    /// A spring joins a vertex to itself.
    #[error(
        "{family} spring {spring} joins vertex {vertex} to itself: a spring needs two distinct vertices"
    )]
    SpringSameVertex {
        spring: usize,
        family: Family,
        vertex: u32,
    },

    /// A quad refers to a vertex that does not exist.
    #[error(
        "quad {quad} refers to vertex {vertex}, but the mesh has only {vertices} vertices (valid ids are 0..{vertices})"
    )]
    QuadVertexOutOfRange {
        quad: usize,
        vertex: u32,
        vertices: usize,
    },

    /// A quad names the same vertex twice.
    #[error(
        "quad {quad} {corners:?} uses a vertex more than once: a quad needs four distinct corners"
    )]
    QuadRepeatedVertex { quad: usize, corners: [u32; 4] },

    /// A side of a quad is not an edge of the mesh: the quad list does not describe this mesh's cells.
    #[error(
        "side {side:?} of quad {quad} {corners:?} is not an edge of the mesh: give each cell's corners in \
         cyclic order, as Grid::quads does for the mesh Grid::build made"
    )]
    QuadSideNotAnEdge {
        quad: usize,
        corners: [u32; 4],
        side: [u32; 2],
    },

    /// Two quads are cut by the same mesh diagonal: the same cell was listed twice.
    #[error(
        "quads {first} and {second} are both cut by the mesh edge {diagonal:?}: each cell must be listed once"
    )]
    DuplicateQuad {
        first: usize,
        second: usize,
        diagonal: [u32; 2],
    },

    /// Both diagonals of a quad are interior mesh edges with the other two corners as wings (only
    /// possible on a closed tetrahedron-like surface): which one is the cell's cut is ambiguous.
    #[error(
        "quad {quad} {corners:?} is cut by both of its diagonals: the mesh is not a quad-derived \
         triangulation; build it with Springs::from_mesh instead"
    )]
    AmbiguousQuad { quad: usize, corners: [u32; 4] },

    /// A vertex mass is zero, negative or not finite.
    #[error("vertex {vertex} has mass {mass}: every vertex mass must be finite and > 0 (kg)")]
    InvalidMass { vertex: usize, mass: f64 },

    /// The area density for lumped masses is zero, negative or not finite.
    #[error("the area density is {density}: give a finite value > 0 (kg/m^2)")]
    InvalidDensity { density: f64 },

    /// A per-vertex table has the wrong length.
    #[error("{what} has {len} entries for {vertices} vertices: give exactly one per vertex")]
    VertexCount {
        what: &'static str,
        len: usize,
        vertices: usize,
    },

    /// A Jacobian block was placed outside the matrix.
    #[error(
        "block ({row}, {col}) is outside a Jacobian over {vertices} vertices (valid ids are 0..{vertices})"
    )]
    BlockOutOfRange { row: u32, col: u32, vertices: usize },

    /// A pinned vertex does not exist.
    #[error(
        "pin {pin} is vertex {vertex}, but there are only {vertices} vertices (valid ids are 0..{vertices})"
    )]
    PinOutOfRange {
        pin: usize,
        vertex: u32,
        vertices: usize,
    },

    /// The gravity vector is not finite.
    #[error(
        "gravity {value:?} is not finite: give a finite acceleration (m/s^2), e.g. [0, -9.81, 0]"
    )]
    InvalidGravity { value: [f64; 3] },

    /// The air drag coefficient is negative or not finite.
    #[error("air drag a = {value}: give a finite value >= 0 (N s/m)")]
    InvalidDrag { value: f64 },

    /// The time step is zero, negative or not finite.
    #[error("time step h = {h}: give a finite value > 0 (s)")]
    InvalidStep { h: f64 },

    /// A step produced a non-finite position or velocity: the step is above the stability limit (see
    /// [`MassSpring::stable_step`](crate::MassSpring::stable_step)) or the wind returned NaN.
    #[error(
        "vertex {vertex} left the finite numbers at t = {time} s: the explicit step is unstable; \
         reduce h below MassSpring::stable_step, or lower the stiffness"
    )]
    NonFiniteState { vertex: usize, time: f64 },
}
