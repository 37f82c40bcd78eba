//! Preconditioners for conjugate gradients on the free-DOF system `A` (docs/integrators.md, "The
//! iterative path"): what [`crate::SolverKind::Pcg`] uses where a factor of `A` does not fit.
//!
//! * [`Preconditioner::Jacobi`]: `M = diag(A)`.
//! * [`Preconditioner::BlockJacobi`]: `M` the node-diagonal blocks of `A` (a vertex's 3 x 3 block over
//!   its free components, a director's 1 x 1), inverted by a small Cholesky.
//! * [`Preconditioner::ScalarFactor`]: a sparse Cholesky factor of the *scalar node matrix*
//!   `P = W^-1/2 (sum_c S_c^T A S_c) W^-1/2`, applied to each component: `M^-1 = sum_c S_c P^-1 S_c^T`.
//!   `S_c` maps a node vector to the free DOFs of component `c` (zero where a node has no free DOF `c`),
//!   `W = diag(m_a)` with `m_a` the free DOFs of node `a`. So `P_ab = sum_c A_(a c),(b c) / sqrt(m_a m_b)`
//!   (the mean of the diagonal of the 3 x 3 block `A_ab` for two free vertices). For a matrix of the form
//!   `K (x) I_3` (mass, a Laplacian-like stiffness) `M^-1 = A^-1` exactly; what it misses is the coupling
//!   between components, which is what makes cloth's tangent anisotropic. `P` is positive semi-definite
//!   whenever `A` is (a congruence of a sum of principal submatrices), and definite when `A` is, so a
//!   failed factor of `P` is the same signal as a failed factor of `A`: regularise and retry. The factor
//!   has the node graph's pattern, 9x fewer entries than `A`'s factor for the same ordering, and one
//!   application solves the three components as three right-hand sides of one triangular pass.

use faer::dyn_stack::MemBuffer;
use rayon::prelude::*;

use crate::error::IntegrateError;
use crate::linear::ReducedSystem;
use crate::ordering::Ordering;

/// What [`crate::SolverKind::Pcg`] preconditions with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Preconditioner {
    /// The diagonal of `A`.
    Jacobi,
    /// The node-diagonal blocks of `A` (3 x 3 for a free vertex).
    BlockJacobi,
    /// A Cholesky factor of the scalar node matrix (module docs): the node graph's factor, about 1/9
    /// of the full factor's memory.
    ScalarFactor,
    /// Three Cholesky factors on the node graph, one per component: `P_c = S_c^T A S_c` (identity
    /// rows where a node has no free DOF `c`), `M^-1 = sum_c S_c P_c^-1 S_c^T`. Exact for any matrix
    /// without coupling between components; 1/3 of the full factor's memory. The default: measured
    /// the best of the four (docs/performance.md).
    #[default]
    ComponentFactor,
}

impl Preconditioner {
    /// Whether it holds a sparse factor (and so reads the ordering).
    pub fn factors(self) -> bool {
        matches!(
            self,
            Preconditioner::ScalarFactor | Preconditioner::ComponentFactor
        )
    }

    /// The names a scene uses, in the order of the variants.
    pub const NAMES: [&'static str; 4] = [
        "jacobi",
        "block-jacobi",
        "scalar-factor",
        "component-factor",
    ];

    /// The scene name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The preconditioner named `name`.
    pub fn from_name(name: &str) -> Option<Preconditioner> {
        match name {
            "jacobi" => Some(Preconditioner::Jacobi),
            "block-jacobi" => Some(Preconditioner::BlockJacobi),
            "scalar-factor" => Some(Preconditioner::ScalarFactor),
            "component-factor" => Some(Preconditioner::ComponentFactor),
            _ => None,
        }
    }
}

/// A preconditioner built from the current `A` (natural order, upper triangle).
pub(crate) enum Built {
    Jacobi(Vec<f64>),
    /// Per node: the first unknown and the count, and the inverse blocks (row-major `m x m`) at
    /// `offset`.
    BlockJacobi {
        first: Vec<u32>,
        offset: Vec<u32>,
        inverse: Vec<f64>,
    },
    ScalarFactor(Box<ScalarFactor>),
}

impl Built {
    /// `z = M^-1 r`.
    pub fn apply(&mut self, r: &[f64], z: &mut [f64]) {
        match self {
            Built::Jacobi(inv) => {
                for ((z, r), d) in z.iter_mut().zip(r).zip(inv.iter()) {
                    *z = r * d;
                }
            }
            Built::BlockJacobi {
                first,
                offset,
                inverse,
            } => {
                for n in 0..first.len() - 1 {
                    let (a, b) = (first[n] as usize, first[n + 1] as usize);
                    let m = b - a;
                    let inv = &inverse[offset[n] as usize..offset[n] as usize + m * m];
                    for i in 0..m {
                        z[a + i] = (0..m).map(|k| inv[i * m + k] * r[a + k]).sum();
                    }
                }
            }
            Built::ScalarFactor(s) => s.apply(r, z),
        }
    }
}

/// The structure of the scalar node matrix, built once per system pattern, and its factor.
pub(crate) struct ScalarFactor {
    /// Per unknown of `A`: its node in `P`.
    pnode: Vec<u32>,
    /// Per unknown of `A`: the right-hand-side column of its component.
    column: Vec<u8>,
    /// Right-hand-side columns (components that have a free DOF somewhere).
    columns: usize,
    /// `(column, P entry, A entry, weight)`: `P_natural[p] += w A[a]` (the column only per component).
    contrib: Vec<(u8, u32, u32, f64)>,
    /// One factor per column (`ComponentFactor`), else one for all.
    per_component: bool,
    /// Per column: the diagonal entries of `P` of nodes with no free DOF of that component.
    missing: Vec<Vec<u32>>,
    /// Per column: its factor's values while another column's is in `p` (`ComponentFactor`).
    factors: Vec<Vec<f64>>,
    /// A whole factor is held (the last [`ScalarFactor::factor`] succeeded, and no drop since).
    held: bool,
    /// Per column: the factorisation's (and solve's) scratch, the matrix `P_c` in `p`'s stored
    /// order, and a right-hand side in that order.
    scratch: Vec<MemBuffer>,
    values: Vec<Vec<f64>>,
    work: Vec<Vec<f64>>,
    p_natural: Vec<f64>,
    zeros: Vec<f64>,
    /// `P` itself, its ordering and factor managed as for `A`.
    pub(crate) p: ReducedSystem,
    rhs: Vec<f64>,
}

impl ScalarFactor {
    /// The structure for `A`'s pattern (natural order, upper CSC, rows ascending): `node[j]` and
    /// `comp[j]` the node and component of unknown `j`.
    pub fn new(
        col_ptr: &[u32],
        row_idx: &[u32],
        node: &[u32],
        comp: &[u8],
        per_component: bool,
    ) -> ScalarFactor {
        let dim = node.len();
        // compact node numbers (nodes are non-decreasing along the unknowns)
        let mut pnode = vec![0u32; dim];
        let mut first = vec![0u32];
        for j in 0..dim {
            if j > 0 && node[j] != node[j - 1] {
                first.push(j as u32);
            }
            pnode[j] = first.len() as u32 - 1;
        }
        let nodes = first.len() - usize::from(dim == 0);
        first.push(dim as u32);
        let mut used = [false; 3];
        comp.iter().for_each(|&c| used[c as usize] = true);
        let mut col_of = [0u8; 3];
        let mut columns = 0;
        for c in 0..3 {
            if used[c] {
                col_of[c] = columns as u8;
                columns += 1;
            }
        }
        let column = comp.iter().map(|&c| col_of[c as usize]).collect();
        let m: Vec<f64> = (0..nodes)
            .map(|n| f64::from(first[n + 1] - first[n]))
            .collect();
        // P's pattern, column by column, and the contributions into it
        let mut p_col_ptr = vec![0u32];
        let mut p_row_idx = Vec::new();
        let mut pos = vec![u32::MAX; nodes];
        let mut contrib = Vec::new();
        let mut rows = Vec::new();
        for pj in 0..nodes {
            rows.clear();
            let cols = first[pj] as usize..first[pj + 1] as usize;
            for j in cols.clone() {
                for k in col_ptr[j] as usize..col_ptr[j + 1] as usize {
                    let i = row_idx[k] as usize;
                    if comp[i] == comp[j] && pos[pnode[i] as usize] != pj as u32 {
                        pos[pnode[i] as usize] = pj as u32;
                        rows.push(pnode[i]);
                    }
                }
            }
            rows.sort_unstable();
            let base = p_row_idx.len() as u32;
            p_row_idx.extend_from_slice(&rows);
            p_col_ptr.push(p_row_idx.len() as u32);
            // `pos` now maps a row of this column to its entry
            for (r, &pi) in rows.iter().enumerate() {
                pos[pi as usize] = base + r as u32;
            }
            for j in cols {
                for k in col_ptr[j] as usize..col_ptr[j + 1] as usize {
                    let i = row_idx[k] as usize;
                    if comp[i] == comp[j] {
                        let (a, b) = (pnode[i] as usize, pj);
                        let w = if per_component {
                            1.0
                        } else {
                            1.0 / (m[a] * m[b]).sqrt()
                        };
                        contrib.push((col_of[comp[j] as usize], pos[a], k as u32, w));
                    }
                }
            }
            // reset to "not seen in column pj" for the next column's first pass
            for &pi in &rows {
                pos[pi as usize] = u32::MAX;
            }
        }
        contrib.sort_unstable_by_key(|c| (c.0, c.1));
        let p_entries = p_row_idx.len();
        let mut missing = vec![Vec::new(); columns];
        if per_component {
            for (n, w) in first.windows(2).enumerate() {
                for (c, missing) in missing.iter_mut().enumerate() {
                    let has = (w[0]..w[1]).any(|j| col_of[comp[j as usize] as usize] as usize == c);
                    if !has {
                        missing.push(p_col_ptr[n + 1] - 1);
                    }
                }
            }
        }
        let p = ReducedSystem::from_upper(p_col_ptr, p_row_idx, columns);
        ScalarFactor {
            pnode,
            column,
            columns,
            contrib,
            per_component,
            missing,
            factors: if per_component {
                vec![Vec::new(); columns]
            } else {
                Vec::new()
            },
            held: false,
            scratch: Vec::new(),
            values: Vec::new(),
            work: Vec::new(),
            p_natural: vec![0.0; p_entries],
            zeros: vec![0.0; nodes],
            p,
            rhs: Vec::new(),
        }
    }

    pub fn per_component(&self) -> bool {
        self.per_component
    }

    /// Whether a whole factor (of some earlier matrix) is held.
    pub fn held(&self) -> bool {
        self.held
    }

    /// Forgets the held factor (its buffers stay): the next solve builds afresh.
    pub fn drop_held(&mut self) {
        self.held = false;
    }

    /// Fills `P` (each `P_c`) from `A`'s values (natural order) and factors it; `Ok(false)` when it is
    /// not positive definite (so neither is `A`). The three `P_c` are factored side by side on rayon's
    /// pool, each on one thread: each factor is the same bits on any number of threads.
    pub fn factor(&mut self, a_values: &[f64], ordering: Ordering) -> Result<bool, IntegrateError> {
        if !self.per_component {
            self.p_natural.fill(0.0);
            for &(_, p, a, w) in &self.contrib {
                self.p_natural[p as usize] += w * a_values[a as usize];
            }
            self.p.fill(&self.p_natural, &self.zeros, 0.0, &[]);
            self.held = self.p.factor(ordering)?;
            return Ok(self.held);
        }
        self.p.analyse(ordering)?;
        let len = self.p.factor_len();
        if self.factors.iter().any(|f| f.len() != len) {
            // three factor buffers, not four: the analysis's own is given up
            self.p.release_factor_values();
            for f in &mut self.factors {
                f.clear();
                f.resize(len, 0.0);
            }
            self.scratch = (0..self.columns).map(|_| self.p.factor_scratch()).collect();
            self.values = vec![Vec::new(); self.columns];
            self.work = vec![Vec::new(); self.columns];
        }
        let mut start = 0;
        for c in 0..self.columns {
            let end = start + self.contrib[start..].partition_point(|e| e.0 as usize == c);
            self.p_natural.fill(0.0);
            for &(_, p, a, w) in &self.contrib[start..end] {
                self.p_natural[p as usize] += w * a_values[a as usize];
            }
            for &d in &self.missing[c] {
                self.p_natural[d as usize] = 1.0;
            }
            self.p.gather_values(&self.p_natural, &mut self.values[c]);
            start = end;
        }
        let p = &self.p;
        let ok = self
            .factors
            .par_iter_mut()
            .zip(self.scratch.par_iter_mut())
            .zip(self.values.par_iter())
            .map(|((l, mem), values)| p.factor_values_into(values, l, mem))
            .collect::<Vec<bool>>();
        self.held = ok.iter().all(|&ok| ok);
        Ok(self.held)
    }

    /// `z = sum_c S_c P^-1 S_c^T r` (each column by its own `P_c^-1` per component).
    fn apply(&mut self, r: &[f64], z: &mut [f64]) {
        let nodes = self.zeros.len();
        if nodes == 0 {
            return;
        }
        self.rhs.clear();
        self.rhs.resize(nodes * self.columns, 0.0);
        for (j, &v) in r.iter().enumerate() {
            self.rhs[self.column[j] as usize * nodes + self.pnode[j] as usize] = v;
        }
        if self.per_component {
            // the components' solves side by side, each on one thread (the same bits on any number)
            let p = &self.p;
            self.rhs
                .par_chunks_mut(nodes)
                .zip(self.factors.par_iter())
                .zip(self.scratch.par_iter_mut())
                .zip(self.work.par_iter_mut())
                .for_each(|(((rhs, l), mem), work)| p.solve_with(l, rhs, work, mem));
        } else {
            self.p.solve_columns(&mut self.rhs, self.columns);
        }
        for (j, z) in z.iter_mut().enumerate() {
            *z = self.rhs[self.column[j] as usize * nodes + self.pnode[j] as usize];
        }
    }

    /// The factor entries Cholesky of `A` would have under the ordering `P`'s analysis chose, predicted
    /// from `P`'s elimination-tree column counts: a node column with `c` entries (diagonal included)
    /// expands to `m(m+1)/2 + m^2 (c - 1)` entries, `m` the mean free DOFs per node, and the sum is
    /// raised by [`PADDING`] for the full factor's wider supernodes. Measured against the factor
    /// itself (tests/iterative.rs; hinge cloth, METIS): 1.00, 1.03, 1.02 of it at 48^2, 96^2,
    /// 160^2 cells; 0.86 at 24^2, where both are ordered by AMD, which orders the two graphs
    /// differently.
    pub fn predicted_full_entries(&self) -> f64 {
        let m = self.pnode.len() as f64 / self.zeros.len().max(1) as f64;
        let counts = self.p.column_counts();
        PADDING
            * counts
                .iter()
                .map(|&c| m * (m + 1.0) / 2.0 + m * m * (f64::from(c) - 1.0))
                .sum::<f64>()
    }
}

/// The full factor's supernodal padding over the expanded node-graph factor, measured (see
/// [`ScalarFactor::predicted_full_entries`]).
const PADDING: f64 = 1.1;

/// The block-Jacobi inverse blocks of `A` (natural order, upper CSC, diagonal last in each column):
/// `None` when a block is not positive definite.
pub(crate) fn block_jacobi(
    col_ptr: &[u32],
    row_idx: &[u32],
    values: &[f64],
    node: &[u32],
) -> Option<Built> {
    let dim = node.len();
    let mut first = vec![0u32];
    for j in 1..dim {
        if node[j] != node[j - 1] {
            first.push(j as u32);
        }
    }
    first.push(dim as u32);
    let mut offset = Vec::with_capacity(first.len());
    let mut inverse = Vec::new();
    for n in 0..first.len() - 1 {
        let (a, b) = (first[n] as usize, first[n + 1] as usize);
        let m = b - a;
        let mut block = [[0.0f64; 3]; 3];
        for j in a..b {
            for k in col_ptr[j] as usize..col_ptr[j + 1] as usize {
                let i = row_idx[k] as usize;
                if i >= a {
                    block[i - a][j - a] = values[k];
                    block[j - a][i - a] = values[k];
                }
            }
        }
        let inv = invert_spd(&block, m)?;
        offset.push(inverse.len() as u32);
        for i in 0..m {
            inverse.extend_from_slice(&inv[i][..m]);
        }
    }
    Some(Built::BlockJacobi {
        first,
        offset,
        inverse,
    })
}

/// The inverse of the leading `m x m` block of `a` by Cholesky; `None` unless positive definite.
fn invert_spd(a: &[[f64; 3]; 3], m: usize) -> Option<[[f64; 3]; 3]> {
    let mut l = [[0.0f64; 3]; 3];
    for j in 0..m {
        let d = a[j][j] - (0..j).map(|k| l[j][k] * l[j][k]).sum::<f64>();
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return None;
        }
        l[j][j] = d.sqrt();
        for i in j + 1..m {
            l[i][j] = (a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>()) / l[j][j];
        }
    }
    let mut inv = [[0.0f64; 3]; 3];
    for c in 0..m {
        // solve L y = e_c, then L^T x = y
        let mut y = [0.0f64; 3];
        for i in 0..m {
            let e = if i == c { 1.0 } else { 0.0 };
            y[i] = (e - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
        }
        for i in (0..m).rev() {
            let s: f64 = (i + 1..m).map(|k| l[k][i] * inv[k][c]).sum();
            inv[i][c] = (y[i] - s) / l[i][i];
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_spd_block_is_inverted_and_an_indefinite_one_refused() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, -0.2], [0.5, -0.2, 2.0]];
        let inv = invert_spd(&a, 3).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let p: f64 = (0..3).map(|k| a[i][k] * inv[k][j]).sum();
                assert!(
                    (p - f64::from(u8::from(i == j))).abs() < 1e-14,
                    "{i} {j} {p}"
                );
            }
        }
        let b = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(invert_spd(&b, 3).is_none());
        assert!((invert_spd(&b, 1).unwrap()[0][0] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn names_round_trip() {
        for n in Preconditioner::NAMES {
            assert_eq!(Preconditioner::from_name(n).unwrap().name(), n);
        }
        assert!(Preconditioner::from_name("ilu").is_none());
    }
}
