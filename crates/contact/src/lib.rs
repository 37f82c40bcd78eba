//! # drape-contact: obstacles as IPC barrier energies
//!
//! (essay written with the crate; see docs/contact.md)

#![warn(missing_debug_implementations)] // every public type can be printed by a user
pub mod barrier;
pub mod broad;
pub mod ccd;
mod check;
mod cloth;
pub mod collision;
pub mod distance;
mod error;
pub mod friction;
mod obstacle;
mod term;

pub use check::ContactCheck;
pub use error::ContactError;
pub use friction::{FRICTION, FrictionTerm};
pub use obstacle::{Obstacle, ObstacleMesh, Shape};
pub use term::{CONTACT, ContactBarrier, ContactParams, Stiffness, check_start, contact_terms};
