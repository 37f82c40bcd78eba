//! The loops every element-local adapter shares: gather, evaluate in parallel, check, project, scatter.
//!
//! ## Determinism
//! Elements are evaluated in parallel, but every sum is formed in one fixed order that does not depend on
//! the number of threads, so results are identical bit for bit on any pool:
//!
//! * per-element results depend only on the element;
//! * energies are summed in element order within fixed chunks of [`CHUNK`] elements, and the chunk sums
//!   in chunk order (the same association in [`value`], [`gradient`] and [`hessian`], so the three return
//!   the same energy to the last bit);
//! * gradients and Hessian blocks are scattered by one thread in element order.
//!
//! The scatter is pipelined: elements are processed in waves of [`WAVE`]; while the pool evaluates wave
//! `w`, one task scatters wave `w - 1` from the other half of a double buffer (`rayon::join`). The buffer
//! is kept by the adapter between calls, so an evaluation allocates nothing proportional to the mesh.

use std::sync::{Mutex, MutexGuard};

use drape_energy::{ElementDerivatives, ElementEnergy};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::energy::TermStats;
use crate::error::{EvalError, Quantity};
use crate::pattern::HessianSink;
use crate::projection::Projection;
use crate::stencil::{Stencil, SupportedStencil};

/// Elements per parallel task and per partial energy sum. Fixed: results must not depend on it varying.
pub const CHUNK: usize = 64;

/// Elements per pipeline wave (a multiple of [`CHUNK`]).
pub const WAVE: usize = 64 * CHUNK;

/// An element-local differentiation: value, gradient and Hessian of one element from its positions.
pub(crate) trait Kernel<const N: usize>: Sync {
    type Term: ElementEnergy<N>;

    fn base(&self) -> &Base<Self::Term, N>;

    fn gradient(&self, e: usize, x: &[Vector3<f64>; N]) -> (f64, [Vector3<f64>; N]);

    fn hessian(&self, e: usize, x: &[Vector3<f64>; N]) -> ElementDerivatives<N>;

    /// [`Kernel::hessian`] written into `out` (every field overwritten). Kernels whose derivatives are
    /// large (`N = 9`: 6 KB) override it to build them in place instead of moving them.
    #[inline]
    fn hessian_into(&self, e: usize, x: &[Vector3<f64>; N], out: &mut ElementDerivatives<N>) {
        *out = self.hessian(e, x);
    }
}

#[derive(Clone, Copy)]
pub(crate) struct GradSlot<const N: usize> {
    value: f64,
    gradient: [Vector3<f64>; N],
}

#[derive(Clone, Copy)]
pub(crate) struct HessSlot<const N: usize> {
    d: ElementDerivatives<N>,
    bad: Option<Quantity>,
    projected: bool,
}

/// What every adapter holds: the term, the highest vertex it references, and reusable scratch.
pub(crate) struct Base<E, const N: usize> {
    pub term: std::sync::Arc<E>,
    /// The largest vertex id any element references (`None` for a term without elements).
    pub max_vertex: Option<u32>,
    grad_scratch: Mutex<Vec<GradSlot<N>>>,
    hess_scratch: Mutex<Vec<HessSlot<N>>>,
}

impl<E: ElementEnergy<N>, const N: usize> Base<E, N> {
    pub fn new(term: std::sync::Arc<E>) -> Base<E, N> {
        let max_vertex = (0..term.num_elements())
            .flat_map(|e| term.element_vertices(e))
            .max();
        Base {
            term,
            max_vertex,
            grad_scratch: Mutex::new(Vec::new()),
            hess_scratch: Mutex::new(Vec::new()),
        }
    }

    /// Rejects positions that do not cover the term's vertices and gradients of the wrong length.
    pub fn check(&self, x: &[Vector3<f64>], gradient: Option<&[f64]>) -> Result<(), EvalError> {
        if let Some(m) = self.max_vertex
            && m as usize >= x.len()
        {
            return Err(EvalError::TooFewVertices {
                term: self.term.name(),
                needed_max: m,
                found: x.len(),
            });
        }
        if let Some(g) = gradient
            && g.len() != 3 * x.len()
        {
            return Err(EvalError::LengthMismatch {
                term: self.term.name(),
                what: "gradient",
                expected: 3 * x.len(),
                found: g.len(),
            });
        }
        Ok(())
    }

    pub fn non_finite(&self, e: usize, what: Quantity) -> EvalError {
        EvalError::NonFinite {
            term: self.term.name(),
            element: e,
            vertices: self.term.element_vertices(e).to_vec(),
            what,
        }
    }
}

/// The positions of element `e`'s vertices, in local order.
#[inline]
pub(crate) fn gather<const N: usize>(x: &[Vector3<f64>], v: &[u32; N]) -> [Vector3<f64>; N] {
    std::array::from_fn(|a| x[v[a] as usize])
}

/// Energies summed in element order inside chunks of [`CHUNK`], chunk sums in chunk order.
struct ChunkedSum {
    total: f64,
    partial: f64,
    n: usize,
}

impl ChunkedSum {
    fn new(n: usize) -> ChunkedSum {
        ChunkedSum {
            total: 0.0,
            partial: 0.0,
            n,
        }
    }

    #[inline]
    fn add(&mut self, e: usize, v: f64) {
        self.partial += v;
        if (e + 1) % CHUNK == 0 || e + 1 == self.n {
            self.total += self.partial;
            self.partial = 0.0;
        }
    }
}

/// The energy of a term: elements in parallel, summed in the fixed chunked order.
pub(crate) fn value<E: ElementEnergy<N>, const N: usize>(
    base: &Base<E, N>,
    x: &[Vector3<f64>],
) -> Result<f64, EvalError> {
    base.check(x, None)?;
    let term = &*base.term;
    let n = term.num_elements();
    let chunks: Vec<Result<f64, usize>> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut s = 0.0;
            for e in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let v = term.element_energy(e, &gather(x, &term.element_vertices(e)));
                if !v.is_finite() {
                    return Err(e);
                }
                s += v;
            }
            Ok(s)
        })
        .collect();
    let mut total = 0.0;
    for c in chunks {
        total += c.map_err(|e| base.non_finite(e, Quantity::Energy))?;
    }
    Ok(total)
}

/// Locks `scratch` if it is free, else hands out a fresh buffer (a concurrent call on the same adapter).
fn scratch_buffer<'a, S>(
    scratch: &'a Mutex<Vec<S>>,
    fallback: &'a mut Vec<S>,
) -> ScratchGuard<'a, S> {
    match scratch.try_lock() {
        Ok(g) => ScratchGuard::Locked(g),
        Err(_) => ScratchGuard::Local(fallback),
    }
}

enum ScratchGuard<'a, S> {
    Locked(MutexGuard<'a, Vec<S>>),
    Local(&'a mut Vec<S>),
}

impl<S> ScratchGuard<'_, S> {
    fn get(&mut self) -> &mut Vec<S> {
        match self {
            ScratchGuard::Locked(g) => g,
            ScratchGuard::Local(v) => v,
        }
    }
}

/// Evaluates `compute(e, slot)` for all `n` elements in parallel waves and feeds the slots to `consume`
/// in element order, overlapping the consumption of one wave with the evaluation of the next.
fn pipeline<S, C, P>(
    n: usize,
    scratch: &Mutex<Vec<S>>,
    empty: S,
    compute: C,
    mut consume: P,
) -> Result<(), EvalError>
where
    S: Copy + Send + Sync,
    C: Fn(usize, &mut S) + Sync,
    P: FnMut(usize, &S) -> Result<(), EvalError> + Send,
{
    if n == 0 {
        return Ok(());
    }
    let mut fallback = Vec::new();
    let mut guard = scratch_buffer(scratch, &mut fallback);
    let buf = guard.get();
    let wave = WAVE.min(n);
    if buf.len() < 2 * wave {
        buf.resize(2 * wave, empty);
    }
    let (mut cur, mut prev) = buf[..2 * wave].split_at_mut(wave);
    let waves = n.div_ceil(wave);
    for w in 0..=waves {
        let next = (w < waves).then(|| w * wave..((w + 1) * wave).min(n));
        let done = (w > 0).then(|| (w - 1) * wave..(w * wave).min(n));
        let compute = &compute;
        let consume = &mut consume;
        let (_, result) = rayon::join(
            || {
                if let Some(r) = next {
                    cur[..r.len()]
                        .par_chunks_mut(CHUNK)
                        .enumerate()
                        .for_each(|(c, slots)| {
                            for (k, s) in slots.iter_mut().enumerate() {
                                compute(r.start + c * CHUNK + k, s);
                            }
                        });
                }
            },
            || match done {
                Some(r) => prev[..r.len()]
                    .iter()
                    .enumerate()
                    .try_for_each(|(k, s)| consume(r.start + k, s)),
                None => Ok(()),
            },
        );
        result?;
        std::mem::swap(&mut cur, &mut prev);
    }
    Ok(())
}

#[inline]
fn all_finite<const N: usize>(g: &[Vector3<f64>; N]) -> bool {
    g.iter().all(|v| v.iter().all(|c| c.is_finite()))
}

#[inline]
fn all_finite_blocks<const N: usize>(h: &[[Matrix3<f64>; N]; N]) -> bool {
    h.iter()
        .all(|row| row.iter().all(|b| b.iter().all(|c| c.is_finite())))
}

/// Adds the gradient of every element into `gradient` and returns the energy.
pub(crate) fn gradient<K: Kernel<N>, const N: usize>(
    kernel: &K,
    x: &[Vector3<f64>],
    gradient: &mut [f64],
) -> Result<f64, EvalError> {
    let base = kernel.base();
    base.check(x, Some(gradient))?;
    let term = &*base.term;
    let n = term.num_elements();
    let mut sum = ChunkedSum::new(n);
    let empty = GradSlot {
        value: 0.0,
        gradient: [Vector3::zeros(); N],
    };
    pipeline(
        n,
        &base.grad_scratch,
        empty,
        |e, slot| {
            let (value, g) = kernel.gradient(e, &gather(x, &term.element_vertices(e)));
            *slot = GradSlot { value, gradient: g };
        },
        |e, slot| {
            if !slot.value.is_finite() {
                return Err(base.non_finite(e, Quantity::Energy));
            }
            if !all_finite(&slot.gradient) {
                return Err(base.non_finite(e, Quantity::Gradient));
            }
            sum.add(e, slot.value);
            for (&v, g) in term.element_vertices(e).iter().zip(&slot.gradient) {
                let d = &mut gradient[3 * v as usize..3 * v as usize + 3];
                d[0] += g.x;
                d[1] += g.y;
                d[2] += g.z;
            }
            Ok(())
        },
    )?;
    Ok(sum.total)
}

/// Adds the Hessian of every element (projected as asked) through `sink` and, unless `gradient` is
/// `None`, its gradient; returns the energy and the number of projected elements.
pub(crate) fn hessian<K: Kernel<N>, const N: usize>(
    kernel: &K,
    x: &[Vector3<f64>],
    mut gradient: Option<&mut [f64]>,
    mut sink: HessianSink<'_>,
    projection: Projection,
) -> Result<TermStats, EvalError>
where
    Stencil<N>: SupportedStencil<N>,
{
    let base = kernel.base();
    base.check(x, gradient.as_deref())?;
    let term = &*base.term;
    let n = term.num_elements();
    if !sink.covers(n, N) {
        return Err(EvalError::LengthMismatch {
            term: term.name(),
            what: "Hessian element offsets (built for another term?)",
            expected: n,
            found: sink.elements(),
        });
    }
    let mut sum = ChunkedSum::new(n);
    let mut projected = 0;
    let empty = HessSlot {
        d: ElementDerivatives::zero(),
        bad: None,
        projected: false,
    };
    pipeline(
        n,
        &base.hess_scratch,
        empty,
        |e, slot| {
            let d = &mut slot.d;
            let xs = gather(x, &term.element_vertices(e));
            kernel.hessian_into(e, &xs, d);
            let bad = if !d.value.is_finite() {
                Some(Quantity::Energy)
            } else if !all_finite(&d.gradient) {
                Some(Quantity::Gradient)
            } else if !all_finite_blocks(&d.hessian) {
                Some(Quantity::Hessian)
            } else {
                None
            };
            slot.projected = bad.is_none()
                && crate::projection::project_element(&mut d.hessian, &xs, projection);
            slot.bad = bad;
        },
        |e, slot| {
            if let Some(what) = slot.bad {
                return Err(base.non_finite(e, what));
            }
            sum.add(e, slot.d.value);
            projected += slot.projected as usize;
            let v = term.element_vertices(e);
            if let Some(g) = gradient.as_deref_mut() {
                for (&v, ga) in v.iter().zip(&slot.d.gradient) {
                    let d = &mut g[3 * v as usize..3 * v as usize + 3];
                    d[0] += ga.x;
                    d[1] += ga.y;
                    d[2] += ga.z;
                }
            }
            sink.scatter(e, &v, &slot.d.hessian);
            Ok(())
        },
    )?;
    Ok(TermStats {
        energy: sum.total,
        projected,
    })
}

/// One element's derivatives in dense local layout (see [`Energy::element_derivatives`]).
///
/// [`Energy::element_derivatives`]: crate::Energy::element_derivatives
pub(crate) fn element_derivatives<K: Kernel<N>, const N: usize>(
    kernel: &K,
    e: usize,
    x: &[Vector3<f64>],
    gradient: &mut [f64],
    hessian: &mut [f64],
) -> Result<f64, EvalError> {
    let base = kernel.base();
    let term = &*base.term;
    if e >= term.num_elements() {
        return Err(EvalError::NoSuchElement {
            term: term.name(),
            element: e,
            count: term.num_elements(),
        });
    }
    let v = term.element_vertices(e);
    if let Some(&m) = v.iter().find(|&&v| v as usize >= x.len()) {
        return Err(EvalError::TooFewVertices {
            term: term.name(),
            needed_max: m,
            found: x.len(),
        });
    }
    let m = 3 * N;
    for (what, len, expected) in [
        ("element gradient", gradient.len(), m),
        ("element Hessian", hessian.len(), m * m),
    ] {
        if len != expected {
            return Err(EvalError::LengthMismatch {
                term: term.name(),
                what,
                expected,
                found: len,
            });
        }
    }
    let d = kernel.hessian(e, &gather(x, &v));
    if !d.value.is_finite() {
        return Err(base.non_finite(e, Quantity::Energy));
    }
    if !all_finite(&d.gradient) {
        return Err(base.non_finite(e, Quantity::Gradient));
    }
    if !all_finite_blocks(&d.hessian) {
        return Err(base.non_finite(e, Quantity::Hessian));
    }
    for i in 0..m {
        gradient[i] = d.gradient[i / 3][i % 3];
        for j in 0..m {
            hessian[i * m + j] = d.hessian[i / 3][j / 3][(i % 3, j % 3)];
        }
    }
    Ok(d.value)
}

/// The `Energy` methods every element-local adapter shares; `$method` is its [`Method`](crate::Method).
macro_rules! element_local_energy {
    ($method:expr) => {
        fn name(&self) -> &'static str {
            self.base.term.name()
        }

        fn method(&self) -> $crate::Method {
            $method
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

        fn value(&self, x: &[nalgebra::Vector3<f64>]) -> Result<f64, $crate::EvalError> {
            $crate::assemble::value(&self.base, x)
        }

        fn add_gradient(
            &self,
            x: &[nalgebra::Vector3<f64>],
            gradient: &mut [f64],
        ) -> Result<f64, $crate::EvalError> {
            $crate::assemble::gradient(self, x, gradient)
        }

        fn add_hessian(
            &self,
            x: &[nalgebra::Vector3<f64>],
            gradient: &mut [f64],
            hessian: $crate::HessianSink<'_>,
            projection: $crate::Projection,
        ) -> Result<$crate::TermStats, $crate::EvalError> {
            $crate::assemble::hessian(self, x, Some(gradient), hessian, projection)
        }

        fn element_derivatives(
            &self,
            e: usize,
            x: &[nalgebra::Vector3<f64>],
            gradient: &mut [f64],
            hessian: &mut [f64],
        ) -> Result<f64, $crate::EvalError> {
            $crate::assemble::element_derivatives(self, e, x, gradient, hessian)
        }
    };
}

pub(crate) use element_local_energy;
