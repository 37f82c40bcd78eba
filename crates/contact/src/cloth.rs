//! [`Cloth`]: the cloth as contact sees it: its primitives, its rest lengths, and the coupling stencils
//! (the blocks of the Hessian pattern) every collision is written into.

use drape_mesh::TriMesh;
use nalgebra::Vector3;

/// The cloth's primitives and where each collision's blocks go.
///
/// **Coupling stencils.** Obstacle contact couples only nodes that one cloth element couples already:
/// a vertex against a plane, a sphere or an obstacle triangle touches one vertex; an edge against an
/// obstacle edge, the two ends of a cloth edge; an obstacle vertex against a cloth triangle, its three
/// corners. So the Hessian pattern of contact is fixed: the cloth's vertices (with planes and spheres
/// only) or its triangles (once a mesh obstacle exists), and each collision names a *host* stencil that
/// holds all of its cloth nodes and their slots there.
#[derive(Clone, Debug)]
pub struct Cloth {
    /// The mesh's vertices (the first nodes of the potential).
    pub num_vertices: usize,
    /// The cloth's edges, `[a, b]` with `a < b` (drape-mesh's table).
    pub edges: Vec<[u32; 2]>,
    /// Its triangles.
    pub faces: Vec<[u32; 3]>,
    /// The rest positions (m), for the edge-edge mollifier's thresholds.
    pub rest: Vec<Vector3<f64>>,
    /// 1 (stencils are vertices) or 3 (stencils are triangles).
    pub stencil_len: usize,
    /// Per vertex: its host stencil and its slot there.
    pub vertex_host: Vec<(u32, u8)>,
    /// Per edge: its host stencil and its ends' slots.
    pub edge_host: Vec<(u32, [u8; 2])>,
    /// The average vertex mass (kg), for IPC's stiffness bounds.
    pub average_mass: f64,
}

impl Cloth {
    /// The cloth of `mesh`, with vertex masses `masses` (kg);
    /// triangles as coupling stencils when `faces_as_stencils` (a mesh obstacle exists), else vertices.
    pub fn new(mesh: &TriMesh, masses: &[f64], faces_as_stencils: bool) -> Cloth {
        let n = mesh.num_vertices();
        let faces = mesh.triangles().to_vec();
        let edges = mesh.edges().vertices().to_vec();
        let (stencil_len, vertex_host, edge_host) = if faces_as_stencils {
            let vertex_host = (0..n)
                .map(|v| {
                    let f = mesh.vertex_faces(v)[0];
                    let slot = faces[f as usize]
                        .iter()
                        .position(|&u| u as usize == v)
                        .expect("a vertex's face holds it");
                    (f, slot as u8)
                })
                .collect();
            let edge_faces = mesh.edges().faces();
            let edge_host = edges
                .iter()
                .zip(edge_faces)
                .map(|(e, fs)| {
                    let f = if fs[0] != drape_mesh::NO_FACE {
                        fs[0]
                    } else {
                        fs[1]
                    };
                    let tri = faces[f as usize];
                    let slot =
                        |v: u32| tri.iter().position(|&u| u == v).expect("edge in face") as u8;
                    (f, [slot(e[0]), slot(e[1])])
                })
                .collect();
            (3, vertex_host, edge_host)
        } else {
            (1, (0..n as u32).map(|v| (v, 0u8)).collect(), Vec::new())
        };
        let average_mass = if masses.is_empty() {
            0.0
        } else {
            masses.iter().sum::<f64>() / masses.len() as f64
        };
        Cloth {
            num_vertices: n,
            edges,
            faces,
            rest: mesh.positions().to_vec(),
            stencil_len,
            vertex_host,
            edge_host,
            average_mass,
        }
    }

    /// The number of coupling stencils.
    pub fn num_stencils(&self) -> usize {
        if self.stencil_len == 3 {
            self.faces.len()
        } else {
            self.num_vertices
        }
    }

    /// The nodes of coupling stencil `e`.
    pub fn stencil(&self, e: usize) -> [u32; 3] {
        if self.stencil_len == 3 {
            self.faces[e]
        } else {
            [e as u32; 3]
        }
    }

    /// The host stencil and slots of a collision with cloth nodes `cloth`: one vertex (`k = 1`), the two
    /// ends of an edge (`k = 2`), or the corners of triangle `face` in its own order (`k = 3`).
    pub fn host(&self, cloth: &[u32; 3], k: usize, face: u32) -> (u32, [u8; 3]) {
        match k {
            1 => {
                let (h, s) = self.vertex_host[cloth[0] as usize];
                (h, [s, 0, 0])
            }
            2 => {
                let e = self.edge_index(cloth[0], cloth[1]);
                let (h, [s0, s1]) = self.edge_host[e];
                // the host's slots in the collision's node order
                if cloth[0] == self.edges[e][0] {
                    (h, [s0, s1, 0])
                } else {
                    (h, [s1, s0, 0])
                }
            }
            _ => (face, [0, 1, 2]),
        }
    }

    /// The index of the edge joining `a` and `b` (binary search: drape-mesh's table is sorted).
    pub fn edge_index(&self, a: u32, b: u32) -> usize {
        let key = [a.min(b), a.max(b)];
        self.edges
            .binary_search(&key)
            .expect("a collision's cloth edge is an edge of the cloth")
    }
}
