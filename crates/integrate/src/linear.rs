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
use crate::precond::{Built, Preconditioner, ScalarFactor, block_jacobi};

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
    /// Inexact Newton by preconditioned conjugate gradients that never factors the system: the path
    /// for meshes whose factor does not fit (docs/integrators.md, "The iterative path"). A Newton
    /// iteration builds `preconditioner` from its matrix (or reuses one held) and runs CG from zero to
    /// the relative residual
    /// of an Eisenstat-Walker forcing term (`1e-10` for a single solve per step: Baraff-Witkin, a linear
    /// analysis). Negative curvature, or a preconditioner that cannot be built on an indefinite matrix,
    /// regularises and retries as a failed factorisation does; reaching `max_iterations` first is an
    /// error naming the step, the iteration and the residual reached, never an accepted step. A
    /// factoring preconditioner is kept across iterations and steps while CG needs at most
    /// `reuse_iterations` on it (as [`SolverKind::ReusedCholesky`] keeps its factor), and dropped
    /// with [`crate::Model::drop_factor`], which `drape run` calls at every frame.
    Pcg {
        /// What CG is preconditioned with.
        preconditioner: Preconditioner,
        /// CG iterations allowed per solve.
        max_iterations: usize,
        /// The largest forcing term `eta_max` (`0 < eta_max < 1`).
        forcing_max: f64,
        /// CG iterations allowed on the preconditioner factor of an earlier iteration or step before
        /// it is rebuilt (deterministic; 0 rebuilds it at every Newton iteration). Factoring
        /// preconditioners only; a held factor is dropped with [`crate::Model::drop_factor`].
        reuse_iterations: usize,
    },
    /// [`SolverKind::Cholesky`] when the system's factor is predicted to fit in half of the memory
    /// budget, else [`SolverKind::PCG`] (see `ReducedSystem::auto_pick`); chosen at the first solve, kept
    /// for the model's life (through rebuilds of its system when a pin lets go) and reported in
    /// [`FactorInfo::auto`].
    Auto {
        /// The memory budget in bytes; `None` for the memory the machine has available then.
        memory_budget: Option<f64>,
    },
}

impl SolverKind {
    /// [`SolverKind::Pcg`]'s defaults: the component-factor preconditioner, 1000 CG iterations, `eta_max =
    /// 0.1`, a held factor reused while CG needs at most 12 iterations on it.
    pub const PCG: SolverKind = SolverKind::Pcg {
        preconditioner: Preconditioner::ComponentFactor,
        max_iterations: 1000,
        forcing_max: 0.1,
        reuse_iterations: 12,
    };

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
            SolverKind::Pcg {
                max_iterations,
                forcing_max,
                ..
            } => {
                if !(forcing_max > 0.0 && forcing_max < 1.0) {
                    return bad("pcg forcing_max", forcing_max, "0 < eta_max < 1");
                }
                if max_iterations == 0 {
                    return bad("pcg max_iterations", 0.0, ">= 1");
                }
                Ok(())
            }
            SolverKind::Auto { memory_budget } => match memory_budget {
                Some(b) if !(b > 0.0 && b.is_finite()) => {
                    bad("auto memory_budget", b, "a positive number of bytes")
                }
                _ => Ok(()),
            },
        }
    }

    /// Whether this solver factors the matrix (and so reads the ordering).
    pub fn factors(&self) -> bool {
        match self {
            SolverKind::ConjugateGradient { .. } => false,
            SolverKind::Pcg { preconditioner, .. } => preconditioner.factors(),
            _ => true,
        }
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
    /// `"cholesky"` (the factor is of the system: `cholesky`, `reused-cholesky`) or `"pcg"` (the factor
    /// is [`Preconditioner::ScalarFactor`]'s, of the scalar node matrix, and `dim`, `matrix_entries`
    /// are that matrix's).
    pub solver: &'static str,
    /// The preconditioner's name under `"pcg"`.
    pub preconditioner: Option<&'static str>,
    /// What [`SolverKind::Auto`] weighed, when it chose.
    pub auto: Option<AutoInfo>,
}

/// What [`SolverKind::Auto`] weighed: the Cholesky factor it predicted and the memory it had.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoInfo {
    /// Predicted entries of the system's Cholesky factor (from the node graph's factor).
    pub predicted_factor_entries: f64,
    /// The memory budget in bytes (the scene's `memory_budget`, else the memory the machine had
    /// available when the choice was made).
    pub budget_bytes: f64,
    /// Whether it picked Cholesky (`8 * predicted_factor_entries <= budget / 2`), else PCG.
    pub picked_cholesky: bool,
    /// Whether the pick was kept from an earlier run ([`crate::Model::set_auto_choice`]) rather than
    /// made from the budget.
    pub kept: bool,
}

/// The entries of each column of the factor `symbolic` describes, diagonal included, below-diagonal
/// rows as the supernode's structure lists them (supernodal relaxation counted; the dense upper
/// triangle of each supernode's block, which faer also stores, is not).
pub(crate) fn column_counts(symbolic: &SymbolicCholesky<u32>) -> Vec<u32> {
    match symbolic.raw() {
        SymbolicCholeskyRaw::Supernodal(s) => {
            let mut out = Vec::with_capacity(symbolic.nrows());
            for n in 0..s.n_supernodes() {
                let k = s.supernode_end()[n] - s.supernode_begin()[n];
                let r = s.col_ptr_for_row_idx()[n + 1] - s.col_ptr_for_row_idx()[n];
                out.extend((0..k).map(|i| k - i + r));
            }
            out
        }
        SymbolicCholeskyRaw::Simplicial(s) => s.col_ptr().windows(2).map(|w| w[1] - w[0]).collect(),
    }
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
    /// The component (slot 0, 1, 2) of each unknown, in the natural order.
    comp: Vec<u8>,
    /// Right-hand sides one solve takes (1; 3 for a scalar node matrix).
    rhs_columns: usize,
    /// [`SolverKind::Pcg`]'s preconditioner, its structure kept between solves.
    pre: Option<Built>,
    /// What [`SolverKind::Auto`] picked, once it has.
    auto: Option<(SolverKind, AutoInfo)>,
    /// What [`SolverKind::Auto`] must pick (`true`: Cholesky), whatever the memory, and whether that
    /// pick was kept from an earlier run.
    forced_auto: Option<(bool, bool)>,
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
        debug_assert_eq!(col_ptr.len(), dim + 1);
        let node = dofs.iter().map(|&d| d / 3).collect();
        let comp = dofs.iter().map(|&d| (d % 3) as u8).collect();
        Self::with_pattern(col_ptr, row_idx, src, node, comp, 1)
    }

    /// The system of an upper-CSC pattern in the natural order (rows ascending, so the diagonal last),
    /// `src` the value each entry copies, `node` and `comp` per unknown.
    fn with_pattern(
        col_ptr: Vec<u32>,
        row_idx: Vec<u32>,
        src: Vec<u32>,
        node: Vec<u32>,
        comp: Vec<u8>,
        rhs_columns: usize,
    ) -> ReducedSystem {
        let values = vec![0.0; row_idx.len()];
        let diag_pos = col_ptr[1..].iter().map(|&e| e - 1).collect();
        ReducedSystem {
            dim: col_ptr.len() - 1,
            col_ptr,
            row_idx,
            src,
            values,
            diag_pos,
            node,
            comp,
            rhs_columns,
            pre: None,
            auto: None,
            forced_auto: None,
            perm: None,
            lower: false,
            cholesky: None,
            info: None,
            work: Vec::new(),
            cg: CgBuffers::default(),
        }
    }

    /// A system of one unknown per node from its upper-CSC pattern (rows ascending, diagonal last),
    /// values set by [`ReducedSystem::fill`] from a vector of `row_idx.len()` values in this order;
    /// solves take `rhs_columns` right-hand sides ([`ReducedSystem::solve_columns`]).
    pub(crate) fn from_upper(
        col_ptr: Vec<u32>,
        row_idx: Vec<u32>,
        rhs_columns: usize,
    ) -> ReducedSystem {
        let dim = col_ptr.len() - 1;
        let src = (0..row_idx.len() as u32).collect();
        Self::with_pattern(
            col_ptr,
            row_idx,
            src,
            (0..dim as u32).collect(),
            vec![0; dim],
            rhs_columns,
        )
    }

    /// The number of unknowns (the free DOFs).
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The stored entries of one triangle.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The last symbolic analysis's choices and cost (`None` before the first): of the system's own
    /// factor, else of a scalar-factor preconditioner's; with [`SolverKind::Auto`]'s reasons.
    pub fn info(&self) -> Option<FactorInfo> {
        let auto = self.auto.map(|a| a.1);
        if let Some(info) = self.info {
            return Some(FactorInfo { auto, ..info });
        }
        if let Some(Built::ScalarFactor(s)) = &self.pre {
            let p = if s.per_component() {
                Preconditioner::ComponentFactor
            } else {
                Preconditioner::ScalarFactor
            };
            return s.p.info.map(|i| FactorInfo {
                solver: "pcg",
                preconditioner: Some(p.name()),
                auto,
                ..i
            });
        }
        None
    }

    /// The factor's column counts (diagonal included) under the last analysis.
    pub(crate) fn column_counts(&self) -> Vec<u32> {
        self.cholesky
            .as_ref()
            .map(|c| column_counts(&c.symbolic))
            .unwrap_or_default()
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
            symbolic.factorize_numeric_llt_scratch::<f64>(factor_par(), Default::default()),
            symbolic.solve_in_place_scratch::<f64>(self.rhs_columns, Par::Seq),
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
            solver: "cholesky",
            preconditioner: None,
            auto: None,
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
            factor_par(),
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

    /// The stored-order values of a matrix of this pattern whose natural-order values are `natural`
    /// (a gather through `src`, no diagonal added), into `out`.
    pub(crate) fn gather_values(&self, natural: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.src.iter().map(|&k| natural[k as usize]));
    }

    /// Scratch for [`ReducedSystem::factor_values_into`] and [`ReducedSystem::solve_with`].
    pub(crate) fn factor_scratch(&self) -> MemBuffer {
        let chol = self.cholesky.as_ref().expect("analysed");
        MemBuffer::new(StackReq::any_of(&[
            chol.symbolic
                .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            chol.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]))
    }

    /// Solves `L L^T x = b` in place (`b` natural order) with the factor values `l` of this analysis
    /// (one thread; `work` and `mem` scratch): several factors of one pattern solved side by side.
    pub(crate) fn solve_with(
        &self,
        l: &[f64],
        b: &mut [f64],
        work: &mut Vec<f64>,
        mem: &mut MemBuffer,
    ) {
        let chol = self.cholesky.as_ref().expect("analysed");
        work.clear();
        work.extend((0..self.dim).map(|j| b[self.natural(j)]));
        let llt = LltRef::<'_, u32, f64>::new(&chol.symbolic, l);
        let n = self.dim;
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(work, n, 1),
            Par::Seq,
            MemStack::new(mem),
        );
        for (j, &v) in work.iter().enumerate() {
            b[self.natural(j)] = v;
        }
    }

    /// Factors the matrix of this pattern with stored-order `values` into `l` (one thread, scratch
    /// `mem`), leaving the system's own factor alone: several matrices of one pattern factored side by
    /// side. `false` on a non-positive pivot.
    pub(crate) fn factor_values_into(
        &self,
        values: &[f64],
        l: &mut [f64],
        mem: &mut MemBuffer,
    ) -> bool {
        let chol = self.cholesky.as_ref().expect("analysed");
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(
                self.dim,
                self.dim,
                &self.col_ptr,
                None,
                &self.row_idx,
            ),
            values,
        );
        let side = if self.lower { Side::Lower } else { Side::Upper };
        chol.symbolic
            .factorize_numeric_llt::<f64>(
                l,
                a,
                side,
                Default::default(),
                Par::Seq,
                MemStack::new(mem),
                Default::default(),
            )
            .is_ok()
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

    /// Solves `A X = B` in place with the last factor, `B` the `k` columns of `b` (each `dim` long,
    /// natural order).
    pub fn solve_columns(&mut self, b: &mut [f64], k: usize) {
        let n = self.dim;
        debug_assert!(b.len() == n * k && k <= self.rhs_columns);
        let mut w = std::mem::take(&mut self.work);
        w.clear();
        for c in 0..k {
            let col = &b[c * n..(c + 1) * n];
            w.extend((0..n).map(|j| col[self.natural(j)]));
        }
        let chol = self
            .cholesky
            .as_mut()
            .expect("factor() succeeded before solve_columns()");
        debug_assert!(chol.factored);
        let stack = MemStack::new(&mut chol.mem);
        let llt = LltRef::<'_, u32, f64>::new(&chol.symbolic, &chol.l_values);
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut w, n, k),
            Par::Seq,
            stack,
        );
        for c in 0..k {
            for j in 0..n {
                b[c * n + self.natural(j)] = w[c * n + j];
            }
        }
        self.work = w;
    }

    /// Frees the factor's values (the analysis stays; the factor is no longer held): for systems
    /// whose factors live in buffers of their own ([`ReducedSystem::factor_values_into`]).
    pub(crate) fn release_factor_values(&mut self) {
        let chol = self.cholesky.as_mut().expect("analysed before a release");
        chol.l_values = Vec::new();
        chol.factored = false;
    }

    /// The entries of the factor the last analysis describes (0 before one).
    pub(crate) fn factor_len(&self) -> usize {
        self.cholesky.as_ref().map_or(0, |c| c.symbolic.len_val())
    }

    /// Returns the matrix to the natural order, upper triangle, for the iterative path (which needs no
    /// permutation), dropping a Cholesky analysis of it.
    fn restore_natural(&mut self) {
        if self.perm.is_some() || self.lower {
            self.restore(None, false);
            self.cholesky = None;
            self.info = None;
        }
    }

    /// The scalar- or component-factor preconditioner's structure, built on first use.
    fn scalar_factor(&mut self, per_component: bool) -> &mut ScalarFactor {
        self.restore_natural();
        if !matches!(&self.pre, Some(Built::ScalarFactor(s)) if s.per_component() == per_component)
        {
            self.pre = Some(Built::ScalarFactor(Box::new(ScalarFactor::new(
                &self.col_ptr,
                &self.row_idx,
                &self.node,
                &self.comp,
                per_component,
            ))));
        }
        match self.pre.as_mut() {
            Some(Built::ScalarFactor(s)) => s,
            _ => unreachable!("built above"),
        }
    }

    /// What [`SolverKind::Auto`] stands for on this system: Cholesky when its factor's predicted
    /// values (8 bytes an entry) take at most half of `budget` bytes (the other half left for the
    /// Hessian, the matrix, faer's workspace and the rest of the run), else [`SolverKind::PCG`] (the
    /// component-factor preconditioner). The prediction expands the node graph's factor under `ordering` (the analysis
    /// PCG would need anyway). Chosen once per system; `budget` `None` reads the machine's available
    /// memory ([`available_memory`]).
    pub fn auto_pick(
        &mut self,
        budget: Option<f64>,
        ordering: Ordering,
    ) -> Result<SolverKind, IntegrateError> {
        if let Some((kind, _)) = self.auto {
            return Ok(kind);
        }
        let budget_bytes = budget.unwrap_or_else(available_memory);
        // the node graph is ordered as the full system's would be (the ordering resolved by its size)
        let ordering = ordering.resolve(self.dim);
        let s = self.scalar_factor(true);
        s.p.analyse(ordering)?;
        let predicted = s.predicted_full_entries();
        let picked_cholesky = self
            .forced_auto
            .map_or(8.0 * predicted <= budget_bytes / 2.0, |f| f.0);
        let kind = if picked_cholesky {
            // the scalar structure is not needed: free it before the full factor is allocated
            self.pre = None;
            SolverKind::Cholesky
        } else {
            SolverKind::PCG
        };
        self.auto = Some((
            kind,
            AutoInfo {
                predicted_factor_entries: predicted,
                budget_bytes,
                picked_cholesky,
                kept: self.forced_auto.is_some_and(|f| f.1),
            },
        ));
        Ok(kind)
    }

    /// Makes [`SolverKind::Auto`] pick Cholesky (`true`) or PCG from now on, forgetting an earlier
    /// pick; `kept` marks a pick kept from an earlier run (reported in [`AutoInfo::kept`]).
    pub fn force_auto(&mut self, cholesky: bool, kept: bool) {
        self.forced_auto = Some((cholesky, kept));
        self.auto = None;
    }

    /// What [`SolverKind::Auto`] picked on this system (`true`: Cholesky), once it has.
    pub fn auto_picked(&self) -> Option<bool> {
        self.auto.map(|a| a.1.picked_cholesky)
    }

    /// Solves `A x = b` (natural order, `x` into `b`) by CG from `x = 0` preconditioned by
    /// `preconditioner` built from the current `A` (a scalar factor under `ordering`), to `|r| <=
    /// tolerance |b|` within `max_iterations`. Negative curvature, or a preconditioner that cannot be
    /// built because `A` is not positive definite, is [`Pcg::NegativeCurvature`] (`0` iterations for the
    /// latter). Also returns whether a factorisation was attempted and the time of building the
    /// preconditioner.
    pub fn solve_pcg(
        &mut self,
        b: &mut [f64],
        preconditioner: Preconditioner,
        ordering: Ordering,
        tolerance: f64,
        max_iterations: usize,
    ) -> Result<(Pcg, bool, Duration), IntegrateError> {
        self.restore_natural();
        let t = Instant::now();
        let mut factored = false;
        let ok = match preconditioner {
            Preconditioner::Jacobi => {
                let inv: Option<Vec<f64>> = self
                    .diag_pos
                    .iter()
                    .map(|&k| {
                        let d = self.values[k as usize];
                        (d > 0.0 && d.is_finite()).then(|| 1.0 / d)
                    })
                    .collect();
                self.pre = inv.map(Built::Jacobi);
                self.pre.is_some()
            }
            Preconditioner::BlockJacobi => {
                self.pre = block_jacobi(&self.col_ptr, &self.row_idx, &self.values, &self.node);
                self.pre.is_some()
            }
            Preconditioner::ScalarFactor | Preconditioner::ComponentFactor => {
                factored = true;
                let values = std::mem::take(&mut self.values);
                let per_component = preconditioner == Preconditioner::ComponentFactor;
                let ordering = ordering.resolve(self.dim);
                let r = self.scalar_factor(per_component).factor(&values, ordering);
                self.values = values;
                r?
            }
        };
        let setup = t.elapsed();
        if !ok {
            return Ok((Pcg::NegativeCurvature(0), factored, setup));
        }
        let mut pre = self.pre.take().expect("built above");
        let outcome = self.pcg_stored(
            b,
            &mut |r: &[f64], z: &mut [f64], _: &mut Option<Cholesky>| pre.apply(r, z),
            tolerance,
            max_iterations,
            false,
        );
        self.pre = Some(pre);
        Ok((outcome, factored, setup))
    }

    /// Whether a whole factor of `preconditioner`'s kind (of some earlier matrix) is held.
    pub fn holds_preconditioner(&self, preconditioner: Preconditioner) -> bool {
        matches!(&self.pre, Some(Built::ScalarFactor(s))
            if s.held() && s.per_component() == (preconditioner == Preconditioner::ComponentFactor))
    }

    /// [`ReducedSystem::solve_pcg_factor`] for PCG's held preconditioner factor (natural order, `x`
    /// into `b`, the last iterate whatever the outcome), given up as soon as CG would need more than
    /// `max_iterations`.
    pub fn solve_pcg_held(&mut self, b: &mut [f64], tolerance: f64, max_iterations: usize) -> Pcg {
        debug_assert!(
            self.perm.is_none() && !self.lower,
            "PCG keeps the natural order"
        );
        let mut pre = self.pre.take().expect("a held preconditioner");
        let outcome = self.pcg_stored(
            b,
            &mut |r: &[f64], z: &mut [f64], _: &mut Option<Cholesky>| pre.apply(r, z),
            tolerance,
            max_iterations,
            true,
        );
        self.pre = Some(pre);
        outcome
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
        if let Some(Built::ScalarFactor(s)) = self.pre.as_mut() {
            s.drop_held();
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
        precond: &mut PrecondFn<'_>,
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
type PrecondFn<'a> = dyn FnMut(&[f64], &mut [f64], &mut Option<Cholesky>) + 'a;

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

/// The numeric factorisation's parallelism: rayon's current pool (all cores unless the caller installs a
/// smaller pool). faer's supernodal factor walks its supernodes in sequence and runs the dense work of
/// each (the diagonal block's Cholesky, the panel's triangular solve, the update products) on the pool;
/// its dense kernels split the output, not the sums, so the factor is the same bits on any number of
/// threads (tests/iterative.rs checks 1, 2 and 3). Measured: 9-12% faster on 2 cores at 256^2-512^2
/// (docs/performance.md, "Both cores").
fn factor_par() -> Par {
    match rayon::current_num_threads() {
        n if n > 1 => Par::rayon(n),
        _ => Par::Seq,
    }
}

/// The environment variable `DRAPE_MEMORY_AVAILABLE` (GB, 1e9 bytes) in bytes: `Ok(None)` when it is
/// not set, `Err` with its text when it is not a positive finite number ([`available_memory`] then
/// ignores it; the `drape` command refuses it).
pub fn memory_override() -> Result<Option<f64>, String> {
    match std::env::var("DRAPE_MEMORY_AVAILABLE") {
        Err(_) => Ok(None),
        Ok(v) => match v.trim().parse::<f64>() {
            Ok(gb) if gb > 0.0 && gb.is_finite() => Ok(Some(gb * 1e9)),
            _ => Err(v),
        },
    }
}

/// The memory this machine has available, in bytes: the environment variable `DRAPE_MEMORY_AVAILABLE`
/// (GB, 1e9 bytes) if it is set to a positive number, else `MemAvailable` of `/proc/meminfo` (4 GiB
/// where that file does not exist), or less where a cgroup limit (`memory.max` less `memory.current`,
/// or cgroup v1's `memory.limit_in_bytes` less its usage) leaves less.
pub fn available_memory() -> f64 {
    if let Ok(Some(bytes)) = memory_override() {
        return bytes;
    }
    let machine = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|m| {
            m.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(4.0 * (1u64 << 30) as f64, |kib| kib * 1024.0);
    // in a container or a CI job the limit is the cgroup's, not the host's
    let read = |p: &str| -> Option<f64> { std::fs::read_to_string(p).ok()?.trim().parse().ok() };
    let cgroup = read("/sys/fs/cgroup/memory.max")
        .map(|max| max - read("/sys/fs/cgroup/memory.current").unwrap_or(0.0))
        .or_else(|| {
            read("/sys/fs/cgroup/memory/memory.limit_in_bytes")
                .map(|max| max - read("/sys/fs/cgroup/memory/memory.usage_in_bytes").unwrap_or(0.0))
        });
    match cgroup {
        Some(c) if c > 0.0 => machine.min(c),
        _ => machine,
    }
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
