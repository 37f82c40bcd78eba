//! A model holds exactly the terms it declares, and the mesh builds only the topology those terms ask for.

use std::sync::Arc;

use drape::prelude::*;

#[test]
fn a_membrane_only_model_builds_no_hinges() {
    let mesh = Grid::new([6, 6], [1.0, 1.0]).build().unwrap();
    let cloth = PlaneStress::new("stvk", 1e4, 0.3, 1e-3).unwrap();
    let membrane = Arc::new(StvkMembrane::new(&mesh, cloth, RestFrame::Flattened).unwrap());
    let mut potential = Potential::new(
        mesh.num_vertices(),
        vec![Box::new(ReducedAd::<_, 3, 6>::new(membrane))],
    )
    .unwrap();
    potential
        .gradient_hessian(mesh.positions(), Projection::None)
        .unwrap();
    let built = mesh.built_topology();
    assert!(
        !built.hinges && !built.one_ring && !built.boundary,
        "{built:?}"
    );
}

#[test]
fn adding_bending_builds_hinges_and_couples_hinge_wings_in_the_pattern() {
    let mesh = Grid::new([6, 6], [1.0, 1.0]).build().unwrap();
    let cloth = PlaneStress::new("stvk", 1e4, 0.3, 1e-3).unwrap();
    let membrane = Arc::new(StvkMembrane::new(&mesh, cloth, RestFrame::Flattened).unwrap());
    let only_membrane = Potential::new(
        mesh.num_vertices(),
        vec![Box::new(ReducedAd::<_, 3, 6>::new(Arc::clone(&membrane)))],
    )
    .unwrap();
    assert!(!mesh.built_topology().hinges);
    let bending = Arc::new(HingeBending::new(&mesh, cloth).unwrap());
    assert!(mesh.built_topology().hinges);
    let both = Potential::new(
        mesh.num_vertices(),
        vec![
            Box::new(ReducedAd::<_, 3, 6>::new(membrane)),
            Box::new(ReducedAd::<_, 4, 1>::new(bending)),
        ],
    )
    .unwrap();
    // Each hinge couples its two wing vertices, which no triangle does: one extra block per hinge.
    let extra = both.pattern().num_blocks() - only_membrane.pattern().num_blocks();
    assert_eq!(extra, mesh.hinges().len());
}
