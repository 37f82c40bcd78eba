//! [`Springs`]: the spring set of a cloth, built from a mesh (and its quad cells) or given explicitly,
//! with the global sums of forces, potential and Jacobian blocks.

use drape_mesh::TriMesh;
use nalgebra::Vector3;

use crate::error::SpringError;
use crate::jacobian::BlockTriplets;
use crate::spring::{Family, Spring};

/// Stiffness and damping of one spring family.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FamilyParams {
    /// Stiffness `k` (N/m), finite and >= 0.
    pub stiffness: f64,
    /// Damping coefficient `c` along the spring (N s/m), finite and >= 0.
    pub damping: f64,
}

impl FamilyParams {
    /// A family with stiffness `k` (N/m) and damping `c` (N s/m).
    pub fn new(stiffness: f64, damping: f64) -> FamilyParams {
        FamilyParams { stiffness, damping }
    }

    fn check(&self, family: Family) -> Result<(), SpringError> {
        for (parameter, value) in [("stiffness", self.stiffness), ("damping", self.damping)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(SpringError::InvalidFamilyParameter {
                    family,
                    parameter,
                    value,
                });
            }
        }
        Ok(())
    }
}

/// The parameters of the three families. A family with `k = c = 0` is built but inert.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpringParams {
    pub structural: FamilyParams,
    pub shear: FamilyParams,
    pub bend: FamilyParams,
}

impl SpringParams {
    /// The same stiffness and damping for every family.
    pub fn uniform(params: FamilyParams) -> SpringParams {
        SpringParams {
            structural: params,
            shear: params,
            bend: params,
        }
    }

    /// The parameters of `family`.
    pub fn family(&self, family: Family) -> FamilyParams {
        match family {
            Family::Structural => self.structural,
            Family::Shear => self.shear,
            Family::Bend => self.bend,
        }
    }

    fn check(&self) -> Result<(), SpringError> {
        Family::ALL
            .into_iter()
            .try_for_each(|f| self.family(f).check(f))
    }
}

/// A validated set of springs over `num_vertices` vertices.
///
/// # The families, on a triangle mesh
///
/// A triangle mesh has edges and hinges but no quads, and the classic model's "shear" springs ("the
/// diagonals that resist collapse of a face") are defined on quads. So:
///
/// * **structural**: one spring per mesh edge, `[a, b]` with `a < b`, in edge order.
/// * **shear**: only when the quad cells the mesh was cut from are given ([`Springs::from_quads`]).
///   A quad `[c0, c1, c2, c3]` (corners in cyclic order, each side a mesh edge) is *cut* by its diagonal
///   `c0-c2` when that is an interior edge whose hinge has the wings `{c1, c3}` (the cell is the two
///   triangles of that hinge), and likewise for `c1-c3`. A cut cell gets one shear spring on the
///   diagonal the triangulation lacks, which is exactly that hinge's wing pair; the spring takes the
///   hinge's order `[x2, x3]`. A cell not cut by either diagonal (the crossed pattern, whose centre
///   vertex already braces it) gets none. With [`Springs::from_mesh`] there are no shear springs.
/// * **bend**: one spring per hinge, between its wings `[x2, x3]`, in hinge order, except the hinges
///   that cut a given quad (their wing pair is the shear spring). On a grid these join vertices two cells
///   apart across each interior edge, not the "skip one vertex" springs of the quad-mesh literature.
///
/// Springs are stored structural first (edge order), then shear (quad order), then bend (hinge order).
/// Rest lengths are the distances in the mesh's rest positions.
#[derive(Clone, Debug, PartialEq)]
pub struct Springs {
    num_vertices: usize,
    springs: Vec<Spring>,
}

impl Springs {
    /// Validates an explicit spring list over `num_vertices` vertices (the raw constructor).
    ///
    /// # Errors
    /// The first spring with a vertex out of range ([`SpringError::SpringVertexOutOfRange`]), joining a
    /// vertex to itself ([`SpringError::SpringSameVertex`]), with a negative or non-finite stiffness or
    /// damping ([`SpringError::InvalidSpringParameter`]), or a rest length that is not finite and > 0
    /// ([`SpringError::NonPositiveRestLength`]).
    pub fn new(num_vertices: usize, springs: Vec<Spring>) -> Result<Springs, SpringError> {
        for (s, spring) in springs.iter().enumerate() {
            let family = spring.family;
            for &vertex in &spring.vertices {
                if vertex as usize >= num_vertices {
                    return Err(SpringError::SpringVertexOutOfRange {
                        spring: s,
                        family,
                        vertex,
                        vertices: num_vertices,
                    });
                }
            }
            if spring.vertices[0] == spring.vertices[1] {
                return Err(SpringError::SpringSameVertex {
                    spring: s,
                    family,
                    vertex: spring.vertices[0],
                });
            }
            for (parameter, value) in [("stiffness", spring.stiffness), ("damping", spring.damping)]
            {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(SpringError::InvalidSpringParameter {
                        spring: s,
                        family,
                        vertices: spring.vertices,
                        parameter,
                        value,
                    });
                }
            }
            if !(spring.rest_length.is_finite() && spring.rest_length > 0.0) {
                return Err(SpringError::NonPositiveRestLength {
                    spring: s,
                    family,
                    vertices: spring.vertices,
                    rest_length: spring.rest_length,
                });
            }
        }
        Ok(Springs {
            num_vertices,
            springs,
        })
    }

    /// Structural springs on every edge and bend springs across every hinge; no shear springs (a
    /// triangle mesh has no quads; see the type's documentation).
    ///
    /// # Errors
    /// [`SpringError::InvalidFamilyParameter`] for a negative or non-finite stiffness or damping;
    /// [`SpringError::NonPositiveRestLength`] for a bend spring whose wings coincide in the rest mesh.
    pub fn from_mesh(mesh: &TriMesh, params: &SpringParams) -> Result<Springs, SpringError> {
        Self::build(mesh, &[], params)
    }

    /// Structural, shear and bend springs of a mesh cut from the quad cells `quads` (each
    /// `[c0, c1, c2, c3]` in cyclic order, as [`drape_mesh::Grid::quads`] gives them).
    ///
    /// # Errors
    /// As [`Springs::from_mesh`], and for the first quad with a corner out of range, a repeated corner,
    /// a side that is not a mesh edge, a cut already claimed by an earlier quad, or cut by both diagonals.
    pub fn from_quads(
        mesh: &TriMesh,
        quads: &[[u32; 4]],
        params: &SpringParams,
    ) -> Result<Springs, SpringError> {
        Self::build(mesh, quads, params)
    }

    fn build(
        mesh: &TriMesh,
        quads: &[[u32; 4]],
        params: &SpringParams,
    ) -> Result<Springs, SpringError> {
        params.check()?;
        let rest = mesh.positions();
        let spring = |vertices: [u32; 2], family: Family| {
            let p = params.family(family);
            Spring {
                vertices,
                rest_length: (rest[vertices[0] as usize] - rest[vertices[1] as usize]).norm(),
                stiffness: p.stiffness,
                damping: p.damping,
                family,
            }
        };
        let edges = mesh.edges();
        let hinges = mesh.hinges().as_slice();
        let cut_of_quad = cuts(mesh, quads)?;
        let mut is_cut = vec![false; hinges.len()];
        for &h in cut_of_quad.iter().flatten() {
            is_cut[h] = true;
        }
        let mut springs = Vec::with_capacity(edges.len() + hinges.len());
        springs.extend(
            edges
                .vertices()
                .iter()
                .map(|&e| spring(e, Family::Structural)),
        );
        springs.extend(cut_of_quad.iter().flatten().map(|&h| {
            let [_, _, x2, x3] = hinges[h].vertices;
            spring([x2, x3], Family::Shear)
        }));
        springs.extend(
            hinges
                .iter()
                .zip(&is_cut)
                .filter(|(_, cut)| !**cut)
                .map(|(h, _)| spring([h.vertices[2], h.vertices[3]], Family::Bend)),
        );
        Springs::new(mesh.num_vertices(), springs)
    }

    /// The number of vertices the springs act on.
    pub fn num_vertices(&self) -> usize {
        self.num_vertices
    }

    /// The springs.
    pub fn as_slice(&self) -> &[Spring] {
        &self.springs
    }

    /// The number of springs.
    pub fn len(&self) -> usize {
        self.springs.len()
    }

    /// Whether there are no springs.
    pub fn is_empty(&self) -> bool {
        self.springs.is_empty()
    }

    /// The number of springs of `family`.
    pub fn count(&self, family: Family) -> usize {
        self.springs.iter().filter(|s| s.family == family).count()
    }

    /// The springs of `family`, in storage order.
    pub fn of_family(&self, family: Family) -> impl Iterator<Item = &Spring> {
        self.springs.iter().filter(move |s| s.family == family)
    }

    fn check_len(&self, what: &'static str, len: usize) -> Result<(), SpringError> {
        if len != self.num_vertices {
            return Err(SpringError::VertexCount {
                what,
                len,
                vertices: self.num_vertices,
            });
        }
        Ok(())
    }

    /// Adds every spring's elastic and damping forces (N) to `out`, at positions `x` and velocities `v`.
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if a slice does not have one entry per vertex.
    pub fn add_forces(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        out: &mut [Vector3<f64>],
    ) -> Result<(), SpringError> {
        self.check_len("the positions", x.len())?;
        self.check_len("the velocities", v.len())?;
        self.check_len("the force buffer", out.len())?;
        for s in &self.springs {
            let f = s.force(&gather(s.vertices, x), &gather(s.vertices, v));
            scatter(s.vertices, f, out);
        }
        Ok(())
    }

    /// Adds every spring's Hooke force (N) to `out` (no damping).
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if a slice does not have one entry per vertex.
    pub fn add_elastic_forces(
        &self,
        x: &[Vector3<f64>],
        out: &mut [Vector3<f64>],
    ) -> Result<(), SpringError> {
        self.check_len("the positions", x.len())?;
        self.check_len("the force buffer", out.len())?;
        for s in &self.springs {
            scatter(s.vertices, s.elastic_force(&gather(s.vertices, x)), out);
        }
        Ok(())
    }

    /// Total elastic potential `sum k (l - L)^2 / 2` (J).
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if `x` does not have one entry per vertex.
    pub fn potential(&self, x: &[Vector3<f64>]) -> Result<f64, SpringError> {
        self.check_len("the positions", x.len())?;
        Ok(self
            .springs
            .iter()
            .map(|s| s.potential(&gather(s.vertices, x)))
            .sum())
    }

    /// Adds every spring's four blocks of `df/dx` (elastic and damping, N/m) to `dfdx` and of `df/dv`
    /// (N s/m) to `dfdv` (see [`Spring::jacobian`]).
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if a slice or matrix does not have one entry per vertex.
    pub fn add_jacobians(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        dfdx: &mut BlockTriplets,
        dfdv: &mut BlockTriplets,
    ) -> Result<(), SpringError> {
        self.check_len("the positions", x.len())?;
        self.check_len("the velocities", v.len())?;
        self.check_len("the df/dx matrix", dfdx.num_vertices())?;
        self.check_len("the df/dv matrix", dfdv.num_vertices())?;
        for s in &self.springs {
            let j = s.jacobian(&gather(s.vertices, x), &gather(s.vertices, v));
            dfdx.add_spring(s.vertices, &j.dx)?;
            dfdv.add_spring(s.vertices, &j.dv)?;
        }
        Ok(())
    }

    /// Adds every spring's four blocks of the Hooke force Jacobian `df/dx` (N/m) to `dfdx`; this is
    /// minus the Hessian of [`Springs::potential`].
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if `x` or `dfdx` does not have one entry per vertex.
    pub fn add_elastic_jacobian(
        &self,
        x: &[Vector3<f64>],
        dfdx: &mut BlockTriplets,
    ) -> Result<(), SpringError> {
        self.check_len("the positions", x.len())?;
        self.check_len("the df/dx matrix", dfdx.num_vertices())?;
        for s in &self.springs {
            dfdx.add_spring(s.vertices, &s.elastic_jacobian(&gather(s.vertices, x)))?;
        }
        Ok(())
    }
}

/// A spring's two entries of a per-vertex table, in its local order.
#[inline]
pub(crate) fn gather(vertices: [u32; 2], y: &[Vector3<f64>]) -> [Vector3<f64>; 2] {
    vertices.map(|v| y[v as usize])
}

/// Adds a spring's force on its local vertex 0 to that vertex and its negative to vertex 1.
#[inline]
fn scatter(vertices: [u32; 2], f: Vector3<f64>, out: &mut [Vector3<f64>]) {
    out[vertices[0] as usize] += f;
    out[vertices[1] as usize] -= f;
}

/// For each quad, the hinge that cuts it (see [`Springs`]), after validating the quads.
fn cuts(mesh: &TriMesh, quads: &[[u32; 4]]) -> Result<Vec<Option<usize>>, SpringError> {
    let n = mesh.num_vertices();
    let edges = mesh.edges().vertices();
    let hinges = mesh.hinges().as_slice();
    let edge_id = |a: u32, b: u32| edges.binary_search(&[a.min(b), a.max(b)]).ok();
    // The hinge on edge p-r, if its wings are exactly {w0, w1}.
    let cut = |p: u32, r: u32, w: [u32; 2]| {
        let e = edge_id(p, r)? as u32;
        let h = hinges.binary_search_by_key(&e, |h| h.edge).ok()?;
        let [_, _, x2, x3] = hinges[h].vertices;
        ((x2 == w[0] && x3 == w[1]) || (x2 == w[1] && x3 == w[0])).then_some(h)
    };
    let mut claimed_by: Vec<Option<usize>> = vec![None; hinges.len()];
    let mut result = Vec::with_capacity(quads.len());
    for (q, &corners) in quads.iter().enumerate() {
        if let Some(&vertex) = corners.iter().find(|&&c| c as usize >= n) {
            return Err(SpringError::QuadVertexOutOfRange {
                quad: q,
                vertex,
                vertices: n,
            });
        }
        let mut sorted = corners;
        sorted.sort_unstable();
        if sorted.windows(2).any(|w| w[0] == w[1]) {
            return Err(SpringError::QuadRepeatedVertex { quad: q, corners });
        }
        for k in 0..4 {
            let side = [corners[k], corners[(k + 1) % 4]];
            if edge_id(side[0], side[1]).is_none() {
                return Err(SpringError::QuadSideNotAnEdge {
                    quad: q,
                    corners,
                    side,
                });
            }
        }
        let [c0, c1, c2, c3] = corners;
        let h = match (cut(c0, c2, [c1, c3]), cut(c1, c3, [c0, c2])) {
            (Some(h), None) | (None, Some(h)) => h,
            (None, None) => {
                result.push(None);
                continue;
            }
            (Some(_), Some(_)) => return Err(SpringError::AmbiguousQuad { quad: q, corners }),
        };
        if let Some(first) = claimed_by[h] {
            let [x0, x1, _, _] = hinges[h].vertices;
            return Err(SpringError::DuplicateQuad {
                first,
                second: q,
                diagonal: [x0, x1],
            });
        }
        claimed_by[h] = Some(q);
        result.push(Some(h));
    }
    Ok(result)
}
