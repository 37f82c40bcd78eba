//! The free-DOF linear system: pinned DOFs eliminated, pattern and symbolic factorisation built once.
//!
//! The potential's Hessian is the upper triangle of a `3n x 3n` matrix in CSC form with `u32` indices,
//! its diagonal the last entry of each column. [`ReducedSystem::new`] keeps the columns and rows of the
//! free DOFs only, renumbered, in the same order, so the reduced matrix is again upper CSC with the
//! diagonal last; it remembers for every reduced entry the index of the Hessian value it copies (`src`).
//! A refill is then one gather plus a diagonal add, `O(nnz)`, no search, no allocation. The Cholesky
//! symbolic analysis (AMD ordering, elimination tree, supernodes) runs once, on first use; the numeric
//! factor is written into a buffer owned here and reused by every Newton iteration of every step.

use std::time::{Duration, Instant};

use drape_forces::HessianPattern;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::error::IntegrateError;
use crate::pins::Pins;

/// Which linear solver a Newton iteration uses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum SolverKind {
    /// faer's sparse supernodal Cholesky `L L^T`, AMD ordering, symbolic analysis once per model, the
    /// numeric factor buffer reused. Exact; a non-positive pivot triggers regularise-and-retry.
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
}

struct Cholesky {
    symbolic: SymbolicCholesky<u32>,
    l_values: Vec<f64>,
    mem: MemBuffer,
    factored: bool,
}

/// The free-DOF matrix `A = D + H_ff` (D diagonal), its pattern built once.
pub(crate) struct ReducedSystem {
    dim: usize,
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    /// For each reduced entry, the index of the full Hessian value it copies.
    src: Vec<u32>,
    values: Vec<f64>,
    cholesky: Option<Cholesky>,
    /// The time of the symbolic analysis (once).
    pub symbolic_time: Duration,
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
        ReducedSystem {
            dim,
            col_ptr,
            row_idx,
            src,
            values,
            cholesky: None,
            symbolic_time: Duration::ZERO,
            cg: CgBuffers::default(),
        }
    }

    /// The number of unknowns (the free DOFs).
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The stored entries of the upper triangle.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// `A = H_ff + diag(d) + shift * diag(s)`: `hessian` the full Hessian values, `d` and `s` per reduced
    /// DOF (`s` may be empty when `shift == 0`).
    pub fn fill(&mut self, hessian: &[f64], d: &[f64], shift: f64, s: &[f64]) {
        for (v, &k) in self.values.iter_mut().zip(&self.src) {
            *v = hessian[k as usize];
        }
        for j in 0..self.dim {
            let diag = self.col_ptr[j + 1] as usize - 1;
            self.values[diag] += d[j];
            if shift != 0.0 {
                self.values[diag] += shift * s[j];
            }
        }
    }

    /// The diagonal of the current `A`.
    pub fn diagonal(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend((0..self.dim).map(|j| self.values[self.col_ptr[j + 1] as usize - 1]));
    }

    /// `y = A x` from the upper triangle.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        for j in 0..self.dim {
            let (a, b) = (self.col_ptr[j] as usize, self.col_ptr[j + 1] as usize);
            let mut acc = 0.0;
            let xj = x[j];
            for k in a..b {
                let i = self.row_idx[k] as usize;
                let v = self.values[k];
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

    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, u32> {
        SymbolicSparseColMatRef::new_checked(self.dim, self.dim, &self.col_ptr, None, &self.row_idx)
    }

    /// Runs the symbolic analysis if it has not run yet.
    pub fn analyse(&mut self) -> Result<(), IntegrateError> {
        if self.cholesky.is_some() {
            return Ok(());
        }
        let start = Instant::now();
        let symbolic = factorize_symbolic_cholesky(
            self.symbolic(),
            Side::Upper,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| IntegrateError::Solver {
            solver: "cholesky",
            step: None,
            reason: format!("symbolic analysis failed ({e:?}): the system is too large for memory"),
        })?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let l_values = vec![0.0; symbolic.len_val()];
        let mem = MemBuffer::new(req);
        self.cholesky = Some(Cholesky {
            symbolic,
            l_values,
            mem,
            factored: false,
        });
        self.symbolic_time = start.elapsed();
        Ok(())
    }

    /// Factorises the current `A`; `Ok(false)` when a pivot is not positive (the matrix is not
    /// positive definite).
    pub fn factor(&mut self) -> Result<bool, IntegrateError> {
        self.analyse()?;
        let dim = self.dim;
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(dim, dim, &self.col_ptr, None, &self.row_idx),
            &self.values,
        );
        let chol = self.cholesky.as_mut().expect("analysed above");
        let stack = MemStack::new(&mut chol.mem);
        let result = chol.symbolic.factorize_numeric_llt::<f64>(
            &mut chol.l_values,
            a,
            Side::Upper,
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

    /// Solves `A x = b` in place with the last factor.
    pub fn solve(&mut self, b: &mut [f64]) {
        let chol = self
            .cholesky
            .as_mut()
            .expect("factor() succeeded before solve()");
        debug_assert!(chol.factored);
        let stack = MemStack::new(&mut chol.mem);
        let llt = LltRef::<'_, u32, f64>::new(&chol.symbolic, &chol.l_values);
        let n = b.len();
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(b, n, 1),
            Par::Seq,
            stack,
        );
    }

    /// Solves `A x = b` by Jacobi-preconditioned CG from `x = 0`, writing `x` into `b`. Returns
    /// `Ok(Some(iterations))`, or `Ok(None)` when negative curvature was met (`A` not positive definite).
    pub fn solve_cg(
        &mut self,
        b: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
    ) -> Result<Option<usize>, IntegrateError> {
        let n = self.dim;
        let mut cg = std::mem::take(&mut self.cg);
        cg.r.clear();
        cg.r.extend_from_slice(b);
        cg.z.resize(n, 0.0);
        cg.p.resize(n, 0.0);
        cg.q.resize(n, 0.0);
        let mut diag = std::mem::take(&mut cg.inv_diag);
        self.diagonal(&mut diag);
        for d in diag.iter_mut() {
            if *d <= 0.0 {
                self.cg = cg;
                self.cg.inv_diag = diag;
                return Ok(None);
            }
            *d = 1.0 / *d;
        }
        cg.inv_diag = diag;
        let x = b;
        x.fill(0.0);
        let b_norm = cg.r.iter().map(|v| v * v).sum::<f64>().sqrt();
        if b_norm == 0.0 {
            self.cg = cg;
            return Ok(Some(0));
        }
        for i in 0..n {
            cg.z[i] = cg.r[i] * cg.inv_diag[i];
        }
        cg.p.copy_from_slice(&cg.z);
        let mut rz: f64 = cg.r.iter().zip(&cg.z).map(|(a, b)| a * b).sum();
        let mut result = None;
        for it in 1..=max_iterations {
            self.mul_vec(&cg.p, &mut cg.q);
            let pq: f64 = cg.p.iter().zip(&cg.q).map(|(a, b)| a * b).sum();
            if pq <= 0.0 || !pq.is_finite() {
                self.cg = cg;
                return Ok(None);
            }
            let alpha = rz / pq;
            for i in 0..n {
                x[i] += alpha * cg.p[i];
                cg.r[i] -= alpha * cg.q[i];
            }
            let r_norm = cg.r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if r_norm <= tolerance * b_norm {
                result = Some(it);
                break;
            }
            for i in 0..n {
                cg.z[i] = cg.r[i] * cg.inv_diag[i];
            }
            let rz_new: f64 = cg.r.iter().zip(&cg.z).map(|(a, b)| a * b).sum();
            let beta = rz_new / rz;
            rz = rz_new;
            for i in 0..n {
                cg.p[i] = cg.z[i] + beta * cg.p[i];
            }
        }
        self.cg = cg;
        match result {
            Some(it) => Ok(Some(it)),
            None => Err(IntegrateError::Solver {
                solver: "conjugate gradient",
                step: None,
                reason: format!(
                    "did not reach the relative residual {tolerance:e} in {max_iterations} iterations: raise \
                     max_iterations or use the Cholesky solver"
                ),
            }),
        }
    }
}
