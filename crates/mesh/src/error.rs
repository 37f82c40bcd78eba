//! The ways a triangle mesh can be rejected, each naming the element at fault and the fix.

use thiserror::Error;

/// Why a mesh was rejected at construction. Every variant names the vertex, edge or triangle at fault
/// (0-based indices, as stored), so that a caller can point at the offending line of a file.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MeshError {
    /// No vertices or no triangles.
    #[error(
        "the mesh is empty ({vertices} vertices, {triangles} triangles): a cloth needs at least one triangle"
    )]
    Empty { vertices: usize, triangles: usize },

    /// A coordinate is NaN or infinite.
    #[error(
        "vertex {vertex} has a non-finite coordinate {value:?}: every position must be a finite number"
    )]
    NonFiniteCoordinate { vertex: u32, value: [f64; 3] },

    /// A material (UV) coordinate is NaN or infinite.
    #[error(
        "vertex {vertex} has a non-finite material coordinate {value:?}: every UV must be a finite number"
    )]
    NonFiniteMaterialCoordinate { vertex: u32, value: [f64; 2] },

    /// The number of material coordinates differs from the number of vertices.
    #[error(
        "{uv} material coordinates given for {vertices} vertices: give exactly one UV per vertex, or give UV per triangle corner (TriMesh::with_corner_uv) where vertices have several"
    )]
    MaterialCoordinateCount { uv: usize, vertices: usize },

    /// A per-corner UV map without one entry per triangle.
    #[error(
        "{corners} UV corner triples given for {triangles} triangles: give exactly one (three UV indices) per triangle"
    )]
    UvCornerCount { corners: usize, triangles: usize },

    /// A triangle corner's UV index names no coordinate.
    #[error(
        "triangle {triangle} corner {corner} refers to UV {index}, but only {coords} UVs are given (valid ids are 0..{coords})"
    )]
    UvIndexOutOfRange {
        triangle: u32,
        corner: u8,
        index: u32,
        coords: usize,
    },

    /// A triangle corner's UV is NaN or infinite.
    #[error(
        "triangle {triangle} corner {corner} has a non-finite UV {value:?} (UV {index}): every UV must be a finite number"
    )]
    NonFiniteUv {
        triangle: u32,
        corner: u8,
        index: u32,
        value: [f64; 2],
    },

    /// A triangle refers to a vertex that does not exist.
    #[error(
        "triangle {triangle} refers to vertex {index}, but the mesh has only {vertices} vertices (valid ids are 0..{vertices})"
    )]
    IndexOutOfRange {
        triangle: u32,
        index: u64,
        vertices: usize,
    },

    /// A triangle names the same vertex twice.
    #[error(
        "triangle {triangle} {vertices:?} uses vertex {vertex} more than once: a triangle needs three distinct vertices"
    )]
    RepeatedVertex {
        triangle: u32,
        vertices: [u32; 3],
        vertex: u32,
    },

    /// Two triangles have the same three vertices.
    #[error(
        "triangles {first} and {second} have the same vertices {vertices:?}: remove the duplicate"
    )]
    DuplicateTriangle {
        first: u32,
        second: u32,
        vertices: [u32; 3],
    },

    /// A triangle's rest area is zero or negligible against the square of its longest edge.
    #[error(
        "triangle {triangle} {vertices:?} is degenerate: its {space} area {area:e} is below {tolerance:e} x (longest edge)^2; \
         remove it or move its vertices apart"
    )]
    DegenerateTriangle {
        triangle: u32,
        vertices: [u32; 3],
        /// Which triangle: `"rest"` (the 3D rest triangle; UV triangles are judged by the energies that
        /// read them, see `uv_triangle_degeneracy`).
        space: &'static str,
        area: f64,
        tolerance: f64,
    },

    /// More than two triangles share an edge.
    #[error("edge ({}, {}) is shared by {} triangles {triangles:?}: a cloth surface allows at most two (non-manifold edge)", edge[0], edge[1], triangles.len())]
    NonManifoldEdge { edge: [u32; 2], triangles: Vec<u32> },

    /// Two triangles traverse their shared edge in the same direction.
    #[error(
        "triangles {} and {} both traverse edge {} -> {} in the same direction (inconsistent orientation): \
         reverse the vertex order of one of them", triangles[0], triangles[1], edge[0], edge[1]
    )]
    InconsistentOrientation { edge: [u32; 2], triangles: [u32; 2] },

    /// Vertices that no triangle uses.
    #[error(
        "{count} vertices are used by no triangle (first: vertex {first}): drape does not keep free particles; \
         remove them or add the triangles that use them"
    )]
    UnreferencedVertices { first: u32, count: usize },
}

/// A generator was given parameters that describe no mesh.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{generator}: {parameter} = {value} is invalid; allowed: {allowed}")]
pub struct GeneratorError {
    pub generator: &'static str,
    pub parameter: &'static str,
    pub value: String,
    pub allowed: &'static str,
}

impl GeneratorError {
    pub(crate) fn new(
        generator: &'static str,
        parameter: &'static str,
        value: impl std::fmt::Display,
        allowed: &'static str,
    ) -> Self {
        GeneratorError {
            generator,
            parameter,
            value: value.to_string(),
            allowed,
        }
    }
}
