//! [`State`]: positions, velocities and time.

use drape_mesh::TriMesh;
use nalgebra::Vector3;

use crate::error::IntegrateError;

/// The state of a cloth: positions `x` (m), velocities `v` (m/s), one per vertex, and the time `t` (s).
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Positions (m).
    pub x: Vec<Vector3<f64>>,
    /// Velocities (m/s).
    pub v: Vec<Vector3<f64>>,
    /// Time (s).
    pub t: f64,
}

impl State {
    /// At rest at `x`, at `t = 0`.
    pub fn new(x: Vec<Vector3<f64>>) -> State {
        let v = vec![Vector3::zeros(); x.len()];
        State { x, v, t: 0.0 }
    }

    /// At rest at the mesh's positions, at `t = 0`.
    pub fn at_rest(mesh: &TriMesh) -> State {
        State::new(mesh.positions().to_vec())
    }

    /// The number of vertices.
    pub fn num_vertices(&self) -> usize {
        self.x.len()
    }

    /// The first vertex whose position or velocity is not finite, as a `NonFinite` error at `step`.
    pub fn check_finite(&self, step: Option<usize>) -> Result<(), IntegrateError> {
        if let Some(vertex) = self.x.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(IntegrateError::NonFinite {
                step,
                vertex,
                term: "position".into(),
            });
        }
        if let Some(vertex) = self.v.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(IntegrateError::NonFinite {
                step,
                vertex,
                term: "velocity".into(),
            });
        }
        if !self.t.is_finite() {
            return Err(IntegrateError::InvalidParameter {
                parameter: "state.t",
                value: self.t,
                allowed: "finite",
            });
        }
        Ok(())
    }
}
