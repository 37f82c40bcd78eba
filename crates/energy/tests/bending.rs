//! Bending: the dihedral angle and its closed-form derivatives, discrete-shells hinge bending and
//! quadratic bending, checked against plain num-dual AD of the same generic kernels, against geometry
//! built with a known answer, and for the invariants every internal energy must have.
//!
//! Randomness is seeded (`ChaCha8Rng::seed_from_u64`); every tolerance is relative to the size of the
//! quantity compared.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use drape_energy::ElementEnergy;
use drape_energy::{
    EnergyError, FLATNESS_TOLERANCE, HandDerived, HingeBending, HingeHessian, PlaneStress,
    QuadraticBending, ReducedEnergy, atan2_smooth, cotangent_stencil, dihedral_angle,
    dihedral_angle_derivatives, dihedral_angle_derivatives_into,
    dihedral_angle_derivatives_upper_into, dihedral_angle_gradient, wrap_angle,
};
use drape_mesh::{Cylinder, Diagonal, Grid, Plane, TriMesh};
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Vector3};
use num_dual::{Dual2SVec64, hessian};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

// ---------------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------------

type Ad12 = Dual2SVec64<12>;

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

fn flatten(x: &[Vector3<f64>; 4]) -> SVector<f64, 12> {
    SVector::from_fn(|i, _| x[i / 3][i % 3])
}

fn points<T: nalgebra::Scalar + Copy>(v: &SVector<T, 12>) -> [Vector3<T>; 4] {
    std::array::from_fn(|k| Vector3::new(v[3 * k], v[3 * k + 1], v[3 * k + 2]))
}

/// Value, gradient and Hessian of `f` by plain AD in the 12 coordinates, as hinge blocks.
fn ad12(
    f: impl Fn(&[Vector3<Ad12>; 4]) -> Ad12,
    x: &[Vector3<f64>; 4],
) -> (f64, [Vector3<f64>; 4], HingeHessian) {
    let (v, g, h) = hessian(|y: SVector<Ad12, 12>| f(&points(&y)), &flatten(x));
    (v, points(&g), blocks(&h))
}

fn blocks(h: &SMatrix<f64, 12, 12>) -> HingeHessian {
    std::array::from_fn(|a| {
        std::array::from_fn(|b| h.fixed_view::<3, 3>(3 * a, 3 * b).into_owned())
    })
}

fn grad_entries(g: &[Vector3<f64>; 4]) -> Vec<f64> {
    g.iter().flat_map(|v| v.iter().copied()).collect()
}

fn hess_entries(h: &HingeHessian) -> Vec<f64> {
    h.iter()
        .flat_map(|row| row.iter().flat_map(|m| m.iter().copied()))
        .collect()
}

/// `max |got - want| / max |want|` (or `max |got|` if `want` is all zero).
fn rel_diff(got: &[f64], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    let scale = want.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    let diff = got
        .iter()
        .zip(want)
        .fold(0.0f64, |m, (g, w)| m.max((g - w).abs()));
    if scale > 0.0 {
        diff / scale
    } else {
        got.iter().fold(0.0f64, |m, g| m.max(g.abs()))
    }
}

fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let n = v.norm();
        if n > 0.1 && n < 1.0 {
            return v / n;
        }
    }
}

fn random_rotation(rng: &mut ChaCha8Rng) -> Rotation3<f64> {
    let axis = random_unit(rng);
    Rotation3::from_scaled_axis(axis * rng.random_range(0.0..PI))
}

/// A random hinge whose dihedral angle is `phi` by construction: edge along `t`, wing A at
/// `s_A |e| t + h_A b_A`, wing B at `s_B |e| t + h_B b_B` with `b_B = -b_A` rotated by `phi` about `t`
/// (so `n_B` is `n_A` rotated by `phi` about `t`), then rotated and translated at random. The feet `s`
/// range over `[-0.5, 1.5]` (obtuse triangles included), heights over `[0.05, 2]`, the edge over
/// `[0.2, 3]`.
fn hinge_with_angle(rng: &mut ChaCha8Rng, phi: f64) -> [Vector3<f64>; 4] {
    let len = rng.random_range(0.2..3.0);
    let s: [f64; 2] = [rng.random_range(-0.5..1.5), rng.random_range(-0.5..1.5)];
    let h: [f64; 2] = [rng.random_range(0.05..2.0), rng.random_range(0.05..2.0)];
    let local = hinge_in_frame(len, s, h, phi);
    let r = random_rotation(rng);
    let c = Vector3::from_fn(|_, _| rng.random_range(-10.0..10.0));
    local.map(|p| r * p + c)
}

/// The hinge of [`hinge_with_angle`] in the frame `t = x`, `b_A = y`, `n_A = z`, before any motion.
fn hinge_in_frame(len: f64, s: [f64; 2], h: [f64; 2], phi: f64) -> [Vector3<f64>; 4] {
    let b_b = -Vector3::new(0.0, phi.cos(), phi.sin());
    [
        Vector3::zeros(),
        Vector3::new(len, 0.0, 0.0),
        Vector3::new(s[0] * len, h[0], 0.0),
        Vector3::new(s[1] * len, 0.0, 0.0) + b_b * h[1],
    ]
}

/// Compares closed-form and AD derivatives of theta at `x`; returns (gradient, Hessian) relative errors.
fn theta_errors(x: &[Vector3<f64>; 4]) -> (f64, f64) {
    let (theta, g, h) = dihedral_angle_derivatives(x);
    let (theta_ad, g_ad, h_ad) = ad12(dihedral_angle, x);
    // The dual arithmetic may round the last bit differently (division through the reciprocal).
    assert!(
        (theta - theta_ad).abs() <= 4.0 * f64::EPSILON * theta.abs().max(1.0),
        "value differs between f64 and AD at {x:?}: {theta} vs {theta_ad}"
    );
    (
        rel_diff(&grad_entries(&g), &grad_entries(&g_ad)),
        rel_diff(&hess_entries(&h), &hess_entries(&h_ad)),
    )
}

/// A grid with every vertex moved at random by up to `amplitude` times the cell size: in-plane only
/// (`out_of_plane = false`, the rest state stays flat) or in 3D (a curved random rest state).
fn jittered_grid(rng: &mut ChaCha8Rng, grid: Grid, amplitude: f64, out_of_plane: bool) -> TriMesh {
    let mesh = grid.build().unwrap();
    let cell = (grid.size[0] / grid.cells[0] as f64).min(grid.size[1] / grid.cells[1] as f64);
    let (e1, e2) = grid.plane.axes();
    let normal = e1.cross(&e2);
    let positions = mesh
        .positions()
        .iter()
        .map(|p| {
            let mut d = e1 * rng.random_range(-1.0..1.0) + e2 * rng.random_range(-1.0..1.0);
            if out_of_plane {
                d += normal * rng.random_range(-1.0..1.0);
            }
            p + d * (amplitude * cell)
        })
        .collect();
    mesh.with_positions(positions).unwrap()
}

/// The positions of element `e` of `term` in `x` (global), in its local order.
fn gather<const N: usize>(
    term: &impl ElementEnergy<N>,
    e: usize,
    x: &[Vector3<f64>],
) -> [Vector3<f64>; N] {
    term.element_vertices(e).map(|v| x[v as usize])
}

fn perturbed(rng: &mut ChaCha8Rng, x: &[Vector3<f64>], amplitude: f64) -> Vec<Vector3<f64>> {
    x.iter()
        .map(|p| p + Vector3::from_fn(|_, _| rng.random_range(-amplitude..amplitude)))
        .collect()
}

fn material() -> PlaneStress {
    PlaneStress::new("test", 2.0e6, 0.3, 1.0e-3).unwrap()
}

// ---------------------------------------------------------------------------------------------------
// The dihedral angle
// ---------------------------------------------------------------------------------------------------

/// The sign convention on explicit coordinates: flat hinge in the XY plane, normals `+z`; lowering a wing
/// (away from the normals) gives `theta > 0`, lifting it gives `theta < 0`, and the value is the fold
/// angle `atan(dz / h)` of that wing.
#[test]
fn angle_is_positive_when_the_wings_bend_away_from_the_normals() {
    let x = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(2.0, 0.0, 0.0),
        Vector3::new(0.7, 1.0, 0.0),
        Vector3::new(1.2, -0.5, 0.0),
    ];
    let na = (x[1] - x[0]).cross(&(x[2] - x[0]));
    let nb = (x[3] - x[0]).cross(&(x[1] - x[0]));
    assert!(na.z > 0.0 && nb.z > 0.0, "both faces face +z when flat");
    assert_eq!(dihedral_angle(&x), 0.0);
    for (wing, height) in [(2, 1.0f64), (3, 0.5)] {
        for dz in [-0.3, 0.3] {
            let mut y = x;
            y[wing].z = dz;
            let theta = dihedral_angle(&y);
            let expected = -(dz / height).atan();
            assert!(
                (theta - expected).abs() < 1e-15,
                "wing {wing} moved by {dz}: theta = {theta}, expected {expected}"
            );
            assert_eq!(theta > 0.0, dz < 0.0, "sign convention");
        }
    }
}

/// A closed cylinder with outward normals is convex seen from its normals: every axial hinge has
/// `theta = +2 pi / n` (adjacent chord planes), every other hinge lies inside one planar cell strip
/// and has `theta = 0`.
#[test]
fn closed_cylinder_with_outward_normals_has_positive_axial_angles() {
    let n = 12;
    let mesh = Cylinder::closed(0.7, 2.0, n, 5).build().unwrap();
    let term = HingeBending::with_stiffness(&mesh, 1.0).unwrap();
    let mut axial = 0;
    for (e, rest) in term.rest().iter().enumerate() {
        let x = gather(&term, e, mesh.positions());
        let is_axial = (x[0].xy() - x[1].xy()).norm() < 1e-12;
        let expected = if is_axial { TAU / n as f64 } else { 0.0 };
        axial += is_axial as usize;
        assert!(
            (rest.angle - expected).abs() < 1e-13,
            "hinge {e}: rest angle {} expected {expected}",
            rest.angle
        );
    }
    assert_eq!(axial, n * 5);
}

/// The generic angle reproduces the fold angle a hinge was built with, over the whole circle and at the
/// near-parallel extremes, modulo the branch cut at `pi`.
#[test]
fn angle_reproduces_the_constructed_fold_angle() {
    let mut r = rng(1);
    let mut phis: Vec<f64> = (0..2000).map(|_| r.random_range(-PI..PI)).collect();
    phis.extend([
        0.0,
        1e-8,
        -1e-8,
        FRAC_PI_2,
        -FRAC_PI_2,
        PI - 1e-6,
        -PI + 1e-6,
        PI,
    ]);
    for phi in phis {
        let x = hinge_with_angle(&mut r, phi);
        let theta = dihedral_angle(&x);
        assert!(
            theta > -PI && theta <= PI,
            "theta = {theta} outside (-pi, pi]"
        );
        let err = wrap_angle(theta - phi).abs();
        assert!(
            err < 1e-12,
            "built with {phi}, measured {theta} (err {err:e})"
        );
    }
}

/// The closed-form gradient and Hessian of theta equal num-dual AD (12 variables) of the generic
/// `dihedral_angle` on thousands of random hinges: all fold angles, obtuse triangles, thin wings.
#[test]
fn closed_form_derivatives_match_ad_on_random_hinges() {
    let mut r = rng(2);
    let (mut worst_g, mut worst_h) = (0.0f64, 0.0f64);
    for _ in 0..3000 {
        let phi = r.random_range(-PI..PI);
        let x = hinge_with_angle(&mut r, phi);
        let (eg, eh) = theta_errors(&x);
        worst_g = worst_g.max(eg);
        worst_h = worst_h.max(eh);
    }
    println!("random hinges: worst relative error gradient {worst_g:e}, Hessian {worst_h:e}");
    assert!(worst_g < 1e-10 && worst_h < 1e-10);
}

/// Near-parallel neighbouring faces, where `acos`-based angles have singular derivatives: nearly flat
/// (`theta = +-1e-8`), exactly flat (coordinates exactly in a plane), nearly folded shut
/// (`theta = +-(pi - 1e-6)`, the faces on top of each other), exactly at the cut `pi`, and at right
/// angles, where num-dual's own `atan2` would give NaN derivatives.
#[test]
fn closed_form_derivatives_match_ad_near_parallel_faces() {
    let mut r = rng(3);
    let cases = [
        ("nearly flat +", 1e-8),
        ("nearly flat -", -1e-8),
        ("flat (rotated)", 0.0),
        ("nearly shut +", PI - 1e-6),
        ("nearly shut -", -PI + 1e-6),
        ("shut to 1e-9", PI - 1e-9),
        ("at the cut", PI),
        ("right angle +", FRAC_PI_2),
        ("right angle -", -FRAC_PI_2),
    ];
    for (what, phi) in cases {
        let (mut worst_g, mut worst_h) = (0.0f64, 0.0f64);
        for _ in 0..300 {
            let x = hinge_with_angle(&mut r, phi);
            let (eg, eh) = theta_errors(&x);
            worst_g = worst_g.max(eg);
            worst_h = worst_h.max(eh);
        }
        println!("{what:>16} (theta = {phi:+.9}): gradient {worst_g:.1e}, Hessian {worst_h:.1e}");
        assert!(
            worst_g < 1e-10 && worst_h < 1e-10,
            "{what}: gradient {worst_g:e}, Hessian {worst_h:e}"
        );
    }
    // Exactly flat: all z exactly zero, random in-plane shape.
    let mut worst = 0.0f64;
    for _ in 0..300 {
        let len = r.random_range(0.2..3.0);
        let x = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(len, 0.0, 0.0),
            Vector3::new(r.random_range(-1.0..3.0), r.random_range(0.05..2.0), 0.0),
            Vector3::new(r.random_range(-1.0..3.0), -r.random_range(0.05..2.0), 0.0),
        ];
        assert_eq!(dihedral_angle(&x), 0.0);
        let (eg, eh) = theta_errors(&x);
        worst = worst.max(eg).max(eh);
    }
    println!("    exactly flat: worst {worst:.1e}");
    assert!(worst < 1e-10);
}

#[test]
fn dihedral_hessian_is_symmetric() {
    let mut r = rng(4);
    for _ in 0..1000 {
        let phi = r.random_range(-PI..PI);
        let x = hinge_with_angle(&mut r, phi);
        let (_, _, h) = dihedral_angle_derivatives(&x);
        let ht: HingeHessian =
            std::array::from_fn(|a| std::array::from_fn(|b| h[b][a].transpose()));
        let err = rel_diff(&hess_entries(&h), &hess_entries(&ht));
        assert!(err < 1e-13, "asymmetry {err:e}");
    }
}

/// The gradient-only function is the full one without the Hessian: same numbers, bit for bit.
#[test]
fn gradient_only_form_equals_the_full_derivatives() {
    let mut r = rng(5);
    for _ in 0..200 {
        let phi = r.random_range(-PI..PI);
        let x = hinge_with_angle(&mut r, phi);
        let (t1, g1) = dihedral_angle_gradient(&x);
        let (t2, g2, _) = dihedral_angle_derivatives(&x);
        assert_eq!((t1, g1), (t2, g2));
    }
}

/// The smooth `atan2` equals the standard one to round-off over the circle, and its AD derivatives
/// equal the analytic `d atan2 / d(y, x) = (x, -y) / (x^2 + y^2)` and second derivatives, including at
/// `x = 0` and `y = 0`.
#[test]
fn smooth_atan2_matches_std_with_exact_derivatives_everywhere() {
    for k in 0..=720 {
        let angle = -PI + TAU * k as f64 / 720.0;
        for radius in [1e-3, 1.0, 7.0e4] {
            let (y, x) = (radius * angle.sin(), radius * angle.cos());
            let got = atan2_smooth(y, x);
            assert!(
                (got - y.atan2(x)).abs() <= 4.0 * f64::EPSILON,
                "atan2_smooth({y}, {x}) = {got}, std {}",
                y.atan2(x)
            );
            let (_, g, h) = hessian(
                |v: SVector<Dual2SVec64<2>, 2>| atan2_smooth(v[0], v[1]),
                &SVector::from([y, x]),
            );
            let r2 = x * x + y * y;
            let g_exact = [x / r2, -y / r2];
            // d2/dy2 = -2xy/r^4, d2/dydx = (y^2 - x^2)/r^4, d2/dx2 = 2xy/r^4.
            let h_exact = [
                -2.0 * x * y / (r2 * r2),
                (y * y - x * x) / (r2 * r2),
                (y * y - x * x) / (r2 * r2),
                2.0 * x * y / (r2 * r2),
            ];
            assert!(rel_diff(g.as_slice(), &g_exact) < 1e-14);
            assert!(rel_diff(h.as_slice(), &h_exact) < 1e-13, "at ({y}, {x})");
        }
    }
}

#[test]
fn wrap_angle_maps_into_the_half_open_interval() {
    for (input, expected) in [
        (0.0, 0.0),
        (-0.1, -0.1),
        (PI, PI),
        (-PI, PI),
        (3.0 * PI, PI),
        (TAU + 0.1, 0.1),
        (-TAU - 0.1, -0.1),
        (7.5, 7.5 - TAU),
        (-7.5, -7.5 + TAU),
    ] {
        let got = wrap_angle(input);
        assert!(got > -PI && got <= PI, "wrap({input}) = {got}");
        assert!(
            (got - expected).abs() < 1e-14,
            "wrap({input}) = {got}, expected {expected}"
        );
    }
    assert!(wrap_angle(f64::NAN).is_nan());
}

/// A degenerate current face (a wing on the edge's line, an edge of zero length, a wing on an end
/// point) has no angle: NaN from every function, `+inf` from the energies, and no panic.
#[test]
fn degenerate_faces_give_non_finite_results_without_panicking() {
    let flat = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.3, 1.0, 0.0),
        Vector3::new(0.6, -1.0, 0.0),
    ];
    let mesh = TriMesh::new(flat.to_vec(), vec![[0, 1, 2], [1, 0, 3]]).unwrap();
    let term = HingeBending::with_stiffness(&mesh, 1.0).unwrap();
    let mut collinear = flat;
    collinear[2] = Vector3::new(2.5, 0.0, 0.0);
    let mut zero_edge = flat;
    zero_edge[1] = zero_edge[0];
    let mut on_end_point = flat;
    on_end_point[3] = flat[1];
    for (what, x) in [
        ("collinear wing", collinear),
        ("zero edge", zero_edge),
        ("wing on end point", on_end_point),
    ] {
        assert!(dihedral_angle(&x).is_nan(), "{what}");
        let (t, g, h) = dihedral_angle_derivatives(&x);
        assert!(t.is_nan(), "{what}");
        assert!(grad_entries(&g).iter().all(|v| v.is_nan()), "{what}");
        assert!(hess_entries(&h).iter().all(|v| v.is_nan()), "{what}");
        assert_eq!(term.element_energy(0, &x), f64::INFINITY, "{what}");
        let d = term.hand_hessian(0, &x);
        assert_eq!(d.value, f64::INFINITY, "{what}");
        assert!(!grad_entries(&d.gradient).iter().any(|v| v.is_finite()));
        assert_eq!(term.hand_gradient(0, &x).0, f64::INFINITY, "{what}");
        let (v_ad, _, _) = ad12(|y| term.element_energy(0, y), &x);
        assert_eq!(v_ad, f64::INFINITY, "{what}");
    }
}

// ---------------------------------------------------------------------------------------------------
// HingeBending: construction and rest state
// ---------------------------------------------------------------------------------------------------

#[test]
fn plate_stiffness_is_a_sixth_of_the_bending_modulus() {
    let (e, nu, h) = (2.0e6, 0.3, 1.0e-3);
    let m = PlaneStress::new("test", e, nu, h).unwrap();
    let expected = e * h * h * h / (72.0 * (1.0 - nu * nu));
    let mesh = Grid::new([2, 2], [1.0, 1.0]).build().unwrap();
    for k in [
        HingeBending::new(&mesh, m).unwrap().stiffness(),
        QuadraticBending::new(&mesh, m).unwrap().stiffness(),
        HingeBending::plate_stiffness(&m),
    ] {
        assert!(
            (k - expected).abs() <= 1e-15 * expected,
            "{k} vs {expected}"
        );
    }
}

#[test]
fn invalid_stiffness_is_rejected_naming_the_term_and_parameter() {
    let mesh = Grid::new([2, 2], [1.0, 1.0]).build().unwrap();
    for k in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        for result in [
            HingeBending::with_stiffness(&mesh, k).map(|_| ()),
            QuadraticBending::with_stiffness(&mesh, k).map(|_| ()),
        ] {
            match result {
                Err(EnergyError::InvalidParameter {
                    term, parameter, ..
                }) => {
                    assert!(term == "hinge" || term == "quadratic");
                    assert_eq!(parameter, "stiffness");
                }
                other => panic!("k = {k}: expected InvalidParameter, got {other:?}"),
            }
        }
    }
    let bad = PlaneStress {
        young: -1.0,
        poisson: 0.3,
        thickness: 1e-3,
    };
    assert!(matches!(
        HingeBending::new(&mesh, bad),
        Err(EnergyError::InvalidParameter {
            parameter: "bending_modulus",
            ..
        })
    ));
}

/// The term asks the mesh for its hinges (built on that first request), keeps their vertex order, and
/// its rest weight is `3 |e|^2 / (A_A + A_B)` with the areas the mesh reports for the hinge's faces.
#[test]
fn hinges_are_built_lazily_and_kept_in_mesh_order() {
    let mut r = rng(6);
    let mesh = jittered_grid(
        &mut r,
        Grid::new([5, 4], [1.0, 0.8]).diagonal(Diagonal::Alternating),
        0.2,
        true,
    );
    assert!(!mesh.built_topology().hinges);
    let term = HingeBending::with_stiffness(&mesh, 1.0).unwrap();
    assert!(mesh.built_topology().hinges);
    let hinges = mesh.hinges().as_slice();
    assert_eq!(term.num_elements(), hinges.len());
    assert_eq!(term.name(), "hinge");
    for (e, hinge) in hinges.iter().enumerate() {
        assert_eq!(term.element_vertices(e), hinge.vertices);
        let p = mesh.positions();
        let len2 = (p[hinge.vertices[1] as usize] - p[hinge.vertices[0] as usize]).norm_squared();
        let areas = mesh.triangle_area(hinge.faces[0] as usize)
            + mesh.triangle_area(hinge.faces[1] as usize);
        let w = 3.0 * len2 / areas;
        assert!((term.rest()[e].weight - w).abs() < 1e-14 * w);
    }
}

/// Energy and gradient vanish at the rest state, flat or curved: flat grids of every pattern (jittered in
/// plane), grids jittered in 3D, a closed cylinder and a cylindrical panel.
#[test]
fn hinge_is_at_rest_on_flat_and_curved_rest_states() {
    let mut r = rng(7);
    let mut meshes = Vec::new();
    for d in [
        Diagonal::IJ,
        Diagonal::JI,
        Diagonal::Alternating,
        Diagonal::Crossed,
    ] {
        let g = Grid::new([6, 5], [1.2, 1.0]).diagonal(d);
        meshes.push((format!("flat {d:?}"), jittered_grid(&mut r, g, 0.2, false)));
        meshes.push((format!("curved {d:?}"), jittered_grid(&mut r, g, 0.3, true)));
    }
    meshes.push((
        "cylinder".into(),
        Cylinder::closed(0.5, 1.0, 16, 4).build().unwrap(),
    ));
    meshes.push((
        "panel".into(),
        Cylinder::panel(0.5, 1.0, 2.0, 10, 4).build().unwrap(),
    ));
    for (what, mesh) in meshes {
        let term = HingeBending::new(&mesh, material()).unwrap();
        assert!(term.num_elements() > 0);
        for e in 0..term.num_elements() {
            let x = gather(&term, e, mesh.positions());
            assert_eq!(term.element_energy(e, &x), 0.0, "{what}, hinge {e}");
            let d = term.hand_hessian(e, &x);
            assert_eq!(d.value, 0.0);
            assert!(
                grad_entries(&d.gradient).iter().all(|&v| v == 0.0),
                "{what}"
            );
            // Through duals, theta may differ from theta_rest in the last bit: the AD gradient is
            // round-off of `2 k w grad theta`, one radian's worth of force.
            let (_, g_ad, _) = ad12(|y| term.element_energy(e, y), &x);
            let (_, g_theta) = dihedral_angle_gradient(&x);
            let unit = 2.0 * term.stiffness() * term.rest()[e].weight;
            let scale = unit
                * grad_entries(&g_theta)
                    .iter()
                    .fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(
                grad_entries(&g_ad).iter().all(|v| v.abs() <= 1e-14 * scale),
                "{what}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// Invariants shared by both terms
// ---------------------------------------------------------------------------------------------------

/// A flat jittered grid (a valid rest state for both terms) and a deformed configuration of it.
fn flat_rest_and_deformed(seed: u64) -> (TriMesh, Vec<Vector3<f64>>) {
    let mut r = rng(seed);
    let mesh = jittered_grid(
        &mut r,
        Grid::new([5, 4], [1.0, 0.9]).diagonal(Diagonal::Alternating),
        0.2,
        false,
    );
    let x = perturbed(&mut r, mesh.positions(), 0.05);
    (mesh, x)
}

/// Energy, gradient and Hessian of every element, by the hand-derived path.
fn all_derivatives(
    term: &impl HandDerived<4>,
    x: &[Vector3<f64>],
) -> Vec<drape_energy::ElementDerivatives<4>> {
    (0..term.num_elements())
        .map(|e| term.hand_hessian(e, &gather(term, e, x)))
        .collect()
}

/// Under a random rotation `R` and translation: element energies unchanged, gradients rotated (`R g`),
/// Hessians rotated (`R H R^T`); and every element's forces sum to zero with zero net torque.
fn check_rigid_motion_invariance(what: &str, term: &impl HandDerived<4>, x: &[Vector3<f64>]) {
    let mut r = rng(8);
    let rot = random_rotation(&mut r);
    let shift = Vector3::new(3.0, -7.0, 11.0);
    let moved: Vec<Vector3<f64>> = x.iter().map(|p| rot * p + shift).collect();
    let before = all_derivatives(term, x);
    let after = all_derivatives(term, &moved);
    let m = rot.matrix();
    for (e, (b, a)) in before.iter().zip(&after).enumerate() {
        assert!(
            (a.value - b.value).abs() <= 1e-11 * b.value.abs().max(1e-300),
            "{what} element {e}: {} vs {}",
            a.value,
            b.value
        );
        let g_rot = b.gradient.map(|g| m * g);
        assert!(rel_diff(&grad_entries(&a.gradient), &grad_entries(&g_rot)) < 1e-10);
        let h_rot: HingeHessian =
            std::array::from_fn(|i| std::array::from_fn(|j| m * b.hessian[i][j] * m.transpose()));
        assert!(rel_diff(&hess_entries(&a.hessian), &hess_entries(&h_rot)) < 1e-10);
        let xe = gather(term, e, x);
        let force: Vector3<f64> = b.gradient.iter().sum();
        let torque: Vector3<f64> = xe.iter().zip(&b.gradient).map(|(p, g)| p.cross(g)).sum();
        let g_scale: f64 = b.gradient.iter().map(|g| g.norm()).sum();
        let t_scale: f64 = xe
            .iter()
            .zip(&b.gradient)
            .map(|(p, g)| p.norm() * g.norm())
            .sum();
        assert!(
            force.norm() <= 1e-13 * g_scale,
            "{what} element {e}: net force {force:?}"
        );
        assert!(
            torque.norm() <= 1e-13 * t_scale,
            "{what} element {e}: net torque {torque:?}"
        );
    }
}

#[test]
fn hinge_is_invariant_under_rigid_motion_and_its_forces_balance() {
    let mut r = rng(9);
    let mesh = jittered_grid(&mut r, Grid::new([5, 4], [1.0, 0.9]), 0.3, true);
    let x = perturbed(&mut r, mesh.positions(), 0.08);
    let term = HingeBending::new(&mesh, material()).unwrap();
    check_rigid_motion_invariance("hinge", &term, &x);
}

#[test]
fn quadratic_is_invariant_under_rigid_motion_and_its_forces_balance() {
    let (mesh, x) = flat_rest_and_deformed(10);
    let term = QuadraticBending::new(&mesh, material()).unwrap();
    check_rigid_motion_invariance("quadratic", &term, &x);
}

/// Both energies are scale free in `x` at fixed `k`: theta, `|e|^2 / A` and `3 |sum K_i x_i|^2 / A` do not
/// change when the rest mesh and the configuration are scaled by `s`. So the energy is unchanged, the
/// gradient scales by `1/s` and the Hessian by `1/s^2`, for `s = 1e6` and `1e-6`.
#[test]
fn both_energies_are_scale_free_at_fixed_stiffness() {
    let mut r = rng(11);
    let curved = jittered_grid(&mut r, Grid::new([4, 4], [1.0, 1.0]), 0.3, true);
    let x_curved = perturbed(&mut r, curved.positions(), 0.08);
    let (flat, x_flat) = flat_rest_and_deformed(12);
    for s in [1e6, 1e-6] {
        let scale = |p: &[Vector3<f64>]| p.iter().map(|v| v * s).collect::<Vec<_>>();
        let curved_s = curved.with_positions(scale(curved.positions())).unwrap();
        let flat_s = flat.with_positions(scale(flat.positions())).unwrap();
        let hinge = HingeBending::with_stiffness(&curved, 0.3).unwrap();
        let hinge_s = HingeBending::with_stiffness(&curved_s, 0.3).unwrap();
        compare_scaled(&hinge, &hinge_s, &x_curved, &scale(&x_curved), s);
        let quad = QuadraticBending::with_stiffness(&flat, 0.3).unwrap();
        let quad_s = QuadraticBending::with_stiffness(&flat_s, 0.3).unwrap();
        compare_scaled(&quad, &quad_s, &x_flat, &scale(&x_flat), s);
    }
}

fn compare_scaled(
    term: &impl HandDerived<4>,
    term_s: &impl HandDerived<4>,
    x: &[Vector3<f64>],
    x_s: &[Vector3<f64>],
    s: f64,
) {
    let (a, b) = (all_derivatives(term, x), all_derivatives(term_s, x_s));
    let (mut total, mut total_s) = (0.0, 0.0);
    for (e, (a, b)) in a.iter().zip(&b).enumerate() {
        total += a.value;
        total_s += b.value;
        assert!(
            (a.value - b.value).abs() <= 1e-12 * a.value,
            "{} element {e}, s = {s:e}: {} vs {}",
            term.name(),
            a.value,
            b.value
        );
        let g_s: Vec<f64> = grad_entries(&b.gradient).iter().map(|g| g * s).collect();
        assert!(rel_diff(&g_s, &grad_entries(&a.gradient)) < 1e-12);
        let h_s: Vec<f64> = hess_entries(&b.hessian).iter().map(|h| h * s * s).collect();
        assert!(rel_diff(&h_s, &hess_entries(&a.hessian)) < 1e-12);
    }
    assert!(total > 0.0 && (total - total_s).abs() <= 1e-12 * total);
}

/// The hand-derived gradient and Hessian (closed-form theta derivatives and the chain rule for the hinge;
/// the constant quadratic form for the quadratic model) equal plain 12-variable AD of `element_energy`.
#[test]
fn hand_derivatives_match_plain_ad_of_the_element_energy() {
    let mut r = rng(13);
    let curved = jittered_grid(
        &mut r,
        Grid::new([4, 4], [1.0, 1.0]).diagonal(Diagonal::Crossed),
        0.3,
        true,
    );
    let x = perturbed(&mut r, curved.positions(), 0.1);
    let hinge = HingeBending::new(&curved, material()).unwrap();
    check_hand_against_ad(&hinge, &x);
    let (flat, x_flat) = flat_rest_and_deformed(14);
    let quad = QuadraticBending::new(&flat, material()).unwrap();
    check_hand_against_ad(&quad, &x_flat);
}

fn check_hand_against_ad(term: &impl HandDerived<4>, x: &[Vector3<f64>]) {
    for e in 0..term.num_elements() {
        let xe = gather(term, e, x);
        let d = term.hand_hessian(e, &xe);
        let (v, g, h) = ad12(|y| term.element_energy(e, y), &xe);
        assert!(
            (d.value - v).abs() <= 1e-14 * v,
            "{} {e}: value",
            term.name()
        );
        assert!(d.value > 0.0);
        let eg = rel_diff(&grad_entries(&d.gradient), &grad_entries(&g));
        let eh = rel_diff(&hess_entries(&d.hessian), &hess_entries(&h));
        assert!(
            eg < 1e-10 && eh < 1e-10,
            "{} {e}: {eg:e} {eh:e}",
            term.name()
        );
        let (v2, g2) = term.hand_gradient(e, &xe);
        assert_eq!((v2, g2), (d.value, d.gradient));
    }
}

/// The reduced path, AD in the `R` reduced variables chained with the term's `reduced_map`
/// (`H = J^T H_q J + sum_k dpsi/dq_k Hess q_k`), equals plain AD in 12 variables; and `reduced_map`'s
/// `q` and Jacobian are those of the generic `reduced_coordinates`.
#[test]
fn reduced_chain_rule_matches_plain_ad() {
    let mut r = rng(15);
    let curved = jittered_grid(&mut r, Grid::new([4, 3], [1.0, 0.8]), 0.3, true);
    let x = perturbed(&mut r, curved.positions(), 0.1);
    let hinge = HingeBending::new(&curved, material()).unwrap();
    check_reduced_against_ad::<1>(&hinge, &x);
    let (flat, x_flat) = flat_rest_and_deformed(16);
    let quad = QuadraticBending::new(&flat, material()).unwrap();
    check_reduced_against_ad::<3>(&quad, &x_flat);
}

fn check_reduced_against_ad<const R: usize>(term: &impl ReducedEnergy<4, R>, x: &[Vector3<f64>]) {
    for e in 0..term.num_elements() {
        let xe = gather(term, e, x);
        let map = term.reduced_map(e, &xe);
        // q and its Jacobian against AD of the generic reduced coordinates.
        for k in 0..R {
            let (qk, gk, hk) = ad12(|y| term.reduced_coordinates(e, y)[k], &xe);
            assert!((map.q[k] - qk).abs() <= 4.0 * f64::EPSILON * qk.abs().max(1.0));
            assert!(rel_diff(&grad_entries(&map.jacobian[k]), &grad_entries(&gk)) < 1e-10);
            match &map.hessian {
                Some(h) => assert!(rel_diff(&hess_entries(&h[k]), &hess_entries(&hk)) < 1e-10),
                None => assert!(hess_entries(&hk).iter().all(|&v| v == 0.0)),
            }
        }
        // AD in R variables, then the chain rule.
        let (_, gq, hq) = hessian(
            |q: SVector<Dual2SVec64<R>, R>| term.reduced_energy(e, &q),
            &map.q,
        );
        let mut h: HingeHessian = [[Matrix3::zeros(); 4]; 4];
        for a in 0..4 {
            for b in 0..4 {
                for k in 0..R {
                    for l in 0..R {
                        h[a][b] += map.jacobian[k][a] * map.jacobian[l][b].transpose() * hq[(k, l)];
                    }
                    if let Some(hess) = &map.hessian {
                        h[a][b] += hess[k][a][b] * gq[k];
                    }
                }
            }
        }
        let (_, _, h_ad) = ad12(|y| term.element_energy(e, y), &xe);
        let err = rel_diff(&hess_entries(&h), &hess_entries(&h_ad));
        assert!(err < 1e-10, "{} {e}: reduced vs plain {err:e}", term.name());
    }
}

// ---------------------------------------------------------------------------------------------------
// HingeBending: large folds
// ---------------------------------------------------------------------------------------------------

/// A two-triangle mesh whose hinge has the angle `phi` (edge 1.5, feet 0.3 and 0.8, heights 0.9 and
/// 0.6), and its weight `3 |e|^2 / (A_A + A_B)` from that construction.
fn two_triangles(phi: f64) -> (TriMesh, f64) {
    let (len, h) = (1.5, [0.9, 0.6]);
    let x = hinge_in_frame(len, [0.3, 0.8], h, phi);
    let mesh = TriMesh::new(x.to_vec(), vec![[0, 1, 2], [1, 0, 3]]).unwrap();
    (
        mesh,
        3.0 * len * len / (len * h[0] / 2.0 + len * h[1] / 2.0),
    )
}

/// The energy is periodic: `theta - theta_rest` is wrapped into `(-pi, pi]`. A rest fold of `pi - 0.1`
/// deformed to `-pi + 0.1` (0.2 further, through the cut) costs `k w 0.2^2`, not `k w (2 pi - 0.2)^2`.
#[test]
fn hinge_energy_is_periodic_in_the_angle_difference() {
    let k = 0.7;
    let (rest_mesh, w) = two_triangles(PI - 0.1);
    let term = HingeBending::with_stiffness(&rest_mesh, k).unwrap();
    assert_eq!(term.hinges(), &[[0, 1, 2, 3]]);
    for (phi, delta) in [
        (-PI + 0.1, 0.2),
        (PI - 0.05, 0.05),
        (PI - 0.3, -0.2),
        (0.0, -(PI - 0.1)),
    ] {
        let (current, _) = two_triangles(phi);
        let x = gather(&term, 0, current.positions());
        let energy = term.element_energy(0, &x);
        let expected = k * w * delta * delta;
        assert!(
            (energy - expected).abs() < 1e-12 * expected,
            "phi = {phi}: {energy} vs {expected}"
        );
        let d = term.hand_hessian(0, &x);
        assert!((d.value - expected).abs() < 1e-12 * expected);
    }
}

/// Folding a flat hinge to `theta = pi - 1e-6` and back: the energy follows `k w theta^2` exactly, and
/// value, gradient and Hessian stay finite and equal to AD all the way.
#[test]
fn folding_nearly_shut_and_back_stays_finite_and_exact() {
    let k = 1.3;
    let (rest_mesh, w) = two_triangles(0.0);
    let term = HingeBending::with_stiffness(&rest_mesh, k).unwrap();
    let steps = 40;
    let top = PI - 1e-6;
    let path = (0..=steps)
        .chain((0..steps).rev())
        .map(|i| top * i as f64 / steps as f64);
    for phi in path {
        let (current, _) = two_triangles(phi);
        let x = gather(&term, 0, current.positions());
        let d = term.hand_hessian(0, &x);
        let expected = k * w * phi * phi;
        assert!((d.value - expected).abs() <= 1e-12 * expected.max(1e-300));
        assert!(grad_entries(&d.gradient).iter().all(|v| v.is_finite()));
        assert!(hess_entries(&d.hessian).iter().all(|v| v.is_finite()));
        let (_, g, h) = ad12(|y| term.element_energy(0, y), &x);
        if phi > 0.0 {
            assert!(rel_diff(&grad_entries(&d.gradient), &grad_entries(&g)) < 1e-10);
        }
        assert!(
            rel_diff(&hess_entries(&d.hessian), &hess_entries(&h)) < 1e-10,
            "phi = {phi}"
        );
    }
}

// ---------------------------------------------------------------------------------------------------
// QuadraticBending
// ---------------------------------------------------------------------------------------------------

/// The cotangent stencil of a flat hinge sums to zero and annihilates the positions (so every affine map
/// of them), on random flat hinges in random planes; with the known values on an equilateral pair
/// (`cot 60 = 1/sqrt 3`) and a pair of right isosceles triangles cut along their hypotenuse.
#[test]
fn stencil_annihilates_affine_functions_on_flat_hinges() {
    let mut r = rng(17);
    for _ in 0..1000 {
        let x = hinge_with_angle(&mut r, 0.0);
        let k = cotangent_stencil(&x);
        let k_scale: f64 = k.iter().map(|v| v.abs()).sum();
        assert!(k.iter().sum::<f64>().abs() < 1e-13 * k_scale);
        let x_scale = x.iter().map(|p| p.norm()).fold(0.0, f64::max);
        let q: Vector3<f64> = (0..4).map(|i| x[i] * k[i]).sum();
        assert!(q.norm() < 1e-13 * k_scale * x_scale, "{q:?}");
    }
    let s3 = 3.0f64.sqrt();
    let equilateral = hinge_in_frame(1.0, [0.5, 0.5], [s3 / 2.0, s3 / 2.0], 0.0);
    let expected = [2.0 / s3, 2.0 / s3, -2.0 / s3, -2.0 / s3];
    let k = cotangent_stencil(&equilateral);
    assert!(rel_diff(&k, &expected) < 1e-15, "{k:?}");
    // Hypotenuse of length 2 from (0,0) to (2,0), wings at (1, +-1): angles 45 deg at both ends.
    let square = hinge_in_frame(2.0, [0.5, 0.5], [1.0, 1.0], 0.0);
    let k = cotangent_stencil(&square);
    assert!(rel_diff(&k, &[2.0, 2.0, -2.0, -2.0]) < 1e-15, "{k:?}");
}

/// `K_i = |e| (d theta / d x_i) . n` on a flat hinge: the link between the two models that the
/// quadratic model's documentation derives.
#[test]
fn stencil_is_the_edge_length_times_the_normal_gradient_of_theta() {
    let mut r = rng(18);
    for _ in 0..500 {
        let x = hinge_with_angle(&mut r, 0.0);
        let e = x[1] - x[0];
        let n = e.cross(&(x[2] - x[0])).normalize();
        let (_, g) = dihedral_angle_gradient(&x);
        let from_theta: Vec<f64> = g.iter().map(|gi| e.norm() * gi.dot(&n)).collect();
        assert!(rel_diff(&cotangent_stencil(&x), &from_theta) < 1e-12);
    }
}

/// A curved rest state is refused with an error naming the first hinge that is not flat (a closed
/// cylinder; a flat grid with one vertex lifted by 1e-3), while an in-plane jitter is accepted.
#[test]
fn quadratic_rejects_curved_rest_states_naming_the_hinge() {
    let cylinder = Cylinder::closed(0.5, 1.0, 16, 4).build().unwrap();
    let first_curved = (0..cylinder.hinges().len())
        .find(|&e| {
            let v = cylinder.hinges().as_slice()[e].vertices;
            dihedral_angle(&v.map(|i| cylinder.positions()[i as usize])).abs() > 1e-6
        })
        .unwrap();
    match QuadraticBending::new(&cylinder, material()) {
        Err(EnergyError::InvalidRest { term, element, why }) => {
            assert_eq!(term, "quadratic");
            assert_eq!(element, first_curved);
            assert!(
                why.contains("hinge bending"),
                "the message names the fix: {why}"
            );
        }
        other => panic!("expected InvalidRest, got {other:?}"),
    }
    let grid_spec = Grid::new([4, 4], [1.0, 1.0]);
    let grid = grid_spec.build().unwrap();
    let mut p = grid.positions().to_vec();
    let lifted = grid_spec.vertex(2, 2);
    p[lifted as usize].z = 1e-3;
    let bumped = grid.with_positions(p).unwrap();
    match QuadraticBending::with_stiffness(&bumped, 1.0) {
        Err(EnergyError::InvalidRest { element, .. }) => {
            assert!(
                bumped.hinges().as_slice()[element]
                    .vertices
                    .contains(&lifted)
            );
        }
        other => panic!("expected InvalidRest, got {other:?}"),
    }
    let mut r = rng(19);
    let jittered = jittered_grid(
        &mut r,
        Grid::new([4, 4], [1.0, 1.0]).plane(Plane::YZ),
        0.3,
        false,
    );
    assert!(QuadraticBending::with_stiffness(&jittered, 1.0).is_ok());
    // A lift of 1e-4 x the tolerance (a residual far below it) is accepted as flat.
    let mut p = grid.positions().to_vec();
    p[lifted as usize].z = 1e-4 * FLATNESS_TOLERANCE;
    assert!(QuadraticBending::with_stiffness(&grid.with_positions(p).unwrap(), 1.0).is_ok());
}

#[test]
fn quadratic_hessian_is_constant() {
    let (mesh, x) = flat_rest_and_deformed(20);
    let term = QuadraticBending::new(&mesh, material()).unwrap();
    let mut r = rng(21);
    let y = perturbed(&mut r, &x, 0.3);
    for e in 0..term.num_elements() {
        let a = term.hand_hessian(e, &gather(&term, e, &x));
        let b = term.hand_hessian(e, &gather(&term, e, &y));
        assert_eq!(a.hessian, b.hessian);
        assert_ne!(a.value, b.value);
    }
}

// ---------------------------------------------------------------------------------------------------
// Where the two models agree and where they differ
// ---------------------------------------------------------------------------------------------------

/// At a flat rest state both models have the same Hessian for normal displacements, and differ in plane.
///
/// At rest `theta = theta_rest`, so the hinge Hessian is `2 k w grad theta grad theta^T`, and on a flat
/// hinge every `grad_i theta` is along the normal `n`: the hinge Hessian is `2 k w g_i g_j n n^T` with
/// `g_i = grad_i theta . n`, and it has no in-plane entries (in-plane motion does not change theta to
/// first order). The quadratic model's Hessian is `2 k (3 / (A_A + A_B)) K_i K_j I_3` with
/// `K_i = |e| g_i`, so its normal-normal part is the same number, but the identity also puts
/// `2 k w' K_i K_j` on both in-plane directions: `|sum K_i x_i|^2` contains the squared discrete Laplacian
/// of the in-plane coordinates, which is zero for affine (rigid or uniformly stretched) motion but not for
/// general in-plane motion. The quadratic model equals the hinge only for isometric deformations, where
/// that in-plane Laplacian vanishes to leading order (Bergou et al. 2006; Wardetzky et al. 2007).
#[test]
fn hinge_and_quadratic_share_the_normal_hessian_at_a_flat_rest() {
    let mut r = rng(22);
    for plane in [Plane::XY, Plane::XZ] {
        for d in [
            Diagonal::IJ,
            Diagonal::JI,
            Diagonal::Alternating,
            Diagonal::Crossed,
        ] {
            let grid = Grid::new([5, 4], [1.0, 0.8]).diagonal(d).plane(plane);
            let (e1, e2) = plane.axes();
            let n = e1.cross(&e2);
            for (jitter, mesh) in [
                (false, grid.build().unwrap()),
                (true, jittered_grid(&mut r, grid, 0.2, false)),
            ] {
                let hinge = HingeBending::new(&mesh, material()).unwrap();
                let quad = QuadraticBending::new(&mesh, material()).unwrap();
                let (mut in_plane_quad, mut max_entry) = (0.0f64, 0.0f64);
                for e in 0..hinge.num_elements() {
                    let x = gather(&hinge, e, mesh.positions());
                    let hh = hinge.hand_hessian(e, &x).hessian;
                    let hq = quad.hand_hessian(e, &x).hessian;
                    let scale = hess_entries(&hh).iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    max_entry = max_entry.max(scale);
                    for a in 0..4 {
                        for b in 0..4 {
                            let nn_h = n.dot(&(hh[a][b] * n));
                            let nn_q = n.dot(&(hq[a][b] * n));
                            assert!(
                                (nn_h - nn_q).abs() <= 1e-12 * scale,
                                "{plane:?} {d:?} jitter {jitter}, hinge {e} block ({a},{b}): normal \
                                 entries {nn_h} vs {nn_q}"
                            );
                            // The hinge has nothing but the normal-normal entry.
                            let rest = hh[a][b] - n * n.transpose() * nn_h;
                            assert!(rest.abs().max() <= 1e-12 * scale, "hinge in-plane entry");
                            // The quadratic model has the same number on both in-plane directions.
                            for t in [e1, e2] {
                                let tt_q = t.dot(&(hq[a][b] * t));
                                assert!((tt_q - nn_q).abs() <= 1e-12 * scale);
                                in_plane_quad = in_plane_quad.max(tt_q.abs());
                            }
                        }
                    }
                }
                assert!(
                    in_plane_quad > 0.1 * max_entry,
                    "quadratic in-plane entries present"
                );
            }
        }
    }
}

/// Rolls the flat `L x W` grid isometrically onto a cylinder of radius `R` whose axis is the in-plane
/// direction at angle `beta + pi/2` (bending direction `m` at angle `beta`): `u = p . m`,
/// `X = p - u m + R sin(u / R) m + R (1 - cos(u / R)) n`.
fn rolled(mesh: &TriMesh, radius: f64, beta: f64) -> Vec<Vector3<f64>> {
    let m = Vector3::new(beta.cos(), beta.sin(), 0.0);
    mesh.positions()
        .iter()
        .map(|p| {
            let u = p.dot(&m);
            p - m * u
                + m * (radius * (u / radius).sin())
                + Vector3::z() * (radius * (1.0 - (u / radius).cos()))
        })
        .collect()
}

/// A lattice of equilateral triangles of side `a`: `nx` triangles pairs per row, `ny` rows; row `j` is
/// shifted by `a/2` when `j` is odd. Vertex `(i, j)` is `j (nx + 1) + i`.
fn equilateral_lattice(nx: usize, ny: usize, a: f64) -> TriMesh {
    let h = a * 3.0f64.sqrt() / 2.0;
    let v = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut positions = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let shift = if j % 2 == 1 { 0.5 } else { 0.0 };
            positions.push(Vector3::new((i as f64 + shift) * a, j as f64 * h, 0.0));
        }
    }
    let mut triangles = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            if j % 2 == 0 {
                triangles.push([v(i, j), v(i + 1, j), v(i, j + 1)]);
                triangles.push([v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)]);
            } else {
                triangles.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                triangles.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
    }
    TriMesh::new(positions, triangles).unwrap()
}

fn mesh_area(mesh: &TriMesh) -> f64 {
    (0..mesh.num_triangles())
        .map(|t| mesh.triangle_area(t))
        .sum()
}

fn total_energy(term: &impl ElementEnergy<4>, x: &[Vector3<f64>]) -> f64 {
    (0..term.num_elements())
        .map(|e| term.element_energy(e, &gather(term, e, x)))
        .sum()
}

/// Isometric bending of a flat unit square into a cylinder (curvature `kappa = 1`), against the plate's
/// `D/2 kappa^2 A` with the plate constant `k = D/6`, under refinement, for every pattern and several
/// bending directions. Printed, because what it shows is a property of the discretisation:
///
/// * On pattern `IJ` bent along an axis only the edges parallel to the cylinder axis bend, each with
///   `theta = h / R` and weight 3, so the hinge energy is exactly `3 k (n - 1)/n kappa^2 A`, i.e.
///   `(n - 1)/n` times the plate's: the constant `k = D/6` is exact in the limit. Bent across the diagonals
///   (`beta = 45 deg`) it tends to 3 times the plate's, along them (`beta = -45 deg`) to 1. On equilateral
///   triangles it tends to 1 in every direction. The test asserts those closed forms and limits.
/// * The two models agree with each other under refinement (same leading term; the quadratic model is
///   exact for isometries): their ratio tends to 1 like `h^2`. The test asserts that too.
#[test]
fn isometric_roll_of_a_flat_strip_against_the_plate() {
    let k = 1.0; // the plate constant k = D/6, so D = 6
    let d_plate = 6.0 * k;
    let (radius, area) = (1.0, 1.0);
    let plate = d_plate / 2.0 * area / (radius * radius);
    let betas = [
        ("0", 0.0),
        ("90", FRAC_PI_2),
        ("45", PI / 4.0),
        ("-45", -PI / 4.0),
    ];
    println!("E / (D/2 kappa^2 A) for a unit square rolled to R = 1 (hinge | quadratic):");
    for d in [
        Diagonal::IJ,
        Diagonal::JI,
        Diagonal::Alternating,
        Diagonal::Crossed,
    ] {
        for (name, beta) in betas {
            let mut line = format!("{:>12} beta = {name:>3}:", format!("{d:?}"));
            let mut previous_gap = f64::NAN;
            for n in [8, 16, 32, 64] {
                let mesh = Grid::new([n, n], [1.0, 1.0]).diagonal(d).build().unwrap();
                let x = rolled(&mesh, radius, beta);
                let hinge = HingeBending::with_stiffness(&mesh, k).unwrap();
                let quad = QuadraticBending::with_stiffness(&mesh, k).unwrap();
                let (eh, eq) = (total_energy(&hinge, &x), total_energy(&quad, &x));
                line += &format!("  n={n}: {:.4} | {:.4}", eh / plate, eq / plate);
                if d == Diagonal::IJ && (beta == 0.0 || beta == FRAC_PI_2) {
                    // Closed forms: (n - 1) n axial hinges, theta = h / R, weight 3 h^2 / h^2 = 3; the
                    // quadratic one has |q| = 2 R (1 - cos(h / R)) on the same hinges.
                    let h = 1.0 / n as f64;
                    let hinges = ((n - 1) * n) as f64;
                    let hinge_exact = hinges * k * 3.0 * (h / radius).powi(2);
                    let q = 2.0 * radius * (1.0 - (h / radius).cos());
                    let quad_exact = hinges * k * 3.0 / (h * h) * q * q;
                    assert!(
                        (eh - hinge_exact).abs() < 1e-11 * hinge_exact,
                        "{eh} vs {hinge_exact}"
                    );
                    assert!(
                        (eq - quad_exact).abs() < 1e-11 * quad_exact,
                        "{eq} vs {quad_exact}"
                    );
                }
                let gap = (eq / eh - 1.0).abs();
                if n == 64 {
                    assert!(
                        gap < 1e-3,
                        "{d:?} {name}: models differ by {gap:e} at n = 64"
                    );
                    assert!(
                        gap < previous_gap / 3.0,
                        "{d:?} {name}: gap {gap:e} did not shrink like h^2 from {previous_gap:e}"
                    );
                }
                previous_gap = gap;
                if d == Diagonal::IJ && n == 64 {
                    let limit = if name == "45" { 3.0 } else { 1.0 };
                    let ratio = eh / plate;
                    assert!(
                        (ratio - limit).abs() < 0.06 * limit,
                        "IJ {name}: ratio {ratio} not near {limit}"
                    );
                }
            }
            println!("{line}");
        }
    }
    // Equilateral triangles: the same factor 3 in every direction.
    for (name, beta) in [
        ("0", 0.0),
        ("30", PI / 6.0),
        ("45", PI / 4.0),
        ("90", FRAC_PI_2),
    ] {
        let mut line = format!(" equilateral beta = {name:>3}:");
        let mut ratio = 0.0;
        for n in [8, 16, 32, 64] {
            let mesh =
                equilateral_lattice(n, (n as f64 * 2.0 / 3.0f64.sqrt()) as usize, 1.0 / n as f64);
            let plate = d_plate / 2.0 * mesh_area(&mesh) / (radius * radius);
            let x = rolled(&mesh, radius, beta);
            let hinge = HingeBending::with_stiffness(&mesh, k).unwrap();
            let quad = QuadraticBending::with_stiffness(&mesh, k).unwrap();
            let (eh, eq) = (total_energy(&hinge, &x), total_energy(&quad, &x));
            line += &format!("  n={n}: {:.4} | {:.4}", eh / plate, eq / plate);
            ratio = eh / plate;
        }
        println!("{line}");
        assert!((ratio - 1.0).abs() < 0.06, "equilateral {name}: {ratio}");
    }
}

/// A small-deflection spherical cap `z = kappa/2 (x^2 + y^2)` (`kappa = 1e-3`, so nonlinear terms are
/// 1e-6 relative) against the plate's mean-curvature energy `D/2 (2H)^2 A = 12 k kappa^2 A` (`k = D/6`).
/// On equilateral triangles the edge-based energy tends to `k (12 H^2 - 8 K)` per unit area, which at an
/// umbilic point (`H^2 = K`) is `4 k kappa^2`: ratio 1/3. On pattern `IJ` it tends to
/// `3 k [(C12 + C22)^2 + (C11 + C12)^2 + 4 C12^2]` with `C` the curvature tensor: ratio 1/2. (The same
/// formulas give the cylinder limits above.) Printed and asserted: no single constant makes both
/// developable and umbilic bending right.
#[test]
fn small_deflection_sphere_cap_shows_what_the_plate_constant_misses() {
    let (k, kappa) = (1.0, 1e-3);
    let cap = |mesh: &TriMesh| -> Vec<Vector3<f64>> {
        mesh.positions()
            .iter()
            .map(|p| Vector3::new(p.x, p.y, kappa / 2.0 * (p.x * p.x + p.y * p.y)))
            .collect()
    };
    let mut last = [0.0; 2];
    for n in [8, 16, 32, 64] {
        let lattice =
            equilateral_lattice(n, (n as f64 * 2.0 / 3.0f64.sqrt()) as usize, 1.0 / n as f64);
        let grid = Grid::new([n, n], [1.0, 1.0]).build().unwrap();
        let mut line = format!("sphere cap n={n}:");
        for (slot, (name, mesh)) in [("equilateral", &lattice), ("IJ", &grid)]
            .into_iter()
            .enumerate()
        {
            // 2H = kappa1 + kappa2 = 2 kappa; the plate's D/2 (2H)^2 A with D = 6 k.
            let plate = 3.0 * k * (2.0 * kappa).powi(2) * mesh_area(mesh);
            let hinge = HingeBending::with_stiffness(mesh, k).unwrap();
            let quad = QuadraticBending::with_stiffness(mesh, k).unwrap();
            let x = cap(mesh);
            let (eh, eq) = (total_energy(&hinge, &x), total_energy(&quad, &x));
            line += &format!("  {name}: {:.4} | {:.4}", eh / plate, eq / plate);
            last[slot] = eh / plate;
        }
        println!("{line}");
    }
    assert!(
        (last[0] - 1.0 / 3.0).abs() < 0.05 / 3.0,
        "equilateral sphere ratio {}",
        last[0]
    );
    assert!(
        (last[1] - 0.5).abs() < 0.05 * 0.5,
        "IJ sphere ratio {}",
        last[1]
    );
}

/// Central finite differences of the hand-derived energy and gradient converge to the hand-derived
/// gradient and Hessian at the rate `h^2`, over the step sweep 1e-2 .. 1e-6 (a third opinion beside AD,
/// independent of num-dual). The error curve is printed.
#[test]
fn finite_differences_converge_to_the_hand_derivatives() {
    let mut r = rng(23);
    let curved = jittered_grid(&mut r, Grid::new([3, 3], [1.0, 1.0]), 0.3, true);
    let x = perturbed(&mut r, curved.positions(), 0.1);
    let hinge = HingeBending::new(&curved, material()).unwrap();
    let (flat, x_flat) = flat_rest_and_deformed(24);
    let quad = QuadraticBending::new(&flat, material()).unwrap();
    fd_sweep(&hinge, &x, 4);
    fd_sweep(&quad, &x_flat, 4);
}

fn fd_sweep(term: &impl HandDerived<4>, x: &[Vector3<f64>], e: usize) {
    let xe = gather(term, e, x);
    let d = term.hand_hessian(e, &xe);
    let shifted = |i: usize, step: f64| {
        let mut y = xe;
        y[i / 3][i % 3] += step;
        y
    };
    let mut errors = Vec::new();
    for step in [1e-2, 1e-3, 1e-4, 1e-5, 1e-6] {
        let mut g_fd = [Vector3::zeros(); 4];
        let mut h_fd: HingeHessian = [[Matrix3::zeros(); 4]; 4];
        for i in 0..12 {
            let (plus, minus) = (shifted(i, step), shifted(i, -step));
            g_fd[i / 3][i % 3] =
                (term.element_energy(e, &plus) - term.element_energy(e, &minus)) / (2.0 * step);
            let (gp, gm) = (
                term.hand_gradient(e, &plus).1,
                term.hand_gradient(e, &minus).1,
            );
            for a in 0..4 {
                h_fd[a][i / 3].set_column(i % 3, &((gp[a] - gm[a]) / (2.0 * step)));
            }
        }
        let eg = rel_diff(&grad_entries(&g_fd), &grad_entries(&d.gradient));
        let eh = rel_diff(&hess_entries(&h_fd), &hess_entries(&d.hessian));
        errors.push((step, eg, eh));
    }
    let curve: Vec<String> = errors
        .iter()
        .map(|(h, g, hh)| format!("h={h:.0e}: {g:.1e} {hh:.1e}"))
        .collect();
    println!(
        "{} element {e}: gradient, Hessian errors: {}",
        term.name(),
        curve.join(", ")
    );
    let (_, g2, h2) = errors[0];
    let (_, g3, h3) = errors[1];
    // h^2: a tenth of the step, at least ~50x smaller error (unless already at round-off).
    assert!(
        g3 < g2 / 50.0 || g3 < 1e-9,
        "{}: gradient FD rate",
        term.name()
    );
    assert!(
        h3 < h2 / 50.0 || h3 < 1e-9,
        "{}: Hessian FD rate",
        term.name()
    );
    let best_g = errors.iter().map(|e| e.1).fold(f64::INFINITY, f64::min);
    let best_h = errors.iter().map(|e| e.2).fold(f64::INFINITY, f64::min);
    assert!(
        best_g < 1e-7 && best_h < 1e-7,
        "{}: best FD errors {best_g:e} {best_h:e}",
        term.name()
    );
}

#[test]
fn in_place_and_upper_derivatives_are_the_same_numbers() {
    let mut r = rng(91);
    for _ in 0..200 {
        let x: [Vector3<f64>; 4] = std::array::from_fn(|_| {
            Vector3::new(
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
            )
        });
        let (theta, g, h) = dihedral_angle_derivatives(&x);
        // Stale contents must be overwritten, not added to.
        let mut gi = [Vector3::repeat(7.0); 4];
        let mut hi: HingeHessian = [[Matrix3::repeat(7.0); 4]; 4];
        let ti = dihedral_angle_derivatives_into(&x, &mut gi, &mut hi);
        assert_eq!((ti, gi, hi), (theta, g, h));
        let mut gu = [Vector3::repeat(7.0); 4];
        let mut hu: HingeHessian = [[Matrix3::repeat(7.0); 4]; 4];
        let tu = dihedral_angle_derivatives_upper_into(&x, &mut gu, &mut hu);
        assert_eq!((tu, gu), (theta, g));
        for k in 0..4 {
            for l in 0..4 {
                let expected = if k <= l { h[k][l] } else { Matrix3::zeros() };
                assert_eq!(hu[k][l], expected, "block ({k}, {l})");
            }
        }
    }
}
