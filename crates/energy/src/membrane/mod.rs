//! # Membranes: in-plane elasticity of a triangle, one generic element and one file per material law
//!
//! A membrane energy is a sum over triangles of `A_rest psi(F)`, with `F = Ds Dm^{-1}` the 3x2
//! deformation gradient ([`deformation_gradient`]) and `psi` an energy per unit reference area (J/m^2,
//! thickness included). The element, [`Membrane<M>`], is written once: its rest data (triangles, rest
//! areas, `Dm^{-1}`) and its two faces, [`ElementEnergy<3>`] over the nine coordinates and
//! [`ReducedEnergy<3, 6>`] over `q = vec(F)`. What differs between models is only `psi`, a
//! [`MembraneMaterial`], one file each:
//!
//! | file | element | `psi(F)` |
//! |---|---|---|
//! | `stvk.rs` | [`StvkMembrane`] | `h mu tr(E^2) + h lambda*/2 tr(E)^2`, `E = (F^T F - I)/2` |
//! | `neo_hookean.rs` | [`NeoHookeanMembrane`] | `h [mu/2 (tr C - 2) - mu ln J + lambda*/2 (ln J)^2]` |
//! | `ds_membrane.rs` | [`DsMembrane`] | `k_L/3 sum_k (1 - \|F a_k\|)^2 + k_A (1 - J)^2` (Grinspun et al. 2003) |
//! | `baraff_witkin.rs` | [`BaraffWitkinMembrane`] | `k_u/2 C_u^2 + k_v/2 C_v^2 + k_s/2 C_s^2` (Baraff & Witkin 1998) |
//!
//! **Why the law sees `F` and nothing else.** `F` is affine in the positions, so the reduced form costs
//! nothing to expose: AD in the 6 entries of `F` and the chain rule `H_x = J^T H_F J` with a constant `J`
//! ([`deformation_gradient_jacobian`]) is 5-6x cheaper than AD in the 9 coordinates (measured in
//! `docs/membrane.md`), with the same result. The law also receives the element index, so a law may keep
//! per-element data (the discrete-shells law keeps each triangle's rest edge directions).
//!
//! **Why the rest frame is a choice.** See [`RestFrame`]: isotropic laws work in any frame and default to
//! the flattened rest triangle (stress free on curved rest shapes); the anisotropic Baraff-Witkin law needs
//! the global material axes of UV.
//!
//! **Invariances by construction.** Every law reads `F` only through `F^T F` (and `|F e1 x F e2|`, which is
//! `sqrt(det F^T F)`), so the energy is invariant under rigid motions of the current triangle; `F` ignores
//! translations because the gradient weights sum to zero. The tests check both, and net force and torque.
//!
//! All models share one Hessian at the flat rest state when their constants are matched (StVK and
//! neo-Hookean always; discrete shells on equilateral triangles; Baraff-Witkin at `nu = 0`); where and how
//! much they differ elsewhere is measured in `docs/membrane.md`.

mod baraff_witkin;
mod ds_membrane;
mod neo_hookean;
mod stvk;

pub use baraff_witkin::{BaraffWitkin, BaraffWitkinMembrane};
pub use ds_membrane::{DsMaterial, DsMembrane};
pub use neo_hookean::{NeoHookean, NeoHookeanMembrane};
pub use stvk::{Stvk, StvkMembrane};

use drape_mesh::TriMesh;
use nalgebra::{Matrix3x2, SVector, Vector3};

use crate::element::{ElementEnergy, ReducedEnergy, ReducedMap};
use crate::error::EnergyError;
use crate::rest::{
    RestFrame, TriangleRest, deformation_gradient, deformation_gradient_jacobian, triangle_rest,
};
use crate::scalar::Scalar;

/// A membrane law: the energy per unit reference area `psi(F)` (J/m^2, thickness included) of a
/// triangle with deformation gradient `F` (3x2, dimensionless, columns = current images of the material
/// axes).
///
/// Contract: `psi` depends on `F` only through `F^T F` (rigid-motion invariance), is generic over the
/// scalar (one definition for `f64` and AD), returns `+inf` rather than NaN where it has no valid value,
/// and never branches on a value except through [`crate::scalar::re`].
pub trait MembraneMaterial: Send + Sync {
    /// The law's name, as a scene file names it (`"stvk"`, `"neo_hookean"`, ...).
    fn name() -> &'static str;

    /// `psi(F)` of element `e`, J/m^2.
    fn energy_density<T: Scalar>(&self, e: usize, f: &Matrix3x2<T>) -> T;

    /// The number of elements a law with per-element data was built for (`None`: any number).
    /// [`Membrane::from_parts`] checks it against the triangles.
    fn num_elements(&self) -> Option<usize> {
        None
    }
}

/// The membrane element of every law: `E_e(x) = A_e psi(F_e(x))`, over the triangles of a mesh.
///
/// Stencil: element `e` is triangle `e` of the mesh, its vertices `[x0, x1, x2]` in the mesh's
/// (counter-clockwise) order; `F = [x1 - x0, x2 - x0] Dm^{-1}`. Reduced coordinates
/// `q = vec(F)` column-major (`q[3c + i] = F[i][c]`), an affine map. Units: J.
#[derive(Clone, Debug)]
pub struct Membrane<M> {
    triangles: Vec<[u32; 3]>,
    rest: Vec<TriangleRest>,
    material: M,
}

impl<M: MembraneMaterial> Membrane<M> {
    /// The law `material` on every triangle of `mesh`, with rest data in `frame`.
    ///
    /// # Errors
    /// [`EnergyError::MissingData`] for [`RestFrame::Uv`] on a mesh without UV, or for a law with
    /// per-element data built for another number of triangles.
    pub fn from_material(
        mesh: &TriMesh,
        frame: RestFrame,
        material: M,
    ) -> Result<Membrane<M>, EnergyError> {
        let rest = triangle_rest(mesh, frame, M::name())?;
        Membrane::from_parts(mesh.triangles().to_vec(), rest, material)
    }

    /// From explicit parts: one rest record per triangle.
    ///
    /// # Errors
    /// [`EnergyError::MissingData`] if the lists (or the material's per-element data) differ in length;
    /// [`EnergyError::InvalidRest`]
    /// naming the first element with a non-positive or non-finite area or a non-finite `Dm^{-1}`.
    pub fn from_parts(
        triangles: Vec<[u32; 3]>,
        rest: Vec<TriangleRest>,
        material: M,
    ) -> Result<Membrane<M>, EnergyError> {
        if triangles.len() != rest.len() {
            return Err(EnergyError::MissingData {
                term: M::name(),
                what: format!(
                    "{} triangles but {} rest records; give one rest record per triangle",
                    triangles.len(),
                    rest.len()
                ),
            });
        }
        if let Some(n) = material.num_elements()
            && n != triangles.len()
        {
            return Err(EnergyError::MissingData {
                term: M::name(),
                what: format!(
                    "{} triangles but the material holds data for {n} elements; build the material \
                     from the same mesh",
                    triangles.len()
                ),
            });
        }
        if let Some(e) = rest.iter().position(|r| {
            !(r.area.is_finite() && r.area > 0.0 && r.dm_inv.iter().all(|v| v.is_finite()))
        }) {
            return Err(EnergyError::InvalidRest {
                term: M::name(),
                element: e,
                why: format!(
                    "rest area {} and Dm^-1 {:?}: the area must be finite and > 0 and Dm^-1 finite",
                    rest[e].area,
                    rest[e].dm_inv.as_slice()
                ),
            });
        }
        Ok(Membrane {
            triangles,
            rest,
            material,
        })
    }

    /// The triangles, as mesh vertex ids.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The rest data, one per triangle.
    pub fn rest(&self) -> &[TriangleRest] {
        &self.rest
    }

    /// The law.
    pub fn material(&self) -> &M {
        &self.material
    }

    /// The deformation gradient of element `e` at positions `x` (local order).
    pub fn deformation_gradient<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> Matrix3x2<T> {
        deformation_gradient(x, &self.rest[e].dm_inv)
    }
}

impl<M: MembraneMaterial> ElementEnergy<3> for Membrane<M> {
    fn name(&self) -> &'static str {
        M::name()
    }

    fn num_elements(&self) -> usize {
        self.triangles.len()
    }

    fn element_vertices(&self, e: usize) -> [u32; 3] {
        self.triangles[e]
    }

    #[inline]
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> T {
        self.reduced_energy(e, &self.reduced_coordinates(e, x))
    }
}

impl<M: MembraneMaterial> ReducedEnergy<3, 6> for Membrane<M> {
    /// `q = vec(F)`, column-major.
    #[inline]
    fn reduced_coordinates<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> SVector<T, 6> {
        let f = self.deformation_gradient(e, x);
        SVector::from_column_slice(f.as_slice())
    }

    /// `A_e psi(F)` with `F` rebuilt column-major from `q`.
    #[inline]
    fn reduced_energy<T: Scalar>(&self, e: usize, q: &SVector<T, 6>) -> T {
        let f = Matrix3x2::from_column_slice(q.as_slice());
        self.material.energy_density(e, &f) * self.rest[e].area
    }

    fn reduced_map(&self, e: usize, x: &[Vector3<f64>; 3]) -> ReducedMap<3, 6> {
        ReducedMap {
            q: self.reduced_coordinates(e, x),
            jacobian: deformation_gradient_jacobian(&self.rest[e]),
            hessian: None,
        }
    }
}

/// The right Cauchy-Green tensor `C = F^T F` as its three distinct entries `(C00, C01, C11)`.
#[inline]
pub(crate) fn cauchy_green<T: Scalar>(f: &Matrix3x2<T>) -> (T, T, T) {
    let (u, v) = (f.column(0), f.column(1));
    (u.dot(&u), u.dot(&v), v.dot(&v))
}

/// `J^2 = |F e1 x F e2|^2`, the squared ratio of current to rest area: a sum of squares, so never
/// negative, even where `det C = C00 C11 - C01^2` would round below zero.
#[inline]
pub(crate) fn area_ratio_squared<T: Scalar>(f: &Matrix3x2<T>) -> T {
    let (u, v) = (f.column(0), f.column(1));
    let n = Vector3::new(
        u.y * v.z - u.z * v.y,
        u.z * v.x - u.x * v.z,
        u.x * v.y - u.y * v.x,
    );
    n.dot(&n)
}

/// Validates a material constant: finite and `>= 0` (`strict`: `> 0`).
pub(crate) fn check_constant(
    term: &'static str,
    parameter: &'static str,
    value: f64,
    strict: bool,
    allowed: &'static str,
) -> Result<f64, EnergyError> {
    let ok = value.is_finite() && if strict { value > 0.0 } else { value >= 0.0 };
    if ok {
        Ok(value)
    } else {
        Err(EnergyError::InvalidParameter {
            term,
            parameter,
            value,
            allowed,
        })
    }
}
