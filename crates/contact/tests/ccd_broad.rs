//! Continuous collision detection and the broad phase, checked against what they promise: no time in
//! `[0, toi]` at or below the thickness (by dense sampling of the exact distance), the 90% rule on
//! straight approaches, invariance under rigid motion and scaling, the closed forms of the analytic
//! obstacles against sampling, and the broad phase against brute force on any number of threads.

use drape_contact::broad::{Aabb, Bvh};
use drape_contact::ccd::{self, CONSERVATIVE_RESCALING};
use drape_contact::distance::{
    edge_edge_sq, edge_edge_type, point_triangle_sq, point_triangle_type,
};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type V = Vector3<f64>;

fn v(x: f64, y: f64, z: f64) -> V {
    V::new(x, y, z)
}

fn rand_v(rng: &mut ChaCha8Rng, s: f64) -> V {
    v(
        rng.random_range(-s..s),
        rng.random_range(-s..s),
        rng.random_range(-s..s),
    )
}

/// The exact point-triangle distance (m) at time `t` of the linear motion `x0 -> x1`.
fn pt_distance(x0: &[V; 4], x1: &[V; 4], t: f64) -> f64 {
    let x: [V; 4] = std::array::from_fn(|i| x0[i] + (x1[i] - x0[i]) * t);
    let ty = point_triangle_type(&x[0], &x[1], &x[2], &x[3]);
    point_triangle_sq(&x[0], [&x[1], &x[2], &x[3]], ty).sqrt()
}

/// The exact edge-edge distance (m) at time `t`.
fn ee_distance(x0: &[V; 4], x1: &[V; 4], t: f64) -> f64 {
    let x: [V; 4] = std::array::from_fn(|i| x0[i] + (x1[i] - x0[i]) * t);
    let ty = edge_edge_type(&x[0], &x[1], &x[2], &x[3]);
    edge_edge_sq([&x[0], &x[1]], [&x[2], &x[3]], ty).sqrt()
}

fn pt_ccd(x0: &[V; 4], x1: &[V; 4], xi: f64, t_max: f64) -> Option<f64> {
    ccd::point_triangle(
        &x0[0],
        [&x0[1], &x0[2], &x0[3]],
        &x1[0],
        [&x1[1], &x1[2], &x1[3]],
        xi,
        t_max,
    )
}

fn ee_ccd(x0: &[V; 4], x1: &[V; 4], xi: f64, t_max: f64) -> Option<f64> {
    ccd::edge_edge(
        [&x0[0], &x0[1]],
        [&x0[2], &x0[3]],
        [&x1[0], &x1[1]],
        [&x1[2], &x1[3]],
        xi,
        t_max,
    )
}

/// The smallest sampled distance on `[0, t_end]` (`n + 1` evenly spaced times).
fn min_sampled(distance: impl Fn(f64) -> f64, t_end: f64, n: usize) -> f64 {
    (0..=n)
        .map(|i| distance(t_end * i as f64 / n as f64))
        .fold(f64::INFINITY, f64::min)
}

// ---------------------------------------------------------------------------------------------------
// additive CCD

#[test]
fn straight_approach_to_a_face_stops_at_ninety_percent_of_the_way() {
    // the point falls through the face's interior, touching it at t = 0.5
    let tri = [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)];
    let x0 = [v(0.2, 0.2, 1.0), tri[0], tri[1], tri[2]];
    let x1 = [v(0.2, 0.2, -1.0), tri[0], tri[1], tri[2]];
    let toi = pt_ccd(&x0, &x1, 0.0, 1.0).expect("an impact at t = 0.5");
    assert!(
        (toi - 0.45).abs() < 1e-12,
        "toi {toi}, expected eta * 0.5 = 0.45"
    );
    // the same when the triangle rises to meet a point falling half as fast
    let y0 = [v(0.2, 0.2, 1.0), tri[0], tri[1], tri[2]];
    let up = v(0.0, 0.0, 1.0);
    let y1 = [v(0.2, 0.2, 0.0), tri[0] + up, tri[1] + up, tri[2] + up];
    let toi = pt_ccd(&y0, &y1, 0.0, 1.0).expect("an impact at t = 0.5");
    assert!((toi - 0.45).abs() < 1e-12, "both sides moving: toi {toi}");
}

#[test]
fn crossing_edges_stop_at_ninety_percent_of_the_way() {
    // edge a along x at height 1 falls onto edge b along y at height 0 (at t = 0.5), and b rises
    let a0 = [v(-1.0, 0.0, 1.0), v(1.0, 0.0, 1.0)];
    let b0 = [v(0.0, -1.0, 0.0), v(0.0, 1.0, 0.0)];
    let x0 = [a0[0], a0[1], b0[0], b0[1]];
    let d = v(0.0, 0.0, 1.0);
    let x1 = [a0[0] - d, a0[1] - d, b0[0] + d, b0[1] + d];
    let toi = ee_ccd(&x0, &x1, 0.0, 1.0).expect("an impact at t = 0.5");
    assert!((toi - 0.45).abs() < 1e-12, "toi {toi}");
}

#[test]
fn thickness_is_kept_and_the_same_share_of_the_gap_remains() {
    // distance 1 - 2t; with xi = 0.2 the pair reaches the thickness at t = 0.4
    let tri = [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)];
    let x0 = [v(0.2, 0.2, 1.0), tri[0], tri[1], tri[2]];
    let x1 = [v(0.2, 0.2, -1.0), tri[0], tri[1], tri[2]];
    let xi = 0.2;
    let toi = pt_ccd(&x0, &x1, xi, 1.0).expect("an impact");
    assert!(
        (toi - CONSERVATIVE_RESCALING * 0.4).abs() < 1e-12,
        "toi {toi}"
    );
    let gap = pt_distance(&x0, &x1, toi) - xi;
    assert!(
        gap >= (1.0 - CONSERVATIVE_RESCALING) * (1.0 - xi) - 1e-12,
        "gap left {gap}"
    );
}

#[test]
fn separating_or_parallel_motion_has_no_impact() {
    let tri = [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)];
    // moving away from the face
    let x0 = [v(0.2, 0.2, 0.1), tri[0], tri[1], tri[2]];
    let x1 = [v(0.2, 0.2, 2.0), tri[0], tri[1], tri[2]];
    assert_eq!(pt_ccd(&x0, &x1, 0.0, 1.0), None);
    // sliding parallel to it at a constant height
    let x1 = [v(5.0, 3.0, 0.1), tri[0], tri[1], tri[2]];
    assert_eq!(pt_ccd(&x0, &x1, 0.05, 1.0), None);
    // a rigid motion of the whole stencil changes no distance
    let shift = v(3.0, -2.0, 7.0);
    let x1: [V; 4] = std::array::from_fn(|i| x0[i] + shift);
    assert_eq!(pt_ccd(&x0, &x1, 0.0, 1.0), None);
    // parallel edges moving apart
    let x0 = [
        v(0.0, 0.0, 0.0),
        v(1.0, 0.0, 0.0),
        v(0.0, 0.1, 0.0),
        v(1.0, 0.1, 0.0),
    ];
    let up = v(0.0, 1.0, 0.0);
    let x1 = [x0[0], x0[1], x0[2] + up, x0[3] + up];
    assert_eq!(ee_ccd(&x0, &x1, 0.0, 1.0), None);
}

#[test]
fn an_impact_after_t_max_is_not_reported() {
    // contact at t = 0.5, so the additive CCD's 0.45 lies beyond t_max = 0.4
    let tri = [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)];
    let x0 = [v(0.2, 0.2, 1.0), tri[0], tri[1], tri[2]];
    let x1 = [v(0.2, 0.2, -1.0), tri[0], tri[1], tri[2]];
    assert_eq!(pt_ccd(&x0, &x1, 0.0, 0.4), None);
    let toi = pt_ccd(&x0, &x1, 0.0, 0.46).expect("0.45 is before 0.46");
    assert!(toi <= 0.46);
}

#[test]
fn a_start_at_or_below_the_thickness_returns_zero() {
    let tri = [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)];
    let x0 = [v(0.2, 0.2, 0.01), tri[0], tri[1], tri[2]];
    let x1 = [v(0.2, 0.2, 1.0), tri[0], tri[1], tri[2]];
    assert_eq!(pt_ccd(&x0, &x1, 0.01, 1.0), Some(0.0));
    assert_eq!(pt_ccd(&x0, &x1, 0.02, 1.0), Some(0.0));
    let e = [
        v(0.0, 0.0, 0.0),
        v(1.0, 0.0, 0.0),
        v(0.5, -1.0, 0.0),
        v(0.5, 1.0, 0.0),
    ];
    assert_eq!(ee_ccd(&e, &e, 0.0, 1.0), Some(0.0), "crossing edges");
}

/// Random trajectories in which both sides move, with and without thickness: the exact distance sampled
/// densely on `[0, toi]` stays above the thickness, and on `[0, t_max]` when no impact is reported.
#[test]
fn sampled_distance_stays_above_the_thickness_up_to_the_time_of_impact() {
    let mut rng = ChaCha8Rng::seed_from_u64(2021);
    let (mut hits, mut misses) = (0, 0);
    for case in 0..1200 {
        let edge_edge = case % 2 == 1;
        let x0: [V; 4] = std::array::from_fn(|_| rand_v(&mut rng, 1.0));
        // the first side heads for the second (often passing through it), the second drifts
        let c0 = if edge_edge {
            (x0[0] + x0[1]) * 0.5
        } else {
            x0[0]
        };
        let c1 = if edge_edge {
            (x0[2] + x0[3]) * 0.5
        } else {
            (x0[1] + x0[2] + x0[3]) / 3.0
        };
        let towards = (c1 - c0) * rng.random_range(0.3..2.5);
        let drift = rand_v(&mut rng, 2.0);
        let d: [V; 4] = std::array::from_fn(|i| {
            let own = rand_v(&mut rng, 0.2);
            if i == 0 || (edge_edge && i == 1) {
                towards + drift + own
            } else {
                drift + own
            }
        });
        let x1: [V; 4] = std::array::from_fn(|i| x0[i] + d[i]);
        let xi = [0.0, 0.0, 1e-3, 0.02][case % 4 / 2 * 2 + (case / 7) % 2];
        let t_max = if case % 5 == 0 { 0.6 } else { 1.0 };
        let distance = |t: f64| {
            if edge_edge {
                ee_distance(&x0, &x1, t)
            } else {
                pt_distance(&x0, &x1, t)
            }
        };
        if distance(0.0) <= xi {
            continue;
        }
        let toi = if edge_edge {
            ee_ccd(&x0, &x1, xi, t_max)
        } else {
            pt_ccd(&x0, &x1, xi, t_max)
        };
        match toi {
            Some(toi) => {
                hits += 1;
                assert!((0.0..=t_max).contains(&toi), "case {case}: toi {toi}");
                let d_min = min_sampled(distance, toi, 4000);
                assert!(
                    d_min > xi,
                    "case {case}: distance {d_min} <= thickness {xi} before toi {toi}"
                );
            }
            None => {
                misses += 1;
                let d_min = min_sampled(distance, t_max, 4000);
                assert!(
                    d_min > xi,
                    "case {case}: no impact reported, yet distance {d_min} <= {xi}"
                );
            }
        }
    }
    assert!(
        hits > 200 && misses > 100,
        "a mix of impacts ({hits}) and misses ({misses})"
    );
}

#[test]
fn time_of_impact_is_unchanged_by_translation_and_by_scaling() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut compared = 0;
    for case in 0..400 {
        let edge_edge = case % 2 == 0;
        let x0: [V; 4] = std::array::from_fn(|_| rand_v(&mut rng, 1.0));
        // the first side moves past the second's centre, everything drifts a little
        let target = if edge_edge {
            (x0[2] + x0[3]) * 0.5
        } else {
            (x0[1] + x0[2] + x0[3]) / 3.0
        };
        let towards = (target - x0[0]) * rng.random_range(0.5..2.0);
        let x1: [V; 4] = std::array::from_fn(|i| {
            let moves = i == 0 || (edge_edge && i == 1);
            x0[i] + rand_v(&mut rng, 0.3) + if moves { towards } else { V::zeros() }
        });
        let xi = if case % 3 == 0 { 0.01 } else { 0.0 };
        let run = |a: &[V; 4], b: &[V; 4], xi: f64| {
            if edge_edge {
                ee_ccd(a, b, xi, 1.0)
            } else {
                pt_ccd(a, b, xi, 1.0)
            }
        };
        let Some(toi) = run(&x0, &x1, xi) else {
            continue;
        };
        compared += 1;
        // the whole scene moved by a rigid translation that also moves during the step
        let (s0, s1) = (v(10.0, -3.0, 2.0), v(11.0, -1.0, 5.0));
        let moved = run(&x0.map(|p| p + s0), &x1.map(|p| p + s1), xi).expect("same motion");
        assert!(
            (moved - toi).abs() <= 1e-9 * toi.max(1e-3),
            "case {case}: {moved} vs {toi}"
        );
        // metres to micrometres
        for scale in [1e6, 1e-6] {
            let scaled =
                run(&x0.map(|p| p * scale), &x1.map(|p| p * scale), xi * scale).expect("same");
            assert!(
                (scaled - toi).abs() <= 1e-9 * toi.max(1e-3),
                "case {case}: {scaled} vs {toi} at x{scale}"
            );
        }
    }
    assert!(compared > 50, "{compared} impacts compared");
}

// ---------------------------------------------------------------------------------------------------
// plane and sphere

/// `g(t) = n(t) . (p(t) - q(t)) - xi` with `n(t) = normalize((1 - t) n0 + t n1)`.
fn plane_gap(p: [V; 2], q: [V; 2], n: [V; 2], xi: f64, t: f64) -> f64 {
    let nt = (n[0] * (1.0 - t) + n[1] * t).normalize();
    nt.dot(&((p[0] + (p[1] - p[0]) * t) - (q[0] + (q[1] - q[0]) * t))) - xi
}

/// The result `toi` is the first time the sampled gap reaches `(1 - eta) g(0)`: above it on `[0, toi)`
/// (with the sampling's resolution) and at it at `toi`; `None`: above it on `[0, t_max]`.
fn check_first_crossing(gap: impl Fn(f64) -> f64, toi: Option<f64>, t_max: f64, what: &str) {
    let target = (1.0 - CONSERVATIVE_RESCALING) * gap(0.0);
    let n = 20_000;
    let first = (0..=n)
        .map(|i| t_max * i as f64 / n as f64)
        .find(|&t| gap(t) <= target);
    match (toi, first) {
        (Some(toi), Some(t)) => {
            assert!(
                toi <= t + 1e-12,
                "{what}: toi {toi} after the sampled crossing {t}"
            );
            assert!(
                toi >= t - t_max / n as f64 - 1e-12,
                "{what}: toi {toi} long before the crossing {t}"
            );
            let at = gap(toi);
            assert!(
                at >= target - 1e-9 * gap(0.0).abs(),
                "{what}: gap {at} below the target {target} at toi"
            );
            assert!(
                at - target <= 1e-6 * gap(0.0).abs(),
                "{what}: gap {at} still far above {target} at toi"
            );
        }
        (Some(toi), None) => {
            // a crossing between samples (a graze): the gap must come down to the target at toi
            let at = gap(toi);
            assert!(
                (at - target).abs() <= 1e-6 * gap(0.0).abs(),
                "{what}: toi {toi}, gap {at} vs {target}"
            );
        }
        (None, Some(t)) => {
            panic!("{what}: no impact reported, yet the gap is down to the target at {t}")
        }
        (None, None) => {}
    }
}

#[test]
fn point_plane_with_a_fixed_normal_is_linear() {
    let (n, xi) = (v(0.0, 0.0, 1.0), 0.1);
    // gap 1 - 2t: down to 10% of it at 0.45
    let toi = ccd::point_plane(
        &v(0.3, 0.1, 1.1),
        &v(0.3, 0.1, -0.9),
        &V::zeros(),
        &V::zeros(),
        &n,
        &n,
        xi,
        1.0,
    );
    assert!((toi.expect("impact") - 0.45).abs() < 1e-15);
    // the plane rises to meet the point: the same gap, the same time
    let up = v(0.0, 0.0, 2.0);
    let toi = ccd::point_plane(
        &v(0.3, 0.1, 1.1),
        &v(0.3, 0.1, 1.1),
        &V::zeros(),
        &up,
        &n,
        &n,
        xi,
        1.0,
    );
    assert!((toi.expect("impact") - 0.45).abs() < 1e-15);
    assert_eq!(
        ccd::point_plane(
            &v(0.0, 0.0, 1.0),
            &v(0.0, 0.0, 2.0),
            &V::zeros(),
            &V::zeros(),
            &n,
            &n,
            0.0,
            1.0
        ),
        None
    );
    assert_eq!(
        ccd::point_plane(
            &v(0.0, 0.0, 1.0),
            &v(0.0, 0.0, 0.0),
            &V::zeros(),
            &V::zeros(),
            &n,
            &n,
            0.0,
            0.4
        ),
        None
    );
    assert_eq!(
        ccd::point_plane(
            &v(0.0, 0.0, 0.05),
            &v(0.0, 0.0, 1.0),
            &V::zeros(),
            &V::zeros(),
            &n,
            &n,
            0.1,
            1.0
        ),
        Some(0.0)
    );
}

#[test]
fn point_plane_with_a_rotating_normal_finds_the_first_crossing() {
    // a fixed point above a plane that tilts towards it about an axis through the origin
    let p = v(1.0, 0.0, 0.3);
    let n0 = v(0.0, 0.0, 1.0);
    let n1 = v(-1.0, 0.0, 1.0).normalize();
    let toi = ccd::point_plane(&p, &p, &V::zeros(), &V::zeros(), &n0, &n1, 0.0, 1.0);
    let gap = |t: f64| plane_gap([p, p], [V::zeros(), V::zeros()], [n0, n1], 0.0, t);
    assert!(toi.is_some(), "the tilt brings the plane through the point");
    check_first_crossing(gap, toi, 1.0, "tilting plane");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut hits = 0;
    for case in 0..600 {
        let n0 = rand_v(&mut rng, 1.0).normalize();
        let n1 = (n0 + rand_v(&mut rng, 1.2)).normalize();
        let q = [rand_v(&mut rng, 0.5), rand_v(&mut rng, 0.5)];
        let p0 = q[0] + n0 * rng.random_range(0.05..1.0) + rand_v(&mut rng, 1.0);
        let p1 = p0 + rand_v(&mut rng, 1.5);
        let xi = if case % 3 == 0 { 0.02 } else { 0.0 };
        let t_max = if case % 4 == 0 { 0.7 } else { 1.0 };
        let gap = |t: f64| plane_gap([p0, p1], q, [n0, n1], xi, t);
        if gap(0.0) <= 0.0 || (n0 + n1).norm() < 0.2 {
            continue; // starts on the wrong side, or the normal nearly flips (undefined mid-step)
        }
        let toi = ccd::point_plane(&p0, &p1, &q[0], &q[1], &n0, &n1, xi, t_max);
        hits += toi.is_some() as usize;
        check_first_crossing(gap, toi, t_max, &format!("case {case}"));
    }
    assert!(hits > 100, "{hits} impacts");
}

#[test]
fn point_sphere_is_the_first_root_of_a_quadratic() {
    let (c, r) = (V::zeros(), 1.0);
    // gap 2 - 4t along a diameter: down to 10% at 0.45
    let toi = ccd::point_sphere(&v(3.0, 0.0, 0.0), &v(-1.0, 0.0, 0.0), &c, &c, r, 0.0, 1.0);
    assert!((toi.expect("impact") - 0.45).abs() < 1e-15);
    // the sphere comes to the point instead
    let toi = ccd::point_sphere(
        &v(3.0, 0.0, 0.0),
        &v(3.0, 0.0, 0.0),
        &c,
        &v(4.0, 0.0, 0.0),
        r,
        0.0,
        1.0,
    );
    assert!((toi.expect("impact") - 0.45).abs() < 1e-15);
    assert_eq!(
        ccd::point_sphere(&v(3.0, 0.0, 0.0), &v(5.0, 0.0, 0.0), &c, &c, r, 0.0, 1.0),
        None
    );
    assert_eq!(
        ccd::point_sphere(&v(0.5, 0.0, 0.0), &v(5.0, 0.0, 0.0), &c, &c, r, 0.0, 1.0),
        Some(0.0)
    );
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut hits = 0;
    for case in 0..600 {
        let c = [rand_v(&mut rng, 0.5), rand_v(&mut rng, 0.5)];
        let r = rng.random_range(0.1..1.0);
        let p0 = c[0] + rand_v(&mut rng, 1.0).normalize() * (r + rng.random_range(0.01..1.0));
        let p1 = c[1] + rand_v(&mut rng, 1.5); // often through the sphere, sometimes past it
        let xi = if case % 3 == 0 { 0.01 } else { 0.0 };
        let gap = |t: f64| ((p0 + (p1 - p0) * t) - (c[0] + (c[1] - c[0]) * t)).norm() - r - xi;
        if gap(0.0) <= 0.0 {
            continue;
        }
        let toi = ccd::point_sphere(&p0, &p1, &c[0], &c[1], r, xi, 1.0);
        hits += toi.is_some() as usize;
        check_first_crossing(gap, toi, 1.0, &format!("case {case}"));
    }
    assert!(hits > 100, "{hits} impacts");
}

// ---------------------------------------------------------------------------------------------------
// broad phase

fn random_boxes(rng: &mut ChaCha8Rng, n: usize) -> Vec<Aabb> {
    (0..n)
        .map(|k| {
            // coordinates on a coarse lattice, so that many boxes touch exactly; some are points
            let lo = v(
                rng.random_range(0..40) as f64 * 0.25,
                rng.random_range(0..40) as f64 * 0.25,
                rng.random_range(0..40) as f64 * 0.25,
            );
            let size = if k % 7 == 0 {
                V::zeros()
            } else {
                v(
                    rng.random_range(0..6) as f64 * 0.25,
                    rng.random_range(0..6) as f64 * 0.25,
                    rng.random_range(0..6) as f64 * 0.25,
                )
            };
            Aabb { lo, hi: lo + size }
        })
        .collect()
}

/// The box of all space.
fn everything() -> Aabb {
    Aabb {
        lo: V::repeat(f64::NEG_INFINITY),
        hi: V::repeat(f64::INFINITY),
    }
}

fn brute_force(boxes: &[Aabb], q: &Aabb) -> Vec<u32> {
    (0..boxes.len() as u32)
        .filter(|&i| boxes[i as usize].intersects(q))
        .collect()
}

#[test]
fn boxes_intersect_when_they_share_a_point() {
    let a = Aabb {
        lo: v(0.0, 0.0, 0.0),
        hi: v(1.0, 1.0, 1.0),
    };
    let touching = Aabb {
        lo: v(1.0, 0.5, 0.5),
        hi: v(2.0, 2.0, 2.0),
    };
    let apart = Aabb {
        lo: v(1.0 + 1e-12, 0.5, 0.5),
        hi: v(2.0, 2.0, 2.0),
    };
    assert!(a.intersects(&touching) && touching.intersects(&a));
    assert!(!a.intersects(&apart));
    let everything = everything();
    assert!(!Aabb::empty().intersects(&everything) && !everything.intersects(&Aabb::empty()));
    assert!(a.contains(&Aabb::empty()) && everything.contains(&a) && !a.contains(&touching));
    assert_eq!(Aabb::empty().union(&a), a);
    assert_eq!(Aabb::empty().inflated(1.0), Aabb::empty().inflated(1.0));
    assert!(
        !Aabb::empty().inflated(1.0).intersects(&everything),
        "the empty box stays empty"
    );
    let ps = [v(1.0, -2.0, 3.0), v(-1.0, 4.0, 0.0), v(0.0, 0.0, 5.0)];
    let b = Aabb::from_points(&ps);
    assert_eq!((b.lo, b.hi), (v(-1.0, -2.0, 0.0), v(1.0, 4.0, 5.0)));
    assert!(ps.iter().all(|p| b.contains(&Aabb::point(p))));
    assert_eq!(b.inflated(0.5).lo, v(-1.5, -2.5, -0.5));
    let nan = Aabb {
        lo: v(f64::NAN, 0.0, 0.0),
        hi: v(1.0, 1.0, 1.0),
    };
    assert!(!nan.intersects(&a) && !a.intersects(&nan));
}

#[test]
fn queries_equal_brute_force_on_random_boxes() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for n in [0usize, 1, 2, 3, 5, 17, 100, 2000] {
        let mut boxes = random_boxes(&mut rng, n);
        if n > 3 {
            boxes[1] = Aabb::empty(); // never a hit
            boxes[2] = Aabb {
                lo: v(1.0, 1.0, 1.0),
                hi: v(0.0, 2.0, 2.0),
            }; // inverted: never a hit
        }
        let bvh = Bvh::new(&boxes);
        assert_eq!(bvh.len(), n);
        assert_eq!(bvh.is_empty(), n == 0);
        let queries = random_boxes(&mut rng, 300);
        let mut out = vec![u32::MAX]; // query appends
        for q in &queries {
            out.truncate(1);
            bvh.query(q, &mut out);
            assert_eq!(out[1..], brute_force(&boxes, q)[..], "n {n}, query {q:?}");
        }
        // the box of everything meets every box that holds a point
        out.clear();
        bvh.query(&everything(), &mut out);
        assert_eq!(out.len(), boxes.iter().filter(|b| b.intersects(b)).count());
    }
}

#[test]
fn query_all_is_sorted_and_the_same_on_any_number_of_threads() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let boxes = random_boxes(&mut rng, 3000);
    let queries = random_boxes(&mut rng, 5000); // several parallel chunks
    let bvh = Bvh::new(&boxes);
    let on = |k: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(k)
            .build()
            .expect("a thread pool")
            .install(|| bvh.query_all(&queries))
    };
    let one = on(1);
    assert_eq!(one, on(3));
    let expected: Vec<(u32, u32)> = queries
        .iter()
        .enumerate()
        .flat_map(|(i, q)| {
            brute_force(&boxes, q)
                .into_iter()
                .map(move |b| (i as u32, b))
        })
        .collect();
    assert_eq!(one, expected);
    assert!(one.windows(2).all(|w| w[0] < w[1]), "sorted, no duplicates");
    assert!(
        one.len() > queries.len(),
        "{} pairs: the test has work to do",
        one.len()
    );
    // the structure depends on the boxes only
    assert_eq!(Bvh::new(&boxes).query_all(&queries), one);
}

#[test]
fn degenerate_stencils_answer_without_panicking() {
    let p = v(0.2, 0.2, 1.0);
    let q = v(0.2, 0.2, -1.0);
    // a triangle collapsed to a segment, and to a point; an edge of zero length
    let line = [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0)];
    let dot = [V::zeros(); 3];
    for t in [line, dot] {
        let toi = pt_ccd(&[p, t[0], t[1], t[2]], &[q, t[0], t[1], t[2]], 0.0, 1.0);
        assert!(toi.is_none_or(|t| (0.0..=1.0).contains(&t)), "{toi:?}");
    }
    let e = [
        v(0.0, 0.0, 1.0),
        v(0.0, 0.0, 1.0),
        v(-1.0, 0.0, 0.0),
        v(1.0, 0.0, 0.0),
    ];
    let down = v(0.0, 0.0, -2.0);
    let toi = ee_ccd(&e, &[e[0] + down, e[1] + down, e[2], e[3]], 0.0, 1.0);
    assert!((toi.expect("a point falling on an edge") - 0.45).abs() < 1e-12);
    // a zero normal, and a sphere of radius 0
    let z = V::zeros();
    assert_eq!(
        ccd::point_plane(&p, &q, &z, &z, &z, &v(0.0, 0.0, 1.0), 0.0, 1.0),
        Some(0.0)
    );
    let toi = ccd::point_sphere(&p, &q, &z, &z, 0.0, 0.0, 1.0);
    assert!(toi.is_none_or(|t| (0.0..=1.0).contains(&t)));
}

/// A cloth edge wrapped around an obstacle's edge at 8e-11 m (from a run where it happened), moved by
/// 1e-5 m so that it passes through it, the lines' triple product changing sign near t = 0.76: additive
/// CCD must not miss it. Summing a million steps of 1e-6 had drifted the stencil by its own gap and
/// returned no impact; ipctk's AdditiveCCD returns none either.
#[test]
fn an_edge_grazing_through_another_at_a_tiny_gap_is_caught() {
    let v = |x: f64, y: f64, z: f64| nalgebra::Vector3::new(x, y, z);
    let a0 = [
        v(0.695633878727224, 0.7927762590721632, 0.3230131833424995),
        v(0.7125747843949604, 0.7044025230095992, 0.3724351417583281),
    ];
    let a1 = [
        v(0.6956324288591865, 0.7927908475748825, 0.32308422423679184),
        v(0.7125757417136854, 0.7043772978052879, 0.37243549301301276),
    ];
    let b = [
        v(0.7, 0.7700000000000006, 0.3),
        v(0.7, 0.7700000000000006, 0.4),
    ];
    let t = drape_contact::ccd::edge_edge(
        [&a0[0], &a0[1]],
        [&b[0], &b[1]],
        [&a1[0], &a1[1]],
        [&b[0], &b[1]],
        0.0,
        1.0,
    );
    let t = t.expect("the edges cross: a time of impact");
    // the crossing: where (a1 - a0) x (b1 - b0) . (b0 - a0) changes sign, by bisection
    let triple = |s: f64| {
        let p = a0[0] + (a1[0] - a0[0]) * s;
        let q = a0[1] + (a1[1] - a0[1]) * s;
        (q - p).cross(&(b[1] - b[0])).dot(&(b[0] - p))
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    assert!(triple(lo) > 0.0 && triple(hi) < 0.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if triple(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    assert!(t < lo, "time of impact {t} not before the crossing at {lo}");
    assert!(
        t > 0.5 * lo,
        "time of impact {t} far before the crossing at {lo}"
    );
}

// ---------------------------------------------------------------------------------------------------
// a point against a triangle that does not deform (the exact path)

/// A point against a triangle that only translates takes the exact path: its answer is the first time the
/// gap falls to a tenth of its start (never later: the distance before it stays above that; not earlier
/// than rounding: the distance there is that tenth), and `None` only when the sampled distance over the
/// whole step stays above it.
#[test]
fn a_point_against_a_translating_triangle_stops_exactly_at_the_target_gap() {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let eta = CONSERVATIVE_RESCALING;
    let (mut hits, mut misses) = (0, 0);
    for _ in 0..2000 {
        let tri0 = [
            rand_v(&mut rng, 1.0),
            rand_v(&mut rng, 1.0),
            rand_v(&mut rng, 1.0),
        ];
        let shift = rand_v(&mut rng, 0.5);
        let p0 = rand_v(&mut rng, 1.0);
        let p1 = rand_v(&mut rng, 1.5);
        let xi = if rng.random_bool(0.5) { 0.0 } else { 0.01 };
        let x0 = [p0, tri0[0], tri0[1], tri0[2]];
        let x1 = [p1, tri0[0] + shift, tri0[1] + shift, tri0[2] + shift];
        let d0 = pt_distance(&x0, &x1, 0.0);
        if d0 <= xi {
            continue;
        }
        let target = xi + (1.0 - eta) * (d0 - xi);
        let t = pt_ccd(&x0, &x1, xi, 1.0);
        let before = min_sampled(|s| pt_distance(&x0, &x1, s), t.unwrap_or(1.0), 400);
        assert!(
            before >= target * (1.0 - 1e-9),
            "below the target before {t:?}: {before} < {target}"
        );
        match t {
            Some(t) => {
                hits += 1;
                let d = pt_distance(&x0, &x1, t);
                assert!(
                    (d - target).abs() <= 1e-9 * d0,
                    "stopped at {d}, target {target}"
                );
            }
            None => misses += 1,
        }
    }
    assert!(hits > 200 && misses > 200, "{hits} hits, {misses} misses");
}

/// A node sliding along a face 1e-12 m above it and sinking by a third of that: the exact path answers at
/// once with the time its gap falls to a tenth (additive CCD needs millions of steps at such gaps).
#[test]
fn a_point_sliding_on_a_face_at_a_tiny_gap_is_answered_exactly() {
    let tri = [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)];
    let gap = 1e-12;
    let p0 = v(0.1, 0.1, gap);
    let p1 = v(0.6, 0.2, gap - 2.0 * gap);
    let t = ccd::point_triangle(
        &p0,
        [&tri[0], &tri[1], &tri[2]],
        &p1,
        [&tri[0], &tri[1], &tri[2]],
        0.0,
        1.0,
    )
    .expect("the node reaches the face");
    // z(t) = gap (1 - 2 t) falls to gap / 10 at t = 0.45
    assert!((t - 0.45).abs() < 1e-9, "{t}");
}
