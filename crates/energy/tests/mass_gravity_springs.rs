//! Lumped masses, gravity and springs: hand-checked values, hand-derived derivatives against AD,
//! invariances, scaling and the validation of their inputs.

use std::f64::consts::PI;

use drape_energy::{
    ElementEnergy, EnergyError, Gravity, HandDerived, STANDARD_GRAVITY, Scalar, Spring,
    SpringEnergy, constant_masses, lumped_masses,
};
use drape_mesh::{Diagonal, Grid, Sphere, TriMesh};
use nalgebra::{Rotation3, SMatrix, SVector, Vector3};
use num_dual::{Dual2SVec64, DualSVec64, gradient, hessian};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

fn random_vector(r: &mut ChaCha8Rng, a: f64) -> Vector3<f64> {
    Vector3::new(
        r.random_range(-a..a),
        r.random_range(-a..a),
        r.random_range(-a..a),
    )
}

fn random_rotation(r: &mut ChaCha8Rng) -> Rotation3<f64> {
    Rotation3::new(random_vector(r, 1.0).normalize() * r.random_range(0.1..PI))
}

fn assert_rel(actual: f64, expected: f64, tol: f64, what: &str) {
    let scale = actual.abs().max(expected.abs());
    assert!(
        (actual - expected).abs() <= tol * scale,
        "{what}: {actual:e} vs {expected:e}"
    );
}

/// `max |a - b| / max |b|` (`max |a - b|` when `b` is zero).
fn rel_diff<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (a - b).amax() / if scale > 0.0 { scale } else { 1.0 }
}

fn unpack<T: Scalar, const D: usize, const N: usize>(v: &SVector<T, D>) -> [Vector3<T>; N] {
    std::array::from_fn(|a| Vector3::new(v[3 * a], v[3 * a + 1], v[3 * a + 2]))
}

fn pack<const D: usize, const N: usize>(x: &[Vector3<f64>; N]) -> SVector<f64, D> {
    SVector::from_iterator(x.iter().flat_map(|p| p.iter().copied()))
}

/// AD value, gradient and Hessian of one element, `D = 3 N` variables.
fn ad<E: ElementEnergy<N>, const N: usize, const D: usize>(
    term: &E,
    e: usize,
    x: &[Vector3<f64>; N],
) -> (f64, SVector<f64, D>, SMatrix<f64, D, D>) {
    hessian(
        |v: SVector<Dual2SVec64<D>, D>| term.element_energy(e, &unpack::<_, D, N>(&v)),
        &pack::<D, N>(x),
    )
}

/// The hand-derived derivatives as flat vectors and matrices.
fn hand<E: HandDerived<N>, const N: usize, const D: usize>(
    term: &E,
    e: usize,
    x: &[Vector3<f64>; N],
) -> (f64, SVector<f64, D>, SMatrix<f64, D, D>) {
    let d = term.hand_hessian(e, x);
    let g = SVector::from_fn(|i, _| d.gradient[i / 3][i % 3]);
    let h = SMatrix::from_fn(|i, j| d.hessian[i / 3][j / 3][(i % 3, j % 3)]);
    let (value, g1) = term.hand_gradient(e, x);
    assert_eq!(
        value, d.value,
        "hand_gradient and hand_hessian disagree on the value"
    );
    assert_eq!(
        g1, d.gradient,
        "hand_gradient and hand_hessian disagree on the gradient"
    );
    (d.value, g, h)
}

fn gather<E: ElementEnergy<N>, const N: usize>(
    term: &E,
    e: usize,
    x: &[Vector3<f64>],
) -> [Vector3<f64>; N] {
    term.element_vertices(e).map(|v| x[v as usize])
}

fn total<E: ElementEnergy<N>, const N: usize>(term: &E, x: &[Vector3<f64>]) -> f64 {
    (0..term.num_elements())
        .map(|e| term.element_energy(e, &gather(term, e, x)))
        .sum()
}

fn mesh_area(mesh: &TriMesh) -> f64 {
    (0..mesh.num_triangles())
        .map(|t| mesh.triangle_area(t))
        .sum()
}

fn perturbed(mesh: &TriMesh, a: f64, r: &mut ChaCha8Rng) -> Vec<Vector3<f64>> {
    mesh.positions()
        .iter()
        .map(|p| p + random_vector(r, a))
        .collect()
}

// ---------------------------------------------------------------------------------------------------
// Masses
// ---------------------------------------------------------------------------------------------------

#[test]
fn each_triangle_gives_a_third_of_its_mass_to_each_of_its_vertices() {
    // Triangle 0 = [0, 1, 2] has base 2 and height 1: area 1. Triangle 1 = [0, 2, 3] has
    // (2, 1, 0) x (0, 3, 0) = (0, 0, 6): area 3. With density 3 kg/m^2 they weigh 3 kg and 9 kg.
    let mesh = TriMesh::new(
        vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(2.0, 0.0, 0.0),
            Vector3::new(2.0, 1.0, 0.0),
            Vector3::new(0.0, 3.0, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .unwrap();
    let m = lumped_masses(&mesh, 3.0).unwrap();
    let expected = [1.0 + 3.0, 1.0, 1.0 + 3.0, 3.0];
    for (v, (got, want)) in m.iter().zip(expected).enumerate() {
        assert_rel(*got, want, 1e-15, &format!("vertex {v}"));
    }
}

#[test]
fn lumped_masses_sum_to_density_times_rest_area() {
    let grid = Grid::new([7, 5], [1.4, 0.9])
        .diagonal(Diagonal::Crossed)
        .build()
        .unwrap();
    let m = lumped_masses(&grid, 0.2).unwrap();
    assert_rel(m.iter().sum(), 0.2 * 1.4 * 0.9, 1e-14, "grid mass");
    let ball = Sphere::new(0.5, 3).build().unwrap();
    let m = lumped_masses(&ball, 0.15).unwrap();
    assert_rel(
        m.iter().sum(),
        0.15 * mesh_area(&ball),
        1e-14,
        "sphere mass",
    );
    assert!(m.iter().all(|&v| v > 0.0));
    // Masses scale with area: s^2 at fixed areal density.
    for s in [1e6, 1e-6] {
        let big = ball
            .with_positions(ball.positions().iter().map(|p| p * s).collect())
            .unwrap();
        let ms = lumped_masses(&big, 0.15).unwrap();
        for (a, b) in ms.iter().zip(&m) {
            assert_rel(*a, b * s * s, 1e-12, "scaled mass");
        }
    }
}

#[test]
fn masses_reject_non_positive_or_non_finite_values() {
    let grid = Grid::new([1, 1], [1.0, 1.0]).build().unwrap();
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = lumped_masses(&grid, bad).unwrap_err();
        assert!(
            matches!(
                err,
                EnergyError::InvalidParameter {
                    parameter: "density",
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("kg/m^2"), "{err}");
        assert!(constant_masses(3, bad).is_err());
    }
    assert_eq!(constant_masses(3, 0.5).unwrap(), vec![0.5; 3]);
}

// ---------------------------------------------------------------------------------------------------
// Gravity
// ---------------------------------------------------------------------------------------------------

fn gravity_on(mesh: &TriMesh) -> Gravity {
    let g = Vector3::new(0.3, -0.2, -STANDARD_GRAVITY);
    Gravity::new(lumped_masses(mesh, 0.25).unwrap(), g).unwrap()
}

#[test]
fn gravity_energy_is_minus_mass_times_g_dot_x() {
    let mut r = rng(20);
    let ball = Sphere::new(0.5, 2).build().unwrap();
    let gravity = gravity_on(&ball);
    let x = perturbed(&ball, 0.1, &mut r);
    let expected: f64 = x
        .iter()
        .zip(gravity.masses())
        .map(|(p, m)| -m * gravity.g().dot(p))
        .sum();
    assert_rel(total(&gravity, &x), expected, 1e-13, "gravity energy");
    assert!(!gravity.is_internal());
    assert_eq!(gravity.element_vertices(7), [7]);
    // Translating by t changes the energy by -M g . t, the work of the weight.
    let t = Vector3::new(0.5, 1.0, -2.0);
    let moved: Vec<_> = x.iter().map(|p| p + t).collect();
    let mass: f64 = gravity.masses().iter().sum();
    assert_rel(
        total(&gravity, &moved) - total(&gravity, &x),
        -mass * gravity.g().dot(&t),
        1e-12,
        "work of the weight",
    );
}

#[test]
fn gravity_hand_derivatives_equal_ad() {
    let mut r = rng(21);
    let ball = Sphere::new(0.5, 1).build().unwrap();
    let gravity = gravity_on(&ball);
    let x = perturbed(&ball, 0.1, &mut r);
    for v in 0..gravity.num_elements() {
        let xe = gather(&gravity, v, &x);
        let (va, ga, ha) = ad::<_, 1, 3>(&gravity, v, &xe);
        let (vh, gh, hh) = hand::<_, 1, 3>(&gravity, v, &xe);
        assert_rel(vh, va, 1e-12, "value");
        assert!(rel_diff(&gh, &ga) <= 1e-12, "vertex {v}: gradient");
        assert_eq!(
            ha,
            SMatrix::<f64, 3, 3>::zeros(),
            "AD Hessian of a linear energy"
        );
        assert_eq!(hh, SMatrix::<f64, 3, 3>::zeros(), "hand Hessian");
        let weight = gravity.g() * gravity.masses()[v];
        assert!(rel_diff(&gh, &(-weight)) <= 1e-15, "gradient = -m g");
    }
}

#[test]
fn gravity_energy_scales_linearly_with_length_at_fixed_masses() {
    let mut r = rng(22);
    let grid = Grid::new([3, 3], [1.0, 1.0]).build().unwrap();
    let gravity = gravity_on(&grid);
    let x = perturbed(&grid, 0.1, &mut r);
    for s in [1e6, 1e-6] {
        let y: Vec<_> = x.iter().map(|p| p * s).collect();
        assert_rel(
            total(&gravity, &y),
            s * total(&gravity, &x),
            1e-12,
            "scaled gravity",
        );
    }
}

#[test]
fn gravity_rejects_bad_masses_and_fields() {
    let g = Vector3::new(0.0, 0.0, -STANDARD_GRAVITY);
    let err = Gravity::new(vec![1.0, -1.0, 2.0], g).unwrap_err();
    assert!(
        matches!(err, EnergyError::InvalidRest { element: 1, .. }),
        "{err}"
    );
    assert!(Gravity::new(vec![1.0, f64::NAN], g).is_err());
    assert!(Gravity::new(vec![1.0], Vector3::new(0.0, f64::INFINITY, 0.0)).is_err());
    assert!(
        Gravity::new(vec![0.0, 1.0], g).is_ok(),
        "massless vertices are allowed"
    );
}

// ---------------------------------------------------------------------------------------------------
// Springs
// ---------------------------------------------------------------------------------------------------

fn random_springs(r: &mut ChaCha8Rng, n: usize) -> (SpringEnergy, Vec<Vector3<f64>>) {
    let x: Vec<_> = (0..n).map(|_| random_vector(r, 1.0)).collect();
    let springs = (0..3 * n)
        .map(|_| {
            let i = r.random_range(0..n as u32);
            let j = (i + r.random_range(1..n as u32)) % n as u32;
            let l = (x[i as usize] - x[j as usize]).norm();
            Spring {
                vertices: [i, j],
                // From strongly compressed to strongly stretched.
                rest_length: l * r.random_range(0.3..3.0),
                stiffness: r.random_range(0.1..100.0),
            }
        })
        .collect();
    (SpringEnergy::new(n, springs).unwrap(), x)
}

#[test]
fn spring_energy_is_half_k_times_the_squared_elongation() {
    let springs = SpringEnergy::new(
        2,
        vec![Spring {
            vertices: [0, 1],
            rest_length: 2.0,
            stiffness: 8.0,
        }],
    )
    .unwrap();
    // l = |(3, 4, 0)| = 5: E = 1/2 8 (5 - 2)^2 = 36 J, dE/dx0 = 8 (5 - 2) (3, 4, 0)/5 = (14.4, 19.2, 0).
    let x = [Vector3::new(3.0, 4.0, 0.0), Vector3::zeros()];
    let (value, g) = springs.hand_gradient(0, &x);
    assert_rel(springs.element_energy(0, &x), 36.0, 1e-15, "energy");
    assert_rel(value, 36.0, 1e-15, "hand energy");
    assert!((g[0] - Vector3::new(14.4, 19.2, 0.0)).norm() <= 1e-14);
    assert!((g[1] + g[0]).norm() == 0.0);
}

#[test]
fn spring_hand_derivatives_equal_ad_when_stretched_and_compressed() {
    let mut r = rng(30);
    let (springs, x) = random_springs(&mut r, 12);
    let mut compressed_with_negative_eigenvalue = 0;
    for s in 0..springs.num_elements() {
        let xe = gather(&springs, s, &x);
        let (va, ga, ha) = ad::<_, 2, 6>(&springs, s, &xe);
        let (vh, gh, hh) = hand::<_, 2, 6>(&springs, s, &xe);
        assert_rel(vh, va, 1e-12, "value");
        assert!(rel_diff(&gh, &ga) <= 1e-12, "spring {s}: gradient");
        assert!(
            rel_diff(&hh, &ha) <= 1e-12,
            "spring {s}: Hessian\n{hh}\nvs AD\n{ha}"
        );
        assert_eq!(hh, hh.transpose(), "spring {s}: symmetric");
        let sp = springs.springs()[s];
        if (xe[0] - xe[1]).norm() < sp.rest_length
            && hh.symmetric_eigenvalues().min() < -1e-12 * hh.amax()
        {
            compressed_with_negative_eigenvalue += 1;
        }
    }
    assert!(
        compressed_with_negative_eigenvalue > 0,
        "a compressed spring's transverse stiffness k (1 - L/l) is negative"
    );
}

#[test]
fn springs_are_free_at_rest_and_invariant_under_rigid_motion() {
    let mut r = rng(31);
    let ball = Sphere::new(0.5, 2).build().unwrap();
    let springs = SpringEnergy::from_edges(&ball, 40.0).unwrap();
    assert_eq!(springs.num_elements(), ball.edges().len());
    let rest = ball.positions();
    assert!(total(&springs, rest) <= 1e-28 * 40.0);
    for s in 0..springs.num_elements() {
        let (_, g) = springs.hand_gradient(s, &gather(&springs, s, rest));
        assert!(g[0].norm() <= 1e-13 * 40.0, "spring {s} at rest: {g:?}");
    }
    let x = perturbed(&ball, 0.05, &mut r);
    let before = total(&springs, &x);
    let q = random_rotation(&mut r);
    let t = random_vector(&mut r, 3.0);
    let moved: Vec<_> = x.iter().map(|p| q * p + t).collect();
    assert_rel(total(&springs, &moved), before, 1e-12, "rigid motion");
}

#[test]
fn spring_forces_and_torques_sum_to_zero() {
    let mut r = rng(32);
    let (springs, x) = random_springs(&mut r, 10);
    for s in 0..springs.num_elements() {
        let xe = gather(&springs, s, &x);
        let (_, ga, _) = ad::<_, 2, 6>(&springs, s, &xe);
        let g = [0, 1].map(|a| Vector3::new(ga[3 * a], ga[3 * a + 1], ga[3 * a + 2]));
        let scale = g[0].norm().max(1e-300);
        assert!((g[0] + g[1]).norm() <= 1e-14 * scale, "spring {s}: force");
        let torque = xe[0].cross(&g[0]) + xe[1].cross(&g[1]);
        assert!(torque.norm() <= 1e-13 * scale * 2.0, "spring {s}: torque");
    }
}

#[test]
fn spring_energy_scales_as_length_squared_at_fixed_stiffness() {
    let mut r = rng(33);
    let grid = Grid::new([3, 2], [1.0, 0.5]).build().unwrap();
    let x = perturbed(&grid, 0.05, &mut r);
    let springs = SpringEnergy::from_edges(&grid, 5.0).unwrap();
    let e0 = total(&springs, &x);
    for s in [1e6, 1e-6] {
        let big = grid
            .with_positions(grid.positions().iter().map(|p| p * s).collect())
            .unwrap();
        let scaled = SpringEnergy::from_edges(&big, 5.0).unwrap();
        let y: Vec<_> = x.iter().map(|p| p * s).collect();
        assert_rel(total(&scaled, &y), e0 * s * s, 1e-12, "scaled springs");
    }
}

#[test]
fn a_spring_of_zero_length_has_a_finite_energy_and_no_nan_derivatives() {
    let springs = SpringEnergy::new(
        2,
        vec![Spring {
            vertices: [0, 1],
            rest_length: 0.5,
            stiffness: 4.0,
        }],
    )
    .unwrap();
    let p = Vector3::new(0.1, 0.2, 0.3);
    let x = [p, p];
    assert_rel(
        springs.element_energy(0, &x),
        0.5 * 4.0 * 0.25,
        1e-15,
        "1/2 k L^2",
    );
    let (va, ga, ha) = ad::<_, 2, 6>(&springs, 0, &x);
    assert!(va.is_finite() && ga.iter().chain(ha.iter()).all(|v| v.is_finite()));
    let (vh, gh, hh) = hand::<_, 2, 6>(&springs, 0, &x);
    assert_eq!((vh, gh, hh), (va, ga, ha), "hand and AD agree at l = 0");
    // The first-order AD path takes the same branch.
    let (_, g1) = gradient(
        |v: SVector<DualSVec64<6>, 6>| springs.element_energy(0, &unpack::<_, 6, 2>(&v)),
        &pack::<6, 2>(&x),
    );
    assert!(g1.iter().all(|v| v.is_finite()));
}

#[test]
fn springs_reject_bad_rest_lengths_stiffnesses_and_indices() {
    let ok = Spring {
        vertices: [0, 1],
        rest_length: 1.0,
        stiffness: 1.0,
    };
    let cases = [
        (
            Spring {
                rest_length: 0.0,
                ..ok
            },
            "rest length",
        ),
        (
            Spring {
                rest_length: -1.0,
                ..ok
            },
            "rest length",
        ),
        (
            Spring {
                rest_length: f64::NAN,
                ..ok
            },
            "rest length",
        ),
        (
            Spring {
                stiffness: -1.0,
                ..ok
            },
            "stiffness",
        ),
        (
            Spring {
                stiffness: f64::INFINITY,
                ..ok
            },
            "stiffness",
        ),
        (
            Spring {
                vertices: [0, 3],
                ..ok
            },
            "vertices",
        ),
        (
            Spring {
                vertices: [1, 1],
                ..ok
            },
            "both ends",
        ),
    ];
    for (bad, hint) in cases {
        let err = SpringEnergy::new(3, vec![ok, ok, bad]).unwrap_err();
        match &err {
            EnergyError::InvalidRest {
                term: "springs",
                element: 2,
                why,
            } => assert!(why.contains(hint), "{why}"),
            other => panic!("{bad:?}: wrong error {other:?}"),
        }
    }
    assert!(
        SpringEnergy::new(
            3,
            vec![Spring {
                stiffness: 0.0,
                ..ok
            }]
        )
        .is_ok()
    );
    let grid = Grid::new([1, 1], [1.0, 1.0]).build().unwrap();
    assert!(matches!(
        SpringEnergy::from_edges(&grid, -2.0),
        Err(EnergyError::InvalidParameter {
            parameter: "stiffness",
            ..
        })
    ));
}
