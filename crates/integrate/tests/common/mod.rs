//! Builders shared by the integration tests: cloth potentials on grids, and comparisons.
#![allow(dead_code)]

use std::sync::Arc;

use drape_energy::{
    HingeBending, NeoHookeanMembrane, PlaneStress, RestFrame, Spring, SpringEnergy, StvkMembrane,
};
use drape_forces::{Energy, Hand, Potential, ReducedAd};
use drape_integrate::Model;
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
