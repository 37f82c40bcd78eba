//! Per-element PSD projection: the result is positive semi-definite, already-PSD matrices pass unchanged,
//! `Clamp` zeroes the negative eigenvalues and `Abs` flips them.

mod common;

use std::sync::Arc;

use common::*;
use drape_energy::{HingeBending, PlaneStress, RestFrame, StvkMembrane};
use drape_forces::{
    Ad, Energy, Potential, Projection, ReducedAd, hessian_eigenvalues, project_hessian,
};
use nalgebra::{DMatrix, Matrix3, SymmetricEigen};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random symmetric `3N x 3N` matrix with eigenvalues `lambda` (random orthogonal eigenvectors).
fn with_spectrum<const N: usize>(lambda: &[f64], rng: &mut ChaCha8Rng) -> [[Matrix3<f64>; N]; N] {
    let m = 3 * N;
    let a = DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
    let q = a.qr().q();
    let d = q.clone()
        * DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(lambda))
        * q.transpose();
    let d = (&d + d.transpose()) * 0.5;
    std::array::from_fn(|a| {
        std::array::from_fn(|b| Matrix3::from_fn(|i, j| d[(3 * a + i, 3 * b + j)]))
    })
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

fn check_spectra<const N: usize>(rng: &mut ChaCha8Rng)
where
    drape_forces::Stencil<N>: drape_forces::SupportedStencil<N>,
{
    let m = 3 * N;
    for trial in 0..20 {
        let scale = 10f64.powi(rng.random_range(-6..6));
        // At least one clearly negative eigenvalue, the others of either sign.
        let lambda: Vec<f64> = (0..m)
            .map(|k| {
                scale
                    * if k == 0 {
                        -rng.random_range(0.1..1.0)
                    } else {
                        rng.random_range(-1.0..1.0)
                    }
            })
            .collect();
        let h = with_spectrum::<N>(&lambda, rng);
        for projection in [Projection::Clamp, Projection::Abs] {
            let mut p = h;
            let changed = project_hessian(&mut p, projection);
            assert!(changed, "indefinite matrix must change (trial {trial})");
            let got = hessian_eigenvalues(&p);
            let want = sorted(
                lambda
                    .iter()
                    .map(|l| match projection {
                        Projection::Clamp => l.max(0.0),
                        _ => l.abs(),
                    })
                    .collect(),
            );
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w).abs() <= 1e-12 * scale,
                    "{projection:?}: {g} vs {w} (scale {scale})"
                );
            }
            assert!(
                got[0] >= -1e-12 * scale,
                "{projection:?} not PSD: {}",
                got[0]
            );
            // Exactly symmetric: the scatter reads one triangle of the diagonal blocks.
            assert!(
                (0..N).all(|a| (0..N).all(|b| p[a][b] == p[b][a].transpose())),
                "{projection:?}: not exactly symmetric"
            );
        }
    }
}

#[test]
fn projected_spectra_are_clamped_or_absolute_for_every_stencil_size() {
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    check_spectra::<1>(&mut rng);
    check_spectra::<2>(&mut rng);
    check_spectra::<3>(&mut rng);
    check_spectra::<4>(&mut rng);
}

#[test]
fn positive_semi_definite_matrices_pass_unchanged() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for trial in 0..20 {
        // Positive definite, and singular positive semi-definite (rank 5 of 12).
        let full: Vec<f64> = (0..12).map(|_| rng.random_range(0.1..2.0)).collect();
        let singular: Vec<f64> = (0..12)
            .map(|k| {
                if k < 5 {
                    rng.random_range(0.1..2.0)
                } else {
                    0.0
                }
            })
            .collect();
        for lambda in [full, singular] {
            let h = with_spectrum::<4>(&lambda, &mut rng);
            let min = hessian_eigenvalues(&h)[0];
            for projection in [Projection::None, Projection::Clamp, Projection::Abs] {
                let mut p = h;
                let changed = project_hessian(&mut p, projection);
                // A singular PSD matrix has eigenvalues at round-off, either sign: it may be certified
                // (unchanged bit for bit) or, if its smallest eigenvalue rounds below the certificate's
                // shift, projected by at most that round-off.
                if min > 0.0 || !changed {
                    assert!(
                        !changed,
                        "trial {trial}: {projection:?} changed a PSD matrix"
                    );
                    assert_eq!(p, h);
                } else {
                    let d = dense(&p)
                        .iter()
                        .zip(dense(&h))
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    assert!(d <= 1e-13 * 2.0, "trial {trial}: moved by {d:.2e}");
                }
            }
        }
    }
}

#[test]
fn projected_real_element_hessians_are_psd_and_counted() {
    let mesh = grid(8);
    let x = deformed(&mesh, 43);
    let m = PlaneStress::new("test", 2.0e5, 0.3, 1.0e-3).unwrap();
    let hinge = Arc::new(HingeBending::new(&mesh, m).unwrap());
    let stvk = Arc::new(StvkMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
    // Compress the sheet so that membranes are indefinite too.
    let xc: Vec<_> = x
        .iter()
        .map(|p| nalgebra::Vector3::new(0.8 * p.x, 0.9 * p.y, p.z))
        .collect();
    let terms = || -> Vec<Box<dyn Energy>> {
        vec![
            Box::new(ReducedAd::<_, 4, 1>::new(Arc::clone(&hinge))),
            Box::new(ReducedAd::<_, 3, 6>::new(Arc::clone(&stvk))),
        ]
    };
    let mut indefinite = 0;
    for t in terms() {
        let mm = 3 * t.stencil_len();
        let (mut g, mut h) = (vec![0.0; mm], vec![0.0; mm * mm]);
        for e in 0..t.num_elements() {
            t.element_derivatives(e, &xc, &mut g, &mut h).unwrap();
            let min = SymmetricEigen::new(DMatrix::from_row_slice(mm, mm, &h))
                .eigenvalues
                .min();
            let scale = h.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            if min < -1e-12 * scale {
                indefinite += 1;
            }
        }
    }
    assert!(
        indefinite > 0,
        "the test configuration must have indefinite elements"
    );
    let mut p = Potential::new(xc.len(), terms()).unwrap();
    for projection in [Projection::Clamp, Projection::Abs] {
        let ev = p.gradient_hessian(&xc, projection).unwrap();
        assert!(
            ev.projected >= indefinite,
            "{projection:?}: {} projected < {indefinite}",
            ev.projected
        );
        let dense = ev.hessian.to_dense();
        let eig = SymmetricEigen::new(dense.clone()).eigenvalues;
        assert!(
            eig.min() >= -1e-12 * dense.amax(),
            "{projection:?}: global min eigenvalue {}",
            eig.min()
        );
    }
    let ev = p.gradient_hessian(&xc, Projection::None).unwrap();
    assert_eq!(ev.projected, 0);
    assert!(SymmetricEigen::new(ev.hessian.to_dense()).eigenvalues.min() < 0.0);
    // Elements projected per element equals the count of the ones that changed, also with plain AD.
    let ad: Vec<Box<dyn Energy>> = vec![Box::new(Ad::new(Arc::clone(&hinge)))];
    let mut q = Potential::new(xc.len(), ad).unwrap();
    let n_ad = q
        .gradient_hessian(&xc, Projection::Clamp)
        .unwrap()
        .projected;
    let mut r = Potential::new(
        xc.len(),
        vec![Box::new(ReducedAd::<_, 4, 1>::new(Arc::clone(&hinge))) as Box<dyn Energy>],
    )
    .unwrap();
    let n_red = r
        .gradient_hessian(&xc, Projection::Clamp)
        .unwrap()
        .projected;
    assert_eq!(n_ad, n_red);
}

#[test]
fn out_of_plane_projection_keeps_the_triangles_plane_exact_and_makes_its_normal_block_psd() {
    let mesh = grid(8);
    let x = deformed(&mesh, 44);
    let m = PlaneStress::new("test", 2.0e5, 0.3, 1.0e-3).unwrap();
    let stvk = Arc::new(StvkMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
    let hinge = Arc::new(HingeBending::new(&mesh, m).unwrap());
    // compressed along x, stretched along y: the normal blocks are indefinite, some in-plane ones too
    let xc: Vec<_> = x
        .iter()
        .map(|p| nalgebra::Vector3::new(0.8 * p.x, 1.1 * p.y, p.z))
        .collect();
    let t = ReducedAd::<_, 3, 6>::new(Arc::clone(&stvk));
    let (mut g, mut h) = (vec![0.0; 9], vec![0.0; 81]);
    let (mut changed, mut indefinite_in_plane) = (0, 0);
    for e in 0..t.num_elements() {
        t.element_derivatives(e, &xc, &mut g, &mut h).unwrap();
        let blocks: [[Matrix3<f64>; 3]; 3] = std::array::from_fn(|a| {
            std::array::from_fn(|b| Matrix3::from_fn(|i, j| h[9 * (3 * a + i) + 3 * b + j]))
        });
        let v = mesh.triangles()[e];
        let xs: [nalgebra::Vector3<f64>; 3] = std::array::from_fn(|a| xc[v[a] as usize]);
        // the triangle's frame (t1, t2, n), and each block in it
        let n = (xs[1] - xs[0]).cross(&(xs[2] - xs[0])).normalize();
        let t1 = (xs[1] - xs[0]).normalize();
        let r = Matrix3::from_rows(&[t1.transpose(), n.cross(&t1).transpose(), n.transpose()]);
        let local = |b: &[[Matrix3<f64>; 3]; 3]| {
            DMatrix::from_fn(9, 9, |i, j| {
                (r * b[i / 3][j / 3] * r.transpose())[(i % 3, j % 3)]
            })
        };
        let before = local(&blocks);
        let mut p = blocks;
        let did = drape_forces::project_element(&mut p, &xs, Projection::OutOfPlane);
        let after = local(&p);
        let scale = before.amax();
        let plane = [0, 1, 3, 4, 6, 7];
        let normal = [2, 5, 8];
        // in the plane, and between the plane and the normal (zero for a membrane), nothing moved
        for &i in &plane {
            for j in 0..9 {
                assert!(
                    (after[(i, j)] - before[(i, j)]).abs() <= 1e-12 * scale,
                    "element {e}: in-plane entry ({i}, {j}) moved"
                );
            }
            for &j in &normal {
                assert!(
                    before[(i, j)].abs() <= 1e-10 * scale,
                    "element {e}: coupled"
                );
            }
        }
        // the normal block is the absolute-eigenvalue projection of the one before
        let nb = DMatrix::from_fn(3, 3, |i, j| before[(normal[i], normal[j])]);
        let na = DMatrix::from_fn(3, 3, |i, j| after[(normal[i], normal[j])]);
        let want = sorted(
            SymmetricEigen::new(nb.clone())
                .eigenvalues
                .iter()
                .map(|l| l.abs())
                .collect(),
        );
        let got = sorted(
            SymmetricEigen::new(na)
                .eigenvalues
                .iter()
                .copied()
                .collect(),
        );
        let nscale = nb.amax();
        for (g, w) in got.iter().zip(&want) {
            assert!(
                (g - w).abs() <= 1e-10 * nscale.max(1e-300),
                "element {e}: {got:?} vs {want:?}"
            );
        }
        let was_indefinite = SymmetricEigen::new(nb).eigenvalues.min() < -1e-12 * nscale;
        assert_eq!(did, was_indefinite, "element {e}");
        if !did {
            assert_eq!(
                p, blocks,
                "element {e}: a PSD normal block must pass bit for bit"
            );
        }
        changed += did as usize;
        let pin = DMatrix::from_fn(6, 6, |i, j| before[(plane[i], plane[j])]);
        indefinite_in_plane +=
            (SymmetricEigen::new(pin).eigenvalues.min() < -1e-12 * scale) as usize;
        assert!(
            !did || (0..3).all(|a| (0..3).all(|b| p[a][b] == p[b][a].transpose())),
            "element {e}: a projected matrix must be exactly symmetric"
        );
    }
    assert!(
        changed > 0,
        "the configuration must have compressed triangles"
    );
    assert!(
        indefinite_in_plane > 0,
        "and in-plane blocks that Abs would have changed"
    );
    // elements of other sizes (a hinge) are projected as Abs
    let pot = |projection| {
        let terms: Vec<Box<dyn Energy>> =
            vec![Box::new(ReducedAd::<_, 4, 1>::new(Arc::clone(&hinge)))];
        Potential::new(xc.len(), terms)
            .unwrap()
            .gradient_hessian(&xc, projection)
            .unwrap()
            .hessian
            .to_dense()
    };
    assert_eq!(pot(Projection::OutOfPlane), pot(Projection::Abs));
}
