//! [`TriMesh`]: positions, triangles and optional material coordinates, validated once.

use std::sync::OnceLock;

use nalgebra::{Vector2, Vector3};

use crate::error::MeshError;
use crate::topology::{Boundary, Edges, Hinges, OneRing};

/// Relative tolerance for a degenerate triangle: a triangle is rejected when
/// `area <= AREA_TOLERANCE * l_max^2`, with `l_max` its longest edge. Equivalently its height over the
/// longest edge is below `2e-10 l_max`: collinear to round-off of coordinates of unit scale. The test is
/// scale-free, so a mesh in millimetres and the same mesh in kilometres are accepted or rejected alike.
/// It is applied to the 3D rest triangle and, when given, to the UV triangle.
pub const AREA_TOLERANCE: f64 = 1e-10;

/// A validated triangle mesh: the reference (rest) configuration of a cloth.
///
/// Vertex `v` owns DOFs `3v, 3v+1, 3v+2`. Triangles are counter-clockwise seen from the side their
/// normal `(x1 - x0) x (x2 - x0)` points to, and consistently oriented across every interior edge.
///
/// Topology is built once and only where asked: the edge table is built during validation (it is what
/// detects non-manifold and inconsistently oriented edges); hinges, boundary and one-ring tables are built
/// on their first request and then kept. [`TriMesh::built_topology`] says which exist.
#[derive(Clone, Debug)]
pub struct TriMesh {
    positions: Vec<Vector3<f64>>,
    triangles: Vec<[u32; 3]>,
    uv: Option<Vec<Vector2<f64>>>,
    edges: Edges,
    hinges: OnceLock<Hinges>,
    boundary: OnceLock<Boundary>,
    one_ring: OnceLock<OneRing>,
}

/// Which lazily built topology tables a mesh holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BuiltTopology {
    pub hinges: bool,
    pub boundary: bool,
    pub one_ring: bool,
}

impl TriMesh {
    /// Validates positions and triangles (without material coordinates) into a mesh.
    ///
    /// # Errors
    /// One [`MeshError`] per defect class, naming the first offending element: empty mesh, non-finite
    /// coordinate, index out of range, repeated vertex, duplicate triangle, degenerate triangle
    /// ([`AREA_TOLERANCE`]), non-manifold edge, inconsistent orientation, unreferenced vertices.
    pub fn new(
        positions: Vec<Vector3<f64>>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<TriMesh, MeshError> {
        Self::build(positions, triangles, None)
    }

    /// As [`TriMesh::new`], with one material coordinate (UV, in length units) per vertex. Energies that
    /// need a material frame (Baraff-Witkin) read it; others may take their rest shape from it.
    pub fn with_uv(
        positions: Vec<Vector3<f64>>,
        triangles: Vec<[u32; 3]>,
        uv: Vec<Vector2<f64>>,
    ) -> Result<TriMesh, MeshError> {
        Self::build(positions, triangles, Some(uv))
    }

    fn build(
        positions: Vec<Vector3<f64>>,
        triangles: Vec<[u32; 3]>,
        uv: Option<Vec<Vector2<f64>>>,
    ) -> Result<TriMesh, MeshError> {
        let n = positions.len();
        if n == 0 || triangles.is_empty() {
            return Err(MeshError::Empty {
                vertices: n,
                triangles: triangles.len(),
            });
        }
        if n >= u32::MAX as usize {
            return Err(MeshError::IndexOutOfRange {
                triangle: 0,
                index: n as u64,
                vertices: n,
            });
        }
        for (v, p) in positions.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                return Err(MeshError::NonFiniteCoordinate {
                    vertex: v as u32,
                    value: [p.x, p.y, p.z],
                });
            }
        }
        if let Some(uv) = &uv {
            if uv.len() != n {
                return Err(MeshError::MaterialCoordinateCount {
                    uv: uv.len(),
                    vertices: n,
                });
            }
            for (v, p) in uv.iter().enumerate() {
                if !p.iter().all(|c| c.is_finite()) {
                    return Err(MeshError::NonFiniteMaterialCoordinate {
                        vertex: v as u32,
                        value: [p.x, p.y],
                    });
                }
            }
        }
        let mut used = vec![false; n];
        for (t, tri) in triangles.iter().enumerate() {
            for &i in tri {
                if i as usize >= n {
                    return Err(MeshError::IndexOutOfRange {
                        triangle: t as u32,
                        index: i as u64,
                        vertices: n,
                    });
                }
                used[i as usize] = true;
            }
            let [a, b, c] = *tri;
            if a == b || a == c {
                return Err(MeshError::RepeatedVertex {
                    triangle: t as u32,
                    vertices: *tri,
                    vertex: a,
                });
            }
            if b == c {
                return Err(MeshError::RepeatedVertex {
                    triangle: t as u32,
                    vertices: *tri,
                    vertex: b,
                });
            }
        }
        if let Some(first) = used.iter().position(|u| !u) {
            let count = used.iter().filter(|u| !**u).count();
            return Err(MeshError::UnreferencedVertices {
                first: first as u32,
                count,
            });
        }
        find_duplicate_triangles(&triangles)?;
        for (t, tri) in triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|i| positions[i as usize]);
            check_area(
                t,
                tri,
                "rest",
                (b - a).cross(&(c - a)).norm() / 2.0,
                [a - b, b - c, c - a].map(|e| e.norm_squared()),
            )?;
            if let Some(uv) = &uv {
                let [a, b, c] = tri.map(|i| uv[i as usize]);
                let (e1, e2) = (b - a, c - a);
                let area = (e1.x * e2.y - e1.y * e2.x).abs() / 2.0;
                check_area(
                    t,
                    tri,
                    "UV",
                    area,
                    [a - b, b - c, c - a].map(|e| e.norm_squared()),
                )?;
            }
        }
        let edges = Edges::build(n, &triangles)?;
        Ok(TriMesh {
            positions,
            triangles,
            uv,
            edges,
            hinges: OnceLock::new(),
            boundary: OnceLock::new(),
            one_ring: OnceLock::new(),
        })
    }

    /// The number of vertices.
    pub fn num_vertices(&self) -> usize {
        self.positions.len()
    }

    /// The number of triangles.
    pub fn num_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// Rest (reference) positions, one per vertex.
    pub fn positions(&self) -> &[Vector3<f64>] {
        &self.positions
    }

    /// Triangles as vertex ids, counter-clockwise.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Material coordinates, one per vertex, if the mesh has them.
    pub fn uv(&self) -> Option<&[Vector2<f64>]> {
        self.uv.as_deref()
    }

    /// The rest position of triangle `t`'s three vertices.
    pub fn triangle_positions(&self, t: usize) -> [Vector3<f64>; 3] {
        self.triangles[t].map(|i| self.positions[i as usize])
    }

    /// The rest area of triangle `t`: `|(x1 - x0) x (x2 - x0)| / 2`.
    pub fn triangle_area(&self, t: usize) -> f64 {
        let [a, b, c] = self.triangle_positions(t);
        (b - a).cross(&(c - a)).norm() / 2.0
    }

    /// The unique edges, with their faces (built at construction).
    pub fn edges(&self) -> &Edges {
        &self.edges
    }

    /// Interior edges with their four vertices (built on first call).
    pub fn hinges(&self) -> &Hinges {
        self.hinges
            .get_or_init(|| Hinges::build(self.num_vertices(), &self.triangles, &self.edges))
    }

    /// Boundary edges and vertices (built on first call).
    pub fn boundary(&self) -> &Boundary {
        self.boundary
            .get_or_init(|| Boundary::build(self.num_vertices(), &self.edges))
    }

    /// Per-vertex incident faces, edges and neighbours (built on first call).
    pub fn one_ring(&self) -> &OneRing {
        self.one_ring
            .get_or_init(|| OneRing::build(self.num_vertices(), &self.triangles, &self.edges))
    }

    /// Triangles incident to vertex `v`, ascending.
    pub fn vertex_faces(&self, v: usize) -> &[u32] {
        self.one_ring().faces.row(v)
    }

    /// Edges incident to vertex `v`, ascending.
    pub fn vertex_edges(&self, v: usize) -> &[u32] {
        self.one_ring().edges.row(v)
    }

    /// Vertices sharing an edge with vertex `v`, ascending.
    pub fn vertex_neighbours(&self, v: usize) -> &[u32] {
        self.one_ring().neighbours.row(v)
    }

    /// Hinges with vertex `v` among their four vertices, ascending (builds hinges).
    pub fn vertex_hinges(&self, v: usize) -> &[u32] {
        self.hinges().per_vertex().row(v)
    }

    /// Which lazily built tables exist now.
    pub fn built_topology(&self) -> BuiltTopology {
        BuiltTopology {
            hinges: self.hinges.get().is_some(),
            boundary: self.boundary.get().is_some(),
            one_ring: self.one_ring.get().is_some(),
        }
    }

    /// The same topology with new rest positions (for example the mesh scaled), validated again.
    pub fn with_positions(&self, positions: Vec<Vector3<f64>>) -> Result<TriMesh, MeshError> {
        Self::build(positions, self.triangles.clone(), self.uv.clone())
    }

    /// The same mesh with new material coordinates, validated again.
    pub fn with_material_coordinates(
        &self,
        uv: Option<Vec<Vector2<f64>>>,
    ) -> Result<TriMesh, MeshError> {
        Self::build(self.positions.clone(), self.triangles.clone(), uv)
    }
}

fn check_area(
    t: usize,
    tri: &[u32; 3],
    space: &'static str,
    area: f64,
    edges_sq: [f64; 3],
) -> Result<(), MeshError> {
    let l2 = edges_sq.into_iter().fold(0.0, f64::max);
    // Negated on purpose: a NaN area (from overflowing coordinates) must be rejected too.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let degenerate = !(area > AREA_TOLERANCE * l2);
    if degenerate {
        return Err(MeshError::DegenerateTriangle {
            triangle: t as u32,
            vertices: *tri,
            space,
            area,
            tolerance: AREA_TOLERANCE,
        });
    }
    Ok(())
}

fn find_duplicate_triangles(triangles: &[[u32; 3]]) -> Result<(), MeshError> {
    let mut keyed: Vec<([u32; 3], u32)> = triangles
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            let mut k = *tri;
            k.sort_unstable();
            (k, t as u32)
        })
        .collect();
    keyed.sort_unstable();
    for w in keyed.windows(2) {
        if w[0].0 == w[1].0 {
            return Err(MeshError::DuplicateTriangle {
                first: w[0].1,
                second: w[1].1,
                vertices: triangles[w[0].1 as usize],
            });
        }
    }
    Ok(())
}
