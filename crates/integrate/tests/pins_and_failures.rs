//! Pins (prescribed motion, elimination), explicit instability detection and non-finite failures.

mod common;

use common::*;
use drape_energy::{constant_masses, lumped_masses};
use drape_integrate::{
    BackwardEuler, Components, ForwardEuler, IntegrateError, Integrator, Model, Motion, Pin, Pins,
    State, critical_time_step,
};
use drape_mesh::Plane;
use nalgebra::{Rotation3, Unit, Vector3};

#[test]
fn a_rotate_pinned_vertex_follows_its_circle_and_fixed_pins_do_not_move() -> Result<(), Error> {
    let (g, mesh) = grid(6, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let (fixed, spun) = (g.vertex(0, 6), g.vertex(6, 6));
    let centre = Vector3::new(0.5, 1.0, 0.0);
    let axis = Vector3::new(0.0, 1.0, 0.0);
    let w = 2.0;
    let pins = Pins::new(
        n,
        vec![
            Pin::fixed(fixed),
            Pin {
                vertex: spun,
                components: Components::ALL,
                motion: Motion::Rotate {
                    centre,
                    axis,
                    angular_velocity: w,
                },
            },
        ],
    )?;
    let mut model = Model::new(lumped_masses(&mesh, 0.2)?, stvk_hinge(&mesh, cloth())?)?
        .with_gravity(Vector3::new(0.0, 0.0, -9.81))
        .with_drag(0.01)?
        .with_pins(pins)?;
    let (dim, _) = model.linear_system_size();
    assert_eq!(dim, 3 * (n - 2));
    let mut state = State::at_rest(&mesh);
    let p0 = state.x[spun as usize];
    let f0 = state.x[fixed as usize];
    let mut be = BackwardEuler::default();
    let dt = 0.01;
    for k in 1..=30 {
        be.step(&mut model, &mut state, dt)?;
        let t = k as f64 * dt;
        let expected =
            centre + Rotation3::from_axis_angle(&Unit::new_normalize(axis), w * t) * (p0 - centre);
        assert!(
            (state.x[spun as usize] - expected).norm() <= 1e-14,
            "step {k}"
        );
        // on the circle: constant distance to the axis
        assert!(((state.x[spun as usize] - centre).norm() - (p0 - centre).norm()).abs() <= 1e-14);
        assert_eq!(state.x[fixed as usize], f0);
        assert_eq!(state.v[fixed as usize], Vector3::zeros());
    }
    // the free cloth moved (it is not a frozen system)
    assert!(max_distance(&state.x, mesh.positions()) > 1e-3);
    Ok(())
}

#[test]
fn invalid_pins_are_rejected_with_the_pin_named() {
    let e = Pins::new(4, vec![Pin::fixed(1), Pin::fixed(9)]).unwrap_err();
    assert!(
        matches!(
            e,
            IntegrateError::InvalidPin {
                index: 1,
                vertex: 9,
                ..
            }
        ),
        "{e}"
    );
    let e = Pins::new(4, vec![Pin::fixed(1), Pin::fixed(1)]).unwrap_err();
    assert!(
        matches!(e, IntegrateError::InvalidPin { index: 1, .. }),
        "{e}"
    );
    let rotate = Motion::Rotate {
        centre: Vector3::zeros(),
        axis: Vector3::zeros(),
        angular_velocity: 1.0,
    };
    let e = Pins::new(
        4,
        vec![Pin {
            vertex: 0,
            components: Components::ALL,
            motion: rotate,
        }],
    )
    .unwrap_err();
    assert!(e.to_string().contains("axis"), "{e}");
}

fn stiff_cloth(drag_per_mass: Option<f64>) -> Result<(drape_mesh::TriMesh, Model), Error> {
    let (g, mesh) = grid(6, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let m = 0.005;
    let mut model = Model::new(constant_masses(n, m)?, stvk_hinge(&mesh, cloth())?)?
        .with_gravity(Vector3::new(0.0, 0.0, -9.81))
        .with_pins(Pins::fixed(n, &[g.vertex(0, 6), g.vertex(6, 6)])?)?;
    if let Some(r) = drag_per_mass {
        model = model.with_drag(r * m)?;
    }
    Ok((mesh, model))
}

#[test]
fn forward_euler_above_the_critical_step_stops_as_unstable_with_the_estimate() -> Result<(), Error>
{
    let (mesh, mut probe) = stiff_cloth(None)?;
    let critical = critical_time_step(&mut probe, mesh.positions())?;
    // forward Euler is stable in every mode at h = critical / 2 = 1 / omega_max when the drag rate a / m
    // is 1.5 omega_max (|1 + h lambda|^2 = 1 - h a/m + h^2 omega^2 <= 0.5); at 3 x critical it is not
    let omega = 2.0 / critical;
    for (factor, stable) in [(3.0, false), (0.5, true)] {
        let (mesh, mut model) = stiff_cloth(Some(1.5 * omega))?;
        let mut state = State::at_rest(&mesh);
        let mut fe = ForwardEuler;
        let mut result = Ok(());
        for _ in 0..400 {
            if let Err(e) = fe.step(&mut model, &mut state, factor * critical) {
                result = Err(e);
                break;
            }
        }
        match (stable, result) {
            (true, Ok(())) => state.check_finite(None)?,
            (
                false,
                Err(IntegrateError::Unstable {
                    critical_dt,
                    dt,
                    step,
                    ..
                }),
            ) => {
                assert_eq!(critical_dt, critical);
                assert_eq!(dt, factor * critical);
                assert!(step < 400);
                // the state is the last good one: finite
                state.check_finite(None)?;
            }
            (s, r) => panic!("factor {factor}: expected stable = {s}, got {r:?}"),
        }
    }
    Ok(())
}

#[test]
fn a_collapsed_neo_hookean_triangle_stops_the_step_naming_step_vertex_and_term() -> Result<(), Error>
{
    let (_, mesh) = grid(3, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let mut model = Model::new(lumped_masses(&mesh, 0.2)?, neo_hookean(&mesh, cloth())?)?;
    let mut state = State::at_rest(&mesh);
    let mut be = BackwardEuler::default();
    be.step(&mut model, &mut state, 0.01)?;
    be.step(&mut model, &mut state, 0.01)?;
    // collapse triangle 4: put its third vertex on its first
    let t = mesh.triangles()[4];
    state.x[t[2] as usize] = state.x[t[0] as usize];
    let before = state.clone();
    let e = be.step(&mut model, &mut state, 0.01).unwrap_err();
    match &e {
        IntegrateError::NonFinite { step, vertex, term } => {
            assert_eq!(*step, Some(2));
            assert!(
                t.contains(&(*vertex as u32)),
                "vertex {vertex} not in {t:?}"
            );
            assert!(
                term.contains("neo-hookean") || term.to_lowercase().contains("neo"),
                "{term}"
            );
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    assert!(e.to_string().contains("step 2"), "{e}");
    assert_eq!(
        state, before,
        "the state is left at the start of the failed step"
    );
    assert!(n > 0);
    Ok(())
}
