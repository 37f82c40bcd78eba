//! Helpers shared by the drape-springs tests: seeded randomness, grids, random states, finite
//! differences and the one relative comparison every test uses.
#![allow(dead_code)]

use drape_mesh::{Diagonal, Grid, Plane, TriMesh};
use drape_springs::{FamilyParams, SpringParams};
use nalgebra::{DMatrix, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The seeded generator every test draws from.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A grid of `nx x ny` cells of size `lx x ly` in the XZ plane, with its mesh and quads.
pub fn grid(
    cells: [usize; 2],
    size: [f64; 2],
    diagonal: Diagonal,
) -> (Grid, TriMesh, Vec<[u32; 4]>) {
    let g = Grid::new(cells, size).plane(Plane::XZ).diagonal(diagonal);
    let mesh = g.build().expect("valid grid");
    let quads = g.quads();
    (g, mesh, quads)
}

/// Distinct parameters per family, so a family mix-up changes the forces.
pub fn params() -> SpringParams {
    SpringParams {
        structural: FamilyParams::new(400.0, 0.7),
        shear: FamilyParams::new(150.0, 0.3),
        bend: FamilyParams::new(20.0, 0.05),
    }
}

/// A vector with components uniform in `[-s, s]`.
pub fn random_vector(rng: &mut impl Rng, s: f64) -> Vector3<f64> {
    Vector3::from_fn(|_, _| rng.random_range(-s..=s))
}

/// `y + noise` with components uniform in `[-s, s]`.
pub fn perturbed(y: &[Vector3<f64>], s: f64, rng: &mut impl Rng) -> Vec<Vector3<f64>> {
    y.iter().map(|p| p + random_vector(rng, s)).collect()
}

/// Random velocities with components uniform in `[-s, s]`.
pub fn random_velocities(n: usize, s: f64, rng: &mut impl Rng) -> Vec<Vector3<f64>> {
    (0..n).map(|_| random_vector(rng, s)).collect()
}

/// The central-difference Jacobian `(F(y + eps e_k) - F(y - eps e_k)) / (2 eps)` of a per-vertex field.
pub fn central_difference(
    y: &[Vector3<f64>],
    eps: f64,
    f: impl Fn(&[Vector3<f64>]) -> Vec<Vector3<f64>>,
) -> DMatrix<f64> {
    let n = 3 * y.len();
    let mut jac = DMatrix::zeros(n, n);
    let mut yp = y.to_vec();
    for col in 0..n {
        let (v, c) = (col / 3, col % 3);
        yp[v][c] = y[v][c] + eps;
        let plus = f(&yp);
        yp[v][c] = y[v][c] - eps;
        let minus = f(&yp);
        yp[v][c] = y[v][c];
        for (row_v, (p, m)) in plus.iter().zip(&minus).enumerate() {
            for r in 0..3 {
                jac[(3 * row_v + r, col)] = (p[r] - m[r]) / (2.0 * eps);
            }
        }
    }
    jac
}

/// `max |a - b| / max |b|`: the error of `a` relative to the magnitude of the reference `b`.
pub fn relative_error(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape(), "shapes differ");
    let scale = b.amax();
    assert!(
        scale > 0.0,
        "reference is zero: the comparison would prove nothing"
    );
    (a - b).amax() / scale
}

/// Asserts `|a - b| <= tol * scale`, naming what was compared.
#[track_caller]
pub fn assert_close(a: f64, b: f64, tol: f64, scale: f64, what: &str) {
    let err = (a - b).abs();
    assert!(
        err <= tol * scale,
        "{what}: {a:e} vs {b:e}, |difference| = {err:e} > {tol:e} x {scale:e}"
    );
}
