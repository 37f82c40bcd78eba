//! [`Hand`]: a term's own hand-derived gradient and Hessian.

use std::sync::Arc;

use drape_energy::{ElementDerivatives, HandDerived};
use nalgebra::Vector3;

use crate::assemble::{Base, Kernel, element_local_energy};
use crate::energy::{Energy, Method};
use crate::stencil::{Stencil, SupportedStencil};

/// Evaluates a term through its [`HandDerived`] formulas (springs, gravity, quadratic bending): the
/// fastest path where the formulas are short, and a third opinion beside AD and finite differences.
pub struct Hand<E, const N: usize> {
    base: Base<E, N>,
}

impl<E: drape_energy::ElementEnergy<N>, const N: usize> std::fmt::Debug for Hand<E, N> {
    /// The adapter, its term's name and size (the term itself need not be `Debug`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hand")
            .field("term", &self.base.term.name())
            .field("elements", &self.base.term.num_elements())
            .finish()
    }
}

impl<E: HandDerived<N>, const N: usize> Hand<E, N>
where
    Stencil<N>: SupportedStencil<N>,
{
    /// Wraps `term`.
    pub fn new(term: Arc<E>) -> Hand<E, N> {
        Hand {
            base: Base::new(term),
        }
    }

    /// The wrapped term.
    pub fn term(&self) -> &Arc<E> {
        &self.base.term
    }
}

impl<E: HandDerived<N>, const N: usize> Kernel<N> for Hand<E, N>
where
    Stencil<N>: SupportedStencil<N>,
{
    type Term = E;

    fn base(&self) -> &Base<E, N> {
        &self.base
    }

    #[inline]
    fn gradient(&self, e: usize, x: &[Vector3<f64>; N]) -> (f64, [Vector3<f64>; N]) {
        self.base.term.hand_gradient(e, x)
    }

    #[inline]
    fn hessian(&self, e: usize, x: &[Vector3<f64>; N]) -> ElementDerivatives<N> {
        self.base.term.hand_hessian(e, x)
    }
}

impl<E: HandDerived<N>, const N: usize> Energy for Hand<E, N>
where
    Stencil<N>: SupportedStencil<N>,
{
    element_local_energy!(Method::Hand);
}
