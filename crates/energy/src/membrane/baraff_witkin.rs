//! The Baraff-Witkin stretch and shear conditions on the material (warp, weft) axes.

use drape_mesh::TriMesh;
use nalgebra::Matrix3x2;

use super::{Membrane, MembraneMaterial, cauchy_green, check_constant};
use crate::error::EnergyError;
use crate::material::PlaneStress;
use crate::rest::RestFrame;
use crate::scalar::{Scalar, constant, re};

/// The stretch and shear conditions of *Large Steps in Cloth Simulation* (Baraff & Witkin, SIGGRAPH
/// 1998), as an energy density. With `w_u`, `w_v` the columns of `F` in the UV frame (the current images
/// of the warp and weft directions),
///
/// `C_u = |w_u| - b_u`, `C_v = |w_v| - b_v`, `C_s = w_u . w_v`,
///
/// `psi(F) = k_u/2 C_u^2 + k_v/2 C_v^2 + k_s/2 C_s^2`   (J/m^2),
///
/// with separate warp and weft stiffnesses `k_u`, `k_v`, shear stiffness `k_s` (N/m) and rest stretches
/// `b_u`, `b_v` (dimensionless, default 1; `b < 1` pre-tensions the cloth).
///
/// **Deviation from the paper.** The paper defines `C = a (|w_u| - b_u)` etc. with `a` the rest area and
/// energy `k/2 C^T C`, which scales as `a^2`: `k` then depends on the resolution (refining a mesh by two
/// divides each element's area by four and the total energy of a given strain by four). Here the energy of a
/// triangle is `a psi(F)`, linear in `a`: `k` is a material constant in N/m and the energy converges under
/// refinement.
///
/// **From plane stress** ([`BaraffWitkin::new`]): `k_u = k_v = E h` (uniaxial stiffness), `k_s = h mu`. The
/// law has no Poisson coupling (stretching warp does not pull the weft in), so it matches linear elasticity
/// only for `nu = 0`: then its Hessian at rest equals StVK's (`psi ~ E h/2 (eps_uu^2 + eps_vv^2) + E h
/// eps_uv^2` for both; the tests check it).
///
/// Needs the global material axes of UV: a Baraff-Witkin membrane is always built on [`RestFrame::Uv`].
/// Where a column of `F` vanishes (a triangle collapsed along one axis) `|w|` has no derivative; the law
/// keeps it constant there, so values and derivatives stay finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaraffWitkin {
    /// Warp (u) stretch stiffness, N/m.
    pub k_u: f64,
    /// Weft (v) stretch stiffness, N/m.
    pub k_v: f64,
    /// Shear stiffness, N/m.
    pub k_s: f64,
    /// Rest stretch along u, dimensionless.
    pub b_u: f64,
    /// Rest stretch along v, dimensionless.
    pub b_v: f64,
}

impl BaraffWitkin {
    /// `k_u = k_v = E h`, `k_s = h mu`, `b_u = b_v = 1`.
    pub fn new(material: PlaneStress) -> BaraffWitkin {
        let (_, mu_h) = material.membrane_lame();
        let eh = material.young * material.thickness;
        BaraffWitkin {
            k_u: eh,
            k_v: eh,
            k_s: mu_h,
            b_u: 1.0,
            b_v: 1.0,
        }
    }

    /// Explicit stiffnesses (N/m), rest stretches 1.
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] unless each is finite and `>= 0`.
    pub fn from_stiffness(k_u: f64, k_v: f64, k_s: f64) -> Result<BaraffWitkin, EnergyError> {
        let check = |name, v| {
            check_constant(
                "baraff_witkin",
                name,
                v,
                false,
                "a finite stiffness >= 0 (N/m)",
            )
        };
        Ok(BaraffWitkin {
            k_u: check("k_u", k_u)?,
            k_v: check("k_v", k_v)?,
            k_s: check("k_s", k_s)?,
            b_u: 1.0,
            b_v: 1.0,
        })
    }

    /// The same law with rest stretches `b_u`, `b_v`.
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] unless each is finite and `> 0`.
    pub fn with_rest_stretch(self, b_u: f64, b_v: f64) -> Result<BaraffWitkin, EnergyError> {
        let check = |name, v| {
            check_constant(
                "baraff_witkin",
                name,
                v,
                true,
                "a finite rest stretch > 0 (1 = unstretched)",
            )
        };
        Ok(BaraffWitkin {
            b_u: check("b_u", b_u)?,
            b_v: check("b_v", b_v)?,
            ..self
        })
    }
}

/// `|w| - b`, constant where `|w| = 0` (no derivative there).
#[inline]
fn stretch<T: Scalar>(w2: T, b: f64) -> T {
    if re(w2) > 0.0 {
        w2.sqrt() - b
    } else {
        constant(-b)
    }
}

impl MembraneMaterial for BaraffWitkin {
    fn name() -> &'static str {
        "baraff_witkin"
    }

    #[inline]
    fn energy_density<T: Scalar>(&self, _e: usize, f: &Matrix3x2<T>) -> T {
        let (c00, c01, c11) = cauchy_green(f);
        let cu = stretch(c00, self.b_u);
        let cv = stretch(c11, self.b_v);
        cu * cu * (self.k_u * 0.5) + cv * cv * (self.k_v * 0.5) + c01 * c01 * (self.k_s * 0.5)
    }
}

/// The Baraff-Witkin membrane on a mesh with UV. See [`BaraffWitkin`] and [`Membrane`].
pub type BaraffWitkinMembrane = Membrane<BaraffWitkin>;

impl Membrane<BaraffWitkin> {
    /// Baraff-Witkin with constants from plane stress ([`BaraffWitkin::new`]), on the UV frame.
    ///
    /// # Errors
    /// [`EnergyError::MissingData`] if the mesh has no UV.
    pub fn new(mesh: &TriMesh, material: PlaneStress) -> Result<BaraffWitkinMembrane, EnergyError> {
        Self::from_constants(mesh, BaraffWitkin::new(material))
    }

    /// Baraff-Witkin with explicit constants, on the UV frame.
    ///
    /// # Errors
    /// [`EnergyError::MissingData`] if the mesh has no UV.
    pub fn from_constants(
        mesh: &TriMesh,
        law: BaraffWitkin,
    ) -> Result<BaraffWitkinMembrane, EnergyError> {
        Membrane::from_material(mesh, RestFrame::Uv, law)
    }
}
