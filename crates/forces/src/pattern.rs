//! The sparse Hessian: its pattern, built once from unique vertex pairs, and its values, refilled in place.
//!
//! See [`HessianPattern`] for the layout and how it is built.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use drape_mesh::Csr;
use nalgebra::{DMatrix, Matrix3};

use crate::energy::Energy;
use crate::error::BuildError;

static NEXT_PATTERN_ID: AtomicU64 = AtomicU64::new(1);

/// The local vertex pairs `(a, b)`, `a <= b`, of an `n`-vertex stencil, in the one order in which element
/// block offsets are stored: `(0,0), (0,1), .., (0,n-1), (1,1), .., (n-1,n-1)`.
pub fn local_pairs(n: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..n).flat_map(move |a| (a..n).map(move |b| (a, b)))
}

/// The number of local vertex pairs of an `n`-vertex stencil, `n (n + 1) / 2`.
pub const fn pairs_per_element(n: usize) -> usize {
    n * (n + 1) / 2
}

/// The symbolic structure of the upper triangle of a `3n x 3n` block-sparse symmetric matrix.
///
/// ## Layout
/// The matrix is `3n x 3n` (vertex `v` owns DOFs `3v, 3v + 1, 3v + 2`), symmetric, and only its **upper
/// triangle** is stored, in compressed sparse column form: column `j` holds rows
/// `row_idx[col_ptr[j]..col_ptr[j + 1]]`, ascending, with values alongside. This is the layout faer's
/// `SparseColMatRef<u32, f64>` takes for a symmetric matrix given by its upper part.
///
/// The pattern is made of 3 x 3 vertex blocks. Block column `J` holds the blocks `(I, J)` with `I <= J` for
/// every vertex `I` that shares an element with `J`, ascending, so the diagonal block `(J, J)` is always
/// present and always last. Scalar column `3J + c` then lists, for each off-diagonal block, its three rows,
/// and then the rows `3J..=3J + c` of the diagonal block. Two consequences are used throughout:
///
/// * the diagonal entry of every column is its **last** entry ([`SparseHessian::add_diagonal`]);
/// * entry `(r, c)` of the `p`-th block of block column `J` sits at `o + c s_J + c (c + 1) / 2 + r` with
///   `o = col_ptr[3J] + (the widths of the blocks above it)` and `s_J` the number of off-diagonal rows of
///   each of `J`'s scalar columns (`3 (m_J - 1)` for `m_J` blocks of width 3). An element therefore keeps
///   **one offset `o` per vertex pair** ([`ElementBlocks`]) and a refill never searches.
///
/// ## Scalar nodes
/// A node that every term referencing it declares scalar ([`Energy::scalar_slots`]: the midedge
/// directors, whose one unknown is `.x`) has **width 1**: it owns only row and column `3v`; its DOFs
/// `3v + 1`, `3v + 2` have empty columns and appear in no row. Its blocks are `3 x 1`, `1 x 3` or
/// `1 x 1`: at 256^2 cells StVK + midedge store 10.6 M instead of 24.6 M entries. The derivatives
/// dropped are exactly zero (the energy does not read those components), and the DOFs they belong to
/// carry no stiffness, so a solver must eliminate them (drape-integrate's `Model` pins them
/// structurally). Every other node, and a node no element touches, has width 3.
///
/// ## Construction
/// From every term's stencils: a vertex-to-element table, then for each vertex `J` the sorted, deduplicated
/// vertices `I <= J` of its elements. Memory is linear in the number of blocks; no list of element-by-element
/// triplets with duplicates is ever formed (that list dominated peak memory at 1.35 GB for a 256^2 grid).
#[derive(Clone, Debug)]
pub struct HessianPattern {
    id: u64,
    num_vertices: usize,
    /// 1 (a scalar node) or 3, per node.
    width: Vec<u8>,
    block_col_ptr: Vec<u32>,
    block_rows: Vec<u32>,
    /// For each block, the offset of its first row within its block column.
    block_row_off: Vec<u32>,
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
}

/// Where each element of one term writes its Hessian blocks: `offsets[e * P + k]` is the offset `o` (see
/// [`HessianPattern`]) of the block of local pair `k` of element `e`, in
/// [`local_pairs`] order, with `P = n (n + 1) / 2` for a stencil of `n` vertices.
#[derive(Clone, Debug)]
pub struct ElementBlocks {
    pattern_id: u64,
    stencil_len: usize,
    offsets: Vec<u32>,
}

impl ElementBlocks {
    /// The stencil length the offsets were built for.
    pub fn stencil_len(&self) -> usize {
        self.stencil_len
    }

    /// The offsets of element `e`, one per local pair.
    pub fn element(&self, e: usize) -> &[u32] {
        let p = pairs_per_element(self.stencil_len);
        &self.offsets[e * p..(e + 1) * p]
    }
}

impl HessianPattern {
    /// Builds the pattern of the sum of `terms` over `num_vertices` vertices, and for each term the block
    /// offsets of its elements (same order as `terms`).
    ///
    /// Every vertex gets its diagonal block, touched by an element or not, so that a lumped mass can always
    /// be added on the diagonal.
    ///
    /// # Errors
    /// [`BuildError::VertexOutOfRange`] when an element names a vertex `>= num_vertices`;
    /// [`BuildError::PatternTooLarge`] beyond `u32` indices.
    pub fn build(
        num_vertices: usize,
        terms: &[&dyn Energy],
    ) -> Result<(HessianPattern, Vec<ElementBlocks>), BuildError> {
        if num_vertices >= (u32::MAX / 3) as usize {
            return Err(BuildError::PatternTooLarge {
                entries: 9 * num_vertices as u64,
            });
        }
        // Every term's stencils, flattened, validated.
        let mut stencils: Vec<Vec<u32>> = Vec::with_capacity(terms.len());
        for term in terms {
            let len = term.stencil_len();
            let mut flat = vec![0u32; len * term.num_elements()];
            for (e, out) in flat.chunks_exact_mut(len.max(1)).enumerate() {
                term.element_vertices(e, out);
                if let Some(&v) = out.iter().find(|&&v| v as usize >= num_vertices) {
                    return Err(BuildError::VertexOutOfRange {
                        term: term.name(),
                        element: e,
                        vertex: v,
                        num_vertices,
                    });
                }
            }
            stencils.push(flat);
        }
        // Vertex -> (term, element) incidence, as one CSR over a global element numbering.
        let mut first = Vec::with_capacity(terms.len() + 1);
        first.push(0u64);
        for (t, term) in terms.iter().enumerate() {
            first.push(first[t] + term.num_elements() as u64);
        }
        if first[terms.len()] >= u32::MAX as u64 {
            return Err(BuildError::PatternTooLarge {
                entries: first[terms.len()],
            });
        }
        let incidence = Csr::from_pairs(
            num_vertices,
            terms.iter().enumerate().flat_map(|(t, term)| {
                let len = term.stencil_len();
                let base = first[t] as u32;
                stencils[t]
                    .iter()
                    .enumerate()
                    .map(move |(i, &v)| (v, base + (i / len) as u32))
            }),
        );
        let locate = |g: u32| -> (usize, usize) {
            let t = first.partition_point(|&f| f <= g as u64) - 1;
            (t, (g as u64 - first[t]) as usize)
        };
        // Node widths: 1 where every stencil slot naming the node is scalar, else 3.
        let mut scalar_refs = vec![0u8; num_vertices]; // bit 0: some slot scalar, bit 1: some not
        for (term, flat) in terms.iter().zip(&stencils) {
            let (len, mask) = (term.stencil_len(), term.scalar_slots());
            for (i, &v) in flat.iter().enumerate() {
                scalar_refs[v as usize] |= if mask >> (i % len.max(1)) & 1 == 1 {
                    1
                } else {
                    2
                };
            }
        }
        let width: Vec<u8> = scalar_refs
            .iter()
            .map(|&r| if r == 1 { 1 } else { 3 })
            .collect();
        // Block columns: the vertices I <= J of J's elements, sorted and deduplicated.
        let mut block_col_ptr = Vec::with_capacity(num_vertices + 1);
        block_col_ptr.push(0u32);
        let mut block_rows: Vec<u32> = Vec::new();
        let mut scratch: Vec<u32> = Vec::new();
        for j in 0..num_vertices as u32 {
            scratch.clear();
            scratch.push(j);
            for &g in incidence.row(j as usize) {
                let (t, e) = locate(g);
                let len = terms[t].stencil_len();
                scratch.extend(
                    stencils[t][e * len..(e + 1) * len]
                        .iter()
                        .copied()
                        .filter(|&i| i <= j),
                );
            }
            scratch.sort_unstable();
            scratch.dedup();
            block_rows.extend_from_slice(&scratch);
            block_col_ptr.push(block_rows.len() as u32);
        }
        // Scalar columns.
        let mut entries = 0u64;
        let mut block_row_off = Vec::with_capacity(block_rows.len());
        for j in 0..num_vertices {
            let rows = &block_rows[block_col_ptr[j] as usize..block_col_ptr[j + 1] as usize];
            let mut off = 0u32;
            for &i in rows {
                block_row_off.push(off);
                off += width[i as usize] as u32;
            }
            let (wj, s) = (width[j] as u64, (off - width[j] as u32) as u64);
            entries += wj * s + wj * (wj + 1) / 2;
        }
        if entries >= u32::MAX as u64 {
            return Err(BuildError::PatternTooLarge { entries });
        }
        let mut col_ptr = Vec::with_capacity(3 * num_vertices + 1);
        col_ptr.push(0u32);
        let mut row_idx = Vec::with_capacity(entries as usize);
        for j in 0..num_vertices {
            let rows = &block_rows[block_col_ptr[j] as usize..block_col_ptr[j + 1] as usize];
            let (diag, off) = rows
                .split_last()
                .expect("the diagonal block is always present");
            for c in 0..3u32 {
                if c < width[j] as u32 {
                    for &i in off {
                        row_idx.extend((0..width[i as usize] as u32).map(|r| 3 * i + r));
                    }
                    row_idx.extend((0..=c).map(|r| 3 * diag + r));
                }
                col_ptr.push(row_idx.len() as u32);
            }
        }
        let pattern = HessianPattern {
            id: NEXT_PATTERN_ID.fetch_add(1, Ordering::Relaxed),
            num_vertices,
            width,
            block_col_ptr,
            block_rows,
            block_row_off,
            col_ptr,
            row_idx,
        };
        let element_blocks = terms
            .iter()
            .zip(&stencils)
            .map(|(term, flat)| pattern.element_blocks_from(term.stencil_len(), flat))
            .collect();
        Ok((pattern, element_blocks))
    }

    fn element_blocks_from(&self, len: usize, flat: &[u32]) -> ElementBlocks {
        let p = pairs_per_element(len);
        let mut offsets = Vec::with_capacity(p * flat.len() / len.max(1));
        for v in flat.chunks_exact(len.max(1)) {
            for (a, b) in local_pairs(len) {
                let (i, j) = (v[a].min(v[b]), v[a].max(v[b]));
                offsets.push(self.block_offset(i, j).expect("pair is in the pattern"));
            }
        }
        ElementBlocks {
            pattern_id: self.id,
            stencil_len: len,
            offsets,
        }
    }

    /// The offset `o` of block `(i, j)`, `i <= j`, or `None` if the block is not in the pattern.
    pub fn block_offset(&self, i: u32, j: u32) -> Option<u32> {
        let (s, e) = (
            self.block_col_ptr[j as usize] as usize,
            self.block_col_ptr[j as usize + 1] as usize,
        );
        let p = self.block_rows[s..e].binary_search(&i).ok()?;
        Some(self.col_ptr[3 * j as usize] + self.block_row_off[s + p])
    }

    /// `s_J`: the number of off-diagonal rows in each scalar column of block column `j` (the widths of
    /// its off-diagonal blocks summed).
    #[inline]
    fn stride(&self, j: u32) -> usize {
        let j = j as usize;
        (self.col_ptr[3 * j + 1] - self.col_ptr[3 * j]) as usize - 1
    }

    /// The width of node `v`: 1 for a scalar node (one row and column, `3v`), else 3.
    #[inline]
    pub fn width(&self, v: usize) -> usize {
        self.width[v] as usize
    }

    /// The number of scalar nodes (width 1).
    pub fn num_scalar_nodes(&self) -> usize {
        self.width.iter().filter(|&&w| w == 1).count()
    }

    /// The number of vertices `n` (the matrix is `3n x 3n`).
    pub fn num_vertices(&self) -> usize {
        self.num_vertices
    }

    /// The number of rows (and columns), `3n`.
    pub fn dim(&self) -> usize {
        3 * self.num_vertices
    }

    /// The number of stored 3 x 3 blocks (upper triangle, diagonal blocks included).
    pub fn num_blocks(&self) -> usize {
        self.block_rows.len()
    }

    /// The number of stored scalar entries (upper triangle).
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The block rows `I <= j` of block column `j`, ascending (the last one is `j`).
    pub fn block_column(&self, j: usize) -> &[u32] {
        &self.block_rows[self.block_col_ptr[j] as usize..self.block_col_ptr[j + 1] as usize]
    }

    /// Column pointers of the scalar upper-triangular CSC structure (`3n + 1` entries).
    pub fn col_ptr(&self) -> &[u32] {
        &self.col_ptr
    }

    /// Row indices of the scalar upper-triangular CSC structure, ascending within each column.
    pub fn row_idx(&self) -> &[u32] {
        &self.row_idx
    }

    /// The number of vertices coupled to each vertex, itself included: the block count of each block row
    /// of the full symmetric matrix.
    pub fn blocks_per_row(&self) -> Vec<usize> {
        let mut count = vec![0usize; self.num_vertices];
        for j in 0..self.num_vertices {
            for &i in self.block_column(j) {
                count[j] += 1;
                if i as usize != j {
                    count[i as usize] += 1;
                }
            }
        }
        count
    }
}

/// Values on a [`HessianPattern`]: the upper triangle of the symmetric Hessian, in CSC order.
#[derive(Clone, Debug)]
pub struct SparseHessian {
    pattern: Arc<HessianPattern>,
    values: Vec<f64>,
}

impl SparseHessian {
    /// All zero on `pattern`.
    pub fn zeros(pattern: Arc<HessianPattern>) -> SparseHessian {
        let values = vec![0.0; pattern.nnz()];
        SparseHessian { pattern, values }
    }

    /// The pattern.
    pub fn pattern(&self) -> &HessianPattern {
        &self.pattern
    }

    /// The shared pattern.
    pub fn pattern_arc(&self) -> &Arc<HessianPattern> {
        &self.pattern
    }

    /// The stored values, aligned with [`HessianPattern::row_idx`].
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The stored values, mutable (for a solver that adds its own terms in place).
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// Sets every stored value to zero, keeping the pattern.
    pub fn fill_zero(&mut self) {
        self.values.fill(0.0);
    }

    /// The number of rows (and columns), `3n`.
    pub fn dim(&self) -> usize {
        self.pattern.dim()
    }

    /// Adds `d[k]` to the diagonal entry `(k, k)`, `d.len() == 3n` (a lumped mass matrix over `dt^2`).
    /// A DOF without a column (the `.y`, `.z` of a scalar node) takes no entry: its `d[k]` must be 0.
    ///
    /// # Panics
    /// If `d.len() != 3n`, or `d[k] != 0` for a DOF without a column.
    pub fn add_diagonal(&mut self, d: &[f64]) {
        assert_eq!(d.len(), self.dim(), "add_diagonal: one entry per DOF");
        let cp = &self.pattern.col_ptr;
        for (k, &dk) in d.iter().enumerate() {
            if cp[k + 1] > cp[k] {
                self.values[cp[k + 1] as usize - 1] += dk;
            } else {
                assert!(
                    dk == 0.0,
                    "add_diagonal: DOF {k} has no column (a scalar node's .y or .z)"
                );
            }
        }
    }

    /// The diagonal, `3n` entries (0 for a DOF without a column).
    pub fn diagonal(&self) -> Vec<f64> {
        let cp = &self.pattern.col_ptr;
        (0..self.dim())
            .map(|k| {
                if cp[k + 1] > cp[k] {
                    self.values[cp[k + 1] as usize - 1]
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// `y = H x` with the full symmetric `H` (each stored off-diagonal entry acts twice).
    ///
    /// # Panics
    /// If `x` or `y` does not have `3n` entries.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        let n = self.dim();
        assert!(
            x.len() == n && y.len() == n,
            "mul_vec: vectors of length 3n"
        );
        y.fill(0.0);
        let p = &self.pattern;
        for j in 0..n {
            let (s, e) = (p.col_ptr[j] as usize, p.col_ptr[j + 1] as usize);
            let xj = x[j];
            let mut yj = 0.0;
            for k in s..e {
                let i = p.row_idx[k] as usize;
                let v = self.values[k];
                y[i] += v * xj;
                if i != j {
                    yj += v * x[i];
                }
            }
            y[j] += yj;
        }
    }

    /// The 3 x 3 block `(i, j)` of the full symmetric matrix, or `None` outside the pattern (a scalar
    /// node's rows and columns beyond the first are zero).
    pub fn block(&self, i: usize, j: usize) -> Option<Matrix3<f64>> {
        let (lo, hi) = (i.min(j) as u32, i.max(j) as u32);
        let o = self.pattern.block_offset(lo, hi)? as usize;
        let s = self.pattern.stride(hi);
        let (wr, wc) = (
            self.pattern.width(lo as usize),
            self.pattern.width(hi as usize),
        );
        let mut b = Matrix3::zeros();
        for c in 0..wc {
            for r in 0..wr {
                b[(r, c)] = if lo == hi && r > c {
                    self.values[o + r * s + r * (r + 1) / 2 + c]
                } else {
                    self.values[o + c * s + c * (c + 1) / 2 + r]
                };
            }
        }
        Some(if i <= j { b } else { b.transpose() })
    }

    /// The full symmetric matrix, dense (tests and small diagnostics only: `9 n^2` numbers).
    pub fn to_dense(&self) -> DMatrix<f64> {
        let n = self.dim();
        let p = &self.pattern;
        let mut m = DMatrix::zeros(n, n);
        for j in 0..n {
            for k in p.col_ptr[j] as usize..p.col_ptr[j + 1] as usize {
                let i = p.row_idx[k] as usize;
                m[(i, j)] = self.values[k];
                m[(j, i)] = self.values[k];
            }
        }
        m
    }

    /// The full symmetric matrix (both triangles) in CSC form `(col_ptr, row_idx, values)`, rows ascending,
    /// for solvers that want the whole matrix (faer's general sparse LU, or CG).
    pub fn to_full_csc(&self) -> (Vec<u32>, Vec<u32>, Vec<f64>) {
        let n = self.dim();
        let p = &self.pattern;
        // Column j of the full matrix: its upper part (stored column j), then the mirrored entries of row j
        // from the columns to its right, which come in ascending column order and so in ascending row order.
        let mut count = vec![0u32; n + 1];
        for j in 0..n {
            for k in p.col_ptr[j] as usize..p.col_ptr[j + 1] as usize {
                let i = p.row_idx[k] as usize;
                count[j + 1] += 1;
                if i != j {
                    count[i + 1] += 1;
                }
            }
        }
        for j in 0..n {
            count[j + 1] += count[j];
        }
        let col_ptr = count.clone();
        let total = col_ptr[n] as usize;
        let mut rows = vec![0u32; total];
        let mut vals = vec![0.0; total];
        let mut next: Vec<u32> = col_ptr[..n].to_vec();
        for (j, next_j) in next.iter_mut().enumerate() {
            for k in p.col_ptr[j] as usize..p.col_ptr[j + 1] as usize {
                let slot = *next_j as usize;
                rows[slot] = p.row_idx[k];
                vals[slot] = self.values[k];
                *next_j += 1;
            }
        }
        // Upper parts are now at the start of each column; append the lower parts in ascending row order.
        for j in 0..n {
            for k in p.col_ptr[j] as usize..p.col_ptr[j + 1] as usize {
                let i = p.row_idx[k] as usize;
                if i != j {
                    let slot = next[i] as usize;
                    rows[slot] = j as u32;
                    vals[slot] = self.values[k];
                    next[i] += 1;
                }
            }
        }
        (col_ptr, rows, vals)
    }

    /// A sink through which one term's elements add their blocks.
    ///
    /// # Errors
    /// [`BuildError::PatternMismatch`] if `blocks` was built for another pattern.
    pub fn sink<'a>(
        &'a mut self,
        term: &'static str,
        blocks: &'a ElementBlocks,
    ) -> Result<HessianSink<'a>, BuildError> {
        if blocks.pattern_id != self.pattern.id {
            return Err(BuildError::PatternMismatch { term });
        }
        Ok(HessianSink {
            values: &mut self.values,
            blocks,
            pattern: &self.pattern,
        })
    }
}

/// Write access to the values of a [`SparseHessian`] for the elements of one term.
///
/// [`HessianSink::scatter`] is the only place where local element blocks become global entries.
pub struct HessianSink<'a> {
    values: &'a mut [f64],
    blocks: &'a ElementBlocks,
    pattern: &'a HessianPattern,
}

impl std::fmt::Debug for HessianSink<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HessianSink")
            .field("values", &self.values.len())
            .finish_non_exhaustive()
    }
}

impl HessianSink<'_> {
    /// Whether the sink's offsets fit `elements` elements of `stencil_len` vertices.
    pub(crate) fn covers(&self, elements: usize, stencil_len: usize) -> bool {
        self.blocks.stencil_len == stencil_len
            && self.blocks.offsets.len() == elements * pairs_per_element(stencil_len)
    }

    /// The number of elements the sink's offsets were built for.
    pub(crate) fn elements(&self) -> usize {
        self.blocks.offsets.len() / pairs_per_element(self.blocks.stencil_len).max(1)
    }

    /// The stencil length the sink's offsets were built for.
    pub fn stencil_len(&self) -> usize {
        self.blocks.stencil_len
    }

    /// Adds the Hessian `h` of element `e` (local blocks `h[a][b] = d^2E / dx_a dx_b`, vertices in the
    /// order `vertices`) to the global matrix. Only the upper triangle is written: block `(a, b)` goes to
    /// global block `(v_a, v_b)` when `v_a < v_b`, its transpose `h[b][a]` when `v_a > v_b`; for a diagonal
    /// block only its upper triangle is read, and a pair with `v_a == v_b`, `a != b` (a stencil that names a
    /// vertex twice) adds `h[a][b] + h[b][a]` to the diagonal block. Of a scalar node's rows and columns
    /// only the first is read (the others are zero by [`Energy::scalar_slots`]'s contract).
    ///
    /// # Panics
    /// If `N` differs from the sink's stencil length (a programming error of an `Energy` implementation).
    #[inline]
    pub fn scatter<const N: usize>(
        &mut self,
        e: usize,
        vertices: &[u32; N],
        h: &[[Matrix3<f64>; N]; N],
    ) {
        assert_eq!(N, self.blocks.stencil_len, "scatter: stencil length");
        let offsets = self.blocks.element(e);
        let width = &self.pattern.width;
        let mut k = 0;
        for a in 0..N {
            for b in a..N {
                let (va, vb) = (vertices[a], vertices[b]);
                let o = offsets[k] as usize;
                k += 1;
                if va != vb {
                    let (i, j, block) = if va < vb {
                        (va, vb, &h[a][b])
                    } else {
                        (vb, va, &h[b][a])
                    };
                    let s = self.pattern.stride(j);
                    let col = [o, o + s + 1, o + 2 * s + 3];
                    match (width[i as usize], width[j as usize]) {
                        (3, 3) => {
                            for c in 0..3 {
                                let dst = &mut self.values[col[c]..col[c] + 3];
                                dst[0] += block[(0, c)];
                                dst[1] += block[(1, c)];
                                dst[2] += block[(2, c)];
                            }
                        }
                        (3, _) => {
                            let dst = &mut self.values[o..o + 3];
                            dst[0] += block[(0, 0)];
                            dst[1] += block[(1, 0)];
                            dst[2] += block[(2, 0)];
                        }
                        (_, 3) => {
                            for c in 0..3 {
                                self.values[col[c]] += block[(0, c)];
                            }
                        }
                        _ => self.values[o] += block[(0, 0)],
                    }
                } else {
                    let s = self.pattern.stride(va);
                    let block = if a == b { h[a][a] } else { h[a][b] + h[b][a] };
                    self.values[o] += block[(0, 0)];
                    if width[va as usize] == 3 {
                        self.values[o + s + 1] += block[(0, 1)];
                        self.values[o + s + 2] += block[(1, 1)];
                        self.values[o + 2 * s + 3] += block[(0, 2)];
                        self.values[o + 2 * s + 4] += block[(1, 2)];
                        self.values[o + 2 * s + 5] += block[(2, 2)];
                    }
                }
            }
        }
    }
}
