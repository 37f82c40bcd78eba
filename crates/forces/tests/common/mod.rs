//! Test-only energy terms and helpers shared by the test binaries.
//!
//! The terms here are small, independent implementations (a spring, a St.Venant-Kirchhoff triangle with
//! its deformation-gradient map, a dihedral-angle hinge whose angle map is differentiated by num-dual,
//! gravity), so that drape-forces can be tested without depending on the real terms of drape-energy.
#![allow(dead_code)]

use std::sync::Arc;

use drape_energy::{
    ElementDerivatives, ElementEnergy, HandDerived, ReducedEnergy, ReducedMap, Scalar,
};
use drape_mesh::{Grid, TriMesh};
use nalgebra::{Matrix2, Matrix3, SVector, Vector3};
use num_dual::Dual2SVec64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A `n x n` grid of the unit square in the XY plane (with material coordinates).
pub fn grid(n: usize) -> TriMesh {
    Grid::new([n, n], [1.0, 1.0]).build().expect("valid grid")
}

/// The grid's positions stretched, bent out of plane and jittered by up to `0.2` cell sizes per
/// coordinate (seeded): a generic configuration where every term has non-zero, non-linear derivatives.
pub fn deformed(mesh: &TriMesh, seed: u64) -> Vec<Vector3<f64>> {
    let h = mesh
        .triangle_positions(0)
        .iter()
        .zip(mesh.triangle_positions(0).iter().cycle().skip(1))
        .map(|(a, b)| (a - b).norm())
        .fold(f64::INFINITY, f64::min);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    mesh.positions()
        .iter()
        .map(|p| {
            let base = Vector3::new(
                1.08 * p.x,
                0.95 * p.y + 0.05 * p.x,
                0.15 * (3.0 * p.x).sin() * p.y,
            );
            base + Vector3::new(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
            ) * h
        })
        .collect()
}

/// `|a - b| / |b|` in the Euclidean norm.
pub fn rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    let r: f64 = b.iter().map(|y| y * y).sum();
    (d / r).sqrt()
}

/// The dense `3N x 3N` matrix of element blocks, row-major.
pub fn dense<const N: usize>(h: &[[Matrix3<f64>; N]; N]) -> Vec<f64> {
    let m = 3 * N;
    let mut out = vec![0.0; m * m];
    for i in 0..m {
        for j in 0..m {
            out[i * m + j] = h[i / 3][j / 3][(i % 3, j % 3)];
        }
    }
    out
}

/// The flattened gradient of element derivatives.
pub fn flat<const N: usize>(g: &[Vector3<f64>; N]) -> Vec<f64> {
    g.iter().flat_map(|v| v.iter().copied()).collect()
}

// ---------------------------------------------------------------------------------------------------------

/// `E = k / 2 (l - L)^2 / L` on every mesh edge, `l = |x1 - x0|`; hand-derived as well.
pub struct EdgeSpring {
    pub edges: Vec<[u32; 2]>,
    pub rest: Vec<f64>,
    pub k: f64,
    /// Drops the geometric stiffness from the hand Hessian: a deliberate bug for the checker to find.
    pub broken_hand_hessian: bool,
}

impl EdgeSpring {
    pub fn new(mesh: &TriMesh, k: f64) -> EdgeSpring {
        let edges = mesh.edges().vertices().to_vec();
        let p = mesh.positions();
        let rest = edges
            .iter()
            .map(|&[a, b]| (p[b as usize] - p[a as usize]).norm())
            .collect();
        EdgeSpring {
            edges,
            rest,
            k,
            broken_hand_hessian: false,
        }
    }
}

impl ElementEnergy<2> for EdgeSpring {
    fn name(&self) -> &'static str {
        "test-spring"
    }
    fn num_elements(&self) -> usize {
        self.edges.len()
    }
    fn element_vertices(&self, e: usize) -> [u32; 2] {
        self.edges[e]
    }
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 2]) -> T {
        let d = x[1] - x[0];
        let l = d.dot(&d).sqrt();
        let s = l - T::from(self.rest[e]);
        s * s * (0.5 * self.k / self.rest[e])
    }
}

impl HandDerived<2> for EdgeSpring {
    fn hand_gradient(&self, e: usize, x: &[Vector3<f64>; 2]) -> (f64, [Vector3<f64>; 2]) {
        let d = x[1] - x[0];
        let l = d.norm();
        let (rest, k) = (self.rest[e], self.k);
        let g = d * (k * (l - rest) / (rest * l));
        (0.5 * k * (l - rest).powi(2) / rest, [-g, g])
    }

    fn hand_hessian(&self, e: usize, x: &[Vector3<f64>; 2]) -> ElementDerivatives<2> {
        let (value, gradient) = self.hand_gradient(e, x);
        let d = x[1] - x[0];
        let l = d.norm();
        let (rest, k) = (self.rest[e], self.k);
        let uu = d * d.transpose() / (l * l);
        let geometric = if self.broken_hand_hessian {
            0.0
        } else {
            (l - rest) / l
        };
        let h = (uu + (Matrix3::identity() - uu) * geometric) * (k / rest);
        ElementDerivatives {
            value,
            gradient,
            hessian: [[h, -h], [-h, h]],
        }
    }
}

// ---------------------------------------------------------------------------------------------------------

/// St.Venant-Kirchhoff triangle, `E = A (mu |G|^2 + lambda / 2 tr(G)^2)`, `G = (F^T F - I) / 2`,
/// `F = [x1 - x0, x2 - x0] Dm^-1` (3 x 2) from the material coordinates; reduced coordinates `q = vec(F)`
/// (column-major: `q[3c + i] = F[i, c]`).
pub struct TriangleStvk {
    pub triangles: Vec<[u32; 3]>,
    pub dm_inv: Vec<Matrix2<f64>>,
    pub area: Vec<f64>,
    pub lambda: f64,
    pub mu: f64,
    /// Scales the reduced map's Jacobian: a deliberate bug for the checker to find.
    pub jacobian_scale: f64,
}

impl TriangleStvk {
    pub fn new(mesh: &TriMesh, lambda: f64, mu: f64) -> TriangleStvk {
        let uv = mesh.uv().expect("grid has material coordinates");
        let triangles = mesh.triangles().to_vec();
        let mut dm_inv = Vec::new();
        let mut area = Vec::new();
        for t in &triangles {
            let [a, b, c] = t.map(|i| uv[i as usize]);
            let dm = Matrix2::from_columns(&[b - a, c - a]);
            area.push(0.5 * dm.determinant().abs());
            dm_inv.push(dm.try_inverse().expect("non-degenerate"));
        }
        TriangleStvk {
            triangles,
            dm_inv,
            area,
            lambda,
            mu,
            jacobian_scale: 1.0,
        }
    }

    fn coefficients(&self, e: usize) -> [[f64; 2]; 3] {
        let d = &self.dm_inv[e];
        let c = |col: usize| [-(d[(0, col)] + d[(1, col)]), d[(0, col)], d[(1, col)]];
        let (c0, c1) = (c(0), c(1));
        [[c0[0], c1[0]], [c0[1], c1[1]], [c0[2], c1[2]]]
    }
}

impl ElementEnergy<3> for TriangleStvk {
    fn name(&self) -> &'static str {
        "test-stvk"
    }
    fn num_elements(&self) -> usize {
        self.triangles.len()
    }
    fn element_vertices(&self, e: usize) -> [u32; 3] {
        self.triangles[e]
    }
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> T {
        self.reduced_energy(e, &self.reduced_coordinates(e, x))
    }
}

impl ReducedEnergy<3, 6> for TriangleStvk {
    fn reduced_coordinates<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> SVector<T, 6> {
        let c = self.coefficients(e);
        SVector::from_fn(|k, _| {
            let (i, col) = (k % 3, k / 3);
            x[0][i] * c[0][col] + x[1][i] * c[1][col] + x[2][i] * c[2][col]
        })
    }

    fn reduced_energy<T: Scalar>(&self, e: usize, q: &SVector<T, 6>) -> T {
        // G = (F^T F - I) / 2, F columns f0 = q[0..3], f1 = q[3..6].
        let dot = |a: usize, b: usize| q[a] * q[b] + q[a + 1] * q[b + 1] + q[a + 2] * q[b + 2];
        let g00 = (dot(0, 0) - T::one()) * 0.5;
        let g11 = (dot(3, 3) - T::one()) * 0.5;
        let g01 = dot(0, 3) * 0.5;
        let tr = g00 + g11;
        let frob = g00 * g00 + g11 * g11 + g01 * g01 * 2.0;
        (frob * self.mu + tr * tr * (0.5 * self.lambda)) * self.area[e]
    }

    fn reduced_map(&self, e: usize, x: &[Vector3<f64>; 3]) -> ReducedMap<3, 6> {
        let c = self.coefficients(e);
        ReducedMap {
            q: self.reduced_coordinates(e, x),
            jacobian: std::array::from_fn(|k| {
                let (i, col) = (k % 3, k / 3);
                std::array::from_fn(|a| {
                    let mut v = Vector3::zeros();
                    v[i] = c[a][col] * self.jacobian_scale;
                    v
                })
            }),
            hessian: None,
        }
    }
}

// ---------------------------------------------------------------------------------------------------------

/// `E = k_e (theta - theta_0)^2` on every hinge, `theta` the signed dihedral angle between the normals
/// of faces A = (x0, x1, x2) and B = (x1, x0, x3), `k_e = k |e_0|^2 / (A_A + A_B)` from the rest state.
/// Reduced coordinate `q = theta`, whose Jacobian and Hessian come from num-dual in 12 variables.
pub struct DihedralHinge {
    pub hinges: Vec<[u32; 4]>,
    pub rest_angle: Vec<f64>,
    pub stiffness: Vec<f64>,
}

pub fn dihedral<T: Scalar>(x: &[Vector3<T>; 4]) -> T {
    let e = x[1] - x[0];
    let na = e.cross(&(x[2] - x[0]));
    let nb = (x[3] - x[0]).cross(&e);
    let len = e.dot(&e).sqrt();
    na.cross(&nb).dot(&e).atan2(na.dot(&nb) * len)
}

impl DihedralHinge {
    pub fn new(mesh: &TriMesh, rest: &[Vector3<f64>], k: f64) -> DihedralHinge {
        let hinges: Vec<[u32; 4]> = mesh
            .hinges()
            .as_slice()
            .iter()
            .map(|h| h.vertices)
            .collect();
        let rest_angle = hinges
            .iter()
            .map(|h| dihedral(&h.map(|v| rest[v as usize])))
            .collect();
        let stiffness = hinges
            .iter()
            .map(|h| {
                let x = h.map(|v| rest[v as usize]);
                let e = x[1] - x[0];
                let areas = 0.5 * (e.cross(&(x[2] - x[0])).norm() + e.cross(&(x[3] - x[0])).norm());
                k * e.norm_squared() / areas
            })
            .collect();
        DihedralHinge {
            hinges,
            rest_angle,
            stiffness,
        }
    }
}

impl ElementEnergy<4> for DihedralHinge {
    fn name(&self) -> &'static str {
        "test-hinge"
    }
    fn num_elements(&self) -> usize {
        self.hinges.len()
    }
    fn element_vertices(&self, e: usize) -> [u32; 4] {
        self.hinges[e]
    }
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 4]) -> T {
        self.reduced_energy(e, &self.reduced_coordinates(e, x))
    }
}

impl ReducedEnergy<4, 1> for DihedralHinge {
    fn reduced_coordinates<T: Scalar>(&self, _e: usize, x: &[Vector3<T>; 4]) -> SVector<T, 1> {
        SVector::from([dihedral(x)])
    }

    fn reduced_energy<T: Scalar>(&self, e: usize, q: &SVector<T, 1>) -> T {
        let d = q[0] - T::from(self.rest_angle[e]);
        d * d * self.stiffness[e]
    }

    fn reduced_map(&self, _e: usize, x: &[Vector3<f64>; 4]) -> ReducedMap<4, 1> {
        let flat = SVector::<f64, 12>::from_fn(|i, _| x[i / 3][i % 3]);
        let (theta, g, h) = num_dual::hessian(
            |y: SVector<Dual2SVec64<12>, 12>| {
                dihedral(&std::array::from_fn(|a| {
                    Vector3::new(y[3 * a], y[3 * a + 1], y[3 * a + 2])
                }))
            },
            &flat,
        );
        ReducedMap {
            q: SVector::from([theta]),
            jacobian: [std::array::from_fn(|a| {
                Vector3::new(g[3 * a], g[3 * a + 1], g[3 * a + 2])
            })],
            hessian: Some(Box::new([std::array::from_fn(|a| {
                std::array::from_fn(|b| Matrix3::from_fn(|i, j| h[(3 * a + i, 3 * b + j)]))
            })])),
        }
    }
}

// ---------------------------------------------------------------------------------------------------------

/// `E = m g z` per vertex (`g = 9.81 m/s^2` downwards along `-z`); hand-derived.
pub struct VertexGravity {
    pub mass: Vec<f64>,
}

impl VertexGravity {
    pub fn new(mesh: &TriMesh, density: f64) -> VertexGravity {
        let mut mass = vec![0.0; mesh.num_vertices()];
        for t in 0..mesh.num_triangles() {
            for &v in &mesh.triangles()[t] {
                mass[v as usize] += density * mesh.triangle_area(t) / 3.0;
            }
        }
        VertexGravity { mass }
    }
}

impl ElementEnergy<1> for VertexGravity {
    fn name(&self) -> &'static str {
        "test-gravity"
    }
    fn num_elements(&self) -> usize {
        self.mass.len()
    }
    fn element_vertices(&self, e: usize) -> [u32; 1] {
        [e as u32]
    }
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 1]) -> T {
        x[0].z * (self.mass[e] * 9.81)
    }
    fn is_internal(&self) -> bool {
        false
    }
}

impl HandDerived<1> for VertexGravity {
    fn hand_gradient(&self, e: usize, x: &[Vector3<f64>; 1]) -> (f64, [Vector3<f64>; 1]) {
        let w = self.mass[e] * 9.81;
        (x[0].z * w, [Vector3::new(0.0, 0.0, w)])
    }

    fn hand_hessian(&self, e: usize, x: &[Vector3<f64>; 1]) -> ElementDerivatives<1> {
        let (value, gradient) = self.hand_gradient(e, x);
        ElementDerivatives {
            value,
            gradient,
            hessian: [[Matrix3::zeros()]],
        }
    }
}

// ---------------------------------------------------------------------------------------------------------

/// Wraps a term and returns `+inf` for one element.
pub struct Poisoned<E> {
    pub inner: Arc<E>,
    pub element: usize,
}

impl<E: ElementEnergy<N>, const N: usize> ElementEnergy<N> for Poisoned<E> {
    fn name(&self) -> &'static str {
        "poisoned"
    }
    fn num_elements(&self) -> usize {
        self.inner.num_elements()
    }
    fn element_vertices(&self, e: usize) -> [u32; N] {
        self.inner.element_vertices(e)
    }
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; N]) -> T {
        if e == self.element {
            T::from(f64::INFINITY)
        } else {
            self.inner.element_energy(e, x)
        }
    }
}

/// A spring whose kernel takes the length through `re()`: AD sees a constant, finite differences do
/// not. The classic AD bug (differentiating through a value taken out of the dual number).
pub struct DetachedSpring(pub EdgeSpring);

impl ElementEnergy<2> for DetachedSpring {
    fn name(&self) -> &'static str {
        "detached-spring"
    }
    fn num_elements(&self) -> usize {
        self.0.num_elements()
    }
    fn element_vertices(&self, e: usize) -> [u32; 2] {
        self.0.element_vertices(e)
    }
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 2]) -> T {
        let d = x[1] - x[0];
        let l = d.dot(&d).sqrt();
        // The bug: the stiffness factor l / L is detached from the derivative.
        let detached = T::from(drape_energy::scalar::re(l) / self.0.rest[e]);
        let s = l - T::from(self.0.rest[e]);
        s * s * detached * (0.5 * self.0.k / self.0.rest[e])
    }
}
