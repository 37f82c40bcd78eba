//! [`QuadraticBending`]: the quadratic bending model of Bergou, Wardetzky, Harmon, Zorin & Grinspun (2006).

use drape_mesh::TriMesh;
use nalgebra::{Matrix3, SVector, Vector3};

use super::{face_areas, plate_stiffness_checked, stiffness_checked};
use crate::element::{ElementDerivatives, ElementEnergy, HandDerived, ReducedEnergy, ReducedMap};
use crate::error::EnergyError;
use crate::material::PlaneStress;
use crate::scalar::{Scalar, constant};

/// The term's name, as a scene file and its errors name it.
const NAME: &str = "quadratic";

/// The largest rest flatness residual accepted, `|sum_i K_i x_i,rest| / |e_rest|` (about the rest dihedral
/// angle in radians, for small angles): one microradian.
pub const FLATNESS_TOLERANCE: f64 = 1e-6;

/// Quadratic (isometric) bending: one element per hinge, energy
///
/// ```text
/// E_e = k * 3 / (A_A,rest + A_B,rest) * | sum_i K_i x_i |^2          (J),
/// ```
///
/// with `k` (N m) the stiffness, the same `k = D / 6` as [`HingeBending`](super::HingeBending), and the stencil `K` (4 numbers,
/// dimensionless) built from the cotangents of the *rest* triangles' angles at the edge's end points,
/// in the hinge order `[x0, x1, x2, x3]` of [`drape_mesh::Hinge`] (face A = `(x0, x1, x2)`, face B =
/// `(x1, x0, x3)`; `alpha_F(v)` is face F's rest angle at vertex `v`):
///
/// ```text
/// K = ( cot alpha_A(x1) + cot alpha_B(x1),
///       cot alpha_A(x0) + cot alpha_B(x0),
///      -cot alpha_A(x0) - cot alpha_A(x1),
///      -cot alpha_B(x0) - cot alpha_B(x1) ).
/// ```
///
/// **Where `K` comes from.** Linearise the dihedral angle about a flat rest hinge with unit normal `n`:
/// for normal displacements `z_i n`, `theta ~ sum_i (grad_i theta . n) z_i`, and the closed-form gradient
/// (see [`super::dihedral`]) gives `|e| grad_i theta . n = K_i` exactly, using
/// `|e| s / h = cot alpha(x0)`, `|e| (1 - s) / h = cot alpha(x1)`, `|e| / h = cot alpha(x0) + cot alpha(x1)`.
/// So `sum_i K_i x_i ~ theta |e| n` for small bending of the flat state, the discrete mean-curvature normal
/// integrated over the hinge, and `E_e ~ k * 3 theta^2 |e|^2 / (A_A + A_B)`: the hinge energy. `K` is the
/// cotangent-Laplacian stencil of the edge (Bergou et al. 2006; Wardetzky et al. 2007): `sum_i K_i = 0` and
/// `sum_i K_i x_i,rest = 0` for a flat rest hinge, so it annihilates affine maps and the energy is zero at
/// rest, invariant under rigid motions, and a quadratic form in `x` with the constant Hessian
/// `H_ab = 2 k w K_a K_b I_3`, `w = 3 / (A_A + A_B)` (1/m^2).
///
/// **Flat rest states only.** The model measures bending relative to the plane: on a curved rest hinge
/// `sum_i K_i x_i,rest = theta_rest |e| n != 0`, which this energy would penalise, so the rest state would not
/// be at rest. [`QuadraticBending::new`] therefore rejects any hinge whose rest residual exceeds
/// [`FLATNESS_TOLERANCE`]; use [`HingeBending`](super::HingeBending) for curved rest shapes.
///
/// **Where it agrees with the hinge, and where not.** At a flat rest state both models have the same
/// Hessian for displacements along the normal (`2 k w K_a K_b n n^T`). The hinge's in-plane entries are zero
/// (theta does not change to first order under in-plane motion), this model's are not: `|sum K_i x_i|^2`
/// also counts the in-plane part of the discrete Laplacian of the positions, which vanishes only for
/// isometric (length-preserving) deformations. The model is exact for isometric bending and is meant to be
/// paired with a stiff membrane that keeps deformations near-isometric (Bergou et al. 2006, section 4;
/// Wardetzky et al. 2007).
///
/// **Reduced form.** `q = sum_i K_i x_i` (`R = 3`, affine: `dq_k / dx_a = K_a e_k`), `psi(q) = k w |q|^2`.
///
/// References: M. Bergou, M. Wardetzky, D. Harmon, D. Zorin, E. Grinspun, "A quadratic bending model for
/// inextensible surfaces", SGP 2006; M. Wardetzky, M. Bergou, D. Harmon, D. Zorin, E. Grinspun, "Discrete
/// quadratic curvature energies", CAGD 2007.
#[derive(Clone, Debug)]
pub struct QuadraticBending {
    stiffness: f64,
    hinges: Vec<[u32; 4]>,
    rest: Vec<QuadraticRest>,
}

/// Rest data of one hinge of [`QuadraticBending`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadraticRest {
    /// The cotangent stencil `K` in hinge order (dimensionless); sums to zero.
    pub stencil: [f64; 4],
    /// `w = 3 / (A_A,rest + A_B,rest)`, 1/m^2.
    pub weight: f64,
}

impl QuadraticBending {
    /// Quadratic bending of `mesh` (rest state: its positions, which must be flat) with the plate stiffness
    /// `k = D / 6` ([`HingeBending::plate_stiffness`](super::HingeBending::plate_stiffness)).
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] if `D` is not finite and positive; [`EnergyError::InvalidRest`]
    /// naming the first hinge that is not flat (see [`FLATNESS_TOLERANCE`]).
    pub fn new(mesh: &TriMesh, material: PlaneStress) -> Result<QuadraticBending, EnergyError> {
        Self::with_stiffness(mesh, plate_stiffness_checked(NAME, &material)?)
    }

    /// Quadratic bending of `mesh` with an explicit stiffness `k` (N m), for experiments.
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] unless `k` is finite and `> 0`; [`EnergyError::InvalidRest`]
    /// naming the first hinge that is not flat.
    pub fn with_stiffness(mesh: &TriMesh, stiffness: f64) -> Result<QuadraticBending, EnergyError> {
        let stiffness = stiffness_checked(NAME, stiffness)?;
        let positions = mesh.positions();
        let hinges: Vec<[u32; 4]> = mesh
            .hinges()
            .as_slice()
            .iter()
            .map(|h| h.vertices)
            .collect();
        let mut rest = Vec::with_capacity(hinges.len());
        for (i, vertices) in hinges.iter().enumerate() {
            let x = vertices.map(|v| positions[v as usize]);
            let stencil = cotangent_stencil(&x);
            let e = x[1] - x[0];
            let (area_a, area_b) = face_areas(&x);
            let weight = 3.0 / (area_a + area_b);
            // Relative to x0, so that a far-away origin does not add round-off.
            let residual = (1..4)
                .map(|k| (x[k] - x[0]) * stencil[k])
                .sum::<Vector3<f64>>()
                .norm()
                / e.norm();
            if !(residual <= FLATNESS_TOLERANCE && weight.is_finite()) {
                return Err(EnergyError::InvalidRest {
                    term: NAME,
                    element: i,
                    why: format!(
                        "hinge {vertices:?} is not flat at rest: |sum K_i x_i| / |e| = {residual:e} \
                         (about its rest dihedral angle, rad) exceeds {FLATNESS_TOLERANCE:e}. Quadratic bending \
                         assumes a flat rest state; use hinge bending for a curved rest shape"
                    ),
                });
            }
            rest.push(QuadraticRest { stencil, weight });
        }
        Ok(QuadraticBending {
            stiffness,
            hinges,
            rest,
        })
    }

    /// `k`, N m.
    pub fn stiffness(&self) -> f64 {
        self.stiffness
    }

    /// The hinges' vertices, `[x0, x1, x2, x3]` each, in the mesh's hinge order.
    pub fn hinges(&self) -> &[[u32; 4]] {
        &self.hinges
    }

    /// Stencil and weight of every hinge.
    pub fn rest(&self) -> &[QuadraticRest] {
        &self.rest
    }

    /// `q = sum_i K_i x_i` in f64.
    #[inline]
    fn curvature_vector(&self, e: usize, x: &[Vector3<f64>; 4]) -> Vector3<f64> {
        let k = self.rest[e].stencil;
        x[0] * k[0] + x[1] * k[1] + x[2] * k[2] + x[3] * k[3]
    }
}

/// The cotangent stencil `K` of a rest hinge `[x0, x1, x2, x3]`; see [`QuadraticBending`].
pub fn cotangent_stencil(x: &[Vector3<f64>; 4]) -> [f64; 4] {
    // cot of the angle at `v` between `a - v` and `b - v`.
    let cot = |v: usize, a: usize, b: usize| {
        let (u, w) = (x[a] - x[v], x[b] - x[v]);
        u.dot(&w) / u.cross(&w).norm()
    };
    let (a0, a1) = (cot(0, 1, 2), cot(1, 0, 2));
    let (b0, b1) = (cot(0, 1, 3), cot(1, 0, 3));
    [a1 + b1, a0 + b0, -(a0 + a1), -(b0 + b1)]
}

impl ElementEnergy<4> for QuadraticBending {
    fn name(&self) -> &'static str {
        NAME
    }

    fn num_elements(&self) -> usize {
        self.hinges.len()
    }

    fn element_vertices(&self, e: usize) -> [u32; 4] {
        self.hinges[e]
    }

    /// `reduced_energy(reduced_coordinates(x))`: `k w |sum_i K_i x_i|^2`.
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 4]) -> T {
        self.reduced_energy(e, &self.reduced_coordinates(e, x))
    }
}

impl ReducedEnergy<4, 3> for QuadraticBending {
    /// `q = sum_i K_i x_i` (m).
    fn reduced_coordinates<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 4]) -> SVector<T, 3> {
        let k = self.rest[e].stencil.map(constant::<T>);
        x[0] * k[0] + x[1] * k[1] + x[2] * k[2] + x[3] * k[3]
    }

    /// `psi(q) = k w |q|^2`.
    fn reduced_energy<T: Scalar>(&self, e: usize, q: &SVector<T, 3>) -> T {
        q.dot(q) * (self.stiffness * self.rest[e].weight)
    }

    /// Affine: `dq_k / dx_a = K_a e_k`, no Hessian.
    fn reduced_map(&self, e: usize, x: &[Vector3<f64>; 4]) -> ReducedMap<4, 3> {
        let k = self.rest[e].stencil;
        ReducedMap {
            q: self.curvature_vector(e, x),
            jacobian: [0, 1, 2].map(|c| k.map(|ka| Vector3::ith(c, ka))),
            hessian: None,
        }
    }
}

impl HandDerived<4> for QuadraticBending {
    fn hand_gradient(&self, e: usize, x: &[Vector3<f64>; 4]) -> (f64, [Vector3<f64>; 4]) {
        let q = self.curvature_vector(e, x);
        let kw = self.stiffness * self.rest[e].weight;
        let k = self.rest[e].stencil;
        (kw * q.norm_squared(), k.map(|ka| q * (2.0 * kw * ka)))
    }

    /// Constant Hessian `H_ab = 2 k w K_a K_b I_3`.
    fn hand_hessian(&self, e: usize, x: &[Vector3<f64>; 4]) -> ElementDerivatives<4> {
        let (value, gradient) = self.hand_gradient(e, x);
        let kw2 = 2.0 * self.stiffness * self.rest[e].weight;
        let k = self.rest[e].stencil;
        ElementDerivatives {
            value,
            gradient,
            hessian: k.map(|ka| k.map(|kb| Matrix3::from_diagonal_element(kw2 * ka * kb))),
        }
    }
}
