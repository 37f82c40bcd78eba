//! The compressible neo-Hookean membrane: resists collapse with an energy that grows without bound.

use drape_mesh::TriMesh;
use nalgebra::Matrix3x2;

use super::{Membrane, MembraneMaterial, area_ratio_squared, cauchy_green, check_constant};
use crate::error::EnergyError;
use crate::material::PlaneStress;
use crate::rest::RestFrame;
use crate::scalar::{Scalar, constant, re};

/// The compressible neo-Hookean law, in the form of Bonet & Wood (*Nonlinear Continuum Mechanics for
/// Finite Element Analysis*, ch. 6) restricted to the membrane: with `C = F^T F` (2x2) and the area
/// ratio `J = |F e1 x F e2| = sqrt(det C)`,
///
/// `psi(F) = h [ mu/2 (tr C - 2) - mu ln J + lambda*/2 (ln J)^2 ]`   (J/m^2),
///
/// with `h lambda*`, `h mu` the plane-stress Lame parameters times thickness (N/m). Expanding
/// `ln J = tr E - tr(E^2) + O(E^3)` with `E = (C - I)/2` shows `psi = psi_StVK + O(E^3)`: the Hessian at
/// rest is exactly StVK's, so the two laws agree for small strain and differ only at large strain, where
/// neo-Hookean stiffens under compression instead of softening.
///
/// **Invalid states.** A triangle in 3D cannot invert: the mirror image of a triangle across one of its
/// edges is also the triangle rotated by 180 degrees about that edge, so no orientation is lost and
/// `J = |F e1 x F e2| >= 0` always (computed as a sum of squares, `J^2 = |F e1 x F e2|^2`, so round-off never
/// makes it negative and `ln J = ln(J^2) / 2` needs no square root). The only invalid state is a collapsed
/// triangle, `J = 0`, where `psi -> +inf`. Below [`NeoHookean::MIN_AREA_RATIO`] (tested on the real part
/// through [`re`], so the branch is not differentiated) the law returns the constant `+inf`: never NaN, and
/// all its derivatives are zero. Above it, values and AD derivatives are finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeoHookean {
    /// `h lambda*`, N/m.
    pub lambda_h: f64,
    /// `h mu`, N/m.
    pub mu_h: f64,
}

impl NeoHookean {
    /// Area ratios `J <= MIN_AREA_RATIO` count as collapsed: the energy is `+inf` there. At `J = 1e-50`
    /// the energy is still finite and so are its AD derivatives: the second derivative of `ln(J^2)` holds
    /// `1 / J^4 = 1e200`, within `f64` range with a wide margin for the factors `|F|^2` it is multiplied by.
    pub const MIN_AREA_RATIO: f64 = 1e-50;

    /// From Young's modulus, Poisson ratio and thickness (plane stress).
    pub fn new(material: PlaneStress) -> NeoHookean {
        let (lambda_h, mu_h) = material.membrane_lame();
        NeoHookean { lambda_h, mu_h }
    }

    /// From explicit membrane Lame parameters `h lambda*`, `h mu` (N/m), for experiments.
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] unless `lambda_h >= 0` and `mu_h > 0`, both finite.
    pub fn from_lame(lambda_h: f64, mu_h: f64) -> Result<NeoHookean, EnergyError> {
        Ok(NeoHookean {
            lambda_h: check_constant(
                "neo_hookean",
                "lambda_h",
                lambda_h,
                false,
                "a finite h lambda* >= 0 (N/m)",
            )?,
            mu_h: check_constant("neo_hookean", "mu_h", mu_h, true, "a finite h mu > 0 (N/m)")?,
        })
    }
}

impl MembraneMaterial for NeoHookean {
    fn name() -> &'static str {
        "neo_hookean"
    }

    #[inline]
    fn energy_density<T: Scalar>(&self, _e: usize, f: &Matrix3x2<T>) -> T {
        let j2 = area_ratio_squared(f);
        // Collapsed, or positions that are not numbers: no valid energy.
        let j2_re = re(j2);
        if j2_re <= Self::MIN_AREA_RATIO * Self::MIN_AREA_RATIO || j2_re.is_nan() {
            return constant(f64::INFINITY);
        }
        let (c00, _, c11) = cauchy_green(f);
        let ln_j = j2.ln() * 0.5;
        (c00 + c11 - 2.0) * (self.mu_h * 0.5) - ln_j * self.mu_h
            + ln_j * ln_j * (self.lambda_h * 0.5)
    }
}

/// The neo-Hookean membrane on a mesh: `E = sum_t A_t psi_NH(F_t)`. See [`NeoHookean`] and [`Membrane`].
pub type NeoHookeanMembrane = Membrane<NeoHookean>;

impl Membrane<NeoHookean> {
    /// Neo-Hookean with plane-stress constants on every triangle of `mesh`, rest data in `frame`.
    ///
    /// # Errors
    /// [`EnergyError::MissingData`] for [`RestFrame::Uv`] without UV.
    pub fn new(
        mesh: &TriMesh,
        material: PlaneStress,
        frame: RestFrame,
    ) -> Result<NeoHookeanMembrane, EnergyError> {
        Membrane::from_material(mesh, frame, NeoHookean::new(material))
    }

    /// Neo-Hookean with explicit `h lambda*`, `h mu` (N/m), see [`NeoHookean::from_lame`].
    ///
    /// # Errors
    /// As [`NeoHookean::from_lame`] and [`NeoHookeanMembrane::new`].
    pub fn from_lame(
        mesh: &TriMesh,
        lambda_h: f64,
        mu_h: f64,
        frame: RestFrame,
    ) -> Result<NeoHookeanMembrane, EnergyError> {
        Membrane::from_material(mesh, frame, NeoHookean::from_lame(lambda_h, mu_h)?)
    }
}
