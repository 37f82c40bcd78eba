//! [`ReducedAd`]: AD in a term's reduced coordinates, chained with their closed-form map.

use std::marker::PhantomData;
use std::sync::Arc;

use drape_energy::{ElementDerivatives, ReducedEnergy, ReducedMap};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use num_dual::{Dual2SVec64, DualSVec64};

use crate::assemble::{Base, Kernel, element_local_energy};
use crate::energy::{Energy, Method};
use crate::stencil::{Stencil, SupportedStencil};

/// For `E(x) = psi(q)`, `q = phi(x)` ([`ReducedEnergy`]): AD of `psi` in the `R` reduced coordinates
/// only (`Dual2SVec64<R>`: `R = 6` for a membrane's `F`, `R = 1` for a hinge's angle), then the chain rule
///
/// ```text
/// grad_x E = J^T g,        H_x = J^T H_q J + sum_k g_k Hess(q_k),
/// g = dpsi/dq,  H_q = d^2 psi/dq^2,  J = dq/dx  (R x 3N),
/// ```
///
/// with `J` and `Hess(q_k)` from the term's [`reduced_map`](ReducedEnergy::reduced_map) (the second sum
/// vanishes for an affine map such as `F`). Same function as [`Ad`](crate::Ad), so the same numbers to
/// round-off, at a fraction of the cost: the `3N`-variable dual numbers are never formed.
pub struct ReducedAd<E, const N: usize, const R: usize> {
    base: Base<E, N>,
    _reduced: PhantomData<[(); R]>,
}

impl<E: ReducedEnergy<N, R>, const N: usize, const R: usize> ReducedAd<E, N, R>
where
    Stencil<N>: SupportedStencil<N>,
{
    /// Wraps `term`.
    pub fn new(term: Arc<E>) -> ReducedAd<E, N, R> {
        ReducedAd {
            base: Base::new(term),
            _reduced: PhantomData,
        }
    }

    /// The wrapped term.
    pub fn term(&self) -> &Arc<E> {
        &self.base.term
    }

    /// Energy, gradient and Hessian of element `e` at local positions `x`, unchecked.
    pub fn element(&self, e: usize, x: &[Vector3<f64>; N]) -> ElementDerivatives<N> {
        let term = &*self.base.term;
        let map = term.reduced_map(e, x);
        let (value, g, hq) = num_dual::hessian(
            |q: SVector<Dual2SVec64<R>, R>| term.reduced_energy(e, &q),
            &map.q,
        );
        ElementDerivatives {
            value,
            gradient: chain_gradient(&map, &g),
            hessian: chain_hessian(&map, &g, &hq),
        }
    }

    /// Energy and gradient of element `e` at local positions `x`, unchecked.
    pub fn element_gradient(&self, e: usize, x: &[Vector3<f64>; N]) -> (f64, [Vector3<f64>; N]) {
        let term = &*self.base.term;
        let map = term.reduced_map(e, x);
        let (value, g) = num_dual::gradient(
            |q: SVector<DualSVec64<R>, R>| term.reduced_energy(e, &q),
            &map.q,
        );
        (value, chain_gradient(&map, &g))
    }
}

/// `grad_x[a] = sum_k g_k J[k][a]`.
#[inline]
fn chain_gradient<const N: usize, const R: usize>(
    map: &ReducedMap<N, R>,
    g: &SVector<f64, R>,
) -> [Vector3<f64>; N] {
    std::array::from_fn(|a| {
        let mut s = Vector3::zeros();
        for k in 0..R {
            s += map.jacobian[k][a] * g[k];
        }
        s
    })
}

/// `H[a][b] = sum_l W[l][a] J[l][b]^T + sum_k g_k Hess(q_k)[a][b]` with `W[l][a] = sum_k H_q[k, l] J[k][a]`.
#[inline]
fn chain_hessian<const N: usize, const R: usize>(
    map: &ReducedMap<N, R>,
    g: &SVector<f64, R>,
    hq: &SMatrix<f64, R, R>,
) -> [[Matrix3<f64>; N]; N] {
    let j = &map.jacobian;
    let w: [[Vector3<f64>; N]; R] = std::array::from_fn(|l| {
        std::array::from_fn(|a| {
            let mut s = Vector3::zeros();
            for k in 0..R {
                s += j[k][a] * hq[(k, l)];
            }
            s
        })
    });
    let mut h: [[Matrix3<f64>; N]; N] = std::array::from_fn(|a| {
        std::array::from_fn(|b| {
            let mut s = Matrix3::zeros();
            for l in 0..R {
                s += w[l][a] * j[l][b].transpose();
            }
            s
        })
    });
    if let Some(hess) = &map.hessian {
        for (k, hk) in hess.iter().enumerate() {
            for a in 0..N {
                for b in 0..N {
                    h[a][b] += hk[a][b] * g[k];
                }
            }
        }
    }
    h
}

impl<E: ReducedEnergy<N, R>, const N: usize, const R: usize> Kernel<N> for ReducedAd<E, N, R>
where
    Stencil<N>: SupportedStencil<N>,
{
    type Term = E;

    fn base(&self) -> &Base<E, N> {
        &self.base
    }

    #[inline]
    fn gradient(&self, e: usize, x: &[Vector3<f64>; N]) -> (f64, [Vector3<f64>; N]) {
        self.element_gradient(e, x)
    }

    #[inline]
    fn hessian(&self, e: usize, x: &[Vector3<f64>; N]) -> ElementDerivatives<N> {
        self.element(e, x)
    }
}

impl<E: ReducedEnergy<N, R>, const N: usize, const R: usize> Energy for ReducedAd<E, N, R>
where
    Stencil<N>: SupportedStencil<N>,
{
    element_local_energy!(Method::ReducedAd);
}
