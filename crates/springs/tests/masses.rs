//! Lumped and uniform masses, checked against the areas of a grid counted by hand.

mod common;

use common::grid;
use drape_mesh::Diagonal;
use drape_springs::{Masses, SpringError};

#[test]
fn lumped_masses_sum_to_density_times_area() {
    for d in [Diagonal::IJ, Diagonal::Alternating, Diagonal::Crossed] {
        let (_, mesh, _) = grid([5, 3], [1.5, 0.6], d);
        let m = Masses::lumped(&mesh, 0.3).unwrap();
        let expected = 0.3 * 1.5 * 0.6;
        assert!(
            (m.total() - expected).abs() <= 1e-14 * expected,
            "{d:?}: {}",
            m.total()
        );
    }
}

#[test]
fn lumped_masses_on_an_ij_grid_follow_the_triangle_count_at_each_vertex() {
    // Cells a x b, triangles of area ab/2, each giving rho ab/6 to its corners. In the IJ pattern the
    // corner (0,0) touches 2 triangles, (nx,0) one, (nx,ny) two, (0,ny) one; an edge vertex 3 and an
    // interior vertex 6.
    let (a, b, rho) = (0.25, 0.2, 0.4);
    let (g, mesh, _) = grid([4, 3], [4.0 * a, 3.0 * b], Diagonal::IJ);
    let m = Masses::lumped(&mesh, rho).unwrap();
    let share = rho * a * b / 6.0;
    let cases = [
        ((0, 0), 2.0),
        ((4, 0), 1.0),
        ((4, 3), 2.0),
        ((0, 3), 1.0),
        ((2, 0), 3.0),
        ((0, 1), 3.0),
        ((2, 1), 6.0),
    ];
    for ((i, j), triangles) in cases {
        let got = m.as_slice()[g.vertex(i, j) as usize];
        let expected = triangles * share;
        assert!(
            (got - expected).abs() <= 1e-14 * expected,
            "vertex ({i},{j}): {got} vs {expected}"
        );
    }
}

#[test]
fn uniform_masses_are_constant() {
    let m = Masses::uniform(7, 0.05).unwrap();
    assert_eq!(m.len(), 7);
    assert!(m.as_slice().iter().all(|&x| x == 0.05));
}

#[test]
fn bad_masses_and_densities_are_rejected_naming_the_vertex() {
    let (_, mesh, _) = grid([2, 2], [1.0, 1.0], Diagonal::IJ);
    for density in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = Masses::lumped(&mesh, density).unwrap_err();
        assert!(matches!(err, SpringError::InvalidDensity { .. }), "{err:?}");
    }
    let err = Masses::new(vec![1.0, 2.0, 0.0, 1.0]).unwrap_err();
    assert_eq!(
        err,
        SpringError::InvalidMass {
            vertex: 2,
            mass: 0.0
        }
    );
    assert!(err.to_string().contains("vertex 2"), "{err}");
    let err = Masses::uniform(3, f64::NAN).unwrap_err();
    assert!(
        matches!(err, SpringError::InvalidMass { vertex: 0, .. }),
        "{err:?}"
    );
}
