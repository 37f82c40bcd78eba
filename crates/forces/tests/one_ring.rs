//! The one-ring finite-difference gradient: the same numbers as a global finite difference, at a cost per
//! vertex that does not grow with the mesh.

mod common;

use std::sync::Arc;

use common::*;
use drape_energy::ElementEnergy;
use drape_forces::{Energy, OneRingFd, Stencil, SupportedStencil};
use nalgebra::Vector3;

/// The textbook global difference: perturb one coordinate, re-evaluate every element of the term, sum the
/// element differences. O(n^2) over the whole gradient; test only.
fn global_fd<E: ElementEnergy<N>, const N: usize>(
    term: &E,
    x: &[Vector3<f64>],
    steps: &[f64],
) -> Vec<f64> {
    let mut g = vec![0.0; 3 * x.len()];
    for v in 0..x.len() {
        for k in 0..3 {
            let h = steps[v];
            let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
            xp[v][k] += h;
            xm[v][k] -= h;
            let mut diff = 0.0;
            for e in 0..term.num_elements() {
                let verts = term.element_vertices(e);
                let ep = term.element_energy(e, &verts.map(|u| xp[u as usize]));
                let em = term.element_energy(e, &verts.map(|u| xm[u as usize]));
                diff += ep - em;
            }
            g[3 * v + k] = diff / (xp[v][k] - xm[v][k]);
        }
    }
    g
}

fn one_ring_equals_global<E: ElementEnergy<N> + 'static, const N: usize>(
    term: Arc<E>,
    rest: &[Vector3<f64>],
    x: &[Vector3<f64>],
) where
    Stencil<N>: SupportedStencil<N>,
{
    let fd = OneRingFd::new(Arc::clone(&term), rest).unwrap();
    let steps: Vec<f64> = (0..x.len())
        .map(|v| drape_forces::GRADIENT_STEP * fd.vertex_scale(v))
        .collect();
    let mut local = vec![0.0; 3 * x.len()];
    fd.add_gradient(x, &mut local).unwrap();
    let global = global_fd(&*term, x, &steps);
    let err = rel(&local, &global);
    println!("{}: one-ring vs global FD {err:.2e}", term.name());
    assert!(err <= 1e-12, "{}: {err:.2e}", term.name());
}

#[test]
fn one_ring_fd_equals_global_fd_on_a_small_mesh() {
    let mesh = grid(4);
    let x = deformed(&mesh, 11);
    let rest = mesh.positions();
    one_ring_equals_global(Arc::new(EdgeSpring::new(&mesh, 3.0)), rest, &x);
    one_ring_equals_global(Arc::new(TriangleStvk::new(&mesh, 2.0, 1.5)), rest, &x);
    one_ring_equals_global(Arc::new(DihedralHinge::new(&mesh, rest, 0.7)), rest, &x);
    one_ring_equals_global(Arc::new(VertexGravity::new(&mesh, 0.2)), rest, &x);
}

/// Evaluations of the whole one-ring gradient: one per element for the energy, then two per incident
/// element per coordinate per vertex, i.e. exactly `(6 N + 1)` per element, and per vertex a bounded
/// number that is the same on a 4 x 4 and a 64 x 64 grid (up to the share of boundary vertices).
fn evaluations_per_vertex<E: ElementEnergy<N> + 'static, const N: usize>(
    make: impl Fn(&drape_mesh::TriMesh) -> E,
) where
    Stencil<N>: SupportedStencil<N>,
{
    let mut per_vertex = Vec::new();
    let mut bounds = Vec::new();
    for n in [4, 64] {
        let mesh = grid(n);
        let x = deformed(&mesh, 12);
        let term = Arc::new(make(&mesh));
        let fd = OneRingFd::new(Arc::clone(&term), mesh.positions()).unwrap();
        let mut g = vec![0.0; 3 * x.len()];
        fd.reset_evaluations();
        fd.add_gradient(&x, &mut g).unwrap();
        let count = fd.evaluations();
        assert_eq!(
            count,
            ((6 * N + 1) * term.num_elements()) as u64,
            "{} on {n}^2",
            term.name()
        );
        let max_degree = (0..x.len())
            .map(|v| fd.vertex_elements(v).len())
            .max()
            .unwrap();
        per_vertex.push(count as f64 / x.len() as f64);
        // N n_e = sum_v deg(v) <= n max_degree, so per vertex <= (6 + 1/N) max_degree.
        bounds.push((6.0 + 1.0 / N as f64) * max_degree as f64);
    }
    println!(
        "{}: evaluations per vertex 4^2: {:.1}, 64^2: {:.1}, bound {:.1}",
        make_name::<E, N>(),
        per_vertex[0],
        per_vertex[1],
        bounds[0]
    );
    // The bound depends on the local mesh structure only: the same on both grids, and it holds on both.
    assert_eq!(bounds[0], bounds[1]);
    assert!(
        per_vertex.iter().all(|&p| p <= bounds[0]),
        "{per_vertex:?} > {}",
        bounds[0]
    );
}

fn make_name<E, const N: usize>() -> &'static str {
    std::any::type_name::<E>().rsplit("::").next().unwrap_or("")
}

#[test]
fn one_ring_evaluations_per_vertex_do_not_grow_with_the_mesh() {
    evaluations_per_vertex(|m| EdgeSpring::new(m, 1.0));
    evaluations_per_vertex(|m| TriangleStvk::new(m, 2.0, 1.5));
    evaluations_per_vertex(|m| DihedralHinge::new(m, m.positions(), 0.7));
    evaluations_per_vertex(|m| VertexGravity::new(m, 0.2));
}

#[test]
fn one_ring_gradient_via_hessian_call_equals_gradient_call() {
    let mesh = grid(5);
    let x = deformed(&mesh, 13);
    let term = Arc::new(DihedralHinge::new(&mesh, mesh.positions(), 0.7));
    let mut p = drape_forces::Potential::new(
        x.len(),
        vec![Box::new(
            OneRingFd::new(Arc::clone(&term), mesh.positions()).unwrap(),
        )],
    )
    .unwrap();
    let (e1, g1) = {
        let (e, g) = p.gradient(&x).unwrap();
        (e, g.to_vec())
    };
    let ev = p
        .gradient_hessian(&x, drape_forces::Projection::None)
        .unwrap();
    assert_eq!(e1.to_bits(), ev.energy.to_bits());
    assert!(
        g1.iter()
            .zip(ev.gradient)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
}

/// Steps are relative to local lengths, so the FD error does not depend on the mesh's units: the same
/// mesh in micrometres, metres and megametres gives the same relative gradient error.
#[test]
fn one_ring_fd_accuracy_is_independent_of_the_mesh_scale() {
    use drape_forces::Ad;
    let mesh = grid(5);
    let x = deformed(&mesh, 14);
    let mut errors = Vec::new();
    for scale in [1e-6, 1.0, 1e6] {
        let rest: Vec<Vector3<f64>> = mesh.positions().iter().map(|p| p * scale).collect();
        let xs: Vec<Vector3<f64>> = x.iter().map(|p| p * scale).collect();
        let scaled = mesh.with_positions(rest.clone()).unwrap();
        let m = drape_energy::PlaneStress::new("test", 2.0e5, 0.3, 1.0e-3).unwrap();
        let term = Arc::new(
            drape_energy::StvkMembrane::new(&scaled, m, drape_energy::RestFrame::Flattened)
                .unwrap(),
        );
        let (mut fd, mut ad) = (vec![0.0; 3 * x.len()], vec![0.0; 3 * x.len()]);
        OneRingFd::new(Arc::clone(&term), &rest)
            .unwrap()
            .add_gradient(&xs, &mut fd)
            .unwrap();
        Ad::new(term).add_gradient(&xs, &mut ad).unwrap();
        errors.push(rel(&fd, &ad));
    }
    println!("relative FD error at scales 1e-6, 1, 1e6: {errors:?}");
    assert!(errors.iter().all(|&e| e < 1e-8), "{errors:?}");
    let (lo, hi) = errors
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &e| (l.min(e), h.max(e)));
    assert!(hi < 10.0 * lo, "errors depend on the scale: {errors:?}");
}
