//! The signed dihedral angle of a hinge, generic over the scalar, and its hand-derived gradient and Hessian.
//!
//! # Conventions
//!
//! The hinge is `x = [x0, x1, x2, x3]` in the order of [`drape_mesh::Hinge`]: the edge `e = x1 - x0`,
//! face A = `(x0, x1, x2)` and face B = `(x1, x0, x3)`, both counter-clockwise. Their (unnormalised) normals
//! are
//!
//! ```text
//! N_A = e x (x2 - x0),        N_B = (x3 - x0) x e,
//! ```
//!
//! so that on a consistently oriented flat hinge `N_A` and `N_B` point to the same side. The angle is
//!
//! ```text
//! theta = atan2( e . (N_A x N_B),  |e| (N_A . N_B) )   in (-pi, pi],
//! ```
//!
//! the angle from `n_A` to `n_B` measured right-handedly about `t = e / |e|`. `theta = 0` is flat,
//! `theta -> +-pi` is folded shut (the two faces on top of each other).
//!
//! **Sign.** `theta > 0` when the hinge is convex seen from the side its normals point to: the wings
//! bend *away* from the normals, as on a sphere with outward normals. Lifting a wing along the normals
//! gives `theta < 0`. (The tests check this on explicit coordinates and on a rolled grid.)
//!
//! # Why `atan2`, and which `atan2`
//!
//! `acos(n_A . n_B)` loses the sign and has an infinite derivative at `0` and `pi`, exactly where cloth
//! lives (flat) and where a crease closes; codes that use it get wrong Hessians there. `atan2` of the sine
//! and cosine is smooth everywhere except at the branch cut `theta = pi`, where it jumps by `2 pi` but its
//! derivatives are continuous.
//!
//! num-dual's own `atan2(y, x)` propagates derivatives through `atan(y / x)`: at `x = 0` (`theta = +-pi/2`)
//! that is `0 / 0 = NaN`, and near it the second derivative is the difference of two terms of size
//! `1 / (x y)`. So the generic function here uses its own smooth two-branch `atan2` ([`atan2_smooth`]):
//! `atan(y / x)` (+- pi) where `|x| >= |y|` and `pi/2 - atan(x / y)` elsewhere, so the argument of `atan`
//! never exceeds 1 in magnitude and every derivative is well conditioned. The branch is chosen on the real
//! part only, which is the one documented way to branch ([`crate::scalar::re`]).
//!
//! # The closed-form derivatives
//!
//! Per face, with `(p, q, w)` its two edge vertices and its wing (`(x0, x1, x2)` for A, `(x1, x0, x3)`
//! for B, so each face sees the edge as `q - p` traversed in its own direction):
//!
//! ```text
//! e = q - p,  d = w - p,  N = e x d,  n = N / |N|,  t = e / |e|,  b = n x t,
//! h = |N| / |e|   (height of the wing over the edge),   s = (d . e) / |e|^2   (foot of the wing on the edge),
//! a = n / h.
//! ```
//!
//! The gradient of theta (Bridson, Marino & Fedkiw 2003; Wardetzky et al. 2007) is a sum over the two
//! faces of `c_k a`, with the weights `c = (c_p, c_q, c_w) = (1 - s, s, -1)`:
//!
//! ```text
//! dtheta/dx2 = -n_A / h_A,   dtheta/dx3 = -n_B / h_B,
//! dtheta/dx0 = (1 - s_A) n_A / h_A + s'_B n_B / h_B,   dtheta/dx1 = s_A n_A / h_A + (1 - s'_B) n_B / h_B,
//! ```
//!
//! (`s'_B` measured from `x1`, face B's own `p`). It sums to zero (translations) and `sum x_k x g_k = 0`
//! (rotations). Since each face's part depends only on that face's three vertices, the Hessian is the sum of
//! the two faces' Jacobians `d(c_k a)/dx_l = c_k Da_l + a (grad_l c_k)^T`, with (our own derivation, the
//! same result as Tamstorf & Grinspun 2013, "Discrete bending forces and their Jacobians"):
//!
//! ```text
//! S = (b n^T + n b^T) / h^2,        T = t n^T / |N|,
//! Da_w = -S,   Da_q = s S - T,   Da_p = (1 - s) S + T,
//! grad_w s = e / |e|^2,   grad_q s = (d - 2 s e) / |e|^2,   grad_p s = -(grad_w s + grad_q s),
//! grad c_p = -grad s,   grad c_q = grad s,   grad c_w = 0.
//! ```
//!
//! In particular the wing-wing blocks `d^2 theta / dx2 dx3` vanish. Nothing here depends on theta itself, so
//! there is no singularity at flat or folded states: only at a degenerate face (`h = 0` or `|e| = 0`).
//!
//! # Degenerate faces
//!
//! If either current face has zero area (or the edge zero length), the angle is undefined: every function
//! here returns NaN (angle, gradient and Hessian entries) instead of panicking, and the energy terms turn
//! that into `+inf`, so the caller reports the element.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{ComplexField, Matrix3, Vector3};

use crate::scalar::{Scalar, constant, re};

/// The 4 x 4 blocks of 3 x 3 of a hinge's Hessian: `h[k][l] = d^2 f / dx_k dx_l`.
pub type HingeHessian = [[Matrix3<f64>; 4]; 4];

/// The signed dihedral angle of a hinge `[x0, x1, x2, x3]` (vertex order of [`drape_mesh::Hinge`]), in
/// `(-pi, pi]`, radians.
///
/// `theta = atan2(e . (N_A x N_B), |e| N_A . N_B)` with `e = x1 - x0`, `N_A = e x (x2 - x0)`,
/// `N_B = (x3 - x0) x e`: zero when flat, positive when the wings bend away from the side the face normals
/// point to (see the [module documentation](self)). Smooth in `x` through `theta = 0` and `theta = +-pi/2`
/// for every scalar, including num-dual duals (see [`atan2_smooth`]); it jumps by `2 pi` at `theta = pi`.
///
/// Returns NaN when a face is degenerate (zero area) or the edge has zero length.
pub fn dihedral_angle<T: Scalar>(x: &[Vector3<T>; 4]) -> T {
    let e = x[1] - x[0];
    let na = e.cross(&(x[2] - x[0]));
    let nb = (x[3] - x[0]).cross(&e);
    let ee = e.dot(&e);
    if !(re(ee) > 0.0 && re(na.dot(&na)) > 0.0 && re(nb.dot(&nb)) > 0.0) {
        return constant(f64::NAN);
    }
    let sin = e.dot(&na.cross(&nb));
    let cos = na.dot(&nb) * ComplexField::sqrt(ee);
    atan2_smooth(sin, cos)
}

/// `atan2(y, x)` in `(-pi, pi]`, with derivatives that stay well conditioned for every scalar.
///
/// Branches on the real parts (piecewise-constant offsets, so the derivatives are exact):
/// `atan(y / x)` where `|x| >= |y|` (plus `pi` if `x < 0 <= y`, minus `pi` if `x < 0, y < 0`), and
/// `+-pi/2 - atan(x / y)` where `|y| > |x|`. The argument of `atan` is at most 1 in magnitude. num-dual's
/// own `atan2` differentiates `atan(y / x)` everywhere and returns NaN derivatives at `x = 0`.
/// NaN for `x = y = 0`.
pub fn atan2_smooth<T: Scalar>(y: T, x: T) -> T {
    let (yr, xr) = (re(y), re(x));
    if xr.abs() >= yr.abs() {
        let a = ComplexField::atan(y / x);
        if xr >= 0.0 {
            a
        } else if yr >= 0.0 {
            a + PI
        } else {
            a - PI
        }
    } else {
        let a = ComplexField::atan(x / y);
        if yr > 0.0 {
            constant::<T>(FRAC_PI_2) - a
        } else {
            constant::<T>(-FRAC_PI_2) - a
        }
    }
}

/// An angle (difference) wrapped into `(-pi, pi]` by subtracting a whole number of turns.
///
/// The number of turns is chosen on the real part and subtracted as a constant, so the derivatives pass
/// through unchanged. Non-finite input stays non-finite.
pub fn wrap_angle<T: Scalar>(angle: T) -> T {
    let turns = ((re(angle) - PI) / (2.0 * PI)).ceil();
    if turns == 0.0 {
        angle
    } else {
        angle - 2.0 * PI * turns
    }
}

/// The dihedral angle and its gradient, `gradient[k] = d theta / d x_k` (1/m), in closed form.
///
/// The same angle as [`dihedral_angle`]; the gradient is the sum over the two faces described in the
/// [module documentation](self). NaN everywhere for a degenerate face.
pub fn dihedral_angle_gradient(x: &[Vector3<f64>; 4]) -> (f64, [Vector3<f64>; 4]) {
    let theta = dihedral_angle(x);
    if theta.is_nan() {
        return (f64::NAN, [Vector3::repeat(f64::NAN); 4]);
    }
    let mut gradient = [Vector3::zeros(); 4];
    for (face, [p, q, w]) in FACES.iter().map(|&ids| (FaceGeometry::new(x, ids), ids)) {
        gradient[p] += face.a * (1.0 - face.s);
        gradient[q] += face.a * face.s;
        gradient[w] -= face.a;
    }
    (theta, gradient)
}

/// The dihedral angle, its gradient (1/m) and its Hessian (1/m^2), in closed form.
///
/// `hessian[k][l] = d^2 theta / dx_k dx_l` (3x3 blocks, `hessian[l][k] = hessian[k][l]^T`). Derivation
/// and formulas: [module documentation](self). Cost: two faces, each a handful of cross products plus
/// nine 3x3 block updates; no trigonometry beyond the angle itself. NaN everywhere for a degenerate face.
pub fn dihedral_angle_derivatives(x: &[Vector3<f64>; 4]) -> (f64, [Vector3<f64>; 4], HingeHessian) {
    let mut gradient = [Vector3::zeros(); 4];
    let mut hessian = [[Matrix3::zeros(); 4]; 4];
    let theta = dihedral_angle_derivatives_into(x, &mut gradient, &mut hessian);
    (theta, gradient, hessian)
}

/// [`dihedral_angle_derivatives`] writing the gradient and Hessian into `gradient` and `hessian`
/// (overwritten, not added to), for callers that keep them in place: returns the angle.
#[inline]
pub fn dihedral_angle_derivatives_into(
    x: &[Vector3<f64>; 4],
    gradient: &mut [Vector3<f64>; 4],
    hessian: &mut HingeHessian,
) -> f64 {
    derivatives_into::<false>(x, gradient, hessian)
}

/// [`dihedral_angle_derivatives_into`] forming only the Hessian blocks `hessian[k][l]`, `k <= l` (the
/// others are zero): for callers that read the symmetric Hessian's upper blocks only. 10 of the 16
/// blocks, the same numbers.
#[inline]
pub fn dihedral_angle_derivatives_upper_into(
    x: &[Vector3<f64>; 4],
    gradient: &mut [Vector3<f64>; 4],
    hessian: &mut HingeHessian,
) -> f64 {
    derivatives_into::<true>(x, gradient, hessian)
}

/// The closed-form derivatives, all blocks or (`UPPER`) the blocks `k <= l` only.
#[inline]
fn derivatives_into<const UPPER: bool>(
    x: &[Vector3<f64>; 4],
    gradient: &mut [Vector3<f64>; 4],
    hessian: &mut HingeHessian,
) -> f64 {
    let theta = dihedral_angle(x);
    if theta.is_nan() {
        *gradient = [Vector3::repeat(f64::NAN); 4];
        *hessian = [[Matrix3::repeat(f64::NAN); 4]; 4];
        return f64::NAN;
    }
    *gradient = [Vector3::zeros(); 4];
    *hessian = [[Matrix3::zeros(); 4]; 4];
    for ids in FACES {
        let face = FaceGeometry::new(x, ids);
        let [p, q, w] = ids;
        gradient[p] += face.a * (1.0 - face.s);
        gradient[q] += face.a * face.s;
        gradient[w] -= face.a;

        // Da_l for l = p, q, w, and grad_l s.
        let n = face.n;
        let s_mat = (face.b * n.transpose() + n * face.b.transpose()) * face.inv_h2;
        let t_mat = face.t * n.transpose() * face.inv_area2;
        let da = [
            s_mat * (1.0 - face.s) + t_mat,
            s_mat * face.s - t_mat,
            -s_mat,
        ];
        let grad_s = face.grad_s;
        // c = (1 - s, s, -1); grad c_p = -grad s, grad c_q = grad s, grad c_w = 0.
        let c = [1.0 - face.s, face.s, -1.0];
        for (lk, &l) in ids.iter().enumerate() {
            let a_gs = face.a * grad_s[lk].transpose();
            if !UPPER || p <= l {
                hessian[p][l] += da[lk] * c[0] - a_gs;
            }
            if !UPPER || q <= l {
                hessian[q][l] += da[lk] * c[1] + a_gs;
            }
            if !UPPER || w <= l {
                hessian[w][l] += da[lk] * c[2];
            }
        }
    }
    theta
}

/// The two faces as `(p, q, w)`: edge from `p` to `q` in the face's own direction, and its wing.
const FACES: [[usize; 3]; 2] = [[0, 1, 2], [1, 0, 3]];

/// What the closed forms need of one face `(p, q, w)`.
struct FaceGeometry {
    /// Unit normal.
    n: Vector3<f64>,
    /// Unit edge direction `(q - p) / |q - p|`.
    t: Vector3<f64>,
    /// `n x t`: in the face's plane, perpendicular to the edge, towards the wing.
    b: Vector3<f64>,
    /// `n / h`: minus the gradient of theta with respect to the wing.
    a: Vector3<f64>,
    /// Foot of the wing on the edge, as a fraction of the edge from `p`.
    s: f64,
    /// `grad s` with respect to `p`, `q`, `w`.
    grad_s: [Vector3<f64>; 3],
    /// `1 / h^2`.
    inv_h2: f64,
    /// `1 / |N|` (twice the area's inverse).
    inv_area2: f64,
}

impl FaceGeometry {
    #[inline]
    fn new(x: &[Vector3<f64>; 4], [p, q, w]: [usize; 3]) -> FaceGeometry {
        let e = x[q] - x[p];
        let d = x[w] - x[p];
        let ee = e.norm_squared();
        let inv_ee = 1.0 / ee;
        let inv_le = inv_ee.sqrt();
        let big_n = e.cross(&d);
        let inv_area2 = 1.0 / big_n.norm();
        let n = big_n * inv_area2;
        let t = e * inv_le;
        let b = n.cross(&t);
        // h = |N| / |e|.
        let inv_h = inv_area2 / inv_le;
        let s = d.dot(&e) * inv_ee;
        let gw = e * inv_ee;
        let gq = (d - e * (2.0 * s)) * inv_ee;
        FaceGeometry {
            n,
            t,
            b,
            a: n * inv_h,
            s,
            grad_s: [-(gw + gq), gq, gw],
            inv_h2: inv_h * inv_h,
            inv_area2,
        }
    }
}
