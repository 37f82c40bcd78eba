//! # drape-forces: one energy, differentiated independent ways, assembled fast
//!
//! drape-energy defines each energy once, as a kernel generic over the scalar. This crate turns such terms
//! into numbers an integrator can use: the total energy, its gradient (minus the force) and its sparse
//! Hessian, all in `f64`, through one object-safe trait, [`Energy`]. A model is a [`Potential`]: a
//! `Vec<Box<dyn Energy>>` plus the Hessian pattern of their sum, built once.
//!
//! **How a term is differentiated is the adapter's choice, not the term's.** Four adapters implement
//! [`Energy`] over any [`ElementEnergy<N>`](drape_energy::ElementEnergy):
//!
//! | adapter | method | needs from the term | cost per element (measured, docs/performance.md) |
//! |---|---|---|---|
//! | [`Ad`] | num-dual in all `3N` coordinates | the energy only | 3-6 us (triangle), 13 us (hinge) |
//! | [`ReducedAd`] | num-dual in `R` reduced coordinates + chain rule | [`ReducedEnergy`](drape_energy::ReducedEnergy) | 0.7-1.4 us, 0.28 us |
//! | [`Hand`] | the term's own formulas | [`HandDerived`](drape_energy::HandDerived) | 0.02-0.23 us |
//! | [`OneRingFd`] | central differences, local to a vertex or element | the energy only | O(n) gradient |
//!
//! Each holds its term as an `Arc<E>`, so one term can be wrapped several ways at once; that is how the
//! methods check one another ([`Checkable`]). Plain AD is the reference: it needs nothing but the energy
//! and is exact to round-off. Reduced AD is the production path for membranes and hinges (the same function,
//! so the same numbers to `1e-12`, 5-50x faster). Finite differences are independent of both and keep
//! them honest; the one-ring form costs `O(n)` element evaluations for the whole gradient, so it also runs
//! on real meshes.
//!
//! **`3N` without `generic_const_exprs`.** Plain AD and the eigen-decomposition of element Hessians need
//! `3N` as a type. [`SupportedStencil`] is implemented by a macro for `N = 1..=4` (vertex, edge, triangle,
//! hinge) and `N = 9` (the midedge shell's face, its three neighbours and its three director nodes); users
//! write `Ad::new(term)` and never name `3N`.
//!
//! **Nodes, not only vertices.** A "vertex" of this crate is a node of three slots: a mesh vertex, or a
//! midedge shell's director node (docs/architecture.md). Every method differentiates nodes alike.
//!
//! **The Hessian pattern is built once, and refilled in place.** [`HessianPattern::build`] takes the union
//! of every term's stencils, from unique vertex pairs (never a triplet list with duplicates), as 3 x 3
//! blocks, and stores the **upper triangle in compressed sparse column form with `u32` indices**: the
//! layout faer's `SparseColMatRef` takes, so a solver can run its symbolic factorisation once. Every element
//! keeps one offset per vertex pair ([`ElementBlocks`]); [`HessianSink::scatter`] is the only place where
//! local blocks become global entries, and an evaluation neither sorts nor searches nor allocates
//! anything proportional to the mesh.
//!
//! **Projection per element.** Newton's method needs a positive semi-definite system; each element Hessian
//! may be [projected](Projection) (negative eigenvalues clamped to zero or mirrored) before it is
//! scattered. A Cholesky certificate skips the eigen-decomposition for the elements that are already PSD.
//!
//! **Thread count never changes a result.** Elements are evaluated in parallel (rayon), but energies are
//! summed in fixed chunks in element order and gradients and Hessian blocks are scattered by one thread in
//! element order, pipelined with the evaluation of the next wave. Results are identical bit for bit on
//! any number of threads (tested on 1, 2 and 3).
//!
//! **Garbage is never summed.** An element whose energy, gradient or Hessian is not finite (a kernel
//! returns `+inf` for a collapsed neo-Hookean triangle) stops the evaluation with
//! [`EvalError::NonFinite`], naming the term, the element and its vertices; the first such element in
//! element order is reported, whatever the thread count.
//!
//! **Derivative checks are library API.** [`Checkable`] runs one term through every method it offers over a
//! sweep of relative steps and returns a [`CheckReport`] (a table and a verdict); as [`CheckableTerm`] it is
//! object-safe, so a command line can check a scene's terms without knowing their types.
//!
//! Written against the facade `drape` (`drape::forces` is this crate), as a crate that depends on
//! `drape` writes it:
//!
//! ```
//! use std::sync::Arc;
//! # mod drape { pub use {drape_energy as energy, drape_forces as forces, drape_mesh as mesh}; }
//! use drape::energy::{HingeBending, PlaneStress, RestFrame, StvkMembrane};
//! use drape::forces::{Energy, Potential, Projection, ReducedAd};
//! use drape::mesh::Grid;
//!
//! let mesh = Grid::new([8, 8], [1.0, 1.0]).build()?;
//! let cloth = PlaneStress::new("cloth", 2.0e5, 0.3, 1.0e-3)?;
//! let stvk = Arc::new(StvkMembrane::new(&mesh, cloth, RestFrame::Flattened)?);
//! let hinge = Arc::new(HingeBending::new(&mesh, cloth)?);
//! let terms: Vec<Box<dyn Energy>> = vec![
//!     Box::new(ReducedAd::new(stvk)),
//!     Box::new(ReducedAd::new(hinge)),
//! ];
//! let mut potential = Potential::new(mesh.num_vertices(), terms)?;
//! let x: Vec<_> = mesh.positions().iter().map(|p| p * 1.01).collect();
//! let eval = potential.gradient_hessian(&x, Projection::Clamp)?;
//! assert!(eval.energy > 0.0 && eval.gradient.len() == 3 * x.len());
//! assert_eq!(eval.hessian.pattern().col_ptr().len(), 3 * x.len() + 1);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Conventions: vertex `v` owns DOFs `3v, 3v + 1, 3v + 2`; positions are `&[Vector3<f64>]` (m), gradients
//! are DOF vectors `&mut [f64]` of length `3n` (N), Hessians in N/m; gradient = minus force.
//! `docs/forces.md` explains each method, the step and error model and how to read a check;
//! `docs/performance.md` holds the measured figures.

#![warn(missing_debug_implementations)] // every public type can be printed by a user
mod ad;
mod assemble;
mod check;
mod energy;
mod error;
mod hand;
mod one_ring;
mod pattern;
mod potential;
mod projection;
mod reduced;
mod rng;
mod state_dependent;
mod stencil;

pub use ad::Ad;
pub use assemble::{CHUNK, WAVE};
pub use check::{
    Agreement, CheckOptions, CheckReport, Checkable, CheckableTerm, StepErrors, Tolerances,
};
pub use energy::{Energy, Method, TermStats};
pub use error::{BuildError, EvalError, Quantity};
pub use hand::Hand;
pub use one_ring::{GRADIENT_STEP, HESSIAN_STEP, OneRingFd};
pub use pattern::{
    ElementBlocks, HessianPattern, HessianSink, SparseHessian, local_pairs, pairs_per_element,
};
pub use potential::{Evaluation, Potential, TermValue};
pub use projection::{
    Projection, hessian_eigenvalues, project_derivatives, project_element, project_hessian,
};
pub use reduced::{ReducedAd, SparseReducedAd};
pub use rng::SplitMix64;
pub use state_dependent::{ActiveSetStats, StateDependent, StepStart};
pub use stencil::{CERTIFY_SHIFT, Stencil, SupportedStencil};
