//! Inexact Newton on a reused factor (`SolverKind::ReusedCholesky`): the same answers as refactoring
//! every iteration, within the Newton tolerances, with fewer factorisations; on a cloth, on a midedge
//! shell (director unknowns), for Baraff-Witkin's single solve and for a static solve; when CG may not
//! iterate at all (every solve falls back to a refactor); and after `Model::drop_factor`.

mod common;

use common::*;
use drape_energy::lumped_masses;
use drape_integrate::{
    BackwardEuler, BaraffWitkin, Integrator, LinearParams, Model, NewtonParams, Pins, SolverKind,
    State, StaticParams, solve_static,
};
use drape_mesh::{Plane, TriMesh};
use nalgebra::Vector3;

const DT: f64 = 1.0 / 60.0;

struct Run {
    state: State,
    newton_iterations: usize,
    factorizations: usize,
    cg_iterations: usize,
}

fn run(
    model: &mut Model,
    mesh: &TriMesh,
    integrator: &mut dyn Integrator,
    steps: usize,
) -> Result<Run, Error> {
    let mut state = model.state(mesh.positions().to_vec())?;
    let mut out = Run {
        state: state.clone(),
        newton_iterations: 0,
        factorizations: 0,
        cg_iterations: 0,
    };
    for k in 0..steps {
        let r = integrator.step(model, &mut state, DT)?;
        assert!(r.converged, "step {k} did not converge");
        out.newton_iterations += r.newton_iterations;
        out.factorizations += r.factorizations;
        out.cg_iterations += r.linear_iterations;
    }
    out.state = state;
    Ok(out)
}

#[test]
fn a_reused_factor_gives_the_refactored_answer_with_fewer_factorisations() -> Result<(), Error> {
    let cells = 16;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    for (name, build) in [
        ("hinge", hinge_model as fn(&TriMesh, _) -> _),
        ("midedge", midedge_model),
    ] {
        let mut fresh = build(&mesh, corner_pins(&g, n, cells)?)?;
        let mut reused = build(&mesh, corner_pins(&g, n, cells)?)?;
        let steps = 20;
        let a = run(
            &mut fresh,
            &mesh,
            &mut BackwardEuler::new(newton(SolverKind::Cholesky)),
            steps,
        )?;
        let b = run(
            &mut reused,
            &mesh,
            &mut BackwardEuler::new(newton(SolverKind::REUSED_CHOLESKY)),
            steps,
        )?;
        assert_eq!(
            a.factorizations, a.newton_iterations,
            "{name}: one per iteration"
        );
        assert_eq!(a.cg_iterations, 0);
        assert!(
            2 * b.factorizations <= a.factorizations && b.cg_iterations > 0,
            "{name}: {} factorisations and {} CG iterations reused against {} fresh",
            b.factorizations,
            b.cg_iterations,
            a.factorizations
        );
        // Newton stops at |g| <= 1e-8 F: the two answers are that close, not closer
        assert_same(&a.state, &b.state, &mesh, 1e-5, name);
    }
    Ok(())
}

#[test]
fn a_reused_factor_is_deterministic_and_dropping_it_forces_a_factorisation() -> Result<(), Error> {
    let cells = 10;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let mut first = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let mut second = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let mut be = BackwardEuler::new(newton(SolverKind::REUSED_CHOLESKY));
    let a = run(&mut first, &mesh, &mut be, 6)?;
    let b = run(&mut second, &mesh, &mut be, 6)?;
    assert_eq!(a.state.x, b.state.x, "bit for bit");
    assert_eq!(a.factorizations, b.factorizations);

    // after six steps the model holds a factor: the next step runs CG on it ...
    let mut state = a.state.clone();
    let r = be.step(&mut first, &mut state, DT)?;
    assert!(r.linear_iterations > 0, "{r:?}");
    // ... and after drop_factor it must
    first.drop_factor();
    let r = be.step(&mut first, &mut state, DT)?;
    assert!(r.factorizations >= 1);
    Ok(())
}

#[test]
fn with_no_cg_iterations_allowed_every_solve_refactors_and_the_answer_holds() -> Result<(), Error> {
    let cells = 10;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let mut fresh = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let mut starved = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let a = run(
        &mut fresh,
        &mesh,
        &mut BackwardEuler::new(newton(SolverKind::Cholesky)),
        8,
    )?;
    // eta_max so small that one CG iteration on a stale factor never reaches it
    let b = run(
        &mut starved,
        &mesh,
        &mut BackwardEuler::new(newton(SolverKind::ReusedCholesky {
            max_iterations: 1,
            forcing_max: 1e-14,
        })),
        8,
    )?;
    assert_eq!(
        b.factorizations, b.newton_iterations,
        "every iteration fell back to a factorisation"
    );
    assert!(b.cg_iterations >= b.newton_iterations - 1);
    assert_same(&a.state, &b.state, &mesh, 1e-9, "starved");
    Ok(())
}

#[test]
fn baraff_witkin_and_a_static_solve_keep_their_answers_on_a_reused_factor() -> Result<(), Error> {
    let cells = 12;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let bw = |solver| {
        BaraffWitkin::new(LinearParams {
            solver,
            ..LinearParams::default()
        })
    };
    let mut fresh = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let mut reused = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let a = run(&mut fresh, &mesh, &mut bw(SolverKind::Cholesky), 15)?;
    let b = run(&mut reused, &mesh, &mut bw(SolverKind::REUSED_CHOLESKY), 15)?;
    assert_eq!(a.factorizations, 15);
    assert!(
        b.factorizations < 15 && b.cg_iterations > 0,
        "{}",
        b.factorizations
    );
    // one solve per step to 1e-10 relative residual
    assert_same(&a.state, &b.state, &mesh, 1e-7, "baraff-witkin");

    let statics = |solver| StaticParams {
        newton: NewtonParams {
            solver,
            ..StaticParams::default().newton
        },
        ..StaticParams::default()
    };
    // a vertical sheet held along its top edge under gravity in its plane: a unique equilibrium (a
    // cloth hanging from two corners wrinkles, and its static answer depends on the path)
    let (g, mesh) = grid(cells, 1.0, Plane::XZ);
    let top: Vec<u32> = (0..=cells).map(|i| g.vertex(i, cells)).collect();
    let sheet = || -> Result<Model, Error> {
        Ok(
            Model::new(lumped_masses(&mesh, 0.2)?, stvk_hinge(&mesh, cloth())?)?
                .with_gravity(Vector3::new(0.0, 0.0, -9.81))
                .with_pins(Pins::fixed(n, &top)?)?,
        )
    };
    let (mut fresh, mut reused) = (sheet()?, sheet()?);
    let mut a = fresh.state(mesh.positions().to_vec())?;
    let mut b = reused.state(mesh.positions().to_vec())?;
    let ra = solve_static(&mut fresh, &mut a, &statics(SolverKind::Cholesky))?;
    let rb = solve_static(&mut reused, &mut b, &statics(SolverKind::REUSED_CHOLESKY))?;
    assert!(ra.converged && rb.converged);
    assert_eq!(ra.factorizations, ra.newton_iterations + ra.regularizations);
    // no inertia: the Hessian changes too much between iterations for a stale factor to pay here (the
    // reused run factors more often, docs/performance.md); the answer must still be the same
    assert!(rb.factorizations > 0 && rb.linear_iterations > 0, "{rb:?}");
    assert_same(&a, &b, &mesh, 1e-6, "static");
    Ok(())
}

#[test]
fn impossible_reuse_parameters_are_refused() -> Result<(), Error> {
    let cells = 4;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let mut model = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    for solver in [
        SolverKind::ReusedCholesky {
            max_iterations: 0,
            forcing_max: 0.1,
        },
        SolverKind::ReusedCholesky {
            max_iterations: 5,
            forcing_max: 1.0,
        },
        SolverKind::ReusedCholesky {
            max_iterations: 5,
            forcing_max: f64::NAN,
        },
    ] {
        let mut state = model.state(mesh.positions().to_vec())?;
        let e = BackwardEuler::new(newton(solver))
            .step(&mut model, &mut state, DT)
            .unwrap_err();
        assert!(e.to_string().contains("reused cholesky"), "{e}");
    }
    Ok(())
}
