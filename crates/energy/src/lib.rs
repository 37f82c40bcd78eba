//! # drape-energy: energy terms, written once, generic over the scalar
//!
//! (essay to be written)

pub mod bending;
mod element;
mod error;
pub mod gravity;
pub mod mass;
pub mod material;
pub mod membrane;
pub mod rest;
pub mod scalar;
pub mod springs;

pub use bending::*;
pub use element::{ElementDerivatives, ElementEnergy, HandDerived, ReducedEnergy, ReducedMap};
pub use error::EnergyError;
pub use gravity::*;
pub use mass::*;
pub use material::PlaneStress;
pub use membrane::*;
pub use rest::*;
pub use scalar::Scalar;
pub use springs::*;
