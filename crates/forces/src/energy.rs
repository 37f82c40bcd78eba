//! The object-safe, `f64`-only interface that integrators and the command line sum over.

use std::fmt;

use nalgebra::Vector3;

use crate::error::EvalError;
use crate::pattern::HessianSink;
use crate::projection::Projection;
use crate::state_dependent::StateDependent;

/// How a term's derivatives are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// Forward-mode AD (num-dual) in all `3N` local coordinates: [`Ad`](crate::Ad).
    Ad,
    /// AD in the term's reduced coordinates, chained with their closed-form map:
    /// [`ReducedAd`](crate::ReducedAd).
    ReducedAd,
    /// The term's own hand-derived formulas: [`Hand`](crate::Hand).
    Hand,
    /// Central differences of the energy of a vertex's incident elements: [`OneRingFd`](crate::OneRingFd).
    OneRingFd,
}

impl Method {
    /// The name used in reports and on the command line: `ad`, `reduced-ad`, `hand`, `one-ring-fd`.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Ad => "ad",
            Method::ReducedAd => "reduced-ad",
            Method::Hand => "hand",
            Method::OneRingFd => "one-ring-fd",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What [`Energy::add_hessian`] reports besides the values it added.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TermStats {
    /// The term's energy (J).
    pub energy: f64,
    /// How many element Hessians the projection changed.
    pub projected: usize,
}

/// A sum of element energies, evaluated in `f64`, with its gradient and sparse Hessian.
///
/// Object-safe so that a model is a `Vec<Box<dyn Energy>>`. Implemented by the adapters of this crate
/// over any [`ElementEnergy`](drape_energy::ElementEnergy) term; each adapter fixes one differentiation
/// [`Method`].
///
/// Conventions: `x[v]` is the position of vertex `v` (m); a gradient is a DOF vector of length
/// `3 x.len()` where vertex `v` owns entries `3v..3v + 3`; gradient = minus force (N). Methods *add* into
/// their outputs (a sum of terms accumulates in one buffer) and return the term's energy (J).
///
/// Every method returns [`EvalError::NonFinite`] naming the first element (in element order) whose energy,
/// gradient or Hessian is not finite; outputs are then partially updated and must be discarded.
pub trait Energy: Send + Sync {
    /// The term's kind, as a scene file names it.
    fn name(&self) -> &'static str;

    /// How this adapter differentiates.
    fn method(&self) -> Method;

    /// Whether the term is invariant under rigid motions (its forces sum to zero).
    fn is_internal(&self) -> bool;

    /// The number of elements.
    fn num_elements(&self) -> usize;

    /// The number of vertices of every element's stencil.
    fn stencil_len(&self) -> usize;

    /// The local slots whose node is a scalar unknown, as a bit mask over the stencil (bit `a` for slot
    /// `a`): the term reads only `.x` of that node, so its derivatives in `.y`, `.z` are exactly zero. The
    /// Hessian pattern stores one row and column for a node that every term naming it declares scalar
    /// ([`HessianPattern`](crate::HessianPattern)). Forwarded from
    /// [`ElementEnergy::scalar_slots`](drape_energy::ElementEnergy::scalar_slots); default none.
    fn scalar_slots(&self) -> u32 {
        0
    }

    /// Writes the global vertex ids of element `e` into `out` (length [`Energy::stencil_len`]), in the
    /// order the element's kernel reads them.
    ///
    /// # Panics
    /// If `out.len() != self.stencil_len()` or `e >= self.num_elements()` (a caller's indexing error).
    fn element_vertices(&self, e: usize, out: &mut [u32]);

    /// The energy.
    fn value(&self, x: &[Vector3<f64>]) -> Result<f64, EvalError>;

    /// Adds the gradient into `gradient` (length `3 x.len()`) and returns the energy.
    fn add_gradient(&self, x: &[Vector3<f64>], gradient: &mut [f64]) -> Result<f64, EvalError>;

    /// Adds the gradient into `gradient` and the Hessian, each element's block projected as asked, into
    /// `hessian` (whose offsets must have been built for this term), and returns the energy and the number
    /// of projected element Hessians.
    fn add_hessian(
        &self,
        x: &[Vector3<f64>],
        gradient: &mut [f64],
        hessian: HessianSink<'_>,
        projection: Projection,
    ) -> Result<TermStats, EvalError>;

    /// The term's state-dependent side (crate::StateDependent), when its elements depend on the state (a
    /// contact barrier); `None` for every term with a fixed element set (the default). For such a term,
    /// [`Energy::num_elements`] and [`Energy::element_vertices`] are its *coupling stencils*, the blocks it
    /// may write, from which the Hessian pattern is built once.
    fn state_dependent(&self) -> Option<&dyn StateDependent> {
        None
    }

    /// [`Energy::state_dependent`], mutably.
    fn state_dependent_mut(&mut self) -> Option<&mut dyn StateDependent> {
        None
    }

    /// Whether the term is a dissipation potential rather than stored energy (lagged friction, whose
    /// value is a work rate times the step): it is minimised with the rest but not counted in an energy
    /// balance. Default `false`.
    fn is_dissipative(&self) -> bool {
        false
    }

    /// One element's energy, gradient and Hessian in its local DOF order (local DOF `3a + i` is coordinate
    /// `i` of local vertex `a`): `gradient` has `3N` entries, `hessian` `(3N)^2`, row-major. For checks and
    /// diagnostics; assembly does not go through it.
    fn element_derivatives(
        &self,
        e: usize,
        x: &[Vector3<f64>],
        gradient: &mut [f64],
        hessian: &mut [f64],
    ) -> Result<f64, EvalError>;
}
