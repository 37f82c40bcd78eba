//! The scalar every energy kernel is generic over.

use nalgebra::RealField;
use num_dual::DualNum;

/// A number an energy can be evaluated in: `f64` itself, or any num-dual dual number over `f64`
/// (first or second order, scalar or vector-valued derivatives).
///
/// Energies are written once against this bound, so the value in `f64`, the AD gradient and the AD
/// Hessian all come from the same source line. num-dual 0.15 pitfalls: write `x * 2.0`, not `2.0 * x`
/// (`f64 * T` does not compile); map constant f64 matrices with `m.map(T::from)` before mixing them with
/// dual matrices.
pub trait Scalar: DualNum<Primitive = f64> + RealField + Copy + Send + Sync {}

impl<T> Scalar for T where T: DualNum<Primitive = f64> + RealField + Copy + Send + Sync {}

/// The real part of a scalar: the one documented way to branch on a value without differentiating the
/// branch. Use it for validity tests (`re(j) <= 0.0`), never inside the formula itself.
#[inline]
pub fn re<T: Scalar>(x: T) -> f64 {
    x.re()
}

/// The constant `v` in the scalar type `T` (all derivatives zero).
#[inline]
pub fn constant<T: Scalar>(v: f64) -> T {
    T::from(v)
}
