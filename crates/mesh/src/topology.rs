//! Edges, hinges, boundary and one-ring tables of a [`TriMesh`](crate::TriMesh).
//!
//! All tables are flat arrays; every vertex-to-element incidence is a [`Csr`] table.

use crate::csr::Csr;
use crate::error::MeshError;

/// Marks a missing face (the second face of a boundary edge).
pub const NO_FACE: u32 = u32::MAX;

/// The unique edges of a mesh.
///
/// Edge `e` joins `vertices[e] = [a, b]` with `a < b`. `faces[e] = [f0, f1]`: `f0` is the triangle that
/// traverses the edge from `a` to `b`, `f1` the one that traverses it from `b` to `a`, either may be
/// [`NO_FACE`] on a boundary edge (exactly one is). Edges are sorted by `(a, b)`.
#[derive(Clone, Debug)]
pub struct Edges {
    vertices: Vec<[u32; 2]>,
    faces: Vec<[u32; 2]>,
    triangle_edges: Vec<[u32; 3]>,
}

impl Edges {
    /// Builds the edge table, rejecting non-manifold and inconsistently oriented edges.
    pub(crate) fn build(_vertices: usize, triangles: &[[u32; 3]]) -> Result<Edges, MeshError> {
        // One half-edge per (triangle, local side k): from v[k] to v[k+1]. Sorted by the undirected key.
        let mut half: Vec<(u64, u32)> = Vec::with_capacity(3 * triangles.len());
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = ((a.min(b) as u64) << 32) | a.max(b) as u64;
                half.push((key, (3 * t + k) as u32));
            }
        }
        half.sort_unstable();
        let mut vertices = Vec::with_capacity(half.len() / 2 + 1);
        let mut faces = Vec::with_capacity(half.len() / 2 + 1);
        let mut triangle_edges = vec![[0u32; 3]; triangles.len()];
        let mut i = 0;
        while i < half.len() {
            let key = half[i].0;
            let mut j = i + 1;
            while j < half.len() && half[j].0 == key {
                j += 1;
            }
            let (a, b) = ((key >> 32) as u32, key as u32);
            if j - i > 2 {
                return Err(MeshError::NonManifoldEdge {
                    edge: [a, b],
                    triangles: half[i..j].iter().map(|h| h.1 / 3).collect(),
                });
            }
            let e = vertices.len() as u32;
            let mut f = [NO_FACE; 2];
            for h in &half[i..j] {
                let (t, k) = ((h.1 / 3) as usize, (h.1 % 3) as usize);
                let forward = triangles[t][k] == a;
                let slot = if forward { 0 } else { 1 };
                if f[slot] != NO_FACE {
                    let (from, to) = if forward { (a, b) } else { (b, a) };
                    return Err(MeshError::InconsistentOrientation {
                        edge: [from, to],
                        triangles: [f[slot], t as u32],
                    });
                }
                f[slot] = t as u32;
                triangle_edges[t][k] = e;
            }
            vertices.push([a, b]);
            faces.push(f);
            i = j;
        }
        Ok(Edges {
            vertices,
            faces,
            triangle_edges,
        })
    }

    /// The number of unique edges.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// Whether there are no edges (never, for a valid mesh).
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// `[a, b]` with `a < b` for each edge.
    pub fn vertices(&self) -> &[[u32; 2]] {
        &self.vertices
    }

    /// `[f0, f1]` for each edge: `f0` traverses `a -> b`, `f1` traverses `b -> a`; [`NO_FACE`] if absent.
    pub fn faces(&self) -> &[[u32; 2]] {
        &self.faces
    }

    /// For triangle `t`, `triangle_edges()[t][k]` is the edge from its vertex `k` to vertex `k + 1 (mod 3)`.
    pub fn triangle_edges(&self) -> &[[u32; 3]] {
        &self.triangle_edges
    }

    /// Whether edge `e` has two faces.
    pub fn is_interior(&self, e: usize) -> bool {
        self.faces[e][0] != NO_FACE && self.faces[e][1] != NO_FACE
    }
}

/// An interior edge with the two triangles that share it: the stencil of every bending energy.
///
/// Vertex order (the one every bending term reads): `vertices = [x0, x1, x2, x3]` where `x0 < x1` are
/// the edge's end points, `x2` is the third vertex of face A = `faces[0]`, which traverses the edge
/// `x0 -> x1` (so A = (x0, x1, x2) counter-clockwise), and `x3` is the third vertex of face B = `faces[1]`,
/// which traverses it `x1 -> x0` (so B = (x1, x0, x3) counter-clockwise).
///
/// ```text
///        x2
///       /  \      A
///     x0 ---- x1      (edge e = x1 - x0)
///       \  /      B
///        x3
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Hinge {
    pub vertices: [u32; 4],
    pub faces: [u32; 2],
    pub edge: u32,
}

/// All hinges of a mesh, in edge order, and for each vertex the hinges it belongs to.
#[derive(Clone, Debug)]
pub struct Hinges {
    hinges: Vec<Hinge>,
    per_vertex: Csr,
}

impl Hinges {
    pub(crate) fn build(n: usize, triangles: &[[u32; 3]], edges: &Edges) -> Hinges {
        let mut hinges = Vec::new();
        for (e, (&[a, b], &[fa, fb])) in edges.vertices().iter().zip(edges.faces()).enumerate() {
            if fa == NO_FACE || fb == NO_FACE {
                continue;
            }
            let opposite = |t: u32| {
                *triangles[t as usize]
                    .iter()
                    .find(|&&v| v != a && v != b)
                    .expect("triangle has 3 distinct vertices")
            };
            hinges.push(Hinge {
                vertices: [a, b, opposite(fa), opposite(fb)],
                faces: [fa, fb],
                edge: e as u32,
            });
        }
        let pairs = hinges
            .iter()
            .enumerate()
            .flat_map(|(h, hinge)| hinge.vertices.map(|v| (v, h as u32)));
        let per_vertex = Csr::from_pairs(n, pairs);
        Hinges { hinges, per_vertex }
    }

    /// The hinges, one per interior edge, in ascending edge order.
    pub fn as_slice(&self) -> &[Hinge] {
        &self.hinges
    }

    /// The number of hinges.
    pub fn len(&self) -> usize {
        self.hinges.len()
    }

    /// Whether the mesh has no interior edge.
    pub fn is_empty(&self) -> bool {
        self.hinges.is_empty()
    }

    /// For each vertex, the hinges that contain it (in any of the four places), ascending.
    pub fn per_vertex(&self) -> &Csr {
        &self.per_vertex
    }
}

/// Boundary edges (those with one face) and boundary vertices.
#[derive(Clone, Debug)]
pub struct Boundary {
    edges: Vec<u32>,
    vertices: Vec<u32>,
    is_boundary: Vec<bool>,
}

impl Boundary {
    pub(crate) fn build(n: usize, edges: &Edges) -> Boundary {
        let be: Vec<u32> = (0..edges.len())
            .filter(|&e| !edges.is_interior(e))
            .map(|e| e as u32)
            .collect();
        let mut is_boundary = vec![false; n];
        for &e in &be {
            for v in edges.vertices()[e as usize] {
                is_boundary[v as usize] = true;
            }
        }
        let vertices = (0..n as u32).filter(|&v| is_boundary[v as usize]).collect();
        Boundary {
            edges: be,
            vertices,
            is_boundary,
        }
    }

    /// Boundary edge ids, ascending.
    pub fn edges(&self) -> &[u32] {
        &self.edges
    }

    /// Boundary vertex ids, ascending.
    pub fn vertices(&self) -> &[u32] {
        &self.vertices
    }

    /// Whether vertex `v` lies on the boundary.
    pub fn contains(&self, v: usize) -> bool {
        self.is_boundary[v]
    }
}

/// For every vertex: incident triangles, incident edges and neighbour vertices, as CSR tables with
/// ascending rows. (Incident hinges live with the hinges: [`Hinges::per_vertex`].)
#[derive(Clone, Debug)]
pub struct OneRing {
    pub faces: Csr,
    pub edges: Csr,
    pub neighbours: Csr,
}

impl OneRing {
    pub(crate) fn build(n: usize, triangles: &[[u32; 3]], edges: &Edges) -> OneRing {
        let faces = Csr::from_pairs(
            n,
            triangles
                .iter()
                .enumerate()
                .flat_map(|(t, tri)| tri.map(|v| (v, t as u32))),
        );
        let ev = edges.vertices();
        let edge_pairs = ev
            .iter()
            .enumerate()
            .flat_map(|(e, &[a, b])| [(a, e as u32), (b, e as u32)]);
        let edges_csr = Csr::from_pairs(n, edge_pairs);
        // Neighbours in ascending order: edges are sorted by (a, b), so for vertex v the neighbours b > v
        // come in order from its "a" edges but the neighbours a < v are interleaved; sort each row.
        let mut neighbours = Csr::from_pairs(n, ev.iter().flat_map(|&[a, b]| [(a, b), (b, a)]));
        neighbours.sort_rows();
        OneRing {
            faces,
            edges: edges_csr,
            neighbours,
        }
    }
}
