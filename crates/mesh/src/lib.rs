//! # drape-mesh: triangle meshes and their topology
//!
//! A cloth in drape is a triangle mesh in its rest configuration. This crate holds that mesh and the
//! connectivity every other crate reads, and knows nothing of physics.
//!
//! **Validated once, trusted after.** [`TriMesh::new`] rejects every mesh the energies cannot handle,
//! each defect with its own [`MeshError`] that names the vertex, edge or triangle at fault: index out of
//! range, repeated vertex, duplicate triangle, degenerate triangle (a scale-free area tolerance,
//! [`AREA_TOLERANCE`]), non-manifold edge, inconsistent orientation, non-finite coordinates and
//! unreferenced vertices. Code downstream never re-checks.
//!
//! **Material coordinates per triangle corner** ([`UvMap`]). A triangle's rest data needs only its own
//! corners' UVs, so UV is kept per corner through an index (as OBJ's `f v/vt` does) and a seamed garment
//! (a vertex on a stitched panel edge with a different UV on each side) loads with one position per
//! vertex; a map without seams is stored per vertex at no extra cost.
//!
//! **Topology only where asked.** The edge table is built during validation, because it is what detects
//! non-manifold and mis-oriented edges. Hinges (interior edges with their four vertices, in the one order
//! that every bending energy reads, see [`Hinge`]), the boundary and the one-ring tables are built on
//! first request and kept ([`TriMesh::built_topology`] tells which exist). A scene without bending never
//! builds hinges.
//!
//! **Flat tables, not nested vectors.** Per-vertex incidence (faces, edges, hinges, neighbours) is stored in
//! compressed-row form ([`Csr`]): two allocations per table instead of one per vertex, and a one-ring query
//! is a slice. Indices are `u32`: half the memory of `usize`, and 4 billion vertices is beyond any cloth.
//!
//! **Generators with documented numbering.** [`Grid`] (four triangulation patterns), [`Cylinder`] (a
//! closed tube, or an open panel with its isometric flat chart as UV) and [`Sphere`] (an icosphere whose
//! coarse vertices keep their ids at every level). Tests and reference data address vertices by id, so
//! each generator states its numbering as a formula and a test checks it.
//!
//! **I/O that other tools read** ([`io`]). A strict OBJ reader that keeps the file's vertex order and
//! names the line of every error (tobj does neither); OBJ out, VTU (XML, version 1.0: raw little-endian
//! binary by default, zlib-compressed binary, or ASCII with round-tripping float formatting, all exact) and
//! PVD out, each validated first and then written to a temporary file and renamed, so a crash or a full disk never leaves a half-written file under the final name.
//! `docs/mesh.md` gathers the conventions, numberings and formats in one place.

#![warn(missing_debug_implementations)] // every public type can be printed by a user
mod csr;
mod error;
pub mod generators;
pub mod io;
mod motion;
mod topology;
mod trimesh;
mod uv;

pub use csr::Csr;
pub use error::{GeneratorError, MeshError};
pub use generators::{Cylinder, Diagonal, Grid, MAX_SPHERE_SUBDIVISIONS, Plane, Sphere};
pub use motion::Motion;
pub use topology::{Boundary, Edges, Hinge, Hinges, NO_FACE, OneRing};
pub use trimesh::{AREA_TOLERANCE, BuiltTopology, TriMesh, uv_triangle_degeneracy};
pub use uv::UvMap;
