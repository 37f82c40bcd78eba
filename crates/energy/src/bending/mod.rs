//! # Bending: energies of the hinge, the two triangles that share an interior edge
//!
//! A thin sheet resists bending through its flexural rigidity `D = E h^3 / (12 (1 - nu^2))` (N m). On a
//! triangle mesh, curvature lives on the interior edges: every bending term here is a sum over *hinges*
//! (four vertices `[x0, x1, x2, x3]`, the order of [`drape_mesh::Hinge`]), and all of them read that one
//! order from [`ElementEnergy::element_vertices`](crate::ElementEnergy::element_vertices).
//!
//! | file | term | energy per hinge | rest state |
//! |---|---|---|---|
//! | `hinge.rs` | [`HingeBending`] | `k (theta - theta_rest)^2 3 \|e\|^2 / (A_A + A_B)` (Grinspun et al. 2003) | any |
//! | `quadratic.rs` | [`QuadraticBending`] | `k 3 / (A_A + A_B) \|sum_i K_i x_i\|^2` (Bergou et al. 2006) | flat |
//! | `midedge.rs` | [`MidedgeBending`] | per *triangle*: `Abar D/2 [nu tr(M)^2 + (1 - nu) tr(M^2)]`, edge directors (Chen et al. 2018) | any |
//!
//! Both use `k = D / 6`, the constant for which the hinge energy's continuum limit on equilateral
//! triangles matches the mean-curvature part of the Kirchhoff plate energy (derived in [`HingeBending`]'s
//! documentation and in `docs/bending.md`), so that at a flat rest state they have the same Hessian for
//! normal displacements. It makes developable (cylindrical) bending converge to the plate on equilateral
//! meshes and along the axes of grid meshes; bending across grid diagonals and spherical bending stay off by
//! mesh-dependent factors (3 and 1/3): a property of edge-based bending energies that docs/bending.md derives
//! and the tests assert.
//!
//! **One angle, two forms.** The discrete-shells energy depends on the positions only through the signed
//! dihedral angle ([`dihedral_angle`]; the module [`dihedral`] documents its conventions and derives its
//! derivatives). It is written once, generic over the scalar, with an `atan2` that stays smooth and well
//! conditioned through flat (`theta = 0`), right angles and nearly closed folds (`theta -> pi`), unlike
//! `acos(n_A . n_B)`. Its gradient and Hessian are also given in
//! closed form ([`dihedral_angle_derivatives`]): per face a few cross products, no AD. That is where the
//! speed of the hinge comes from: [`HingeBending`] is a [`ReducedEnergy`](crate::ReducedEnergy) in the
//! single variable theta, and a [`HandDerived`](crate::HandDerived) term that applies the chain rule by
//! hand. Plain 12-variable AD of the same generic function is the check the tests run against.
//!
//! **Why two models.** The hinge handles curved rest shapes and large rotations, at the price of a
//! non-constant Hessian. The quadratic model is a fixed quadratic form (constant Hessian, so an implicit
//! step's bending part never needs refactoring) that is exact for isometric bending of a flat sheet, and it
//! penalises in-plane non-affine motion that the hinge ignores. The tests pin down where they agree.
//!
//! **The midedge model is the exception to the hinge stencil.** [`MidedgeBending`] is a discrete second
//! fundamental form per triangle with one extra unknown per edge (a director angle, stored in the `.x` of
//! a director node `n + e`): a 9-node stencil (the face, the three far vertices, the three directors). It
//! converges to the Kirchhoff plate on every triangulation, with the material's Poisson ratio, where the
//! hinge's constant is mesh dependent.

mod clamp;
pub mod dihedral;
mod hinge;
mod midedge;
mod quadratic;

use nalgebra::Vector3;

use crate::error::EnergyError;
use crate::material::PlaneStress;

/// The plate stiffness `k = D / 6` of a bending term built from material constants, checked.
fn plate_stiffness_checked(term: &'static str, material: &PlaneStress) -> Result<f64, EnergyError> {
    let d = material.bending_modulus();
    if !(d.is_finite() && d > 0.0) {
        return Err(EnergyError::InvalidParameter {
            term,
            parameter: "bending_modulus",
            value: d,
            allowed: "E h^3 / (12 (1 - nu^2)) finite and > 0: build the material with PlaneStress::new",
        });
    }
    Ok(HingeBending::plate_stiffness(material))
}

/// An explicit bending stiffness `k` (N m), checked.
fn stiffness_checked(term: &'static str, stiffness: f64) -> Result<f64, EnergyError> {
    if !(stiffness.is_finite() && stiffness > 0.0) {
        return Err(EnergyError::InvalidParameter {
            term,
            parameter: "stiffness",
            value: stiffness,
            allowed: "a finite bending stiffness k > 0 (N m); the plate value is D/6",
        });
    }
    Ok(stiffness)
}

/// The areas of a hinge's faces A = (x0, x1, x2) and B = (x1, x0, x3).
fn face_areas(x: &[Vector3<f64>; 4]) -> (f64, f64) {
    let e = x[1] - x[0];
    (
        e.cross(&(x[2] - x[0])).norm() / 2.0,
        (x[3] - x[0]).cross(&e).norm() / 2.0,
    )
}

pub use clamp::{ClampRest, ClampedEdges};
pub use dihedral::{
    HingeHessian, atan2_smooth, dihedral_angle, dihedral_angle_derivatives,
    dihedral_angle_derivatives_into, dihedral_angle_derivatives_upper_into,
    dihedral_angle_gradient, wrap_angle,
};
pub use hinge::{HingeBending, HingeRest};
pub use midedge::{
    MidedgeBending, MidedgeFormulation, MidedgeRest, MidedgeSide, TAN_ALPHA_BOUND, clamp_angle,
    mirror_point,
};
pub use quadratic::{FLATNESS_TOLERANCE, QuadraticBending, QuadraticRest, cotangent_stencil};
