//! Every term, differentiated every way it can be, agrees: AD vs one-ring FD vs hand-derived, AD Hessian vs
//! FD of the AD gradient, reduced AD vs plain AD, and symmetric Hessians.
//!
//! Finite-difference comparisons print their error over a step sweep (the V of truncation then round-off)
//! and assert on the best step; exact comparisons assert to `1e-12` relative.

mod common;

use std::sync::Arc;

use common::*;
use drape_energy::{ElementEnergy, HandDerived, ReducedEnergy};
use drape_forces::{
    Ad, Energy, HESSIAN_STEP, Hand, OneRingFd, Potential, Projection, ReducedAd, Stencil,
    SupportedStencil,
};
use drape_mesh::TriMesh;
use nalgebra::{DMatrix, Vector3};

const SWEEP: [f64; 7] = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8];

fn gradient_of(term: &dyn Energy, x: &[Vector3<f64>]) -> Vec<f64> {
    let mut g = vec![0.0; 3 * x.len()];
    term.add_gradient(x, &mut g).expect("finite gradient");
    g
}

fn dense_hessian(term: Box<dyn Energy>, x: &[Vector3<f64>]) -> DMatrix<f64> {
    let mut p = Potential::new(x.len(), vec![term]).expect("pattern");
    p.gradient_hessian(x, Projection::None)
        .expect("finite Hessian")
        .hessian
        .to_dense()
}

/// One-ring FD gradient vs AD over the sweep; returns the best relative error after printing the table.
fn fd_gradient_sweep<E: ElementEnergy<N> + 'static, const N: usize>(
    term: &Arc<E>,
    rest: &[Vector3<f64>],
    x: &[Vector3<f64>],
) -> (f64, Vec<f64>)
where
    Stencil<N>: SupportedStencil<N>,
{
    let ad = gradient_of(&Ad::new(Arc::clone(term)), x);
    let errors: Vec<f64> = SWEEP
        .iter()
        .map(|&s| {
            let fd = OneRingFd::new(Arc::clone(term), rest)
                .unwrap()
                .with_steps(s, HESSIAN_STEP)
                .unwrap();
            rel(&gradient_of(&fd, x), &ad)
        })
        .collect();
    println!("{}: one-ring FD gradient vs AD", term.name());
    for (s, e) in SWEEP.iter().zip(&errors) {
        println!("  step {s:.0e}  error {e:.3e}");
    }
    (errors.iter().copied().fold(f64::INFINITY, f64::min), errors)
}

/// Central differences of the AD gradient, one global coordinate at a time (O(n^2): small meshes only),
/// against the assembled AD Hessian; returns the best relative Frobenius error.
fn fd_hessian_sweep<E: ElementEnergy<N> + 'static, const N: usize>(
    term: &Arc<E>,
    scale: f64,
    x: &[Vector3<f64>],
) -> (f64, Vec<f64>)
where
    Stencil<N>: SupportedStencil<N>,
{
    let ad = Ad::new(Arc::clone(term));
    let reference = dense_hessian(Box::new(Ad::new(Arc::clone(term))), x);
    let n = 3 * x.len();
    let errors: Vec<f64> = SWEEP
        .iter()
        .map(|&s| {
            let h = s * scale;
            let mut fd = DMatrix::zeros(n, n);
            for i in 0..n {
                let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
                xp[i / 3][i % 3] += h;
                xm[i / 3][i % 3] -= h;
                let step = xp[i / 3][i % 3] - xm[i / 3][i % 3];
                let (gp, gm) = (gradient_of(&ad, &xp), gradient_of(&ad, &xm));
                for j in 0..n {
                    fd[(j, i)] = (gp[j] - gm[j]) / step;
                }
            }
            // A linear term (gravity) has a zero Hessian: its FD must then vanish exactly.
            (&fd - &reference).norm() / reference.norm().max(f64::MIN_POSITIVE)
        })
        .collect();
    println!("{}: FD of AD gradient vs AD Hessian", term.name());
    for (s, e) in SWEEP.iter().zip(&errors) {
        println!("  step {s:.0e}  error {e:.3e}");
    }
    (errors.iter().copied().fold(f64::INFINITY, f64::min), errors)
}

fn mean_edge(mesh: &TriMesh) -> f64 {
    let p = mesh.positions();
    let e = mesh.edges().vertices();
    e.iter()
        .map(|&[a, b]| (p[a as usize] - p[b as usize]).norm())
        .sum::<f64>()
        / e.len() as f64
}

/// The derivative checks every term must pass; `nonlinear` terms must also show the truncation arm of
/// the V (error at the largest step well above the best one).
fn fd_agrees_with_ad<E: ElementEnergy<N> + 'static, const N: usize>(
    term: Arc<E>,
    mesh: &TriMesh,
    x: &[Vector3<f64>],
    nonlinear: bool,
) where
    Stencil<N>: SupportedStencil<N>,
{
    let (best, errors) = fd_gradient_sweep(&term, mesh.positions(), x);
    assert!(
        best < 1e-8,
        "{}: best FD gradient error {best:.2e}",
        term.name()
    );
    let (best_h, errors_h) = fd_hessian_sweep(&term, mean_edge(mesh), x);
    assert!(
        best_h < 1e-7,
        "{}: best FD Hessian error {best_h:.2e}",
        term.name()
    );
    if nonlinear {
        assert!(
            errors[0] > 100.0 * best,
            "{}: no truncation arm",
            term.name()
        );
        assert!(
            errors_h[0] > 100.0 * best_h,
            "{}: no truncation arm",
            term.name()
        );
    }
}

#[test]
fn one_ring_fd_gradient_and_fd_hessian_converge_to_ad_for_every_term() {
    let mesh = grid(5);
    let x = deformed(&mesh, 1);
    fd_agrees_with_ad(Arc::new(EdgeSpring::new(&mesh, 3.0)), &mesh, &x, true);
    fd_agrees_with_ad(
        Arc::new(TriangleStvk::new(&mesh, 2.0, 1.5)),
        &mesh,
        &x,
        true,
    );
    fd_agrees_with_ad(
        Arc::new(DihedralHinge::new(&mesh, mesh.positions(), 0.7)),
        &mesh,
        &x,
        true,
    );
    fd_agrees_with_ad(Arc::new(VertexGravity::new(&mesh, 0.2)), &mesh, &x, false);
}

/// Hand-derived value, gradient and Hessian equal AD, element by element and assembled.
fn hand_equals_ad<E: HandDerived<N> + 'static, const N: usize>(term: Arc<E>, x: &[Vector3<f64>])
where
    Stencil<N>: SupportedStencil<N>,
{
    let (ad, hand) = (Ad::new(Arc::clone(&term)), Hand::new(Arc::clone(&term)));
    let (ga, gh) = (gradient_of(&ad, x), gradient_of(&hand, x));
    assert!(
        rel(&gh, &ga) < 1e-12,
        "{}: gradient {:.2e}",
        term.name(),
        rel(&gh, &ga)
    );
    let (va, vh) = (ad.value(x).unwrap(), hand.value(x).unwrap());
    assert!(
        (va - vh).abs() <= 1e-14 * va.abs(),
        "{}: value",
        term.name()
    );
    let (ha, hh) = (
        dense_hessian(Box::new(ad), x),
        dense_hessian(Box::new(Hand::new(Arc::clone(&term))), x),
    );
    let err = (&hh - &ha).norm() / ha.norm().max(f64::MIN_POSITIVE);
    assert!(err < 1e-12, "{}: Hessian {err:.2e}", term.name());
}

#[test]
fn hand_derived_derivatives_equal_ad() {
    let mesh = grid(6);
    let x = deformed(&mesh, 2);
    hand_equals_ad(Arc::new(EdgeSpring::new(&mesh, 3.0)), &x);
    hand_equals_ad(Arc::new(VertexGravity::new(&mesh, 0.2)), &x);
}

#[test]
fn one_ring_fd_gradient_matches_hand_derived_gradient() {
    let mesh = grid(6);
    let x = deformed(&mesh, 3);
    let spring = Arc::new(EdgeSpring::new(&mesh, 3.0));
    let hand = gradient_of(&Hand::new(Arc::clone(&spring)), &x);
    let fd = gradient_of(&OneRingFd::new(spring, mesh.positions()).unwrap(), &x);
    assert!(rel(&fd, &hand) < 1e-8, "{:.2e}", rel(&fd, &hand));
}

/// Reduced AD equals plain AD in value, gradient and Hessian, per element and assembled, to 1e-12.
fn reduced_equals_plain<E: ReducedEnergy<N, R> + 'static, const N: usize, const R: usize>(
    term: Arc<E>,
    x: &[Vector3<f64>],
) where
    Stencil<N>: SupportedStencil<N>,
{
    let ad = Ad::new(Arc::clone(&term));
    let red = ReducedAd::<E, N, R>::new(Arc::clone(&term));
    for e in 0..term.num_elements() {
        let xe = term.element_vertices(e).map(|v| x[v as usize]);
        let (a, r) = (ad.element(e, &xe), red.element(e, &xe));
        assert!(
            (a.value - r.value).abs() <= 1e-12 * a.value.abs(),
            "{} element {e}: value",
            term.name()
        );
        let eg = rel(&flat(&r.gradient), &flat(&a.gradient));
        assert!(
            eg <= 1e-12,
            "{} element {e}: gradient {eg:.2e}",
            term.name()
        );
        let eh = rel(&dense(&r.hessian), &dense(&a.hessian));
        assert!(eh <= 1e-12, "{} element {e}: Hessian {eh:.2e}", term.name());
        let (va, ga) = ad.element_gradient(e, &xe);
        let (vr, gr) = red.element_gradient(e, &xe);
        assert!((va - vr).abs() <= 1e-12 * va.abs());
        assert!(rel(&flat(&gr), &flat(&ga)) <= 1e-12);
    }
    let (ga, gr) = (gradient_of(&ad, x), gradient_of(&red, x));
    assert!(rel(&gr, &ga) <= 1e-12);
    let ha = dense_hessian(Box::new(ad), x);
    let hr = dense_hessian(Box::new(red), x);
    assert!((&hr - &ha).norm() <= 1e-12 * ha.norm());
}

#[test]
fn reduced_ad_equals_plain_ad_to_round_off() {
    let mesh = grid(5);
    let x = deformed(&mesh, 4);
    reduced_equals_plain(Arc::new(TriangleStvk::new(&mesh, 2.0, 1.5)), &x);
    reduced_equals_plain(
        Arc::new(DihedralHinge::new(&mesh, mesh.positions(), 0.7)),
        &x,
    );
}

/// Element Hessians are symmetric to round-off.
#[test]
fn element_hessians_are_symmetric() {
    let mesh = grid(4);
    let x = deformed(&mesh, 5);
    fn asymmetry(h: &[f64], m: usize) -> f64 {
        let mut d = 0.0;
        for i in 0..m {
            for j in 0..m {
                d += (h[i * m + j] - h[j * m + i]).powi(2);
            }
        }
        d.sqrt() / h.iter().map(|v| v * v).sum::<f64>().sqrt()
    }
    let stvk = Arc::new(TriangleStvk::new(&mesh, 2.0, 1.5));
    let hinge = Arc::new(DihedralHinge::new(&mesh, mesh.positions(), 0.7));
    let spring = Arc::new(EdgeSpring::new(&mesh, 3.0));
    let terms: Vec<(Box<dyn Energy>, f64)> = vec![
        (Box::new(Ad::new(Arc::clone(&stvk))), 1e-15),
        (Box::new(ReducedAd::<_, 3, 6>::new(stvk)), 1e-14),
        (Box::new(Ad::new(Arc::clone(&hinge))), 1e-15),
        (Box::new(ReducedAd::<_, 4, 1>::new(hinge)), 1e-14),
        (Box::new(Ad::new(Arc::clone(&spring))), 1e-15),
        (Box::new(Hand::new(spring)), 1e-15),
    ];
    // And the real terms, through every method they offer.
    use drape_energy::{HingeBending, PlaneStress, QuadraticBending, RestFrame, StvkMembrane};
    let m = PlaneStress::new("test", 2.0e5, 0.3, 1.0e-3).unwrap();
    let stvk = Arc::new(StvkMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
    let hinge = Arc::new(HingeBending::new(&mesh, m).unwrap());
    let quad = Arc::new(QuadraticBending::new(&mesh, m).unwrap());
    let mut terms = terms;
    terms.extend([
        (
            Box::new(Ad::new(Arc::clone(&stvk))) as Box<dyn Energy>,
            1e-15,
        ),
        (Box::new(ReducedAd::<_, 3, 6>::new(stvk)), 1e-14),
        (Box::new(Ad::new(Arc::clone(&hinge))), 1e-15),
        (
            Box::new(ReducedAd::<_, 4, 1>::new(Arc::clone(&hinge))),
            1e-14,
        ),
        (Box::new(Hand::new(hinge)), 1e-14),
        (Box::new(Ad::new(Arc::clone(&quad))), 1e-15),
        (
            Box::new(ReducedAd::<_, 4, 3>::new(Arc::clone(&quad))),
            1e-14,
        ),
        (Box::new(Hand::new(quad)), 1e-14),
    ]);
    for (term, tol) in &terms {
        let m = 3 * term.stencil_len();
        let (mut g, mut h) = (vec![0.0; m], vec![0.0; m * m]);
        for e in 0..term.num_elements() {
            term.element_derivatives(e, &x, &mut g, &mut h).unwrap();
            let a = asymmetry(&h, m);
            assert!(
                a <= *tol,
                "{} ({}) element {e}: asymmetry {a:.2e}",
                term.name(),
                term.method()
            );
        }
    }
}

/// The FD Hessian of the one-ring adapter (element second differences) agrees with AD.
#[test]
fn one_ring_fd_hessian_agrees_with_ad_hessian() {
    let mesh = grid(4);
    let x = deformed(&mesh, 6);
    let stvk = Arc::new(TriangleStvk::new(&mesh, 2.0, 1.5));
    let hinge = Arc::new(DihedralHinge::new(&mesh, mesh.positions(), 0.7));
    for (fd, ad) in [
        (
            Box::new(OneRingFd::new(Arc::clone(&stvk), mesh.positions()).unwrap())
                as Box<dyn Energy>,
            Box::new(Ad::new(stvk)) as Box<dyn Energy>,
        ),
        (
            Box::new(OneRingFd::new(Arc::clone(&hinge), mesh.positions()).unwrap()),
            Box::new(Ad::new(hinge)),
        ),
    ] {
        let name = fd.name();
        let (hf, ha) = (dense_hessian(fd, &x), dense_hessian(ad, &x));
        let err = (&hf - &ha).norm() / ha.norm();
        println!("{name}: element second differences vs AD: {err:.2e}");
        assert!(err < 1e-5, "{name}: {err:.2e}");
    }
}

// --- The real terms of drape-energy -----------------------------------------------------------------

mod real {
    use super::*;
    use drape_energy::{
        BaraffWitkinMembrane, DsMembrane, Gravity, HingeBending, NeoHookeanMembrane, PlaneStress,
        QuadraticBending, RestFrame, STANDARD_GRAVITY, SpringEnergy, StvkMembrane, lumped_masses,
    };

    fn cloth() -> PlaneStress {
        PlaneStress::new("test", 2.0e5, 0.3, 1.0e-3).unwrap()
    }

    fn ds_cloth() -> PlaneStress {
        PlaneStress::new("test", 2.0e5, 0.4, 1.0e-3).unwrap()
    }

    #[test]
    fn membranes_agree_across_ad_reduced_ad_and_finite_differences() {
        let mesh = grid(5);
        let x = deformed(&mesh, 21);
        let m = cloth();
        let stvk = Arc::new(StvkMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
        let neo = Arc::new(NeoHookeanMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
        let ds = Arc::new(DsMembrane::new(&mesh, ds_cloth(), RestFrame::Flattened).unwrap());
        let bw = Arc::new(BaraffWitkinMembrane::new(&mesh, m).unwrap());
        fd_agrees_with_ad(Arc::clone(&stvk), &mesh, &x, true);
        fd_agrees_with_ad(Arc::clone(&neo), &mesh, &x, true);
        fd_agrees_with_ad(Arc::clone(&ds), &mesh, &x, true);
        fd_agrees_with_ad(Arc::clone(&bw), &mesh, &x, true);
        reduced_equals_plain::<_, 3, 6>(stvk, &x);
        reduced_equals_plain::<_, 3, 6>(neo, &x);
        reduced_equals_plain::<_, 3, 6>(ds, &x);
        reduced_equals_plain::<_, 3, 6>(bw, &x);
    }

    #[test]
    fn bending_terms_agree_across_ad_reduced_ad_hand_and_finite_differences() {
        let mesh = grid(5);
        let x = deformed(&mesh, 22);
        let hinge = Arc::new(HingeBending::new(&mesh, cloth()).unwrap());
        let quad = Arc::new(QuadraticBending::new(&mesh, cloth()).unwrap());
        fd_agrees_with_ad(Arc::clone(&hinge), &mesh, &x, true);
        // Quadratic bending is quadratic in x: FD is exact up to round-off, no truncation arm.
        fd_agrees_with_ad(Arc::clone(&quad), &mesh, &x, false);
        reduced_equals_plain::<_, 4, 1>(Arc::clone(&hinge), &x);
        reduced_equals_plain::<_, 4, 3>(Arc::clone(&quad), &x);
        hand_equals_ad(hinge, &x);
        hand_equals_ad(quad, &x);
    }

    #[test]
    fn springs_and_gravity_agree_across_ad_hand_and_finite_differences() {
        let mesh = grid(5);
        let x = deformed(&mesh, 23);
        let springs = Arc::new(SpringEnergy::from_edges(&mesh, 40.0).unwrap());
        let gravity = Arc::new(
            Gravity::new(
                lumped_masses(&mesh, 0.2).unwrap(),
                Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
            )
            .unwrap(),
        );
        fd_agrees_with_ad(Arc::clone(&springs), &mesh, &x, true);
        fd_agrees_with_ad(Arc::clone(&gravity), &mesh, &x, false);
        hand_equals_ad(springs, &x);
        hand_equals_ad(gravity, &x);
    }
}
