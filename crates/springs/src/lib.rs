//! # drape-springs: the classic mass-spring cloth, on its own code path
//!
//! Before energies on triangles there was the mass-spring cloth (Provot 1995): point masses at the
//! vertices, Hookean springs with dashpots between them, gravity, air drag and a wind, integrated by an
//! explicit Euler step. This crate is that model, kept for two reasons.
//!
//! **An independent check.** Everything here is written from the formulas, with no use of drape-energy
//! or drape-forces: the forces `f_i = -k (|d| - L) d_hat`, the damping along the spring, the 3x3
//! Jacobian blocks (Baraff & Witkin 1998, section 5), the lumped masses, the step. The same springs given
//! to drape-energy's spring energy and differentiated by AD must give the same forces and stiffness
//! matrix to round-off; if they do not, one of the two paths is wrong, and the tests here (Jacobians
//! against central differences of the force, zero net force and torque, the oscillator's exact discrete
//! frequency, the free fall's exact discrete trajectory) say which.
//!
//! **A baseline.** It is the model papers compare against and the one most people know, so scenes can be
//! run with it to show what a continuum energy changes.
//!
//! Key decisions:
//!
//! * **Families are defined on the mesh, and "shear" needs quads.** Structural springs sit on edges and
//!   bend springs across hinges (wing to wing); a triangle mesh has no quads, so shear springs exist only
//!   when the quad cells are given ([`Springs::from_quads`]), on the diagonal the triangulation lacks.
//!   [`Springs`] documents the exact rules; [`Springs::new`] takes any explicit list.
//! * **One spring, one small kernel; one scatter.** [`Spring`] computes the force and the Jacobian blocks
//!   on its local vertex 0 in f64; the pattern across the two vertices is the code constant
//!   [`SIGNS`] and [`BlockTriplets::add_spring`] is the only place where local becomes global. There is
//!   no scalar genericity here on purpose: this path must not share the energy pipeline's machinery.
//! * **The exact Jacobian.** `df/dx` includes the damping term's dependence on the positions (which
//!   Baraff and Witkin drop), because it is tested against central differences of [`Spring::force`].
//! * **Sequential and explicit.** Forces are summed in spring order, so results never depend on a thread
//!   count; [`SymplecticEuler`] is the classic semi-implicit step, and [`MassSpring::stable_step`] bounds
//!   the step it can take.
//! * **Errors name the culprit.** Negative or non-finite stiffness, damping, drag, density or mass,
//!   zero rest lengths, bad quads and bad pins are typed [`SpringError`]s naming the spring, family,
//!   quad or vertex; a step that blows up names the vertex and time.
//!
//! Limitation, by construction: spring constants are not material constants. At fixed `k` a finer mesh
//! has more, shorter springs in series and sags more; matching a continuum needs `k` scaled with the
//! resolution and the pattern. See docs/springs.md.

mod error;
mod euler;
mod jacobian;
mod mass_spring;
mod masses;
mod spring;
mod springs;
mod wind;

pub use error::SpringError;
pub use euler::{SymplecticEuler, SymplecticEulerParams};
pub use jacobian::BlockTriplets;
pub use mass_spring::{Energies, Jacobians, MassSpring, State};
pub use masses::Masses;
pub use spring::{Family, SIGNS, Spring, SpringJacobian};
pub use springs::{FamilyParams, SpringParams, Springs};
pub use wind::{ClassicWind, Wind};
