//! The free-DOF linear system: pinned DOFs eliminated, pattern and symbolic factorisation built once.
//!
//! The potential's Hessian is the upper triangle of a `3n x 3n` matrix in CSC form with `u32` indices,
//! its diagonal the last entry of each column. [`ReducedSystem::new`] keeps the columns and rows of the
//! free DOFs only, renumbered, in the same order, so the reduced matrix is again upper CSC with the
//! diagonal last; it remembers for every reduced entry the index of the Hessian value it copies (`src`).
//! A refill is then one gather plus a diagonal add, `O(nnz)`, no search, no allocation. The Cholesky
//! symbolic analysis (the fill-reducing ordering of [`crate::ordering`], elimination tree, supernodes)
//! runs once, on first use, and re-stores the matrix permuted, in the triangle the factor reads; the
//! numeric factor is written into a buffer owned here and reused by every Newton iteration of every step.

use std::time::{Duration, Instant};

use drape_forces::HessianPattern;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::error::IntegrateError;
use crate::ordering::{self, Ordering, Permutation};
use crate::pins::Pins;

/// Which linear solver a Newton iteration uses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum SolverKind {
    /// faer's sparse supernodal Cholesky `L L^T`, the ordering of the integrator's `ordering` parameter,
    /// symbolic analysis once per model, the numeric factor buffer reused. Exact; a non-positive pivot
    /// triggers regularise-and-retry.
    #[default]
    Cholesky,
    /// Conjugate gradients with a Jacobi (diagonal) preconditioner, stopped when
    /// `|r| <= tolerance |b|` or after `max_iterations`. Memory `O(nnz(A))`; slower than Cholesky on
    /// cloth systems at the sizes measured (docs/performance.md), but needs no factor. Negative
    /// curvature met (`p^T A p <= 0`) is treated like a failed factorisation (regularise and retry).
    ConjugateGradient {
        /// Relative residual tolerance.
        tolerance: f64,
        /// Iteration limit.
        max_iterations: usize,
    },
    /// Inexact Newton on a reused Cholesky factor (docs/integrators.md, "Reusing the factor"): a Newton
    /// iteration that holds a factor of an earlier matrix (an earlier iteration's or an earlier step's)
    /// solves by conjugate gradients preconditioned with it, to the relative residual of an
    /// Eisenstat-Walker forcing term, and refactors (then solves directly, exactly) only when CG needs
    /// more than `max_iterations` or meets negative curvature. A single linear solve per step
    /// (Baraff-Witkin) asks for the relative residual `1e-10`. Same ordering, regularisation and answer
    /// tolerances as [`SolverKind::Cholesky`]; fewer factorisations.
    ReusedCholesky {
        /// CG iterations allowed on a held factor before it is refactored (deterministic: a fixed bound,
        /// never a timing).
        max_iterations: usize,
        /// The largest forcing term `eta_max` (`0 < eta_max < 1`): the relative residual the first
        /// Newton iteration of a step accepts.
        forcing_max: f64,
    },
}

impl SolverKind {
    /// [`SolverKind::ReusedCholesky`]'s defaults: 12 CG iterations, `eta_max = 0.1`.
    pub const REUSED_CHOLESKY: SolverKind = SolverKind::ReusedCholesky {
        max_iterations: 12,
        forcing_max: 0.1,
    };

    /// Checks the solver's parameters.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidParameter`] naming the parameter.
    pub fn validate(&self) -> Result<(), IntegrateError> {
        let bad = |parameter, value: f64, allowed| {
            Err(IntegrateError::InvalidParameter {
                parameter,
                value,
                allowed,
            })
        };
        match *self {
            SolverKind::Cholesky => Ok(()),
            SolverKind::ConjugateGradient {
                tolerance,
                max_iterations,
            } => {
                if !(tolerance > 0.0 && tolerance < 1.0) {
                    return bad(
                        "conjugate gradient tolerance",
                        tolerance,
                        "0 < tolerance < 1",
                    );
                }
                if max_iterations == 0 {
                    return bad("conjugate gradient max_iterations", 0.0, ">= 1");
                }
                Ok(())
            }
            SolverKind::ReusedCholesky {
                max_iterations,
                forcing_max,
            } => {
                if !(forcing_max > 0.0 && forcing_max < 1.0) {
                    return bad(
                        "reused cholesky forcing_max",
                        forcing_max,
                        "0 < eta_max < 1",
                    );
                }
                if max_iterations == 0 {
                    return bad("reused cholesky max_iterations", 0.0, ">= 1");
                }
                Ok(())
            }
        }
    }

    /// Whether this solver factors the matrix (and so reads the ordering).
    pub fn factors(&self) -> bool {
        !matches!(self, SolverKind::ConjugateGradient { .. })
    }
}

struct Cholesky {
    symbolic: SymbolicCholesky<u32>,
    l_values: Vec<f64>,
    mem: MemBuffer,
    factored: bool,
    /// The ordering the stored matrix is permuted by (`Metis` or `Amd`).
    ordering: Ordering,
}

/// What the symbolic analysis chose and cost, for reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FactorInfo {
    /// The ordering used (`Metis` or `Amd`, `Auto` resolved).
    pub ordering: Ordering,
    /// Unknowns of the factored system.
    pub dim: usize,
    /// Stored entries of the system matrix (one triangle).
    pub matrix_entries: usize,
    /// Stored entries of the Cholesky factor `L` (faer's supernodal `len_val`, 8 bytes each).
    pub factor_entries: usize,
    /// Multiply-adds of one numeric factorisation, `sum_j c_j^2` over the columns of `L` (`c_j` the
    /// column's entries below the diagonal): what the factorisation's time follows.
    pub factor_flops: f64,
    /// The time of the ordering and the symbolic analysis together (once per model).
    pub analysis_time: Duration,
}

/// `sum_j c_j^2` over the columns of the factor `symbolic` describes, `c_j` the column's entries
/// below the diagonal (a supernode of `k` columns over `r` rows below its diagonal block has
/// `c = k - 1 - i + r` in its column `i`).
pub(crate) fn factor_flops(symbolic: &SymbolicCholesky<u32>) -> f64 {
    match symbolic.raw() {
        SymbolicCholeskyRaw::Supernodal(s) => (0..s.n_supernodes())
            .map(|n| {
                let k = (s.supernode_end()[n] - s.supernode_begin()[n]) as f64;
                let r = (s.col_ptr_for_row_idx()[n + 1] - s.col_ptr_for_row_idx()[n]) as f64;
                // sum_{i=0}^{k-1} (r + i)^2
                k * r * r + r * k * (k - 1.0) + (k - 1.0) * k * (2.0 * k - 1.0) / 6.0
            })
            .sum(),
        SymbolicCholeskyRaw::Simplicial(s) => s
            .col_ptr()
            .windows(2)
            .map(|w| ((w[1] - w[0]) as f64 - 1.0).powi(2))
            .sum(),
    }
}

/// The free-DOF matrix `A = D + H_ff` (D diagonal), its pattern built once.
///
/// The matrix is stored already permuted by the fill-reducing ordering and in the triangle the factor
/// reads (lower for faer's supernodal factor, upper for its simplicial one), so a numeric factorisation
/// reads the stored values as they are: no permutation and no transpose per Newton iteration. Until the
/// first analysis the storage is the free DOFs' natural order, upper triangle. The public methods take
/// and return vectors in the natural (caller's) order; only the right-hand side and the solution are
/// permuted, `O(n)` per solve.
pub(crate) struct ReducedSystem {
    dim: usize,
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    /// For each stored entry, the index of the full Hessian value it copies.
    src: Vec<u32>,
    values: Vec<f64>,
    /// The position of each stored column's diagonal entry.
    diag_pos: Vec<u32>,
    /// The node (vertex or director) of each unknown, in the natural order.
    node: Vec<u32>,
    /// The stored order (`fwd[stored] = natural`); `None` is the natural order.
    perm: Option<Permutation>,
    /// The lower triangle is stored (else the upper).
    lower: bool,
    cholesky: Option<Cholesky>,
    info: Option<FactorInfo>,
    /// A right-hand side in the stored order.
    work: Vec<f64>,
    cg: CgBuffers,
}

#[derive(Default)]
struct CgBuffers {
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    inv_diag: Vec<f64>,
}

impl ReducedSystem {
    /// The reduced pattern of `pattern` over the free DOFs of `pins`.
    pub fn new(pattern: &HessianPattern, pins: &Pins) -> ReducedSystem {
        let n = pattern.num_vertices();
        let full_col_ptr = pattern.col_ptr();
        let full_row_idx = pattern.row_idx();
        // full DOF -> reduced DOF (u32::MAX for pinned)
        let mut reduced = vec![u32::MAX; 3 * n];
        let dofs = pins.free_dofs();
        for (k, &d) in dofs.iter().enumerate() {
            reduced[d as usize] = k as u32;
        }
        let dim = dofs.len();
        let mut col_ptr = Vec::with_capacity(dim + 1);
        col_ptr.push(0u32);
        let mut row_idx = Vec::new();
        let mut src = Vec::new();
        for &full_col in dofs {
            let (a, b) = (
                full_col_ptr[full_col as usize] as usize,
                full_col_ptr[full_col as usize + 1] as usize,
            );
            // Only a scalar node's unused DOFs have no column, and `Model` pins them structurally.
            debug_assert!(
                b > a,
                "free DOF {full_col} has no column in the Hessian pattern"
            );
            for k in a..b {
                let r = reduced[full_row_idx[k] as usize];
                if r != u32::MAX {
                    row_idx.push(r);
                    src.push(k as u32);
                }
            }
            col_ptr.push(row_idx.len() as u32);
        }
        let values = vec![0.0; row_idx.len()];
        // upper triangle, rows ascending: the diagonal is last
        let diag_pos = col_ptr[1..].iter().map(|&e| e - 1).collect();
        let node = dofs.iter().map(|&d| d / 3).collect();
        ReducedSystem {
            dim,
            col_ptr,
            row_idx,
            src,
            values,
            diag_pos,
            node,
            perm: None,
            lower: false,
            cholesky: None,
            info: None,
            work: Vec::new(),
            cg: CgBuffers::default(),
        }
    }

    /// The number of unknowns (the free DOFs).
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The stored entries of one triangle.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The last symbolic analysis's choices and cost (`None` before the first).
    pub fn info(&self) -> Option<FactorInfo> {
        self.info
    }

    /// The natural index of stored unknown `j`.
    #[inline]
    fn natural(&self, j: usize) -> usize {
        self.perm.as_ref().map_or(j, |p| p.fwd[j] as usize)
    }

    /// `A = H_ff + diag(d) + shift * diag(s)`: `hessian` the full Hessian values, `d` and `s` per reduced
    /// DOF in the natural order (`s` may be empty when `shift == 0`).
    pub fn fill(&mut self, hessian: &[f64], d: &[f64], shift: f64, s: &[f64]) {
        for (v, &k) in self.values.iter_mut().zip(&self.src) {
            *v = hessian[k as usize];
        }
        for j in 0..self.dim {
            let c = self.natural(j);
            let diag = self.diag_pos[j] as usize;
            self.values[diag] += d[c];
            if shift != 0.0 {
                self.values[diag] += shift * s[c];
            }
        }
    }

    /// The diagonal of the current `A`, in the natural order.
    pub fn diagonal(&self, out: &mut Vec<f64>) {
        out.clear();
        out.resize(self.dim, 0.0);
        for j in 0..self.dim {
            out[self.natural(j)] = self.values[self.diag_pos[j] as usize];
        }
    }

    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, u32> {
        SymbolicSparseColMatRef::new_checked(self.dim, self.dim, &self.col_ptr, None, &self.row_idx)
    }

    /// Re-stores the matrix (pattern, sources and values) in the order `to` (`None`: natural) and the
    /// triangle `lower`, each column's rows ascending.
    fn restore(&mut self, to: Option<Permutation>, lower: bool) {
        let n = self.dim;
        let map = |k: u32| -> u32 {
            let c = self.perm.as_ref().map_or(k, |p| p.fwd[k as usize]);
            to.as_ref().map_or(c, |p| p.inv[c as usize])
        };
        let mut col_ptr = vec![0u32; n + 1];
        for j in 0..n {
            let b = map(j as u32);
            for &i in &self.row_idx[self.col_ptr[j] as usize..self.col_ptr[j + 1] as usize] {
                let a = map(i);
                let col = if lower { a.min(b) } else { a.max(b) };
                col_ptr[col as usize + 1] += 1;
            }
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        let mut next: Vec<u32> = col_ptr[..n].to_vec();
        let mut entries = vec![(0u32, 0u32, 0.0f64); self.row_idx.len()];
        for j in 0..n {
            let b = map(j as u32);
            for k in self.col_ptr[j] as usize..self.col_ptr[j + 1] as usize {
                let a = map(self.row_idx[k]);
                let (row, col) = if lower {
                    (a.max(b), a.min(b))
                } else {
                    (a.min(b), a.max(b))
                };
                let slot = &mut next[col as usize];
                entries[*slot as usize] = (row, self.src[k], self.values[k]);
                *slot += 1;
            }
        }
        for j in 0..n {
            entries[col_ptr[j] as usize..col_ptr[j + 1] as usize].sort_unstable_by_key(|e| e.0);
        }
        self.row_idx.clear();
        self.src.clear();
        self.values.clear();
        for &(r, s, v) in &entries {
            self.row_idx.push(r);
            self.src.push(s);
            self.values.push(v);
        }
        self.diag_pos = (0..n)
            .map(|j| {
                if lower {
                    col_ptr[j]
                } else {
                    col_ptr[j + 1] - 1
                }
            })
            .collect();
        debug_assert!(
            (0..n).all(|j| self.row_idx[self.diag_pos[j] as usize] == j as u32),
            "every column stores its diagonal"
        );
        self.col_ptr = col_ptr;
        self.perm = to;
        self.lower = lower;
    }

    /// Orders the unknowns by `ordering` and runs the symbolic analysis, unless the last analysis used
    /// the same ordering. The stored matrix (values included) is permuted to the new order.
    pub fn analyse(&mut self, ordering: Ordering) -> Result<(), IntegrateError> {
        let resolved = ordering.resolve(self.dim);
        if self
            .cholesky
            .as_ref()
            .is_some_and(|c| c.ordering == resolved)
        {
            return Ok(());
        }
        let start = Instant::now();
        self.cholesky = None;
        if self.perm.is_some() || self.lower {
            // orderings are computed on the natural order (a node's unknowns consecutive)
            self.restore(None, false);
        }
        let perm = ordering::permutation(resolved, &self.col_ptr, &self.row_idx, &self.node)?;
        self.restore(Some(perm.clone()), false);
        // then the elimination tree's postorder, for faer's supernodes
        let post = ordering::postorder(&self.col_ptr, &self.row_idx);
        let perm = Permutation::from_fwd(post.iter().map(|&p| perm.fwd[p as usize]).collect());
        self.restore(Some(perm.clone()), false);
        let symbolic = factorize_symbolic_cholesky(
            self.symbolic(),
            Side::Upper,
            SymmetricOrdering::Identity,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| IntegrateError::Solver {
            solver: "cholesky",
            step: None,
            reason: format!("symbolic analysis failed ({e:?}): the system is too large for memory"),
        })?;
        if matches!(symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_)) {
            // the supernodal factor reads the lower triangle
            self.restore(Some(perm), true);
        }
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let l_values = vec![0.0; symbolic.len_val()];
        let mem = MemBuffer::new(req);
        self.info = Some(FactorInfo {
            ordering: resolved,
            dim: self.dim,
            matrix_entries: self.nnz(),
            factor_entries: symbolic.len_val(),
            factor_flops: factor_flops(&symbolic),
            analysis_time: start.elapsed(),
        });
        self.cholesky = Some(Cholesky {
            symbolic,
            l_values,
            mem,
            factored: false,
            ordering: resolved,
        });
        Ok(())
    }

    /// Factorises the current `A` (analysing it first under `ordering` if needed); `Ok(false)` when a
    /// pivot is not positive (the matrix is not positive definite).
    pub fn factor(&mut self, ordering: Ordering) -> Result<bool, IntegrateError> {
        self.analyse(ordering)?;
        let dim = self.dim;
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(dim, dim, &self.col_ptr, None, &self.row_idx),
            &self.values,
        );
        let side = if self.lower { Side::Lower } else { Side::Upper };
        let chol = self.cholesky.as_mut().expect("analysed above");
        let stack = MemStack::new(&mut chol.mem);
        let result = chol.symbolic.factorize_numeric_llt::<f64>(
            &mut chol.l_values,
            a,
            side,
            Default::default(),
            Par::Seq,
            stack,
            Default::default(),
        );
        match result {
            Ok(_) => {
                chol.factored = true;
                Ok(true)
            }
            Err(faer::linalg::solvers::LltError::NonPositivePivot { .. }) => {
                chol.factored = false;
                Ok(false)
            }
        }
    }

    /// Copies `b` (natural order) into the stored-order work buffer.
    fn gather(&mut self, b: &[f64]) -> Vec<f64> {
        let mut w = std::mem::take(&mut self.work);
        w.clear();
        w.extend((0..self.dim).map(|j| b[self.natural(j)]));
        w
    }

    /// Writes the stored-order `w` back to `b` in the natural order and returns the buffer.
    fn scatter(&mut self, w: Vec<f64>, b: &mut [f64]) {
        for (j, &v) in w.iter().enumerate() {
            b[self.natural(j)] = v;
        }
        self.work = w;
    }

    /// Solves `A x = b` in place with the last factor.
    pub fn solve(&mut self, b: &mut [f64]) {
        let mut w = self.gather(b);
        let chol = self
            .cholesky
            .as_mut()
            .expect("factor() succeeded before solve()");
        debug_assert!(chol.factored);
        let stack = MemStack::new(&mut chol.mem);
        let llt = LltRef::<'_, u32, f64>::new(&chol.symbolic, &chol.l_values);
        let n = w.len();
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut w, n, 1),
            Par::Seq,
            stack,
        );
        self.scatter(w, b);
    }

    /// Solves `A x = b` by Jacobi-preconditioned CG from `x = 0`, writing `x` into `b`. Returns
    /// `Ok(Some(iterations))`, or `Ok(None)` when negative curvature was met (`A` not positive definite).
    pub fn solve_cg(
        &mut self,
        b: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
    ) -> Result<Option<usize>, IntegrateError> {
        let mut x = self.gather(b);
        let result = self.solve_cg_stored(&mut x, tolerance, max_iterations);
        self.scatter(x, b);
        result
    }

    /// [`ReducedSystem::solve_cg`] in the stored order.
    fn solve_cg_stored(
        &mut self,
        b: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
    ) -> Result<Option<usize>, IntegrateError> {
        let mut inv_diag = std::mem::take(&mut self.cg.inv_diag);
        inv_diag.clear();
        inv_diag.extend(self.diag_pos.iter().map(|&k| self.values[k as usize]));
        if inv_diag.iter().any(|&d| d <= 0.0) {
            self.cg.inv_diag = inv_diag;
            return Ok(None);
        }
        inv_diag.iter_mut().for_each(|d| *d = 1.0 / *d);
        let outcome = self.pcg_stored(
            b,
            &mut |r: &[f64], z: &mut [f64], _: &mut Option<Cholesky>| {
                for ((z, r), d) in z.iter_mut().zip(r).zip(&inv_diag) {
                    *z = r * d;
                }
            },
            tolerance,
            max_iterations,
            false,
        );
        self.cg.inv_diag = inv_diag;
        match outcome {
            Pcg::Converged(it) => Ok(Some(it)),
            Pcg::NegativeCurvature(_) => Ok(None),
            Pcg::NotConverged { .. } => Err(IntegrateError::Solver {
                solver: "conjugate gradient",
                step: None,
                reason: format!(
                    "did not reach the relative residual {tolerance:e} in {max_iterations} iterations: raise \
                     max_iterations or use the Cholesky solver"
                ),
            }),
        }
    }

    /// Whether a factor is held (from the last successful [`ReducedSystem::factor`]; it may be of an
    /// earlier matrix than the current one).
    pub fn has_factor(&self) -> bool {
        self.cholesky.as_ref().is_some_and(|c| c.factored)
    }

    /// Drops the held factor's validity: the next solve that wants one refactors. (The buffers stay.)
    pub fn drop_factor(&mut self) {
        if let Some(c) = self.cholesky.as_mut() {
            c.factored = false;
        }
    }

    /// Solves `A x = b` (natural order, `x` into `b`) by CG preconditioned with the held factor, which
    /// may be of an earlier matrix: `M^-1 = (L L^T)^-1` of that matrix. Stops at `|r| <= tolerance |b|`
    /// or after `max_iterations`; negative curvature (`p^T A p <= 0`) stops it at once. `b` holds the
    /// last iterate whatever the outcome.
    pub fn solve_pcg_factor(
        &mut self,
        b: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
    ) -> Pcg {
        debug_assert!(self.has_factor());
        let mut x = self.gather(b);
        let outcome = self.pcg_stored(
            &mut x,
            &mut |r: &[f64], z: &mut [f64], chol: &mut Option<Cholesky>| {
                let chol = chol.as_mut().expect("a held factor");
                z.copy_from_slice(r);
                let stack = MemStack::new(&mut chol.mem);
                let llt = LltRef::<'_, u32, f64>::new(&chol.symbolic, &chol.l_values);
                let n = z.len();
                llt.solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(z, n, 1),
                    Par::Seq,
                    stack,
                );
            },
            tolerance,
            max_iterations,
            true,
        );
        self.scatter(x, b);
        outcome
    }

    /// Preconditioned CG from `x = 0` in the stored order: `b` in, `x` out; `precond(r, z, factor)`
    /// writes `z = M^-1 r`. With `give_up_early`, CG stops as `NotConverged` as soon as the mean
    /// residual reduction per iteration so far, extrapolated, would need more than `max_iterations`
    /// (from the second iteration on). CG's rate usually improves as it runs (superlinear convergence),
    /// so the extrapolation is pessimistic: it spares iterations that would most likely be wasted on a
    /// preconditioner gone stale, and it is a function of the residuals only (deterministic).
    fn pcg_stored(
        &mut self,
        b: &mut [f64],
        precond: &mut Preconditioner<'_>,
        tolerance: f64,
        max_iterations: usize,
        give_up_early: bool,
    ) -> Pcg {
        let n = self.dim;
        let mut cg = std::mem::take(&mut self.cg);
        cg.r.clear();
        cg.r.extend_from_slice(b);
        cg.z.resize(n, 0.0);
        cg.p.resize(n, 0.0);
        cg.q.resize(n, 0.0);
        let x = b;
        x.fill(0.0);
        let b_norm = cg.r.iter().map(|v| v * v).sum::<f64>().sqrt();
        if b_norm == 0.0 {
            self.cg = cg;
            return Pcg::Converged(0);
        }
        precond(&cg.r, &mut cg.z, &mut self.cholesky);
        cg.p.copy_from_slice(&cg.z);
        let mut rz: f64 = cg.r.iter().zip(&cg.z).map(|(a, b)| a * b).sum();
        let mut outcome = None;
        let mut r_norm = b_norm;
        for it in 1..=max_iterations {
            sym_mul(&self.col_ptr, &self.row_idx, &self.values, &cg.p, &mut cg.q);
            let pq: f64 = cg.p.iter().zip(&cg.q).map(|(a, b)| a * b).sum();
            if pq <= 0.0 || !pq.is_finite() || rz.is_nan() || rz <= 0.0 {
                outcome = Some(Pcg::NegativeCurvature(it));
                break;
            }
            let alpha = rz / pq;
            for i in 0..n {
                x[i] += alpha * cg.p[i];
                cg.r[i] -= alpha * cg.q[i];
            }
            r_norm = cg.r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if r_norm <= tolerance * b_norm {
                outcome = Some(Pcg::Converged(it));
                break;
            }
            if give_up_early && it >= 2 {
                // the mean rate so far, extrapolated: the iterations the tolerance would take
                let reached = r_norm / b_norm;
                let predicted = it as f64 * tolerance.ln() / reached.ln();
                if reached.is_nan() || reached >= 1.0 || predicted > max_iterations as f64 {
                    outcome = Some(Pcg::NotConverged {
                        iterations: it,
                        residual: reached,
                    });
                    break;
                }
            }
            precond(&cg.r, &mut cg.z, &mut self.cholesky);
            let rz_new: f64 = cg.r.iter().zip(&cg.z).map(|(a, b)| a * b).sum();
            let beta = rz_new / rz;
            rz = rz_new;
            for i in 0..n {
                cg.p[i] = cg.z[i] + beta * cg.p[i];
            }
        }
        self.cg = cg;
        outcome.unwrap_or(Pcg::NotConverged {
            iterations: max_iterations,
            residual: r_norm / b_norm,
        })
    }
}

/// `precond(r, z, factor)` writes `z = M^-1 r`, reading the held factor if it uses one.
type Preconditioner<'a> = dyn FnMut(&[f64], &mut [f64], &mut Option<Cholesky>) + 'a;

/// How a preconditioned CG solve ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Pcg {
    /// `|r| <= tolerance |b|` after this many iterations.
    Converged(usize),
    /// `p^T A p <= 0` met at this iteration: `A` is not positive definite (or the preconditioner is not).
    NegativeCurvature(usize),
    /// The iteration limit was reached at this relative residual.
    NotConverged { iterations: usize, residual: f64 },
}

/// `y = A x` from one stored triangle of the symmetric `A` (either one: an entry off the diagonal
/// counts for both of its positions).
fn sym_mul(col_ptr: &[u32], row_idx: &[u32], values: &[f64], x: &[f64], y: &mut [f64]) {
    y.fill(0.0);
    for j in 0..x.len() {
        let (a, b) = (col_ptr[j] as usize, col_ptr[j + 1] as usize);
        let mut acc = 0.0;
        let xj = x[j];
        for k in a..b {
            let i = row_idx[k] as usize;
            let v = values[k];
            if i == j {
                acc += v * xj;
            } else {
                y[i] += v * xj;
                acc += v * x[i];
            }
        }
        y[j] += acc;
    }
}
