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
use nalgebra::{Matrix3, Vector3};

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
    /// For a triangle element (3 vertices): keep the Hessian in the triangle's plane exact and replace
    /// only its out-of-plane block by its absolute-eigenvalue projection; other elements as [`Abs`].
    ///
    /// An energy of the triangle's own shape (a membrane: StVK, neo-Hookean, Baraff-Witkin) is invariant
    /// under the reflection in the triangle's plane, so in the frame `(t1, t2, n)` of that plane its
    /// Hessian is block diagonal: the in-plane block (6 x 6, the 2D membrane tangent) and the normal block
    /// `N_ab = n^T H_ab n` (3 x 3, the geometric stiffness `A (grad N)^T S (grad N)` of the stress `S`,
    /// negative where the triangle is compressed). `Abs` and `Clamp` modify both blocks of a compressed
    /// triangle, and Newton then loses its quadratic convergence in the plane; this one replaces
    /// `H_ab` by `H_ab + (|N|_ab - N_ab) n n^T` and leaves the plane alone. The assembled matrix is then
    /// not guaranteed positive semi-definite (a compressed in-plane block stays indefinite), which
    /// regularise-and-retry handles where the sum is not definite. Made for sheets loaded in their
    /// plane (docs/integrators.md, "Flat sheets under in-plane load").
    ///
    /// [`Abs`]: Projection::Abs
    OutOfPlane,
}

impl Projection {
    /// The name a scene file or the command line uses: `none`, `clamp`, `abs`.
    pub fn as_str(self) -> &'static str {
        match self {
            Projection::None => "none",
            Projection::Clamp => "clamp",
            Projection::Abs => "abs",
            Projection::OutOfPlane => "out-of-plane",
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

/// [`project_hessian`] of an element whose vertices are at `x` (the Hessian's block order):
/// [`Projection::OutOfPlane`] needs the triangle's plane; every other projection ignores `x`.
pub fn project_element<const N: usize>(
    hessian: &mut [[Matrix3<f64>; N]; N],
    x: &[Vector3<f64>; N],
    projection: Projection,
) -> bool
where
    Stencil<N>: SupportedStencil<N>,
{
    if projection != Projection::OutOfPlane {
        return project_hessian(hessian, projection);
    }
    if N != 3 {
        return project_hessian(hessian, Projection::Abs);
    }
    let normal = (x[1] - x[0]).cross(&(x[2] - x[0]));
    let length = normal.norm();
    if !(length > 0.0 && length.is_finite()) {
        // a collapsed triangle has no plane
        return project_hessian(hessian, Projection::Abs);
    }
    let n = normal / length;
    // the normal block as a one-vertex Hessian: `Abs` certifies it or projects it, exactly symmetric
    let block = Matrix3::from_fn(|a, b| n.dot(&(hessian[a][b] * n)));
    let block = (block + block.transpose()) * 0.5;
    let mut projected = [[block]];
    if !project_hessian::<1>(&mut projected, Projection::Abs) {
        return false;
    }
    let delta = projected[0][0] - block;
    let nn = n * n.transpose();
    let old = *hessian;
    for a in 0..3 {
        for b in 0..3 {
            // symmetrised as the full projection's result is (the scatter reads one triangle); `delta`
            // and `nn` are exactly symmetric, so block (b, a) is bit for bit the transpose of (a, b)
            hessian[a][b] = (old[a][b] + old[b][a].transpose()) * 0.5 + nn * delta[(a, b)];
        }
    }
    true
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
