//! The one trait every energy term implements, and the optional faster forms a term may add.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::scalar::Scalar;

/// A sum of per-element energies over fixed-size stencils of `N` vertices: `N = 1` (vertex terms such as
/// gravity), `2` (edges, springs), `3` (triangles, membranes) or `4` (hinges, bending).
///
/// An element says, in code, which global vertices it touches ([`element_vertices`]) and in which order
/// its kernel ([`element_energy`]) reads them: `x[k]` is the position of `element_vertices(e)[k]`. That
/// pair is the only place where local becomes global; assembly reads it, never a comment.
///
/// The kernel is generic over [`Scalar`], so that the same source line gives the `f64` value and, through
/// num-dual, the exact gradient and Hessian. Rest data (areas, inverse rest edge matrices, rest angles,
/// rest lengths) is computed once when the term is built and read by the kernel.
///
/// Units: energy in joules when positions are in metres and parameters in SI. Sign: the gradient of the
/// energy is minus the force.
///
/// [`element_vertices`]: ElementEnergy::element_vertices
/// [`element_energy`]: ElementEnergy::element_energy
pub trait ElementEnergy<const N: usize>: Send + Sync {
    /// The term's kind, as a scene file names it (`"stvk"`, `"hinge"`, `"springs"`, ...).
    fn name(&self) -> &'static str;

    /// The number of elements.
    fn num_elements(&self) -> usize;

    /// The global vertex ids of element `e`, in the order [`ElementEnergy::element_energy`] reads them.
    fn element_vertices(&self, e: usize) -> [u32; N];

    /// The energy of element `e` when its vertices are at `x` (local order).
    ///
    /// Returns `+inf` (never NaN) for a configuration that has no valid energy, for instance a collapsed
    /// triangle under a neo-Hookean law; the differentiating layer reports it as such to the caller.
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; N]) -> T;

    /// Whether the term is internal: invariant under rigid motions, so its forces sum to zero. External
    /// potentials (gravity) return `false`.
    fn is_internal(&self) -> bool {
        true
    }

    /// The local slots (bit `a` for slot `a` of [`ElementEnergy::element_vertices`]) whose node is a
    /// scalar unknown held in `.x`: the energy never reads that node's `.y`, `.z`, in every element.
    /// drape-forces then stores one Hessian row and column for the node instead of three. Default none;
    /// [`MidedgeBending`](crate::MidedgeBending) declares its three director slots.
    fn scalar_slots(&self) -> u32 {
        0
    }
}

/// Value, gradient and Hessian of one element, in its local vertex order.
///
/// `gradient[a] = dE/dx_a` (a 3-vector, minus the force on local vertex `a`), `hessian[a][b] =
/// d^2E / dx_a dx_b` (a 3x3 block; `hessian[b][a]` is its transpose).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElementDerivatives<const N: usize> {
    pub value: f64,
    pub gradient: [Vector3<f64>; N],
    pub hessian: [[Matrix3<f64>; N]; N],
}

impl<const N: usize> ElementDerivatives<N> {
    /// All zero.
    pub fn zero() -> Self {
        ElementDerivatives {
            value: 0.0,
            gradient: [Vector3::zeros(); N],
            hessian: [[Matrix3::zeros(); N]; N],
        }
    }
}

/// An element energy that depends on the positions only through `R` reduced coordinates:
/// `E(x) = psi(q)`, `q = phi(x)`. Membranes depend on `x` only through the deformation gradient `F`
/// (`R = 6`, `phi` affine), the discrete-shells hinge only through its dihedral angle (`R = 1`).
///
/// The point is speed with the same definition: AD then runs in `R` variables instead of `3N`, and the
/// chain rule gives `grad_x E = J^T grad_q psi` and `H_x = J^T H_q J + sum_k (dpsi/dq_k) d^2 q_k/dx^2`,
/// with `J = dq/dx`. A term implementing this trait must define `element_energy` as
/// `reduced_energy(e, &reduced_coordinates(e, x))`, so that plain and reduced AD differentiate one
/// function (the tests compare them).
pub trait ReducedEnergy<const N: usize, const R: usize>: ElementEnergy<N> {
    /// `q = phi(x)`, generic so that plain AD differentiates through it.
    fn reduced_coordinates<T: Scalar>(&self, e: usize, x: &[Vector3<T>; N]) -> SVector<T, R>;

    /// `psi(q)`: the element energy as a function of the reduced coordinates.
    fn reduced_energy<T: Scalar>(&self, e: usize, q: &SVector<T, R>) -> T;

    /// `phi` and its derivatives at `x`, in `f64` (hand-derived or closed form: this is where the speed
    /// comes from). `hessian` is `None` when `phi` is affine.
    fn reduced_map(&self, e: usize, x: &[Vector3<f64>; N]) -> ReducedMap<N, R>;
}

/// `hessians[k][a][b] = d^2 q_k / dx_a dx_b`: the 3 x 3 blocks of each reduced coordinate's Hessian.
pub type MapHessians<const N: usize, const R: usize> = [[[Matrix3<f64>; N]; N]; R];

/// `q = phi(x)` with its Jacobian and, for a non-affine map, its Hessians.
#[derive(Clone, Debug)]
pub struct ReducedMap<const N: usize, const R: usize> {
    /// The reduced coordinates.
    pub q: SVector<f64, R>,
    /// `jacobian[k][a] = dq_k / dx_a`.
    pub jacobian: [[Vector3<f64>; N]; R],
    /// `hessian[k][a][b] = d^2 q_k / dx_a dx_b`; `None` when `phi` is affine (all zero).
    pub hessian: Option<Box<MapHessians<N, R>>>,
}

/// Hand-derived value, gradient and Hessian: a third opinion beside AD and finite differences, for terms
/// whose derivatives are short enough to check by eye (springs, gravity, quadratic bending).
pub trait HandDerived<const N: usize>: ElementEnergy<N> {
    /// Value and gradient of element `e`.
    fn hand_gradient(&self, e: usize, x: &[Vector3<f64>; N]) -> (f64, [Vector3<f64>; N]);

    /// Value, gradient and Hessian of element `e`.
    fn hand_hessian(&self, e: usize, x: &[Vector3<f64>; N]) -> ElementDerivatives<N>;
}

/// The most local nodes one [`SparseCoordinate`] can depend on.
pub const SPARSE_SLOTS: usize = 5;

/// The number of slot pairs `s <= t` of a [`SparseCoordinate`]: its stored Hessian blocks.
pub const SPARSE_PAIRS: usize = SPARSE_SLOTS * (SPARSE_SLOTS + 1) / 2;

/// One reduced coordinate `q_k` with the few local nodes it depends on: the compact form of one row of a
/// [`ReducedMap`] for stencils where each coordinate touches few of the `N` nodes (midedge bending:
/// `N = 9`, each coordinate 5 nodes).
///
/// `q_k` depends on local nodes `slots[..len]` (distinct), with `gradient[s] = dq_k / dx_{slots[s]}` and
/// the Hessian blocks `d^2 q_k / dx_{slots[s]} dx_{slots[t]}` for `s <= t < len` stored once
/// ([`SparseCoordinate::hessian`], [`SparseCoordinate::set_hessian`]; the block `(t, s)` is the
/// transpose; zero blocks where it is affine). Entries beyond `len` are ignored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SparseCoordinate {
    pub slots: [u8; SPARSE_SLOTS],
    pub len: usize,
    pub gradient: [Vector3<f64>; SPARSE_SLOTS],
    /// The blocks `s <= t`, row by row: `(0, 0), (0, 1), .., (0, 4), (1, 1), ..`.
    pub upper: [Matrix3<f64>; SPARSE_PAIRS],
}

impl SparseCoordinate {
    /// A coordinate that depends on nothing (all derivatives zero).
    pub fn empty() -> SparseCoordinate {
        SparseCoordinate {
            slots: [0; SPARSE_SLOTS],
            len: 0,
            gradient: [Vector3::zeros(); SPARSE_SLOTS],
            upper: [Matrix3::zeros(); SPARSE_PAIRS],
        }
    }

    /// The index in [`SparseCoordinate::upper`] of the pair `s <= t`.
    #[inline]
    pub const fn pair(s: usize, t: usize) -> usize {
        s * SPARSE_SLOTS - s * (s + 1) / 2 + t
    }

    /// The Hessian block `d^2 q / dx_{slots[s]} dx_{slots[t]}`, either order.
    #[inline]
    pub fn hessian(&self, s: usize, t: usize) -> Matrix3<f64> {
        if s <= t {
            self.upper[Self::pair(s, t)]
        } else {
            self.upper[Self::pair(t, s)].transpose()
        }
    }

    /// Sets the Hessian block `(s, t)` (and so its transpose `(t, s)`).
    #[inline]
    pub fn set_hessian(&mut self, s: usize, t: usize, block: Matrix3<f64>) {
        if s <= t {
            self.upper[Self::pair(s, t)] = block;
        } else {
            self.upper[Self::pair(t, s)] = block.transpose();
        }
    }
}

/// `q = phi(x)` with one [`SparseCoordinate`] per reduced coordinate: the same content as a
/// [`ReducedMap`] without its `R x N x N` dense Hessian blocks (at `N = 9`: 81 blocks, 5.8 KB, per
/// coordinate, against 15 here).
#[derive(Clone, Debug)]
pub struct SparseReducedMap<const R: usize> {
    /// The reduced coordinates.
    pub q: SVector<f64, R>,
    /// Each coordinate's local derivatives.
    pub coordinates: [SparseCoordinate; R],
}

impl<const R: usize> SparseReducedMap<R> {
    /// The map of a configuration without energy: `q` NaN, no coordinate depending on anything. Also
    /// the starting point a map is filled into (built in place: `[SparseCoordinate::empty(); R]` would
    /// copy a 1.2 KB value `R - 1` times).
    #[inline]
    pub fn invalid() -> SparseReducedMap<R> {
        SparseReducedMap {
            q: SVector::repeat(f64::NAN),
            coordinates: std::array::from_fn(|_| SparseCoordinate::empty()),
        }
    }

    /// Makes this the map of a configuration without energy ([`SparseReducedMap::invalid`]) without
    /// rebuilding it.
    #[inline]
    pub fn invalidate(&mut self) {
        self.q.fill(f64::NAN);
        for c in &mut self.coordinates {
            c.len = 0;
        }
    }

    /// The dense [`ReducedMap`] of the same map (for the generic reduced-AD path and for tests).
    pub fn to_dense<const N: usize>(&self) -> ReducedMap<N, R> {
        let mut jacobian = [[Vector3::zeros(); N]; R];
        let mut hessian = Box::new([[[Matrix3::zeros(); N]; N]; R]);
        for (k, c) in self.coordinates.iter().enumerate() {
            for s in 0..c.len {
                jacobian[k][c.slots[s] as usize] += c.gradient[s];
            }
            for s in 0..c.len {
                for t in 0..c.len {
                    hessian[k][c.slots[s] as usize][c.slots[t] as usize] += c.hessian(s, t);
                }
            }
        }
        ReducedMap {
            q: self.q,
            jacobian,
            hessian: Some(hessian),
        }
    }
}

/// The chain rule's first-order part for a sparse map: `h += J^T H_q J` on the upper blocks (`a <= b`
/// by node), `coordinates[k]` being `q_k`'s nodes and its gradient on each (`grad_{x_a} q_k`). Shared by
/// drape-forces' `SparseReducedAd` and the terms that fuse the chain rule with their map
/// ([`SparseReducedEnergy::fused_element_into`]). Finish with [`mirror_upper`].
#[inline]
pub fn add_sparse_gauss_newton<const N: usize, const R: usize>(
    coordinates: [(&[u8], &[Vector3<f64>]); R],
    hq: &SMatrix<f64, R, R>,
    h: &mut [[Matrix3<f64>; N]; N],
) {
    // W_l = sum_k H_q[k, l] J_k as dense columns over the N nodes
    let mut w = [[Vector3::zeros(); N]; R];
    for (k, (slots, gradient)) in coordinates.iter().enumerate() {
        for (&a, j) in slots.iter().zip(gradient.iter()) {
            for l in 0..R {
                w[l][a as usize] += j * hq[(k, l)];
            }
        }
    }
    for (l, (slots, gradient)) in coordinates.iter().enumerate() {
        for (&b, j) in slots.iter().zip(gradient.iter()) {
            let b = b as usize;
            let jt = j.transpose();
            // block (a, b) of W_l J_l^T for a <= b: the sum over l is symmetric, so its upper blocks
            // are all that is needed
            for a in 0..=b {
                h[a][b] += w[l][a] * jt;
            }
        }
    }
}

/// Sets every block below the diagonal to the transpose of its mirror above: `h[b][a] = h[a][b]^T`,
/// `a < b`.
#[inline]
pub fn mirror_upper<const N: usize>(h: &mut [[Matrix3<f64>; N]; N]) {
    for a in 1..N {
        let (upper, lower) = h.split_at_mut(a);
        for (b, row) in upper.iter().enumerate() {
            lower[0][b] = row[a].transpose();
        }
    }
}

/// A [`ReducedEnergy`] whose map is sparse: each reduced coordinate depends on a few of the element's
/// nodes. [`sparse_reduced_map`](SparseReducedEnergy::sparse_reduced_map) must describe the same map as
/// [`reduced_map`](ReducedEnergy::reduced_map) (implement one through the other, e.g.
/// `reduced_map = sparse_reduced_map(..).to_dense()`); drape-forces' `SparseReducedAd` chains it without
/// forming dense blocks.
pub trait SparseReducedEnergy<const N: usize, const R: usize>: ReducedEnergy<N, R> {
    /// `phi` and its local derivatives at `x`, in `f64`.
    fn sparse_reduced_map(&self, e: usize, x: &[Vector3<f64>; N]) -> SparseReducedMap<R>;

    /// `phi` and its gradients at `x` (the Hessian blocks are not read): what an energy + gradient
    /// evaluation needs. Must give the same `q` and gradients as
    /// [`sparse_reduced_map`](SparseReducedEnergy::sparse_reduced_map); the default is that map. Override
    /// it where the Hessian blocks are the bulk of the map's cost.
    fn sparse_reduced_jacobian(&self, e: usize, x: &[Vector3<f64>; N]) -> SparseReducedMap<R> {
        self.sparse_reduced_map(e, x)
    }

    /// The element's value, gradient and Hessian by the same chain rule as the map, fused with it:
    /// `psi(q)` gives `(psi, grad psi, Hess psi)` at the term's `q` (drape-forces passes AD of
    /// [`reduced_energy`](ReducedEnergy::reduced_energy)), and the term writes
    /// `grad = J^T grad psi`, `Hess = J^T (Hess psi) J + sum_k (d psi / d q_k) Hess q_k` into `out`
    /// (every field) without storing the map. A term overrides it where its `Hess q_k` are sums of a few
    /// products whose scale it can fold in before forming blocks (and whose shared factors it can form
    /// once); it must agree with the map path to rounding, and write `psi`'s value with zero derivatives
    /// where `q` is invalid. Returns `false` (the default: not provided), and drape-forces then chains
    /// [`sparse_reduced_map`](SparseReducedEnergy::sparse_reduced_map).
    #[inline]
    fn fused_element_into<P>(
        &self,
        e: usize,
        x: &[Vector3<f64>; N],
        psi: P,
        out: &mut ElementDerivatives<N>,
    ) -> bool
    where
        P: FnOnce(&SVector<f64, R>) -> (f64, SVector<f64, R>, SMatrix<f64, R, R>),
    {
        let _ = (e, x, psi, out);
        false
    }
}
