//! The mass-spring cloth (drape-springs' grid springs as a drape-energy `SpringEnergy` through
//! drape-forces): symplectic Euler keeps energy bounded, backward Euler dissipates monotonically at a
//! huge step, and the trajectory equals drape-springs' own integrator.

mod common;

use common::*;
use drape_energy::constant_masses;
use drape_integrate::{
    BackwardEuler, Integrator, Model, NewtonParams, Pins, State, SymplecticEuler,
    critical_time_step,
};
use drape_mesh::Plane;
use drape_springs::{
    FamilyParams, MassSpring, Masses, SpringParams, Springs, SymplecticEulerParams,
};
use nalgebra::Vector3;

const CELLS: usize = 8;

fn springs(k: f64) -> Result<(drape_mesh::Grid, drape_mesh::TriMesh, Springs), Error> {
    let (g, mesh) = grid(CELLS, 1.0, Plane::XY);
    let s = Springs::from_quads(
        &mesh,
        &g.quads(),
        &SpringParams::uniform(FamilyParams::new(k, 0.0)),
    )?;
    Ok((g, mesh, s))
}

/// A stretched, sheared initial state: every spring out of rest, no velocity.
fn deformed(mesh: &drape_mesh::TriMesh) -> State {
    let x = mesh
        .positions()
        .iter()
        .map(|p| Vector3::new(1.1 * p.x + 0.05 * p.y, 0.95 * p.y, 0.02 * (3.0 * p.x).sin()))
        .collect();
    State::new(x)
}

#[test]
fn symplectic_euler_keeps_the_undamped_spring_cloth_energy_bounded() -> Result<(), Error> {
    let (_, mesh, s) = springs(50.0)?;
    let n = mesh.num_vertices();
    let mut model = Model::new(constant_masses(n, 0.01)?, spring_potential(&mesh, &s)?)?;
    let mut state = deformed(&mesh);
    let dt = 0.2 * critical_time_step(&mut model, &state.x)?;
    let e0 = total_energy(&mut model, &state);
    // Symplectic Euler conserves a modified energy O(h omega) away from the true one: at h omega <= 0.4
    // the oscillation stays within 20% of E0 (about h omega / 2 plus the anharmonic part), with no drift.
    let mut first_half_max = 0.0f64;
    let mut second_half_max = 0.0f64;
    let steps = 20_000;
    for k in 0..steps {
        SymplecticEuler.step(&mut model, &mut state, dt)?;
        if k % 10 == 0 {
            let dev = (total_energy(&mut model, &state) - e0).abs() / e0;
            assert!(dev < 0.2, "step {k}: energy deviates by {dev:.3} of E0");
            if k < steps / 2 {
                first_half_max = first_half_max.max(dev)
            } else {
                second_half_max = second_half_max.max(dev)
            }
        }
    }
    // no drift: the late deviation is no larger than the early one (up to 25%)
    assert!(
        second_half_max <= 1.25 * first_half_max + 1e-12,
        "{first_half_max} -> {second_half_max}"
    );
    Ok(())
}

#[test]
fn backward_euler_at_a_huge_step_stays_finite_and_loses_energy_every_step() -> Result<(), Error> {
    let (_, mesh, s) = springs(1e8)?;
    let n = mesh.num_vertices();
    let mut model = Model::new(constant_masses(n, 0.01)?, spring_potential(&mesh, &s)?)?
        .with_gravity(Vector3::new(0.0, 0.0, -9.81))
        .with_pins(Pins::fixed(
            n,
            &[(CELLS * (CELLS + 1)) as u32, (n - 1) as u32],
        )?)?;
    // from rest, hanging from two corners: it falls and swings with springs 1e4 x too stiff for an
    // explicit step
    let mut state = State::at_rest(&mesh);
    let pinned0 = [state.x[CELLS * (CELLS + 1)], state.x[n - 1]];
    let dt = 0.1;
    assert!(dt > 1e4 * critical_time_step(&mut model, &state.x)?);
    let mut e = total_energy(&mut model, &state);
    // k h^2 / m = 1e8: from the flat state (no out-of-plane stiffness) the first Newton steps stretch
    // the springs enormously and the line search cuts them; Newton needs many iterations per step
    let mut be = BackwardEuler::new(NewtonParams {
        max_iterations: 400,
        ..NewtonParams::default()
    });
    let mut iterations = 0;
    for k in 0..40 {
        let r = be.step(&mut model, &mut state, dt)?;
        assert!(r.converged, "step {k}: {r:?}");
        iterations += r.newton_iterations;
        state.check_finite(Some(k))?;
        let e1 = total_energy(&mut model, &state);
        // gravity is in the total: with fixed pins no external work is done
        assert!(
            e1 <= e + 1e-9 * e.abs().max(1.0),
            "step {k}: energy rose from {e} to {e1}"
        );
        e = e1;
    }
    eprintln!("backward Euler, k = 1e8, dt = 0.1: {iterations} Newton iterations in 40 steps");
    assert_eq!(state.x[CELLS * (CELLS + 1)], pinned0[0]);
    assert_eq!(state.x[n - 1], pinned0[1]);
    Ok(())
}

#[test]
fn symplectic_euler_on_spring_energy_matches_drape_springs_own_integrator() -> Result<(), Error> {
    let (_, mesh, s) = springs(200.0)?;
    let n = mesh.num_vertices();
    let g = Vector3::new(0.0, -9.81, -2.0);
    let pins = [(CELLS * (CELLS + 1)) as u32, (n - 1) as u32];
    let masses = 0.02;
    let reference = MassSpring::new(s.clone(), Masses::uniform(n, masses)?)?
        .with_gravity(g)?
        .with_pins(&pins)?;
    let mut model = Model::new(constant_masses(n, masses)?, spring_potential(&mesh, &s)?)?
        .with_gravity(g)
        .with_pins(Pins::fixed(n, &pins)?)?;
    let start = deformed(&mesh);
    let dt = 0.3 * critical_time_step(&mut model, &start.x)?;
    let mut ours = start.clone();
    let mut theirs = drape_springs::State {
        x: start.x.clone(),
        v: start.v.clone(),
        t: 0.0,
    };
    let mut se = drape_springs::SymplecticEuler::new(SymplecticEulerParams { h: dt })?;
    let scale = drape_integrate::State::new(start.x.clone())
        .x
        .iter()
        .map(|p| p.norm())
        .fold(0.0, f64::max);
    for k in 0..200 {
        SymplecticEuler.step(&mut model, &mut ours, dt)?;
        se.step(&reference, &mut theirs)?;
        let d = max_distance(&ours.x, &theirs.x);
        assert!(
            d <= 1e-10 * scale,
            "step {k}: trajectories differ by {d:e} m"
        );
    }
    // the cloth did move: the comparison is not between two resting states
    assert!(max_distance(&ours.x, &start.x) > 1e-2 * scale);
    Ok(())
}
