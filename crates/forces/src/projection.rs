//! Per-element projection of Hessians onto positive semi-definite matrices.
//!
//! Newton's method needs a descent direction, and a sum of element Hessians is positive semi-definite
//! whenever every element Hessian is. Elastic energies are not convex (a compressed membrane, a bent hinge
//! away from its rest angle), so each element Hessian `H_e = Q diag(lambda) Q^T` may be replaced by
//! `Q diag(f(lambda)) Q^T` before it is scattered: the idea of TinyAD's `project_positive_definite` and of
//! Teran et al. 2005 ("Robust quasistatic finite elements and flesh simulation"), written here afresh.
//!
//! The eigen-decomposition (12 x 12 for a hinge) is skipped when a Cholesky factorisation of
//! `H + 1e-13 max|H_ij| I` succeeds ([`CERTIFY_SHIFT`](crate::stencil::CERTIFY_SHIFT)): a few hundred flops
//! prove `lambda_min > -1e-13 max|H_ij|`, and the matrix is left bit for bit as it was.

use drape_energy::ElementDerivatives;
use nalgebra::Matrix3;

use crate::stencil::{Stencil, SupportedStencil};

/// What to do with the negative eigenvalues of each element Hessian.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Projection {
    /// Keep the exact Hessian (indefinite where the energy is not convex).
    #[default]
    None,
    /// Replace negative eigenvalues by 0: the nearest positive semi-definite matrix in the Frobenius norm.
    Clamp,
    /// Replace every eigenvalue by its absolute value (Chen et al. 2024, "Stabler Neo-Hookean simulation:
    /// absolute eigenvalue filtering"): keeps curvature information in compressed directions.
    Abs,
}

impl Projection {
    /// The name a scene file or the command line uses: `none`, `clamp`, `abs`.
    pub fn as_str(self) -> &'static str {
        match self {
            Projection::None => "none",
            Projection::Clamp => "clamp",
            Projection::Abs => "abs",
        }
    }
}

/// Projects an element Hessian (in its local block layout) in place; returns whether it changed.
///
/// The result is exactly symmetric. Matrices certified positive semi-definite (to `1e-13` of their largest
/// entry) are returned unchanged, bit for bit.
pub fn project_hessian<const N: usize>(
    hessian: &mut [[Matrix3<f64>; N]; N],
    projection: Projection,
) -> bool
where
    Stencil<N>: SupportedStencil<N>,
{
    <Stencil<N> as SupportedStencil<N>>::project(hessian, projection)
}

/// [`project_hessian`] applied to the Hessian of a set of element derivatives.
pub fn project_derivatives<const N: usize>(
    d: &mut ElementDerivatives<N>,
    projection: Projection,
) -> bool
where
    Stencil<N>: SupportedStencil<N>,
{
    project_hessian(&mut d.hessian, projection)
}

/// The eigenvalues of the symmetric part of an element Hessian, ascending (diagnostics and tests).
pub fn hessian_eigenvalues<const N: usize>(hessian: &[[Matrix3<f64>; N]; N]) -> Vec<f64>
where
    Stencil<N>: SupportedStencil<N>,
{
    <Stencil<N> as SupportedStencil<N>>::eigenvalues(hessian)
}
