//! Invariants of the spring forces: no force at rest, zero net force and torque, frame indifference,
//! and the Hooke force as minus the gradient of the spring potential.

mod common;

use common::{grid, params, perturbed, random_vector, random_velocities, rng};
use drape_mesh::Diagonal;
use drape_springs::{Family, Spring, Springs};
use nalgebra::{Rotation3, Unit, Vector3};
use rand::Rng;

fn cloth_springs() -> (drape_mesh::TriMesh, Springs) {
    let (_, mesh, quads) = grid([5, 4], [1.0, 0.8], Diagonal::Alternating);
    let springs = Springs::from_quads(&mesh, &quads, &params()).unwrap();
    (mesh, springs)
}

fn spring_forces(springs: &Springs, x: &[Vector3<f64>], v: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let mut f = vec![Vector3::zeros(); x.len()];
    springs.add_forces(x, v, &mut f).unwrap();
    f
}

/// A scale for round-off in a sum of these forces: the sum of their magnitudes.
fn magnitude(f: &[Vector3<f64>]) -> f64 {
    f.iter().map(|f| f.norm()).sum()
}

#[test]
fn springs_exert_no_force_in_the_rest_state() {
    let (mesh, springs) = cloth_springs();
    let x = mesh.positions();
    let f = spring_forces(&springs, x, &vec![Vector3::zeros(); x.len()]);
    // Scale: the force of a 1 % stretch of the stiffest spring.
    let scale = 400.0 * 0.01 * 0.2;
    let worst = f.iter().map(|f| f.norm()).fold(0.0, f64::max);
    assert!(worst <= 1e-12 * scale, "force at rest {worst:e}");
}

#[test]
fn spring_forces_sum_to_zero_force_and_zero_torque() {
    let (mesh, springs) = cloth_springs();
    let mut r = rng(7);
    for trial in 0..20 {
        let x = perturbed(mesh.positions(), 0.1, &mut r);
        let v = random_velocities(x.len(), 2.0, &mut r);
        let f = spring_forces(&springs, &x, &v);
        let net: Vector3<f64> = f.iter().sum();
        // Torque about a point away from the cloth, so that a force sum error would show in it too.
        let origin = Vector3::new(3.0, -2.0, 1.0);
        let torque: Vector3<f64> = x.iter().zip(&f).map(|(x, f)| (x - origin).cross(f)).sum();
        let arm = x.iter().map(|x| (x - origin).norm()).fold(0.0, f64::max);
        let scale = magnitude(&f);
        assert!(
            scale > 1.0,
            "trial {trial}: forces too small to test ({scale:e})"
        );
        assert!(
            net.norm() <= 1e-14 * scale,
            "trial {trial}: net force {net}"
        );
        assert!(
            torque.norm() <= 1e-14 * scale * arm,
            "trial {trial}: net torque {torque}"
        );
    }
}

#[test]
fn spring_forces_rotate_with_the_cloth() {
    // f(R x + t, R v) = R f(x, v): the forces depend on relative positions and velocities only.
    let (mesh, springs) = cloth_springs();
    let mut r = rng(8);
    for trial in 0..10 {
        let x = perturbed(mesh.positions(), 0.1, &mut r);
        let v = random_velocities(x.len(), 2.0, &mut r);
        let axis = Unit::new_normalize(random_vector(&mut r, 1.0));
        let rot = Rotation3::from_axis_angle(&axis, r.random_range(0.0..std::f64::consts::TAU));
        let shift = random_vector(&mut r, 5.0);
        let xr: Vec<_> = x.iter().map(|p| rot * p + shift).collect();
        let vr: Vec<_> = v.iter().map(|w| rot * w).collect();
        let f = spring_forces(&springs, &x, &v);
        let fr = spring_forces(&springs, &xr, &vr);
        let scale = f.iter().map(|f| f.norm()).fold(0.0, f64::max);
        for (a, b) in f.iter().zip(&fr) {
            assert!(
                (rot * a - b).norm() <= 1e-12 * scale,
                "trial {trial}: {a} rotated vs {b}"
            );
        }
    }
}

#[test]
fn hooke_force_is_minus_the_gradient_of_the_spring_potential() {
    // Sign convention: gradient = -force. Central differences of the potential, step 1e-6 m.
    let (mesh, springs) = cloth_springs();
    let mut r = rng(9);
    let x = perturbed(mesh.positions(), 0.1, &mut r);
    let mut f = vec![Vector3::zeros(); x.len()];
    springs.add_elastic_forces(&x, &mut f).unwrap();
    let scale = f.iter().map(|f| f.norm()).fold(0.0, f64::max);
    let eps = 1e-6;
    let mut y = x.clone();
    for v in 0..x.len() {
        for c in 0..3 {
            y[v][c] = x[v][c] + eps;
            let plus = springs.potential(&y).unwrap();
            y[v][c] = x[v][c] - eps;
            let minus = springs.potential(&y).unwrap();
            y[v][c] = x[v][c];
            let gradient = (plus - minus) / (2.0 * eps);
            assert!(
                (gradient + f[v][c]).abs() <= 1e-7 * scale,
                "vertex {v}, component {c}: dE/dx = {gradient:e}, force {:e}",
                f[v][c]
            );
        }
    }
}

#[test]
fn damping_force_acts_along_the_spring_and_opposes_stretching_rate() {
    let s = Spring {
        vertices: [0, 1],
        rest_length: 1.0,
        stiffness: 0.0,
        damping: 2.5,
        family: Family::Bend,
    };
    let x = [Vector3::new(1.0, 1.0, 0.0), Vector3::zeros()];
    let axis = Vector3::new(1.0, 1.0, 0.0) / 2f64.sqrt();
    let mut r = rng(10);
    for _ in 0..10 {
        let v = [random_vector(&mut r, 1.0), random_vector(&mut r, 1.0)];
        let f = s.damping_force(&x, &v);
        let rate = (v[0] - v[1]).dot(&axis);
        // f = -c rate axis: parallel to the axis, opposite to the rate, magnitude c |rate|.
        let expected = axis * (-2.5 * rate);
        assert!(
            (f - expected).norm() <= 1e-15 * (1.0 + expected.norm()),
            "{f} vs {expected}"
        );
        assert!(f.dot(&axis) * rate <= 0.0);
    }
    // Transverse relative motion (rotation of the spring) is not damped.
    let transverse = [Vector3::new(-1.0, 1.0, 0.5), Vector3::zeros()];
    assert!(s.damping_force(&x, &transverse).norm() <= 1e-15);
}

#[test]
fn forces_are_unchanged_when_lengths_scale_by_1e6_or_1e_minus_6_with_units() {
    // Lengths x s, velocities x s, k and c x 1/s: every spring force (N) is unchanged. A
    // scale-dependent tolerance or guard in the kernels would break this.
    let (_, mesh, quads) = grid([5, 4], [1.0, 0.8], Diagonal::Alternating);
    let mut r = rng(11);
    let x = perturbed(mesh.positions(), 0.1, &mut r);
    let v = random_velocities(x.len(), 2.0, &mut r);
    let reference = Springs::from_quads(&mesh, &quads, &params()).unwrap();
    let f = spring_forces(&reference, &x, &v);
    let scale = f.iter().map(|f| f.norm()).fold(0.0, f64::max);
    for s in [1e6, 1e-6] {
        let scaled_mesh = mesh
            .with_positions(mesh.positions().iter().map(|p| p * s).collect())
            .unwrap();
        let mut p = params();
        for fp in [&mut p.structural, &mut p.shear, &mut p.bend] {
            fp.stiffness /= s;
            fp.damping /= s;
        }
        let springs = Springs::from_quads(&scaled_mesh, &quads, &p).unwrap();
        let xs: Vec<_> = x.iter().map(|p| p * s).collect();
        let vs: Vec<_> = v.iter().map(|w| w * s).collect();
        let fs = spring_forces(&springs, &xs, &vs);
        for (a, b) in f.iter().zip(&fs) {
            assert!((a - b).norm() <= 1e-12 * scale, "s = {s:e}: {a} vs {b}");
        }
    }
}
