//! Static equilibrium: a damped hanging cloth settles to `solve_static`'s answer whatever the time step,
//! a tiny load gives the linear-elasticity answer, an indefinite start is regularised, and adaptive load
//! stepping cuts the increment where Newton fails, grows it after easy ones, and lands on the answer of
//! fixed stepping.

mod common;

use common::*;
use drape_energy::lumped_masses;
use drape_forces::Projection;
use drape_integrate::{
    BackwardEuler, Integrator, Model, NewtonParams, Pins, State, StaticParams, solve_static,
    solve_static_with_load_scale,
};
use drape_mesh::Plane;
use nalgebra::{DMatrix, DVector, Vector3};

const CELLS: usize = 6;

fn hanging() -> Result<(drape_mesh::TriMesh, Model), Error> {
    let (g, mesh) = grid(CELLS, 0.5, Plane::XZ);
    let n = mesh.num_vertices();
    // top corners: j = CELLS (largest z)
    let pins = [g.vertex(0, CELLS), g.vertex(CELLS, CELLS)];
    // stiff enough (E h = 1e4 N/m) that the sag is small and the compressed zones mild: a unique equilibrium
    let stiff = drape_energy::PlaneStress::new("stiff", 1.0e7, 0.3, 1.0e-3)?;
    let model = Model::new(lumped_masses(&mesh, 0.2)?, stvk_hinge(&mesh, stiff)?)?
        .with_gravity(Vector3::new(0.0, 0.0, -9.81))
        .with_drag(0.05)?
        .with_pins(Pins::fixed(n, &pins)?)?;
    Ok((mesh, model))
}

fn settle(dt: f64, time: f64) -> Result<Vec<Vector3<f64>>, Error> {
    let (mesh, mut model) = hanging()?;
    let mut state = State::at_rest(&mesh);
    let mut be = BackwardEuler::default();
    for _ in 0..(time / dt).round() as usize {
        let r = be.step(&mut model, &mut state, dt)?;
        assert!(r.converged, "{r:?}");
    }
    let speed = state.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
    assert!(
        speed < 1e-6,
        "not at rest after {time} s: max speed {speed:e} m/s"
    );
    Ok(state.x)
}

#[test]
fn damped_hanging_cloth_settles_to_the_static_equilibrium_for_two_time_steps() -> Result<(), Error>
{
    let (mesh, mut model) = hanging()?;
    let mut state = State::at_rest(&mesh);
    let params = StaticParams {
        load_steps: 8,
        ..StaticParams::default()
    };
    let report = solve_static(&mut model, &mut state, &params)?;
    assert!(report.converged, "{report:?}");
    let sag = max_distance(&state.x, mesh.positions());
    assert!(sag > 1e-5, "sag {sag}");
    for dt in [0.02, 0.1] {
        let x = settle(dt, 20.0)?;
        let d = max_distance(&x, &state.x);
        assert!(
            d < 1e-4 * sag,
            "dt {dt}: {d:e} m from the static equilibrium (sag {sag:e} m)"
        );
    }
    Ok(())
}

#[test]
fn static_membrane_under_a_tiny_load_is_the_linear_elasticity_answer() -> Result<(), Error> {
    // vertical sheet, top row pinned, gravity in plane: a well-posed membrane problem
    let (g, mesh) = grid(4, 1.0, Plane::XZ);
    let n = mesh.num_vertices();
    let top: Vec<u32> = (0..=4).map(|i| g.vertex(i, 4)).collect();
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    let masses = lumped_masses(&mesh, 0.2)?;
    let mut model = Model::new(masses.clone(), stvk(&mesh, cloth())?)?
        .with_gravity(gravity)
        .with_pins(Pins::fixed(n, &top)?)?;
    let s = 1e-3;
    let params = StaticParams {
        load_steps: 1,
        newton: NewtonParams {
            gradient_tolerance: 1e-13,
            step_tolerance: 1e-10,
            ..NewtonParams::default()
        },
        ..StaticParams::default()
    };
    let mut plus = State::at_rest(&mesh);
    let mut minus = State::at_rest(&mesh);
    solve_static_with_load_scale(&mut model, &mut plus, &params, s)?;
    solve_static_with_load_scale(&mut model, &mut minus, &params, -s)?;
    // K u = f on the free DOFs, K the Hessian at rest (dense, independent of the crate's solvers)
    let rest = mesh.positions().to_vec();
    let k_full = model
        .potential_mut()
        .gradient_hessian(&rest, Projection::None)?
        .hessian
        .to_dense();
    // in-plane DOFs (x, z) of the free vertices: a flat membrane has no out-of-plane stiffness, and the
    // in-plane load moves nothing out of plane
    let free: Vec<usize> = (0..n)
        .filter(|v| !top.contains(&(*v as u32)))
        .flat_map(|v| [3 * v, 3 * v + 2])
        .collect();
    let k = DMatrix::from_fn(free.len(), free.len(), |i, j| k_full[(free[i], free[j])]);
    let f = DVector::from_fn(free.len(), |i, _| {
        masses[free[i] / 3] * gravity[free[i] % 3]
    });
    let u = k.lu().solve(&f).ok_or("K is singular")?;
    let mut err = 0.0f64;
    for v in 0..n {
        assert!(
            (plus.x[v].y - minus.x[v].y).abs() <= 1e-14,
            "out-of-plane motion at {v}"
        );
    }
    for (i, &d) in free.iter().enumerate() {
        let du = (plus.x[d / 3][d % 3] - minus.x[d / 3][d % 3]) / (2.0 * s);
        err = err.max((du - u[i]).abs());
    }
    let scale = u.amax();
    assert!(scale > 0.0);
    assert!(
        err <= 1e-8 * scale,
        "central difference differs from K^-1 f by {:e} relative",
        err / scale
    );
    Ok(())
}

#[test]
fn an_indefinite_compressed_cloth_is_regularised_and_converges() -> Result<(), Error> {
    // a sheet compressed to 80% along x, held at its two short edges, one large backward-Euler step:
    // the compressed membrane's negative curvature outweighs M / h^2, so without projection the first
    // factorisation meets a non-positive pivot
    let (g, mesh) = grid(6, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let mut edges = Vec::new();
    for j in 0..=6 {
        edges.push(g.vertex(0, j));
        edges.push(g.vertex(6, j));
    }
    let mut model = Model::new(lumped_masses(&mesh, 0.2)?, stvk_hinge(&mesh, cloth())?)?
        .with_pins(Pins::fixed(n, &edges)?)?;
    let mut state = State::at_rest(&mesh);
    for (i, p) in state.x.iter_mut().enumerate() {
        p.x *= 0.8;
        p.z = 1e-3 * ((i * 7919) % 13) as f64 / 13.0; // break the symmetry
    }
    let mut be = BackwardEuler::new(NewtonParams {
        projection: Projection::None,
        max_iterations: 200,
        ..NewtonParams::default()
    });
    let report = be.step(&mut model, &mut state, 0.5)?;
    assert!(report.regularizations > 0, "{report:?}");
    assert!(report.converged, "{report:?}");
    assert!(report.residual < 1e-3, "{report:?}");
    // it buckled out of plane
    let z = state.x.iter().map(|p| p.z.abs()).fold(0.0, f64::max);
    assert!(z > 1e-2, "max |z| = {z}");
    Ok(())
}

/// A cantilever strip, 1 m x 0.1 m, clamped along its first two columns of vertices (StVK + hinge,
/// E = 1e7 Pa, h = 1 cm: D = 0.92 N m) under `g` m/s^2: at 50 m/s^2 the load parameter
/// `K = q L^3 / D` is about 11, an elastica with large rotations and a unique equilibrium.
fn cantilever(g: f64) -> Result<(drape_mesh::TriMesh, Model), Error> {
    let grid = drape_mesh::Grid::new([20, 2], [1.0, 0.1]);
    let mesh = grid.build()?;
    let n = mesh.num_vertices();
    let clamped: Vec<u32> = (0..=2)
        .flat_map(|j| [grid.vertex(0, j), grid.vertex(1, j)])
        .collect();
    let plate = drape_energy::PlaneStress::new("plate", 1.0e7, 0.3, 1.0e-2)?;
    let model = Model::new(lumped_masses(&mesh, 0.2)?, stvk_hinge(&mesh, plate)?)?
        .with_gravity(Vector3::new(0.0, 0.0, -g))
        .with_pins(Pins::fixed(n, &clamped)?)?;
    Ok((mesh, model))
}

/// Static Newton with at most `max_iterations` per increment, to a tolerance above this sheet's
/// round-off floor.
fn newton_limited(max_iterations: usize) -> NewtonParams {
    NewtonParams {
        max_iterations,
        gradient_tolerance: 1e-7,
        ..StaticParams::default().newton
    }
}

#[test]
fn adaptive_load_stepping_cuts_where_newton_fails_and_lands_on_the_fixed_answer()
-> Result<(), Error> {
    let (mesh, mut model) = cantilever(50.0)?;
    // reference: many fixed increments, Newton with room to converge
    let mut reference = State::at_rest(&mesh);
    let fixed = StaticParams {
        load_steps: 32,
        adaptive: false,
        newton: newton_limited(100),
        ..StaticParams::default()
    };
    let r = solve_static(&mut model, &mut reference, &fixed)?;
    assert!(
        r.converged && r.load_steps == 32 && r.load_cuts == 0,
        "{r:?}"
    );
    let sag = max_distance(&reference.x, mesh.positions());
    assert!(sag > 0.05, "sag {sag}");

    // the full load at once takes N Newton iterations; with N / 2 allowed, fixed stepping fails ...
    let mut once = State::at_rest(&mesh);
    let whole = StaticParams {
        adaptive: false,
        newton: newton_limited(100),
        ..StaticParams::default()
    };
    let r = solve_static(&mut model, &mut once, &whole)?;
    assert!(r.converged && r.newton_iterations > 2, "{r:?}");
    let limited = newton_limited(r.newton_iterations / 2);
    let mut once = State::at_rest(&mesh);
    let r = solve_static(
        &mut model,
        &mut once,
        &StaticParams {
            newton: limited,
            ..whole
        },
    )?;
    assert!(!r.converged, "{r:?}");
    // ... adaptive stepping cuts, grows again, and converges to the same equilibrium
    let mut adaptive = State::at_rest(&mesh);
    let r = solve_static(
        &mut model,
        &mut adaptive,
        &StaticParams {
            newton: limited,
            ..StaticParams::default()
        },
    )?;
    assert!(r.load_cuts > 0 && r.load_fraction == 1.0, "{r:?}");
    assert!(r.load_steps < 32, "{r:?}");
    // Newton with the clamp projection converges linearly near this answer, so the last increment may
    // run out of its iterations near the answer (kept, reported unconverged): compare to that residual
    assert!(
        r.converged || r.residual <= StaticParams::near_answer(&limited),
        "{r:?}"
    );
    let d = max_distance(&adaptive.x, &reference.x);
    assert!(
        d <= 1e-4 * sag,
        "adaptive and fixed equilibria differ by {d:e} (sag {sag:e})"
    );

    // a problem Newton solves at once is solved at once
    let mut easy = State::at_rest(&mesh);
    let r = solve_static(
        &mut model,
        &mut easy,
        &StaticParams {
            newton: newton_limited(100),
            ..StaticParams::default()
        },
    )?;
    assert!(r.converged, "{r:?}");
    let d = max_distance(&easy.x, &reference.x);
    assert!(d <= 1e-5 * sag, "{:e} of the sag", d / sag);
    Ok(())
}

#[test]
fn adaptive_load_stepping_stops_at_its_smallest_increment_and_says_how_far_it_got()
-> Result<(), Error> {
    let (mesh, mut model) = cantilever(50.0)?;
    let mut state = State::at_rest(&mesh);
    let r = solve_static(
        &mut model,
        &mut state,
        &StaticParams {
            min_increment: 0.2,
            newton: newton_limited(1),
            ..StaticParams::default()
        },
    )?;
    assert!(!r.converged, "{r:?}");
    assert!(r.load_fraction < 1.0 && r.load_cuts >= 1, "{r:?}");
    // impossible increments are refused
    for bad in [0.0, -1.0, 1.5, f64::NAN] {
        let e = solve_static(
            &mut model,
            &mut state,
            &StaticParams {
                min_increment: bad,
                ..StaticParams::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("min_increment"), "{e}");
    }
    Ok(())
}
