//! # drape: energy-based simulation of cloth and thin shells
//!
//! This is the facade of the drape workspace: it re-exports each crate under a short name and offers a
//! [`prelude`] with the types an experiment needs. The crates themselves stay small and single-purpose, so
//! that a researcher can depend on just the piece they need (a mesh library, a set of energies, a
//! differentiation layer) and so that each can be read on its own:
//!
//! | module | crate | job |
//! |---|---|---|
//! | [`mesh`] | drape-mesh | validated triangle meshes, topology (edges, hinges, one-ring CSR), generators, OBJ/VTU/PVD |
//! | [`energy`] | drape-energy | energy terms written once, generic over the scalar; rest data; masses |
//! | [`forces`] | drape-forces | AD, reduced AD, hand-derived and one-ring FD derivatives; sparse Hessian; checks |
//! | [`contact`] | drape-contact | obstacles (plane, sphere, triangle mesh) as IPC barrier energies, continuous collision detection, lagged friction |
//! | [`springs`] | drape-springs | the classic mass-spring cloth, an independent baseline |
//! | [`integrate`] | drape-integrate | explicit and implicit integrators, static equilibrium, pins, fields, sparse Cholesky |
//! | [`scene`] | drape-scene | TOML scene files, validated, built into a model that holds only what they declare |
//! | [`study`] | drape-study | convergence and stability studies: typed specs in, typed tables out |
//!
//! Term authors find the scalar bound and its two helpers at `drape::energy::Scalar`,
//! [`drape::energy::scalar::constant`](energy::scalar::constant) (a constant in any scalar type) and
//! [`drape::energy::scalar::re`](energy::scalar::re) (the real part, the one way to branch without
//! differentiating the branch), all three also in the prelude; a term given as one generic function of
//! an element's positions is an [`energy::ElementKernel`] wrapped in [`energy::PerElement`]
//! (docs/adding-a-term.md). The linear algebra is [`nalgebra`], re-exported as `drape::nalgebra`.
//!
//! A model is a [`forces::Potential`]: the sum of the terms a problem declares, each wrapped in the
//! differentiation method of your choice, with its Hessian pattern built once.
//!
//! ```
//! use std::sync::Arc;
//! use drape::prelude::*;
//!
//! let mesh = Grid::new([8, 8], [1.0, 1.0]).build()?;
//! let cloth = PlaneStress::new("stvk", 1e5, 0.3, 1e-3)?;
//! let membrane = Arc::new(StvkMembrane::new(&mesh, cloth, RestFrame::Flattened)?);
//! let bending = Arc::new(HingeBending::new(&mesh, cloth)?);
//! let gravity = Arc::new(Gravity::new(lumped_masses(&mesh, 0.1)?, Vector3::new(0.0, -9.81, 0.0))?);
//! let mut potential = Potential::new(
//!     mesh.num_vertices(),
//!     vec![
//!         Box::new(ReducedAd::<_, 3, 6>::new(membrane)),
//!         Box::new(ReducedAd::<_, 4, 1>::new(bending)),
//!         Box::new(Hand::new(gravity)),
//!     ],
//! )?;
//! let eval = potential.gradient_hessian(mesh.positions(), Projection::None)?;
//! // At rest only gravity pulls: the gradient (minus the force) sums to the cloth's weight, 0.1 kg x g.
//! let weight: f64 = eval.gradient.iter().skip(1).step_by(3).sum();
//! assert!((weight - 0.1 * 9.81).abs() < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub use drape_contact as contact;
pub use drape_energy as energy;
pub use drape_forces as forces;
pub use drape_integrate as integrate;
pub use drape_mesh as mesh;
pub use drape_scene as scene;
pub use drape_springs as springs;
pub use drape_study as study;
/// The linear algebra types of every interface (`drape::nalgebra::SVector`, ...; `Vector3`, `SVector`
/// and `Matrix3` are also in the [`prelude`]).
pub use nalgebra;
/// The dual numbers the energies are differentiated with, for users who write their own terms.
pub use num_dual;

/// Everything a whole simulation uses, in one import: meshes and their generators, the energy terms and
/// what a term author needs (the [`Scalar`](crate::energy::Scalar) bound, [`constant`] and [`re`], the
/// [`PerElement`] helper), the differentiation adapters and the derivative check, the model, the
/// integrators and the static solve with their parameters and reports, and the VTU/PVD/OBJ writers.
///
/// Left out on purpose: `drape::integrate::Ordering` (it would shadow `std::cmp::Ordering`) and the
/// mass-spring baseline (its `MassSpring`, `State` and `Energies` are a separate pipeline: use
/// `drape::springs`). Nothing here has the same name as two different items, so the glob never makes a
/// name ambiguous (tested in `tests/prelude.rs` of drape-newcomer).
///
/// [`constant`]: crate::energy::scalar::constant
/// [`re`]: crate::energy::scalar::re
/// [`PerElement`]: crate::energy::PerElement
pub mod prelude {
    pub use drape_contact::{ContactParams, Obstacle, Stiffness, contact_terms};
    pub use drape_energy::scalar::{constant, re};
    pub use drape_energy::{
        BaraffWitkinMembrane, DsMembrane, ElementEnergy, ElementKernel, EnergyError, Gravity,
        HandDerived, HingeBending, MidedgeBending, MidedgeFormulation, NeoHookeanMembrane,
        PerElement, PlaneStress, QuadraticBending, ReducedEnergy, ReducedMap, RestFrame,
        STANDARD_GRAVITY, Scalar, SpringEnergy, StvkMembrane, constant_masses, lumped_masses,
    };
    pub use drape_forces::{
        Ad, CheckOptions, CheckReport, Checkable, CheckableTerm, Energy, EvalError, Hand, Method,
        OneRingFd, Potential, Projection, ReducedAd, SparseHessian,
    };
    pub use drape_integrate::{
        BackwardEuler, BaraffWitkin, Bdf2, Components, Energies, ForwardEuler, IntegrateError,
        Integrator, LinearParams, Model, NewtonParams, Pin, Pins, RunSummary, SolverKind, State,
        StaticParams, StaticReport, StepReport, StepView, SymplecticEuler, critical_time_step, run,
        solve_static,
    };
    pub use drape_mesh::io::{
        Field, FieldValues, PvdIndex, VtuFormat, VtuFrame, WriteError, read_obj, write_obj,
    };
    pub use drape_mesh::{Cylinder, Diagonal, Grid, MeshError, Plane, Sphere, TriMesh};
    pub use nalgebra::{Matrix3, SVector, Vector3};
}
