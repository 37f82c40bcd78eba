//! Mesh generators. Every generated mesh carries material coordinates where the surface has a global
//! flat chart (grid, cylinder); see each generator for its vertex numbering.

mod grid;

pub use grid::{Diagonal, Grid, Plane};
