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

/// `K u = f` on the in-plane DOFs (x, z) of the vertices of an XZ sheet that `top` does not hold, with `K`
/// the Hessian at rest and `f` the model's gravity on its masses: dense and independent of the crate's
/// solvers. A flat membrane has no out-of-plane stiffness, and an in-plane load moves nothing out of plane.
/// Panics unless the displacement of each DOF in `free` is `u`'s to `tolerance` of `max |u|`.
fn assert_displacement_is(
    state: &State,
    mesh: &drape_mesh::TriMesh,
    free: &[usize],
    u: &DVector<f64>,
    tolerance: f64,
) {
    let rest = mesh.positions();
    let scale = u.amax();
    for (i, &d) in free.iter().enumerate() {
        let du = state.x[d / 3][d % 3] - rest[d / 3][d % 3];
        assert!(
            (du - u[i]).abs() <= tolerance * scale,
            "DOF {d}: {du:e} against K^-1 f = {:e}",
            u[i]
        );
    }
}

fn linear_reference(
    model: &mut Model,
    mesh: &drape_mesh::TriMesh,
    top: &[u32],
) -> Result<(Vec<usize>, DVector<f64>), Error> {
    let rest = mesh.positions().to_vec();
    let k_full = model
        .potential_mut()
        .gradient_hessian(&rest, Projection::None)?
        .hessian
        .to_dense();
    let free: Vec<usize> = (0..mesh.num_vertices())
        .filter(|v| !top.contains(&(*v as u32)))
        .flat_map(|v| [3 * v, 3 * v + 2])
        .collect();
    let k = DMatrix::from_fn(free.len(), free.len(), |i, j| k_full[(free[i], free[j])]);
    let (masses, gravity) = (model.masses(), model.gravity());
    let f = DVector::from_fn(free.len(), |i, _| {
        masses[free[i] / 3] * gravity[free[i] % 3]
    });
    let u = k.lu().solve(&f).ok_or("K is singular")?;
    Ok((free, u))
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
    let (free, u) = linear_reference(&mut model, &mesh, &top)?;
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
    // (cutting is what this test is about: no retry on the exact tangent first)
    let mut once = State::at_rest(&mesh);
    let whole = StaticParams {
        adaptive: false,
        exact_retry: false,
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
            exact_retry: false,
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

/// The vertical sheet of the tiny-load test as a plane problem (every vertex's out-of-plane `y` held)
/// or as the 3D sheet (only the top row held, all three components).
fn plane_sheet(plane: bool) -> Result<(drape_mesh::TriMesh, Model, Vec<u32>), Error> {
    let (g, mesh) = grid(4, 1.0, Plane::XZ);
    let n = mesh.num_vertices();
    let top: Vec<u32> = (0..=4).map(|i| g.vertex(i, 4)).collect();
    let y_only = drape_integrate::Components::new(false, true, false).ok_or("components")?;
    let pins = (0..n as u32)
        .filter_map(|v| {
            if top.contains(&v) {
                Some(drape_integrate::Pin::fixed(v))
            } else if plane {
                Some(drape_integrate::Pin::fixed_components(v, y_only))
            } else {
                None
            }
        })
        .collect();
    let model = Model::new(lumped_masses(&mesh, 0.2)?, stvk(&mesh, cloth())?)?
        .with_gravity(Vector3::new(0.0, 0.0, -9.81))
        .with_pins(Pins::new(n, pins)?)?;
    Ok((mesh, model, top))
}

#[test]
fn a_linear_static_analysis_is_one_solve_of_the_tangent_at_rest() -> Result<(), Error> {
    let (mesh, mut model, top) = plane_sheet(true)?;
    let n = mesh.num_vertices();
    let linear = StaticParams {
        linear: true,
        ..StaticParams::default()
    };
    let mut state = State::at_rest(&mesh);
    let report = solve_static(&mut model, &mut state, &linear)?;
    assert!(report.converged, "{report:?}");
    assert_eq!(
        (
            report.newton_iterations,
            report.factorizations,
            report.load_steps
        ),
        (1, 1, 1),
        "{report:?}"
    );
    let (free, u) = linear_reference(&mut model, &mesh, &top)?;
    assert_displacement_is(&state, &mesh, &free, &u, 1e-10);
    let rest = mesh.positions().to_vec();
    let scale = u.amax();
    for (v, (x, r)) in state.x.iter().zip(rest).enumerate().take(n) {
        assert_eq!(x.y, r.y, "the held y of vertex {v} moved");
    }
    // the full load is far from linear for this soft cloth: the residual says so, and the nonlinear
    // equilibrium differs; at a thousandth of the load the two agree to O(s)
    assert!(report.residual > 1e-3, "{report:?}");
    let mut nonlinear = State::at_rest(&mesh);
    solve_static(&mut model, &mut nonlinear, &StaticParams::default())?;
    let d = max_distance(&nonlinear.x, &state.x);
    assert!(
        d > 1e-3 * scale,
        "nonlinear and linear answers agree to {d:e}"
    );
    let s = 1e-3;
    let mut small = State::at_rest(&mesh);
    let r = solve_static_with_load_scale(&mut model, &mut small, &linear, s)?;
    assert!(
        r.residual < 1e-2 * report.residual,
        "{r:?} against {report:?}"
    );
    Ok(())
}

#[test]
fn a_linear_static_analysis_of_a_mechanism_is_an_error_that_says_what_to_pin() -> Result<(), Error>
{
    // the 3D flat membrane: no stiffness out of its plane at rest
    let (mesh, mut model, _) = plane_sheet(false)?;
    let mut state = State::at_rest(&mesh);
    let before = state.x.clone();
    let linear = StaticParams {
        linear: true,
        ..StaticParams::default()
    };
    let e = solve_static(&mut model, &mut state, &linear).expect_err("a mechanism");
    let msg = e.to_string();
    assert!(
        msg.contains("not positive definite") && msg.contains("components = [\"z\"]"),
        "{msg}"
    );
    assert_eq!(state.x, before, "the state changed on error");
    Ok(())
}

#[test]
fn the_out_of_plane_projection_solves_a_sheet_loaded_in_its_plane_in_fewer_newton_iterations()
-> Result<(), Error> {
    // validation case 1's membrane (1 m x 0.5 m, StVK + hinge, pinned along x = 0, g = 5 in its plane):
    // compressed near the lower pinned corner, so its out-of-plane block is indefinite
    let grid = drape_mesh::Grid::new([64, 32], [1.0, 0.5]);
    let mesh = grid.build()?;
    let n = mesh.num_vertices();
    let left: Vec<u32> = (0..=32).map(|j| grid.vertex(0, j)).collect();
    let sheet = drape_energy::PlaneStress::new("sheet", 500.0, 0.25, 0.02)?;
    let mut model = Model::new(lumped_masses(&mesh, 0.02)?, stvk_hinge(&mesh, sheet)?)?
        .with_gravity(Vector3::new(0.0, -5.0, 0.0))
        .with_pins(Pins::fixed(n, &left)?)?;
    let solve = |model: &mut Model, projection| -> Result<(State, usize), Error> {
        let mut state = State::at_rest(&mesh);
        let params = StaticParams {
            newton: NewtonParams {
                projection,
                gradient_tolerance: 1e-10,
                // as the validation scene: stop on force balance, not on a small step
                step_tolerance: 1e-13,
                max_iterations: 200,
                ..StaticParams::default().newton
            },
            ..StaticParams::default()
        };
        let r = solve_static(model, &mut state, &params)?;
        assert!(r.converged && r.load_cuts == 0, "{projection:?}: {r:?}");
        Ok((state, r.newton_iterations))
    };
    let (abs, abs_iterations) = solve(&mut model, Projection::Abs)?;
    let (oop, oop_iterations) = solve(&mut model, Projection::OutOfPlane)?;
    // measured: 4 against 9 (and clamp 8)
    assert!(
        oop_iterations <= 5 && oop_iterations + 3 <= abs_iterations,
        "out-of-plane {oop_iterations} Newton iterations, abs {abs_iterations}"
    );
    let scale = max_distance(&abs.x, mesh.positions());
    let d = max_distance(&oop.x, &abs.x);
    assert!(
        d <= 1e-8 * scale,
        "the answers differ by {:e} relative",
        d / scale
    );
    assert!(oop.x.iter().all(|p| p.z.abs() <= 1e-12), "left the plane");
    Ok(())
}

#[test]
fn a_linear_analysis_on_the_iterative_path_solves_the_same_system() -> Result<(), Error> {
    let (mesh, mut model, top) = plane_sheet(true)?;
    let params = StaticParams {
        linear: true,
        newton: NewtonParams {
            solver: drape_integrate::SolverKind::PCG,
            ..StaticParams::default().newton
        },
        ..StaticParams::default()
    };
    let mut state = State::at_rest(&mesh);
    let report = solve_static(&mut model, &mut state, &params)?;
    assert!(
        report.converged && report.newton_iterations == 1,
        "{report:?}"
    );
    assert!(report.linear_iterations > 0, "CG ran: {report:?}");
    // one solve to the relative residual 1e-10: the dense K^-1 f to about that
    let (free, u) = linear_reference(&mut model, &mesh, &top)?;
    assert_displacement_is(&state, &mesh, &free, &u, 1e-7);
    Ok(())
}
