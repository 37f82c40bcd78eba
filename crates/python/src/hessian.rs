//! The full symmetric Hessian in CSC form, from drape's upper-triangle storage, for `scipy.sparse`.
//!
//! drape stores the upper triangle of `H` on a pattern built once ([`SparseHessian`]); scipy users expect
//! the whole matrix. [`FullCsc`] is computed once per pattern: the full matrix's column pointers and row
//! indices, and for each of its entries the upper-triangle value it copies (`src`), found by running
//! drape-forces' own [`SparseHessian::to_full_csc`] on values that are their own positions. A Hessian
//! is then one gather per call.
//!
//! **Director unknowns.** A midedge shell's director nodes use only their first slot (the angle), and
//! their other two slots have empty rows and columns. The Python matrix drops them: its unknowns are the
//! `3n` vertex coordinates followed by the `e` director angles, in edge order.

use std::sync::Arc;

use drape_forces::{HessianPattern, SparseHessian};

/// Column pointers and row indices, in the narrowest integer type scipy would pick for them (int32 below
/// 2^31 entries), so that handing them to scipy copies them once and converts nothing.
#[derive(Clone, Debug)]
pub enum Indices {
    I32 { indptr: Vec<i32>, indices: Vec<i32> },
    I64 { indptr: Vec<i64>, indices: Vec<i64> },
}

/// The full symmetric matrix's structure, with the upper-triangle value behind each entry.
#[derive(Clone, Debug)]
pub struct FullCsc {
    /// The matrix is `dim x dim`: `3 vertices + directors`.
    pub dim: usize,
    pub structure: Indices,
    /// `full value k = upper value src[k]`.
    pub src: Vec<u32>,
}

impl FullCsc {
    /// The structure of the full matrix on `pattern`, whose first `vertices` nodes are vertices and the
    /// rest director nodes (one slot each).
    pub fn new(pattern: &Arc<HessianPattern>, vertices: usize) -> FullCsc {
        let mut tagged = SparseHessian::zeros(pattern.clone());
        for (k, v) in tagged.values_mut().iter_mut().enumerate() {
            // exact: nnz < 2^32 < 2^53
            *v = k as f64;
        }
        let (col_ptr, rows, vals) = tagged.to_full_csc();
        let nodes = pattern.num_vertices();
        // where each of drape's DOFs goes: vertex DOFs stay, a director's angle goes after them, a
        // director's unused slots nowhere
        let target = |d: usize| -> Option<usize> {
            let (v, c) = (d / 3, d % 3);
            if v < vertices {
                Some(d)
            } else if c == 0 {
                Some(3 * vertices + (v - vertices))
            } else {
                None
            }
        };
        let dim = 3 * vertices + (nodes - vertices);
        let mut indptr = Vec::with_capacity(dim + 1);
        indptr.push(0i64);
        let mut indices = Vec::with_capacity(rows.len());
        let mut src = Vec::with_capacity(rows.len());
        // A director's unused slots carry nothing: in the whole model's pattern they have no column
        // and appear in no row; in the pattern of one term that does not touch the directors, the
        // director node is a plain node whose (zero) diagonal block is stored. Either way every entry
        // in them is an exact zero, and dropping them loses nothing.
        for j in 0..3 * nodes {
            if target(j).is_none() {
                continue;
            }
            for k in col_ptr[j] as usize..col_ptr[j + 1] as usize {
                if let Some(i) = target(rows[k] as usize) {
                    indices.push(i as i64);
                    src.push(vals[k] as u32);
                }
            }
            indptr.push(indices.len() as i64);
        }
        debug_assert_eq!(indptr.len(), dim + 1);
        let structure = if indices.len() < i32::MAX as usize && dim < i32::MAX as usize {
            Indices::I32 {
                indptr: indptr.iter().map(|&v| v as i32).collect(),
                indices: indices.iter().map(|&v| v as i32).collect(),
            }
        } else {
            Indices::I64 { indptr, indices }
        };
        FullCsc {
            dim,
            structure,
            src,
        }
    }

    /// `(indptr[j], row index of entry k)` as `usize`, for checks.
    pub fn column_start(&self, j: usize) -> usize {
        match &self.structure {
            Indices::I32 { indptr, .. } => indptr[j] as usize,
            Indices::I64 { indptr, .. } => indptr[j] as usize,
        }
    }

    /// The row of stored entry `k`.
    pub fn row(&self, k: usize) -> usize {
        match &self.structure {
            Indices::I32 { indices, .. } => indices[k] as usize,
            Indices::I64 { indices, .. } => indices[k] as usize,
        }
    }

    /// The full matrix's values from the upper triangle's, into `out` (`src.len()` entries). A copy, so
    /// the same bits on any number of threads; large matrices are gathered in blocks on rayon's pool
    /// (the mirrored half reads the upper values out of order, and is bound by memory latency).
    pub fn gather(&self, upper: &[f64], out: &mut [f64]) {
        use rayon::prelude::*;
        const BLOCK: usize = 1 << 15;
        let copy = |(o, s): (&mut [f64], &[u32])| {
            for (o, &s) in o.iter_mut().zip(s) {
                *o = upper[s as usize];
            }
        };
        if out.len() <= BLOCK {
            copy((out, &self.src));
        } else {
            out.par_chunks_mut(BLOCK)
                .zip(self.src.par_chunks(BLOCK))
                .for_each(copy);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use drape_forces::{Energy, Potential, Projection, ReducedAd};
    use nalgebra::Vector3;

    /// The gathered full matrix is the dense symmetric matrix drape-forces builds (`to_dense`), entry
    /// for entry, on a perturbed cloth with a membrane and a hinge term.
    #[test]
    fn full_matrix_equals_drape_forces_dense_hessian() {
        let mesh = drape_mesh::Grid::new([3, 2], [1.0, 0.7]).build().unwrap();
        let cloth = drape_energy::PlaneStress::new("cloth", 1e5, 0.3, 1e-3).unwrap();
        let terms: Vec<Box<dyn Energy>> = vec![
            Box::new(ReducedAd::new(std::sync::Arc::new(
                drape_energy::StvkMembrane::new(&mesh, cloth, drape_energy::RestFrame::Flattened)
                    .unwrap(),
            ))),
            Box::new(ReducedAd::new(std::sync::Arc::new(
                drape_energy::HingeBending::new(&mesh, cloth).unwrap(),
            ))),
        ];
        let mut potential = Potential::new(mesh.num_vertices(), terms).unwrap();
        let x: Vec<Vector3<f64>> = mesh
            .positions()
            .iter()
            .enumerate()
            .map(|(i, p)| p + Vector3::new(0.01 * i as f64, -0.02, 0.03 * (i % 3) as f64))
            .collect();
        let full = FullCsc::new(potential.pattern_arc(), mesh.num_vertices());
        let eval = potential.gradient_hessian(&x, Projection::None).unwrap();
        let dense = eval.hessian.to_dense();
        let mut values = vec![0.0; full.src.len()];
        full.gather(eval.hessian.values(), &mut values);
        let n = full.dim;
        assert_eq!(n, dense.nrows());
        let mut rebuilt = nalgebra::DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            for k in full.column_start(j)..full.column_start(j + 1) {
                rebuilt[(full.row(k), j)] = values[k];
            }
        }
        assert!(dense.iter().any(|&v| v != 0.0));
        assert!(matches!(full.structure, Indices::I32 { .. }));
        assert_eq!(rebuilt, dense);
    }
}
