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
//! | [`springs`] | drape-springs | the classic mass-spring cloth, an independent baseline |
//! | [`integrate`] | drape-integrate | explicit and implicit integrators, static equilibrium, pins, fields, sparse Cholesky |
//! | [`scene`] | drape-scene | TOML scene files, validated, built into a model that holds only what they declare |
//! | [`study`] | drape-study | convergence and stability studies: typed specs in, typed tables out |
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

pub use drape_energy as energy;
pub use drape_forces as forces;
pub use drape_integrate as integrate;
pub use drape_mesh as mesh;
pub use drape_scene as scene;
pub use drape_springs as springs;
pub use drape_study as study;
/// The linear algebra types of every interface.
pub use nalgebra;
/// The dual numbers the energies are differentiated with, for users who write their own terms.
pub use num_dual;

/// The types most experiments use, in one import.
pub mod prelude {
    pub use drape_energy::{
        BaraffWitkinMembrane, DsMembrane, ElementEnergy, Gravity, HandDerived, HingeBending,
        MidedgeBending, MidedgeFormulation, NeoHookeanMembrane, PlaneStress, QuadraticBending,
        ReducedEnergy, RestFrame, Scalar, SpringEnergy, StvkMembrane, constant_masses,
        lumped_masses,
    };
    pub use drape_forces::{
        Ad, CheckOptions, Checkable, CheckableTerm, Energy, Hand, Method, OneRingFd, Potential,
        Projection, ReducedAd,
    };
    pub use drape_mesh::{Cylinder, Diagonal, Grid, Plane, Sphere, TriMesh};
    pub use nalgebra::Vector3;
}
