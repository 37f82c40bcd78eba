//! Builders shared by the integration tests: cloth potentials on grids, and comparisons.
#![allow(dead_code)]

use std::sync::Arc;

use drape_energy::{
    HingeBending, MidedgeBending, MidedgeFormulation, NeoHookeanMembrane, PlaneStress, RestFrame,
    Spring, SpringEnergy, StvkMembrane, lumped_masses,
};
use drape_forces::{Energy, Hand, Potential, ReducedAd, SparseReducedAd};
use drape_integrate::{Components, Model, NewtonParams, Pin, Pins, SolverKind, State};
use drape_mesh::{Grid, TriMesh};
use nalgebra::Vector3;

pub type Error = Box<dyn std::error::Error>;

/// A cotton-like sheet: E = 1e5 Pa... (membrane stiffness E h = 100 N/m), nu = 0.3, h = 1 mm.
pub fn cloth() -> PlaneStress {
    PlaneStress::new("cloth", 1.0e5, 0.3, 1.0e-3).expect("valid material")
}

/// StVK membrane + hinge bending, reduced AD, on `mesh` at its rest shape.
pub fn stvk_hinge(mesh: &TriMesh, material: PlaneStress) -> Result<Potential, Error> {
    let terms: Vec<Box<dyn Energy>> = vec![
        Box::new(ReducedAd::new(Arc::new(StvkMembrane::new(
            mesh,
            material,
            RestFrame::Flattened,
        )?))),
        Box::new(ReducedAd::new(Arc::new(HingeBending::new(mesh, material)?))),
    ];
    Ok(Potential::new(mesh.num_vertices(), terms)?)
}

/// StVK membrane alone.
pub fn stvk(mesh: &TriMesh, material: PlaneStress) -> Result<Potential, Error> {
    let terms: Vec<Box<dyn Energy>> = vec![Box::new(ReducedAd::new(Arc::new(StvkMembrane::new(
        mesh,
        material,
        RestFrame::Flattened,
    )?)))];
    Ok(Potential::new(mesh.num_vertices(), terms)?)
}

/// Neo-Hookean membrane alone (a barrier: +inf for a collapsed triangle).
pub fn neo_hookean(mesh: &TriMesh, material: PlaneStress) -> Result<Potential, Error> {
    let terms: Vec<Box<dyn Energy>> = vec![Box::new(ReducedAd::new(Arc::new(
        NeoHookeanMembrane::new(mesh, material, RestFrame::Flattened)?,
    )))];
    Ok(Potential::new(mesh.num_vertices(), terms)?)
}

/// The springs of drape-springs' `Springs::from_quads` as a drape-energy `SpringEnergy` (hand-derived).
pub fn spring_potential(
    mesh: &TriMesh,
    springs: &drape_springs::Springs,
) -> Result<Potential, Error> {
    let list: Vec<Spring> = springs
        .as_slice()
        .iter()
        .map(|s| Spring {
            vertices: s.vertices,
            rest_length: s.rest_length,
            stiffness: s.stiffness,
        })
        .collect();
    let terms: Vec<Box<dyn Energy>> = vec![Box::new(Hand::new(Arc::new(SpringEnergy::new(
        mesh.num_vertices(),
        list,
    )?)))];
    Ok(Potential::new(mesh.num_vertices(), terms)?)
}

/// A square grid of `cells x cells` over `size` m in the given plane.
pub fn grid(cells: usize, size: f64, plane: drape_mesh::Plane) -> (Grid, TriMesh) {
    let g = Grid::new([cells, cells], [size, size]).plane(plane);
    let mesh = g.build().expect("valid grid");
    (g, mesh)
}

/// `max_i |a_i - b_i|`.
pub fn max_distance(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

/// The total energy of a state (kinetic + elastic + gravity).
pub fn total_energy(model: &mut Model, state: &drape_integrate::State) -> f64 {
    model.energies(state).expect("energies evaluate").total
}

/// StVK + hinge cloth (density 0.2 kg/m^2) under gravity and drag, held by `pins`.
pub fn hinge_model(mesh: &TriMesh, pins: Pins) -> Result<Model, Error> {
    Ok(
        Model::new(lumped_masses(mesh, 0.2)?, stvk_hinge(mesh, cloth())?)?
            .with_gravity(Vector3::new(0.0, 0.0, -9.81))
            .with_drag(0.01)?
            .with_pins(pins)?,
    )
}

/// StVK + midedge-director shell (tan), as [`hinge_model`]: vertex and director unknowns.
pub fn midedge_model(mesh: &TriMesh, pins: Pins) -> Result<Model, Error> {
    let midedge = Arc::new(MidedgeBending::new(mesh, cloth(), MidedgeFormulation::Tan)?);
    let nodes = midedge.num_nodes();
    let terms: Vec<Box<dyn Energy>> = vec![
        Box::new(ReducedAd::new(Arc::new(StvkMembrane::new(
            mesh,
            cloth(),
            RestFrame::Flattened,
        )?))),
        Box::new(SparseReducedAd::<_, 9, 3>::new(midedge)),
    ];
    Ok(
        Model::new(lumped_masses(mesh, 0.2)?, Potential::new(nodes, terms)?)?
            .with_gravity(Vector3::new(0.0, 0.0, -9.81))
            .with_drag(0.01)?
            .with_pins(pins)?,
    )
}

/// Two pinned corners and a third vertex held in z only (a partial node: 2 free DOFs).
pub fn corner_pins(g: &Grid, n: usize, cells: usize) -> Result<Pins, Error> {
    Ok(Pins::new(
        n,
        vec![
            Pin::fixed(g.vertex(0, cells)),
            Pin::fixed(g.vertex(cells, cells)),
            Pin {
                vertex: g.vertex(cells / 2, cells),
                components: Components::new(false, false, true).expect("z"),
                motion: drape_integrate::Motion::Fixed,
            },
        ],
    )?)
}

/// Newton's defaults with `solver`.
pub fn newton(solver: SolverKind) -> NewtonParams {
    NewtonParams {
        solver,
        ..NewtonParams::default()
    }
}

/// Panics unless the two solvers' answers `a` and `b` are within `tolerance` of how far the cloth
/// moved from `rest` (and it moved).
pub fn assert_same(a: &State, b: &State, rest: &TriMesh, tolerance: f64, what: &str) {
    let moved = max_distance(&a.x[..rest.num_vertices()], rest.positions());
    assert!(moved > 1e-3, "{what}: the cloth moved ({moved})");
    let d = max_distance(&a.x, &b.x);
    assert!(
        d <= tolerance * moved,
        "{what}: the two solvers differ by {d:e} (moved {moved:e})"
    );
}
