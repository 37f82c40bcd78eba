//! Continuous collision detection: how far along a linear motion the cloth may go before a pair gets
//! closer than the thickness it must keep.
//!
//! IPC's line search (Li et al. 2020) never accepts a step that crosses a barrier, so every Newton step is
//! first cut to a time of impact `toi` in `[0, 1]` along `x(t) = x0 + t (x1 - x0)`. What is needed is a
//! **conservative** time, not an exact one: any `toi` before the first contact is safe, and a later
//! iteration moves on from there. Mesh pairs (point-triangle, edge-edge) use the additive CCD of Li,
//! Kaufman and Jiang 2021 ("Codimensional Incremental Potential Contact", ACM Transactions on Graphics
//! 40(4)): it advances along the motion by steps each of which provably cannot close the remaining gap
//! (a Lipschitz bound on the distance), and stops once the distance has lost 90% of its initial excess
//! over the thickness. Its only primitive is the squared distance of a configuration, so it reuses
//! [`crate::distance`] and its type classifiers, the functions the barrier differentiates; it allocates
//! nothing and typically needs a handful of distance evaluations, which matters at some `10^5` pairs per
//! Newton iteration. The algorithm follows the IPC Toolkit's `AdditiveCCD` (ipctk 1.6.1,
//! `ccd/additive_ccd.cpp`: the mean displacement subtracted, its `l_p` bound, its stopping test, its
//! `tmax` handling, its iteration cap) closely enough that drape's `toi` is ipctk's up to rounding.
//!
//! The analytic obstacles (a plane with a possibly rotating normal, a sphere) have gaps that are
//! elementary functions of `t`, so their times are computed in closed form (a line or a quadratic) or by
//! isolating the first root of a quartic; they return the first time the gap has fallen to the same
//! `1 - eta = 10%` of its initial value, so every kind of obstacle cuts a step with the same safety.
//!
//! Positions are in m, times are fractions of the step (dimensionless), distances are m.

// `!(x > 0.0)` is meant: it is also true for not-a-number, which must count as no clearance left
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use nalgebra::Vector3;

use crate::distance::{
    EdgeEdgeType, PointTriangleType, edge_edge_sq, edge_edge_type, point_point_sq,
    point_triangle_sq, point_triangle_type,
};

/// ipctk's AdditiveCCD conservative rescaling eta: a returned step closes at most this share of a pair's gap.
pub const CONSERVATIVE_RESCALING: f64 = 0.9;

/// The most additive steps one pair may take (ipctk 1.6.1's default for `AdditiveCCD`, 10^7). A pair
/// that reaches it returns the time reached so far, which is still conservative. Only a pair that moves
/// very far compared with its gap (`l_p / (d0 - xi)` of order 10^6 or more, such as a vertex sliding a
/// metre along a face 100 nm away) gets near it, and then costs up to 10^7 distance evaluations.
pub const MAX_ITERATIONS: u64 = 10_000_000;

/// Additive CCD of point p vs triangle t, p0/t0 at t=0 and p1/t1 at t=1; min_distance = the thickness xi (>= 0).
/// Some(toi) with 0 <= toi <= t_max: every time in [0, toi] keeps the distance above min_distance (the additive CCD's
/// conservative estimate, the same as ipctk's AdditiveCCD().point_triangle_ccd(p0,t00,t10,t20,p1,t01,t11,t21,min_distance=,tmax=)); None when no impact before t_max.
///
/// The motion is `p(t) = p0 + t dp`, `t_i(t) = t0_i + t dt_i` (m). With the mean displacement `(dp +
/// sum_i dt_i) / 4` subtracted from every displacement (the distance is unchanged by a common
/// translation), the closest point of the triangle moves at most `max_i |dt_i|` per unit time and the
/// point `|dp|`, so the distance `d(t)` is Lipschitz with
///
/// `l_p = |dp| + max_i |dt_i|`  (m per unit time).
///
/// From a time with distance `d`, the step `t_l = eta (d^2 - xi^2) / ((d + xi) l_p) = eta (d - xi) / l_p`
/// cannot bring the distance to `xi`. The steps are summed until the distance minus `xi` falls below the
/// gap `(1 - eta) (d0 - xi)`; the time before that last step is returned (Li, Kaufman, Jiang 2021,
/// additive CCD). `None` when the summed time passes `t_max` first, or when nothing moves relative to
/// anything else. A start at or below the thickness (or one whose distance is not a number, such as a
/// degenerate triangle) returns `Some(0.0)`; a negative `min_distance` counts as 0. A triangle whose
/// corners all move alike takes the exact path instead ([`point_static_triangle`]): the same stopping
/// rule, reached exactly.
pub fn point_triangle(
    p0: &Vector3<f64>,
    t0: [&Vector3<f64>; 3],
    p1: &Vector3<f64>,
    t1: [&Vector3<f64>; 3],
    min_distance: f64,
    t_max: f64,
) -> Option<f64> {
    point_triangle_closing(p0, t0, p1, t1, min_distance, t_max, CONSERVATIVE_RESCALING)
}

/// A point moving linearly from `p0` to `p1` against a triangle `t` that does not move: the first time
/// in `[0, t_max]` at which the distance minus `min_distance` has fallen to `(1 - eta)` of its start,
/// `None` if it never does. The same contract as [`point_triangle_closing`], found exactly: the distance
/// to a closed triangle (a convex set) is a convex function of `t` along a line, so Newton's method on
/// `d(t) - target` from `t = 0` approaches the first root from below (every tangent of a convex function
/// lies under it) and each iterate is a safe time. A point sliding along a face at a gap of 1e-12 m, which
/// costs additive CCD millions of steps, takes a handful.
pub fn point_static_triangle(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    t: [&Vector3<f64>; 3],
    min_distance: f64,
    t_max: f64,
    eta: f64,
) -> Option<f64> {
    let xi = min_distance.max(0.0);
    let dp = p1 - p0;
    // distance to the closed triangle and its derivative along the path at time s
    let eval = |s: f64| -> (f64, f64) {
        let p = p0 + dp * s;
        let ty = point_triangle_type(&p, t[0], t[1], t[2]);
        let c = match ty {
            PointTriangleType::Vertex(k) => *t[k as usize],
            PointTriangleType::Edge(k) => {
                let (a, b) = (t[k as usize], t[(k as usize + 1) % 3]);
                let e = b - a;
                a + e * ((p - a).dot(&e) / e.norm_squared())
            }
            PointTriangleType::Interior => {
                let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
                p - n * ((p - t[0]).dot(&n) / n.norm_squared())
            }
        };
        let r = p - c;
        let d = r.norm();
        (d, if d > 0.0 { r.dot(&dp) / d } else { 0.0 })
    };
    let (d0, _) = eval(0.0);
    if !(d0 > xi) {
        return Some(0.0);
    }
    if dp == Vector3::zeros() || !(t_max > 0.0) {
        return None;
    }
    let target = xi + (1.0 - eta) * (d0 - xi);
    let mut s = 0.0;
    for _ in 0..100 {
        let (d, slope) = eval(s);
        let g = d - target;
        if !(g > 0.0) {
            return Some(s); // at the root to rounding (the iterates stay below it)
        }
        if !(slope < 0.0) {
            return None; // convex and not decreasing: never reaches the target
        }
        let next = s - g / slope;
        if next > t_max {
            return None; // the root is beyond the next iterate, beyond t_max
        }
        if next - s <= 1e-15 * next.max(1e-300) {
            return Some(s);
        }
        s = next;
    }
    Some(s)
}

/// [`point_triangle`] with the share `eta` (in `(0, 1)`) of the gap a step may close in place of
/// [`CONSERVATIVE_RESCALING`]: close to 1, whether the path stays admissible at all.
pub fn point_triangle_closing(
    p0: &Vector3<f64>,
    t0: [&Vector3<f64>; 3],
    p1: &Vector3<f64>,
    t1: [&Vector3<f64>; 3],
    min_distance: f64,
    t_max: f64,
    eta: f64,
) -> Option<f64> {
    // a triangle that does not turn or deform (all corners moving alike): the point's motion relative
    // to it is a straight line against a fixed convex set, solved exactly
    let dt = t1[0] - t0[0];
    if t1[1] - t0[1] == dt && t1[2] - t0[2] == dt {
        let relative = p1 - dt;
        return point_static_triangle(p0, &relative, t0, min_distance, t_max, eta);
    }
    let xi = min_distance.max(0.0);
    let x = [*p0, *t0[0], *t0[1], *t0[2]];
    let d2 = point_triangle_distance_sq(&x);
    if !(d2 > xi * xi) {
        return Some(0.0);
    }
    let mut dx = [p1 - p0, t1[0] - t0[0], t1[1] - t0[1], t1[2] - t0[2]];
    subtract_mean(&mut dx);
    let l_p = dx[0].norm()
        + dx[1]
            .norm_squared()
            .max(dx[2].norm_squared())
            .max(dx[3].norm_squared())
            .sqrt();
    if l_p == 0.0 {
        return None;
    }
    additive(x, &dx, d2, point_triangle_distance_sq, l_p, xi, t_max, eta)
}

/// Additive CCD of edge `a = (a0, a1)` against edge `b = (b0, b1)`, `a0`/`b0` the ends at `t = 0` and
/// `a1`/`b1` at `t = 1` (m); `min_distance` the thickness `xi` (m, >= 0). The same contract as
/// [`point_triangle`] (ipctk's `AdditiveCCD().edge_edge_ccd(ea0_t0, ea1_t0, eb0_t0, eb1_t0, ea0_t1,
/// ea1_t1, eb0_t1, eb1_t1, min_distance=, tmax=)`).
///
/// With the mean of the four displacements subtracted, the closest point of each edge moves at most as
/// fast as its faster end, so
///
/// `l_p = max(|da_0|, |da_1|) + max(|db_0|, |db_1|)`  (m per unit time)
///
/// bounds the rate of change of the distance, and the steps are those of [`point_triangle`] (Li,
/// Kaufman, Jiang 2021, additive CCD). As in ipctk, a line-line distance (both closest points interior)
/// of nearly parallel edges (`|u x v|^2 < 1e-8 |u|^2 |v|^2`) that comes out at or below `xi` during the
/// advance is taken for rounding and replaced by the smallest end-to-end distance; unlike ipctk, which
/// does so for any line-line distance, every other distance at or below `xi` stops the advance where it
/// is (a real contact: an edge wrapped around another at a 2e-11 m gap went through it otherwise).
pub fn edge_edge(
    a0: [&Vector3<f64>; 2],
    b0: [&Vector3<f64>; 2],
    a1: [&Vector3<f64>; 2],
    b1: [&Vector3<f64>; 2],
    min_distance: f64,
    t_max: f64,
) -> Option<f64> {
    edge_edge_closing(a0, b0, a1, b1, min_distance, t_max, CONSERVATIVE_RESCALING)
}

/// [`edge_edge`] with the share `eta` of the gap a step may close in place of
/// [`CONSERVATIVE_RESCALING`].
pub fn edge_edge_closing(
    a0: [&Vector3<f64>; 2],
    b0: [&Vector3<f64>; 2],
    a1: [&Vector3<f64>; 2],
    b1: [&Vector3<f64>; 2],
    min_distance: f64,
    t_max: f64,
    eta: f64,
) -> Option<f64> {
    let xi = min_distance.max(0.0);
    let x = [*a0[0], *a0[1], *b0[0], *b0[1]];
    let d2 = edge_edge_distance_sq(&x);
    if !(d2 > xi * xi) {
        return Some(0.0);
    }
    let mut dx = [a1[0] - a0[0], a1[1] - a0[1], b1[0] - b0[0], b1[1] - b0[1]];
    subtract_mean(&mut dx);
    let l_p = dx[0].norm_squared().max(dx[1].norm_squared()).sqrt()
        + dx[2].norm_squared().max(dx[3].norm_squared()).sqrt();
    if l_p == 0.0 {
        return None;
    }
    let xi2 = xi * xi;
    let distance = |x: &[Vector3<f64>; 4]| {
        let ty = edge_edge_type(&x[0], &x[1], &x[2], &x[3]);
        let d2 = edge_edge_sq([&x[0], &x[1]], [&x[2], &x[3]], ty);
        // Only nearly parallel lines, whose line-line distance is ill-conditioned, are read as rounding:
        // between edges at an angle a line-line distance at the thickness is a real contact (ipctk reads
        // every such case as rounding, which let a cloth edge wrapped around an obstacle's edge at a
        // 2e-11 m gap pass through it).
        let (u, v) = (x[1] - x[0], x[3] - x[2]);
        let nearly_parallel =
            u.cross(&v).norm_squared() < 1e-8 * u.norm_squared() * v.norm_squared();
        if d2 - xi2 <= 0.0 && ty == EdgeEdgeType::Interior && nearly_parallel {
            point_point_sq(&x[0], &x[2])
                .min(point_point_sq(&x[0], &x[3]))
                .min(point_point_sq(&x[1], &x[2]))
                .min(point_point_sq(&x[1], &x[3]))
        } else {
            d2
        }
    };
    additive(x, &dx, d2, distance, l_p, xi, t_max, eta)
}

/// A point against a plane: the plane's point q and unit normal n move from (q0, n0) to (q1, n1) with q linear and n = normalize((1-t) n0 + t n1);
/// the gap g(t) = n(t).(p(t) - q(t)) - min_distance. Returns the first t in [0, t_max] at which the gap has fallen to (1 - CONSERVATIVE_RESCALING) of g(0)
/// (so the same safety as additive CCD: never closer than 10% of the initial gap), None if it never falls that far before t_max.
/// Closed form when n0 == n1 (g linear in t); a provably conservative method otherwise (e.g. conservative advancement with a Lipschitz bound of g).
///
/// Positions in m; `n0`, `n1` are normalised first (a zero or non-finite normal returns `Some(0.0)`, as
/// does a start with `g(0) <= 0`). With `r(t) = p(t) - q(t) = r0 + t dr`, `m(t) = n0 + t (n1 - n0)` and
/// the target gap `c = (1 - eta) g(0)`:
///
/// * `n0 == n1`: `g(t) = g(0) + t n0 . dr`, and `t = -eta g(0) / (n0 . dr)` when the slope is negative.
/// * otherwise `g(t) = h(t) / |m(t)| - xi` with `h = m . r` quadratic in `t`. `g(t) <= c` is `h(t) <= k
///   |m(t)|` with `k = xi + c > 0`; multiplying `f = h - k |m|` by `h + k |m|` gives the quartic `Q(t) =
///   h(t)^2 - k^2 |m(t)|^2`. Since `f(0) > 0`, the first root of `Q` in `[0, t_max]` is the first root
///   of `f` (where `h + k |m|` vanished first, `f = -2 k |m|` would already be negative), and it is
///   found exactly: the critical points of `Q` (roots of the cubic `Q'`, isolated the same way through
///   `Q''`) split `[0, t_max]` into intervals where `Q` is monotone, and the first interval whose end has
///   `Q <= 0` is bisected down to adjacent floating-point numbers, returning the end where `Q > 0`
///   (the safe side). If the normal passes through zero (`n1 = -n0`), `h` and `|m|` vanish together,
///   `Q` has a root there, and the time returned comes before it.
///
/// Most calls return `None` without the quartic: `|g'| <= |n1 - n0| max_t |r(t)| / min_t |m(t)| + |dr| =:
/// L` (from `n' = (I - n n^T) m' / |m|`), so when `L t_max < eta g(0)` the gap cannot fall that far.
/// The stopping rule, `(1 - eta)` of the initial gap with `eta` = [`CONSERVATIVE_RESCALING`], is the
/// additive CCD's (Li, Kaufman, Jiang 2021), here reached exactly rather than by steps.
#[allow(clippy::too_many_arguments)] // start and end of each moving quantity, as the callers hold them
pub fn point_plane(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
    n0: &Vector3<f64>,
    n1: &Vector3<f64>,
    min_distance: f64,
    t_max: f64,
) -> Option<f64> {
    point_plane_closing(
        p0,
        p1,
        q0,
        q1,
        n0,
        n1,
        min_distance,
        t_max,
        CONSERVATIVE_RESCALING,
    )
}

/// [`point_plane`] with the share `eta` of the gap a step may close in place of
/// [`CONSERVATIVE_RESCALING`] (`eta` close to 1: whether the path stays admissible at all).
#[allow(clippy::too_many_arguments)]
pub fn point_plane_closing(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
    n0: &Vector3<f64>,
    n1: &Vector3<f64>,
    min_distance: f64,
    t_max: f64,
    eta: f64,
) -> Option<f64> {
    let xi = min_distance.max(0.0);
    let (l0, l1) = (n0.norm(), n1.norm());
    if !(l0 > 0.0 && l0.is_finite() && l1 > 0.0 && l1.is_finite()) {
        return Some(0.0);
    }
    let (n0, n1) = (n0 / l0, n1 / l1);
    let r0 = p0 - q0;
    let dr = (p1 - q1) - r0;
    let g0 = n0.dot(&r0) - xi;
    if !(g0 > 0.0) {
        return Some(0.0);
    }
    if !(t_max > 0.0) {
        return None;
    }
    let dn = n1 - n0;
    if dn == Vector3::zeros() {
        let slope = n0.dot(&dr);
        if !(slope < 0.0) {
            return None;
        }
        let t = -eta * g0 / slope;
        return (t <= t_max).then_some(t);
    }
    // |m(t)|^2 = m0 + m1 t + m2 t^2, convex; its minimum over [0, t_max]
    let (m0, m1, m2) = (n0.norm_squared(), 2.0 * n0.dot(&dn), dn.norm_squared());
    let t_min = (-m1 / (2.0 * m2)).clamp(0.0, t_max);
    let m_min2 = m0 + t_min * (m1 + t_min * m2);
    let r_max = r0.norm().max((r0 + dr * t_max).norm());
    if m_min2 > 0.0 {
        let lipschitz = dn.norm() * r_max / m_min2.sqrt() + dr.norm();
        if lipschitz * t_max < eta * g0 {
            return None;
        }
    }
    // Q(t) = h(t)^2 - k^2 |m(t)|^2, h(t) = h0 + h1 t + h2 t^2
    let k = xi + (1.0 - eta) * g0;
    let (h0, h1, h2) = (n0.dot(&r0), n0.dot(&dr) + dn.dot(&r0), dn.dot(&dr));
    let k2 = k * k;
    let q = [
        h0 * h0 - k2 * m0,
        2.0 * h0 * h1 - k2 * m1,
        h1 * h1 + 2.0 * h0 * h2 - k2 * m2,
        2.0 * h1 * h2,
        h2 * h2,
    ];
    first_nonpositive(&q, t_max)
}

/// A point against a sphere of `radius` whose centre moves linearly c0 -> c1; gap = |p(t) - c(t)| - radius - min_distance, same semantics (closed form: a quadratic).
///
/// With `r(t) = p(t) - c(t) = r0 + t dr` (m) and `s = radius + xi + (1 - eta) g(0)` the distance at which
/// the gap is down to `1 - eta` of its start, the time solves `|r0 + t dr|^2 = s^2`, that is `a t^2 + 2 b
/// t + c = 0` with `a = |dr|^2`, `b = r0 . dr`, `c = |r0|^2 - s^2 = eta g(0) (|r0| + s) > 0`. It has a
/// root in `t > 0` only when `b < 0` and `b^2 >= a c`; the first one is `t = c / (-b + sqrt(b^2 - a c))`
/// (the form without cancellation). `Some(0.0)` when the start has `g(0) <= 0`. The stopping rule is the
/// additive CCD's (Li, Kaufman, Jiang 2021), reached exactly.
pub fn point_sphere(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    c0: &Vector3<f64>,
    c1: &Vector3<f64>,
    radius: f64,
    min_distance: f64,
    t_max: f64,
) -> Option<f64> {
    point_sphere_closing(
        p0,
        p1,
        c0,
        c1,
        radius,
        min_distance,
        t_max,
        CONSERVATIVE_RESCALING,
    )
}

/// [`point_sphere`] with the share `eta` of the gap a step may close in place of
/// [`CONSERVATIVE_RESCALING`].
#[allow(clippy::too_many_arguments)]
pub fn point_sphere_closing(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    c0: &Vector3<f64>,
    c1: &Vector3<f64>,
    radius: f64,
    min_distance: f64,
    t_max: f64,
    eta: f64,
) -> Option<f64> {
    let xi = min_distance.max(0.0);
    let r0 = p0 - c0;
    let dr = (p1 - c1) - r0;
    let len0 = r0.norm();
    let g0 = len0 - radius - xi;
    if !(g0 > 0.0) {
        return Some(0.0);
    }
    let s = radius + xi + (1.0 - eta) * g0;
    let (a, b, c) = (dr.norm_squared(), r0.dot(&dr), eta * g0 * (len0 + s));
    if !(b < 0.0) {
        return None;
    }
    let disc = b * b - a * c;
    if !(disc >= 0.0) {
        return None;
    }
    let t = c / (-b + disc.sqrt());
    (t <= t_max).then_some(t)
}

/// `|p - T|^2` of the stencil `[p, t0, t1, t2]`, its type classified from the positions.
#[inline]
fn point_triangle_distance_sq(x: &[Vector3<f64>; 4]) -> f64 {
    let ty = point_triangle_type(&x[0], &x[1], &x[2], &x[3]);
    point_triangle_sq(&x[0], [&x[1], &x[2], &x[3]], ty)
}

/// The squared distance between the edges of the stencil `[a0, a1, b0, b1]`, without ipctk's fallback
/// (what decides whether the start is admissible).
#[inline]
fn edge_edge_distance_sq(x: &[Vector3<f64>; 4]) -> f64 {
    let ty = edge_edge_type(&x[0], &x[1], &x[2], &x[3]);
    edge_edge_sq([&x[0], &x[1]], [&x[2], &x[3]], ty)
}

/// Subtracts the mean `(1/N) sum_i dx_i` from every displacement (summed in order, then divided, as ipctk
/// does, so the rounding is the same).
#[inline]
fn subtract_mean<const N: usize>(dx: &mut [Vector3<f64>; N]) {
    let mut mean = Vector3::zeros();
    for d in dx.iter() {
        mean += d;
    }
    mean /= N as f64;
    for d in dx.iter_mut() {
        *d -= mean;
    }
}

/// The additive advance (Li, Kaufman, Jiang 2021) of the stencil `x` along `dx` (the displacements with
/// their mean removed) from squared distance `d2 > xi^2`, with the Lipschitz bound `l_p > 0` of the
/// distance along `dx`: steps `t_l = eta (d^2 - xi^2) / ((d + xi) l_p)` until `(d^2 - xi^2) / (d + xi)`
/// (which is `d - xi`) falls below `gap = (1 - eta) (d0 - xi)` after a step other than the first, returning
/// the time before that step; `None` once the time passes `t_max`. A distance that is not a number or
/// not above `xi` (which only rounding of a failed bound can produce) stops the advance where it is.
#[inline]
#[allow(clippy::too_many_arguments)]
fn additive<const N: usize>(
    x: [Vector3<f64>; N],
    dx: &[Vector3<f64>; N],
    d2: f64,
    distance_sq: impl Fn(&[Vector3<f64>; N]) -> f64,
    l_p: f64,
    xi: f64,
    t_max: f64,
    eta: f64,
) -> Option<f64> {
    let xi2 = xi * xi;
    let mut d = d2.sqrt();
    let mut excess = d2 - xi2;
    let gap = (1.0 - eta) * excess / (d + xi);
    let mut toi = 0.0;
    let start = x;
    let mut x = x;
    for _ in 0..MAX_ITERATIONS {
        let step = eta * excess / ((d + xi) * l_p);
        if toi == 0.0 && step > t_max {
            // the first safe step already passes t_max: the answer below is None whatever the distance
            // there (the stop needs toi > 0), so it is not computed (most candidate pairs end here)
            return None;
        }
        // the positions at toi + step from the start, not by summing the steps: a pair a few 1e-11 m
        // apart takes 1e5 and more steps, whose sum drifted the stencil by its own gap (ipctk sums)
        for ((xk, x0), dk) in x.iter_mut().zip(&start).zip(dx) {
            *xk = x0 + dk * (toi + step);
        }
        let d2 = distance_sq(&x);
        d = d2.sqrt();
        excess = d2 - xi2;
        if toi > 0.0 && excess / (d + xi) < gap {
            break;
        }
        if !(excess > 0.0) {
            return Some(toi);
        }
        toi += step;
        if toi > t_max {
            return None;
        }
    }
    Some(toi)
}

/// The first `t` in `(0, t_max]` with `P(t) <= 0` for the polynomial `P(t) = sum_i p[i] t^i` of degree
/// at most 4 with `P(0) > 0`, rounded down to the last floating-point time where `P > 0`; `None` when
/// `P > 0` on the whole interval.
fn first_nonpositive(p: &[f64; 5], t_max: f64) -> Option<f64> {
    // breakpoints: 0, the critical points of P in (0, t_max), t_max; P is monotone between them
    let dp = derivative(p);
    let mut crit = [0.0f64; 3];
    let n_crit = roots_in(&dp, t_max, &mut crit);
    let mut lo = 0.0;
    for &hi in crit[..n_crit].iter().chain(std::iter::once(&t_max)) {
        if hi <= lo {
            continue;
        }
        if horner(p, hi) <= 0.0 {
            return Some(bisect(p, lo, hi));
        }
        lo = hi;
    }
    None
}

/// The real roots in `(0, t_max)` of the polynomial `p` (coefficients by ascending power, degree at most
/// 3 as used, any length below 5), ascending, written to `out`; returns how many. Each root is isolated
/// between consecutive critical points (the roots of `p'`, found the same way, down to a line) and
/// bisected; a critical point where `p` vanishes counts as a root.
fn roots_in<const M: usize>(p: &[f64; M], t_max: f64, out: &mut [f64; 3]) -> usize {
    // degree of p
    let mut deg = M - 1;
    while deg > 0 && p[deg] == 0.0 {
        deg -= 1;
    }
    if deg == 0 {
        return 0;
    }
    let mut crit = [0.0f64; 3];
    let n_crit = if deg == 1 {
        0
    } else {
        let mut q = [0.0f64; 4];
        for i in 1..=deg.min(3) {
            q[i - 1] = p[i] * i as f64;
        }
        roots_in(&q, t_max, &mut crit)
    };
    let mut n = 0;
    let mut lo = 0.0;
    let mut p_lo = horner(p, lo);
    for &hi in crit[..n_crit].iter().chain(std::iter::once(&t_max)) {
        if hi <= lo {
            continue;
        }
        let p_hi = horner(p, hi);
        let root = if p_lo == 0.0 {
            None // counted at the end of the previous interval (or it is t = 0)
        } else if p_hi == 0.0 {
            (hi < t_max).then_some(hi)
        } else if (p_lo < 0.0) != (p_hi < 0.0) {
            Some(bisect_sign(p, lo, hi, p_lo < 0.0))
        } else {
            None
        };
        if let Some(r) = root {
            if n < out.len() {
                out[n] = r;
                n += 1;
            }
        }
        lo = hi;
        p_lo = p_hi;
    }
    n
}

/// `p(t)` by Horner's rule.
#[inline]
fn horner<const M: usize>(p: &[f64; M], t: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, &c| acc * t + c)
}

/// The coefficients of `p'` (degree 3) of `p` (degree 4).
fn derivative(p: &[f64; 5]) -> [f64; 4] {
    [p[1], 2.0 * p[2], 3.0 * p[3], 4.0 * p[4]]
}

/// The largest floating-point `t` in `[lo, hi)` found by bisection with `p(t) > 0`, given `p(lo) > 0` and
/// `p(hi) <= 0`.
fn bisect(p: &[f64; 5], mut lo: f64, mut hi: f64) -> f64 {
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return lo;
        }
        if horner(p, mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
}

/// A root of `p` in `(lo, hi)` by bisection, given a sign change (`negative_at_lo` says which).
fn bisect_sign<const M: usize>(
    p: &[f64; M],
    mut lo: f64,
    mut hi: f64,
    negative_at_lo: bool,
) -> f64 {
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return mid;
        }
        let v = horner(p, mid);
        if v == 0.0 {
            return mid;
        }
        if (v < 0.0) == negative_at_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
}
