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

#[test]
fn only_midedge_bending_adds_edge_unknowns_and_they_couple_only_their_two_faces() {
    let mesh = Grid::new([5, 4], [1.0, 0.8]).build().unwrap();
    let plate = PlaneStress::new("midedge-bending", 1e6, 0.3, 1e-2).unwrap();
    let (n, edges) = (mesh.num_vertices(), mesh.edges().len());
    let hinge = Arc::new(HingeBending::new(&mesh, plate).unwrap());
    let cloth = Potential::new(n, vec![Box::new(ReducedAd::<_, 4, 1>::new(hinge))]).unwrap();
    assert_eq!(
        cloth.num_vertices(),
        n,
        "a hinge model has vertex unknowns only"
    );

    let shell = Arc::new(MidedgeBending::new(&mesh, plate, MidedgeFormulation::Tan).unwrap());
    assert_eq!(shell.num_nodes(), n + edges);
    let potential = Potential::new(
        shell.num_nodes(),
        vec![Box::new(ReducedAd::<_, 9, 7>::new(Arc::clone(&shell)))],
    )
    .unwrap();
    // The one-ring of a director node is its edge's faces: its block column couples exactly the nodes
    // of those faces' stencils.
    let pattern = potential.pattern();
    for e in [0, edges / 2, edges - 1] {
        let d = shell.director_node(e) as usize;
        let faces: Vec<u32> = mesh.edges().faces()[e]
            .iter()
            .copied()
            .filter(|&f| f != drape::mesh::NO_FACE)
            .collect();
        let mut expected: Vec<u32> = faces
            .iter()
            .flat_map(|&f| shell.element_vertices(f as usize))
            .collect();
        expected.sort_unstable();
        expected.dedup();
        let mut coupled: Vec<u32> = (0..shell.num_nodes())
            .filter(|&j| {
                pattern
                    .block_offset(d.min(j) as u32, d.max(j) as u32)
                    .is_some()
            })
            .map(|j| j as u32)
            .collect();
        coupled.sort_unstable();
        assert_eq!(coupled, expected, "director of edge {e} (faces {faces:?})");
    }
}
