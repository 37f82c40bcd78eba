//! Mesh generators. Every generated mesh carries material coordinates where the surface has a global
//! flat chart (grid, open cylinder panel); see each generator for its vertex numbering.

mod cylinder;
mod grid;
mod sphere;

pub use cylinder::Cylinder;
pub use grid::{Diagonal, Grid, Plane};
pub use sphere::{MAX_SPHERE_SUBDIVISIONS, Sphere};
