//! The midedge face's fused chain rule (`MidedgeBending::fused_element_into`, what `SparseReducedAd`
//! calls) against the map path it replaces (`SparseReducedAd::map_element_into`: the sparse map, AD of
//! psi, the generic chain rule), face by face, on every kind of edge (interior, free, clamped,
//! symmetric), on flat and curved meshes, for the three formulations, at bent states with twisted
//! directors; and on configurations without energy.

use std::sync::Arc;

use drape_energy::{
    ElementDerivatives, ElementEnergy, MidedgeBending, MidedgeFormulation, PlaneStress,
};
use drape_forces::SparseReducedAd;
use drape_mesh::{Cylinder, Diagonal, Grid, TriMesh};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const FORMULATIONS: [MidedgeFormulation; 3] = [
    MidedgeFormulation::Tan,
    MidedgeFormulation::Sin,
    MidedgeFormulation::Angle,
];

fn material() -> PlaneStress {
    PlaneStress::new("test", 2.0e5, 0.3, 1.0e-3).unwrap()
}

/// A flat grid with its `x = 0` edges clamped and its `y = 0` edges on the symmetry plane `y = 0`
/// (the others free), and a curved panel with only interior and free edges.
fn terms(formulation: MidedgeFormulation) -> Vec<(&'static str, TriMesh, MidedgeBending)> {
    let grid = Grid::new([4, 3], [1.0, 0.7])
        .diagonal(Diagonal::Alternating)
        .build()
        .unwrap();
    let x = grid.positions();
    let boundary: Vec<u32> = (0..grid.edges().len())
        .filter(|&e| !grid.edges().is_interior(e))
        .map(|e| e as u32)
        .collect();
    let on = |e: u32, test: &dyn Fn(&Vector3<f64>) -> bool| {
        grid.edges().vertices()[e as usize]
            .iter()
            .all(|&v| test(&x[v as usize]))
    };
    let clamped: Vec<u32> = boundary
        .iter()
        .copied()
        .filter(|&e| on(e, &|p| p.x.abs() < 1e-12))
        .collect();
    let symmetric: Vec<(u32, Vector3<f64>)> = boundary
        .iter()
        .copied()
        .filter(|&e| on(e, &|p| p.y.abs() < 1e-12))
        .map(|e| (e, Vector3::y()))
        .collect();
    assert!(!clamped.is_empty() && !symmetric.is_empty());
    let supported =
        MidedgeBending::with_boundary_edges(&grid, material(), formulation, &clamped, &symmetric)
            .unwrap();
    let panel = Cylinder::panel(0.5, 1.0, 2.0, 6, 3).build().unwrap();
    let curved = MidedgeBending::new(&panel, material(), formulation).unwrap();
    vec![
        ("supported grid", grid, supported),
        ("cylinder panel", panel, curved),
    ]
}

/// Rest nodes moved out of shape by `amplitude` (m) and directors twisted by up to `twist` (rad);
/// clamped and symmetric directors stay at 0, as the integrator holds them.
fn bent(
    term: &MidedgeBending,
    mesh: &TriMesh,
    seed: u64,
    amplitude: f64,
    twist: f64,
) -> Vec<Vector3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut nodes = term.rest_nodes(mesh.positions());
    let held: Vec<usize> = term
        .clamped_edges()
        .iter()
        .chain(term.symmetric_edges())
        .map(|&e| term.director_node(e as usize) as usize)
        .collect();
    for (k, p) in nodes.iter_mut().enumerate() {
        if k < term.num_vertices() {
            *p += Vector3::from_fn(|_, _| amplitude * rng.random_range(-1.0..1.0));
        } else if !held.contains(&k) {
            p.x = twist * rng.random_range(-1.0..1.0);
        }
    }
    nodes
}

fn largest(d: &ElementDerivatives<9>) -> f64 {
    let g = d.gradient.iter().map(|v| v.amax()).fold(0.0, f64::max);
    let h = d
        .hessian
        .iter()
        .flatten()
        .map(|m| m.amax())
        .fold(0.0, f64::max);
    g.max(h)
}

#[test]
fn the_fused_face_is_the_map_path_on_every_kind_of_edge() {
    for formulation in FORMULATIONS {
        for (name, mesh, term) in terms(formulation) {
            let term = Arc::new(term);
            let ad = SparseReducedAd::<_, 9, 3>::new(Arc::clone(&term));
            for (seed, amplitude, twist) in [(1, 0.0, 0.0), (2, 0.02, 0.05), (3, 0.06, 0.3)] {
                let nodes = bent(&term, &mesh, seed, amplitude, twist);
                let mut compared = 0;
                for f in 0..term.num_elements() {
                    let x = term.element_vertices(f).map(|v| nodes[v as usize]);
                    let (mut fused, mut map) =
                        (ElementDerivatives::zero(), ElementDerivatives::zero());
                    // stale contents must not leak into the result
                    fused.hessian[2][7] = Matrix3::repeat(7.0);
                    ad.element_into(f, &x, &mut fused);
                    ad.map_element_into(f, &x, &mut map);
                    let what = format!("{name} {formulation:?} seed {seed} face {f}");
                    assert!(map.value.is_finite(), "{what}: a valid configuration");
                    assert!(
                        (fused.value - map.value).abs() <= 1e-14 * map.value.abs().max(1e-300),
                        "{what}: value {} vs {}",
                        fused.value,
                        map.value
                    );
                    let scale = largest(&map).max(1e-300);
                    for a in 0..9 {
                        let dg = (fused.gradient[a] - map.gradient[a]).amax();
                        assert!(
                            dg <= 1e-12 * scale,
                            "{what}: gradient node {a} off by {dg} of {scale}"
                        );
                        for b in 0..9 {
                            let dh = (fused.hessian[a][b] - map.hessian[a][b]).amax();
                            assert!(
                                dh <= 1e-12 * scale,
                                "{what}: Hessian block ({a}, {b}) off by {dh} of {scale}"
                            );
                        }
                    }
                    compared += 1;
                }
                assert_eq!(compared, term.num_elements());
            }
        }
    }
}

#[test]
fn a_face_without_energy_is_infinite_with_zero_derivatives_on_both_paths() {
    for formulation in FORMULATIONS {
        let (_, mesh, term) = terms(formulation).remove(0);
        let term = Arc::new(term);
        let ad = SparseReducedAd::<_, 9, 3>::new(Arc::clone(&term));
        let nodes = bent(&term, &mesh, 4, 0.02, 0.05);
        let f = 5;
        let mut x = term.element_vertices(f).map(|v| nodes[v as usize]);
        let mut cases = vec![("collapsed face", {
            let mut y = x;
            y[1] = y[0];
            y
        })];
        if formulation == MidedgeFormulation::Tan {
            // a director twisted past the tan bound (alpha >= 0.45 pi)
            x[6].x = 1.6;
            cases.push(("director past the tan bound", x));
        }
        let mut nan = x;
        nan[3].z = f64::NAN;
        cases.push(("NaN far vertex", nan));
        for (what, y) in cases {
            for (path, d) in [
                ("fused", {
                    let mut d = ElementDerivatives::zero();
                    d.gradient[0] = Vector3::repeat(3.0);
                    ad.element_into(f, &y, &mut d);
                    d
                }),
                ("map", {
                    let mut d = ElementDerivatives::zero();
                    ad.map_element_into(f, &y, &mut d);
                    d
                }),
            ] {
                assert_eq!(d.value, f64::INFINITY, "{formulation:?} {what} ({path})");
                assert_eq!(
                    largest(&d),
                    0.0,
                    "{formulation:?} {what} ({path}): zero derivatives"
                );
            }
        }
    }
}
