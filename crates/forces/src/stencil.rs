//! Element sizes the dense kernels are compiled for, and the fixed-size work that needs `3N` in a type.
//!
//! Stable Rust cannot write `SVector<T, { 3 * N }>`, yet plain AD in all `3N` variables and the
//! eigen-decomposition of an element Hessian both need a statically sized `3N`. [`SupportedStencil`] is
//! implemented by a macro for `N = 1, 2, 3, 4, 9` (`3N = 3, 6, 9, 12, 27`): vertex, edge, triangle and
//! hinge stencils, and the 9-node stencil of midedge-director bending (a face, its three far vertices and
//! its three edges' director nodes). Plain AD at `N = 9` carries a 27 x 27 Hessian through every operation
//! (about 6 KB per dual number): a reference for tests, not a production path. Users never name `3N`; they write `Ad::new(term)` and the bound
//! `Stencil<N>: SupportedStencil<N>` picks the right instance.

use drape_energy::{ElementDerivatives, ElementEnergy};
use nalgebra::{Matrix3, SMatrix, SVector, SymmetricEigen, Vector3};
use num_dual::{Dual2SVec64, DualSVec64};

use crate::projection::Projection;

/// A stencil of `N` vertices, as a type. Only `N = 1..=4` and `N = 9` implement [`SupportedStencil`].
#[derive(Clone, Copy, Debug)]
pub struct Stencil<const N: usize>;

mod sealed {
    pub trait Sealed {}
}

/// The dense per-element operations that need `3N` as a type: plain AD in `3N` variables, PSD projection
/// and eigenvalues of an element Hessian. Sealed; implemented for `Stencil<1>` to `Stencil<4>` and
/// `Stencil<9>`.
pub trait SupportedStencil<const N: usize>: sealed::Sealed {
    /// `3N`, the number of local DOFs; local DOF `3a + i` is coordinate `i` of local vertex `a`.
    const DOFS: usize;

    /// Energy and gradient of element `e` by forward AD (`DualSVec64<3N>`) through `element_energy`.
    fn ad_gradient<E: ElementEnergy<N>>(
        term: &E,
        e: usize,
        x: &[Vector3<f64>; N],
    ) -> (f64, [Vector3<f64>; N]);

    /// Energy, gradient and Hessian of element `e` by second-order AD (`Dual2SVec64<3N>`).
    fn ad_hessian<E: ElementEnergy<N>>(
        term: &E,
        e: usize,
        x: &[Vector3<f64>; N],
    ) -> ElementDerivatives<N>;

    /// Projects the symmetric part of `h` onto positive semi-definite matrices in place (see
    /// [`Projection`]) and returns whether the matrix was changed. A matrix certified positive
    /// semi-definite by the cheap test is left exactly as it is.
    fn project(h: &mut [[Matrix3<f64>; N]; N], projection: Projection) -> bool;

    /// The eigenvalues of the symmetric part of `h`, ascending.
    fn eigenvalues(h: &[[Matrix3<f64>; N]; N]) -> Vec<f64>;
}

/// Relative shift of the Cholesky certificate in [`SupportedStencil::project`]: a matrix `H` is left
/// unchanged when `H + CERTIFY_SHIFT * max|H_ij| I` has a Cholesky factor, which proves
/// `lambda_min(H) > -CERTIFY_SHIFT * max|H_ij|` (up to round-off of the factorisation). The bound on the
/// most negative eigenvalue that survives a projection is therefore `1e-13` of the element's largest entry.
pub const CERTIFY_SHIFT: f64 = 1e-13;

macro_rules! supported_stencil {
    ($n:literal, $m:literal) => {
        impl sealed::Sealed for Stencil<$n> {}

        impl SupportedStencil<$n> for Stencil<$n> {
            const DOFS: usize = $m;

            #[inline]
            fn ad_gradient<E: ElementEnergy<$n>>(
                term: &E,
                e: usize,
                x: &[Vector3<f64>; $n],
            ) -> (f64, [Vector3<f64>; $n]) {
                let flat = SVector::<f64, $m>::from_fn(|i, _| x[i / 3][i % 3]);
                let (value, g) = num_dual::gradient(
                    |y: SVector<DualSVec64<$m>, $m>| {
                        let xs: [Vector3<DualSVec64<$m>>; $n] = std::array::from_fn(|a| {
                            Vector3::new(y[3 * a], y[3 * a + 1], y[3 * a + 2])
                        });
                        term.element_energy(e, &xs)
                    },
                    &flat,
                );
                (
                    value,
                    std::array::from_fn(|a| Vector3::new(g[3 * a], g[3 * a + 1], g[3 * a + 2])),
                )
            }

            #[inline]
            fn ad_hessian<E: ElementEnergy<$n>>(
                term: &E,
                e: usize,
                x: &[Vector3<f64>; $n],
            ) -> ElementDerivatives<$n> {
                let flat = SVector::<f64, $m>::from_fn(|i, _| x[i / 3][i % 3]);
                let (value, g, h) = num_dual::hessian(
                    |y: SVector<Dual2SVec64<$m>, $m>| {
                        let xs: [Vector3<Dual2SVec64<$m>>; $n] = std::array::from_fn(|a| {
                            Vector3::new(y[3 * a], y[3 * a + 1], y[3 * a + 2])
                        });
                        term.element_energy(e, &xs)
                    },
                    &flat,
                );
                ElementDerivatives {
                    value,
                    gradient: std::array::from_fn(|a| {
                        Vector3::new(g[3 * a], g[3 * a + 1], g[3 * a + 2])
                    }),
                    hessian: from_dense::<$n, $m>(&h),
                }
            }

            fn project(h: &mut [[Matrix3<f64>; $n]; $n], projection: Projection) -> bool {
                if projection == Projection::None {
                    return false;
                }
                let dense = to_dense::<$n, $m>(h);
                let sym = (dense + dense.transpose()) * 0.5;
                let scale = sym.amax();
                if scale == 0.0 {
                    return false;
                }
                let shifted = sym + SMatrix::<f64, $m, $m>::identity() * (CERTIFY_SHIFT * scale);
                if shifted.cholesky().is_some() {
                    return false;
                }
                let eig = SymmetricEigen::new(sym);
                let mut lambda = eig.eigenvalues;
                for l in lambda.iter_mut() {
                    *l = match projection {
                        Projection::None => *l,
                        Projection::Clamp => l.max(0.0),
                        Projection::Abs | Projection::OutOfPlane => l.abs(),
                    };
                }
                let q = eig.eigenvectors;
                let projected = q * SMatrix::<f64, $m, $m>::from_diagonal(&lambda) * q.transpose();
                // Symmetrise exactly: the scatter reads only one triangle of the diagonal blocks.
                let projected = (projected + projected.transpose()) * 0.5;
                *h = from_dense::<$n, $m>(&projected);
                true
            }

            fn eigenvalues(h: &[[Matrix3<f64>; $n]; $n]) -> Vec<f64> {
                let dense = to_dense::<$n, $m>(h);
                let sym = (dense + dense.transpose()) * 0.5;
                let mut l: Vec<f64> = SymmetricEigen::new(sym)
                    .eigenvalues
                    .iter()
                    .copied()
                    .collect();
                l.sort_by(f64::total_cmp);
                l
            }
        }
    };
}

supported_stencil!(1, 3);
supported_stencil!(2, 6);
supported_stencil!(3, 9);
supported_stencil!(4, 12);
supported_stencil!(9, 27);

/// The `3N x 3N` matrix of `N x N` blocks: entry `(3a + i, 3b + j)` is `h[a][b][(i, j)]`.
#[inline]
pub(crate) fn to_dense<const N: usize, const M: usize>(
    h: &[[Matrix3<f64>; N]; N],
) -> SMatrix<f64, M, M> {
    SMatrix::from_fn(|i, j| h[i / 3][j / 3][(i % 3, j % 3)])
}

/// The blocks of a `3N x 3N` matrix, inverse of [`to_dense`].
#[inline]
pub(crate) fn from_dense<const N: usize, const M: usize>(
    m: &SMatrix<f64, M, M>,
) -> [[Matrix3<f64>; N]; N] {
    std::array::from_fn(|a| {
        std::array::from_fn(|b| Matrix3::from_fn(|i, j| m[(3 * a + i, 3 * b + j)]))
    })
}
