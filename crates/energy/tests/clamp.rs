//! The clamped-edge term: zero at rest, plain AD of the generic kernel against the reduced form, the
//! hand-derived form and central differences, and the boundary condition it exists for: rotating the
//! boundary triangles about the clamped edge costs energy, the same rigid rotation of the whole sheet costs
//! the interior hinges nothing.
//!
//! (The drape-forces `Checkable` sweep of this term runs in crates/scene/tests, which depends on
//! drape-forces.) Randomness is seeded; tolerances are relative to the size of the compared quantity.

use drape_energy::{
    ClampedEdges, ElementEnergy, EnergyError, HandDerived, HingeBending, PlaneStress, ReducedEnergy,
};
use drape_mesh::{Grid, TriMesh};
use nalgebra::{Rotation3, SMatrix, SVector, Unit, Vector3};
use num_dual::{Dual2SVec64, hessian};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type Ad9 = Dual2SVec64<9>;

fn material() -> PlaneStress {
    PlaneStress::new("test", 1.0e6, 0.3, 1.0e-3).unwrap()
}

/// A 4 x 2 grid of 1 x 0.5, with the left edge (x = 0) selected.
fn plate() -> (TriMesh, Vec<u32>) {
    let mesh = Grid::new([4, 2], [1.0, 0.5]).build().unwrap();
    let left: Vec<u32> = (0..mesh.num_vertices() as u32)
        .filter(|&v| mesh.positions()[v as usize].x == 0.0)
        .collect();
    (mesh, left)
}

fn local(term: &ClampedEdges, e: usize, x: &[Vector3<f64>]) -> [Vector3<f64>; 3] {
    term.element_vertices(e).map(|v| x[v as usize])
}

fn total(term: &ClampedEdges, x: &[Vector3<f64>]) -> f64 {
    (0..term.num_elements())
        .map(|e| term.element_energy(e, &local(term, e, x)))
        .sum()
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let n: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    d / n.max(f64::MIN_POSITIVE)
}

#[test]
fn clamp_selects_the_boundary_edges_whose_two_ends_are_selected() {
    let (mesh, left) = plate();
    let term = ClampedEdges::new(&mesh, material(), &left).unwrap();
    // 3 vertices on the left edge: 2 boundary edges, each with its one triangle.
    assert_eq!(term.num_elements(), 2);
    for (e, &[p, q, w]) in term.elements().iter().enumerate() {
        let x = mesh.positions();
        assert_eq!(x[p as usize].x, 0.0);
        assert_eq!(x[q as usize].x, 0.0);
        assert!(x[w as usize].x > 0.0, "wing of element {e} is off the edge");
        // The ghost mirrors the wing through the edge line x = 0.
        let g = term.rest()[e].ghost;
        assert!((g.x + x[w as usize].x).abs() < 1e-15 && (g.y - x[w as usize].y).abs() < 1e-15);
    }
    // A single vertex selects no edge; a vertex that is not in the mesh is an error.
    assert_eq!(
        ClampedEdges::new(&mesh, material(), &[0])
            .unwrap()
            .num_elements(),
        0
    );
    let bad = ClampedEdges::new(&mesh, material(), &[0, 999]).unwrap_err();
    assert!(
        matches!(bad, EnergyError::InvalidRest { element: 1, .. }),
        "{bad}"
    );
}

#[test]
fn clamp_has_zero_energy_and_gradient_at_rest() {
    let (mesh, left) = plate();
    let term = ClampedEdges::new(&mesh, material(), &left).unwrap();
    for e in 0..term.num_elements() {
        let x = local(&term, e, mesh.positions());
        let (v, g) = term.hand_gradient(e, &x);
        assert!(v.abs() < 1e-30, "energy {v}");
        let gmax = g.iter().map(|g| g.norm()).fold(0.0, f64::max);
        assert!(gmax < 1e-12 * term.stiffness(), "gradient {gmax}");
        assert!(term.rest()[e].angle.abs() < 1e-14);
    }
}

#[test]
fn clamp_derivatives_agree_ad_reduced_hand_and_finite_differences() {
    let (mesh, left) = plate();
    let term = ClampedEdges::with_stiffness(&mesh, 0.7, &left).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for e in 0..term.num_elements() {
        for _ in 0..5 {
            let mut x = local(&term, e, mesh.positions());
            for p in &mut x {
                *p += Vector3::from_fn(|_, _| rng.random_range(-0.05..0.05));
            }
            let flat = SVector::<f64, 9>::from_fn(|i, _| x[i / 3][i % 3]);
            let (v, g, h) = hessian(
                |y: SVector<Ad9, 9>| {
                    let p =
                        std::array::from_fn(|k| Vector3::new(y[3 * k], y[3 * k + 1], y[3 * k + 2]));
                    term.element_energy(e, &p)
                },
                &flat,
            );
            // Hand-derived.
            let hand = term.hand_hessian(e, &x);
            let hg: Vec<f64> = hand
                .gradient
                .iter()
                .flat_map(|v| v.iter().copied())
                .collect();
            let hh =
                SMatrix::<f64, 9, 9>::from_fn(|i, j| hand.hessian[i / 3][j / 3][(i % 3, j % 3)]);
            assert!((hand.value - v).abs() <= 1e-12 * v.abs());
            assert!(rel(&hg, g.as_slice()) < 1e-10);
            assert!(rel(hh.as_slice(), h.as_slice()) < 1e-10);
            // Reduced map: chain rule J^T psi'' J + psi' Hess(theta).
            let map = term.reduced_map(e, &x);
            let theta = map.q[0];
            let d = theta - term.rest()[e].angle;
            let kw = term.stiffness() * term.rest()[e].weight;
            let jac = SVector::<f64, 9>::from_fn(|i, _| map.jacobian[0][i / 3][i % 3]);
            let ht = map.hessian.as_ref().unwrap();
            let hq = SMatrix::<f64, 9, 9>::from_fn(|i, j| ht[0][i / 3][j / 3][(i % 3, j % 3)]);
            let hr = jac * jac.transpose() * (2.0 * kw) + hq * (2.0 * kw * d);
            assert!(rel((jac * (2.0 * kw * d)).as_slice(), g.as_slice()) < 1e-10);
            assert!(rel(hr.as_slice(), h.as_slice()) < 1e-10);
            // Central differences of the f64 energy.
            let step = 1e-6;
            let fd: Vec<f64> = (0..9)
                .map(|i| {
                    let (mut a, mut b) = (x, x);
                    a[i / 3][i % 3] += step;
                    b[i / 3][i % 3] -= step;
                    (term.element_energy(e, &a) - term.element_energy(e, &b)) / (2.0 * step)
                })
                .collect();
            assert!(
                rel(&fd, g.as_slice()) < 1e-7,
                "fd {:e}",
                rel(&fd, g.as_slice())
            );
        }
    }
}

#[test]
fn rotating_the_boundary_triangles_about_the_clamped_edge_costs_energy_a_rigid_rotation_of_the_sheet_does_not()
 {
    let (mesh, left) = plate();
    let clamp = ClampedEdges::new(&mesh, material(), &left).unwrap();
    let hinge = HingeBending::new(&mesh, material()).unwrap();
    let k = clamp.stiffness();
    assert_eq!(k, HingeBending::plate_stiffness(&material()));
    let axis = Unit::new_normalize(Vector3::y());
    for angle in [1e-3, 0.1, 0.5] {
        // The whole sheet turned about the clamped edge line (x = 0, along y).
        let r = Rotation3::from_axis_angle(&axis, angle);
        let x: Vec<Vector3<f64>> = mesh.positions().iter().map(|p| r * p).collect();
        let hinge_energy: f64 = (0..hinge.num_elements())
            .map(|e| hinge.element_energy(e, &hinge.element_vertices(e).map(|v| x[v as usize])))
            .sum();
        assert!(
            hinge_energy.abs() < 1e-20 * k,
            "interior hinges feel a rigid rotation: {hinge_energy}"
        );
        // Each ghost hinge is folded by exactly `angle`: E = k angle^2 sum w.
        let expected: f64 = clamp
            .rest()
            .iter()
            .map(|r| k * r.weight * angle * angle)
            .sum();
        let got = total(&clamp, &x);
        assert!(
            (got - expected).abs() <= 1e-10 * expected,
            "angle {angle}: clamp energy {got}, expected {expected}"
        );
    }
}

#[test]
fn clamp_rejects_a_nonpositive_stiffness() {
    let (mesh, left) = plate();
    for k in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            ClampedEdges::with_stiffness(&mesh, k, &left),
            Err(EnergyError::InvalidParameter {
                parameter: "stiffness",
                ..
            })
        ));
    }
}
