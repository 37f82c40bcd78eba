//! Free fall: with no spring stretched and no drag, symplectic Euler must reproduce its exact discrete
//! solution `v_n = v0 + n h g`, `x_n = x0 + n h v0 + h^2 g n (n + 1) / 2`; a constant wind adds to g.

mod common;

use common::{grid, params};
use drape_mesh::Diagonal;
use drape_springs::{
    ClassicWind, MassSpring, Masses, Springs, State, SymplecticEuler, SymplecticEulerParams, Wind,
};
use nalgebra::{Vector3, vector};

const H: f64 = 1e-3;

fn exact(x0: Vector3<f64>, v0: Vector3<f64>, g: Vector3<f64>, h: f64, n: usize) -> Vector3<f64> {
    let n = n as f64;
    x0 + v0 * (n * h) + g * (h * h * n * (n + 1.0) / 2.0)
}

#[test]
fn a_falling_cloth_follows_the_exact_discrete_trajectory() {
    // The whole cloth translates with the same v0, so every spring keeps its rest length and only
    // round-off forces act: |l - L| <= eps |x| with |x| <= 25 m, so at most about 8 springs x k eps |x|
    // = 1.7e-11 N on a vertex of 2e-4 kg, an acceleration below 1e-7 m/s^2 and a displacement below
    // 2e-7 m = 1e-8 of the 25 m travelled over 2 s. (At a stable step the round-off excites
    // oscillations that do not accumulate, so the measured error is far below that.)
    let (_, mesh, quads) = grid([4, 4], [0.4, 0.4], Diagonal::Alternating);
    let springs = Springs::from_quads(&mesh, &quads, &params()).unwrap();
    let masses = Masses::lumped(&mesh, 0.2).unwrap();
    let g = vector![0.0, -9.81, 0.0];
    let system = MassSpring::new(springs, masses)
        .unwrap()
        .with_gravity(g)
        .unwrap();
    let v0 = vector![0.3, 2.0, -0.7];
    let mut state = State::at_rest(&mesh);
    state.v.iter_mut().for_each(|v| *v = v0);
    let h = 0.5 * system.stable_step(&state.x).unwrap();
    let steps = (2.0 / h).ceil() as usize;
    let mut euler = SymplecticEuler::new(SymplecticEulerParams { h }).unwrap();
    euler.run(&system, &mut state, steps).unwrap();
    let scale = exact(Vector3::zeros(), v0, g, h, steps).norm();
    let v_exact = v0 + g * (steps as f64 * h);
    for (v, (x, x0)) in state.x.iter().zip(mesh.positions()).enumerate() {
        let err = (x - exact(*x0, v0, g, h, steps)).norm();
        assert!(err <= 1e-8 * scale, "vertex {v}: off by {err:e} m");
        let verr = (state.v[v] - v_exact).norm();
        assert!(
            verr <= 1e-8 * v_exact.norm(),
            "vertex {v}: v off by {verr:e}"
        );
    }
}

#[test]
fn a_single_free_particle_follows_the_exact_discrete_trajectory_to_round_off() {
    let springs = Springs::new(1, vec![]).unwrap();
    let masses = Masses::uniform(1, 0.1).unwrap();
    let g = vector![0.5, -9.81, 0.2];
    let system = MassSpring::new(springs, masses)
        .unwrap()
        .with_gravity(g)
        .unwrap();
    let (x0, v0) = (vector![1.0, 2.0, 3.0], vector![-1.0, 4.0, 0.5]);
    let mut state = State::new(vec![x0]);
    state.v[0] = v0;
    let mut euler = SymplecticEuler::new(SymplecticEulerParams { h: H }).unwrap();
    for n in 1..=3000 {
        euler.step(&system, &mut state).unwrap();
        let expected = exact(x0, v0, g, H, n);
        // Round-off: one relative eps per operation and step, about n eps |x|.
        let tol = 4.0 * n as f64 * f64::EPSILON * expected.norm().max(x0.norm());
        assert!(
            (state.x[0] - expected).norm() <= tol,
            "step {n}: {} vs {expected}",
            state.x[0]
        );
    }
    assert!((state.t - 3.0).abs() <= 1e-12, "time {}", state.t);
}

#[test]
fn a_constant_wind_accelerates_like_extra_gravity() {
    // f_wind = w on a particle of mass m adds w/m to the acceleration.
    let m = 0.1;
    let w = vector![0.2, 0.0, -0.05];
    let g = vector![0.0, -9.81, 0.0];
    let system = MassSpring::new(
        Springs::new(1, vec![]).unwrap(),
        Masses::uniform(1, m).unwrap(),
    )
    .unwrap()
    .with_gravity(g)
    .unwrap()
    .with_wind(move |_x: Vector3<f64>, _t: f64| w);
    let mut state = State::new(vec![Vector3::zeros()]);
    let mut euler = SymplecticEuler::new(SymplecticEulerParams { h: H }).unwrap();
    euler.run(&system, &mut state, 1000).unwrap();
    let expected = exact(Vector3::zeros(), Vector3::zeros(), g + w / m, H, 1000);
    assert!(
        (state.x[0] - expected).norm() <= 1e-12 * expected.norm(),
        "{} vs {expected}",
        state.x[0]
    );
}

#[test]
fn the_classic_wind_is_added_at_every_vertex_at_the_current_time() {
    let (_, mesh, _) = grid([2, 2], [1.0, 1.0], Diagonal::IJ);
    let wind = ClassicWind { amplitude: 0.3 };
    let calm = MassSpring::new(
        Springs::from_mesh(&mesh, &params()).unwrap(),
        Masses::lumped(&mesh, 0.2).unwrap(),
    )
    .unwrap();
    let windy = MassSpring::new(
        Springs::from_mesh(&mesh, &params()).unwrap(),
        Masses::lumped(&mesh, 0.2).unwrap(),
    )
    .unwrap()
    .with_wind(wind);
    let mut state = State::at_rest(&mesh);
    state
        .x
        .iter_mut()
        .for_each(|x| *x += vector![0.1, 0.7, 0.3]);
    state.t = 1.7;
    let (f0, f1) = (calm.forces(&state).unwrap(), windy.forces(&state).unwrap());
    for (i, x) in state.x.iter().enumerate() {
        let (px, py, pz) = (x.x, x.y, x.z);
        // The tutorial's field: (sin(x y t), cos(z t), sin(cos(5 x y z))), times the amplitude.
        let t = 1.7;
        let expected = vector![
            (px * py * t).sin(),
            (pz * t).cos(),
            (5.0 * px * py * pz).cos().sin()
        ] * 0.3;
        assert!((f1[i] - f0[i] - expected).norm() <= 1e-15, "vertex {i}");
        assert_eq!(wind.force(*x, t), expected);
    }
}
