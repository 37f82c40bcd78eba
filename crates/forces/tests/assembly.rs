//! The sparse Hessian: its pattern, its upper-triangular CSC layout, and assembled values that equal the
//! sum of dense element Hessians.

mod common;

use std::sync::Arc;

use common::*;
use drape_energy::{
    ElementEnergy, Gravity, HingeBending, MidedgeBending, MidedgeFormulation, PlaneStress,
    RestFrame, STANDARD_GRAVITY, Scalar, SpringEnergy, StvkMembrane, lumped_masses,
};
use drape_forces::{
    Ad, Energy, Hand, OneRingFd, Potential, Projection, ReducedAd, SparseReducedAd,
};
use drape_mesh::TriMesh;
use nalgebra::{DMatrix, DVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn cloth() -> PlaneStress {
    PlaneStress::new("test", 2.0e5, 0.3, 1.0e-3).unwrap()
}

/// A model with every stencil size and every method.
fn model(mesh: &TriMesh) -> Vec<Box<dyn Energy>> {
    let stvk = Arc::new(StvkMembrane::new(mesh, cloth(), RestFrame::Flattened).unwrap());
    let hinge = Arc::new(HingeBending::new(mesh, cloth()).unwrap());
    let springs = Arc::new(SpringEnergy::from_edges(mesh, 10.0).unwrap());
    let gravity = Arc::new(
        Gravity::new(
            lumped_masses(mesh, 0.2).unwrap(),
            Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
        )
        .unwrap(),
    );
    let test_hinge = Arc::new(DihedralHinge::new(mesh, mesh.positions(), 0.3));
    vec![
        Box::new(ReducedAd::<_, 3, 6>::new(stvk)),
        Box::new(ReducedAd::<_, 4, 1>::new(Arc::clone(&hinge))),
        Box::new(Hand::new(hinge)),
        Box::new(Hand::new(springs)),
        Box::new(Hand::new(gravity)),
        Box::new(Ad::new(test_hinge)),
        Box::new(
            OneRingFd::new(
                Arc::new(TriangleStvk::new(mesh, 1.0, 2.0)),
                mesh.positions(),
            )
            .unwrap(),
        ),
    ]
}

/// The reference: every element's dense Hessian added at its global rows and columns, naively.
fn dense_sum(terms: &[Box<dyn Energy>], x: &[Vector3<f64>]) -> (f64, DVector<f64>, DMatrix<f64>) {
    let n = 3 * x.len();
    let (mut energy, mut grad, mut hess) = (0.0, DVector::zeros(n), DMatrix::zeros(n, n));
    for t in terms {
        let (len, m) = (t.stencil_len(), 3 * t.stencil_len());
        let (mut v, mut g, mut h) = (vec![0u32; len], vec![0.0; m], vec![0.0; m * m]);
        for e in 0..t.num_elements() {
            t.element_vertices(e, &mut v);
            energy += t.element_derivatives(e, x, &mut g, &mut h).unwrap();
            for i in 0..m {
                let gi = 3 * v[i / 3] as usize + i % 3;
                grad[gi] += g[i];
                for j in 0..m {
                    hess[(gi, 3 * v[j / 3] as usize + j % 3)] += h[i * m + j];
                }
            }
        }
    }
    (energy, grad, hess)
}

#[test]
fn assembled_hessian_equals_the_sum_of_dense_element_hessians() {
    let mesh = grid(6);
    let x = deformed(&mesh, 31);
    let terms = model(&mesh);
    let (energy, grad, hess) = dense_sum(&terms, &x);
    let mut p = Potential::new(x.len(), model(&mesh)).unwrap();
    let ev = p.gradient_hessian(&x, Projection::None).unwrap();
    let a = ev.hessian.to_dense();
    let err = (&a - &hess).amax() / hess.amax();
    assert!(err <= 1e-14, "Hessian {err:.2e}");
    // The one-ring FD term's gradient is a per-vertex difference, not the element one: compare the others.
    let others: Vec<Box<dyn Energy>> = model(&mesh).into_iter().take(6).collect();
    let (_, grad6, _) = dense_sum(&others, &x);
    let mut g6 = vec![0.0; 3 * x.len()];
    Potential::new(x.len(), others)
        .unwrap()
        .add_gradient(&x, &mut g6)
        .unwrap();
    assert!(rel(&g6, grad6.as_slice()) <= 1e-14);
    assert!((ev.energy - energy).abs() <= 1e-13 * energy.abs());
    assert!(
        rel(ev.gradient, grad.as_slice()) <= 1e-6,
        "FD term gradient is close to the element one"
    );
}

/// Interior vertices of a grid with membrane and hinges couple to 13 vertices: themselves, their 6 edge
/// neighbours and the 6 far vertices of the hinges whose wing they are.
#[test]
fn membrane_and_hinge_pattern_has_thirteen_blocks_per_interior_row() {
    let n = 8;
    let mesh = grid(n);
    let stvk = Arc::new(StvkMembrane::new(&mesh, cloth(), RestFrame::Flattened).unwrap());
    let hinge = Arc::new(HingeBending::new(&mesh, cloth()).unwrap());
    let membrane_only = Potential::new(
        mesh.num_vertices(),
        vec![Box::new(ReducedAd::<_, 3, 6>::new(Arc::clone(&stvk)))],
    )
    .unwrap();
    let both = Potential::new(
        mesh.num_vertices(),
        vec![
            Box::new(ReducedAd::<_, 3, 6>::new(stvk)),
            Box::new(ReducedAd::<_, 4, 1>::new(hinge)),
        ],
    )
    .unwrap();
    for (p, expected) in [(&membrane_only, 7), (&both, 13)] {
        let rows = p.pattern().blocks_per_row();
        for j in 2..=n - 2 {
            for i in 2..=n - 2 {
                let v = j * (n + 1) + i;
                assert_eq!(rows[v], expected, "vertex ({i}, {j})");
            }
        }
        // Upper storage holds each off-diagonal block once and every diagonal block.
        let nv = mesh.num_vertices();
        assert_eq!(
            2 * p.pattern().num_blocks() - nv,
            rows.iter().sum::<usize>()
        );
        assert_eq!(
            p.pattern().nnz(),
            9 * p.pattern().num_blocks() - 3 * nv,
            "full off-diagonal blocks, upper triangles of diagonal blocks"
        );
    }
}

#[test]
fn pattern_is_upper_triangular_csc_with_sorted_rows_and_diagonal_last() {
    let mesh = grid(5);
    let p = Potential::new(mesh.num_vertices(), model(&mesh)).unwrap();
    let pat = p.pattern();
    let (cp, ri) = (pat.col_ptr(), pat.row_idx());
    assert_eq!(cp.len(), pat.dim() + 1);
    assert_eq!(cp[0], 0);
    assert_eq!(*cp.last().unwrap() as usize, ri.len());
    for j in 0..pat.dim() {
        let rows = &ri[cp[j] as usize..cp[j + 1] as usize];
        assert!(!rows.is_empty());
        assert!(
            rows.windows(2).all(|w| w[0] < w[1]),
            "column {j} sorted, no duplicates"
        );
        assert_eq!(
            *rows.last().unwrap() as usize,
            j,
            "diagonal last in column {j}"
        );
    }
}

#[test]
fn mul_vec_full_csc_diagonal_and_blocks_match_the_dense_matrix() {
    let mesh = grid(5);
    let x = deformed(&mesh, 32);
    let mut p = Potential::new(x.len(), model(&mesh)).unwrap();
    let ev = p.gradient_hessian(&x, Projection::None).unwrap();
    let h = ev.hessian;
    let dense = h.to_dense();
    let n = h.dim();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let v: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut y = vec![0.0; n];
    h.mul_vec(&v, &mut y);
    let reference = &dense * DVector::from_vec(v);
    assert!(rel(&y, reference.as_slice()) <= 1e-14);
    let (cp, ri, vals) = h.to_full_csc();
    let mut full = DMatrix::zeros(n, n);
    for j in 0..n {
        let rows = &ri[cp[j] as usize..cp[j + 1] as usize];
        assert!(rows.windows(2).all(|w| w[0] < w[1]));
        for k in cp[j] as usize..cp[j + 1] as usize {
            full[(ri[k] as usize, j)] = vals[k];
        }
    }
    assert_eq!(full, dense);
    let diag = h.diagonal();
    assert!((0..n).all(|k| diag[k] == dense[(k, k)]));
    for (i, j) in [(0, 0), (0, 1), (7, 1), (8, 9), (20, 14)] {
        let b = h.block(i, j).expect("in the pattern");
        assert_eq!(
            b,
            dense.fixed_view::<3, 3>(3 * i, 3 * j).into_owned(),
            "block ({i}, {j})"
        );
    }
    assert!(h.block(0, 35).is_none());
}

#[test]
fn add_diagonal_changes_only_the_diagonal() {
    let mesh = grid(3);
    let x = deformed(&mesh, 33);
    let mut p = Potential::new(x.len(), model(&mesh)).unwrap();
    let mut h = p
        .gradient_hessian(&x, Projection::None)
        .unwrap()
        .hessian
        .clone();
    let before = h.to_dense();
    let d: Vec<f64> = (0..h.dim()).map(|k| 1.0 + k as f64).collect();
    h.add_diagonal(&d);
    let after = h.to_dense();
    let expected = before + DMatrix::from_diagonal(&DVector::from_vec(d));
    assert_eq!(after, expected);
}

#[test]
fn energy_is_bit_identical_from_value_gradient_and_hessian_and_refills_do_not_accumulate() {
    let mesh = grid(40);
    let x = deformed(&mesh, 34);
    let mut p = Potential::new(x.len(), model(&mesh)).unwrap();
    let value = p.value(&x).unwrap();
    let (eg, g1) = {
        let (e, g) = p.gradient(&x).unwrap();
        (e, g.to_vec())
    };
    let (eh, h1, gh1) = {
        let ev = p.gradient_hessian(&x, Projection::None).unwrap();
        (
            ev.energy,
            ev.hessian.values().to_vec(),
            ev.gradient.to_vec(),
        )
    };
    let ev = p.gradient_hessian(&x, Projection::None).unwrap();
    assert_eq!(value.to_bits(), eg.to_bits());
    assert_eq!(value.to_bits(), eh.to_bits());
    assert_eq!(ev.energy.to_bits(), eh.to_bits());
    // A refill starts from zero: the second evaluation repeats the first exactly.
    assert!(ev.hessian.values() == &h1[..], "Hessian refill accumulated");
    assert!(ev.gradient == &gh1[..], "gradient refill accumulated");
    // First- and second-order AD carry the gradient through different dual numbers: equal to round-off.
    assert!(
        rel(ev.gradient, &g1) <= 1e-14,
        "{:.2e}",
        rel(ev.gradient, &g1)
    );
    let terms = p.term_values(&x).unwrap();
    let sum: f64 = terms.iter().map(|t| t.energy).sum();
    assert_eq!(sum.to_bits(), value.to_bits());
    assert_eq!(p.last_term_energies().len(), terms.len());
}

/// An element that names one vertex twice: `E = |x0 - x1|^2 |x2 - x1|^2` with `x0` and `x2` the same
/// mesh vertex. Its two local blocks between them land on one diagonal block, as `H[0][2] + H[2][0]`.
struct RepeatedVertex;

impl ElementEnergy<3> for RepeatedVertex {
    fn name(&self) -> &'static str {
        "repeated"
    }
    fn num_elements(&self) -> usize {
        2
    }
    fn element_vertices(&self, e: usize) -> [u32; 3] {
        [[0, 1, 0], [2, 1, 2]][e]
    }
    fn element_energy<T: Scalar>(&self, _e: usize, x: &[Vector3<T>; 3]) -> T {
        let (a, b) = (
            x[0] - x[1] + Vector3::new(T::one(), T::zero(), T::zero()),
            x[2] - x[1],
        );
        a.dot(&a) * b.dot(&b) + a.dot(&b) * a.dot(&b)
    }
}

#[test]
fn elements_that_name_a_vertex_twice_are_assembled_correctly() {
    let x = vec![
        Vector3::new(0.3, -0.2, 0.5),
        Vector3::new(1.1, 0.4, -0.3),
        Vector3::new(-0.7, 0.9, 0.2),
    ];
    let terms: Vec<Box<dyn Energy>> = vec![Box::new(Ad::new(Arc::new(RepeatedVertex)))];
    let (_, grad, hess) = dense_sum(&terms, &x);
    let mut p = Potential::new(3, terms).unwrap();
    let ev = p.gradient_hessian(&x, Projection::None).unwrap();
    assert!((&ev.hessian.to_dense() - &hess).amax() <= 1e-14 * hess.amax());
    assert!(rel(ev.gradient, grad.as_slice()) <= 1e-15);
    // And the dense reference itself is the Hessian of the energy as a function of the 3 mesh vertices.
    let f = |y: &[Vector3<f64>]| -> f64 {
        (0..2)
            .map(|e| {
                let v = RepeatedVertex.element_vertices(e);
                RepeatedVertex.element_energy(e, &v.map(|i| y[i as usize]))
            })
            .sum()
    };
    let h = 1e-5;
    for i in 0..9 {
        let (mut yp, mut ym) = (x.clone(), x.clone());
        yp[i / 3][i % 3] += h;
        ym[i / 3][i % 3] -= h;
        let fd = (f(&yp) - f(&ym)) / (2.0 * h);
        assert!((fd - grad[i]).abs() <= 1e-8 * grad.amax(), "dof {i}");
    }
}

/// A midedge shell's director nodes are scalar: one row and column each in the pattern, and the compact
/// Hessian is still exactly the sum of the dense element Hessians (whose director `.y`, `.z` rows are
/// zero), with every accessor consistent with it.
#[test]
fn director_nodes_have_one_row_and_the_compact_hessian_is_the_dense_sum() {
    let mesh = grid(4);
    let (nv, ne) = (mesh.num_vertices(), mesh.edges().len());
    let x = deformed(&mesh, 36);
    let midedge = Arc::new(MidedgeBending::new(&mesh, cloth(), MidedgeFormulation::Tan).unwrap());
    let mut nodes = midedge.rest_nodes(&x);
    let mut rng = ChaCha8Rng::seed_from_u64(37);
    for p in nodes.iter_mut().skip(nv) {
        p.x = rng.random_range(-0.1..0.1);
    }
    let terms = || -> Vec<Box<dyn Energy>> {
        let stvk = Arc::new(StvkMembrane::new(&mesh, cloth(), RestFrame::Flattened).unwrap());
        vec![
            Box::new(ReducedAd::<_, 3, 6>::new(stvk)),
            Box::new(SparseReducedAd::<_, 9, 3>::new(Arc::clone(&midedge))),
            Box::new(OneRingFd::new(Arc::clone(&midedge), &nodes).unwrap()),
        ]
    };
    let (_, _, hess) = dense_sum(&terms(), &nodes);
    let mut p = Potential::new(nodes.len(), terms()).unwrap();
    let pat = p.pattern();
    assert_eq!(pat.num_scalar_nodes(), ne);
    let (cp, ri) = (pat.col_ptr().to_vec(), pat.row_idx().to_vec());
    for v in 0..nodes.len() {
        let scalar = v >= nv;
        assert_eq!(pat.width(v), if scalar { 1 } else { 3 }, "node {v}");
        for c in 1..3 {
            let k = 3 * v + c;
            assert_eq!(
                cp[k + 1] == cp[k],
                scalar,
                "column {k} empty iff a director's .y/.z"
            );
        }
    }
    for j in 0..pat.dim() {
        let rows = &ri[cp[j] as usize..cp[j + 1] as usize];
        assert!(rows.windows(2).all(|w| w[0] < w[1]), "column {j} sorted");
        assert!(rows.iter().all(|&r| r as usize / 3 < nv || r % 3 == 0));
        if let Some(&last) = rows.last() {
            assert_eq!(last as usize, j, "diagonal last in column {j}");
        }
    }
    // Off-diagonal blocks of width 3 x 3, 3 x 1 (or 1 x 3) and 1 x 1, diagonal blocks upper.
    let expected: usize = (0..nodes.len())
        .map(|j| {
            let col = pat.block_column(j);
            let wj = pat.width(j);
            let off: usize = col[..col.len() - 1]
                .iter()
                .map(|&i| pat.width(i as usize))
                .sum();
            wj * off + wj * (wj + 1) / 2
        })
        .sum();
    assert_eq!(pat.nnz(), expected);
    assert!(pat.nnz() < 9 * pat.num_blocks() - 3 * nodes.len());
    let ev = p.gradient_hessian(&nodes, Projection::None).unwrap();
    let h = ev.hessian.clone();
    let dense = h.to_dense();
    let err = (&dense - &hess).amax() / hess.amax();
    assert!(err <= 1e-14, "Hessian {err:.2e}");
    let n = h.dim();
    let v: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut y = vec![0.0; n];
    h.mul_vec(&v, &mut y);
    assert!(rel(&y, (&dense * DVector::from_vec(v)).as_slice()) <= 1e-14);
    let diag = h.diagonal();
    assert!((0..n).all(|k| diag[k] == dense[(k, k)]));
    let d0 = nv; // the first director node
    let b = h
        .block(0, d0)
        .or_else(|| (0..nv).find_map(|i| h.block(i, d0)));
    let b = b.expect("a director couples to a vertex");
    assert!(b.fixed_view::<3, 2>(0, 1).iter().all(|&c| c == 0.0));
    for (i, j) in [(d0, d0), (d0 + 1, d0 + 1)] {
        let b = h.block(i, j).expect("diagonal");
        assert_eq!(b[(0, 0)], dense[(3 * i, 3 * j)]);
        assert_eq!(b.iter().filter(|&&c| c != 0.0).count(), 1);
    }
    // A mass on a director's missing DOF is refused; zeros there are fine.
    let mut m = h.clone();
    let mut d = vec![1.0; n];
    for v in nv..nodes.len() {
        d[3 * v + 1] = 0.0;
        d[3 * v + 2] = 0.0;
    }
    m.add_diagonal(&d);
    assert_eq!(m.diagonal()[3 * d0 + 1], 0.0);
    d[3 * d0 + 1] = 1.0;
    let refused = std::panic::catch_unwind(move || m.add_diagonal(&d));
    assert!(refused.is_err());
}
