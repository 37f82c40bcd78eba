//! The discrete-shells membrane: edge-length and area springs (Grinspun et al. 2003).

use drape_mesh::TriMesh;
use nalgebra::{Matrix2, Matrix3x2, Vector2};

use super::{Membrane, MembraneMaterial, area_ratio_squared, cauchy_green, check_constant};
use crate::error::EnergyError;
use crate::material::PlaneStress;
use crate::rest::{RestFrame, rest_edge_matrices, triangle_rest};
use crate::scalar::{Scalar, constant, re};

/// The membrane of *Discrete Shells* (Grinspun, Hirani, Desbrun, Schroeder, SCA 2003), written per triangle
/// as a function of `F`:
///
/// `psi(F) = k_L / 3 sum_{k=0..2} (1 - |F a_k|)^2 + k_A (1 - J)^2`   (J/m^2),
///
/// with `a_k` the unit rest direction of the triangle's edge `k` (from vertex `k` to `k + 1 mod 3`) in the
/// material frame, so `|F a_k| = |e_k| / |e_k rest|`, and `J = |F e1 x F e2| = A / A_rest`. `k_L` and `k_A`
/// are in N/m. Summed over the mesh, `A_t psi(F_t)` is exactly
///
/// `E = sum_edges k_L (1 - |e|/|e_rest|)^2 w_e + sum_triangles k_A (1 - A/A_rest)^2 A_rest`,
///
/// with the edge weight `w_e = sum_{t adjacent to e} A_t / 3`, the edge's share of rest area: each triangle
/// carries its own third `A_t / 3` of each of its edges, so an interior edge gets half its weight from each
/// side (exactly half on a mesh of equal areas) and a boundary edge all of it from its one triangle.
///
/// **Deviation from the paper.** The paper weighs each edge term by its rest length, `|e_rest|`. Then `k_L`
/// is in N (J/m) and the energy of a given strain grows as the mesh is refined (halving the edges
/// quadruples their number and halves their weight: twice the energy). With the area weight,
/// `psi` is an energy density, `k_L` is a material constant in N/m and the energy of a given strain field
/// converges under refinement.
///
/// **Matched constants** ([`DsMaterial::matched_constants`]). For small strain `eps`, `1 - |F a| ~ -a^T eps
/// a` and `1 - J ~ -tr eps`. On an equilateral triangle the three edge directions are equiangular, and
/// `sum_k (a_k^T eps a_k)^2 = 3/8 [(tr eps)^2 + 2 tr(eps^2)]`, so
/// `psi ~ k_L/4 tr(eps^2) + (k_L/8 + k_A) (tr eps)^2`. Equal to linear elasticity
/// `h mu tr(eps^2) + h lambda*/2 (tr eps)^2` for `k_L = 4 h mu` and `k_A = h (lambda* - mu) / 2 =
/// h E (3 nu - 1) / (4 (1 - nu^2))`. That is negative for `nu < 1/3`: an equilateral network of edge springs
/// alone has Poisson ratio 1/3, and the area term can only add bulk stiffness. On other triangle shapes the
/// match is not exact (the edge network is anisotropic); `docs/membrane.md` gives the measured difference.
#[derive(Clone, Debug, PartialEq)]
pub struct DsMaterial {
    k_l: f64,
    k_a: f64,
    directions: Vec<[Vector2<f64>; 3]>,
}

impl DsMaterial {
    /// Stiffnesses `k_L`, `k_A` (N/m) and, per triangle, its rest edge matrix `Dm = [u1 - u0, u2 - u0]`
    /// in the material frame (from [`rest_edge_matrices`], in the same [`RestFrame`] as the membrane's rest
    /// data; [`DsMembrane::from_constants`] takes care of that).
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] unless `k_l`, `k_a` are finite and `>= 0`;
    /// [`EnergyError::InvalidRest`] naming a triangle with a zero-length rest edge.
    pub fn new(
        k_l: f64,
        k_a: f64,
        edge_matrices: &[Matrix2<f64>],
    ) -> Result<DsMaterial, EnergyError> {
        let k_l = check_constant("ds_membrane", "k_l", k_l, false, "a finite k_l >= 0 (N/m)")?;
        let k_a = check_constant(
            "ds_membrane",
            "k_a",
            k_a,
            false,
            "a finite k_a >= 0 (N/m); a negative area stiffness makes the energy unbounded below",
        )?;
        let directions = edge_matrices
            .iter()
            .enumerate()
            .map(|(t, dm)| {
                let (c0, c1) = (dm.column(0).into_owned(), dm.column(1).into_owned());
                let edges = [c0, c1 - c0, -c1];
                let mut a = [Vector2::zeros(); 3];
                for (k, e) in edges.iter().enumerate() {
                    let l = e.norm();
                    if !(l.is_finite() && l > 0.0) {
                        return Err(EnergyError::InvalidRest {
                            term: "ds_membrane",
                            element: t,
                            why: format!(
                                "rest edge {k} has length {l}; every rest edge must be > 0"
                            ),
                        });
                    }
                    a[k] = e / l;
                }
                Ok(a)
            })
            .collect::<Result<_, _>>()?;
        Ok(DsMaterial {
            k_l,
            k_a,
            directions,
        })
    }

    /// `(k_L, k_A) = (4 h mu, h (lambda* - mu) / 2)`, the constants that give linear elasticity's Hessian
    /// on equilateral triangles (see [`DsMaterial`]); `k_A` is computed as `h E (3 nu - 1) / (4 (1 - nu^2))`,
    /// the same value, exactly `0` at `nu = 1/3`.
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] for `nu < 1/3`, where `k_A` would be negative.
    pub fn matched_constants(material: PlaneStress) -> Result<(f64, f64), EnergyError> {
        let nu = material.poisson;
        if nu < 1.0 / 3.0 {
            return Err(EnergyError::InvalidParameter {
                term: "ds_membrane",
                parameter: "poisson",
                value: nu,
                allowed: "poisson >= 1/3: an edge-spring network has Poisson ratio 1/3 and the area term \
                          can only add bulk stiffness; matching a smaller poisson needs k_a < 0, which makes \
                          the energy unbounded below under large stretch. Use the stvk or neo_hookean \
                          membrane, or give explicit k_l, k_a >= 0",
            });
        }
        let (_, mu_h) = material.membrane_lame();
        let (e, h) = (material.young, material.thickness);
        Ok((
            4.0 * mu_h,
            h * e * (3.0 * nu - 1.0) / (4.0 * (1.0 - nu * nu)),
        ))
    }

    /// The edge stiffness `k_L`, N/m.
    pub fn k_l(&self) -> f64 {
        self.k_l
    }

    /// The area stiffness `k_A`, N/m.
    pub fn k_a(&self) -> f64 {
        self.k_a
    }

    /// The unit rest directions `a_k` of triangle `e`'s edges in the material frame.
    pub fn directions(&self, e: usize) -> &[Vector2<f64>; 3] {
        &self.directions[e]
    }
}

impl MembraneMaterial for DsMaterial {
    fn name() -> &'static str {
        "ds_membrane"
    }

    fn num_elements(&self) -> Option<usize> {
        Some(self.directions.len())
    }

    #[inline]
    fn energy_density<T: Scalar>(&self, e: usize, f: &Matrix3x2<T>) -> T {
        let (c00, c01, c11) = cauchy_green(f);
        let mut edges = T::zero();
        for a in &self.directions[e] {
            // |F a|^2 = a^T C a; at a collapsed edge the length has no derivative: keep it constant.
            let s2 = c00 * (a.x * a.x) + c01 * (2.0 * a.x * a.y) + c11 * (a.y * a.y);
            let r = if re(s2) > 0.0 {
                -s2.sqrt() + 1.0
            } else {
                constant(1.0)
            };
            edges += r * r;
        }
        let j2 = area_ratio_squared(f);
        let j = if re(j2) > 0.0 {
            j2.sqrt()
        } else {
            constant(0.0)
        };
        let dj = -j + 1.0;
        edges * (self.k_l / 3.0) + dj * dj * self.k_a
    }
}

/// The discrete-shells membrane on a mesh. See [`DsMaterial`] and [`Membrane`].
pub type DsMembrane = Membrane<DsMaterial>;

impl Membrane<DsMaterial> {
    /// Discrete-shells membrane with [matched constants](DsMaterial::matched_constants), rest data in
    /// `frame`.
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] for `nu < 1/3`; [`EnergyError::MissingData`] for
    /// [`RestFrame::Uv`] without UV.
    pub fn new(
        mesh: &TriMesh,
        material: PlaneStress,
        frame: RestFrame,
    ) -> Result<DsMembrane, EnergyError> {
        let (k_l, k_a) = DsMaterial::matched_constants(material)?;
        Self::from_constants(mesh, k_l, k_a, frame)
    }

    /// Discrete-shells membrane with explicit `k_L`, `k_A` (N/m), rest data in `frame`.
    ///
    /// # Errors
    /// As [`DsMaterial::new`]; [`EnergyError::MissingData`] for [`RestFrame::Uv`] without UV.
    pub fn from_constants(
        mesh: &TriMesh,
        k_l: f64,
        k_a: f64,
        frame: RestFrame,
    ) -> Result<DsMembrane, EnergyError> {
        let dms = rest_edge_matrices(mesh, frame, "ds_membrane")?;
        let material = DsMaterial::new(k_l, k_a, &dms)?;
        let rest = triangle_rest(mesh, frame, "ds_membrane")?;
        Membrane::from_parts(mesh.triangles().to_vec(), rest, material)
    }
}
