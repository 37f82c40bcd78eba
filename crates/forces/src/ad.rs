//! [`Ad`]: plain forward-mode AD in all `3N` local coordinates.

use std::sync::Arc;

use drape_energy::{ElementDerivatives, ElementEnergy};
use nalgebra::Vector3;

use crate::assemble::{Base, Kernel, element_local_energy};
use crate::energy::{Energy, Method};
use crate::stencil::{Stencil, SupportedStencil};

/// Differentiates `element_energy` by num-dual in all `3N` local coordinates: `DualSVec64<3N>` for
/// gradients, `Dual2SVec64<3N>` for Hessians. The reference every other method is checked against: it
/// needs nothing from the term but its energy, and is exact to round-off.
///
/// Cost grows like `(3N)^2` per operation of the kernel (a 12 x 12 Hessian part is carried through every
/// multiplication); prefer [`ReducedAd`](crate::ReducedAd) for membranes and hinges.
pub struct Ad<E, const N: usize> {
    base: Base<E, N>,
}

impl<E: ElementEnergy<N>, const N: usize> std::fmt::Debug for Ad<E, N> {
    /// The adapter, its term's name and size (the term itself need not be `Debug`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ad")
            .field("term", &self.base.term.name())
            .field("elements", &self.base.term.num_elements())
            .finish()
    }
}

impl<E: ElementEnergy<N>, const N: usize> Ad<E, N>
where
    Stencil<N>: SupportedStencil<N>,
{
    /// Wraps `term` (shared: the same term may be wrapped by several adapters).
    pub fn new(term: Arc<E>) -> Ad<E, N> {
        Ad {
            base: Base::new(term),
        }
    }

    /// The wrapped term.
    pub fn term(&self) -> &Arc<E> {
        &self.base.term
    }

    /// Energy, gradient and Hessian of element `e` at local positions `x`, unchecked.
    pub fn element(&self, e: usize, x: &[Vector3<f64>; N]) -> ElementDerivatives<N> {
        <Stencil<N> as SupportedStencil<N>>::ad_hessian(&*self.base.term, e, x)
    }

    /// Energy and gradient of element `e` at local positions `x`, unchecked.
    pub fn element_gradient(&self, e: usize, x: &[Vector3<f64>; N]) -> (f64, [Vector3<f64>; N]) {
        <Stencil<N> as SupportedStencil<N>>::ad_gradient(&*self.base.term, e, x)
    }
}

impl<E: ElementEnergy<N>, const N: usize> Kernel<N> for Ad<E, N>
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

impl<E: ElementEnergy<N>, const N: usize> Energy for Ad<E, N>
where
    Stencil<N>: SupportedStencil<N>,
{
    element_local_energy!(Method::Ad);
}
