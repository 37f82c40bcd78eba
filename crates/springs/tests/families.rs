//! The three spring families on grids: counts derived by counting edges by hand, the corners each shear
//! spring joins, the hinges the bend springs sit on, rest lengths and the quad list's validation.

mod common;

use std::collections::BTreeSet;

use common::{grid, params};
use drape_mesh::{Diagonal, Grid};
use drape_springs::{Family, SpringError, Springs};

const PATTERNS: [Diagonal; 4] = [
    Diagonal::IJ,
    Diagonal::JI,
    Diagonal::Alternating,
    Diagonal::Crossed,
];
const SIZES: [[usize; 2]; 4] = [[1, 1], [3, 2], [2, 5], [6, 6]];

/// Interior edges of an `nx x ny` grid, counted by kind: horizontal edges off the bottom and top rows,
/// vertical edges off the left and right columns, and the cell diagonals (one per cell) or spokes
/// (four per cell, to the centre vertex), which are all interior.
fn interior_edges(nx: usize, ny: usize, d: Diagonal) -> usize {
    let cut = if d == Diagonal::Crossed {
        4 * nx * ny
    } else {
        nx * ny
    };
    nx * (ny - 1) + (nx - 1) * ny + cut
}

/// All edges: `nx (ny + 1)` horizontal, `(nx + 1) ny` vertical, plus the diagonals or spokes.
fn all_edges(nx: usize, ny: usize, d: Diagonal) -> usize {
    let cut = if d == Diagonal::Crossed {
        4 * nx * ny
    } else {
        nx * ny
    };
    nx * (ny + 1) + (nx + 1) * ny + cut
}

fn pair(v: [u32; 2]) -> [u32; 2] {
    [v[0].min(v[1]), v[0].max(v[1])]
}

#[test]
fn family_counts_from_quads_match_the_edge_count_by_hand() {
    for d in PATTERNS {
        for [nx, ny] in SIZES {
            let (_, mesh, quads) = grid([nx, ny], [1.0, 1.0], d);
            let s = Springs::from_quads(&mesh, &quads, &params()).unwrap();
            // One shear spring per cell, except the crossed cells, which have no diagonal edge.
            let shear = if d == Diagonal::Crossed { 0 } else { nx * ny };
            let label = format!("{d:?} {nx}x{ny}");
            assert_eq!(s.count(Family::Structural), all_edges(nx, ny, d), "{label}");
            assert_eq!(s.count(Family::Shear), shear, "{label}");
            assert_eq!(
                s.count(Family::Bend),
                interior_edges(nx, ny, d) - shear,
                "{label}"
            );
            assert_eq!(
                s.len(),
                all_edges(nx, ny, d) + interior_edges(nx, ny, d),
                "{label}"
            );
        }
    }
}

#[test]
fn family_counts_from_the_mesh_alone_have_no_shear() {
    for d in PATTERNS {
        for [nx, ny] in SIZES {
            let (_, mesh, _) = grid([nx, ny], [1.0, 1.0], d);
            let s = Springs::from_mesh(&mesh, &params()).unwrap();
            let label = format!("{d:?} {nx}x{ny}");
            assert_eq!(s.count(Family::Structural), all_edges(nx, ny, d), "{label}");
            assert_eq!(s.count(Family::Shear), 0, "{label}");
            assert_eq!(s.count(Family::Bend), interior_edges(nx, ny, d), "{label}");
        }
    }
}

/// The cell diagonal a pattern's triangulation lacks, for cell `(i, j)` (see `Diagonal`).
fn missing_diagonal(g: &Grid, i: usize, j: usize) -> [u32; 2] {
    let ij = match g.diagonal {
        Diagonal::IJ => true,
        Diagonal::JI => false,
        Diagonal::Alternating => (i + j) % 2 == 0,
        Diagonal::Crossed => unreachable!(),
    };
    if ij {
        // The mesh has v(i,j)-v(i+1,j+1); the shear spring is the other diagonal.
        pair([g.vertex(i + 1, j), g.vertex(i, j + 1)])
    } else {
        pair([g.vertex(i, j), g.vertex(i + 1, j + 1)])
    }
}

#[test]
fn shear_springs_join_the_corners_the_triangulation_does_not() {
    for d in [Diagonal::IJ, Diagonal::JI, Diagonal::Alternating] {
        let (g, mesh, quads) = grid([4, 3], [1.0, 1.0], d);
        let s = Springs::from_quads(&mesh, &quads, &params()).unwrap();
        let shear: Vec<[u32; 2]> = s
            .of_family(Family::Shear)
            .map(|s| pair(s.vertices))
            .collect();
        // Quad order is cell order c = j nx + i.
        let expected: Vec<[u32; 2]> = (0..3)
            .flat_map(|j| (0..4).map(move |i| (i, j)))
            .map(|(i, j)| missing_diagonal(&g, i, j))
            .collect();
        assert_eq!(shear, expected, "{d:?}");
        let edges: BTreeSet<[u32; 2]> = mesh.edges().vertices().iter().copied().collect();
        assert!(
            shear.iter().all(|p| !edges.contains(p)),
            "{d:?}: a shear spring doubles an edge"
        );
    }
}

#[test]
fn bend_and_shear_springs_are_the_hinge_wing_pairs() {
    for d in PATTERNS {
        let (_, mesh, quads) = grid([4, 3], [1.0, 1.0], d);
        let s = Springs::from_quads(&mesh, &quads, &params()).unwrap();
        let mut wings: Vec<[u32; 2]> = mesh
            .hinges()
            .as_slice()
            .iter()
            .map(|h| pair([h.vertices[2], h.vertices[3]]))
            .collect();
        let mut springs: Vec<[u32; 2]> = s
            .as_slice()
            .iter()
            .filter(|s| s.family != Family::Structural)
            .map(|s| pair(s.vertices))
            .collect();
        wings.sort_unstable();
        springs.sort_unstable();
        assert_eq!(springs, wings, "{d:?}");
        // No bend spring sits on a cell diagonal's hinge: bend and shear pairs are disjoint.
        let shear: BTreeSet<_> = s
            .of_family(Family::Shear)
            .map(|s| pair(s.vertices))
            .collect();
        assert!(
            s.of_family(Family::Bend)
                .all(|b| !shear.contains(&pair(b.vertices))),
            "{d:?}"
        );
    }
}

#[test]
fn rest_lengths_are_the_grid_distances() {
    // Cells a x b = 0.25 x 0.1. Structural: a, b or the diagonal; shear: the diagonal; bend across a
    // horizontal edge spans one cell across and two up (a, 2b), across a vertical edge (2a, b).
    let (a, b) = (0.25f64, 0.1f64);
    let (_, mesh, quads) = grid([4, 3], [4.0 * a, 3.0 * b], Diagonal::IJ);
    let s = Springs::from_quads(&mesh, &quads, &params()).unwrap();
    let diag = a.hypot(b);
    let close = |l: f64, set: &[f64]| set.iter().any(|r| (l - r).abs() <= 1e-14);
    for sp in s.as_slice() {
        let allowed: &[f64] = match sp.family {
            Family::Structural => &[a, b, diag],
            Family::Shear => &[diag],
            Family::Bend => &[a.hypot(2.0 * b), (2.0 * a).hypot(b)],
        };
        assert!(
            close(sp.rest_length, allowed),
            "{:?}: L = {}",
            sp,
            sp.rest_length
        );
        let p = params().family(sp.family);
        assert_eq!(
            (sp.stiffness, sp.damping),
            (p.stiffness, p.damping),
            "{sp:?}"
        );
    }
}

#[test]
fn a_quad_list_of_another_grid_is_rejected_naming_the_side() {
    let (_, mesh, _) = grid([3, 2], [1.0, 1.0], Diagonal::IJ);
    let other = Grid::new([2, 3], [1.0, 1.0]).quads();
    let err = Springs::from_quads(&mesh, &other, &params()).unwrap_err();
    // Quad 0 of the 2x3 grid is [0, 1, 4, 3]; in the 3x2 mesh, 1-4 is no edge (row width 4).
    assert_eq!(
        err,
        SpringError::QuadSideNotAnEdge {
            quad: 0,
            corners: [0, 1, 4, 3],
            side: [1, 4]
        }
    );
    assert!(err.to_string().contains("quad 0"), "{err}");
}

#[test]
fn a_cell_listed_twice_is_rejected() {
    let (_, mesh, mut quads) = grid([3, 2], [1.0, 1.0], Diagonal::JI);
    quads.push(quads[4]);
    let err = Springs::from_quads(&mesh, &quads, &params()).unwrap_err();
    assert!(
        matches!(
            err,
            SpringError::DuplicateQuad {
                first: 4,
                second: 6,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn quads_with_bad_corners_are_rejected() {
    let (_, mesh, _) = grid([2, 2], [1.0, 1.0], Diagonal::IJ);
    let n = mesh.num_vertices();
    let err = Springs::from_quads(&mesh, &[[0, 1, 4, 99]], &params()).unwrap_err();
    assert_eq!(
        err,
        SpringError::QuadVertexOutOfRange {
            quad: 0,
            vertex: 99,
            vertices: n
        }
    );
    let err = Springs::from_quads(&mesh, &[[0, 1, 4, 1]], &params()).unwrap_err();
    assert_eq!(
        err,
        SpringError::QuadRepeatedVertex {
            quad: 0,
            corners: [0, 1, 4, 1]
        }
    );
}

#[test]
fn crossed_cells_get_no_shear_spring_even_with_quads() {
    let (_, mesh, quads) = grid([3, 3], [1.0, 1.0], Diagonal::Crossed);
    let with = Springs::from_quads(&mesh, &quads, &params()).unwrap();
    let without = Springs::from_mesh(&mesh, &params()).unwrap();
    assert_eq!(with, without);
}
