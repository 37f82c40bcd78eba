//! [`MidedgeBending`]: the midedge-director discrete second fundamental form of Chen, Wang, Vouga et al.
//! (2018), with its tan, sin and plain-angle variants.

use std::f64::consts::PI;

use drape_mesh::{NO_FACE, TriMesh};
use nalgebra::{ComplexField, Matrix2, Matrix3, SVector, Vector3};
use num_dual::{Dual2SVec64, hessian};

use super::dihedral::{
    HingeHessian, atan2_smooth, dihedral_angle, dihedral_angle_derivatives,
    dihedral_angle_derivatives_upper_into, dihedral_angle_gradient,
};
use crate::element::{
    ElementDerivatives, ElementEnergy, ReducedEnergy, ReducedMap, SparseCoordinate,
    SparseReducedEnergy, SparseReducedMap, add_sparse_gauss_newton, mirror_upper,
};
use crate::error::EnergyError;
use crate::material::PlaneStress;
use crate::scalar::{Scalar, constant, re};

/// The term's name, as a scene file and its errors name it.
const NAME: &str = "midedge-bending";

/// The largest `|alpha|` (radians) the tan variant accepts: `0.45 pi` (81 degrees, `tan = 6.31`). At and
/// beyond it [`MidedgeFormulation::Tan`] returns `+inf`: `tan` has a pole at `pi/2`, where the midedge
/// normal would lie in the face's plane. With the director at 0 this admits folds `|theta| < 0.9 pi`
/// (162 degrees). (libshell rejects director angles outside `(-3 pi/4, 3 pi/4)`; drape bounds `alpha`
/// itself, the argument of `tan`, which is what must stay away from the pole.)
pub const TAN_ALPHA_BOUND: f64 = 0.45 * PI;

/// How the midedge normal's tilt `alpha` enters the second fundamental form: `II = 2 h f(alpha)`.
///
/// All three agree to first order (`f(alpha) = alpha + O(alpha^3)`), so they have the same Hessian at a
/// flat rest state and the same small-deflection limit (the plate); they differ at large rotations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MidedgeFormulation {
    /// `f = tan`: the midedge normal scaled to unit height over the face (libshell's
    /// `MidedgeAngleTanFormulation`, Chen et al. 2018). The default. `+inf` for `|alpha| >=`
    /// [`TAN_ALPHA_BOUND`].
    #[default]
    Tan,
    /// `f = sin`: the unit midedge normal's in-plane part (libshell's `MidedgeAngleSinFormulation`,
    /// Weischedel 2012). Finite for every finite `alpha`.
    Sin,
    /// `f(alpha) = alpha`: the plain angle (Grinspun, Gingold, Reisman & Zorin 2006). Finite for every
    /// finite `alpha`.
    Angle,
}

impl MidedgeFormulation {
    /// The name a scene file uses: `"tan"`, `"sin"`, `"angle"`.
    pub fn as_str(self) -> &'static str {
        match self {
            MidedgeFormulation::Tan => "tan",
            MidedgeFormulation::Sin => "sin",
            MidedgeFormulation::Angle => "angle",
        }
    }

    /// The bound on `|alpha|` (radians) at and beyond which the energy is `+inf`, if any.
    pub fn alpha_bound(self) -> Option<f64> {
        match self {
            MidedgeFormulation::Tan => Some(TAN_ALPHA_BOUND),
            MidedgeFormulation::Sin | MidedgeFormulation::Angle => None,
        }
    }

    /// `(f, f', f'')` at `alpha`, in closed form.
    #[inline]
    pub fn derivatives(self, alpha: f64) -> (f64, f64, f64) {
        match self {
            MidedgeFormulation::Tan => {
                let t = alpha.tan();
                let sec2 = 1.0 + t * t;
                (t, sec2, 2.0 * t * sec2)
            }
            MidedgeFormulation::Sin => {
                let (s, c) = alpha.sin_cos();
                (s, c, -s)
            }
            MidedgeFormulation::Angle => (alpha, 1.0, 0.0),
        }
    }

    /// `f(alpha)`.
    #[inline]
    pub fn apply<T: Scalar>(self, alpha: T) -> T {
        match self {
            MidedgeFormulation::Tan => ComplexField::tan(alpha),
            MidedgeFormulation::Sin => ComplexField::sin(alpha),
            MidedgeFormulation::Angle => alpha,
        }
    }
}

/// What a face knows about one of its edges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MidedgeSide {
    /// An interior edge: `theta` is the dihedral angle with the neighbouring face.
    Interior,
    /// A free boundary edge: `theta = 0`, the director free.
    Free,
    /// A clamped boundary edge: `theta = 2 beta`, `beta` the signed angle from the current face normal to
    /// `rest_normal` (the face's unit normal at rest, fixed in the world frame) about the current edge.
    Clamped {
        /// The face's rest unit normal.
        rest_normal: Vector3<f64>,
    },
    /// A boundary edge on a symmetry plane (fixed in the world frame): `theta` is the dihedral angle
    /// with the face's mirror image, [`dihedral_angle`] of the hinge `[x_{i+1}, x_{i+2}, x_i, R(x_i)]`,
    /// `R(p) = p - 2 ((p - point) . normal) normal`; the director is held at 0 by the integrator.
    Symmetric {
        /// A point of the plane: the rest position of the edge's first vertex (`edges().vertices()[e][0]`).
        point: Vector3<f64>,
        /// The plane's unit normal.
        normal: Vector3<f64>,
    },
}

/// Rest data of one face, computed once from the rest positions (directors at 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MidedgeRest {
    /// `Abar`, the rest area, m^2.
    pub area: f64,
    /// `IIbar_i = 2 hbar_i f(alphabar_i)` (m), the rest second fundamental form's edge coefficients.
    pub second_form: Vector3<f64>,
    /// `Q` (N m / m^2 = J/m^2): the energy is `(II - IIbar)^T Q (II - IIbar)`; see [`MidedgeBending`].
    pub weights: Matrix3<f64>,
    /// `s_i`: `+1` if this face is `edges().faces()[e_i][0]`, else `-1`.
    pub signs: [f64; 3],
    /// The kind of each edge.
    pub sides: [MidedgeSide; 3],
}

/// Midedge-director bending: one element per triangle, energy
///
/// ```text
/// E_f = Abar D/2 [ nu tr(M)^2 + (1 - nu) tr(M^2) ],   M = abar^-1 (b - bbar),   D = E h^3 / (12 (1 - nu^2))
/// ```
///
/// (J), the Koiter/Kirchhoff bending energy density of a plate, `D/2 [nu (tr S)^2 + (1 - nu) tr S^2]` with
/// `S` the change of the shape operator (for a flat rest state `D/2 [(2H)^2 - 2 (1 - nu) K]`), evaluated
/// with a discrete second fundamental form `b` that is constant on each face and integrated over the rest
/// area `Abar`. `D` (N m) is [`PlaneStress::bending_modulus`]; equivalently
/// `E_f = Abar h^3/24 [lambda* tr(M)^2 + 2 mu tr(M^2)]` with the plane-stress Lame parameters.
///
/// **The discrete second fundamental form** (Grinspun et al. 2006; Chen, Wang, Vouga et al. 2018). Face
/// `f = (v0, v1, v2)`, counter-clockwise, edge `i` opposite `v_i` (from `v_{i+1}` to `v_{i+2}`), in the
/// edge basis `e1 = x1 - x0`, `e2 = x2 - x0`:
///
/// ```text
/// b = [[II0 + II1, II0], [II0, II0 + II2]],    II_i = 2 h_i f(alpha_i),    alpha_i = theta_i / 2 + s_i phi_i,
/// ```
///
/// with `h_i = 2 A / |e_i|` the current altitude of `v_i` over edge `i`, `theta_i` the signed dihedral angle
/// at edge `i`, `phi_i` the director angle of edge `i` and `s_i = +-1` (below). Derivation: the midedge
/// normal `n_i = n + f(alpha_i) t_i` (for tan; `t_i` the in-plane unit vector perpendicular to edge `i`,
/// pointing away from `v_i`), tilted by `alpha_i` from the face normal `n` towards `t_i`, interpolated
/// linearly between the edge midpoints `m_i`: since `m_1 - m_0 = -e1 / 2` and `m_2 - m_0 = -e2 / 2`,
/// `dn(e_a) = 2 (n_0 - n_a)` and `b(e_a, e_b) = -dn(e_a) . e_b = 2 (n_a - n_0) . e_b` (`a = 1, 2`); then
/// `t_0 . e1 = t_0 . e2 = h_0`, `t_1 . e1 = -h_1`, `t_2 . e2 = -h_2`, `t_1 . e2 = t_2 . e1 = 0` give the
/// matrix above (up to an overall sign that the energy, quadratic in `b - bbar`, does not see; drape's `b` is
/// positive for bending away from the normals, the sign of the dihedral angle). The pure-bending patch
/// test (`tests/midedge_patch.rs`) checks the assignment: a grid rolled onto a cylinder of curvature `k`
/// stores `D/2 k^2` per unit area. `abar`, `bbar` are the same forms of the rest mesh with the directors
/// at 0, so any rest shape is stress free as built; the current first fundamental form is not used (the
/// membrane term carries stretching).
///
/// **Implementation.** `b - bbar` is linear in `d = II - IIbar`, so `E_f = d^T Q d` with the symmetric
/// `Q_kl = Abar D/2 [nu tr(M_k) tr(M_l) + (1 - nu) tr(M_k M_l)]`, `M_k = abar^-1 B_k`,
/// `B_0 = [[1, 1], [1, 1]]`, `B_1 = [[1, 0], [0, 0]]`, `B_2 = [[0, 0], [0, 1]]`, computed once per face
/// ([`MidedgeRest::weights`]); the unit tests compare it with the formula above.
///
/// **Angles and signs.** `theta_i` is [`dihedral_angle`] of the hinge `[x_{i+1}, x_{i+2}, x_i, o_i]`
/// (`o_i` the far vertex of the neighbouring face): positive when the neighbour bends away from the
/// normals (convex seen from the side the normals point to), the same value seen from either face. The
/// director `phi_e` (radians, 0 at rest) rotates edge `e`'s midedge normal about the edge; the face
/// `edges().faces()[e][0]` sees it with `s = +1`, the other with `s = -1`, so a twist that tilts the
/// midedge normal further from one face tilts it closer to the other.
///
/// **Boundaries.** A free boundary edge has `theta_i = 0` and a free director (the natural condition
/// `M = 0` across it, a free or simply supported edge once its vertices are pinned). A *clamped* edge
/// ([`MidedgeBending::with_clamped_edges`]) has `theta_i = 2 beta_i`, `beta_i` the signed angle from the
/// current face normal to the face's *rest* normal (fixed in the world frame) about the current edge
/// direction, `atan2(e . (N x n_rest), |e| N . n_rest)`: the dihedral angle with a mirrored ghost face held
/// at rest. With the director held at 0 (the integrator fixes all three components of a clamped edge's
/// director node) the midedge normal stays the rest normal: the slope is clamped. Only the face's own
/// three vertices enter. Clamping makes the energy depend on the world frame, so
/// [`ElementEnergy::is_internal`] is `false` for a term with clamped edges.
///
/// A *symmetric* edge ([`MidedgeBending::with_boundary_edges`], [`MidedgeSide::Symmetric`]) lies on a
/// symmetry plane fixed in the world frame (unit normal `n`, through the edge's rest position `p0`): the
/// surface continues as its mirror image, so the rotation about the edge is zero. `theta_i` is the
/// dihedral angle with the face's mirror image, [`dihedral_angle`] of the hinge `[x_{i+1}, x_{i+2}, x_i,
/// R(x_i)]`, `R(p) = p - 2 ((p - p0) . n) n` (the same function as an interior edge, the ghost in the far
/// vertex's place), and the director is held at 0 by the integrator (by symmetry the midedge normal is the
/// mean of the face's and its mirror's, in the plane). `R` is affine, so again only the face's own three
/// vertices enter (`o_i` stays `v_i`, unread). The rest data use the same rule, so a rest mesh that is not
/// perpendicular to its plane is stress free too; a symmetric edge also makes `is_internal` `false`.
/// With mirror-symmetric positions the energy of the half equals half the energy of the mirrored whole
/// (tested, `tests/midedge_patch.rs`).
///
/// **Nodes.** The unknowns are *nodes* (`Vector3<f64>` each): nodes `0..n` are the mesh vertices
/// (positions, m), node `n + e` is the director node of mesh edge `e`, whose `.x` is `phi_e` (radians) and
/// whose `.y`, `.z` are never read (their derivatives are exactly zero). [`MidedgeBending::rest_nodes`]
/// builds the rest node vector.
///
/// **Stencil `N = 9`.** Element `f` reads `x = [x0, x1, x2, o0, o1, o2, d0, d1, d2]`
/// ([`ElementEnergy::element_vertices`]): the face's vertices, the far vertex `o_i` across edge `i` (`v_i`
/// itself on a boundary edge, a slot the kernel does not read), and the director nodes of edges
/// `0, 1, 2`. Gradient = minus the force (N on positions, N m = J/rad on directors).
///
/// **Range.** The tan variant returns `+inf` when any `|alpha_i| >= `[`TAN_ALPHA_BOUND`]; every variant
/// returns `+inf` for a non-finite input or a degenerate current face (zero area or edge length), never
/// NaN. The branch is taken on real parts ([`re`]) and never differentiated. `theta_i` lies in `(-pi, pi]`:
/// a fold through `pi` jumps (the tan variant is `+inf` long before).
///
/// **Reduced form** ([`ReducedEnergy<9, 3>`], [`SparseReducedEnergy<9, 3>`]): the energy is a quadratic
/// form in `q = (II_0, II_1, II_2)`, so those are the reduced coordinates: `psi(q) = (q - IIbar)^T Q
/// (q - IIbar)` and AD runs in 3 variables. Each `II_i` depends on 5 nodes (`v_{i+1}, v_{i+2}, v_i, o_i,
/// d_i`), and its closed-form gradient and Hessian ([`MidedgeBending::sparse_reduced_map`]) come from the
/// product rule on `2A`, `1 / |e_i|` and `f(alpha_i)`, with the dihedral angle's closed-form derivatives
/// ([`dihedral_angle_derivatives`]) halved; a clamped edge's `beta` is differentiated by num-dual in the
/// face's 9 coordinates (boundary faces only); a symmetric edge uses the same closed form on the hinge with
/// the ghost `R(x_i)`, whose blocks are chained onto `x_i` through the reflection `I - 2 n n^T`.
///
/// References: H.-Y. Chen, A. Sastry, W. M. van Rees, E. Vouga, "Physical simulation of environmentally
/// induced thin shell deformation", ACM TOG 37(4) 2018 (libshell); E. Grinspun, Y. Gingold, J. Reisman,
/// D. Zorin, "Computing discrete shape operators on general meshes", Eurographics 2006; M. Weischedel, "A
/// discrete geometric view on shear-deformable shell models", 2012.
#[derive(Clone, Debug)]
pub struct MidedgeBending {
    formulation: MidedgeFormulation,
    num_vertices: usize,
    num_edges: usize,
    elements: Vec<[u32; 9]>,
    rest: Vec<MidedgeRest>,
    clamped: Vec<u32>,
    symmetric: Vec<u32>,
}

impl MidedgeBending {
    /// Midedge bending of `mesh` (rest state: its positions, directors 0) with every boundary edge free.
    ///
    /// # Errors
    /// As [`MidedgeBending::with_clamped_edges`].
    pub fn new(
        mesh: &TriMesh,
        material: PlaneStress,
        formulation: MidedgeFormulation,
    ) -> Result<MidedgeBending, EnergyError> {
        Self::with_clamped_edges(mesh, material, formulation, &[])
    }

    /// Midedge bending of `mesh` with the boundary edges `clamped` (ids into `mesh.edges()`, any order,
    /// repeats allowed) clamped: [`MidedgeBending::with_boundary_edges`] with no symmetric edge.
    ///
    /// # Errors
    /// As [`MidedgeBending::with_boundary_edges`].
    pub fn with_clamped_edges(
        mesh: &TriMesh,
        material: PlaneStress,
        formulation: MidedgeFormulation,
        clamped: &[u32],
    ) -> Result<MidedgeBending, EnergyError> {
        Self::with_boundary_edges(mesh, material, formulation, clamped, &[])
    }

    /// Midedge bending of `mesh` with the boundary edges `clamped` clamped and the boundary edges of
    /// `symmetric` on symmetry planes: `(edge, normal)`, `normal` the plane's normal (normalised here), the
    /// plane through the edge's rest position ([`MidedgeSide::Symmetric`]). Edge ids index
    /// `mesh.edges()`, any order; repeats are allowed (a symmetric edge repeated with the same normal up to
    /// scale). See the type's documentation. The integrator must hold the director nodes of both kinds at
    /// 0 ([`MidedgeBending::clamped_edges`], [`MidedgeBending::symmetric_edges`]).
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] if `D` is not finite and `> 0` (a `PlaneStress` not made by
    /// [`PlaneStress::new`]); [`EnergyError::InvalidRest`] naming the edge (`element` is its position in
    /// `clamped`, or in `symmetric` for the symmetric checks) that is not an edge or not a boundary edge;
    /// a symmetric edge whose normal is zero or not finite, that is also clamped, that is given twice with
    /// different normals, or that does not lie in its plane at rest (`|(x_b - x_a) . n| > 1e-9 |x_b -
    /// x_a|`); or the first face whose rest state has no finite energy (a tan rest fold with `|theta| / 2
    /// >= `[`TAN_ALPHA_BOUND`]).
    pub fn with_boundary_edges(
        mesh: &TriMesh,
        material: PlaneStress,
        formulation: MidedgeFormulation,
        clamped: &[u32],
        symmetric: &[(u32, Vector3<f64>)],
    ) -> Result<MidedgeBending, EnergyError> {
        let d = material.bending_modulus();
        if !(d.is_finite() && d > 0.0) {
            return Err(EnergyError::InvalidParameter {
                term: NAME,
                parameter: "bending_modulus",
                value: d,
                allowed: "E h^3 / (12 (1 - nu^2)) finite and > 0: build the material with PlaneStress::new",
            });
        }
        let nu = material.poisson;
        let edges = mesh.edges();
        let n = mesh.num_vertices();
        let mut is_clamped = vec![false; edges.len()];
        for (k, &e) in clamped.iter().enumerate() {
            let why = if e as usize >= edges.len() {
                Some(format!(
                    "clamped edge {e} is not an edge of the mesh (ids 0..{}); give ids into \
                     mesh.edges()",
                    edges.len()
                ))
            } else if edges.is_interior(e as usize) {
                let [a, b] = edges.vertices()[e as usize];
                let [f0, f1] = edges.faces()[e as usize];
                Some(format!(
                    "clamped edge {e} ([{a}, {b}]) is interior (triangles {f0} and {f1}); only boundary \
                     edges can be clamped: remove it from the list"
                ))
            } else {
                None
            };
            if let Some(why) = why {
                return Err(EnergyError::InvalidRest {
                    term: NAME,
                    element: k,
                    why,
                });
            }
            is_clamped[e as usize] = true;
        }
        let x = mesh.positions();
        // The symmetry plane of each edge: (point, unit normal).
        let mut plane: Vec<Option<(Vector3<f64>, Vector3<f64>)>> = vec![None; edges.len()];
        for (k, &(e, raw)) in symmetric.iter().enumerate() {
            let fail = |why: String| EnergyError::InvalidRest {
                term: NAME,
                element: k,
                why,
            };
            if e as usize >= edges.len() {
                return Err(fail(format!(
                    "symmetric edge {e} is not an edge of the mesh (ids 0..{}); give ids into \
                     mesh.edges()",
                    edges.len()
                )));
            }
            let [a, b] = edges.vertices()[e as usize];
            if edges.is_interior(e as usize) {
                let [f0, f1] = edges.faces()[e as usize];
                return Err(fail(format!(
                    "symmetric edge {e} ([{a}, {b}]) is interior (triangles {f0} and {f1}); only \
                     boundary edges can lie on a symmetry plane: remove it from the list"
                )));
            }
            let length = raw.norm();
            if !(length.is_finite() && length > 0.0) {
                return Err(fail(format!(
                    "symmetric edge {e} ([{a}, {b}]) has the plane normal [{}, {}, {}]: it must be \
                     finite and nonzero",
                    raw.x, raw.y, raw.z
                )));
            }
            let normal = raw / length;
            if is_clamped[e as usize] {
                return Err(fail(format!(
                    "symmetric edge {e} ([{a}, {b}]) is also clamped; an edge is either clamped or on \
                     a symmetry plane: remove it from one list"
                )));
            }
            let (xa, xb) = (x[a as usize], x[b as usize]);
            let off = (xb - xa).dot(&normal);
            if off.is_nan() || off.abs() > 1e-9 * (xb - xa).norm() {
                return Err(fail(format!(
                    "symmetric edge {e} ([{a}, {b}]) does not lie in its plane at rest (normal \
                     [{:.6}, {:.6}, {:.6}]; (x_b - x_a) . n = {off:e} m, length {:e} m); give a \
                     normal perpendicular to the edge",
                    normal.x,
                    normal.y,
                    normal.z,
                    (xb - xa).norm()
                )));
            }
            if let Some((_, previous)) = plane[e as usize]
                && (previous - normal).norm() > 1e-12
            {
                return Err(fail(format!(
                    "symmetric edge {e} ([{a}, {b}]) is given twice with different normals \
                     ([{:.6}, {:.6}, {:.6}] and [{:.6}, {:.6}, {:.6}])",
                    previous.x, previous.y, previous.z, normal.x, normal.y, normal.z
                )));
            }
            plane[e as usize] = Some((xa, normal));
        }
        let mut term = MidedgeBending {
            formulation,
            num_vertices: n,
            num_edges: edges.len(),
            elements: Vec::with_capacity(mesh.num_triangles()),
            rest: Vec::with_capacity(mesh.num_triangles()),
            clamped: (0..edges.len() as u32)
                .filter(|&e| is_clamped[e as usize])
                .collect(),
            symmetric: (0..edges.len() as u32)
                .filter(|&e| plane[e as usize].is_some())
                .collect(),
        };
        for (f, tri) in mesh.triangles().iter().enumerate() {
            let mut vertices = [0u32; 9];
            let mut signs = [0.0; 3];
            let mut sides = [MidedgeSide::Free; 3];
            let xf = tri.map(|v| x[v as usize]);
            let big_n = (xf[1] - xf[0]).cross(&(xf[2] - xf[0]));
            for i in 0..3 {
                // Edge i runs v_{i+1} -> v_{i+2}: triangle_edges' side i + 1.
                let e = edges.triangle_edges()[f][(i + 1) % 3];
                let [f0, f1] = edges.faces()[e as usize];
                let (sign, other) = if f0 == f as u32 {
                    (1.0, f1)
                } else {
                    (-1.0, f0)
                };
                vertices[i] = tri[i];
                vertices[6 + i] = (n + e as usize) as u32;
                signs[i] = sign;
                if other == NO_FACE {
                    vertices[3 + i] = tri[i];
                    if is_clamped[e as usize] {
                        sides[i] = MidedgeSide::Clamped {
                            rest_normal: big_n.normalize(),
                        };
                    } else if let Some((point, normal)) = plane[e as usize] {
                        sides[i] = MidedgeSide::Symmetric { point, normal };
                    }
                } else {
                    let (p, q) = (tri[(i + 1) % 3], tri[(i + 2) % 3]);
                    vertices[3 + i] = *mesh.triangles()[other as usize]
                        .iter()
                        .find(|&&v| v != p && v != q)
                        .expect("a validated triangle has three distinct vertices");
                    sides[i] = MidedgeSide::Interior;
                }
            }
            term.elements.push(vertices);
            // Rest data: the same functions the kernel evaluates, at the rest nodes.
            term.rest.push(MidedgeRest {
                area: 0.0,
                second_form: Vector3::zeros(),
                weights: Matrix3::zeros(),
                signs,
                sides,
            });
            let x9 = vertices.map(|v| {
                if (v as usize) < n {
                    x[v as usize]
                } else {
                    Vector3::zeros()
                }
            });
            let q = term.edge_quantities::<f64>(f, &x9);
            let ii = second_form(formulation, &q);
            let e1 = xf[1] - xf[0];
            let e2 = xf[2] - xf[0];
            let abar = Matrix2::new(e1.dot(&e1), e1.dot(&e2), e1.dot(&e2), e2.dot(&e2));
            let area = big_n.norm() / 2.0;
            let weights = abar
                .try_inverse()
                .map(|inv| energy_weights(&inv, area, d, nu))
                .unwrap_or(Matrix3::repeat(f64::NAN));
            let finite_rest = ii.iter().all(|c| c.is_finite())
                && weights.iter().all(|c| c.is_finite())
                && formulation
                    .alpha_bound()
                    .is_none_or(|b| (0..3).all(|i| q[i].abs() < b));
            if !finite_rest {
                return Err(EnergyError::InvalidRest {
                    term: NAME,
                    element: f,
                    why: format!(
                        "triangle {f} {tri:?} has no finite rest second fundamental form (half \
                         dihedral angles {:.3}, {:.3}, {:.3} rad; area {area:e}); the {} variant needs \
                         |theta| / 2 < {TAN_ALPHA_BOUND:.4} at rest: use the sin or angle variant, or \
                         unfold the rest mesh",
                        q[0],
                        q[1],
                        q[2],
                        formulation.as_str()
                    ),
                });
            }
            let rest = term.rest.last_mut().expect("just pushed");
            rest.area = area;
            rest.second_form = ii;
            rest.weights = weights;
        }
        Ok(term)
    }

    /// The variant.
    pub fn formulation(&self) -> MidedgeFormulation {
        self.formulation
    }

    /// The number of mesh vertices `n` (nodes `0..n`).
    pub fn num_vertices(&self) -> usize {
        self.num_vertices
    }

    /// The number of nodes: `n` vertices plus one director node per mesh edge.
    pub fn num_nodes(&self) -> usize {
        self.num_vertices + self.num_edges
    }

    /// The node whose `.x` is the director angle of mesh edge `e`: `n + e`.
    ///
    /// # Panics
    /// If `e` is not an edge of the mesh.
    pub fn director_node(&self, e: usize) -> u32 {
        assert!(
            e < self.num_edges,
            "{NAME}: edge {e} is not an edge of the mesh (ids 0..{})",
            self.num_edges
        );
        (self.num_vertices + e) as u32
    }

    /// The node vector of the rest state: `rest` (the vertices' positions) followed by one zero
    /// director node per edge.
    ///
    /// # Panics
    /// Unless `rest.len() == num_vertices()`.
    pub fn rest_nodes(&self, rest: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        assert_eq!(
            rest.len(),
            self.num_vertices,
            "{NAME}: rest_nodes takes the {} vertex positions",
            self.num_vertices
        );
        let mut nodes = Vec::with_capacity(self.num_nodes());
        nodes.extend_from_slice(rest);
        nodes.resize(self.num_nodes(), Vector3::zeros());
        nodes
    }

    /// The clamped edges, ascending, without repeats. The integrator must hold their director nodes at 0.
    pub fn clamped_edges(&self) -> &[u32] {
        &self.clamped
    }

    /// The edges on symmetry planes, ascending, without repeats. The integrator must hold their director
    /// nodes at 0.
    pub fn symmetric_edges(&self) -> &[u32] {
        &self.symmetric
    }

    /// Rest data of every face.
    pub fn rest(&self) -> &[MidedgeRest] {
        &self.rest
    }

    /// The signed angle `theta_i` of face `f`'s edge `i` at the local positions `x`.
    #[inline]
    fn edge_angle<T: Scalar>(&self, f: usize, i: usize, x: &[Vector3<T>; 9]) -> T {
        let (p, q, w) = (x[(i + 1) % 3], x[(i + 2) % 3], x[i]);
        match self.rest[f].sides[i] {
            MidedgeSide::Interior => dihedral_angle(&[p, q, w, x[3 + i]]),
            MidedgeSide::Free => constant(0.0),
            MidedgeSide::Clamped { rest_normal } => clamp_angle(&p, &q, &w, &rest_normal) * 2.0,
            MidedgeSide::Symmetric { point, normal } => {
                dihedral_angle(&[p, q, w, mirror_point(&w, &point, &normal)])
            }
        }
    }
}

/// `R(w) = w - 2 ((w - point) . normal) normal`: the mirror image of `w` through the plane through `point`
/// with unit normal `normal`.
#[inline]
pub fn mirror_point<T: Scalar>(
    w: &Vector3<T>,
    point: &Vector3<f64>,
    normal: &Vector3<f64>,
) -> Vector3<T> {
    let lift = |v: &Vector3<f64>| Vector3::new(constant::<T>(v.x), constant(v.y), constant(v.z));
    let (point, normal) = (lift(point), lift(normal));
    let height = (w - point).dot(&normal);
    w - normal * (height * 2.0)
}

/// `Q_kl = Abar D/2 [nu tr(M_k) tr(M_l) + (1 - nu) tr(M_k M_l)]`, `M_k = abar^-1 B_k`.
fn energy_weights(abar_inv: &Matrix2<f64>, area: f64, d: f64, nu: f64) -> Matrix3<f64> {
    let basis = [
        Matrix2::new(1.0, 1.0, 1.0, 1.0),
        Matrix2::new(1.0, 0.0, 0.0, 0.0),
        Matrix2::new(0.0, 0.0, 0.0, 1.0),
    ]
    .map(|b| abar_inv * b);
    Matrix3::from_fn(|k, l| {
        area * d / 2.0
            * (nu * basis[k].trace() * basis[l].trace()
                + (1.0 - nu) * (basis[k] * basis[l]).trace())
    })
}

/// `II_i = 2 (2A / |e_i|) f(alpha_i)` from `q = (alpha_0..2, 2A, |e_0..2|)`.
#[inline]
fn second_form<T: Scalar>(formulation: MidedgeFormulation, q: &SVector<T, 7>) -> Vector3<T> {
    Vector3::from_fn(|i, _| q[3] / q[4 + i] * formulation.apply(q[i]) * 2.0)
}

/// `beta = atan2(e . (N x r), |e| N . r)`: the signed angle from the normal `N = (q - p) x (w - p)` of the
/// face `(p, q, w)` to the fixed unit vector `r`, about `e = q - p` (the dihedral angle of the face with a
/// ghost whose normal is `r`). NaN for a degenerate face.
pub fn clamp_angle<T: Scalar>(
    p: &Vector3<T>,
    q: &Vector3<T>,
    w: &Vector3<T>,
    r: &Vector3<f64>,
) -> T {
    let e = q - p;
    let big_n = e.cross(&(w - p));
    let ee = e.dot(&e);
    if !(re(ee) > 0.0 && re(big_n.dot(&big_n)) > 0.0) {
        return constant(f64::NAN);
    }
    let r = Vector3::new(constant::<T>(r.x), constant(r.y), constant(r.z));
    atan2_smooth(
        e.dot(&big_n.cross(&r)),
        big_n.dot(&r) * ComplexField::sqrt(ee),
    )
}

impl ElementEnergy<9> for MidedgeBending {
    fn name(&self) -> &'static str {
        NAME
    }

    fn num_elements(&self) -> usize {
        self.elements.len()
    }

    fn element_vertices(&self, f: usize) -> [u32; 9] {
        self.elements[f]
    }

    /// `reduced_energy(reduced_coordinates(x))`: `(II - IIbar)^T Q (II - IIbar)`, `+inf` where undefined.
    fn element_energy<T: Scalar>(&self, f: usize, x: &[Vector3<T>; 9]) -> T {
        <Self as ReducedEnergy<9, 3>>::reduced_energy(
            self,
            f,
            &<Self as ReducedEnergy<9, 3>>::reduced_coordinates(self, f, x),
        )
    }

    /// A clamped edge's rest normal and a symmetry plane are fixed in the world frame: rotating the sheet
    /// changes the energy.
    /// The director slots 6, 7, 8: a director node's one unknown is its `.x`.
    fn scalar_slots(&self) -> u32 {
        0b111 << 6
    }

    fn is_internal(&self) -> bool {
        self.clamped.is_empty() && self.symmetric.is_empty()
    }
}

impl MidedgeBending {
    /// `(alpha_0, alpha_1, alpha_2, 2A, |e_0|, |e_1|, |e_2|)` at the local nodes `x`: the quantities the
    /// second fundamental form is built from, `alpha_i = theta_i / 2 + s_i phi_i`.
    #[inline]
    fn edge_quantities<T: Scalar>(&self, f: usize, x: &[Vector3<T>; 9]) -> SVector<T, 7> {
        let signs = self.rest[f].signs;
        let big_n = (x[1] - x[0]).cross(&(x[2] - x[0]));
        let mut q = SVector::<T, 7>::zeros();
        for i in 0..3 {
            q[i] = self.edge_angle(f, i, x) * 0.5 + x[6 + i].x * signs[i];
            q[4 + i] = (x[(i + 2) % 3] - x[(i + 1) % 3]).norm();
        }
        q[3] = big_n.norm();
        q
    }

    /// Whether the quantities of [`MidedgeBending::edge_quantities`] (real parts) admit an energy: finite,
    /// positive area and edge lengths, `|alpha_i|` below the formulation's bound.
    #[inline]
    fn valid(&self, alpha: [f64; 3], twice_area: f64, lengths: [f64; 3]) -> bool {
        let bound = self.formulation.alpha_bound().unwrap_or(f64::INFINITY);
        alpha.iter().all(|a| a.is_finite() && a.abs() < bound)
            && twice_area.is_finite()
            && twice_area > 0.0
            && lengths.iter().all(|l| l.is_finite() && *l > 0.0)
    }
}

impl ReducedEnergy<9, 3> for MidedgeBending {
    /// `q = (II_0, II_1, II_2)`, `II_i = 2 h_i f(alpha_i)` (m), `h_i = 2A / |e_i|`: the discrete second
    /// fundamental form's edge coefficients. NaN (every entry) where the configuration has no energy (a
    /// degenerate face, a non-finite input, `|alpha_i|` at or beyond the tan bound).
    fn reduced_coordinates<T: Scalar>(&self, f: usize, x: &[Vector3<T>; 9]) -> SVector<T, 3> {
        let e = self.edge_quantities(f, x);
        if !self.valid(
            [re(e[0]), re(e[1]), re(e[2])],
            re(e[3]),
            [re(e[4]), re(e[5]), re(e[6])],
        ) {
            return SVector::repeat(constant(f64::NAN));
        }
        second_form(self.formulation, &e)
    }

    /// `psi(q) = (q - IIbar)^T Q (q - IIbar)` (J); `+inf` (a constant) for a non-finite `q`.
    fn reduced_energy<T: Scalar>(&self, f: usize, q: &SVector<T, 3>) -> T {
        if !q.iter().all(|c| re(*c).is_finite()) {
            return constant(f64::INFINITY);
        }
        let rest = &self.rest[f];
        let d: [T; 3] = std::array::from_fn(|i| q[i] - rest.second_form[i]);
        let w = &rest.weights;
        let energy = d[0]
            * (d[0] * w[(0, 0)] + d[1] * (2.0 * w[(0, 1)]) + d[2] * (2.0 * w[(0, 2)]))
            + d[1] * (d[1] * w[(1, 1)] + d[2] * (2.0 * w[(1, 2)]))
            + d[2] * d[2] * w[(2, 2)];
        if re(energy).is_finite() {
            energy
        } else {
            constant(f64::INFINITY)
        }
    }

    /// The dense form of [`SparseReducedEnergy::sparse_reduced_map`] (one definition).
    fn reduced_map(&self, f: usize, x: &[Vector3<f64>; 9]) -> ReducedMap<9, 3> {
        self.sparse_reduced_map(f, x).to_dense()
    }
}

/// `theta_i` of edge `i` with its closed-form gradient and Hessian on the 4 local slots
/// `[v_{i+1}, v_{i+2}, v_i, o_i]` (derivatives of the full angle, not of `alpha_i = theta_i / 2 + s_i phi_i`;
/// of the Hessian only the blocks `[a][b]`, `a <= b`, are meaningful).
/// A free edge has `theta_i = 0` and no derivatives (`curved` false, the arrays unread).
struct EdgeAngle {
    theta: f64,
    gradient: [Vector3<f64>; 4],
    hessian: HingeHessian,
    /// Whether `theta_i` reads `o_i` (an interior edge).
    far: bool,
    /// Whether `theta_i` depends on positions at all (every side but a free edge).
    curved: bool,
}

impl EdgeAngle {
    fn new() -> EdgeAngle {
        EdgeAngle {
            theta: 0.0,
            gradient: [Vector3::zeros(); 4],
            hessian: [[Matrix3::zeros(); 4]; 4],
            far: false,
            curved: false,
        }
    }
}

/// The face's own factors of `II_i = 2 (2A) (1 / |e_i|) f(alpha_i)`: `2A = |N|` and the edge lengths
/// with their derivatives.
struct FaceFactors {
    /// `2A = |N|`, `N = (x1 - x0) x (x2 - x0)`.
    twice_area: f64,
    /// `|e_j|`.
    lengths: [f64; 3],
    /// `E_j = x_{j+2} - x_{j+1}`.
    opposite: [Vector3<f64>; 3],
    /// `grad_j 2A`, `j` the face's local vertices.
    area_gradient: [Vector3<f64>; 3],
    /// `d^2 2A / dx_j dx_k`.
    area_hessian: [[Matrix3<f64>; 3]; 3],
}

impl MidedgeBending {
    /// `2A`, the edge lengths and the closed-form derivatives of `2A` (its Hessian only if `HESS`, else
    /// zero), or `None` for a degenerate or non-finite face.
    #[inline]
    fn face_factors<const HESS: bool>(x: &[Vector3<f64>; 9]) -> Option<FaceFactors> {
        let opposite: [Vector3<f64>; 3] = std::array::from_fn(|j| x[(j + 2) % 3] - x[(j + 1) % 3]);
        let lengths = opposite.map(|e| e.norm());
        let big_n = (x[1] - x[0]).cross(&(x[2] - x[0]));
        let twice_area = big_n.norm();
        if !(twice_area.is_finite()
            && twice_area > 0.0
            && lengths.iter().all(|l| l.is_finite() && *l > 0.0))
        {
            return None;
        }
        let n = big_n / twice_area;
        let area_gradient: [Vector3<f64>; 3] = std::array::from_fn(|j| n.cross(&opposite[j]));
        let mut area_hessian = [[Matrix3::zeros(); 3]; 3];
        if HESS {
            let proj = Matrix3::identity() - n * n.transpose();
            let cross: [Matrix3<f64>; 3] = opposite.map(|e| e.cross_matrix());
            let n_cross = n.cross_matrix();
            for j in 0..3 {
                let left = cross[j] * proj / twice_area;
                for k in j..3 {
                    let mut block = -(left * cross[k]);
                    if k == (j + 2) % 3 {
                        block += n_cross;
                    } else if k == (j + 1) % 3 {
                        block -= n_cross;
                    }
                    area_hessian[j][k] = block;
                    area_hessian[k][j] = block.transpose();
                }
            }
        }
        Some(FaceFactors {
            twice_area,
            lengths,
            opposite,
            area_gradient,
            area_hessian,
        })
    }

    /// `theta_i` of face `f` at `x` with its derivatives, written into `angle` (an interior edge's
    /// Hessian only if `HESS`); `false` where it is undefined (a degenerate neighbour, a non-finite input).
    #[inline]
    fn edge_angle_derivatives<const HESS: bool>(
        &self,
        f: usize,
        i: usize,
        x: &[Vector3<f64>; 9],
        angle: &mut EdgeAngle,
    ) -> bool {
        let face = [(i + 1) % 3, (i + 2) % 3, i];
        angle.far = false;
        angle.curved = true;
        match self.rest[f].sides[i] {
            MidedgeSide::Interior => {
                let hinge = [x[face[0]], x[face[1]], x[face[2]], x[3 + i]];
                angle.theta = if HESS {
                    // Only the blocks a <= b are read (see `EdgeAngle`).
                    dihedral_angle_derivatives_upper_into(
                        &hinge,
                        &mut angle.gradient,
                        &mut angle.hessian,
                    )
                } else {
                    let (theta, gradient) = dihedral_angle_gradient(&hinge);
                    angle.gradient = gradient;
                    theta
                };
                angle.far = true;
            }
            MidedgeSide::Free => {
                angle.theta = 0.0;
                angle.curved = false;
            }
            MidedgeSide::Clamped { rest_normal } => {
                let y = SVector::<f64, 9>::from_fn(|k, _| x[face[k / 3]][k % 3]);
                let (beta, g, h) = hessian(
                    |y: SVector<Dual2SVec64<9>, 9>| {
                        let p = |a: usize| Vector3::new(y[3 * a], y[3 * a + 1], y[3 * a + 2]);
                        clamp_angle(&p(0), &p(1), &p(2), &rest_normal)
                    },
                    &y,
                );
                // theta = 2 beta.
                angle.theta = 2.0 * beta;
                for a in 0..3 {
                    angle.gradient[a] = Vector3::new(g[3 * a], g[3 * a + 1], g[3 * a + 2]) * 2.0;
                    for b in 0..3 {
                        angle.hessian[a][b] = h.fixed_view::<3, 3>(3 * a, 3 * b) * 2.0;
                    }
                }
            }
            MidedgeSide::Symmetric { point, normal } => {
                // theta of the hinge [p, q, w, R(w)], R affine with Jacobian M = I - 2 n n^T
                // (symmetric): the ghost's gradient and Hessian blocks chain onto w's.
                let w = x[face[2]];
                let hinge = [x[face[0]], x[face[1]], w, mirror_point(&w, &point, &normal)];
                let (theta, g, h) = dihedral_angle_derivatives(&hinge);
                let m = Matrix3::identity() - normal * normal.transpose() * 2.0;
                // d R(w) / d slot a: M on w (slot 2), zero on p, q.
                let jacobian = |a: usize| if a == 2 { m } else { Matrix3::zeros() };
                angle.theta = theta;
                for a in 0..3 {
                    let ja = jacobian(a);
                    angle.gradient[a] = g[a] + ja * g[3];
                    for b in 0..3 {
                        let jb = jacobian(b);
                        angle.hessian[a][b] =
                            h[a][b] + h[a][3] * jb + ja * h[3][b] + ja * h[3][3] * jb;
                    }
                }
            }
        }
        angle.theta.is_finite()
    }

    /// `alpha_i = theta_i / 2 + s_i phi_i`, or `None` where it is non-finite or at or beyond the
    /// formulation's bound.
    #[inline]
    fn checked_alpha(&self, f: usize, i: usize, theta: f64, x: &[Vector3<f64>; 9]) -> Option<f64> {
        let alpha = 0.5 * theta + self.rest[f].signs[i] * x[6 + i].x;
        let bound = self.formulation.alpha_bound().unwrap_or(f64::INFINITY);
        (alpha.is_finite() && alpha.abs() < bound).then_some(alpha)
    }
}

impl SparseReducedEnergy<9, 3> for MidedgeBending {
    /// `II_i = 2 u v w` with `u = 2A`, `v = 1 / |e_i|`, `w = f(alpha_i)`, differentiated by the product
    /// rule on the 5 nodes `[v_{i+1}, v_{i+2}, v_i, o_i, d_i]` (the far vertex `o_i` only on an interior
    /// edge), from the closed forms of its factors:
    ///
    /// * `alpha_i = theta_i / 2 + s_i phi_i` (interior edge): [`dihedral_angle_derivatives`] of the hinge
    ///   `[x_{i+1}, x_{i+2}, x_i, o_i]`, plus `s_i` on the director's `.x`; clamped edge: num-dual of
    ///   [`clamp_angle`] on the face's 3 vertices (boundary faces only), plus the director; symmetric edge:
    ///   the hinge `[x_{i+1}, x_{i+2}, x_i, R(x_i)]`'s closed form with the ghost's blocks chained onto
    ///   `x_i` by `M = I - 2 n n^T` (`g_w + M g_R`, `H_ww + H_wR M + M H_Rw + M H_RR M`), plus the director;
    ///   free edge: the director only;
    /// * `2A = |N|`, `N = (x1 - x0) x (x2 - x0)`: `grad_j |N| = n x E_j` (`E_j = x_{j+2} - x_{j+1}`, the
    ///   edge opposite `v_j`) and `d^2 |N| / dx_j dx_k = -[E_j]x (I - n n^T) [E_k]x / |N| + [n]x (delta_{k,
    ///   j+2} - delta_{k, j+1})` (`[a]x` the cross-product matrix);
    /// * `1 / |e_i|`, `e_i = x_{i+2} - x_{i+1}`, `t_i = e_i / |e_i|`: gradient `-+t_i / |e_i|^2`, Hessian
    ///   `(3 t t^T - I) / |e_i|^3` on the diagonal blocks and its negative off them.
    ///
    /// With `h = u v`, `g_a = grad alpha` (slot `a`) and `(f, f', f'')` at `alpha_i`:
    ///
    /// ```text
    /// grad II = 2 (f grad h + h f' g),
    /// Hess II = 2 f Hess h + 2 h f' Hess alpha + g r^T + k g^T,    r = 2 h f'' g + 2 f' grad h,  k = 2 f' grad h,
    /// ```
    ///
    /// where `Hess alpha = Hess theta / 2` has no director rows (alpha is affine in `phi_i`) and the
    /// director's gradient is `s_i` on `.x` only, so its blocks are one column (`s_i r_a e_x^T`) and the
    /// scalar `2 h f'' s_i^2`. Each angle is computed once (its value comes with its derivatives).
    ///
    /// Tested against second-order AD of [`ReducedEnergy::reduced_coordinates`].
    fn sparse_reduced_map(&self, f: usize, x: &[Vector3<f64>; 9]) -> SparseReducedMap<3> {
        self.sparse_map::<true>(f, x)
    }

    /// [`SparseReducedEnergy::sparse_reduced_map`] without the Hessian blocks (the same `q` and
    /// gradients, bit for bit; each interior angle by [`dihedral_angle_gradient`]).
    fn sparse_reduced_jacobian(&self, f: usize, x: &[Vector3<f64>; 9]) -> SparseReducedMap<3> {
        self.sparse_map::<false>(f, x)
    }

    /// The same chain rule as the map, fused with it (see [`MidedgeBending::fused_face`]).
    #[inline]
    fn fused_element_into<P>(
        &self,
        f: usize,
        x: &[Vector3<f64>; 9],
        psi: P,
        out: &mut ElementDerivatives<9>,
    ) -> bool
    where
        P: FnOnce(&SVector<f64, 3>) -> (f64, SVector<f64, 3>, Matrix3<f64>),
    {
        self.fused_face(f, x, psi, out);
        true
    }
}

impl MidedgeBending {
    /// The sparse map, with its Hessian blocks if `HESS` (see [`SparseReducedEnergy::sparse_reduced_map`]).
    #[inline]
    fn sparse_map<const HESS: bool>(&self, f: usize, x: &[Vector3<f64>; 9]) -> SparseReducedMap<3> {
        let mut map = SparseReducedMap::invalid();
        if !self.fill_sparse_map::<HESS>(f, x, &mut map) {
            map.invalidate();
        }
        map
    }

    /// The body of [`MidedgeBending::sparse_map`], in place (the map is 3.5 KB: returned once, never
    /// moved); `false` where the configuration has no energy (`map` then partly written).
    #[inline]
    fn fill_sparse_map<const HESS: bool>(
        &self,
        f: usize,
        x: &[Vector3<f64>; 9],
        map: &mut SparseReducedMap<3>,
    ) -> bool {
        let Some(face) = Self::face_factors::<HESS>(x) else {
            return false;
        };
        let mut angle = EdgeAngle::new();
        for (i, &s_dir) in self.rest[f].signs.iter().enumerate() {
            if !self.edge_angle_derivatives::<HESS>(f, i, x, &mut angle) {
                return false;
            }
            let Some(alpha) = self.checked_alpha(f, i, angle.theta, x) else {
                return false;
            };
            let p = EdgeProduct::new(
                &face,
                &angle,
                i,
                self.formulation.derivatives(alpha),
                s_dir,
                1.0,
            );
            map.q[i] = p.value;
            let c = &mut map.coordinates[i];
            let nv = p.nv;
            for a in 0..=nv {
                c.slots[a] = p.node(a) as u8;
                c.gradient[a] = p.jacobian[a];
            }
            if HESS {
                for a in 0..nv {
                    for b in a..nv {
                        c.set_hessian(a, b, p.block(a, b, &angle, Some(&face)));
                    }
                    let mut column = Matrix3::zeros();
                    column.set_column(0, &p.director_column(a));
                    c.set_hessian(a, nv, column);
                }
                let mut dd = Matrix3::zeros();
                dd[(0, 0)] = p.director_director;
                c.set_hessian(nv, nv, dd);
            }
            c.len = nv + 1;
        }
        true
    }
}

impl MidedgeBending {
    /// Value, gradient and Hessian of face `f` by the chain rule of [`SparseReducedEnergy::sparse_reduced_map`]
    /// without storing the map: the three angles (with their derivatives) and `q` first, then
    /// `(psi, G, H_q) = psi(q)`, then each coordinate's `G_i Hess II_i` added straight into `out`, its
    /// scale folded into the vectors and scalars of the product rule before any block is formed:
    ///
    /// ```text
    /// Hess psi = J^T H_q J + sum_i G_i Hess II_i,
    /// G_i Hess II_i = g (G_i r)^T + (G_i k) g^T + 2 G_i f Hess h + G_i h f' Hess theta,
    /// ```
    ///
    /// and the `v Hess(2A)` part of the three `Hess h` (the face's area Hessian, shared by its edges)
    /// added once, scaled by `sum_i 2 G_i f_i / |e_i|`. Where the configuration has no energy `out` gets
    /// `psi(NaN)` (`+inf`) and zero derivatives, as the map path gives.
    #[inline]
    fn fused_face<P>(
        &self,
        f: usize,
        x: &[Vector3<f64>; 9],
        psi: P,
        out: &mut ElementDerivatives<9>,
    ) where
        P: FnOnce(&SVector<f64, 3>) -> (f64, SVector<f64, 3>, Matrix3<f64>),
    {
        out.gradient = [Vector3::zeros(); 9];
        out.hessian = [[Matrix3::zeros(); 9]; 9];
        let mut angles: [EdgeAngle; 3] = std::array::from_fn(|_| EdgeAngle::new());
        let mut alphas = [0.0; 3];
        let face = Self::face_factors::<true>(x);
        let valid = face.as_ref().is_some_and(|_| {
            (0..3).all(|i| {
                self.edge_angle_derivatives::<true>(f, i, x, &mut angles[i])
                    && self
                        .checked_alpha(f, i, angles[i].theta, x)
                        .map(|a| alphas[i] = a)
                        .is_some()
            })
        });
        let Some(face) = face.filter(|_| valid) else {
            out.value = psi(&SVector::repeat(f64::NAN)).0;
            return;
        };
        let fs: [(f64, f64, f64); 3] = alphas.map(|a| self.formulation.derivatives(a));
        // as EdgeProduct::new forms II_i, bit for bit
        let q = SVector::<f64, 3>::from_fn(|i, _| {
            2.0 * (face.twice_area * (1.0 / face.lengths[i])) * fs[i].0
        });
        let (value, gq, hq) = psi(&q);
        out.value = value;
        // each coordinate's gradient on its slots (nodes), for J^T H_q J
        let mut jac = [[Vector3::zeros(); 5]; 3];
        let mut slots = [[0u8; 5]; 3];
        let mut lens = [0usize; 3];
        let mut area_coef = 0.0;
        let h = &mut out.hessian;
        for i in 0..3 {
            let angle = &angles[i];
            let p = EdgeProduct::new(&face, angle, i, fs[i], self.rest[f].signs[i], gq[i]);
            area_coef += p.area_coefficient();
            let nv = p.nv;
            for a in 0..=nv {
                slots[i][a] = p.node(a) as u8;
                jac[i][a] = p.jacobian[a];
            }
            lens[i] = nv + 1;
            for a in 0..nv {
                for b in a..nv {
                    // the v Hess(2A) part is added once for the three edges, below
                    let block = p.block(a, b, angle, None);
                    let (na, nb) = (p.node(a), p.node(b));
                    if na <= nb {
                        h[na][nb] += block;
                    } else {
                        h[nb][na] += block.transpose();
                    }
                }
                // the director's column: its node (6 + i) follows every vertex
                let mut target = h[p.node(a)][6 + i].column_mut(0);
                target += p.director_column(a);
            }
            h[6 + i][6 + i][(0, 0)] += p.director_director;
        }
        #[allow(clippy::needless_range_loop)] // two 3 x 3 block arrays indexed alike
        for j in 0..3 {
            for k in j..3 {
                h[j][k] += face.area_hessian[j][k] * area_coef;
            }
        }
        // the gradient J^T G and J^T H_q J
        for k in 0..3 {
            for s in 0..lens[k] {
                out.gradient[slots[k][s] as usize] += jac[k][s] * gq[k];
            }
        }
        add_sparse_gauss_newton(
            std::array::from_fn(|k| (&slots[k][..lens[k]], &jac[k][..lens[k]])),
            &hq,
            h,
        );
        mirror_upper(h);
    }
}

/// One edge's product rule for `II_i = 2 h f(alpha_i)`, `h = 2A / |e_i|` (see
/// [`SparseReducedEnergy::sparse_reduced_map`] for the formulas), on the local slots
/// `[v_{i+1}, v_{i+2}, v_i, o_i]` (the far vertex only on an interior edge, `nv` of them) and the director
/// (slot `nv`), with every Hessian term scaled by `scale`: 1 for the map, `G_i = d psi / d II_i` for the
/// fused face, which so folds `G_i` into a few vectors and scalars before any block is formed. The one
/// place both paths take `II_i`'s derivatives from.
struct EdgeProduct {
    /// `II_i`.
    value: f64,
    /// Local vertex slots 0..3 as the face's vertices.
    local: [usize; 3],
    /// The element node of each slot: the vertex slots, the far vertex `3 + i` on an interior edge, the
    /// director `6 + i` at slot `nv`.
    nodes: [usize; 5],
    /// Position slots: 4 on an interior edge, else 3.
    nv: usize,
    /// `grad II_i` on the slots `0..=nv` (unscaled).
    jacobian: [Vector3<f64>; 5],
    /// `grad alpha_i` (zero for a free edge).
    g: [Vector3<f64>; 4],
    /// `scale k`, `k = 2 f' grad h`.
    k: [Vector3<f64>; 3],
    /// `scale r`, `r = 2 h f'' g + k`.
    r: [Vector3<f64>; 4],
    /// `grad 2A` on the three vertex slots.
    gu: [Vector3<f64>; 3],
    /// `scale 2 f grad(1 / |e_i|)` (on slot 0; its negative on slot 1).
    gv: Vector3<f64>,
    /// `scale 2 f 2A Hess(1 / |e_i|)` (slots 0, 1, with sign).
    hv: Matrix3<f64>,
    /// `scale 2 f`: the factor of `Hess h`.
    c_h: f64,
    /// `1 / |e_i|`.
    v: f64,
    /// `scale h f'`: the factor of `Hess theta` (`Hess alpha = Hess theta / 2`).
    c_alpha: f64,
    /// `scale s_i`: the director's sign, scaled.
    s: f64,
    /// `scale 2 h f'' s_i^2`: the director-director entry.
    director_director: f64,
}

impl EdgeProduct {
    /// The product rule of edge `i` of a face with `face`'s factors, its angle's derivatives, `(f, f',
    /// f'')` at `alpha_i` and the director's sign `s_dir`, scaled by `scale`.
    #[inline]
    fn new(
        face: &FaceFactors,
        angle: &EdgeAngle,
        i: usize,
        (f0, f1, f2): (f64, f64, f64),
        s_dir: f64,
        scale: f64,
    ) -> EdgeProduct {
        let local = [(i + 1) % 3, (i + 2) % 3, i];
        // h = u v, u = 2A, v = 1 / |e_i|, on slots 0..3 (v on 0, 1 only)
        let u = face.twice_area;
        let v = 1.0 / face.lengths[i];
        let t = face.opposite[i] * v;
        let gv = t * (v * v);
        let gu = local.map(|j| face.area_gradient[j]);
        let h = u * v;
        let gh = [gu[0] * v + gv * u, gu[1] * v - gv * u, gu[2] * v];
        let g: [Vector3<f64>; 4] = std::array::from_fn(|a| {
            if angle.curved {
                angle.gradient[a] * 0.5
            } else {
                Vector3::zeros()
            }
        });
        let nv = if angle.far { 4 } else { 3 };
        let mut jacobian = [Vector3::zeros(); 5];
        for a in 0..nv {
            jacobian[a] = g[a] * (2.0 * h * f1)
                + if a < 3 {
                    gh[a] * (2.0 * f0)
                } else {
                    Vector3::zeros()
                };
        }
        // the director: d alpha / d phi = s_i on `.x`
        jacobian[nv] = Vector3::new(2.0 * h * f1 * s_dir, 0.0, 0.0);
        let k: [Vector3<f64>; 3] = gh.map(|gh| gh * (2.0 * f1 * scale));
        let r: [Vector3<f64>; 4] = std::array::from_fn(|a| {
            let r = g[a] * (2.0 * h * f2 * scale);
            if a < 3 { r + k[a] } else { r }
        });
        let c_h = 2.0 * f0 * scale;
        let mut nodes = [local[0], local[1], local[2], 3 + i, 6 + i];
        nodes[nv] = 6 + i;
        EdgeProduct {
            value: 2.0 * h * f0,
            local,
            nodes,
            nv,
            jacobian,
            g,
            k,
            r,
            gu,
            gv: gv * c_h,
            hv: (t * t.transpose() * 3.0 - Matrix3::identity()) * (v * v * v * u * c_h),
            c_h,
            v,
            c_alpha: h * f1 * scale,
            s: s_dir,
            director_director: 2.0 * h * f2 * s_dir * s_dir * scale,
        }
    }

    /// The element node of slot `a` (`0..=nv`).
    #[inline]
    fn node(&self, a: usize) -> usize {
        self.nodes[a]
    }

    /// `scale` times block `(a, b)`, `a <= b < nv`, of `Hess II_i` (`grad_a grad_b^T`):
    /// `g_a r_b^T + k_a g_b^T + 2 f Hess h + 2 h f' Hess alpha`, with
    /// `Hess h = v Hess(2A) + 2A Hess v + grad(2A) grad v^T + grad v grad(2A)^T`; the `v Hess(2A)` part
    /// only when `area` gives the face's area Hessian (the fused face adds it once for three edges).
    #[inline]
    fn block(
        &self,
        a: usize,
        b: usize,
        angle: &EdgeAngle,
        area: Option<&FaceFactors>,
    ) -> Matrix3<f64> {
        let mut block = self.g[a] * self.r[b].transpose();
        if a < 3 {
            block += self.k[a] * self.g[b].transpose();
        }
        if a < 3 && b < 3 {
            let (sa, sb) = (v_sign(a), v_sign(b));
            if sa * sb != 0.0 {
                block += self.hv * (sa * sb);
            }
            if sb != 0.0 {
                block += self.gu[a] * (self.gv * sb).transpose();
            }
            if sa != 0.0 {
                block += (self.gv * sa) * self.gu[b].transpose();
            }
            if let Some(face) = area {
                block += face.area_hessian[self.local[a]][self.local[b]] * (self.v * self.c_h);
            }
        }
        if angle.curved {
            block += angle.hessian[a][b] * self.c_alpha;
        }
        block
    }

    /// `scale` times the director block of slot `a < nv`: its one column, `s_i r_a`.
    #[inline]
    fn director_column(&self, a: usize) -> Vector3<f64> {
        self.r[a] * self.s
    }

    /// The coefficient of the face's area Hessian in `scale Hess II_i`: `2 f scale / |e_i|`.
    #[inline]
    fn area_coefficient(&self) -> f64 {
        self.c_h * self.v
    }
}

/// The sign of `1 / |e_i|`'s gradient on local slot `a` of edge `i` (`+1` on `v_{i+1}`, `-1` on
/// `v_{i+2}`, 0 on `v_i`).
#[inline]
fn v_sign(a: usize) -> f64 {
    match a {
        0 => 1.0,
        1 => -1.0,
        _ => 0.0,
    }
}

/// The second reduced form, `q = (alpha_0, alpha_1, alpha_2, 2A, |e_0|, |e_1|, |e_2|)` (`R = 7`): AD of
/// `psi` in 7 variables instead of 3, the map made of the factors themselves. Kept for callers that
/// name `ReducedAd::<_, 9, 7>`; [`ReducedEnergy<9, 3>`] (with drape-forces' `SparseReducedAd`) is the
/// fast one.
impl ReducedEnergy<9, 7> for MidedgeBending {
    /// [`MidedgeBending::edge_quantities`].
    fn reduced_coordinates<T: Scalar>(&self, f: usize, x: &[Vector3<T>; 9]) -> SVector<T, 7> {
        self.edge_quantities(f, x)
    }

    /// `(II(q) - IIbar)^T Q (II(q) - IIbar)`; `+inf` where the quantities admit no energy.
    fn reduced_energy<T: Scalar>(&self, f: usize, q: &SVector<T, 7>) -> T {
        let r = q.map(re);
        if !self.valid([r[0], r[1], r[2]], r[3], [r[4], r[5], r[6]]) {
            return constant(f64::INFINITY);
        }
        <Self as ReducedEnergy<9, 3>>::reduced_energy(self, f, &second_form(self.formulation, q))
    }

    /// `alpha_i` on its 5 (or 4) nodes, `2A` on the face, `|e_i|` with `+-t_i` and
    /// `+-(I - t_i t_i^T) / |e_i|`.
    fn reduced_map(&self, f: usize, x: &[Vector3<f64>; 9]) -> ReducedMap<9, 7> {
        let invalid = || SparseReducedMap::<7>::invalid().to_dense();
        let Some(face) = Self::face_factors::<true>(x) else {
            return invalid();
        };
        let mut coordinates = [SparseCoordinate::empty(); 7];
        let mut q = SVector::<f64, 7>::zeros();
        let mut angle = EdgeAngle::new();
        for i in 0..3 {
            if !self.edge_angle_derivatives::<true>(f, i, x, &mut angle) {
                return invalid();
            }
            let Some(alpha) = self.checked_alpha(f, i, angle.theta, x) else {
                return invalid();
            };
            q[i] = alpha;
            q[4 + i] = face.lengths[i];
            // alpha = theta / 2 + s phi: half the angle's derivatives, s on the director's `.x`.
            let c = &mut coordinates[i];
            let slots = [(i + 1) % 3, (i + 2) % 3, i, 3 + i];
            let nv = if angle.far { 4 } else { 3 };
            for (a, &slot) in slots.iter().enumerate().take(nv) {
                c.slots[a] = slot as u8;
                if angle.curved {
                    c.gradient[a] = angle.gradient[a] * 0.5;
                    for b in a..nv {
                        c.set_hessian(a, b, angle.hessian[a][b] * 0.5);
                    }
                }
            }
            c.slots[nv] = (6 + i) as u8;
            c.gradient[nv] = Vector3::new(self.rest[f].signs[i], 0.0, 0.0);
            c.len = nv + 1;
            let len = face.lengths[i];
            let t = face.opposite[i] / len;
            let h = (Matrix3::identity() - t * t.transpose()) / len;
            let c = &mut coordinates[4 + i];
            c.slots[..2].copy_from_slice(&[((i + 1) % 3) as u8, ((i + 2) % 3) as u8]);
            c.gradient[0] = -t;
            c.gradient[1] = t;
            c.set_hessian(0, 0, h);
            c.set_hessian(1, 1, h);
            c.set_hessian(0, 1, -h);
            c.len = 2;
        }
        q[3] = face.twice_area;
        let c = &mut coordinates[3];
        for j in 0..3 {
            c.slots[j] = j as u8;
            c.gradient[j] = face.area_gradient[j];
            for k in j..3 {
                c.set_hessian(j, k, face.area_hessian[j][k]);
            }
        }
        c.len = 3;
        SparseReducedMap { q, coordinates }.to_dense()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use drape_mesh::{Cylinder, Diagonal, Grid, Sphere};
    use nalgebra::{Rotation3, SMatrix};
    use num_dual::{DualSVec64, gradient};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const ALL: [MidedgeFormulation; 3] = [
        MidedgeFormulation::Tan,
        MidedgeFormulation::Sin,
        MidedgeFormulation::Angle,
    ];

    fn material() -> PlaneStress {
        PlaneStress::new("test", 1.0e6, 0.3, 1.0e-2).unwrap()
    }

    fn local(term: &MidedgeBending, nodes: &[Vector3<f64>], f: usize) -> [Vector3<f64>; 9] {
        term.element_vertices(f).map(|v| nodes[v as usize])
    }

    fn total(term: &MidedgeBending, nodes: &[Vector3<f64>]) -> f64 {
        (0..term.num_elements())
            .map(|f| term.element_energy::<f64>(f, &local(term, nodes, f)))
            .sum()
    }

    /// Value and gradient of element `f` by plain first-order AD in all 27 local coordinates.
    fn ad_gradient(term: &MidedgeBending, f: usize, x: &[Vector3<f64>; 9]) -> (f64, Vec<f64>) {
        let flat = SVector::<f64, 27>::from_fn(|k, _| x[k / 3][k % 3]);
        let (v, g) = gradient(
            |y: SVector<DualSVec64<27>, 27>| {
                let xs =
                    std::array::from_fn(|a| Vector3::new(y[3 * a], y[3 * a + 1], y[3 * a + 2]));
                term.element_energy(f, &xs)
            },
            &flat,
        );
        (v, g.iter().copied().collect())
    }

    /// Every mesh vertex moved by up to `amplitude` per coordinate and every director set in
    /// `[-amplitude, amplitude]` radians (seeded).
    fn perturbed(
        term: &MidedgeBending,
        mesh: &TriMesh,
        amplitude: f64,
        seed: u64,
    ) -> Vec<Vector3<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut nodes = term.rest_nodes(mesh.positions());
        for (k, p) in nodes.iter_mut().enumerate() {
            let d = Vector3::from_fn(|_, _| rng.random_range(-amplitude..amplitude));
            if k < term.num_vertices() {
                *p += d;
            } else {
                p.x = d.x;
            }
        }
        nodes
    }

    fn curved_meshes() -> Vec<(&'static str, TriMesh)> {
        vec![
            (
                "closed cylinder",
                Cylinder::closed(0.5, 1.0, 12, 4).build().unwrap(),
            ),
            (
                "cylinder panel",
                Cylinder::panel(0.5, 1.0, 2.0, 6, 3).build().unwrap(),
            ),
            ("icosphere", Sphere::new(1.0, 2).build().unwrap()),
        ]
    }

    fn flat_meshes() -> Vec<(&'static str, TriMesh)> {
        [
            ("ij", Diagonal::IJ),
            ("ji", Diagonal::JI),
            ("alternating", Diagonal::Alternating),
            ("crossed", Diagonal::Crossed),
        ]
        .map(|(name, d)| {
            (
                name,
                Grid::new([4, 3], [1.0, 0.7]).diagonal(d).build().unwrap(),
            )
        })
        .into()
    }

    #[test]
    fn the_stencil_is_face_far_vertices_directors() {
        let mesh = Grid::new([3, 3], [1.0, 1.0]).build().unwrap();
        let term = MidedgeBending::new(&mesh, material(), MidedgeFormulation::Tan).unwrap();
        let n = mesh.num_vertices();
        let edges = mesh.edges();
        assert_eq!(term.num_nodes(), n + edges.len());
        assert_eq!(term.num_elements(), mesh.num_triangles());
        for (f, tri) in mesh.triangles().iter().enumerate() {
            let v = term.element_vertices(f);
            assert_eq!(&v[..3], tri);
            for i in 0..3 {
                let e = v[6 + i] as usize - n;
                assert_eq!(term.director_node(e), v[6 + i]);
                // Edge i is opposite v_i.
                let mut ends = edges.vertices()[e];
                ends.sort();
                let mut expect = [tri[(i + 1) % 3], tri[(i + 2) % 3]];
                expect.sort();
                assert_eq!(ends, expect, "face {f} edge {i}");
                let sign = term.rest()[f].signs[i];
                assert_eq!(sign == 1.0, edges.faces()[e][0] == f as u32);
                if edges.is_interior(e) {
                    let other = edges.faces()[e][if sign == 1.0 { 1 } else { 0 }] as usize;
                    assert!(mesh.triangles()[other].contains(&v[3 + i]));
                    assert!(!tri.contains(&v[3 + i]));
                } else {
                    assert_eq!(v[3 + i], tri[i], "a boundary edge names v_i itself");
                }
            }
        }
    }

    #[test]
    fn weights_reproduce_the_trace_formula() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mesh = Grid::new([3, 2], [1.0, 0.6])
            .diagonal(Diagonal::Crossed)
            .build()
            .unwrap();
        let m = material();
        let (d, nu) = (m.bending_modulus(), m.poisson);
        let term = MidedgeBending::new(&mesh, m, MidedgeFormulation::Angle).unwrap();
        for (f, rest) in term.rest().iter().enumerate() {
            let [x0, x1, x2] = mesh.triangle_positions(f);
            let (e1, e2) = (x1 - x0, x2 - x0);
            let abar = Matrix2::new(e1.dot(&e1), e1.dot(&e2), e1.dot(&e2), e2.dot(&e2));
            let dii = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let b = Matrix2::new(dii[0] + dii[1], dii[0], dii[0], dii[0] + dii[2]);
            let mm = abar.try_inverse().unwrap() * b;
            let direct =
                rest.area * d / 2.0 * (nu * mm.trace().powi(2) + (1.0 - nu) * (mm * mm).trace());
            let quadratic = dii.dot(&(rest.weights * dii));
            assert!(
                (direct - quadratic).abs() <= 1e-13 * direct.abs(),
                "{direct} vs {quadratic}"
            );
            assert!((rest.area - mesh.triangle_area(f)).abs() <= 1e-15);
        }
    }

    #[test]
    fn flat_rest_has_zero_energy_and_zero_gradient() {
        for (name, mesh) in flat_meshes() {
            for formulation in ALL {
                let term = MidedgeBending::new(&mesh, material(), formulation).unwrap();
                let nodes = term.rest_nodes(mesh.positions());
                for f in 0..term.num_elements() {
                    let (v, g) = ad_gradient(&term, f, &local(&term, &nodes, f));
                    assert_eq!(v, 0.0, "{name} {formulation:?} face {f}");
                    assert!(
                        g.iter().all(|&c| c == 0.0),
                        "{name} {formulation:?} face {f}: {g:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn curved_rest_has_zero_energy_and_zero_gradient() {
        // The f64 value is the rest data's own evaluation, so exactly zero; the AD real part rounds `tan`,
        // `sin`, `atan` its own way, so its gradient is round-off: `|g| <= 1e-12 D` per entry (the
        // gradient of a 1 % perturbation is ~1e-2 D).
        let d = material().bending_modulus();
        for (name, mesh) in curved_meshes() {
            for formulation in ALL {
                let term = MidedgeBending::new(&mesh, material(), formulation).unwrap();
                let nodes = term.rest_nodes(mesh.positions());
                for f in 0..term.num_elements() {
                    let x = local(&term, &nodes, f);
                    assert_eq!(
                        term.element_energy::<f64>(f, &x),
                        0.0,
                        "{name} {formulation:?} face {f}"
                    );
                    let (v, g) = ad_gradient(&term, f, &x);
                    assert!(
                        v.abs() <= 1e-24 * d,
                        "{name} {formulation:?} face {f}: {v:e}"
                    );
                    let worst = g.iter().fold(0.0f64, |m, c| m.max(c.abs()));
                    assert!(
                        worst <= 1e-12 * d,
                        "{name} {formulation:?} face {f}: {worst:e}"
                    );
                }
                // And it is not trivially zero: a perturbation costs energy.
                assert!(total(&term, &perturbed(&term, &mesh, 1e-2, 3)) > 0.0);
            }
        }
    }

    #[test]
    fn tan_is_infinite_at_and_beyond_its_bound_and_nan_is_infinite_for_all() {
        let mesh = Grid::new([2, 2], [1.0, 1.0]).build().unwrap();
        let interior = (0..mesh.edges().len())
            .find(|&e| mesh.edges().is_interior(e))
            .unwrap();
        for formulation in ALL {
            let term = MidedgeBending::new(&mesh, material(), formulation).unwrap();
            let node = term.director_node(interior) as usize;
            let faces = mesh.edges().faces()[interior];
            for (phi, tan_finite) in [
                (TAN_ALPHA_BOUND * 0.999, true),
                (TAN_ALPHA_BOUND, false),
                (-TAN_ALPHA_BOUND - 1e-9, false),
                (2.0, false),
                (10.0, false),
            ] {
                let mut nodes = term.rest_nodes(mesh.positions());
                nodes[node].x = phi;
                for &f in &faces {
                    let v =
                        term.element_energy::<f64>(f as usize, &local(&term, &nodes, f as usize));
                    let finite = formulation != MidedgeFormulation::Tan || tan_finite;
                    assert_eq!(v.is_finite(), finite, "{formulation:?} phi = {phi}: {v}");
                    assert!(v > 0.0);
                }
            }
            for bad in [f64::NAN, f64::INFINITY] {
                let mut nodes = term.rest_nodes(mesh.positions());
                nodes[node].x = bad;
                let v = term.element_energy::<f64>(
                    faces[0] as usize,
                    &local(&term, &nodes, faces[0] as usize),
                );
                assert_eq!(v, f64::INFINITY, "{formulation:?} director {bad}");
                let mut nodes = term.rest_nodes(mesh.positions());
                nodes[mesh.triangles()[faces[0] as usize][0] as usize].z = bad;
                let v = term.element_energy::<f64>(
                    faces[0] as usize,
                    &local(&term, &nodes, faces[0] as usize),
                );
                assert_eq!(v, f64::INFINITY, "{formulation:?} position {bad}");
            }
            // A collapsed face.
            let mut nodes = term.rest_nodes(mesh.positions());
            let tri = mesh.triangles()[0];
            nodes[tri[2] as usize] = nodes[tri[0] as usize];
            assert_eq!(
                term.element_energy::<f64>(0, &local(&term, &nodes, 0)),
                f64::INFINITY
            );
        }
    }

    #[test]
    fn energy_is_invariant_under_rigid_motion() {
        for (name, mesh) in flat_meshes().into_iter().chain(curved_meshes()) {
            for formulation in ALL {
                let term = MidedgeBending::new(&mesh, material(), formulation).unwrap();
                let nodes = perturbed(&term, &mesh, 0.05, 11);
                let rot = Rotation3::from_euler_angles(0.3, -1.1, 2.0);
                let shift = Vector3::new(3.0, -2.0, 0.5);
                let moved: Vec<_> = nodes
                    .iter()
                    .enumerate()
                    .map(|(k, p)| {
                        if k < term.num_vertices() {
                            rot * p + shift
                        } else {
                            *p
                        }
                    })
                    .collect();
                let (a, b) = (total(&term, &nodes), total(&term, &moved));
                assert!(
                    a > 0.0 && (a - b).abs() <= 1e-10 * a,
                    "{name} {formulation:?}: {a} vs {b}"
                );
            }
        }
    }

    /// Two congruent triangles folded symmetrically about their shared edge: the two faces see the same
    /// dihedral angle and, through `s = +-1`, opposite director signs, so `E(phi) = E(-phi)` and the
    /// untwisted director is stationary. Were both signs equal, twisting one way would unload both faces.
    #[test]
    fn the_two_faces_see_the_director_with_opposite_signs() {
        let fold = 0.4;
        let (c, s) = (fold.cos(), fold.sin());
        let x = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.5, 0.8, 0.0),
            Vector3::new(0.5, -0.8, 0.0),
        ];
        let mesh = TriMesh::new(x, vec![[0, 1, 2], [1, 0, 3]]).unwrap();
        let shared = (0..mesh.edges().len())
            .find(|&e| mesh.edges().is_interior(e))
            .unwrap();
        for formulation in ALL {
            let term = MidedgeBending::new(&mesh, material(), formulation).unwrap();
            let mut nodes = term.rest_nodes(mesh.positions());
            // Lift both wings by the same angle: a symmetric fold about the x axis.
            nodes[2] = Vector3::new(0.5, 0.8 * c, 0.8 * s);
            nodes[3] = Vector3::new(0.5, -0.8 * c, 0.8 * s);
            let node = term.director_node(shared) as usize;
            let energy = |phi: f64| {
                let mut y = nodes.clone();
                y[node].x = phi;
                total(&term, &y)
            };
            for phi in [0.01, 0.1, 0.3] {
                let (p, m) = (energy(phi), energy(-phi));
                assert!(
                    (p - m).abs() <= 1e-12 * p,
                    "{formulation:?} phi {phi}: {p} vs {m}"
                );
                assert!(
                    p > energy(0.0),
                    "{formulation:?}: the untwisted director is the minimum"
                );
            }
            let signs: Vec<f64> = (0..2)
                .map(|f| {
                    let i = (0..3)
                        .find(|&i| term.element_vertices(f)[6 + i] as usize == node)
                        .unwrap();
                    term.rest()[f].signs[i]
                })
                .collect();
            assert_eq!(signs[0], -signs[1]);
        }
    }

    #[test]
    fn clamping_an_interior_or_unknown_edge_is_an_error_naming_it() {
        let mesh = Grid::new([2, 2], [1.0, 1.0]).build().unwrap();
        let interior = (0..mesh.edges().len())
            .find(|&e| mesh.edges().is_interior(e))
            .unwrap() as u32;
        let boundary = (0..mesh.edges().len())
            .find(|&e| !mesh.edges().is_interior(e))
            .unwrap() as u32;
        let err = MidedgeBending::with_clamped_edges(
            &mesh,
            material(),
            MidedgeFormulation::Tan,
            &[boundary, interior],
        )
        .unwrap_err();
        match err {
            EnergyError::InvalidRest { element, why, .. } => {
                assert_eq!(element, 1);
                assert!(why.contains(&format!("clamped edge {interior} ")), "{why}");
                assert!(why.contains("interior"), "{why}");
            }
            other => panic!("{other:?}"),
        }
        let err =
            MidedgeBending::with_clamped_edges(&mesh, material(), MidedgeFormulation::Tan, &[999])
                .unwrap_err()
                .to_string();
        assert!(err.contains("clamped edge 999 is not an edge"), "{err}");
        let ok = MidedgeBending::with_clamped_edges(
            &mesh,
            material(),
            MidedgeFormulation::Tan,
            &[boundary, boundary],
        )
        .unwrap();
        assert_eq!(ok.clamped_edges(), &[boundary]);
        assert!(!ok.is_internal());
    }

    /// A strip clamped along its `x = 0` edge, rotated rigidly about that edge: free, it costs nothing;
    /// clamped, the clamped faces pay for the slope `beta`: their edge angle is `2 beta`.
    #[test]
    fn a_clamped_edge_holds_the_slope() {
        let mesh = Grid::new([4, 2], [1.0, 0.5]).build().unwrap();
        let clamped: Vec<u32> = (0..mesh.edges().len() as u32)
            .filter(|&e| {
                let [a, b] = mesh.edges().vertices()[e as usize];
                mesh.positions()[a as usize].x == 0.0 && mesh.positions()[b as usize].x == 0.0
            })
            .collect();
        assert_eq!(clamped.len(), 2);
        let beta = 0.2;
        let rot = Rotation3::from_axis_angle(&Vector3::y_axis(), -beta);
        for formulation in ALL {
            let free = MidedgeBending::new(&mesh, material(), formulation).unwrap();
            let held = MidedgeBending::with_clamped_edges(&mesh, material(), formulation, &clamped)
                .unwrap();
            let rest = held.rest_nodes(mesh.positions());
            assert_eq!(total(&held, &rest), 0.0);
            let mut nodes = rest.clone();
            for p in nodes.iter_mut().take(mesh.num_vertices()) {
                *p = rot * *p;
            }
            assert!(total(&free, &nodes).abs() < 1e-20, "{formulation:?}");
            let e = total(&held, &nodes);
            assert!(e > 0.0, "{formulation:?}");
            // Exactly the clamped faces' alpha moved, by beta (the sheet tilts up, away from... either way
            // |alpha| = beta).
            for f in 0..held.num_elements() {
                let q = held.edge_quantities::<f64>(f, &local(&held, &nodes, f));
                for i in 0..3 {
                    let edge = held.element_vertices(f)[6 + i] as usize - mesh.num_vertices();
                    let expect = if clamped.contains(&(edge as u32)) {
                        beta
                    } else {
                        0.0
                    };
                    assert!(
                        (q[i].abs() - expect).abs() < 1e-12,
                        "{formulation:?} face {f}: {}",
                        q[i]
                    );
                }
            }
        }
    }

    /// Every second entry of `edges` (boundary edges of a flat xy mesh) with a plane through it whose
    /// normal is perpendicular to the edge, tilted out of the xy plane's normal by varying amounts.
    fn tilted_planes(mesh: &TriMesh, edges: &[u32]) -> Vec<(u32, Vector3<f64>)> {
        edges
            .iter()
            .step_by(2)
            .enumerate()
            .map(|(k, &e)| {
                let [a, b] = mesh.edges().vertices()[e as usize];
                let t = mesh.positions()[b as usize] - mesh.positions()[a as usize];
                let side = t.cross(&Vector3::z()).normalize();
                (e, (side + Vector3::z() * (0.3 * k as f64 - 0.4)) * 2.5)
            })
            .collect()
    }

    /// A symmetric edge's angle is the dihedral angle with the face's mirror image: the strip's `x = 0`
    /// edge rotated about it by `beta` makes the face and its mirror meet at `2 beta`, so `alpha = beta`;
    /// on the flat rest mesh `alpha = 0`. Rotating about the plane's normal instead (in the plane of the
    /// sheet) keeps the sheet perpendicular to the plane: `alpha = 0`.
    #[test]
    fn a_symmetric_edge_sees_the_mirror_image() {
        let mesh = Grid::new([4, 2], [1.0, 0.5]).build().unwrap();
        let symmetric: Vec<(u32, Vector3<f64>)> = (0..mesh.edges().len() as u32)
            .filter(|&e| {
                let [a, b] = mesh.edges().vertices()[e as usize];
                mesh.positions()[a as usize].x == 0.0 && mesh.positions()[b as usize].x == 0.0
            })
            .map(|e| (e, Vector3::new(-3.0, 0.0, 0.0)))
            .collect();
        assert_eq!(symmetric.len(), 2);
        let beta = 0.2;
        for formulation in ALL {
            let term = MidedgeBending::with_boundary_edges(
                &mesh,
                material(),
                formulation,
                &[],
                &symmetric,
            )
            .unwrap();
            assert_eq!(term.symmetric_edges().len(), 2);
            assert!(!term.is_internal());
            let rest = term.rest_nodes(mesh.positions());
            assert_eq!(total(&term, &rest), 0.0);
            for (axis, expect) in [(Vector3::y_axis(), beta), (Vector3::z_axis(), 0.0)] {
                let rot = Rotation3::from_axis_angle(&axis, -beta);
                let mut nodes = rest.clone();
                for p in nodes.iter_mut().take(mesh.num_vertices()) {
                    *p = rot * *p;
                }
                for f in 0..term.num_elements() {
                    let q = term.edge_quantities::<f64>(f, &local(&term, &nodes, f));
                    for i in 0..3 {
                        let edge = term.element_vertices(f)[6 + i] as usize - mesh.num_vertices();
                        let want = if symmetric.iter().any(|s| s.0 as usize == edge) {
                            expect
                        } else {
                            0.0
                        };
                        assert!(
                            (q[i].abs() - want).abs() < 1e-12,
                            "{formulation:?} face {f} edge {i}: {} vs {want}",
                            q[i]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn bad_symmetric_edges_are_errors_naming_them() {
        let mesh = Grid::new([2, 2], [1.0, 1.0]).build().unwrap();
        let edges = mesh.edges();
        let interior = (0..edges.len()).find(|&e| edges.is_interior(e)).unwrap() as u32;
        // A boundary edge on x = 0 (along y).
        let left = (0..edges.len() as u32)
            .find(|&e| {
                let [a, b] = edges.vertices()[e as usize];
                mesh.positions()[a as usize].x == 0.0 && mesh.positions()[b as usize].x == 0.0
            })
            .unwrap();
        let x = Vector3::x();
        let build = |clamped: &[u32], symmetric: &[(u32, Vector3<f64>)]| {
            MidedgeBending::with_boundary_edges(
                &mesh,
                material(),
                MidedgeFormulation::Tan,
                clamped,
                symmetric,
            )
        };
        // (clamped, symmetric, the entry of `symmetric` named, what the message says)
        type Case = (Vec<u32>, Vec<(u32, Vector3<f64>)>, usize, &'static str);
        let cases: Vec<Case> = vec![
            (
                vec![],
                vec![(left, x), (999, x)],
                1,
                "symmetric edge 999 is not an edge",
            ),
            (vec![], vec![(interior, x)], 0, "is interior"),
            (
                vec![],
                vec![(left, Vector3::zeros())],
                0,
                "finite and nonzero",
            ),
            (
                vec![],
                vec![(left, Vector3::new(f64::NAN, 0.0, 0.0))],
                0,
                "finite and nonzero",
            ),
            (vec![left], vec![(left, x)], 0, "is also clamped"),
            (
                vec![],
                vec![(left, Vector3::y())],
                0,
                "does not lie in its plane",
            ),
            (
                vec![],
                vec![(left, Vector3::new(1.0, 1e-6, 0.0))],
                0,
                "does not lie in its plane",
            ),
            (
                vec![],
                vec![(left, x), (left, x * 7.0), (left, Vector3::z())],
                2,
                "given twice",
            ),
        ];
        for (clamped, symmetric, at, what) in cases {
            match build(&clamped, &symmetric).unwrap_err() {
                EnergyError::InvalidRest { element, why, .. } => {
                    assert_eq!(element, at, "{why}");
                    assert!(why.contains(what), "{why}");
                    let e = symmetric[at].0;
                    assert!(why.contains(&format!("symmetric edge {e} ")), "{why}");
                }
                other => panic!("{other:?}"),
            }
        }
        // Repeats with the same normal up to scale are fine; so is a normal off perpendicular by round-off.
        let ok = build(&[], &[(left, x), (left, x * 7.0)]).unwrap();
        assert_eq!(ok.symmetric_edges(), &[left]);
        assert!(ok.clamped_edges().is_empty());
        let ok = build(&[], &[(left, Vector3::new(1.0, 1e-12, 0.3))]).unwrap();
        let sides: Vec<_> = ok
            .rest()
            .iter()
            .flat_map(|r| r.sides)
            .filter_map(|s| match s {
                MidedgeSide::Symmetric { point, normal } => Some((point, normal)),
                _ => None,
            })
            .collect();
        assert_eq!(sides.len(), 1);
        assert!((sides[0].1.norm() - 1.0).abs() < 1e-15);
        assert_eq!(sides[0].0.x, 0.0);
    }

    /// The closed-form Jacobian and Hessians of `reduced_map` (both forms, R = 3 and R = 7), against
    /// second-order AD of the generic `reduced_coordinates`, on perturbed interior, free-boundary,
    /// clamped and symmetric faces, for every formulation.
    #[test]
    fn reduced_map_matches_ad_of_the_reduced_coordinates() {
        fn worst_error<const R: usize>(term: &MidedgeBending, nodes: &[Vector3<f64>]) -> f64
        where
            MidedgeBending: ReducedEnergy<9, R>,
        {
            let mut worst: f64 = 0.0;
            for f in 0..term.num_elements() {
                let x = local(term, nodes, f);
                let map = <MidedgeBending as ReducedEnergy<9, R>>::reduced_map(term, f, &x);
                let hess = map.hessian.as_ref().unwrap();
                let flat = SVector::<f64, 27>::from_fn(|k, _| x[k / 3][k % 3]);
                for k in 0..R {
                    let (v, g, h) = num_dual::hessian(
                        |y: SVector<Dual2SVec64<27>, 27>| {
                            let xs = std::array::from_fn(|a| {
                                Vector3::new(y[3 * a], y[3 * a + 1], y[3 * a + 2])
                            });
                            <MidedgeBending as ReducedEnergy<9, R>>::reduced_coordinates(
                                term, f, &xs,
                            )[k]
                        },
                        &flat,
                    );
                    assert!(
                        (v - map.q[k]).abs() <= 1e-14 * (1.0 + v.abs()),
                        "R = {R} face {f} q{k}"
                    );
                    let gm = SVector::<f64, 27>::from_fn(|i, _| map.jacobian[k][i / 3][i % 3]);
                    let hm = SMatrix::<f64, 27, 27>::from_fn(|i, j| {
                        hess[k][i / 3][j / 3][(i % 3, j % 3)]
                    });
                    let eg = (gm - g).norm() / g.norm().max(1e-300);
                    let eh = (hm - h).norm() / h.norm().max(1e-300);
                    assert!(
                        eg < 1e-12 && eh < 1e-12,
                        "R = {R} face {f} q{k}: gradient {eg:e}, Hessian {eh:e}"
                    );
                    worst = worst.max(eg).max(eh);
                }
            }
            worst
        }
        let mesh = Grid::new([3, 3], [1.0, 1.0])
            .diagonal(Diagonal::Alternating)
            .build()
            .unwrap();
        let boundary: Vec<u32> = (0..mesh.edges().len() as u32)
            .filter(|&e| !mesh.edges().is_interior(e as usize))
            .collect();
        let clamped: Vec<u32> = boundary.iter().copied().step_by(2).collect();
        // The others on symmetry planes, tilted out of perpendicular (nonzero rest angle).
        let symmetric = tilted_planes(&mesh, &boundary[1..]);
        for formulation in ALL {
            let term = MidedgeBending::with_boundary_edges(
                &mesh,
                material(),
                formulation,
                &clamped,
                &symmetric,
            )
            .unwrap();
            assert!(!term.is_internal());
            assert!(
                term.rest()
                    .iter()
                    .flat_map(|r| r.sides)
                    .any(|s| matches!(s, MidedgeSide::Symmetric { .. }))
            );
            let nodes = perturbed(&term, &mesh, 0.08, 5);
            let (w3, w7) = (
                worst_error::<3>(&term, &nodes),
                worst_error::<7>(&term, &nodes),
            );
            eprintln!(
                "{formulation:?}: reduced map vs AD, worst relative error R = 3 {w3:.1e}, R = 7 {w7:.1e}"
            );
            // The gradient-only map: the same q and gradients, bit for bit, on every kind of edge.
            for f in 0..term.num_elements() {
                let x = local(&term, &nodes, f);
                let full = term.sparse_reduced_map(f, &x);
                let jac = term.sparse_reduced_jacobian(f, &x);
                assert_eq!(full.q, jac.q, "{formulation:?} face {f}");
                for (a, b) in full.coordinates.iter().zip(&jac.coordinates) {
                    assert_eq!(a.len, b.len, "{formulation:?} face {f}");
                    assert_eq!(
                        a.slots[..a.len],
                        b.slots[..b.len],
                        "{formulation:?} face {f}"
                    );
                    assert_eq!(
                        a.gradient[..a.len],
                        b.gradient[..b.len],
                        "{formulation:?} face {f}"
                    );
                }
            }
        }
    }

    #[test]
    fn an_invalid_configuration_maps_to_nan_without_derivatives() {
        let mesh = Grid::new([2, 2], [1.0, 1.0]).build().unwrap();
        let term = MidedgeBending::new(&mesh, material(), MidedgeFormulation::Tan).unwrap();
        let mut nodes = term.rest_nodes(mesh.positions());
        // Beyond the tan bound on one director, then a collapsed face.
        let d = term.director_node(0) as usize;
        nodes[d].x = 0.49 * PI;
        let faces = mesh.edges().faces()[0];
        for map in [
            term.sparse_reduced_map(faces[0] as usize, &local(&term, &nodes, faces[0] as usize)),
            term.sparse_reduced_jacobian(
                faces[0] as usize,
                &local(&term, &nodes, faces[0] as usize),
            ),
        ] {
            assert!(map.q.iter().all(|q| q.is_nan()));
            assert!(map.coordinates.iter().all(|c| c.len == 0));
        }
        nodes[d].x = 0.0;
        let v = mesh.triangles()[0];
        nodes[v[1] as usize] = nodes[v[0] as usize];
        let map = term.sparse_reduced_map(0, &local(&term, &nodes, 0));
        assert!(map.q.iter().all(|q| q.is_nan()));
        assert!(map.coordinates.iter().all(|c| c.len == 0));
    }
}
