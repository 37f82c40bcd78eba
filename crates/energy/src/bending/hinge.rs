//! [`HingeBending`]: the discrete-shells bending energy of Grinspun, Hirani, Desbrun & Schroeder (2003).

use drape_mesh::TriMesh;
use nalgebra::{SVector, Vector3};

use super::dihedral::{
    dihedral_angle, dihedral_angle_derivatives, dihedral_angle_gradient, wrap_angle,
};
use super::{face_areas, plate_stiffness_checked, stiffness_checked};
use crate::element::{ElementDerivatives, ElementEnergy, HandDerived, ReducedEnergy, ReducedMap};
use crate::error::EnergyError;
use crate::material::PlaneStress;
use crate::scalar::{Scalar, constant, re};

/// The term's name, as a scene file and its errors name it.
const NAME: &str = "hinge";

/// Discrete-shells bending: one element per interior edge (hinge), energy
///
/// ```text
/// E_e = k (theta - theta_rest)^2 * 3 |e_rest|^2 / (A_A,rest + A_B,rest)      (J),
/// ```
///
/// with `theta` the signed dihedral angle of the hinge ([`dihedral_angle`]: zero when flat, positive when
/// the wings bend away from the normals), `theta_rest` the same angle in the rest state, `|e_rest|` the rest
/// length of the hinge's edge and `A_A,rest`, `A_B,rest` the rest areas of its two faces. `k` (N m = J) is the
/// stiffness, `3 |e|^2 / (A_A + A_B)` (dimensionless) is the rest weight [`HingeRest::weight`].
///
/// **Stencil.** Element `e` reads `x = [x0, x1, x2, x3]` of [`drape_mesh::Hinge`]: edge `x0 - x1`, face A =
/// `(x0, x1, x2)`, face B = `(x1, x0, x3)`; [`ElementEnergy::element_vertices`] returns exactly those ids.
///
/// **Stiffness from the plate: `k = D / 6`.** The Kirchhoff plate stores
/// `W = D/2 integral [(2H)^2 - 2 (1 - nu) K] dA` with `D = E h^3 / (12 (1 - nu^2))`. For a small deflection
/// with curvature tensor `C`, the sum of this energy over a fine *equilateral* triangulation tends to the
/// density `k (12 H^2 - 8 K) = 3 k [(2H)^2 - (8/3) K]` (derived and asserted in the tests, docs/bending.md
/// section 6). Matching the mean-curvature part `D/2 (2H)^2` gives **`k = D / 6`**
/// ([`HingeBending::plate_stiffness`]). With it the hinge energy converges to the plate's for every
/// developable (cylindrical) bending on equilateral meshes and for bending along the axes of `Grid` meshes
/// (`IJ`, `JI`, `Alternating`: there only the axis-parallel edges fold, exactly `3 (n-1)/n x 3 k kappa^2 A`),
/// and to the clamped plate's energy on equilateral meshes (there `integral K dA` vanishes). It is not
/// isotropic on right-triangle grids (bending across the diagonals of `IJ` is 3x too stiff) and its
/// Gaussian term corresponds to `nu = -1/3`, so spherical bending comes out at a third of `D/2 (2H)^2`:
/// no single constant removes that mesh dependence (measured in docs/bending.md).
///
/// The common local estimate `2H ~ theta |e| / A_e` with `A_e = (A_A + A_B)/3` gives `k = D/2` instead; it
/// assumes curvature spread evenly over all edges, which holds only for umbilic (spherical) bending, and
/// makes cylindrical bending 3x too stiff (measured: ratio 2.953 at 64 x 64 cells on `IJ` with `D/2`).
/// [`HingeBending::with_stiffness`] takes any `k` for experiments.
///
/// **Curved rest states.** `theta_rest` is computed from the mesh's rest positions, so a mesh built
/// curved is stress free as built.
///
/// **Periodicity.** The difference `theta - theta_rest` is wrapped into `(-pi, pi]` ([`wrap_angle`]): the
/// energy is `2 pi` periodic in theta, and a hinge folded through `theta - theta_rest = +-pi` (the faces
/// passing through each other) jumps from the largest energy to the same value on the other side, with the
/// gradient changing sign. Below that the energy is smooth, including at `theta = +-pi` itself when the rest
/// state is curved.
///
/// **Reduced form.** The energy depends on `x` only through `q = theta` (`R = 1`): [`ReducedEnergy`]
/// gives AD in one variable, chained with the closed-form derivatives of theta
/// ([`dihedral_angle_derivatives`]); [`HandDerived`] applies the same chain rule by hand:
/// `grad E = 2 k w (theta - theta_rest) grad theta`,
/// `H = 2 k w (grad theta grad theta^T + (theta - theta_rest) Hess theta)`.
///
/// **Degenerate current faces** give `+inf` energy and a NaN gradient and Hessian.
///
/// References: E. Grinspun, A. Hirani, M. Desbrun, P. Schroeder, "Discrete Shells", SCA 2003;
/// R. Bridson, S. Marino, R. Fedkiw, "Simulation of clothing with folds and wrinkles", SCA 2003;
/// R. Tamstorf, E. Grinspun, "Discrete bending forces and their Jacobians", Graphical Models 2013.
#[derive(Clone, Debug)]
pub struct HingeBending {
    stiffness: f64,
    hinges: Vec<[u32; 4]>,
    rest: Vec<HingeRest>,
}

/// Rest data of one hinge, computed once from the rest positions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HingeRest {
    /// `theta_rest`, radians, in `(-pi, pi]`.
    pub angle: f64,
    /// `3 |e_rest|^2 / (A_A,rest + A_B,rest)`, dimensionless.
    pub weight: f64,
}

impl HingeBending {
    /// The discrete-shells stiffness of a plate, `k = D / 6 = E h^3 / (72 (1 - nu^2))` (N m), from the
    /// continuum limit of the hinge energy on equilateral meshes; see the type's documentation.
    pub fn plate_stiffness(material: &PlaneStress) -> f64 {
        material.bending_modulus() / 6.0
    }

    /// Bending of `mesh` (rest state: its positions) with the plate stiffness `k = D / 6`.
    ///
    /// Builds the mesh's hinges if they do not exist yet. A mesh without interior edges gives a term with
    /// no elements.
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] if `D` is not a finite positive number (a `PlaneStress` not made
    /// by [`PlaneStress::new`]); [`EnergyError::InvalidRest`] if a rest hinge has no defined angle.
    pub fn new(mesh: &TriMesh, material: PlaneStress) -> Result<HingeBending, EnergyError> {
        Self::with_stiffness(mesh, plate_stiffness_checked(NAME, &material)?)
    }

    /// Bending of `mesh` with an explicit stiffness `k` (N m), for experiments.
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] unless `k` is finite and `> 0`; [`EnergyError::InvalidRest`] if a
    /// rest hinge has no defined angle (cannot happen for a validated mesh, whose triangles have area).
    pub fn with_stiffness(mesh: &TriMesh, stiffness: f64) -> Result<HingeBending, EnergyError> {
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
            let angle = dihedral_angle(&x);
            let e = x[1] - x[0];
            let (area_a, area_b) = face_areas(&x);
            let weight = 3.0 * e.norm_squared() / (area_a + area_b);
            if !(angle.is_finite() && weight.is_finite()) {
                return Err(EnergyError::InvalidRest {
                    term: NAME,
                    element: i,
                    why: format!(
                        "hinge {vertices:?} has a degenerate rest face (areas {area_a:e}, {area_b:e}); \
                         remove or repair the triangles next to its edge"
                    ),
                });
            }
            rest.push(HingeRest { angle, weight });
        }
        Ok(HingeBending {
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

    /// Rest angle and weight of every hinge.
    pub fn rest(&self) -> &[HingeRest] {
        &self.rest
    }

    /// `k w (theta - theta_rest)` wrapped, and `k w`, for the hand-derived forms.
    #[inline]
    fn excess(&self, e: usize, theta: f64) -> (f64, f64) {
        let rest = self.rest[e];
        (wrap_angle(theta - rest.angle), self.stiffness * rest.weight)
    }
}

impl ElementEnergy<4> for HingeBending {
    fn name(&self) -> &'static str {
        NAME
    }

    fn num_elements(&self) -> usize {
        self.hinges.len()
    }

    fn element_vertices(&self, e: usize) -> [u32; 4] {
        self.hinges[e]
    }

    /// `reduced_energy(reduced_coordinates(x))`: `k w wrap(theta - theta_rest)^2`.
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 4]) -> T {
        self.reduced_energy(e, &self.reduced_coordinates(e, x))
    }
}

impl ReducedEnergy<4, 1> for HingeBending {
    /// `q = [theta]`, the generic [`dihedral_angle`].
    fn reduced_coordinates<T: Scalar>(&self, _e: usize, x: &[Vector3<T>; 4]) -> SVector<T, 1> {
        SVector::from([dihedral_angle(x)])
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

    /// theta with its closed-form gradient and Hessian ([`dihedral_angle_derivatives`]).
    fn reduced_map(&self, _e: usize, x: &[Vector3<f64>; 4]) -> ReducedMap<4, 1> {
        let (theta, gradient, hessian) = dihedral_angle_derivatives(x);
        ReducedMap {
            q: SVector::from([theta]),
            jacobian: [gradient],
            hessian: Some(Box::new([hessian])),
        }
    }
}

impl HandDerived<4> for HingeBending {
    fn hand_gradient(&self, e: usize, x: &[Vector3<f64>; 4]) -> (f64, [Vector3<f64>; 4]) {
        let (theta, grad_theta) = dihedral_angle_gradient(x);
        if theta.is_nan() {
            return (f64::INFINITY, grad_theta);
        }
        let (d, kw) = self.excess(e, theta);
        (kw * d * d, grad_theta.map(|g| g * (2.0 * kw * d)))
    }

    fn hand_hessian(&self, e: usize, x: &[Vector3<f64>; 4]) -> ElementDerivatives<4> {
        let (theta, grad_theta, hess_theta) = dihedral_angle_derivatives(x);
        if theta.is_nan() {
            return ElementDerivatives {
                value: f64::INFINITY,
                gradient: grad_theta,
                hessian: hess_theta,
            };
        }
        let (d, kw) = self.excess(e, theta);
        // Upper blocks, then their transposes (the Hessian of theta is symmetric).
        let (c1, c2) = (2.0 * kw, 2.0 * kw * d);
        let mut hessian = hess_theta;
        for a in 0..4 {
            for b in a..4 {
                let block =
                    grad_theta[a] * (grad_theta[b] * c1).transpose() + hess_theta[a][b] * c2;
                hessian[a][b] = block;
                hessian[b][a] = block.transpose();
            }
        }
        ElementDerivatives {
            value: kw * d * d,
            gradient: grad_theta.map(|g| g * (2.0 * kw * d)),
            hessian,
        }
    }
}
