//! The Saint Venant-Kirchhoff membrane: linear stress in the Green strain.

use drape_mesh::TriMesh;
use nalgebra::Matrix3x2;

use super::{Membrane, MembraneMaterial, cauchy_green, check_constant};
use crate::error::EnergyError;
use crate::material::PlaneStress;
use crate::rest::RestFrame;
use crate::scalar::Scalar;

/// The StVK law: with the Green strain `E = (F^T F - I) / 2` (2x2, dimensionless),
///
/// `psi(F) = h mu tr(E^2) + h lambda* / 2 tr(E)^2`   (J/m^2),
///
/// with `h lambda*`, `h mu` the plane-stress Lame parameters times the thickness (N/m,
/// [`PlaneStress::membrane_lame`]). Its second Piola-Kirchhoff stress is `S = 2 h mu E + h lambda* tr(E) I`,
/// linear in `E`: exact linear elasticity at small strain, and the reference every other membrane is matched
/// against at rest. Known weakness: under strong compression (`F^T F -> 0`) the energy decreases again, so it
/// does not resist collapse or inversion; use [`super::NeoHookean`] where that matters.
///
/// Reference: e.g. Bonet & Wood, *Nonlinear Continuum Mechanics for Finite Element Analysis*, ch. 6.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stvk {
    /// `h lambda*`, N/m.
    pub lambda_h: f64,
    /// `h mu`, N/m.
    pub mu_h: f64,
}

impl Stvk {
    /// From Young's modulus, Poisson ratio and thickness (plane stress).
    pub fn new(material: PlaneStress) -> Stvk {
        let (lambda_h, mu_h) = material.membrane_lame();
        Stvk { lambda_h, mu_h }
    }

    /// From explicit membrane Lame parameters `h lambda*`, `h mu` (N/m), for experiments.
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] unless `lambda_h >= 0` and `mu_h > 0`, both finite.
    pub fn from_lame(lambda_h: f64, mu_h: f64) -> Result<Stvk, EnergyError> {
        Ok(Stvk {
            lambda_h: check_constant(
                "stvk",
                "lambda_h",
                lambda_h,
                false,
                "a finite h lambda* >= 0 (N/m)",
            )?,
            mu_h: check_constant("stvk", "mu_h", mu_h, true, "a finite h mu > 0 (N/m)")?,
        })
    }
}

impl MembraneMaterial for Stvk {
    fn name() -> &'static str {
        "stvk"
    }

    #[inline]
    fn energy_density<T: Scalar>(&self, _e: usize, f: &Matrix3x2<T>) -> T {
        let (c00, c01, c11) = cauchy_green(f);
        let e00 = (c00 - 1.0) * 0.5;
        let e11 = (c11 - 1.0) * 0.5;
        let e01 = c01 * 0.5;
        let tr = e00 + e11;
        let tr_e2 = e00 * e00 + e11 * e11 + e01 * e01 * 2.0;
        tr_e2 * self.mu_h + tr * tr * (self.lambda_h * 0.5)
    }
}

/// The StVK membrane on a mesh: `E = sum_t A_t psi_StVK(F_t)`. See [`Stvk`] and [`Membrane`].
pub type StvkMembrane = Membrane<Stvk>;

impl Membrane<Stvk> {
    /// StVK with plane-stress constants on every triangle of `mesh`, rest data in `frame`.
    ///
    /// # Errors
    /// [`EnergyError::MissingData`] for [`RestFrame::Uv`] without UV.
    pub fn new(
        mesh: &TriMesh,
        material: PlaneStress,
        frame: RestFrame,
    ) -> Result<StvkMembrane, EnergyError> {
        Membrane::from_material(mesh, frame, Stvk::new(material))
    }

    /// StVK with explicit `h lambda*`, `h mu` (N/m), see [`Stvk::from_lame`].
    ///
    /// # Errors
    /// As [`Stvk::from_lame`] and [`StvkMembrane::new`].
    pub fn from_lame(
        mesh: &TriMesh,
        lambda_h: f64,
        mu_h: f64,
        frame: RestFrame,
    ) -> Result<StvkMembrane, EnergyError> {
        Membrane::from_material(mesh, frame, Stvk::from_lame(lambda_h, mu_h)?)
    }
}
