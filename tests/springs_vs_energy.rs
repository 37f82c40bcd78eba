//! The mass-spring baseline (drape-springs, its own formulas) and the spring energy through the energy
//! pipeline (drape-energy's `SpringEnergy` differentiated by drape-forces) are two independent
//! implementations of Hooke's law. They must give the same forces and the same force Jacobian: each checks
//! the other.

use std::sync::Arc;

use drape::nalgebra::DMatrix;
use drape::prelude::*;
use drape::springs::{BlockTriplets, FamilyParams, SpringParams, Springs};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 7 x 5 grid with all three spring families at distinct stiffnesses and no damping, perturbed at random.
fn baseline_and_state(diagonal: Diagonal, seed: u64) -> (TriMesh, Springs, Vec<Vector3<f64>>) {
    let grid = Grid::new([7, 5], [1.4, 1.0]).diagonal(diagonal);
    let mesh = grid.build().unwrap();
    let params = SpringParams {
        structural: FamilyParams::new(350.0, 0.0),
        shear: FamilyParams::new(120.0, 0.0),
        bend: FamilyParams::new(7.5, 0.0),
    };
    let quads = grid.quads();
    let springs = if diagonal == Diagonal::Crossed {
        Springs::from_mesh(&mesh, &params).unwrap()
    } else {
        Springs::from_quads(&mesh, &quads, &params).unwrap()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x = mesh
        .positions()
        .iter()
        .map(|p| p + Vector3::from_fn(|_, _| rng.random_range(-0.05..0.05)))
        .collect();
    (mesh, springs, x)
}

/// The same springs as a `SpringEnergy` term.
fn energy_of(springs: &Springs) -> SpringEnergy {
    let list = springs
        .as_slice()
        .iter()
        .map(|s| drape::energy::Spring {
            vertices: s.vertices,
            rest_length: s.rest_length,
            stiffness: s.stiffness,
        })
        .collect();
    SpringEnergy::new(springs.num_vertices(), list).unwrap()
}

fn relative(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

#[test]
fn hooke_forces_and_jacobian_agree_with_the_spring_energy_through_ad() {
    for (k, diagonal) in [
        Diagonal::IJ,
        Diagonal::JI,
        Diagonal::Alternating,
        Diagonal::Crossed,
    ]
    .into_iter()
    .enumerate()
    {
        let (mesh, springs, x) = baseline_and_state(diagonal, 11 + k as u64);
        let n = mesh.num_vertices();
        let term = Arc::new(energy_of(&springs));
        for method in [Method::Ad, Method::Hand] {
            let adapter: Box<dyn Energy> = match method {
                Method::Ad => Box::new(Ad::new(Arc::clone(&term))),
                _ => Box::new(Hand::new(Arc::clone(&term))),
            };
            let mut potential = Potential::new(n, vec![adapter]).unwrap();
            let eval = potential.gradient_hessian(&x, Projection::None).unwrap();
            let (energy, gradient, hessian) =
                (eval.energy, eval.gradient.to_vec(), eval.hessian.to_dense());

            // Forces: baseline f = -grad E.
            let mut f = vec![Vector3::zeros(); n];
            springs.add_elastic_forces(&x, &mut f).unwrap();
            let f = DMatrix::from_iterator(3 * n, 1, f.iter().flat_map(|v| v.iter().copied()));
            let minus_g = -DMatrix::from_column_slice(3 * n, 1, &gradient);
            let ef = relative(&f, &minus_g);
            assert!(
                ef <= 1e-12,
                "{diagonal:?} {method}: forces differ by {ef:e}"
            );

            // Jacobian: baseline df/dx = -Hessian.
            let mut dfdx = BlockTriplets::new(n);
            springs.add_elastic_jacobian(&x, &mut dfdx).unwrap();
            let ej = relative(&dfdx.to_dense(), &(-&hessian));
            assert!(
                ej <= 1e-12,
                "{diagonal:?} {method}: Jacobians differ by {ej:e}"
            );

            // Energy: the baseline's potential.
            let e0 = springs.potential(&x).unwrap();
            assert!(
                (energy - e0).abs() <= 1e-12 * e0,
                "{diagonal:?} {method}: {energy} vs {e0}"
            );
        }
    }
}

/// The comparison has teeth: one spring with a 1% different stiffness is seen.
#[test]
fn the_comparison_detects_a_one_percent_stiffness_change() {
    let (mesh, springs, x) = baseline_and_state(Diagonal::IJ, 3);
    let n = mesh.num_vertices();
    let mut list = energy_of(&springs).springs().to_vec();
    list[17].stiffness *= 1.01;
    let term = Arc::new(SpringEnergy::new(n, list).unwrap());
    let mut potential = Potential::new(n, vec![Box::new(Ad::new(term))]).unwrap();
    let (_, gradient) = potential.gradient(&x).unwrap();
    let mut f = vec![Vector3::zeros(); n];
    springs.add_elastic_forces(&x, &mut f).unwrap();
    let f = DMatrix::from_iterator(3 * n, 1, f.iter().flat_map(|v| v.iter().copied()));
    let minus_g = -DMatrix::from_column_slice(3 * n, 1, gradient);
    assert!(relative(&f, &minus_g) > 1e-6);
}
