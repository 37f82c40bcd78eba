//! The Cholesky factor's ordering: METIS and AMD give the same answers to round-off, on vertex-only and
//! midedge (vertex + director) systems, with component pins, when the ordering changes on a model, and
//! when CG runs on a system stored permuted by an earlier factorisation. METIS's fill is measured, not
//! assumed: on an ij grid it must beat AMD's.

mod common;

use common::*;
use drape_integrate::{
    BackwardEuler, Integrator, Model, NewtonParams, Ordering, Pins, SolverKind, State,
};
use drape_mesh::{Diagonal, Grid, Plane, TriMesh};

fn steps(
    model: &mut Model,
    mesh: &TriMesh,
    params: NewtonParams,
    n: usize,
) -> Result<State, Error> {
    let mut state = model.state(mesh.positions().to_vec())?;
    let mut be = BackwardEuler::new(params);
    for _ in 0..n {
        let r = be.step(model, &mut state, 1.0 / 60.0)?;
        assert!(r.converged);
    }
    Ok(state)
}

fn with(ordering: Ordering) -> NewtonParams {
    NewtonParams {
        ordering,
        ..NewtonParams::default()
    }
}

#[test]
fn metis_and_amd_give_the_same_steps_on_a_cloth_and_on_a_midedge_shell() -> Result<(), Error> {
    let cells = 16;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    for build in [hinge_model, midedge_model] {
        let mut amd = build(&mesh, corner_pins(&g, n, cells)?)?;
        let mut metis = build(&mesh, corner_pins(&g, n, cells)?)?;
        let a = steps(&mut amd, &mesh, with(Ordering::Amd), 3)?;
        let m = steps(&mut metis, &mesh, with(Ordering::Metis), 3)?;
        assert_eq!(amd.factor_info().unwrap().ordering, Ordering::Amd);
        assert_eq!(metis.factor_info().unwrap().ordering, Ordering::Metis);
        let moved = max_distance(&a.x, mesh.positions());
        assert!(moved > 1e-3, "the cloth fell ({moved})");
        let d = max_distance(&a.x, &m.x);
        assert!(d <= 1e-12 * moved.max(1.0), "orderings differ by {d:e}");
        // the partial pin holds z in both
        let held = g.vertex(cells / 2, cells) as usize;
        assert_eq!(m.x[held].z, mesh.positions()[held].z);
    }
    Ok(())
}

#[test]
fn changing_the_ordering_on_a_model_reanalyses_and_keeps_the_answer() -> Result<(), Error> {
    let cells = 12;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let mut reference = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let want = steps(&mut reference, &mesh, with(Ordering::Amd), 4)?;

    let mut model = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let mut state = model.state(mesh.positions().to_vec())?;
    for (k, ordering) in [
        Ordering::Metis,
        Ordering::Amd,
        Ordering::Metis,
        Ordering::Amd,
    ]
    .into_iter()
    .enumerate()
    {
        BackwardEuler::new(with(ordering)).step(&mut model, &mut state, 1.0 / 60.0)?;
        assert_eq!(model.factor_info().unwrap().ordering, ordering, "step {k}");
    }
    let d = max_distance(&state.x, &want.x);
    assert!(d <= 1e-12, "{d:e}");
    Ok(())
}

#[test]
fn cg_on_a_system_stored_permuted_by_an_earlier_factorisation_solves_the_same_system()
-> Result<(), Error> {
    let cells = 10;
    let (g, mesh) = grid(cells, 1.0, Plane::XY);
    let n = mesh.num_vertices();
    let mut reference = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let want = steps(&mut reference, &mesh, with(Ordering::Metis), 2)?;

    let mut model = hinge_model(&mesh, corner_pins(&g, n, cells)?)?;
    let mut state = model.state(mesh.positions().to_vec())?;
    let dt = 1.0 / 60.0;
    BackwardEuler::new(with(Ordering::Metis)).step(&mut model, &mut state, dt)?;
    let cg = NewtonParams {
        solver: SolverKind::ConjugateGradient {
            tolerance: 1e-13,
            max_iterations: 20_000,
        },
        ..NewtonParams::default()
    };
    let r = BackwardEuler::new(cg).step(&mut model, &mut state, dt)?;
    assert!(r.converged && r.linear_iterations > 0);
    let d = max_distance(&state.x, &want.x);
    assert!(d <= 1e-9, "CG after a METIS factor: {d:e}");
    Ok(())
}

#[test]
fn metis_fills_less_than_amd_on_an_ij_grid_and_auto_follows_the_size() -> Result<(), Error> {
    // measured (docs/performance.md): 64^2 ij, 2.30 M against 2.87 M factor entries
    let cells = 64;
    let g = Grid::new([cells, cells], [1.0, 1.0]).diagonal(Diagonal::IJ);
    let mesh = g.build()?;
    let n = mesh.num_vertices();
    let mut fill = Vec::new();
    for ordering in [Ordering::Amd, Ordering::Metis, Ordering::Auto] {
        let pins = Pins::fixed(n, &[g.vertex(0, cells), g.vertex(cells, cells)])?;
        let mut model = hinge_model(&mesh, pins)?;
        let mut state = model.state(mesh.positions().to_vec())?;
        BackwardEuler::new(with(ordering)).step(&mut model, &mut state, 1.0 / 60.0)?;
        let info = model.factor_info().unwrap();
        assert_eq!(info.dim, 3 * (n - 2));
        assert_eq!(info.ordering, ordering.resolve(info.dim));
        fill.push(info.factor_entries);
    }
    assert!(
        (fill[1] as f64) < 0.9 * fill[0] as f64,
        "METIS {} against AMD {} factor entries",
        fill[1],
        fill[0]
    );
    let auto = Ordering::Auto.resolve(3 * (n - 2));
    assert_eq!(
        fill[2],
        if auto == Ordering::Metis {
            fill[1]
        } else {
            fill[0]
        }
    );
    Ok(())
}
