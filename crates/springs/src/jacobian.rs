//! Force Jacobians as lists of 3x3 blocks: the assembled form for tests and for anyone who wants to build
//! a sparse matrix from them.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::error::SpringError;
use crate::spring::SIGNS;

/// A `3n x 3n` matrix stored as `(row vertex, column vertex, 3x3 block)` triplets; duplicates add.
///
/// Block `(r, c)` occupies rows `3r..3r+3` and columns `3c..3c+3` (vertex `v` owns DOFs `3v, 3v+1, 3v+2`).
/// Springs add their four blocks through [`BlockTriplets::add_spring`], the one place where a spring's
/// local order becomes global.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockTriplets {
    num_vertices: usize,
    blocks: Vec<(u32, u32, Matrix3<f64>)>,
}

impl BlockTriplets {
    /// An empty `3n x 3n` matrix.
    pub fn new(num_vertices: usize) -> BlockTriplets {
        BlockTriplets {
            num_vertices,
            blocks: Vec::new(),
        }
    }

    /// An empty matrix with room for `capacity` blocks.
    pub fn with_capacity(num_vertices: usize, capacity: usize) -> BlockTriplets {
        BlockTriplets {
            num_vertices,
            blocks: Vec::with_capacity(capacity),
        }
    }

    /// The number of vertices `n` (the matrix is `3n x 3n`).
    pub fn num_vertices(&self) -> usize {
        self.num_vertices
    }

    /// The triplets, in the order they were added.
    pub fn blocks(&self) -> &[(u32, u32, Matrix3<f64>)] {
        &self.blocks
    }

    /// Adds `block` at block position `(row, col)`.
    ///
    /// # Errors
    /// [`SpringError::BlockOutOfRange`] if `row` or `col` is not a vertex.
    pub fn push(&mut self, row: u32, col: u32, block: Matrix3<f64>) -> Result<(), SpringError> {
        if row as usize >= self.num_vertices || col as usize >= self.num_vertices {
            return Err(SpringError::BlockOutOfRange {
                row,
                col,
                vertices: self.num_vertices,
            });
        }
        self.blocks.push((row, col, block));
        Ok(())
    }

    /// Adds a spring's four blocks: `block` is `df_0/dy_0` in the spring's local order, and block
    /// `(vertices[a], vertices[b])` receives `SIGNS[a][b] * block`.
    ///
    /// # Errors
    /// [`SpringError::BlockOutOfRange`] if a vertex is not a vertex of this matrix (nothing is added).
    pub fn add_spring(
        &mut self,
        vertices: [u32; 2],
        block: &Matrix3<f64>,
    ) -> Result<(), SpringError> {
        if let Some(&v) = vertices.iter().find(|&&v| v as usize >= self.num_vertices) {
            return Err(SpringError::BlockOutOfRange {
                row: v,
                col: v,
                vertices: self.num_vertices,
            });
        }
        for (a, row) in SIGNS.iter().enumerate() {
            for (b, &sign) in row.iter().enumerate() {
                self.blocks.push((vertices[a], vertices[b], block * sign));
            }
        }
        Ok(())
    }

    /// The dense `3n x 3n` matrix (duplicates summed). For tests and small systems.
    pub fn to_dense(&self) -> DMatrix<f64> {
        let n = 3 * self.num_vertices;
        let mut m = DMatrix::zeros(n, n);
        for (r, c, b) in &self.blocks {
            let (r, c) = (3 * *r as usize, 3 * *c as usize);
            let mut view = m.view_mut((r, c), (3, 3));
            view += b;
        }
        m
    }

    /// The product `A y` for `y` given per vertex.
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if `y` does not have one entry per vertex.
    pub fn mul(&self, y: &[Vector3<f64>]) -> Result<Vec<Vector3<f64>>, SpringError> {
        if y.len() != self.num_vertices {
            return Err(SpringError::VertexCount {
                what: "the vector multiplied by a Jacobian",
                len: y.len(),
                vertices: self.num_vertices,
            });
        }
        let mut out = vec![Vector3::zeros(); self.num_vertices];
        for (r, c, b) in &self.blocks {
            out[*r as usize] += b * y[*c as usize];
        }
        Ok(out)
    }
}
