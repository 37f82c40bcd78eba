//! Force Jacobians against central differences of the force function, and the stiffness block against
//! its closed form in configurations derived by hand.

mod common;

use common::{central_difference, grid, params, perturbed, random_velocities, relative_error, rng};
use drape_mesh::Diagonal;
use drape_springs::{BlockTriplets, Family, MassSpring, Masses, Spring, SpringJacobian, Springs};
use nalgebra::{Matrix3, Vector3, vector};

/// A 4 x 3 cloth with all three families, damping on every spring, air drag and gravity, in a random
/// state: positions jittered by 20 % of a cell (some springs stretched, some compressed), velocities
/// of order 1 m/s.
fn random_system(seed: u64) -> (MassSpring, Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
    let (_, mesh, quads) = grid([4, 3], [0.4, 0.3], Diagonal::Alternating);
    let springs = Springs::from_quads(&mesh, &quads, &params()).unwrap();
    assert!(Family::ALL.iter().all(|&f| springs.count(f) > 0));
    let masses = Masses::lumped(&mesh, 0.2).unwrap();
    let system = MassSpring::new(springs, masses)
        .unwrap()
        .with_gravity(vector![0.0, -9.81, 0.0])
        .unwrap()
        .with_drag(0.02)
        .unwrap();
    let mut r = rng(seed);
    let x = perturbed(mesh.positions(), 0.02, &mut r);
    let v = random_velocities(mesh.num_vertices(), 1.0, &mut r);
    (system, x, v)
}

/// Steps from 1e-2 to 1e-6 of the cell size, as the error curve is read over a sweep.
const STEPS: [f64; 5] = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7];

#[test]
fn df_dx_matches_central_differences_of_the_force() {
    for seed in 0..5 {
        let (system, x, v) = random_system(seed);
        let exact = system.jacobians(&x, &v).unwrap().dfdx.to_dense();
        let errors: Vec<f64> = STEPS
            .iter()
            .map(|&eps| {
                let fd = central_difference(&x, eps, |y| {
                    let mut f = vec![Vector3::zeros(); y.len()];
                    system.add_forces(y, &v, 0.0, &mut f).unwrap();
                    f
                });
                relative_error(&exact, &fd)
            })
            .collect();
        let best = errors.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(
            best <= 1e-7,
            "seed {seed}: errors over the sweep {errors:?}"
        );
        // Truncation error of central differences is O(eps^2): a tenfold smaller step must cut it
        // about a hundredfold where round-off does not yet dominate.
        assert!(
            errors[1] <= errors[0] / 30.0,
            "seed {seed}: not second order in the step: {errors:?}"
        );
    }
}

#[test]
fn df_dv_matches_central_differences_of_the_force() {
    for seed in 10..15 {
        let (system, x, v) = random_system(seed);
        let exact = system.jacobians(&x, &v).unwrap().dfdv.to_dense();
        for eps in [1e-2, 1e-4] {
            let fd = central_difference(&v, eps, |w| {
                let mut f = vec![Vector3::zeros(); w.len()];
                system.add_forces(&x, w, 0.0, &mut f).unwrap();
                f
            });
            // The force is affine in v: central differences are exact up to round-off.
            let err = relative_error(&exact, &fd);
            assert!(
                err <= 1e-9,
                "seed {seed}, eps {eps:e}: relative error {err:e}"
            );
        }
    }
}

#[test]
fn damping_makes_df_dx_depend_on_velocity() {
    // The position derivative of the damping force is part of df/dx: with the same positions, two
    // different velocities give different df/dx (and the difference is what central differences saw).
    let (system, x, v) = random_system(3);
    let at_rest = system
        .jacobians(&x, &vec![Vector3::zeros(); x.len()])
        .unwrap();
    let moving = system.jacobians(&x, &v).unwrap();
    let difference = relative_error(&moving.dfdx.to_dense(), &at_rest.dfdx.to_dense());
    assert!(
        difference > 1e-6,
        "damping part of df/dx missing: {difference:e}"
    );
}

fn spring_along_x(length: f64, rest_length: f64, k: f64) -> (Spring, [Vector3<f64>; 2]) {
    let s = Spring {
        vertices: [0, 1],
        rest_length,
        stiffness: k,
        damping: 0.0,
        family: Family::Structural,
    };
    let x = [vector![0.3 + length, -0.1, 0.2], vector![0.3, -0.1, 0.2]];
    (s, x)
}

#[test]
fn stiffness_block_is_minus_k_along_the_axis_at_rest() {
    // l = L: K = -k d_hat d_hat^T, d_hat = e_x.
    let (s, x) = spring_along_x(0.5, 0.5, 80.0);
    let k = s.elastic_jacobian(&x);
    let expected = Matrix3::from_diagonal(&vector![-80.0, 0.0, 0.0]);
    assert!((k - expected).amax() <= 1e-13 * 80.0, "{k}");
}

#[test]
fn stiffness_block_of_a_doubled_spring_has_half_transverse_stiffness() {
    // l = 2L: 1 - L/l = 1/2, so K = -k diag(1, 1/2, 1/2) along e_x.
    let (s, x) = spring_along_x(1.0, 0.5, 80.0);
    let k = s.elastic_jacobian(&x);
    let expected = Matrix3::from_diagonal(&vector![-80.0, -40.0, -40.0]);
    assert!((k - expected).amax() <= 1e-13 * 80.0, "{k}");
}

#[test]
fn stiffness_block_of_a_halved_spring_has_negative_transverse_stiffness() {
    // l = L/2: 1 - L/l = -1, so K = -k diag(1, -1, -1): a compressed spring pushes sideways (buckling).
    let (s, x) = spring_along_x(0.25, 0.5, 80.0);
    let k = s.elastic_jacobian(&x);
    let expected = Matrix3::from_diagonal(&vector![-80.0, 80.0, 80.0]);
    assert!((k - expected).amax() <= 1e-13 * 80.0, "{k}");
}

#[test]
fn damping_velocity_block_is_minus_c_along_the_axis() {
    let (mut s, x) = spring_along_x(0.7, 0.5, 80.0);
    s.damping = 3.0;
    let v = [vector![1.0, 2.0, -1.0], vector![0.5, 0.0, 0.0]];
    let j = s.jacobian(&x, &v);
    let expected = Matrix3::from_diagonal(&vector![-3.0, 0.0, 0.0]);
    assert!((j.dv - expected).amax() <= 1e-14 * 3.0, "{}", j.dv);
}

#[test]
fn spring_blocks_follow_the_sign_pattern_across_the_two_vertices() {
    // Assembling one spring gives [[K, -K], [-K, K]] in the global positions of its two vertices,
    // whatever their order.
    let (mut s, x) = spring_along_x(0.7, 0.5, 80.0);
    s.vertices = [2, 0];
    let k = s.elastic_jacobian(&x);
    let mut m = BlockTriplets::new(3);
    m.add_spring(s.vertices, &k).unwrap();
    assert!(matches!(
        m.add_spring([0, 3], &k),
        Err(drape_springs::SpringError::BlockOutOfRange { row: 3, .. })
    ));
    let dense = m.to_dense();
    let block = |r: usize, c: usize| dense.fixed_view::<3, 3>(3 * r, 3 * c).into_owned();
    let local = SpringJacobian::blocks(&k);
    assert_eq!(block(2, 2), local[0][0]);
    assert_eq!(block(2, 0), local[0][1]);
    assert_eq!(block(0, 2), local[1][0]);
    assert_eq!(block(0, 0), local[1][1]);
    assert_eq!(local[0][1], -k);
    assert_eq!(block(1, 1), Matrix3::zeros());
}
