//! Material constants of a thin sheet: Young's modulus, Poisson ratio, thickness.

use crate::error::EnergyError;

/// An isotropic, linearly elastic sheet of thickness `h` in plane stress.
///
/// * Plane-stress Lame parameters (Pa): `lambda* = E nu / (1 - nu^2)`, `mu = E / (2 (1 + nu))`. They follow
///   from 3D linear elasticity with `sigma_zz = 0`: the 3D `lambda = E nu / ((1 + nu)(1 - 2 nu))` is replaced
///   by `lambda* = 2 mu lambda / (lambda + 2 mu)`. (scikit-fem's `lame_parameters` returns the 3D `lambda`.)
/// * Membrane (per unit reference area) energies use `h lambda*` and `h mu` (N/m).
/// * Bending modulus (flexural rigidity) of a Kirchhoff plate: `D = E h^3 / (12 (1 - nu^2))` (N m).
///
/// Allowed: `E > 0`, `0 <= nu < 0.5`, `h > 0`, all finite. (Negative Poisson ratios are physical in 3D but
/// not offered: every term here is validated for `nu >= 0`.)
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneStress {
    /// Young's modulus `E`, Pa.
    pub young: f64,
    /// Poisson ratio `nu`, dimensionless.
    pub poisson: f64,
    /// Thickness `h`, m.
    pub thickness: f64,
}

impl PlaneStress {
    /// Young's modulus `young` (Pa), Poisson ratio `poisson` and thickness `thickness` (m), with their
    /// ranges checked. `material` is a label for people (`"cotton"`, `"steel"`, or the scene's term name):
    /// an error names it, so that a model with several materials says which one is wrong.
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] naming `material` and the parameter out of range.
    pub fn new(
        material: &'static str,
        young: f64,
        poisson: f64,
        thickness: f64,
    ) -> Result<PlaneStress, EnergyError> {
        if !(young.is_finite() && young > 0.0) {
            return Err(EnergyError::InvalidParameter {
                term: material,
                parameter: "young",
                value: young,
                allowed: "a finite modulus > 0 (Pa)",
            });
        }
        if !(poisson.is_finite() && (0.0..0.5).contains(&poisson)) {
            return Err(EnergyError::InvalidParameter {
                term: material,
                parameter: "poisson",
                value: poisson,
                allowed: "0 <= poisson < 0.5",
            });
        }
        if !(thickness.is_finite() && thickness > 0.0) {
            return Err(EnergyError::InvalidParameter {
                term: material,
                parameter: "thickness",
                value: thickness,
                allowed: "a finite thickness > 0 (m)",
            });
        }
        Ok(PlaneStress {
            young,
            poisson,
            thickness,
        })
    }

    /// Plane-stress `(lambda*, mu)` in Pa.
    pub fn lame(&self) -> (f64, f64) {
        let (e, nu) = (self.young, self.poisson);
        (e * nu / (1.0 - nu * nu), e / (2.0 * (1.0 + nu)))
    }

    /// `(h lambda*, h mu)` in N/m: the Lame parameters of the membrane energy per unit reference area.
    pub fn membrane_lame(&self) -> (f64, f64) {
        let (l, m) = self.lame();
        (l * self.thickness, m * self.thickness)
    }

    /// Flexural rigidity `D = E h^3 / (12 (1 - nu^2))`, N m.
    pub fn bending_modulus(&self) -> f64 {
        let (e, nu, h) = (self.young, self.poisson, self.thickness);
        e * h * h * h / (12.0 * (1.0 - nu * nu))
    }
}
