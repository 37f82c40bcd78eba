//! [`ClampedEdges`]: the clamped-plate boundary condition for hinge bending, by ghost hinges.

use drape_mesh::{NO_FACE, TriMesh};
use nalgebra::{SVector, Vector3};

use super::dihedral::{
    dihedral_angle, dihedral_angle_derivatives, dihedral_angle_gradient, wrap_angle,
};
use super::{plate_stiffness_checked, stiffness_checked};
use crate::element::{ElementDerivatives, ElementEnergy, HandDerived, ReducedEnergy, ReducedMap};
use crate::error::EnergyError;
use crate::material::PlaneStress;
use crate::scalar::{Scalar, constant, re};

/// The term's name, as a scene file and its errors name it.
const NAME: &str = "clamp";

/// Clamped boundary edges for discrete-shells bending: every selected boundary edge gets a *ghost hinge*
/// between its one triangle and a fixed ghost vertex, so that rotating the triangle about the edge costs
/// bending energy, as the clamped plate's boundary condition `dw/dn = 0` demands.
///
/// **Why.** [`HingeBending`](crate::HingeBending) lives on interior edges only: a boundary edge has one
/// triangle and no angle, so on its own the hinge energy leaves every boundary *free* to rotate (a simply
/// supported edge once its vertices are pinned). Pinning two rows of vertices is the usual workaround; it
/// clamps at a distance of one cell and changes with the resolution. A ghost hinge clamps the edge itself.
///
/// **Construction.** For a boundary edge whose triangle is `(p, q, w)` counter-clockwise (the triangle
/// traverses the edge `p -> q`, `w` its wing), the ghost is the mirror image of the *rest* wing through the
/// rest edge line:
///
/// ```text
/// g = 2 (p + s (q - p)) - w,     s = (w - p) . (q - p) / |q - p|^2     (rest positions),
/// ```
///
/// and the element is the hinge `[p, q, w, g]` in the order of [`drape_mesh::Hinge`] (face A = `(p, q, w)`,
/// face B = `(q, p, g)`, consistently oriented), with `g` a constant. Its rest angle is zero (the ghost
/// lies in the plane of the rest triangle; the value computed from the rest positions, zero to round-off,
/// is stored and used). Energy, in the form of [`HingeBending`](crate::HingeBending) with the ghost
/// triangle's area equal to the real one's:
///
/// ```text
/// E_e = k (theta - theta_rest)^2 * 3 |e_rest|^2 / (2 A_rest)      (J),
/// ```
///
/// `theta` the [`dihedral_angle`] of `[p, q, w, g]`, `|e_rest|` the rest edge length, `A_rest` the rest
/// area of the triangle, and `k` (N m) the stiffness of the scene's hinge term: `k = D / 6` from the plate
/// ([`ClampedEdges::new`]) or explicit ([`ClampedEdges::with_stiffness`]).
///
/// **Stencil `N = 3`:** element `e` reads `[p, q, w]` (the ghost is rest data, not a degree of freedom):
/// [`ElementEnergy::element_vertices`] returns exactly those ids.
///
/// **What it assumes.** The ghost is fixed in space, so the clamped edge must stay where it was at rest:
/// pin its vertices (a scene's `[[clamp]]` does). A clamped edge moved by a prescribed motion would drag
/// its triangle against a ghost left behind. The term is not invariant under rigid motions of the whole
/// sheet (that is its purpose): [`ElementEnergy::is_internal`] is `false`.
///
/// **Reduced form.** Like the hinge, the energy depends on the positions only through `theta`
/// ([`ReducedEnergy<3, 1>`]): the closed-form [`dihedral_angle_derivatives`] of the four-vertex hinge,
/// restricted to its three real vertices, is exactly the derivative with the ghost held constant.
/// [`HandDerived`] applies the chain rule by hand.
///
/// References: E. Grinspun, A. Hirani, M. Desbrun, P. Schroeder, "Discrete Shells", SCA 2003 (the energy);
/// ghost (fictitious) nodes for clamped boundaries as in rotation-free shell elements, E. Onate,
/// F. Zarate, "Rotation-free triangular plate and shell elements", IJNME 47 (2000).
#[derive(Clone, Debug)]
pub struct ClampedEdges {
    stiffness: f64,
    elements: Vec<[u32; 3]>,
    rest: Vec<ClampRest>,
}

/// Rest data of one clamped edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClampRest {
    /// The ghost vertex: the rest wing mirrored through the rest edge line (m).
    pub ghost: Vector3<f64>,
    /// `theta_rest` of the ghost hinge, radians (zero to round-off).
    pub angle: f64,
    /// `3 |e_rest|^2 / (2 A_rest)`, dimensionless.
    pub weight: f64,
}

impl ClampedEdges {
    /// Clamps every boundary edge of `mesh` whose two end vertices are both in `clamped` (vertex ids, any
    /// order, repeats allowed), with the plate stiffness `k = D / 6` of `material`.
    ///
    /// Elements are in the mesh's edge order. A set that contains no boundary edge gives a term with no
    /// elements (the caller decides whether that is an error).
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] if `D` is not finite and `> 0`; [`EnergyError::InvalidRest`]
    /// naming the first entry of `clamped` that is not a vertex of the mesh.
    pub fn new(
        mesh: &TriMesh,
        material: PlaneStress,
        clamped: &[u32],
    ) -> Result<ClampedEdges, EnergyError> {
        Self::with_stiffness(mesh, plate_stiffness_checked(NAME, &material)?, clamped)
    }

    /// As [`ClampedEdges::new`] with an explicit stiffness `k` (N m).
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] unless `k` is finite and `> 0`; [`EnergyError::InvalidRest`] for
    /// an entry of `clamped` that is not a vertex.
    pub fn with_stiffness(
        mesh: &TriMesh,
        stiffness: f64,
        clamped: &[u32],
    ) -> Result<ClampedEdges, EnergyError> {
        let stiffness = stiffness_checked(NAME, stiffness)?;
        let n = mesh.num_vertices();
        let mut selected = vec![false; n];
        for (i, &v) in clamped.iter().enumerate() {
            if v as usize >= n {
                return Err(EnergyError::InvalidRest {
                    term: NAME,
                    element: i,
                    why: format!(
                        "clamped vertex {v} is not a vertex of the mesh (ids 0..{n}); give ids \
                         below {n}"
                    ),
                });
            }
            selected[v as usize] = true;
        }
        let x = mesh.positions();
        let edges = mesh.edges();
        let mut elements = Vec::new();
        let mut rest = Vec::new();
        for (&[a, b], &[f0, f1]) in edges.vertices().iter().zip(edges.faces()) {
            if !(selected[a as usize] && selected[b as usize]) {
                continue;
            }
            // f0 traverses a -> b, f1 traverses b -> a; a boundary edge has exactly one.
            let (face, p, q) = match (f0 != NO_FACE, f1 != NO_FACE) {
                (true, false) => (f0, a, b),
                (false, true) => (f1, b, a),
                _ => continue,
            };
            let tri = mesh.triangles()[face as usize];
            let w = *tri
                .iter()
                .find(|&&v| v != p && v != q)
                .expect("a validated triangle has three distinct vertices");
            let (xp, xq, xw) = (x[p as usize], x[q as usize], x[w as usize]);
            let e = xq - xp;
            let s = (xw - xp).dot(&e) / e.norm_squared();
            let ghost = (xp + e * s) * 2.0 - xw;
            let area = e.cross(&(xw - xp)).norm() / 2.0;
            let angle = dihedral_angle(&[xp, xq, xw, ghost]);
            let weight = 3.0 * e.norm_squared() / (2.0 * area);
            if !(angle.is_finite() && weight.is_finite() && ghost.iter().all(|c| c.is_finite())) {
                return Err(EnergyError::InvalidRest {
                    term: NAME,
                    element: elements.len(),
                    why: format!(
                        "boundary edge [{p}, {q}] of triangle {face} has a degenerate rest triangle \
                         (area {area:e}); repair the triangle"
                    ),
                });
            }
            elements.push([p, q, w]);
            rest.push(ClampRest {
                ghost,
                angle,
                weight,
            });
        }
        Ok(ClampedEdges {
            stiffness,
            elements,
            rest,
        })
    }

    /// `k`, N m.
    pub fn stiffness(&self) -> f64 {
        self.stiffness
    }

    /// The elements' vertices `[p, q, w]`: the clamped edge `p -> q` as its triangle traverses it, and
    /// the wing `w`.
    pub fn elements(&self) -> &[[u32; 3]] {
        &self.elements
    }

    /// Ghost, rest angle and weight of every element.
    pub fn rest(&self) -> &[ClampRest] {
        &self.rest
    }

    /// The ghost hinge `[p, q, w, g]` of element `e` at the real vertices `x`.
    #[inline]
    fn hinge<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> [Vector3<T>; 4] {
        let g = self.rest[e].ghost;
        [
            x[0],
            x[1],
            x[2],
            Vector3::new(constant(g.x), constant(g.y), constant(g.z)),
        ]
    }

    #[inline]
    fn hinge_f64(&self, e: usize, x: &[Vector3<f64>; 3]) -> [Vector3<f64>; 4] {
        [x[0], x[1], x[2], self.rest[e].ghost]
    }
}

impl ElementEnergy<3> for ClampedEdges {
    fn name(&self) -> &'static str {
        NAME
    }

    fn num_elements(&self) -> usize {
        self.elements.len()
    }

    fn element_vertices(&self, e: usize) -> [u32; 3] {
        self.elements[e]
    }

    /// `reduced_energy(reduced_coordinates(x))`: `k w wrap(theta - theta_rest)^2`.
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> T {
        self.reduced_energy(e, &self.reduced_coordinates(e, x))
    }

    /// The ghost is fixed in space: a rigid rotation of the sheet changes the energy.
    fn is_internal(&self) -> bool {
        false
    }
}

impl ReducedEnergy<3, 1> for ClampedEdges {
    /// `q = [theta]` of the ghost hinge, the generic [`dihedral_angle`] with the ghost a constant.
    fn reduced_coordinates<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> SVector<T, 1> {
        SVector::from([dihedral_angle(&self.hinge(e, x))])
    }

    /// `psi(theta) = k w wrap(theta - theta_rest)^2`; `+inf` for an undefined angle.
    fn reduced_energy<T: Scalar>(&self, e: usize, q: &SVector<T, 1>) -> T {
        let theta = q[0];
        if !re(theta).is_finite() {
            return constant(f64::INFINITY);
        }
        let rest = self.rest[e];
        let d = wrap_angle::<T>(theta - rest.angle);
        d * d * (self.stiffness * rest.weight)
    }

    /// theta with the closed-form derivatives of the four-vertex hinge, restricted to `[p, q, w]`.
    fn reduced_map(&self, e: usize, x: &[Vector3<f64>; 3]) -> ReducedMap<3, 1> {
        let (theta, gradient, hessian) = dihedral_angle_derivatives(&self.hinge_f64(e, x));
        let h3 = std::array::from_fn(|a| std::array::from_fn(|b| hessian[a][b]));
        ReducedMap {
            q: SVector::from([theta]),
            jacobian: [[gradient[0], gradient[1], gradient[2]]],
            hessian: Some(Box::new([h3])),
        }
    }
}

impl HandDerived<3> for ClampedEdges {
    fn hand_gradient(&self, e: usize, x: &[Vector3<f64>; 3]) -> (f64, [Vector3<f64>; 3]) {
        let (theta, g) = dihedral_angle_gradient(&self.hinge_f64(e, x));
        let g3 = [g[0], g[1], g[2]];
        if theta.is_nan() {
            return (f64::INFINITY, g3);
        }
        let rest = self.rest[e];
        let (d, kw) = (wrap_angle(theta - rest.angle), self.stiffness * rest.weight);
        (kw * d * d, g3.map(|g| g * (2.0 * kw * d)))
    }

    fn hand_hessian(&self, e: usize, x: &[Vector3<f64>; 3]) -> ElementDerivatives<3> {
        let (theta, g, h) = dihedral_angle_derivatives(&self.hinge_f64(e, x));
        let rest = self.rest[e];
        let (d, kw) = (wrap_angle(theta - rest.angle), self.stiffness * rest.weight);
        let mut out = ElementDerivatives::<3>::zero();
        if theta.is_nan() {
            out.value = f64::INFINITY;
            out.gradient = [g[0], g[1], g[2]];
            out.hessian = std::array::from_fn(|a| std::array::from_fn(|b| h[a][b]));
            return out;
        }
        let (c1, c2) = (2.0 * kw, 2.0 * kw * d);
        out.value = kw * d * d;
        for a in 0..3 {
            out.gradient[a] = g[a] * c2;
            for b in 0..3 {
                out.hessian[a][b] = g[a] * (g[b] * c1).transpose() + h[a][b] * c2;
            }
        }
        out
    }
}
