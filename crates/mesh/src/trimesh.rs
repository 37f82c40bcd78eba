//! [`TriMesh`]: positions, triangles and optional material coordinates, validated once.

use std::sync::OnceLock;

use nalgebra::{Vector2, Vector3};

use crate::error::MeshError;
use crate::topology::{Boundary, Edges, Hinges, OneRing};
use crate::uv::UvMap;

/// Relative tolerance for a degenerate triangle: a triangle is rejected when
/// `area <= AREA_TOLERANCE * l_max^2`, with `l_max` its longest edge. Equivalently its height over the
/// longest edge is below `2e-10 l_max`: collinear to round-off of coordinates of unit scale. The test is
/// scale-free, so a mesh in millimetres and the same mesh in kilometres are accepted or rejected alike.
/// The mesh applies it to the 3D rest triangle only: a degenerate UV triangle is legal in a mesh (real
/// files have collapsed UV islands) and refused by the energies that take their rest shape from UV
/// (drape-energy's `RestFrame::Uv`), with the same tolerance, through [`uv_triangle_degeneracy`].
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
    uv: Option<UvMap>,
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
    ///
    /// # Errors
    /// As [`TriMesh::new`]; [`MeshError::MaterialCoordinateCount`] unless there is one UV per vertex,
    /// [`MeshError::NonFiniteMaterialCoordinate`] for a NaN or infinite one.
    pub fn with_uv(
        positions: Vec<Vector3<f64>>,
        triangles: Vec<[u32; 3]>,
        uv: Vec<Vector2<f64>>,
    ) -> Result<TriMesh, MeshError> {
        Self::build(positions, triangles, Some(UvMap::per_vertex(uv)))
    }

    /// As [`TriMesh::new`], with material coordinates per triangle corner: corner `k` of triangle `t`
    /// has UV `coords[corners[t][k]]` (length units). A vertex may have different UVs in different
    /// triangles (a UV seam); it keeps one position, so the cloth stays connected. A map without a seam
    /// is stored per vertex ([`TriMesh::uv`] then returns it); see [`UvMap`].
    ///
    /// # Errors
    /// As [`TriMesh::new`]; [`MeshError::UvCornerCount`] unless there is one `[u32; 3]` per triangle,
    /// [`MeshError::UvIndexOutOfRange`] for a corner index past `coords`, and
    /// [`MeshError::NonFiniteUv`] for a NaN or infinite coordinate. A degenerate UV triangle is not an
    /// error here (see [`AREA_TOLERANCE`]).
    pub fn with_corner_uv(
        positions: Vec<Vector3<f64>>,
        triangles: Vec<[u32; 3]>,
        coords: Vec<Vector2<f64>>,
        corners: Vec<[u32; 3]>,
    ) -> Result<TriMesh, MeshError> {
        Self::build(
            positions,
            triangles,
            Some(UvMap::per_corner(coords, corners)),
        )
    }

    /// As [`TriMesh::new`], with an optional [`UvMap`] (per vertex or per corner).
    ///
    /// # Errors
    /// As [`TriMesh::with_uv`] or [`TriMesh::with_corner_uv`], by the kind of map.
    pub fn from_uv_map(
        positions: Vec<Vector3<f64>>,
        triangles: Vec<[u32; 3]>,
        uv: Option<UvMap>,
    ) -> Result<TriMesh, MeshError> {
        Self::build(positions, triangles, uv)
    }

    fn build(
        positions: Vec<Vector3<f64>>,
        triangles: Vec<[u32; 3]>,
        uv: Option<UvMap>,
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
        let uv = match uv {
            Some(map) => Some(validate_uv(map, n, &triangles)?),
            None => None,
        };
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

    /// Material coordinates, one per vertex, if the mesh has them **and they have no seam**. A mesh with
    /// a UV seam (some vertex with different UVs in different triangles) returns `None` here: read it per
    /// triangle with [`TriMesh::triangle_uv`], or whole with [`TriMesh::uv_map`]. Whether the mesh has UV
    /// at all is [`TriMesh::has_uv`].
    pub fn uv(&self) -> Option<&[Vector2<f64>]> {
        self.uv
            .as_ref()
            .filter(|m| m.is_per_vertex())
            .map(|m| m.coords())
    }

    /// Whether the mesh has material coordinates (with or without seams).
    pub fn has_uv(&self) -> bool {
        self.uv.is_some()
    }

    /// Whether the mesh has a UV seam: a vertex with different UVs in different triangles.
    pub fn has_uv_seams(&self) -> bool {
        self.uv.as_ref().is_some_and(|m| !m.is_per_vertex())
    }

    /// The material coordinates, per vertex or per corner, if the mesh has them.
    pub fn uv_map(&self) -> Option<&UvMap> {
        self.uv.as_ref()
    }

    /// The UVs of triangle `t`'s three corners, in the order of its vertices (length units), if the mesh
    /// has UV. This is all a triangle's rest data needs, seam or not.
    #[inline]
    pub fn triangle_uv(&self, t: usize) -> Option<[Vector2<f64>; 3]> {
        let map = self.uv.as_ref()?;
        Some(
            map.corner_ids(t, &self.triangles[t])
                .map(|i| map.coords[i as usize]),
        )
    }

    /// The indices into [`UvMap::coords`] of triangle `t`'s corners, if the mesh has UV (for a map
    /// without seams, the triangle's vertex ids).
    pub fn triangle_uv_ids(&self, t: usize) -> Option<[u32; 3]> {
        let map = self.uv.as_ref()?;
        Some(map.corner_ids(t, &self.triangles[t]))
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

    /// The same mesh with new per-vertex material coordinates (or none), validated again.
    pub fn with_material_coordinates(
        &self,
        uv: Option<Vec<Vector2<f64>>>,
    ) -> Result<TriMesh, MeshError> {
        Self::build(
            self.positions.clone(),
            self.triangles.clone(),
            uv.map(UvMap::per_vertex),
        )
    }

    /// The same mesh with a new [`UvMap`] (or none), validated again.
    pub fn with_uv_map(&self, uv: Option<UvMap>) -> Result<TriMesh, MeshError> {
        Self::build(self.positions.clone(), self.triangles.clone(), uv)
    }
}

/// Checks a UV map against `n` vertices and the triangles, and stores a seamless per-corner map per
/// vertex (compared by value, so equal UVs under different indices are no seam).
fn validate_uv(map: UvMap, n: usize, triangles: &[[u32; 3]]) -> Result<UvMap, MeshError> {
    let Some(corners) = map.corners else {
        if map.coords.len() != n {
            return Err(MeshError::MaterialCoordinateCount {
                uv: map.coords.len(),
                vertices: n,
            });
        }
        if let Some((v, p)) = map
            .coords
            .iter()
            .enumerate()
            .find(|(_, p)| !p.iter().all(|c| c.is_finite()))
        {
            return Err(MeshError::NonFiniteMaterialCoordinate {
                vertex: v as u32,
                value: [p.x, p.y],
            });
        }
        return Ok(map);
    };
    let coords = map.coords;
    if corners.len() != triangles.len() {
        return Err(MeshError::UvCornerCount {
            corners: corners.len(),
            triangles: triangles.len(),
        });
    }
    for (t, c) in corners.iter().enumerate() {
        for (k, &i) in c.iter().enumerate() {
            let Some(p) = coords.get(i as usize) else {
                return Err(MeshError::UvIndexOutOfRange {
                    triangle: t as u32,
                    corner: k as u8,
                    index: i,
                    coords: coords.len(),
                });
            };
            if !p.iter().all(|c| c.is_finite()) {
                return Err(MeshError::NonFiniteUv {
                    triangle: t as u32,
                    corner: k as u8,
                    index: i,
                    value: [p.x, p.y],
                });
            }
        }
    }
    // Seamless if every vertex has one UV value wherever it is used (every vertex is used: validated).
    const UNSET: u32 = u32::MAX;
    let mut first = vec![UNSET; n];
    let mut seam = false;
    'tris: for (tri, c) in triangles.iter().zip(&corners) {
        for (&v, &i) in tri.iter().zip(c) {
            let f = &mut first[v as usize];
            if *f == UNSET {
                *f = i;
            } else if *f != i && coords[*f as usize] != coords[i as usize] {
                seam = true;
                break 'tris;
            }
        }
    }
    if seam {
        Ok(UvMap::per_corner(coords, corners))
    } else {
        Ok(UvMap::per_vertex(
            first.iter().map(|&i| coords[i as usize]).collect(),
        ))
    }
}

/// `Some((area, tolerance x longest edge^2))` if the UV triangle `uv` is degenerate by the test the mesh
/// applies to 3D triangles (`area <= AREA_TOLERANCE l_max^2`, scale-free; a NaN area counts as
/// degenerate), `None` if it is fine. Energies that read their rest shape from UV call it.
pub fn uv_triangle_degeneracy(uv: &[Vector2<f64>; 3]) -> Option<(f64, f64)> {
    let [a, b, c] = *uv;
    let (e1, e2) = (b - a, c - a);
    let area = (e1.x * e2.y - e1.y * e2.x).abs() / 2.0;
    let l2 = [a - b, b - c, c - a]
        .map(|e| e.norm_squared())
        .into_iter()
        .fold(0.0, f64::max);
    let bound = AREA_TOLERANCE * l2;
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let degenerate = !(area > bound);
    degenerate.then_some((area, bound))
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
