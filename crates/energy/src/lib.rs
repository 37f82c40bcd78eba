//! # drape-energy: energy terms, written once, generic over the scalar
//!
//! Every elastic and external effect in drape is an energy: a sum over elements (vertices, edges,
//! triangles, hinges) of a small kernel. This crate holds those kernels and their rest data, and nothing
//! else: no assembly, no solver, no differentiation strategy. That separation is the point.
//!
//! **One definition, every derivative.** A term implements [`ElementEnergy<N>`]: which `N` global vertices
//! each element touches, in the order its kernel reads them, and the kernel itself, generic over
//! [`Scalar`] (`f64` or any num-dual dual number). The value in `f64`, the AD gradient, the AD Hessian and
//! the finite-difference checks in drape-forces all evaluate this same function, so they cannot drift apart
//! the way a hand-written force beside an energy can (TinyAD's lesson). There is no `f64` twin of any kernel.
//!
//! **Speed from structure, not from a second copy.** Plain AD through a 9- or 12-variable Hessian costs
//! 6-16 us per element. Most terms depend on the positions only through a few *reduced coordinates*:
//! membranes through the deformation gradient `F` (6 numbers, affine in `x`), the discrete-shells hinge
//! through its dihedral angle (1 number). [`ReducedEnergy`] exposes that map and its closed-form
//! derivatives; AD then runs in 6 or 1 variables and the chain rule does the rest. The element energy of such
//! a term is *defined* as `reduced_energy(reduced_coordinates(x))`, so both paths differentiate one function.
//!
//! **A new term in a dozen lines.** For the common case, an energy per vertex, edge, triangle or hinge
//! given by one generic function of the element's positions and its rest data, implement
//! [`ElementKernel`] (the rest data, the energy) and wrap it in [`PerElement`], which builds the stencils
//! and rest data from the mesh and is an [`ElementEnergy`]: every differentiator reads that one function
//! (docs/adding-a-term.md).
//!
//! **Rest data once.** Rest areas, inverse rest edge matrices (from material coordinates or from the
//! flattened rest triangle), rest dihedral angles and rest lengths are computed when a term is built from a
//! [`TriMesh`](drape_mesh::TriMesh) and its parameters ([`PlaneStress`] for E, nu, thickness).
//!
//! **Invalid is a value, not a crash.** A kernel returns `+inf` (never NaN) for a configuration without a
//! valid energy, such as a collapsed triangle under neo-Hookean; the differentiating layer turns that into an
//! error naming the element.
//!
//! Conventions: SI units; vertex `v` owns DOFs `3v..3v+2`; gradient = minus force. Each term's doc comment
//! gives its formula, units, stencil order and paper. `docs/membrane.md` and `docs/bending.md` derive them.

#![warn(missing_debug_implementations)] // every public type can be printed by a user
pub mod bending;
mod element;
mod error;
pub mod gravity;
pub mod mass;
pub mod material;
pub mod membrane;
mod per_element;
pub mod rest;
pub mod scalar;
pub mod springs;

pub use bending::*;
pub use element::{
    ElementDerivatives, ElementEnergy, HandDerived, MapHessians, ReducedEnergy, ReducedMap,
    SPARSE_PAIRS, SPARSE_SLOTS, SparseCoordinate, SparseReducedEnergy, SparseReducedMap,
    add_sparse_gauss_newton, mirror_upper,
};
pub use error::EnergyError;
pub use gravity::*;
pub use mass::*;
pub use material::PlaneStress;
pub use membrane::*;
pub use per_element::{ElementKernel, PerElement};
pub use rest::*;
pub use scalar::Scalar;
pub use springs::*;
