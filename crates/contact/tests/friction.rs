//! Lagged friction against its analytic answers: a cloth on an incline slides with `g (sin theta - mu cos
//! theta)` when `tan theta > mu`, and creeps no faster than the smoothed friction allows, `eps_v (1 - sqrt(1 -
//! tan theta / mu))`, when `tan theta < mu`. The incline is the plane `z = 0` with gravity tilted by theta.

use std::sync::Arc;

use drape_contact::{ContactParams, Obstacle, contact_terms};
use drape_energy::{PlaneStress, RestFrame, StvkMembrane, lumped_masses};
use drape_forces::{Energy, Potential, ReducedAd};
use drape_integrate::{BackwardEuler, Integrator, Model, State};
use drape_mesh::Grid;
use nalgebra::Vector3;

/// A 0.2 m cloth on the plane, gravity tilted by `theta` (slope along +x), friction `mu`.
fn incline(theta: f64, mu: f64, eps_v: f64) -> (Model, State) {
    let mesh = Grid::new([4, 4], [0.2, 0.2]).build().unwrap();
    let dhat = 1e-3;
    let mesh = mesh
        .with_positions(
            mesh.positions()
                .iter()
                .map(|p| p + Vector3::new(0.0, 0.0, 0.5 * dhat))
                .collect(),
        )
        .unwrap();
    let masses = lumped_masses(&mesh, 0.2).unwrap();
    let material = PlaneStress::new("cloth", 1e6, 0.3, 1e-3).unwrap();
    let stvk = Arc::new(StvkMembrane::new(&mesh, material, RestFrame::Flattened).unwrap());
    let plane = Obstacle::plane(Vector3::zeros(), Vector3::z())
        .unwrap()
        .with_friction(mu)
        .unwrap();
    let params = ContactParams {
        friction_velocity: eps_v,
        ..ContactParams::new(dhat)
    };
    let (barrier, friction) = contact_terms(&mesh, &masses, vec![plane], params).unwrap();
    let terms: Vec<Box<dyn Energy>> = vec![
        Box::new(ReducedAd::new(stvk)),
        Box::new(barrier),
        Box::new(friction.expect("mu > 0 gives a friction term")),
    ];
    let potential = Potential::new(mesh.num_vertices(), terms).unwrap();
    let g = 9.81;
    let model = Model::new(masses, potential)
        .unwrap()
        .with_gravity(Vector3::new(g * theta.sin(), 0.0, -g * theta.cos()));
    (model, State::at_rest(&mesh))
}

fn mean_velocity(state: &State) -> f64 {
    state.v.iter().map(|v| v.x).sum::<f64>() / state.v.len() as f64
}

#[test]
fn on_a_steep_incline_the_cloth_slides_with_the_kinetic_acceleration() {
    let (theta, mu) = (0.5f64, 0.3);
    let (mut model, mut state) = incline(theta, mu, 1e-3);
    let mut be = BackwardEuler::default();
    let dt = 1e-3;
    // let the barrier take the weight, then measure the acceleration over 0.2 s
    let mut times = Vec::new();
    for step in 0..300 {
        let r = be.step(&mut model, &mut state, dt).unwrap();
        assert!(r.converged, "step {step}: {r:?}");
        assert!(state.x.iter().all(|p| p.z > 0.0));
        if step == 99 || step == 299 {
            times.push((state.t, mean_velocity(&state)));
        }
    }
    let a = (times[1].1 - times[0].1) / (times[1].0 - times[0].0);
    let expected = 9.81 * (theta.sin() - mu * theta.cos());
    assert!(
        (a - expected).abs() < 0.01 * expected,
        "acceleration {a} m/s^2, expected {expected} m/s^2"
    );
}

#[test]
fn on_a_gentle_incline_the_cloth_creeps_no_faster_than_the_smoothed_friction_allows() {
    let (mu, eps_v) = (0.5, 1e-3);
    let theta = 0.3f64.atan();
    let (mut model, mut state) = incline(theta, mu, eps_v);
    let mut be = BackwardEuler::default();
    for step in 0..400 {
        let r = be.step(&mut model, &mut state, 1e-3).unwrap();
        assert!(r.converged, "step {step}: {r:?}");
    }
    let creep = eps_v * (1.0 - (1.0 - theta.tan() / mu).sqrt());
    let v = mean_velocity(&state);
    assert!(v > 0.0, "the cloth should creep down the slope: {v}");
    assert!(
        v <= creep * 1.01,
        "creeps at {v} m/s, faster than {creep} m/s"
    );
    assert!(
        v >= 0.9 * creep,
        "creeps at {v} m/s, far below the steady {creep} m/s"
    );
}
