//! [`OneRingFd`]: derivatives by central differences of the energy, local to each vertex or element.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use drape_energy::{ElementDerivatives, ElementEnergy};
use drape_mesh::Csr;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::assemble::{self, Base, Kernel, gather};
use crate::energy::{Energy, Method, TermStats};
use crate::error::{BuildError, EvalError, Quantity};
use crate::pattern::HessianSink;
use crate::projection::Projection;
use crate::stencil::{Stencil, SupportedStencil};

/// Default relative gradient step, `eps^(1/3)` (about `6.06e-6`): balances truncation `~ h^2` against
/// round-off `~ eps E / h` for a central difference.
pub const GRADIENT_STEP: f64 = 6.055_454_452_393_343e-6;

/// Default relative Hessian step, `eps^(1/4)` (about `1.22e-4`): balances truncation `~ h^2` against
/// round-off `~ eps E / h^2` for a second difference.
pub const HESSIAN_STEP: f64 = 1.220_703_125e-4;

/// Vertices per parallel task of the one-ring gradient.
const VERTEX_CHUNK: usize = 256;

/// Finite differences that touch only what a perturbation changes.
///
/// **Gradient.** Vertex `v`'s gradient is the central difference of the energy of the elements that
/// contain `v` (its one-ring, from a vertex-to-element table built once from the term's own stencils):
///
/// ```text
/// dE/dx_vk ~ sum_{e ∋ v} [E_e(x + h_v u_k) - E_e(x - h_v u_k)] / (x_vk^+ - x_vk^-),
/// ```
///
/// with `u_k` the unit vector of coordinate `k` of `v` and `x_vk^+ - x_vk^-` the step actually
/// represented in floating point. Elements away from `v` would contribute exactly zero, so they are not
/// evaluated: the whole gradient costs `6 sum_v deg(v) = 6 N n_elements` element evaluations, linear in
/// the mesh, instead of the `O(n^2)` of perturbing one coordinate and re-summing everything.
///
/// **Step.** `h_v = s L_v` with `s =` [`GRADIENT_STEP`] `= eps^(1/3)` by default and `L_v` the mean, over
/// `v`'s elements, of each element's mean distance between its vertices in the reference configuration
/// given at construction. The error model is `|err| ~ h^2 |E'''| / 6 + eps |E_v| / h`: truncation falls
/// with `h^2`, round-off grows like `1/h`, with `E_v` the energy of the one-ring only (not of the whole
/// mesh: a second advantage of local differences). With `E''' ~ E / L^3` the optimum is `h ~ eps^(1/3) L`,
/// a relative error near `eps^(2/3) ~ 4e-11`. A vertex term (`N = 1`, no distances) uses the diagonal of
/// the reference bounding box.
///
/// **Hessian.** Element by element, by second differences of the element energy with
/// `h_e = s' L_e` (`s' =` [`HESSIAN_STEP`] `= eps^(1/4)`): `(E(+h u_i) - 2 E + E(-h u_i)) / h^2` on the
/// diagonal, `(E(++) - E(+-) - E(-+) + E(--)) / 4h^2` off it; truncation `~ h^2`, round-off
/// `~ eps E / h^2`, best error near `eps^(1/2)`. `1 + 2M + 2M(M-1)` evaluations per element
/// (`M = 3N`: 163 for a triangle, 289 for a hinge). Scattered like any other element Hessian, so
/// implicit integrators can run on finite differences for experiments.
///
/// Every element evaluation is counted ([`OneRingFd::evaluations`]), so tests can check the cost per
/// vertex without timing.
pub struct OneRingFd<E, const N: usize> {
    base: Base<E, N>,
    incidence: Csr,
    element_scale: Vec<f64>,
    vertex_scale: Vec<f64>,
    gradient_step: f64,
    hessian_step: f64,
    evaluations: AtomicU64,
}

impl<E: ElementEnergy<N>, const N: usize> std::fmt::Debug for OneRingFd<E, N> {
    /// The adapter, its term's name and size (the term itself need not be `Debug`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OneRingFd")
            .field("term", &self.base.term.name())
            .field("elements", &self.base.term.num_elements())
            .finish()
    }
}

impl<E: ElementEnergy<N>, const N: usize> OneRingFd<E, N>
where
    Stencil<N>: SupportedStencil<N>,
{
    /// Wraps `term`; `reference` (the rest positions of the mesh) sets the length scales of the steps.
    ///
    /// # Errors
    /// [`BuildError::VertexOutOfRange`] when an element references a vertex beyond `reference`.
    pub fn new(term: Arc<E>, reference: &[Vector3<f64>]) -> Result<OneRingFd<E, N>, BuildError> {
        let n = reference.len();
        for e in 0..term.num_elements() {
            if let Some(&v) = term.element_vertices(e).iter().find(|&&v| v as usize >= n) {
                return Err(BuildError::VertexOutOfRange {
                    term: term.name(),
                    element: e,
                    vertex: v,
                    num_vertices: n,
                });
            }
        }
        let fallback = bounding_box_diagonal(reference);
        let element_scale: Vec<f64> = (0..term.num_elements())
            .map(|e| {
                let x = gather(reference, &term.element_vertices(e));
                let (mut sum, mut count) = (0.0, 0usize);
                for a in 0..N {
                    for b in a + 1..N {
                        sum += (x[a] - x[b]).norm();
                        count += 1;
                    }
                }
                if count > 0 && sum > 0.0 {
                    sum / count as f64
                } else {
                    fallback
                }
            })
            .collect();
        let incidence = Csr::from_pairs(
            n,
            (0..term.num_elements() as u32).flat_map(|e| {
                let v = term.element_vertices(e as usize);
                // A vertex named twice in one stencil gets the element once.
                (0..N)
                    .filter(move |&a| !v[..a].contains(&v[a]))
                    .map(move |a| (v[a], e))
            }),
        );
        let vertex_scale = (0..n)
            .map(|v| {
                let row = incidence.row(v);
                if row.is_empty() {
                    fallback
                } else {
                    row.iter().map(|&e| element_scale[e as usize]).sum::<f64>() / row.len() as f64
                }
            })
            .collect();
        Ok(OneRingFd {
            base: Base::new(term),
            incidence,
            element_scale,
            vertex_scale,
            gradient_step: GRADIENT_STEP,
            hessian_step: HESSIAN_STEP,
            evaluations: AtomicU64::new(0),
        })
    }

    /// The same adapter with other relative steps `s` (gradient) and `s'` (Hessian).
    ///
    /// # Errors
    /// [`BuildError::InvalidOption`] unless `0 < s, s' <= 0.1`.
    pub fn with_steps(mut self, gradient: f64, hessian: f64) -> Result<Self, BuildError> {
        for (what, value) in [
            ("one-ring FD gradient step", gradient),
            ("one-ring FD Hessian step", hessian),
        ] {
            if !(value.is_finite() && value > 0.0 && value <= 0.1) {
                return Err(BuildError::InvalidOption {
                    what,
                    value,
                    allowed: "a relative step in (0, 0.1]",
                });
            }
        }
        self.gradient_step = gradient;
        self.hessian_step = hessian;
        Ok(self)
    }

    /// The wrapped term.
    pub fn term(&self) -> &Arc<E> {
        &self.base.term
    }

    /// The number of element energy evaluations since construction or the last reset.
    pub fn evaluations(&self) -> u64 {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// Sets the evaluation counter to zero.
    pub fn reset_evaluations(&self) {
        self.evaluations.store(0, Ordering::Relaxed);
    }

    /// `L_v`: the length scale of vertex `v`'s steps (m).
    pub fn vertex_scale(&self, v: usize) -> f64 {
        self.vertex_scale[v]
    }

    /// `L_e`: the length scale of element `e`'s Hessian steps (m).
    pub fn element_scale(&self, e: usize) -> f64 {
        self.element_scale[e]
    }

    /// Rejects positions that do not cover the term's vertices.
    pub(crate) fn check_positions(&self, x: &[Vector3<f64>]) -> Result<(), EvalError> {
        self.base.check(x, None)
    }

    /// The number of vertices of the reference configuration.
    pub fn num_reference_vertices(&self) -> usize {
        self.incidence.rows()
    }

    /// The elements that contain vertex `v`, ascending.
    pub fn vertex_elements(&self, v: usize) -> &[u32] {
        if v < self.incidence.rows() {
            self.incidence.row(v)
        } else {
            &[]
        }
    }

    /// The one-ring central-difference gradient at vertex `v` with relative step `s` (`h_v = s L_v`).
    ///
    /// # Errors
    /// [`EvalError::NonFinite`] (quantity `gradient`) naming the first element of the one-ring whose
    /// energy at a perturbed configuration is not finite.
    pub fn vertex_gradient(
        &self,
        v: usize,
        x: &[Vector3<f64>],
        relative_step: f64,
    ) -> Result<Vector3<f64>, EvalError> {
        self.base.check(x, None)?;
        let mut count = 0u64;
        let g = self.vertex_gradient_unchecked(v, x, relative_step, &mut count);
        self.evaluations.fetch_add(count, Ordering::Relaxed);
        g
    }

    fn vertex_gradient_unchecked(
        &self,
        v: usize,
        x: &[Vector3<f64>],
        relative_step: f64,
        count: &mut u64,
    ) -> Result<Vector3<f64>, EvalError> {
        let term = &*self.base.term;
        let elements = self.vertex_elements(v);
        if elements.is_empty() {
            return Ok(Vector3::zeros());
        }
        let h = relative_step * self.vertex_scale[v];
        let mut g = Vector3::zeros();
        for k in 0..3 {
            let (plus, minus) = (x[v][k] + h, x[v][k] - h);
            let mut diff = 0.0;
            for &e in elements {
                let e = e as usize;
                let verts = term.element_vertices(e);
                let mut xp = gather(x, &verts);
                let mut xm = xp;
                for a in 0..N {
                    if verts[a] as usize == v {
                        xp[a][k] = plus;
                        xm[a][k] = minus;
                    }
                }
                let (ep, em) = (term.element_energy(e, &xp), term.element_energy(e, &xm));
                *count += 2;
                if !(ep.is_finite() && em.is_finite()) {
                    return Err(self.base.non_finite(e, Quantity::Gradient));
                }
                diff += ep - em;
            }
            g[k] = diff / (plus - minus);
        }
        Ok(g)
    }

    /// Adds the one-ring gradient of every vertex, with relative step `s`, in parallel over vertices
    /// (each vertex writes only its own entries, so the result is the same on any number of threads).
    fn add_one_ring_gradient(
        &self,
        x: &[Vector3<f64>],
        gradient: &mut [f64],
        relative_step: f64,
    ) -> Result<(), EvalError> {
        let rows = self.incidence.rows().min(x.len());
        let results: Vec<Result<u64, EvalError>> = gradient[..3 * rows]
            .par_chunks_mut(3 * VERTEX_CHUNK)
            .enumerate()
            .map(|(c, out)| {
                let mut count = 0u64;
                for (i, gv) in out.chunks_exact_mut(3).enumerate() {
                    let v = c * VERTEX_CHUNK + i;
                    let g = self.vertex_gradient_unchecked(v, x, relative_step, &mut count)?;
                    gv[0] += g.x;
                    gv[1] += g.y;
                    gv[2] += g.z;
                }
                Ok(count)
            })
            .collect();
        let mut total = 0;
        for r in results {
            total += r?;
        }
        self.evaluations.fetch_add(total, Ordering::Relaxed);
        Ok(())
    }

    #[inline]
    fn energy(&self, e: usize, x: &[Vector3<f64>; N]) -> f64 {
        self.base.term.element_energy(e, x)
    }

    /// Element-local central-difference gradient with step `h = s L_e`.
    fn element_fd_gradient(&self, e: usize, x: &[Vector3<f64>; N]) -> [Vector3<f64>; N] {
        let h = self.gradient_step * self.element_scale[e];
        let mut g = [Vector3::zeros(); N];
        for a in 0..N {
            for k in 0..3 {
                let (mut xp, mut xm) = (*x, *x);
                xp[a][k] += h;
                xm[a][k] -= h;
                g[a][k] = (self.energy(e, &xp) - self.energy(e, &xm)) / (xp[a][k] - xm[a][k]);
            }
        }
        self.evaluations.fetch_add(6 * N as u64, Ordering::Relaxed);
        g
    }

    /// Element-local second differences with step `h = s' L_e`.
    fn element_fd_hessian(&self, e: usize, x: &[Vector3<f64>; N]) -> (f64, [[Matrix3<f64>; N]; N]) {
        let h = self.hessian_step * self.element_scale[e];
        let m = 3 * N;
        let f0 = self.energy(e, x);
        let shifted = |moves: &[(usize, f64)]| {
            let mut y = *x;
            for &(i, d) in moves {
                y[i / 3][i % 3] += d;
            }
            y
        };
        // Actual half-steps as represented: (x_i + h) - (x_i - h) = 2 h_i.
        let hi: Vec<f64> = (0..m)
            .map(|i| {
                let xi = x[i / 3][i % 3];
                ((xi + h) - (xi - h)) * 0.5
            })
            .collect();
        let mut hess = [[Matrix3::zeros(); N]; N];
        for i in 0..m {
            let fp = self.energy(e, &shifted(&[(i, h)]));
            let fm = self.energy(e, &shifted(&[(i, -h)]));
            hess[i / 3][i / 3][(i % 3, i % 3)] = (fp - 2.0 * f0 + fm) / (hi[i] * hi[i]);
            for j in i + 1..m {
                let fpp = self.energy(e, &shifted(&[(i, h), (j, h)]));
                let fpm = self.energy(e, &shifted(&[(i, h), (j, -h)]));
                let fmp = self.energy(e, &shifted(&[(i, -h), (j, h)]));
                let fmm = self.energy(e, &shifted(&[(i, -h), (j, -h)]));
                let hij = ((fpp - fpm) - (fmp - fmm)) / (4.0 * hi[i] * hi[j]);
                hess[i / 3][j / 3][(i % 3, j % 3)] = hij;
                hess[j / 3][i / 3][(j % 3, i % 3)] = hij;
            }
        }
        self.evaluations
            .fetch_add((1 + 2 * m + 2 * m * (m - 1)) as u64, Ordering::Relaxed);
        (f0, hess)
    }
}

/// The diagonal of the bounding box of `x` (1 if it is a point or empty).
fn bounding_box_diagonal(x: &[Vector3<f64>]) -> f64 {
    let Some(first) = x.first() else {
        return 1.0;
    };
    let (mut lo, mut hi) = (*first, *first);
    for p in x {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let d = (hi - lo).norm();
    if d > 0.0 && d.is_finite() { d } else { 1.0 }
}

impl<E: ElementEnergy<N>, const N: usize> Kernel<N> for OneRingFd<E, N>
where
    Stencil<N>: SupportedStencil<N>,
{
    type Term = E;

    fn base(&self) -> &Base<E, N> {
        &self.base
    }

    fn gradient(&self, e: usize, x: &[Vector3<f64>; N]) -> (f64, [Vector3<f64>; N]) {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        (self.energy(e, x), self.element_fd_gradient(e, x))
    }

    fn hessian(&self, e: usize, x: &[Vector3<f64>; N]) -> ElementDerivatives<N> {
        let (value, hessian) = self.element_fd_hessian(e, x);
        ElementDerivatives {
            value,
            gradient: self.element_fd_gradient(e, x),
            hessian,
        }
    }
}

impl<E: ElementEnergy<N>, const N: usize> Energy for OneRingFd<E, N>
where
    Stencil<N>: SupportedStencil<N>,
{
    fn name(&self) -> &'static str {
        self.base.term.name()
    }

    fn method(&self) -> Method {
        Method::OneRingFd
    }

    fn is_internal(&self) -> bool {
        self.base.term.is_internal()
    }

    fn num_elements(&self) -> usize {
        self.base.term.num_elements()
    }

    fn stencil_len(&self) -> usize {
        N
    }

    fn scalar_slots(&self) -> u32 {
        self.base.term.scalar_slots()
    }

    fn element_vertices(&self, e: usize, out: &mut [u32]) {
        out.copy_from_slice(&self.base.term.element_vertices(e));
    }

    fn value(&self, x: &[Vector3<f64>]) -> Result<f64, EvalError> {
        let v = assemble::value(&self.base, x)?;
        self.evaluations
            .fetch_add(self.base.term.num_elements() as u64, Ordering::Relaxed);
        Ok(v)
    }

    /// The one-ring gradient (see the type's documentation) and the energy.
    fn add_gradient(&self, x: &[Vector3<f64>], gradient: &mut [f64]) -> Result<f64, EvalError> {
        self.base.check(x, Some(gradient))?;
        let value = self.value(x)?;
        self.add_one_ring_gradient(x, gradient, self.gradient_step)?;
        Ok(value)
    }

    /// The one-ring gradient, exactly as [`Energy::add_gradient`] gives it, and the element-local
    /// second-difference Hessian.
    fn add_hessian(
        &self,
        x: &[Vector3<f64>],
        gradient: &mut [f64],
        hessian: HessianSink<'_>,
        projection: Projection,
    ) -> Result<TermStats, EvalError> {
        self.base.check(x, Some(gradient))?;
        let stats = assemble::hessian(self, x, None, hessian, projection)?;
        self.add_one_ring_gradient(x, gradient, self.gradient_step)?;
        Ok(stats)
    }

    fn element_derivatives(
        &self,
        e: usize,
        x: &[Vector3<f64>],
        gradient: &mut [f64],
        hessian: &mut [f64],
    ) -> Result<f64, EvalError> {
        assemble::element_derivatives(self, e, x, gradient, hessian)
    }
}
