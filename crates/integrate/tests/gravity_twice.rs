//! Gravity is applied once: a model with both `Model::with_gravity` and a `Gravity` term in its potential
//! is refused by name, whatever the order of construction; each alone is the same load, and a `Gravity`
//! term's energy is reported as external, never as elastic.

mod common;

use std::sync::Arc;

use common::*;
use drape_energy::{Gravity, RestFrame, StvkMembrane, lumped_masses};
use drape_forces::{Energy, Hand, Potential, ReducedAd};
use drape_integrate::{
    BackwardEuler, IntegrateError, Integrator, Model, State, StaticParams, SymplecticEuler,
    solve_static,
};
use drape_mesh::{Plane, TriMesh};
use nalgebra::Vector3;

const G: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

/// A soft cloth; `term` adds gravity as a term of the potential, `model_g` as the model's own load.
fn cloth(term: bool, model_g: Option<Vector3<f64>>) -> Result<(TriMesh, Model), Error> {
    let (_, mesh) = grid(4, 0.5, Plane::XY);
    let soft = drape_energy::PlaneStress::new("soft", 1.0e2, 0.3, 1.0e-3)?;
    let masses = lumped_masses(&mesh, 0.2)?;
    let mut terms: Vec<Box<dyn Energy>> = vec![Box::new(ReducedAd::new(Arc::new(
        StvkMembrane::new(&mesh, soft, RestFrame::Flattened)?,
    )))];
    if term {
        terms.push(Box::new(Hand::new(Arc::new(Gravity::new(
            masses.clone(),
            G,
        )?))));
    }
    let mut model = Model::new(masses, Potential::new(mesh.num_vertices(), terms)?)?;
    if let Some(g) = model_g {
        model = model.with_gravity(g);
    }
    Ok((mesh, model))
}

#[test]
fn gravity_as_a_term_and_as_the_models_load_is_refused_by_every_integrator_and_the_static_solve()
-> Result<(), Error> {
    let (mesh, mut model) = cloth(true, Some(G))?;
    assert_eq!(model.gravity_term(), Some((1, "gravity")));
    let integrators: [Box<dyn Integrator>; 2] = [
        Box::new(BackwardEuler::default()),
        Box::new(SymplecticEuler),
    ];
    for mut integrator in integrators {
        let mut state = State::at_rest(&mesh);
        let before = state.clone();
        let err = integrator.step(&mut model, &mut state, 1e-3).unwrap_err();
        assert_eq!(
            err,
            IntegrateError::GravityTwice {
                term: 1,
                g: [0.0, 0.0, -9.81]
            }
        );
        assert_eq!(
            state,
            before,
            "{}: the state is untouched",
            integrator.name()
        );
        let text = err.to_string();
        assert!(text.contains("twice") && text.contains("term 1"), "{text}");
        assert!(
            text.contains("remove the Gravity term") && text.contains("with_gravity"),
            "{text}"
        );
    }
    let mut state = State::at_rest(&mesh);
    let err = solve_static(&mut model, &mut state, &StaticParams::default()).unwrap_err();
    assert!(
        matches!(err, IntegrateError::GravityTwice { term: 1, .. }),
        "{err}"
    );
    Ok(())
}

#[test]
fn either_way_alone_is_the_same_load() -> Result<(), Error> {
    let mut finals = Vec::new();
    for (term, model_g) in [(true, None), (false, Some(G))] {
        let (mesh, mut model) = cloth(term, model_g)?;
        let mut state = State::at_rest(&mesh);
        let mut be = BackwardEuler::default();
        for _ in 0..3 {
            assert!(be.step(&mut model, &mut state, 1e-2)?.converged);
        }
        finals.push(state);
    }
    // The same weight, the same motion (the term's gradient -m g is the model's load; to round-off).
    let d = max_distance(&finals[0].x, &finals[1].x);
    let fall = 0.5 * 9.81 * 0.03 * 0.03; // about how far the cloth fell in 3 steps of 10 ms
    assert!(
        finals[0].x[0].z < -0.5 * fall,
        "it fell: {:?}",
        finals[0].x[0]
    );
    assert!(d <= 1e-9 * fall, "{d:e}");
    Ok(())
}

#[test]
fn a_gravity_terms_energy_is_external_not_elastic() -> Result<(), Error> {
    let (mesh, mut with_term) = cloth(true, None)?;
    let (_, mut with_load) = cloth(false, Some(G))?;
    let mut state = State::at_rest(&mesh);
    state.x.iter_mut().for_each(|x| x.z -= 0.25); // lowered rigidly: no strain, weight did work
    let a = with_term.energies(&state)?;
    let b = with_load.energies(&state)?;
    let scale: f64 = with_term.masses().iter().sum::<f64>() * 9.81 * 0.25;
    assert!(
        a.elastic.abs() <= 1e-15 * scale,
        "only the membrane is elastic, at rest: {a:?}"
    );
    assert_eq!(a.terms.len(), 2);
    assert_eq!(a.external, a.terms[1].energy);
    let weight: f64 = with_term.masses().iter().sum::<f64>() * 9.81;
    assert!(
        (a.external + weight * 0.25).abs() <= 1e-12 * weight,
        "{a:?}"
    );
    // The model's own gravity is reported as gravity; the totals agree.
    assert_eq!(b.external, 0.0);
    assert_eq!(b.elastic, a.elastic);
    assert!((a.external - b.gravity).abs() <= 1e-12 * weight);
    assert!((a.total - b.total).abs() <= 1e-12 * weight);
    Ok(())
}

#[test]
fn a_gravity_term_with_zero_model_gravity_is_not_refused() -> Result<(), Error> {
    let (mesh, mut model) = cloth(true, Some(Vector3::zeros()))?;
    let mut state = State::at_rest(&mesh);
    assert!(
        BackwardEuler::default()
            .step(&mut model, &mut state, 1e-2)?
            .converged
    );
    Ok(())
}
