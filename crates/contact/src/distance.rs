//! Distances between primitives: which feature is closest (the distance *type*, decided in `f64`), and
//! the squared distance of each type as one function generic over the scalar.
//!
//! A point-triangle or edge-edge distance is piecewise: the closest point may be inside a face, on an
//! edge or at a vertex, and each case is a different smooth function of the positions. As in IPC (Li et
//! al. 2020, section 4.2) and the IPC Toolkit (`distance/distance_type.cpp`, whose case logic these
//! classifiers follow so that drape and ipctk pick the same case on the same configuration), the case is
//! chosen from the positions in `f64` and the distance of that case is then differentiated as a smooth
//! function: every formula below is written once, for `f64` and for num-dual's dual numbers alike.
//! Distances are **squared** throughout (m^2): IPC's barrier acts on `d^2`, which is polynomial in the
//! positions for every case but the two projections, and rational there.

use drape_energy::Scalar;
use nalgebra::Vector3;

/// Which feature of a triangle `(t0, t1, t2)` is closest to a point (ipctk's `PointTriangleDistanceType`).
/// Edge `k` joins `t_k` and `t_{k+1 mod 3}`: edge 0 is `(t0, t1)`, edge 1 `(t1, t2)`, edge 2 `(t2, t0)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PointTriangleType {
    /// Vertex `t_k` (`P_T0`, `P_T1`, `P_T2`): a point-point distance.
    Vertex(u8),
    /// The interior of edge `k` (`P_E0`, `P_E1`, `P_E2`): a point-line distance.
    Edge(u8),
    /// The interior of the face (`P_T`): the distance to its plane.
    Interior,
}

/// Which feature of an edge `(e0, e1)` is closest to a point (ipctk's `PointEdgeDistanceType`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PointEdgeType {
    /// End `e_k` (`P_E0`, `P_E1`).
    Vertex(u8),
    /// The interior (`P_E`): the distance to the edge's line.
    Interior,
}

/// Which features of two edges `a = (ea0, ea1)` and `b = (eb0, eb1)` are closest (ipctk's
/// `EdgeEdgeDistanceType`, its nine cases).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EdgeEdgeType {
    /// End `ea_i` and end `eb_j` (`EA0_EB0` .. `EA1_EB1`).
    Vertices(u8, u8),
    /// End `ea_i` and the interior of `b` (`EA0_EB`, `EA1_EB`).
    VertexOfA(u8),
    /// The interior of `a` and end `eb_j` (`EA_EB0`, `EA_EB1`).
    VertexOfB(u8),
    /// Both interiors (`EA_EB`): the distance between the two lines.
    Interior,
}

/// Edges whose `|u x v|^2` is below this share of `|u|^2 |v|^2` (`sin^2` of the angle between them)
/// are classified as parallel, by the projection of `b`'s ends on `a` (ipctk's relative threshold).
pub const PARALLEL_THRESHOLD: f64 = 2.5e-16;

/// The closest feature of the edge `(e0, e1)` to `p`: the parameter of `p`'s projection on the line,
/// clamped to an end when it falls outside `[0, 1]`. A degenerate edge reports its first end.
pub fn point_edge_type(p: &Vector3<f64>, e0: &Vector3<f64>, e1: &Vector3<f64>) -> PointEdgeType {
    let e = e1 - e0;
    let length2 = e.norm_squared();
    if length2 == 0.0 {
        return PointEdgeType::Vertex(0);
    }
    let ratio = e.dot(&(p - e0)) / length2;
    if ratio < 0.0 {
        PointEdgeType::Vertex(0)
    } else if ratio > 1.0 {
        PointEdgeType::Vertex(1)
    } else {
        PointEdgeType::Interior
    }
}

/// The closest feature of the triangle `(t0, t1, t2)` to `p`.
///
/// For each edge `k` (from `a = t_k` to `b = t_{k+1}`), `p - a` is written in the basis `(b - a, (b - a) x
/// n)`, `n` the face normal: its first coordinate is the parameter along the edge and its second is
/// positive on the outer side. The point is in the edge's region when the parameter is in `(0, 1)` and it
/// is outside; in a vertex's region when it is past the end of both edges that meet there; otherwise
/// over the face. (The same regions, tested in the same order, as ipctk.)
pub fn point_triangle_type(
    p: &Vector3<f64>,
    t0: &Vector3<f64>,
    t1: &Vector3<f64>,
    t2: &Vector3<f64>,
) -> PointTriangleType {
    let normal = (t1 - t0).cross(&(t2 - t0));
    let corners = [t0, t1, t2];
    let mut param = [[0.0f64; 2]; 3];
    for k in 0..3 {
        let (a, b) = (corners[k], corners[(k + 1) % 3]);
        let r0 = b - a;
        let r1 = r0.cross(&normal);
        // (B B^T) y = B (p - a) with the rows of B being r0, r1
        let (m00, m01, m11) = (r0.dot(&r0), r0.dot(&r1), r1.dot(&r1));
        let q = p - a;
        let (b0, b1) = (r0.dot(&q), r1.dot(&q));
        let det = m00 * m11 - m01 * m01;
        param[k] = [(m11 * b0 - m01 * b1) / det, (m00 * b1 - m01 * b0) / det];
        if param[k][0] > 0.0 && param[k][0] < 1.0 && param[k][1] >= 0.0 {
            return PointTriangleType::Edge(k as u8);
        }
    }
    if param[0][0] <= 0.0 && param[2][0] >= 1.0 {
        PointTriangleType::Vertex(0)
    } else if param[1][0] <= 0.0 && param[0][0] >= 1.0 {
        PointTriangleType::Vertex(1)
    } else if param[2][0] <= 0.0 && param[1][0] >= 1.0 {
        PointTriangleType::Vertex(2)
    } else {
        PointTriangleType::Interior
    }
}

/// The closest features of the edges `a = (ea0, ea1)` and `b = (eb0, eb1)`: the closest points of the two
/// lines, clamped to the segments (Eberly's / geomalgorithms' case analysis as ipctk writes it), with
/// nearly parallel edges (below [`PARALLEL_THRESHOLD`]) classified by [`edge_edge_parallel_type`].
pub fn edge_edge_type(
    ea0: &Vector3<f64>,
    ea1: &Vector3<f64>,
    eb0: &Vector3<f64>,
    eb1: &Vector3<f64>,
) -> EdgeEdgeType {
    let u = ea1 - ea0;
    let v = eb1 - eb0;
    let w = ea0 - eb0;
    let a = u.norm_squared();
    let b = u.dot(&v);
    let c = v.norm_squared();
    let d = u.dot(&w);
    let e = v.dot(&w);
    let big_d = a * c - b * b;
    if a == 0.0 && c == 0.0 {
        return EdgeEdgeType::Vertices(0, 0);
    } else if a == 0.0 {
        return EdgeEdgeType::VertexOfA(0);
    } else if c == 0.0 {
        return EdgeEdgeType::VertexOfB(0);
    }
    let parallel_tolerance = PARALLEL_THRESHOLD * a * c;
    let cross2 = u.cross(&v).norm_squared();
    if cross2 < parallel_tolerance {
        return edge_edge_parallel_type(ea0, ea1, eb0, eb1);
    }
    let mut default = EdgeEdgeType::Interior;
    let s_n = b * e - c * d;
    let (t_n, t_d);
    if s_n <= 0.0 {
        (t_n, t_d) = (e, c);
        default = EdgeEdgeType::VertexOfA(0);
    } else if s_n >= big_d {
        (t_n, t_d) = (e + b, c);
        default = EdgeEdgeType::VertexOfA(1);
    } else {
        let (mut tn, mut td) = (a * e - b * d, big_d);
        if tn > 0.0 && tn < td && cross2 < parallel_tolerance {
            // nearly parallel (unreachable after the test above; kept as ipctk has it)
            if s_n < big_d / 2.0 {
                (tn, td) = (e, c);
                default = EdgeEdgeType::VertexOfA(0);
            } else {
                (tn, td) = (e + b, c);
                default = EdgeEdgeType::VertexOfA(1);
            }
        }
        (t_n, t_d) = (tn, td);
    }
    if t_n <= 0.0 {
        if -d <= 0.0 {
            EdgeEdgeType::Vertices(0, 0)
        } else if -d >= a {
            EdgeEdgeType::Vertices(1, 0)
        } else {
            EdgeEdgeType::VertexOfB(0)
        }
    } else if t_n >= t_d {
        if -d + b <= 0.0 {
            EdgeEdgeType::Vertices(0, 1)
        } else if -d + b >= a {
            EdgeEdgeType::Vertices(1, 1)
        } else {
            EdgeEdgeType::VertexOfB(1)
        }
    } else {
        default
    }
}

/// The closest features of two (nearly) parallel edges, from the parameters `alpha`, `beta` of `eb0`
/// and `eb1` projected on `a`'s line. Never [`EdgeEdgeType::Interior`]: the distance between parallel
/// lines is not a function of the line-line formula (its denominator vanishes).
pub fn edge_edge_parallel_type(
    ea0: &Vector3<f64>,
    ea1: &Vector3<f64>,
    eb0: &Vector3<f64>,
    eb1: &Vector3<f64>,
) -> EdgeEdgeType {
    let ea = ea1 - ea0;
    let alpha = (eb0 - ea0).dot(&ea) / ea.norm_squared();
    let beta = (eb1 - ea0).dot(&ea) / ea.norm_squared();
    // 0: end 0, 1: end 1, 2: the interior
    let (eac, ebc) = if alpha < 0.0 {
        (
            if (0.0..=1.0).contains(&beta) { 2 } else { 0 },
            if beta <= alpha {
                0
            } else if beta <= 1.0 {
                1
            } else {
                2
            },
        )
    } else if alpha > 1.0 {
        (
            if (0.0..=1.0).contains(&beta) { 2 } else { 1 },
            if beta >= alpha {
                0
            } else if 0.0 <= beta {
                1
            } else {
                2
            },
        )
    } else {
        (2, 0)
    };
    match (eac, ebc) {
        (2, 2) => EdgeEdgeType::VertexOfA(0), // degenerate; ipctk asserts it cannot happen
        (2, j) => EdgeEdgeType::VertexOfB(j),
        (i, 2) => EdgeEdgeType::VertexOfA(i),
        (i, j) => EdgeEdgeType::Vertices(i, j),
    }
}

/// `|p - q|^2`.
#[inline]
pub fn point_point_sq<T: Scalar>(p: &Vector3<T>, q: &Vector3<T>) -> T {
    (p - q).norm_squared()
}

/// The squared distance from `p` to the line through `e0` and `e1`: `|(e0 - p) x (e1 - p)|^2 / |e1 -
/// e0|^2`.
#[inline]
pub fn point_line_sq<T: Scalar>(p: &Vector3<T>, e0: &Vector3<T>, e1: &Vector3<T>) -> T {
    (e0 - p).cross(&(e1 - p)).norm_squared() / (e1 - e0).norm_squared()
}

/// The squared distance from `p` to the plane of `(t0, t1, t2)`: `((p - t0) . n)^2 / |n|^2` with `n = (t1
/// - t0) x (t2 - t0)`.
#[inline]
pub fn point_plane_sq<T: Scalar>(
    p: &Vector3<T>,
    t0: &Vector3<T>,
    t1: &Vector3<T>,
    t2: &Vector3<T>,
) -> T {
    let n = (t1 - t0).cross(&(t2 - t0));
    let s = (p - t0).dot(&n);
    s * s / n.norm_squared()
}

/// The squared distance between the lines of `a` and `b`: `((eb0 - ea0) . n)^2 / |n|^2` with `n = (ea1 -
/// ea0) x (eb1 - eb0)`.
#[inline]
pub fn line_line_sq<T: Scalar>(
    ea0: &Vector3<T>,
    ea1: &Vector3<T>,
    eb0: &Vector3<T>,
    eb1: &Vector3<T>,
) -> T {
    let n = (ea1 - ea0).cross(&(eb1 - eb0));
    let s = (eb0 - ea0).dot(&n);
    s * s / n.norm_squared()
}

/// The squared point-edge distance of type `ty`.
#[inline]
pub fn point_edge_sq<T: Scalar>(
    p: &Vector3<T>,
    e0: &Vector3<T>,
    e1: &Vector3<T>,
    ty: PointEdgeType,
) -> T {
    match ty {
        PointEdgeType::Vertex(0) => point_point_sq(p, e0),
        PointEdgeType::Vertex(_) => point_point_sq(p, e1),
        PointEdgeType::Interior => point_line_sq(p, e0, e1),
    }
}

/// The squared point-triangle distance of type `ty`.
#[inline]
pub fn point_triangle_sq<T: Scalar>(
    p: &Vector3<T>,
    t: [&Vector3<T>; 3],
    ty: PointTriangleType,
) -> T {
    match ty {
        PointTriangleType::Vertex(k) => point_point_sq(p, t[k as usize]),
        PointTriangleType::Edge(k) => point_line_sq(p, t[k as usize], t[(k as usize + 1) % 3]),
        PointTriangleType::Interior => point_plane_sq(p, t[0], t[1], t[2]),
    }
}

/// The squared edge-edge distance of type `ty`.
#[inline]
pub fn edge_edge_sq<T: Scalar>(a: [&Vector3<T>; 2], b: [&Vector3<T>; 2], ty: EdgeEdgeType) -> T {
    match ty {
        EdgeEdgeType::Vertices(i, j) => point_point_sq(a[i as usize], b[j as usize]),
        EdgeEdgeType::VertexOfA(i) => point_line_sq(a[i as usize], b[0], b[1]),
        EdgeEdgeType::VertexOfB(j) => point_line_sq(b[j as usize], a[0], a[1]),
        EdgeEdgeType::Interior => line_line_sq(a[0], a[1], b[0], b[1]),
    }
}

/// `|(ea1 - ea0) x (eb1 - eb0)|^2` (m^4): what the edge-edge mollifier reads.
#[inline]
pub fn edge_edge_cross_sq<T: Scalar>(
    ea0: &Vector3<T>,
    ea1: &Vector3<T>,
    eb0: &Vector3<T>,
    eb1: &Vector3<T>,
) -> T {
    (ea1 - ea0).cross(&(eb1 - eb0)).norm_squared()
}

/// The mollifier's threshold of an edge pair, from the edges at rest: `eps_x = 1e-3 |ea|^2 |eb|^2`
/// (m^4; Li et al. 2020, section 4.3).
pub fn edge_edge_mollifier_threshold(
    ea0: &Vector3<f64>,
    ea1: &Vector3<f64>,
    eb0: &Vector3<f64>,
    eb1: &Vector3<f64>,
) -> f64 {
    1.0e-3 * (ea1 - ea0).norm_squared() * (eb1 - eb0).norm_squared()
}

/// The edge-edge mollifier `m(x) = (2 - x / eps_x) (x / eps_x)` for `x < eps_x`, else 1, of `x = |(ea1 -
/// ea0) x (eb1 - eb0)|^2`. A pair of nearly parallel edges switches between distance types (and the
/// line-line distance itself degenerates); multiplying its barrier by `m`, which is 0 for parallel edges
/// and 1 once they are far from parallel (C1 at `eps_x`), makes the sum over pairs continuous.
#[inline]
pub fn edge_edge_mollifier<T: Scalar>(x: T, eps_x: f64) -> T {
    if x.re() < eps_x {
        let r = x / eps_x;
        (-r + 2.0) * r
    } else {
        T::one()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    #[test]
    fn point_triangle_regions_are_the_closest_features() {
        let (t0, t1, t2) = (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0));
        let cases = [
            (v(0.2, 0.2, 0.3), PointTriangleType::Interior),
            (v(0.5, -0.4, 0.1), PointTriangleType::Edge(0)),
            (v(0.6, 0.6, -0.2), PointTriangleType::Edge(1)),
            (v(-0.3, 0.5, 0.0), PointTriangleType::Edge(2)),
            (v(-0.2, -0.3, 0.4), PointTriangleType::Vertex(0)),
            (v(1.5, -0.1, 0.0), PointTriangleType::Vertex(1)),
            (v(-0.1, 1.4, 0.2), PointTriangleType::Vertex(2)),
        ];
        for (p, expected) in cases {
            let ty = point_triangle_type(&p, &t0, &t1, &t2);
            assert_eq!(ty, expected, "{p:?}");
            // the chosen case is the smallest of the seven candidate distances
            let all = [
                PointTriangleType::Interior,
                PointTriangleType::Edge(0),
                PointTriangleType::Edge(1),
                PointTriangleType::Edge(2),
                PointTriangleType::Vertex(0),
                PointTriangleType::Vertex(1),
                PointTriangleType::Vertex(2),
            ];
            let d = point_triangle_sq(&p, [&t0, &t1, &t2], ty);
            // the true distance to the closed triangle by dense sampling
            let mut best = f64::INFINITY;
            let n = 400;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let q =
                        t0 + (t1 - t0) * (i as f64 / n as f64) + (t2 - t0) * (j as f64 / n as f64);
                    best = best.min((p - q).norm_squared());
                }
            }
            assert!(
                (d - best).abs() <= 1e-4 * best.max(1e-12),
                "{p:?}: {d} vs {best}"
            );
            assert!(
                all.iter()
                    .all(|&o| point_triangle_sq(&p, [&t0, &t1, &t2], o) >= d - 1e-14
                        || o == ty
                        || matches!(o, PointTriangleType::Edge(_) | PointTriangleType::Interior))
            );
        }
    }

    #[test]
    fn edge_edge_types_match_the_distance_between_segments() {
        let mut seed = 7u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..2000 {
            let p: [Vector3<f64>; 4] = std::array::from_fn(|_| v(rnd(), rnd(), rnd()));
            let ty = edge_edge_type(&p[0], &p[1], &p[2], &p[3]);
            let d = edge_edge_sq([&p[0], &p[1]], [&p[2], &p[3]], ty);
            // brute force over the two segments' parameters, then a local refinement
            let mut best = f64::INFINITY;
            let n = 200;
            for i in 0..=n {
                for j in 0..=n {
                    let a = p[0] + (p[1] - p[0]) * (i as f64 / n as f64);
                    let b = p[2] + (p[3] - p[2]) * (j as f64 / n as f64);
                    best = best.min((a - b).norm_squared());
                }
            }
            assert!(
                d <= best + 1e-12,
                "{ty:?}: {d} above the sampled minimum {best}"
            );
            assert!(
                d >= best - 3e-4 * (1.0 + best.sqrt()),
                "{ty:?}: {d} far below {best}"
            );
        }
    }

    #[test]
    fn parallel_edges_are_never_line_line() {
        let ea = [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0)];
        for (b0, b1) in [
            (v(0.5, 1e-3, 0.2), v(1.5, 1e-3, 0.2)),
            (v(-2.0, 0.1, 0.0), v(-1.0, 0.1, 0.0)),
            (v(0.25, 0.0, 0.3), v(0.75, 1e-12, 0.3)),
        ] {
            let ty = edge_edge_type(&ea[0], &ea[1], &b0, &b1);
            assert_ne!(ty, EdgeEdgeType::Interior, "{b0:?} {b1:?}");
            let d = edge_edge_sq([&ea[0], &ea[1]], [&b0, &b1], ty);
            assert!(d.is_finite());
        }
    }

    #[test]
    fn mollifier_is_c1_at_its_threshold_and_zero_for_parallel_edges() {
        let eps = 2.0;
        assert_eq!(edge_edge_mollifier(0.0, eps), 0.0);
        assert_eq!(edge_edge_mollifier(eps, eps), 1.0);
        let below = edge_edge_mollifier(eps * (1.0 - 1e-7), eps);
        assert!((1.0 - below) < 1e-12, "value continuous: {below}");
        // slope (2 - 2 r) / eps -> 0 at r = 1
        let h = 1e-6;
        let slope = (edge_edge_mollifier(eps, eps) - edge_edge_mollifier(eps - h, eps)) / h;
        assert!(slope.abs() < 1e-5, "slope continuous: {slope}");
    }
}
