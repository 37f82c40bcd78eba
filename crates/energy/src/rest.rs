//! Rest data of a triangle: its rest area and the inverse of its rest edge matrix, in a 2D material frame.
//!
//! Every membrane reads the deformation gradient `F = Ds Dm^{-1}` (3x2), with `Ds = [x1 - x0, x2 - x0]`
//! the current edge matrix (3x2, columns) and `Dm = [u1 - u0, u2 - u0]` the rest edge matrix in a 2D
//! material frame (2x2, columns). `F` maps material directions to current ones: `F (u_b - u_a) = x_b -
//! x_a` for every edge of the triangle. Where that material frame comes from is a choice, [`RestFrame`]:
//!
//! * [`RestFrame::Flattened`] (the default) lays each 3D rest triangle isometrically into its own plane.
//!   Rest lengths and angles are those of the rest mesh, so a curved rest shape (a cylinder, a sphere) is
//!   stress free at its rest positions. The frame's axes differ from triangle to triangle, which is fine for
//!   isotropic laws (their energy depends on `F` only through `F^T F` invariants) and meaningless for
//!   anisotropic ones.
//! * [`RestFrame::Uv`] takes the mesh's material coordinates (UV, in length units). The axes are global,
//!   which is what an anisotropic law (Baraff-Witkin warp and weft) needs. The rest state is then the UV
//!   layout: a mesh whose 3D positions are not an isometric image of its UV (a cylinder with arc-length UV
//!   whose triangles are flat chords) is pre-strained at its 3D rest positions. Each triangle reads the
//!   UVs of **its own three corners** ([`TriMesh::triangle_uv`]): on a UV seam a vertex has one UV in the
//!   triangles on one side and another on the other, and each triangle's `Dm` comes from its own, so a
//!   garment of several flat panels stitched in 3D has each panel's pattern as its rest shape. A UV
//!   triangle that is degenerate (collinear or coincident corners, by the mesh's scale-free
//!   [`drape_mesh::AREA_TOLERANCE`]) has no rest shape and is refused here, naming the triangle; the mesh
//!   itself accepts it, so a scene on the `Flattened` frame never refuses a mesh for its UVs.
//!
//! Because `F` is affine in the positions, its Jacobian is a constant that depends on `Dm^{-1}` only:
//! `F = sum_a x_a b_a^T` ([`TriangleRest::gradient_weights`]), which [`deformation_gradient_jacobian`]
//! spells out for the reduced-coordinate chain rule.

use drape_mesh::TriMesh;
use nalgebra::{Matrix2, Matrix3x2, Vector2, Vector3};

use crate::error::EnergyError;
use crate::scalar::Scalar;

/// Where the 2D material frame of each triangle comes from. See the [module docs](self).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RestFrame {
    /// Each 3D rest triangle flattened isometrically into its own plane: local orthonormal basis
    /// `t1 = (x1 - x0) / |x1 - x0|`, `t2 = n x t1` with `n` the unit normal, and material points
    /// `u0 = 0`, `u1 = (|x1 - x0|, 0)`, `u2 = (t1 . (x2 - x0), t2 . (x2 - x0))`. Zero strain at the rest
    /// positions for any rest shape, flat or curved.
    #[default]
    Flattened,
    /// The mesh's material coordinates, per triangle corner ([`TriMesh::triangle_uv`]), in length units.
    /// Requires UV, with no degenerate UV triangle; seams are fine.
    Uv,
}

/// The rest data every membrane element reads.
///
/// * `area`: the rest area `|det Dm| / 2` in the material frame (m^2). For [`RestFrame::Flattened`] it is
///   the 3D rest area, for [`RestFrame::Uv`] the UV area.
/// * `dm_inv`: `Dm^{-1}`, with `Dm = [u1 - u0, u2 - u0]` (columns) the rest edge matrix (1/m).
///
/// A UV triangle may be clockwise in the UV plane (`det Dm < 0`); then `F` contains a reflection of the
/// material frame, which changes nothing for a 3D membrane: every law reads `F` only through `F^T F`
/// and the area ratio `|F e1 x F e2|`, both invariant under that reflection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleRest {
    /// Rest area in the material frame, m^2.
    pub area: f64,
    /// Inverse rest edge matrix `Dm^{-1}`, 1/m.
    pub dm_inv: Matrix2<f64>,
}

impl TriangleRest {
    /// From the rest edge matrix `Dm = [u1 - u0, u2 - u0]`. `None` if `Dm` is singular (a degenerate
    /// rest triangle; a validated [`TriMesh`] has none).
    pub fn from_edge_matrix(dm: &Matrix2<f64>) -> Option<TriangleRest> {
        let det = dm.determinant();
        let dm_inv = dm.try_inverse()?;
        (det.is_finite() && det != 0.0 && dm_inv.iter().all(|v| v.is_finite())).then_some(
            TriangleRest {
                area: det.abs() / 2.0,
                dm_inv,
            },
        )
    }

    /// The weights `b_a` (1/m) with `F = sum_a x_a b_a^T`: `b_1` and `b_2` are the rows of `Dm^{-1}`,
    /// `b_0 = -(b_1 + b_2)`. They are the gradients of the linear hat functions over the material triangle,
    /// and they sum to zero, which is why `F` ignores translations.
    pub fn gradient_weights(&self) -> [Vector2<f64>; 3] {
        let b1 = Vector2::new(self.dm_inv[(0, 0)], self.dm_inv[(0, 1)]);
        let b2 = Vector2::new(self.dm_inv[(1, 0)], self.dm_inv[(1, 1)]);
        [-(b1 + b2), b1, b2]
    }
}

/// The rest edge matrix `Dm = [u1 - u0, u2 - u0]` of the 3D triangle `x`, flattened isometrically into
/// its own plane ([`RestFrame::Flattened`]): `Dm = [[|x1 - x0|, t1 . (x2 - x0)], [0, t2 . (x2 - x0)]]`,
/// upper triangular with a positive determinant (twice the area).
pub fn flattened_edge_matrix(x: &[Vector3<f64>; 3]) -> Matrix2<f64> {
    let (d1, d2) = (x[1] - x[0], x[2] - x[0]);
    let l1 = d1.norm();
    let t1 = d1 / l1;
    let n = d1.cross(&d2).normalize();
    let t2 = n.cross(&t1);
    Matrix2::new(l1, t1.dot(&d2), 0.0, t2.dot(&d2))
}

/// The rest edge matrices `Dm` of every triangle of `mesh` in the chosen frame, in triangle order.
///
/// For [`RestFrame::Uv`], triangle `t`'s `Dm = [u1 - u0, u2 - u0]` uses the UVs of `t`'s own corners,
/// so a vertex on a UV seam contributes a different `u` to the triangles on either side.
///
/// # Errors
/// [`EnergyError::MissingData`] for [`RestFrame::Uv`] on a mesh without material coordinates;
/// [`EnergyError::InvalidRest`] naming the triangle for a degenerate UV triangle
/// ([`drape_mesh::uv_triangle_degeneracy`]). `term` names the energy being built.
pub fn rest_edge_matrices(
    mesh: &TriMesh,
    frame: RestFrame,
    term: &'static str,
) -> Result<Vec<Matrix2<f64>>, EnergyError> {
    match frame {
        RestFrame::Flattened => Ok((0..mesh.num_triangles())
            .map(|t| flattened_edge_matrix(&mesh.triangle_positions(t)))
            .collect()),
        RestFrame::Uv => {
            if !mesh.has_uv() {
                // Baraff-Witkin's warp and weft are the UV axes: for it UV is the only fix
                let fix = if term
                    == <crate::membrane::BaraffWitkin as crate::membrane::MembraneMaterial>::name()
                {
                    "give the mesh UV (`vt` lines in the OBJ): Baraff-Witkin's warp and weft are the UV axes"
                } else {
                    "give the mesh UV, or use the `Flattened` rest frame (rest = \"flattened\": the rest \
                     shape from the 3D positions)"
                };
                return Err(EnergyError::MissingData {
                    term,
                    what: format!(
                        "the rest frame is `Uv` but the mesh has no material coordinates (UV); {fix}"
                    ),
                });
            }
            (0..mesh.num_triangles())
                .map(|t| {
                    let uv = mesh.triangle_uv(t).unwrap_or_default();
                    if let Some((area, bound)) = drape_mesh::uv_triangle_degeneracy(&uv) {
                        return Err(EnergyError::InvalidRest {
                            term,
                            element: t,
                            why: format!(
                                "triangle {t} (vertices {:?}) has a degenerate UV triangle {:?}: its UV area \
                                 {area:e} is at most {bound:e} ({:e} x its longest UV edge squared), so it has no \
                                 rest shape in the UV frame; give its corners distinct, non-collinear UVs, or use \
                                 the `Flattened` rest frame (rest = \"flattened\")",
                                mesh.triangles()[t],
                                uv.map(|p| [p.x, p.y]),
                                drape_mesh::AREA_TOLERANCE
                            ),
                        });
                    }
                    let [u0, u1, u2] = uv;
                    Ok(Matrix2::from_columns(&[u1 - u0, u2 - u0]))
                })
                .collect()
        }
    }
}

/// The rest data of every triangle of `mesh` in the chosen frame, in triangle order.
///
/// # Errors
/// [`EnergyError::MissingData`] for [`RestFrame::Uv`] without UV; [`EnergyError::InvalidRest`] naming the
/// triangle if its rest edge matrix cannot be inverted in floating point (a validated mesh rejects
/// degenerate triangles, so this only catches extreme coordinate ranges).
pub fn triangle_rest(
    mesh: &TriMesh,
    frame: RestFrame,
    term: &'static str,
) -> Result<Vec<TriangleRest>, EnergyError> {
    rest_edge_matrices(mesh, frame, term)?
        .iter()
        .enumerate()
        .map(|(t, dm)| {
            TriangleRest::from_edge_matrix(dm).ok_or_else(|| EnergyError::InvalidRest {
                term,
                element: t,
                why: format!(
                    "its rest edge matrix Dm = {:?} ({frame:?} frame) is singular in floating point; \
                     check the triangle's rest positions or UV",
                    dm.as_slice()
                ),
            })
        })
        .collect()
}

/// The deformation gradient `F = Ds Dm^{-1}` (3x2, dimensionless) of a triangle at positions `x`, with
/// `Ds = [x1 - x0, x2 - x0]`. Column `c` of `F` is the current image of material axis `c`.
#[inline]
pub fn deformation_gradient<T: Scalar>(x: &[Vector3<T>; 3], dm_inv: &Matrix2<f64>) -> Matrix3x2<T> {
    let d1 = x[1] - x[0];
    let d2 = x[2] - x[0];
    let column = |c: usize| {
        let (a, b) = (dm_inv[(0, c)], dm_inv[(1, c)]);
        Vector3::new(
            d1.x * a + d2.x * b,
            d1.y * a + d2.y * b,
            d1.z * a + d2.z * b,
        )
    };
    Matrix3x2::from_columns(&[column(0), column(1)])
}

/// The constant Jacobian of `q = vec(F)` (column-major: `q[3c + i] = F[i][c]`) with respect to the
/// triangle's positions: `jacobian[3c + i][a] = b_a[c] e_i`, with `b_a` the
/// [gradient weights](TriangleRest::gradient_weights) and `e_i` the `i`-th unit vector. Units 1/m.
pub fn deformation_gradient_jacobian(rest: &TriangleRest) -> [[Vector3<f64>; 3]; 6] {
    let b = rest.gradient_weights();
    let mut j = [[Vector3::zeros(); 3]; 6];
    for c in 0..2 {
        for i in 0..3 {
            for a in 0..3 {
                j[3 * c + i][a][i] = b[a][c];
            }
        }
    }
    j
}
