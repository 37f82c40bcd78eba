//! [`ReducedAd`]: AD in a term's reduced coordinates, chained with their closed-form map; and
//! [`SparseReducedAd`], the same for a map whose coordinates each touch few nodes.

use std::marker::PhantomData;
use std::sync::Arc;

use drape_energy::{
    ElementDerivatives, ReducedEnergy, ReducedMap, SparseCoordinate, SparseReducedEnergy,
    SparseReducedMap, add_sparse_gauss_newton, mirror_upper,
};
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

impl<E: drape_energy::ElementEnergy<N>, const N: usize, const R: usize> std::fmt::Debug
    for ReducedAd<E, N, R>
{
    /// The adapter, its term's name and size (the term itself need not be `Debug`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReducedAd")
            .field("term", &self.base.term.name())
            .field("elements", &self.base.term.num_elements())
            .finish()
    }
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

/// [`ReducedAd`] for a term whose map is sparse ([`SparseReducedEnergy`]): the same AD of `psi` in the
/// `R` reduced coordinates, chained through each coordinate's few local nodes instead of dense
/// `R x N x N` blocks:
///
/// ```text
/// grad_x E = sum_k g_k J_k,     H_x = sum_l W_l J_l^T + sum_k g_k Hess(q_k),     W_l = sum_k H_q[k, l] J_k,
/// ```
///
/// where `J_k` has at most [`SPARSE_SLOTS`](drape_energy::SPARSE_SLOTS) non-zero blocks and `Hess(q_k)` at
/// most `SPARSE_SLOTS^2`. Only the blocks `a <= b` are formed; the lower ones are their transposes. Same
/// function as [`Ad`](crate::Ad) and [`ReducedAd`], so the same numbers to round-off (compared in the tests),
/// without the dense map (at `N = 9` it is 5.8 KB per reduced coordinate and element).
pub struct SparseReducedAd<E, const N: usize, const R: usize> {
    base: Base<E, N>,
    _reduced: PhantomData<[(); R]>,
}

impl<E: drape_energy::ElementEnergy<N>, const N: usize, const R: usize> std::fmt::Debug
    for SparseReducedAd<E, N, R>
{
    /// The adapter, its term's name and size (the term itself need not be `Debug`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseReducedAd")
            .field("term", &self.base.term.name())
            .field("elements", &self.base.term.num_elements())
            .finish()
    }
}

impl<E: SparseReducedEnergy<N, R>, const N: usize, const R: usize> SparseReducedAd<E, N, R>
where
    Stencil<N>: SupportedStencil<N>,
{
    /// Wraps `term`.
    pub fn new(term: Arc<E>) -> SparseReducedAd<E, N, R> {
        SparseReducedAd {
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
        let mut d = ElementDerivatives::zero();
        self.element_into(e, x, &mut d);
        d
    }

    /// [`SparseReducedAd::element`] written into `out` (every field overwritten): what assembly calls,
    /// so the 6 KB of derivatives at `N = 9` are built where they are scattered from, never moved.
    #[inline]
    pub fn element_into(&self, e: usize, x: &[Vector3<f64>; N], out: &mut ElementDerivatives<N>) {
        let term = &*self.base.term;
        let psi = |q: &SVector<f64, R>| {
            num_dual::hessian(
                |q: SVector<Dual2SVec64<R>, R>| term.reduced_energy(e, &q),
                q,
            )
        };
        if !term.fused_element_into(e, x, psi, out) {
            self.map_element_into(e, x, out);
        }
    }

    /// [`SparseReducedAd::element_into`] by the map path even where the term provides a fused one
    /// ([`SparseReducedEnergy::fused_element_into`]): the reference the fused path is tested against,
    /// and the benchmark's comparison.
    pub fn map_element_into(
        &self,
        e: usize,
        x: &[Vector3<f64>; N],
        out: &mut ElementDerivatives<N>,
    ) {
        let term = &*self.base.term;
        let map = term.sparse_reduced_map(e, x);
        let (value, g, hq) = num_dual::hessian(
            |q: SVector<Dual2SVec64<R>, R>| term.reduced_energy(e, &q),
            &map.q,
        );
        out.value = value;
        out.gradient = sparse_gradient::<N, R>(&map, &g);
        out.hessian = [[Matrix3::zeros(); N]; N];
        sparse_hessian(&map, &g, &hq, &mut out.hessian);
    }

    /// Energy and gradient of element `e` at local positions `x`, unchecked.
    pub fn element_gradient(&self, e: usize, x: &[Vector3<f64>; N]) -> (f64, [Vector3<f64>; N]) {
        let term = &*self.base.term;
        let map = term.sparse_reduced_jacobian(e, x);
        let (value, g) = num_dual::gradient(
            |q: SVector<DualSVec64<R>, R>| term.reduced_energy(e, &q),
            &map.q,
        );
        (value, sparse_gradient::<N, R>(&map, &g))
    }
}

/// `grad_x[a] = sum_k g_k J_k[a]` over each coordinate's slots.
#[inline]
fn sparse_gradient<const N: usize, const R: usize>(
    map: &SparseReducedMap<R>,
    g: &SVector<f64, R>,
) -> [Vector3<f64>; N] {
    let mut out = [Vector3::zeros(); N];
    for (k, c) in map.coordinates.iter().enumerate() {
        for s in 0..c.len {
            out[c.slots[s] as usize] += c.gradient[s] * g[k];
        }
    }
    out
}

/// `h = sum_l W_l J_l^T + sum_k g_k Hess(q_k)`, `W_l = sum_k H_q[k, l] J_k`: upper blocks formed, lower
/// blocks mirrored. `h` must be zero on entry.
#[inline]
fn sparse_hessian<const N: usize, const R: usize>(
    map: &SparseReducedMap<R>,
    g: &SVector<f64, R>,
    hq: &SMatrix<f64, R, R>,
    h: &mut [[Matrix3<f64>; N]; N],
) {
    add_sparse_gauss_newton(
        std::array::from_fn(|k| {
            let c = &map.coordinates[k];
            (&c.slots[..c.len], &c.gradient[..c.len])
        }),
        hq,
        h,
    );
    for (l, cl) in map.coordinates.iter().enumerate() {
        for s in 0..cl.len {
            let a = cl.slots[s] as usize;
            for t in s..cl.len {
                let b = cl.slots[t] as usize;
                let block = cl.upper[SparseCoordinate::pair(s, t)] * g[l];
                if a <= b {
                    h[a][b] += block;
                } else {
                    h[b][a] += block.transpose();
                }
            }
        }
    }
    mirror_upper(h);
}

impl<E: SparseReducedEnergy<N, R>, const N: usize, const R: usize> Kernel<N>
    for SparseReducedAd<E, N, R>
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

    #[inline]
    fn hessian_into(&self, e: usize, x: &[Vector3<f64>; N], out: &mut ElementDerivatives<N>) {
        self.element_into(e, x, out);
    }
}

impl<E: SparseReducedEnergy<N, R>, const N: usize, const R: usize> Energy
    for SparseReducedAd<E, N, R>
where
    Stencil<N>: SupportedStencil<N>,
{
    element_local_energy!(Method::ReducedAd);
}
