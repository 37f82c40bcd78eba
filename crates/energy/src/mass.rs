//! Lumped vertex masses: how the integrators see inertia.
//!
//! drape uses a diagonal (lumped) mass matrix, `M = diag(m_v) (x) I_3`: each triangle spreads its mass
//! equally over its three vertices. It is the usual choice for cloth (explicit steps need no solve, the
//! implicit Newton matrix `M + h^2 H` keeps the sparsity of `H`) and it conserves total mass and the centre of
//! mass of a uniform sheet exactly. A consistent mass matrix would add coupling for little gain at the
//! resolutions cloth is simulated at.

use drape_mesh::TriMesh;

use crate::error::EnergyError;

/// Lumped masses (kg) for an areal density `density` (kg/m^2, mass per unit rest area): vertex `v`
/// receives `density A_t / 3` from every triangle `t` that contains it, `A_t` the 3D rest area. The masses
/// sum to `density * total rest area`.
///
/// # Errors
/// [`EnergyError::InvalidParameter`] unless `density` is finite and `> 0`.
pub fn lumped_masses(mesh: &TriMesh, density: f64) -> Result<Vec<f64>, EnergyError> {
    if !(density.is_finite() && density > 0.0) {
        return Err(EnergyError::InvalidParameter {
            term: "masses",
            parameter: "density",
            value: density,
            allowed: "a finite areal density > 0 (kg/m^2, mass per unit rest area)",
        });
    }
    let mut m = vec![0.0; mesh.num_vertices()];
    for (t, tri) in mesh.triangles().iter().enumerate() {
        let share = density * mesh.triangle_area(t) / 3.0;
        for &v in tri {
            m[v as usize] += share;
        }
    }
    Ok(m)
}

/// `n` equal masses `mass` (kg), for particle systems and tests.
///
/// # Errors
/// [`EnergyError::InvalidParameter`] unless `mass` is finite and `> 0`.
pub fn constant_masses(n: usize, mass: f64) -> Result<Vec<f64>, EnergyError> {
    if !(mass.is_finite() && mass > 0.0) {
        return Err(EnergyError::InvalidParameter {
            term: "masses",
            parameter: "mass",
            value: mass,
            allowed: "a finite vertex mass > 0 (kg)",
        });
    }
    Ok(vec![mass; n])
}
