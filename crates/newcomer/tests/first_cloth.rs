//! A new user's first program: a 32^2 cloth held by two corners, stepped by backward Euler through
//! `run`, with a callback that reads each step's report and the model's energies. Only `drape` is
//! imported.

use std::ops::ControlFlow;
use std::sync::Arc;

use drape::prelude::*;

fn hanging_cloth() -> Result<(TriMesh, Model), Box<dyn std::error::Error>> {
    let mesh = Grid::new([32, 32], [1.0, 1.0]).build()?;
    let cloth = PlaneStress::new("cotton", 1e5, 0.3, 1e-3)?;
    let potential = Potential::new(
        mesh.num_vertices(),
        vec![
            Box::new(ReducedAd::new(Arc::new(StvkMembrane::new(
                &mesh,
                cloth,
                RestFrame::Flattened,
            )?))),
            Box::new(ReducedAd::new(Arc::new(HingeBending::new(&mesh, cloth)?))),
        ],
    )?;
    let grid = Grid::new([32, 32], [1.0, 1.0]);
    let corners = [grid.vertex(0, 32), grid.vertex(32, 32)];
    let model = Model::new(lumped_masses(&mesh, 0.2)?, potential)?
        .with_gravity(Vector3::new(0.0, 0.0, -STANDARD_GRAVITY))
        .with_drag(1e-3)?
        .with_pins(Pins::fixed(mesh.num_vertices(), &corners)?)?;
    Ok((mesh, model))
}

#[test]
fn a_32x32_cloth_falls_under_backward_euler_and_the_callback_reads_its_energies()
-> Result<(), Box<dyn std::error::Error>> {
    let (mesh, mut model) = hanging_cloth()?;
    let mut state = State::at_rest(&mesh);
    let mut integrator = BackwardEuler::default();
    let mut seen = Vec::new();
    let summary = run(
        &mut model,
        &mut state,
        &mut integrator,
        1.0 / 60.0,
        10,
        |step| {
            let report = *step.report;
            let energies = step
                .energies()
                .expect("the state of a converged step evaluates");
            let lowest = step
                .state
                .x
                .iter()
                .map(|p| p.z)
                .fold(f64::INFINITY, f64::min);
            seen.push((
                step.index,
                report,
                energies,
                lowest,
                step.model().num_vertices(),
            ));
            ControlFlow::Continue(())
        },
    )?;
    assert_eq!(summary.steps, 10);
    assert_eq!(seen.len(), 10);
    for (k, (index, report, energies, _, n)) in seen.iter().enumerate() {
        assert_eq!(*index, k);
        assert_eq!(*n, mesh.num_vertices());
        assert!(
            report.converged && report.newton_iterations >= 1,
            "step {k}: {report:?}"
        );
        // The membrane and the hinge are the elastic energy; gravity is the model's own load.
        assert_eq!(energies.terms.len(), 2);
        let sum: f64 = energies.terms.iter().map(|t| t.energy).sum();
        assert_eq!(energies.elastic, sum);
        assert_eq!(energies.external, 0.0);
        assert!(
            energies.kinetic > 0.0 && energies.gravity < 0.0,
            "step {k}: {energies:?}"
        );
    }
    // The free cloth falls, steadily, and the corners stay where they were pinned.
    let lowest: Vec<f64> = seen.iter().map(|s| s.3).collect();
    assert!(lowest.windows(2).all(|w| w[1] < w[0]), "{lowest:?}");
    let grid = Grid::new([32, 32], [1.0, 1.0]);
    for v in [grid.vertex(0, 32), grid.vertex(32, 32)] {
        assert_eq!(state.x[v as usize], mesh.positions()[v as usize]);
    }
    // Backward Euler with drag dissipates: the total energy never grows.
    let total: Vec<f64> = seen.iter().map(|s| s.2.total).collect();
    assert!(total.windows(2).all(|w| w[1] <= w[0] + 1e-12), "{total:?}");
    Ok(())
}

#[test]
fn the_callback_stops_a_run_and_the_state_is_the_last_step_it_saw()
-> Result<(), Box<dyn std::error::Error>> {
    let (mesh, mut model) = hanging_cloth()?;
    let mut state = State::at_rest(&mesh);
    let mut at_stop = None;
    let summary = run(
        &mut model,
        &mut state,
        &mut BackwardEuler::default(),
        0.01,
        50,
        |step| {
            if step.index == 2 {
                at_stop = Some(step.state.clone());
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
    )?;
    assert!(summary.stopped);
    assert_eq!(summary.steps, 3);
    assert_eq!(Some(state), at_stop);
    Ok(())
}
