//! # drape-integrate: time integration and static equilibrium
//!
//! This crate moves a cloth. A [`Model`] is what is simulated: lumped masses, the elastic
//! [`Potential`](drape_forces::Potential) (the sum of the scene's energy terms, differentiated by
//! drape-forces), gravity, drag, external [`ForceField`]s and [`Pins`]. A [`State`] is positions,
//! velocities and time. An [`Integrator`] advances a state by one step; [`solve_static`] finds the
//! equilibrium. [`run`] loops steps with a callback (frames, Ctrl-C).
//!
//! **One interface, five schemes.** [`ForwardEuler`] (kept to show a stiff cloth exploding) and
//! [`SymplecticEuler`] are explicit, stable below `2 / omega_max` ([`critical_time_step`]), and watched by
//! an energy-growth detector that stops a run with [`IntegrateError::Unstable`] and the estimated critical
//! step instead of writing garbage. [`BackwardEuler`] and [`Bdf2`] minimise an *incremental potential*
//! (inertia + drag as a dissipation potential + elastic energy - external work) by Newton's method with an
//! Armijo line search, which makes every step a descent on a well-defined objective: robust at large
//! steps, and the same code solves statics (no inertia, load stepping). [`BaraffWitkin`] is the classic
//! one-solve linearised backward Euler.
//!
//! **Pins are eliminated, not penalised.** The linear systems are over the free DOFs only: a reduced
//! upper-CSC pattern is built once from the potential's Hessian pattern, with a map from each reduced
//! entry to the Hessian value it copies, so a refill is a gather. A penalty would add stiffness
//! `k_pin >> k` and wreck the conditioning; elimination is exact and makes the system smaller. It is DOF
//! by DOF ([`Pins::free_dofs`]): a pin may hold any subset of x, y, z ([`Components`]: rollers, symmetry
//! planes, rigid diaphragms).
//!
//! **Unknowns beyond positions are nodes too.** The potential's unknowns are nodes of three slots. A
//! midedge shell adds one *director node* per edge after the vertices (its slot x the director angle, the
//! other two held by structural pins): massless, so backward Euler, BDF2, Baraff-Witkin and statics solve
//! for the directors in the same Newton system, and the explicit schemes refuse such a model by name. One
//! code path for every kind of unknown (docs/architecture.md).
//!
//! **The factorisation's structure is paid for once.** The fill-reducing ordering (METIS nested
//! dissection of the node graph on large systems, AMD on small ones: [`Ordering`]) and faer's symbolic
//! analysis run once per model; the matrix is then stored already permuted, so no iteration permutes it,
//! and the numeric factor is written into a buffer reused across Newton iterations and steps. A failed `L L^T` (non-positive pivot) is the cheap test for an indefinite
//! system: the step then regularises (adds `mu |A_jj|` to the diagonal, `mu` growing tenfold) and retries,
//! and counts it. The numeric factor itself can be reused too ([`SolverKind::ReusedCholesky`]): an
//! inexact Newton whose solves run CG preconditioned by a factor of an earlier matrix, to Eisenstat and
//! Walker's forcing terms, refactoring only when CG would need more than a fixed number of iterations
//! (1.9-2.2x faster per step on a 256^2 cloth; docs/performance.md). Every integrator's linear solves go
//! through one routine (`solve.rs`), so the solvers behave alike everywhere.
//!
//! **Where the factor does not fit, CG with a factor that does.** [`SolverKind::Pcg`] never factors the
//! system: CG is preconditioned by three sparse Cholesky factors on the node graph, one per component
//! ([`Preconditioner::ComponentFactor`]: the xx, yy, zz parts of the tangent, 1/3 of the full factor's
//! memory), to the same Eisenstat-Walker forcing terms. It carries a 1M-vertex cloth's backward-Euler
//! step in 6.9 GB where the factor alone would take 8.7 GB (and is faster than Cholesky from 128^2
//! cells on the default cloth). [`SolverKind::Auto`] predicts the full
//! factor from the node graph's and picks Cholesky only if it fits half the memory budget.
//!
//! **Stopping is scale-free.** Newton stops when the force imbalance is small relative to the forces in
//! balance, or when the step's RMS displacement over `h` is small relative to the motion's velocity scale
//! ([`NewtonParams`]); the same tolerances serve a handkerchief in millimetres and a sail in metres.
//!
//! **Fields are explicit.** Wind and aerodynamics are evaluated at the start of each step and enter as a
//! constant external force; gravity likewise (it is exact for a constant load).
//!
//! **Failures name their place.** A non-finite value stops the step with [`IntegrateError::NonFinite`]
//! naming the step, the vertex and the term; on any error the state is left at the start of the failed
//! step.
//!
//! The example is written against the facade `drape` (its modules `drape::energy`, `drape::integrate`,
//! ...; `use drape::prelude::*` covers all of it), as a crate that depends on `drape` writes it.
//!
//! ```
//! use std::sync::Arc;
//! # mod drape { pub use {drape_energy as energy, drape_forces as forces, drape_integrate as integrate, drape_mesh as mesh, nalgebra}; }
//! use drape::energy::{HingeBending, PlaneStress, RestFrame, StvkMembrane, lumped_masses};
//! use drape::forces::{Energy, Potential, ReducedAd};
//! use drape::integrate::{BackwardEuler, Integrator, Model, Pins, State};
//! use drape::mesh::Grid;
//! use drape::nalgebra::Vector3;
//!
//! let mesh = Grid::new([8, 8], [1.0, 1.0]).build()?;
//! let cloth = PlaneStress::new("cloth", 1.0e5, 0.3, 1.0e-3)?;
//! let terms: Vec<Box<dyn Energy>> = vec![
//!     Box::new(ReducedAd::new(Arc::new(StvkMembrane::new(&mesh, cloth, RestFrame::Flattened)?))),
//!     Box::new(ReducedAd::new(Arc::new(HingeBending::new(&mesh, cloth)?))),
//! ];
//! let potential = Potential::new(mesh.num_vertices(), terms)?;
//! let mut model = Model::new(lumped_masses(&mesh, 0.2)?, potential)?
//!     .with_gravity(Vector3::new(0.0, 0.0, -9.81))
//!     .with_drag(1e-3)?
//!     .with_pins(Pins::fixed(mesh.num_vertices(), &[72, 80])?)?;
//! let mut state = State::at_rest(&mesh);
//! let mut be = BackwardEuler::default();
//! let report = be.step(&mut model, &mut state, 1.0 / 60.0)?;
//! assert!(report.converged && state.x[0].z < 0.0 && state.x[72] == mesh.positions()[72]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Units are SI; vertex `i` owns DOFs `3i..3i+3`; gradient = minus force. `docs/integrators.md` has the
//! physics of each scheme and which to use when; measured costs are in `docs/performance.md`.

#![allow(clippy::needless_range_loop)] // index loops over parallel DOF arrays read more plainly
#![warn(missing_debug_implementations)] // every public type can be printed by a user
mod error;
mod explicit;
mod field;
mod implicit;
mod linear;
mod model;
mod newton;
mod ordering;
mod pins;
mod precond;
mod report;
mod run;
mod solve;
mod stability;
mod state;
mod statics;

pub use error::IntegrateError;
pub use explicit::{ForwardEuler, GROWTH_LIMIT, SymplecticEuler};
pub use field::{
    Aerodynamic, AerodynamicParams, ClassicWind, ConstantWind, ForceField, PointLoads,
};
pub use implicit::{BackwardEuler, BaraffWitkin, Bdf2, LinearParams};
pub use linear::{AutoInfo, FactorInfo, SolverKind, available_memory, memory_override};
pub use model::{Energies, Model};
pub use newton::{NewtonParams, bounding_diagonal};
pub use ordering::Ordering;
pub use pins::{Components, Motion, Pin, Pins};
pub use precond::Preconditioner;
pub use report::{Integrator, StepReport, Timings};
pub use run::{RunSummary, StepView, run};
pub use stability::{POWER_ITERATIONS, critical_time_step};
pub use state::State;
pub use statics::{StaticParams, StaticReport, solve_static, solve_static_with_load_scale};

pub use drape_forces::Projection;
