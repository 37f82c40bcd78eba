//! [`Masses`]: one point mass per vertex, lumped from the triangle areas or constant.

use drape_mesh::TriMesh;

use crate::error::SpringError;

/// Validated vertex masses (kg), all finite and > 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Masses {
    masses: Vec<f64>,
}

impl Masses {
    /// Lumped masses: each triangle gives `rho A_t / 3` to each of its three vertices, so the total is
    /// `rho` times the rest area of the mesh. `density` is the area density `rho` (kg/m^2).
    ///
    /// Computed here from the rest triangle areas, independently of drape-energy's mass term.
    ///
    /// # Errors
    /// [`SpringError::InvalidDensity`] unless `density` is finite and > 0.
    pub fn lumped(mesh: &TriMesh, density: f64) -> Result<Masses, SpringError> {
        if !(density.is_finite() && density > 0.0) {
            return Err(SpringError::InvalidDensity { density });
        }
        let mut masses = vec![0.0; mesh.num_vertices()];
        for (t, tri) in mesh.triangles().iter().enumerate() {
            let share = density * mesh.triangle_area(t) / 3.0;
            for &v in tri {
                masses[v as usize] += share;
            }
        }
        // A valid mesh has no unreferenced vertex and no degenerate triangle, so every mass is > 0;
        // `new` re-checks rather than trusting that.
        Masses::new(masses)
    }

    /// The same mass `mass` (kg) at each of `num_vertices` vertices (the classic model's "M = 1").
    ///
    /// # Errors
    /// [`SpringError::InvalidMass`] unless `mass` is finite and > 0.
    pub fn uniform(num_vertices: usize, mass: f64) -> Result<Masses, SpringError> {
        Masses::new(vec![mass; num_vertices])
    }

    /// Explicit masses, one per vertex (kg).
    ///
    /// # Errors
    /// [`SpringError::InvalidMass`] for the first mass that is not finite and > 0.
    pub fn new(masses: Vec<f64>) -> Result<Masses, SpringError> {
        if let Some((vertex, &mass)) = masses
            .iter()
            .enumerate()
            .find(|(_, m)| !(m.is_finite() && **m > 0.0))
        {
            return Err(SpringError::InvalidMass { vertex, mass });
        }
        Ok(Masses { masses })
    }

    /// The masses, one per vertex (kg).
    pub fn as_slice(&self) -> &[f64] {
        &self.masses
    }

    /// The number of vertices.
    pub fn len(&self) -> usize {
        self.masses.len()
    }

    /// Whether there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.masses.is_empty()
    }

    /// The total mass (kg).
    pub fn total(&self) -> f64 {
        self.masses.iter().sum()
    }
}
