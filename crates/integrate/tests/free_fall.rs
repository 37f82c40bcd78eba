//! Free fall of an unpinned cloth at its rest shape: internal forces vanish, so every scheme reduces to
//! its discrete solution of x'' = g, compared with x0 + v0 t + g t^2 / 2.

mod common;

use common::*;
use drape_energy::lumped_masses;
use drape_integrate::{
    BackwardEuler, BaraffWitkin, Bdf2, Integrator, Model, State, SymplecticEuler,
};
use drape_mesh::Plane;
use nalgebra::Vector3;

const G: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);
const V0: Vector3<f64> = Vector3::new(0.3, -0.2, 1.5);

fn falling(integrator: &mut dyn Integrator, h: f64, t_end: f64) -> Result<(State, State), Error> {
    let (_, mesh) = grid(6, 0.5, Plane::XY);
    // soft enough that symplectic Euler is stable at h = 0.02 (round-off excites every mode)
    let soft = drape_energy::PlaneStress::new("soft", 1.0e2, 0.3, 1.0e-3)?;
    let potential = stvk_hinge(&mesh, soft)?;
    let mut model = Model::new(lumped_masses(&mesh, 0.2)?, potential)?.with_gravity(G);
    let mut state = State::at_rest(&mesh);
    state.v.iter_mut().for_each(|v| *v = V0);
    let start = state.clone();
    let steps = (t_end / h).round() as usize;
    for _ in 0..steps {
        let r = integrator.step(&mut model, &mut state, h)?;
        assert!(r.converged, "{} did not converge: {r:?}", integrator.name());
    }
    Ok((start, state))
}

/// The largest distance from the exact parabola x0 + v0 t + g t^2/2 at the state's time.
fn error_from_parabola(start: &State, end: &State) -> f64 {
    let t = end.t;
    let exact: Vec<_> = start
        .x
        .iter()
        .map(|x| x + V0 * t + G * (0.5 * t * t))
        .collect();
    max_distance(&exact, &end.x)
}

#[test]
fn symplectic_euler_follows_its_discrete_free_fall_solution_to_round_off() -> Result<(), Error> {
    let h = 0.01;
    let (start, end) = falling(&mut SymplecticEuler, h, 1.0)?;
    // v_{k+1} = v_k + h g, x_{k+1} = x_k + h v_{k+1}  =>  x_n = x0 + v0 t + g t^2/2 + g h t/2
    let t = end.t;
    let discrete: Vec<_> = start
        .x
        .iter()
        .map(|x| x + V0 * t + G * (0.5 * t * t + 0.5 * h * t))
        .collect();
    let scale = (G * (0.5 * t * t)).norm();
    let err = max_distance(&discrete, &end.x);
    assert!(err <= 1e-11 * scale, "error {err:e} vs scale {scale:e}");
    for v in &end.v {
        assert!((v - (V0 + G * t)).norm() <= 1e-11 * (G * t).norm());
    }
    Ok(())
}

#[test]
fn backward_euler_free_fall_error_is_first_order() -> Result<(), Error> {
    let (s1, e1) = falling(&mut BackwardEuler::default(), 0.02, 1.0)?;
    let (s2, e2) = falling(&mut BackwardEuler::default(), 0.01, 1.0)?;
    let (err1, err2) = (error_from_parabola(&s1, &e1), error_from_parabola(&s2, &e2));
    // the discrete solution is the same as symplectic Euler's: error g h t / 2 exactly
    assert!(
        (err1 - 9.81 * 0.02 * 0.5).abs() <= 1e-6 * err1,
        "err1 {err1:e}"
    );
    let ratio = err1 / err2;
    assert!(
        (ratio - 2.0).abs() < 1e-4,
        "error ratio {ratio}, expected 2 (first order)"
    );
    Ok(())
}

#[test]
fn baraff_witkin_free_fall_error_is_first_order() -> Result<(), Error> {
    let (s1, e1) = falling(&mut BaraffWitkin::default(), 0.02, 1.0)?;
    let (s2, e2) = falling(&mut BaraffWitkin::default(), 0.01, 1.0)?;
    let ratio = error_from_parabola(&s1, &e1) / error_from_parabola(&s2, &e2);
    assert!(
        (ratio - 2.0).abs() < 1e-4,
        "error ratio {ratio}, expected 2 (first order)"
    );
    Ok(())
}

#[test]
fn bdf2_free_fall_error_is_second_order() -> Result<(), Error> {
    let (s1, e1) = falling(&mut Bdf2::default(), 0.02, 1.0)?;
    let (s2, e2) = falling(&mut Bdf2::default(), 0.01, 1.0)?;
    let (err1, err2) = (error_from_parabola(&s1, &e1), error_from_parabola(&s2, &e2));
    let ratio = err1 / err2;
    assert!(
        (ratio - 4.0).abs() < 0.05,
        "error ratio {ratio}, expected 4 (second order)"
    );
    // and far below backward Euler's g h t / 2
    assert!(err1 < 0.05 * 9.81 * 0.02 * 0.5, "err1 {err1:e}");
    Ok(())
}
