//! The contact term as a term of a model: its derivatives against finite differences on every kind of
//! collision, its invariants, and Newton with it (no iterate inside an obstacle, resting contact).

use std::collections::BTreeSet;
use std::sync::Arc;

use drape_contact::{ContactParams, Obstacle, Stiffness, contact_terms};
use drape_energy::{PlaneStress, RestFrame, StvkMembrane, lumped_masses};
use drape_forces::{Energy, Potential, ReducedAd};
use drape_integrate::{BackwardEuler, Integrator, Model, State};
use drape_mesh::{Grid, TriMesh};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn triangle(p: [Vector3<f64>; 3]) -> TriMesh {
    TriMesh::new(p.to_vec(), vec![[0, 1, 2]]).unwrap()
}

fn random_vec(rng: &mut ChaCha8Rng, scale: f64) -> Vector3<f64> {
    Vector3::new(
        rng.random_range(-scale..scale),
        rng.random_range(-scale..scale),
        rng.random_range(-scale..scale),
    )
}

/// Central differences of `f` at `x` in every cloth coordinate, step `h`.
fn fd_gradient(f: &dyn Fn(&[Vector3<f64>]) -> f64, x: &[Vector3<f64>], h: f64) -> Vec<f64> {
    let mut g = vec![0.0; 3 * x.len()];
    let mut y = x.to_vec();
    for i in 0..x.len() {
        for k in 0..3 {
            y[i][k] = x[i][k] + h;
            let fp = f(&y);
            y[i][k] = x[i][k] - h;
            let fm = f(&y);
            y[i][k] = x[i][k];
            g[3 * i + k] = (fp - fm) / (2.0 * h);
        }
    }
    g
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p - q).powi(2))
        .sum::<f64>()
        .sqrt();
    let n: f64 = b.iter().map(|q| q * q).sum::<f64>().sqrt();
    d / n.max(1e-300)
}

#[test]
fn mesh_pairs_of_every_kind_have_the_derivatives_of_their_energy() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut kinds = BTreeSet::new();
    let mut checked = 0;
    for _ in 0..400 {
        // a cloth triangle near an obstacle triangle, activation distance large enough to see them
        let obstacle = triangle([
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ]);
        let c = random_vec(&mut rng, 0.6) + Vector3::new(0.3, 0.3, 0.0);
        let cloth = triangle([
            c + random_vec(&mut rng, 0.5),
            c + random_vec(&mut rng, 0.5),
            c + random_vec(&mut rng, 0.5),
        ]);
        let params = ContactParams {
            stiffness: Stiffness::Fixed(1.0),
            ..ContactParams::new(0.4)
        };
        let Ok((term, _)) =
            contact_terms(&cloth, &[1.0; 3], vec![Obstacle::mesh(obstacle)], params)
        else {
            continue;
        };
        let x = cloth.positions().to_vec();
        let Ok(cols) = term.collisions_at(&x) else {
            continue; // the random triangles intersect or touch
        };
        if cols.is_empty() {
            continue;
        }
        // stay away from distances where the barrier is stiff at this step size
        if cols.iter().any(|c| c.3.sqrt() < 0.02) {
            continue;
        }
        for c in &cols {
            kinds.insert(c.0);
        }
        let f = |y: &[Vector3<f64>]| term.value(y).unwrap();
        let mut g = vec![0.0; 9];
        term.add_gradient(&x, &mut g).unwrap();
        let fd = fd_gradient(&f, &x, 1e-6);
        assert!(
            rel(&fd, &g) < 1e-6,
            "gradient {g:?} vs FD {fd:?} ({cols:?})"
        );
        // the (unprojected) Hessian against central differences of the gradient
        let mut h = vec![0.0; 81];
        let mut ge = vec![0.0; 9];
        term.element_derivatives(0, &x, &mut ge, &mut h).unwrap();
        assert!(rel(&ge, &g) < 1e-12);
        for col in 0..9 {
            let (i, k) = (col / 3, col % 3);
            let grad = |d: f64| {
                let mut y = x.clone();
                y[i][k] += d;
                let mut g = vec![0.0; 9];
                term.add_gradient(&y, &mut g).unwrap();
                g
            };
            let (gp, gm) = (grad(1e-6), grad(-1e-6));
            let fd_col: Vec<f64> = gp.iter().zip(&gm).map(|(a, b)| (a - b) / 2e-6).collect();
            let ad_col: Vec<f64> = (0..9).map(|r| h[r * 9 + col]).collect();
            if ad_col.iter().chain(&fd_col).all(|v| v.abs() < 1e-8) {
                continue;
            }
            assert!(
                rel(&fd_col, &ad_col) < 1e-5,
                "Hessian column {col}: {ad_col:?} vs {fd_col:?}"
            );
        }
        checked += 1;
    }
    assert!(checked > 50, "only {checked} configurations checked");
    for kind in [
        "point-triangle",
        "point-edge",
        "point-point",
        "triangle-point",
        "edge-point",
        "edge-edge",
    ] {
        assert!(kinds.contains(kind), "no {kind} collision among {kinds:?}");
    }
}

fn cloth_model(
    cells: usize,
    height: f64,
    obstacles: Vec<Obstacle>,
    params: ContactParams,
) -> (TriMesh, Model) {
    let mesh = Grid::new([cells, cells], [1.0, 1.0]).build().unwrap();
    let mesh = mesh
        .with_positions(
            mesh.positions()
                .iter()
                .map(|p| p + Vector3::new(-0.5, -0.5, height))
                .collect(),
        )
        .unwrap();
    let masses = lumped_masses(&mesh, 0.1).unwrap();
    let material = PlaneStress::new("cloth", 1e5, 0.3, 1e-3).unwrap();
    let stvk = Arc::new(StvkMembrane::new(&mesh, material, RestFrame::Flattened).unwrap());
    let (barrier, friction) = contact_terms(&mesh, &masses, obstacles, params).unwrap();
    let mut terms: Vec<Box<dyn Energy>> = vec![Box::new(ReducedAd::new(stvk)), Box::new(barrier)];
    if let Some(f) = friction {
        terms.push(Box::new(f));
    }
    let potential = Potential::new(mesh.num_vertices(), terms).unwrap();
    let model = Model::new(masses, potential)
        .unwrap()
        .with_gravity(Vector3::new(0.0, 0.0, -9.81));
    (mesh, model)
}

#[test]
fn a_cloth_dropped_on_a_plane_comes_to_rest_on_it_carried_by_its_contact_forces() {
    let plane = Obstacle::plane(Vector3::zeros(), Vector3::z()).unwrap();
    let (mesh, mut model) = cloth_model(8, 0.05, vec![plane], ContactParams::new(1e-3));
    let mut state = State::at_rest(&mesh);
    let mut be = BackwardEuler::default();
    let mut lowest = f64::INFINITY;
    for _ in 0..120 {
        let r = be.step(&mut model, &mut state, 1.0 / 60.0).unwrap();
        assert!(r.converged, "{r:?}");
        lowest = state.x.iter().map(|p| p.z).fold(lowest, f64::min);
        assert!(lowest > 0.0, "a vertex reached the plane: {lowest}");
    }
    // at rest: the contact forces carry the weight
    let weight: f64 = model.masses().iter().sum::<f64>() * 9.81;
    let mut g = vec![0.0; 3 * state.x.len()];
    model.potential().terms()[1]
        .add_gradient(&state.x, &mut g)
        .unwrap();
    let lift: f64 = -(0..state.x.len()).map(|i| g[3 * i + 2]).sum::<f64>();
    let speed = state.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
    // at rest, not drifting on the barrier's tail (a stiffness re-balanced at every step held the cloth
    // wherever it was: it rose at 2e-5 m/s with the lift 1e-4 off the weight)
    assert!(speed < 1e-6, "still moving at {speed} m/s");
    assert!(
        (lift - weight).abs() < 1e-6 * weight,
        "lift {lift} N vs weight {weight} N"
    );
    assert!(
        lowest < 1e-3,
        "the cloth did not reach the barrier: {lowest}"
    );
}

#[test]
fn a_sphere_rising_through_the_cloth_at_ten_metres_a_second_carries_it_and_never_tunnels() {
    let centre = Vector3::new(0.0, 0.0, -0.3);
    let radius = 0.2;
    let speed = 10.0;
    let sphere =
        Obstacle::sphere(centre, radius)
            .unwrap()
            .with_motion(drape_mesh::Motion::Translate {
                velocity: Vector3::new(0.0, 0.0, speed),
            });
    let (mesh, mut model) = cloth_model(10, 0.0, vec![sphere], ContactParams::new(1e-3));
    let mut state = State::at_rest(&mesh);
    let mut be = BackwardEuler::default();
    // 1 cm a step: ten activation distances
    let dt = 1e-3;
    let mut bounded = 0;
    let mut iterations = 0;
    for step in 0..200 {
        let r = be.step(&mut model, &mut state, dt).unwrap();
        assert!(r.converged, "step {step}: {r:?}");
        bounded += r.bounded_steps;
        iterations += r.newton_iterations;
        let c = centre + Vector3::new(0.0, 0.0, speed * state.t);
        let inside = state
            .x
            .iter()
            .map(|p| (p - c).norm() - radius)
            .fold(f64::INFINITY, f64::min);
        assert!(
            inside > 0.0,
            "step {step}: a vertex is {inside} m inside the sphere"
        );
    }
    // the sphere moved 2 m, 0.167 m a step (167 activation distances): the cloth rides on it
    let top = state
        .x
        .iter()
        .map(|p| p.z)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(top > 1.5, "the cloth was left behind: top at {top} m");
    eprintln!("{iterations} Newton iterations over 200 steps, {bounded} bounded");
}

/// The automatic stiffness is balanced once, at first contact, and carried from step to step: what the
/// term carries round-trips through `persistent` / `restore_persistent` (a checkpoint), a block of the
/// wrong length is refused, and the balanced kappa takes the mass term's weight `1/h^2` (IPC's potential
/// is drape's times `h^2`).
#[test]
fn the_balanced_stiffness_is_carried_and_restored_and_scales_with_one_over_h_squared() {
    let plane = Obstacle::plane(Vector3::zeros(), Vector3::z()).unwrap();
    let kappa_at = |dt: f64| -> (f64, Vec<f64>) {
        let (mesh, mut model) = cloth_model(4, 2e-4, vec![plane.clone()], ContactParams::new(1e-3));
        let mut state = State::at_rest(&mesh);
        let mut be = BackwardEuler::default();
        be.step(&mut model, &mut state, dt).unwrap();
        let kept = model.potential().persistent_state();
        let stats = model.potential().active_stats().unwrap();
        (stats.stiffness, kept)
    };
    let (k1, kept) = kappa_at(1e-2);
    // one term, four numbers: balanced, kappa, kappa_max, diagonal
    assert_eq!(kept.len(), 5, "{kept:?}");
    assert_eq!((kept[0], kept[1]), (4.0, 1.0), "{kept:?}");
    assert_eq!(kept[2], k1);
    // kappa_min, hence kappa here, grows as 1/h^2
    let (k2, _) = kappa_at(1e-3);
    assert!(
        (k2 / k1 / 100.0 - 1.0).abs() < 0.5,
        "kappa {k1} at 1e-2 s, {k2} at 1e-3 s"
    );

    let (_, mut fresh) = cloth_model(4, 2e-4, vec![plane.clone()], ContactParams::new(1e-3));
    fresh
        .potential_mut()
        .restore_persistent_state(&kept)
        .unwrap();
    assert_eq!(fresh.potential().persistent_state(), kept);
    assert!(
        fresh
            .potential_mut()
            .restore_persistent_state(&kept[..4])
            .is_err()
    );
    assert!(
        fresh
            .potential_mut()
            .restore_persistent_state(&[3.0, 1.0, 2.0, 3.0])
            .is_err()
    );
}
