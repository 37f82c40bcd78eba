//! The iterative path (`SolverKind::Pcg`) and the solver `auto` picks: PCG with each preconditioner
//! gives Cholesky's steps within the Newton tolerances, on a cloth and on a midedge shell (director
//! unknowns, a component pin); an indefinite system regularises and retries; a CG that runs out of
//! iterations is an error naming the step and the iteration, never a step; `auto` picks Cholesky with
//! room and PCG without, and its predicted factor size is close to the factor's real size.

mod common;

use common::*;
use drape_energy::lumped_masses;
use drape_integrate::{
    BackwardEuler, BaraffWitkin, IntegrateError, Integrator, LinearParams, Model, NewtonParams,
    Pins, Preconditioner, Projection, SolverKind, State, StaticParams, solve_static,
};
use drape_mesh::{Plane, TriMesh};
use nalgebra::Vector3;

const DT: f64 = 1.0 / 60.0;

fn pcg(preconditioner: Preconditioner) -> SolverKind {
    SolverKind::Pcg {
        preconditioner,
        max_iterations: 5000,
        forcing_max: 0.1,
        reuse_iterations: 0,
    }
}

/// `steps` backward-Euler steps from rest; the state and the summed CG iterations.
fn run(
    model: &mut Model,
    mesh: &TriMesh,
    params: NewtonParams,
    steps: usize,
) -> Result<(State, usize), Error> {
    let mut state = model.state(mesh.positions().to_vec())?;
    let mut be = BackwardEuler::new(params);
    let mut cg = 0;
    for k in 0..steps {
        let r = be.step(model, &mut state, DT)?;
        assert!(r.converged, "step {k} did not converge: {r:?}");
        cg += r.linear_iterations;
    }
    Ok((state, cg))
}

#[test]
fn pcg_with_every_preconditioner_gives_the_cholesky_steps() -> Result<(), Error> {
    let cells = 12;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    for (name, build) in [
        ("hinge", hinge_model as fn(&TriMesh, _) -> _),
        ("midedge", midedge_model),
    ] {
        let mut reference = build(&mesh, corner_pins(&g, n, cells)?)?;
        let (want, _) = run(&mut reference, &mesh, newton(SolverKind::Cholesky), 5)?;
        let mut iterations = Vec::new();
        for p in [
            Preconditioner::Jacobi,
            Preconditioner::BlockJacobi,
            Preconditioner::ScalarFactor,
            Preconditioner::ComponentFactor,
        ] {
            let mut model = build(&mesh, corner_pins(&g, n, cells)?)?;
            let (got, cg) = run(&mut model, &mesh, newton(pcg(p)), 5)?;
            assert!(cg > 0, "{name} {p:?}: CG ran");
            // Newton stops at |g| <= 1e-8 F: the answers are that close, not closer
            assert_same(&want, &got, &mesh, 1e-5, &format!("{name} {p:?}"));
            iterations.push(cg);
            let info = model.factor_info();
            if p.factors() {
                let info = info.expect("the scalar factor's analysis is reported");
                assert_eq!(info.solver, "pcg");
                assert_eq!(info.preconditioner, Some(p.name()));
                // one unknown per node with a free DOF
                assert_eq!(info.dim, n - 2 + (model.num_nodes() - n));
            } else {
                assert!(info.is_none(), "{name} {p:?} factors nothing");
            }
        }
        println!("{name}: CG iterations {iterations:?}");
        // the stronger preconditioners need fewer iterations, measured, not assumed
        assert!(
            iterations[3] < iterations[0],
            "{name}: scalar factor {} against Jacobi {} CG iterations",
            iterations[2],
            iterations[0]
        );
    }
    Ok(())
}

#[test]
fn baraff_witkin_and_a_static_solve_keep_their_answers_under_pcg() -> Result<(), Error> {
    let cells = 10;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let mut answers = Vec::new();
    for solver in [SolverKind::Cholesky, SolverKind::PCG] {
        let mut model = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
        let mut state = model.state(mesh.positions().to_vec())?;
        let mut bw = BaraffWitkin::new(LinearParams {
            solver,
            ..LinearParams::default()
        });
        for _ in 0..5 {
            bw.step(&mut model, &mut state, DT)?;
        }
        answers.push(state);
    }
    assert_same(&answers[0], &answers[1], &mesh, 1e-7, "baraff-witkin");

    // a vertical sheet held along its top edge under gravity in its plane (factor_reuse.rs): a
    // unique equilibrium
    let (g, mesh) = grid(cells, 1.0, Plane::XZ);
    let top: Vec<u32> = (0..=cells).map(|i| g.vertex(i, cells)).collect();
    let mut statics = Vec::new();
    for solver in [SolverKind::Cholesky, SolverKind::PCG] {
        let mut model = Model::new(lumped_masses(&mesh, 0.2)?, stvk_hinge(&mesh, cloth())?)?
            .with_gravity(Vector3::new(0.0, 0.0, -9.81))
            .with_pins(Pins::fixed(n, &top)?)?;
        let mut state = model.state(mesh.positions().to_vec())?;
        let params = StaticParams {
            newton: NewtonParams {
                solver,
                ..StaticParams::default().newton
            },
            ..StaticParams::default()
        };
        let r = solve_static(&mut model, &mut state, &params)?;
        assert!(r.converged, "{solver:?}: {r:?}");
        statics.push(state);
    }
    assert_same(&statics[0], &statics[1], &mesh, 1e-6, "static");
    Ok(())
}

#[test]
fn an_indefinite_system_under_pcg_regularises_and_still_converges() -> Result<(), Error> {
    // the compressed sheet of equilibrium.rs: projection none makes the buckling tangent indefinite
    let cells = 8;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let edges: Vec<u32> = (0..=cells)
        .flat_map(|j| [g.vertex(0, j), g.vertex(cells, j)])
        .collect();
    let mut model = Model::new(lumped_masses(&mesh, 0.2)?, stvk_hinge(&mesh, cloth())?)?
        .with_pins(Pins::fixed(n, &edges)?)?;
    let mut state = State::at_rest(&mesh);
    for (i, p) in state.x.iter_mut().enumerate() {
        p.x *= 0.8;
        p.z = 1e-3 * ((i * 7919) % 13) as f64 / 13.0;
    }
    let mut be = BackwardEuler::new(NewtonParams {
        projection: Projection::None,
        max_iterations: 200,
        solver: SolverKind::PCG,
        ..NewtonParams::default()
    });
    let report = be.step(&mut model, &mut state, 0.5)?;
    assert!(report.regularizations > 0, "{report:?}");
    assert!(report.converged && report.residual < 1e-3, "{report:?}");
    let z = state.x.iter().map(|p| p.z.abs()).fold(0.0, f64::max);
    assert!(z > 1e-2, "it buckled: max |z| = {z}");
    Ok(())
}

#[test]
fn a_cg_out_of_iterations_is_an_error_naming_step_and_iteration() -> Result<(), Error> {
    let cells = 10;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let mut model = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let mut state = model.state(mesh.positions().to_vec())?;
    let start = state.x.clone();
    let mut be = BackwardEuler::new(newton(SolverKind::Pcg {
        preconditioner: Preconditioner::Jacobi,
        max_iterations: 2,
        forcing_max: 1e-3,
        reuse_iterations: 0,
    }));
    let e = be.step(&mut model, &mut state, DT).unwrap_err();
    let text = e.to_string();
    assert!(
        matches!(e, IntegrateError::Solver { solver: "pcg", .. }),
        "{e:?}"
    );
    for want in [
        "step 0",
        "newton iteration",
        "relative residual",
        "after 2 iterations",
        "jacobi",
    ] {
        assert!(text.contains(want), "{want:?} missing from: {text}");
    }
    assert_eq!(
        state.x, start,
        "a failed step leaves the state where it was"
    );
    Ok(())
}

#[test]
fn auto_picks_cholesky_with_room_and_pcg_without_and_predicts_the_factor() -> Result<(), Error> {
    let cells = 24;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let mut picks = Vec::new();
    for budget in [1e12, 1e3] {
        let mut model = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
        let mut state = model.state(mesh.positions().to_vec())?;
        let mut be = BackwardEuler::new(newton(SolverKind::Auto {
            memory_budget: Some(budget),
        }));
        let r = be.step(&mut model, &mut state, DT)?;
        assert!(r.converged);
        let info = model.factor_info().expect("reported");
        let auto = info.auto.expect("auto's reasons are reported");
        assert_eq!(auto.budget_bytes, budget);
        picks.push((info, auto, r.linear_iterations, state));
    }
    let (chol, auto, cg, _) = &picks[0];
    assert!(auto.picked_cholesky && chol.solver == "cholesky" && *cg == 0);
    // the prediction from the node graph's factor against the factor itself
    let ratio = auto.predicted_factor_entries / chol.factor_entries as f64;
    assert!(
        (0.8..=1.2).contains(&ratio),
        "predicted {} against {} factor entries",
        auto.predicted_factor_entries,
        chol.factor_entries
    );
    let (iter, auto, cg, _) = &picks[1];
    assert!(!auto.picked_cholesky && iter.solver == "pcg" && *cg > 0);
    assert_same(&picks[0].3, &picks[1].3, &mesh, 1e-5, "auto");
    Ok(())
}

#[test]
fn impossible_pcg_parameters_are_refused() {
    for bad in [
        SolverKind::Pcg {
            preconditioner: Preconditioner::ScalarFactor,
            max_iterations: 0,
            forcing_max: 0.1,
            reuse_iterations: 0,
        },
        SolverKind::Pcg {
            preconditioner: Preconditioner::ScalarFactor,
            max_iterations: 10,
            forcing_max: 1.0,
            reuse_iterations: 0,
        },
        SolverKind::Auto {
            memory_budget: Some(-1.0),
        },
        SolverKind::Auto {
            memory_budget: Some(f64::NAN),
        },
    ] {
        let e = bad.validate().unwrap_err();
        assert!(
            matches!(e, IntegrateError::InvalidParameter { .. }),
            "{bad:?}: {e:?}"
        );
    }
}

#[test]
fn factors_and_steps_are_the_same_bits_on_any_number_of_threads() -> Result<(), Error> {
    // large enough that the top separators' dense blocks go parallel in faer
    let cells = 96;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    for solver in [SolverKind::Cholesky, SolverKind::PCG] {
        let mut answers = Vec::new();
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a thread pool");
            let x = pool.install(|| -> Result<Vec<[u64; 3]>, String> {
                let mut model =
                    hinge_model(&mesh, corner_pins(&g, n, cells).map_err(|e| e.to_string())?)
                        .map_err(|e| e.to_string())?;
                let (state, _) =
                    run(&mut model, &mesh, newton(solver), 2).map_err(|e| e.to_string())?;
                Ok(state
                    .x
                    .iter()
                    .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
                    .collect())
            })?;
            answers.push(x);
        }
        assert!(
            answers[0] == answers[1],
            "{solver:?}: 1 and 2 threads differ"
        );
        assert!(
            answers[0] == answers[2],
            "{solver:?}: 1 and 3 threads differ"
        );
    }
    Ok(())
}

#[test]
fn auto_chooses_once_per_model_even_when_a_pin_lets_go() -> Result<(), Error> {
    let cells = 24;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    // a whole edge pinned; all but its corners let go during the second step: the free set grows
    let edge: Vec<u32> = (0..=cells).map(|i| g.vertex(i, cells)).collect();
    let corners = [g.vertex(0, cells), g.vertex(cells, cells)];
    // auto's prediction for a model held by `pins`
    let predict = |pins: Pins| -> Result<f64, Error> {
        let mut model = hinge_model(&mesh, pins)?;
        let mut state = model.state(mesh.positions().to_vec())?;
        BackwardEuler::new(newton(SolverKind::Auto {
            memory_budget: Some(1e15),
        }))
        .step(&mut model, &mut state, DT)?;
        Ok(model
            .factor_info()
            .and_then(|i| i.auto)
            .ok_or("auto reported")?
            .predicted_factor_entries)
    };
    let before = predict(Pins::fixed(n, &edge)?)?;
    let after = predict(Pins::fixed(n, &corners)?)?;
    assert!(after > 1.01 * before, "{after} against {before}");
    // a budget between the two: Cholesky fits the first system, not the one after the release
    let budget = 16.0 * 0.5 * (before + after);
    let release = edge
        .iter()
        .map(|v| (!corners.contains(v)).then_some(1.5 * DT))
        .collect();
    let mut model = hinge_model(&mesh, Pins::fixed(n, &edge)?.with_release_times(release)?)?;
    let mut state = model.state(mesh.positions().to_vec())?;
    let mut be = BackwardEuler::new(newton(SolverKind::Auto {
        memory_budget: Some(budget),
    }));
    for k in 0..4 {
        let r = be.step(&mut model, &mut state, DT)?;
        assert!(r.converged, "step {k}");
        let info = model.factor_info().ok_or("reported")?;
        let auto = info.auto.ok_or("auto reported")?;
        assert!(
            auto.picked_cholesky && !auto.kept && r.linear_iterations == 0,
            "step {k}: {auto:?}"
        );
        if k >= 2 {
            // the system after the release, its own prediction over the budget's half
            assert_eq!(info.dim, 3 * (n - 2), "step {k}");
            assert!(
                8.0 * auto.predicted_factor_entries > budget / 2.0,
                "step {k}: {auto:?}"
            );
        }
    }
    Ok(())
}

#[test]
fn a_held_component_factor_is_reused_across_steps_and_dropped_on_request() -> Result<(), Error> {
    let cells = 16;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let steps = 20;
    let mut fresh = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let (want, _) = run(&mut fresh, &mesh, newton(SolverKind::Cholesky), steps)?;
    let mut model = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let mut state = model.state(mesh.positions().to_vec())?;
    let mut be = BackwardEuler::new(newton(SolverKind::PCG));
    let (mut newton_its, mut factorizations) = (0, 0);
    for k in 0..steps {
        let r = be.step(&mut model, &mut state, DT)?;
        assert!(r.converged, "step {k}");
        newton_its += r.newton_iterations;
        factorizations += r.factorizations;
    }
    // without reuse there is one build per Newton iteration (or more, with regularised retries)
    assert!(
        factorizations < newton_its,
        "{factorizations} preconditioner builds for {newton_its} Newton iterations"
    );
    assert_same(&want, &state, &mesh, 1e-5, "reused component factor");
    // dropped: the next step builds one
    model.drop_factor();
    let r = be.step(&mut model, &mut state, DT)?;
    assert!(r.factorizations >= 1, "{r:?}");
    Ok(())
}
