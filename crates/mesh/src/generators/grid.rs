//! Rectangular grids of triangles, in four triangulation patterns.

use nalgebra::{Vector2, Vector3};

use crate::error::GeneratorError;
use crate::trimesh::TriMesh;

/// The plane a grid lies in. The grid's first axis runs along `e1`, its second along `e2`, and its
/// triangles are counter-clockwise seen from the normal `e1 x e2`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Plane {
    /// `e1 = x`, `e2 = y`, normal `+z` (plates).
    #[default]
    XY,
    /// `e1 = x`, `e2 = z`, normal `-y` (hanging cloth with gravity along y).
    XZ,
    /// `e1 = y`, `e2 = z`, normal `+x`.
    YZ,
}

impl Plane {
    /// The in-plane axes `(e1, e2)`.
    pub fn axes(self) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            Plane::XY => (Vector3::x(), Vector3::y()),
            Plane::XZ => (Vector3::x(), Vector3::z()),
            Plane::YZ => (Vector3::y(), Vector3::z()),
        }
    }
}

/// How each grid cell is cut into triangles. With `v(i, j) = j (nx + 1) + i` and cell `c = j nx + i`:
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Diagonal {
    /// Along `v(i,j) - v(i+1,j+1)`: triangle `2c = [v(i,j), v(i+1,j), v(i+1,j+1)]`,
    /// `2c+1 = [v(i,j), v(i+1,j+1), v(i,j+1)]`.
    #[default]
    IJ,
    /// Along `v(i+1,j) - v(i,j+1)`: `2c = [v(i,j), v(i+1,j), v(i,j+1)]`, `2c+1 = [v(i+1,j), v(i+1,j+1), v(i,j+1)]`.
    JI,
    /// [`Diagonal::IJ`] where `i + j` is even, [`Diagonal::JI`] where it is odd.
    Alternating,
    /// A centre vertex `m = (nx+1)(ny+1) + c` per cell and four triangles around it:
    /// `4c = [v(i,j), v(i+1,j), m]`, `4c+1 = [v(i+1,j), v(i+1,j+1), m]`, `4c+2 = [v(i+1,j+1), v(i,j+1), m]`,
    /// `4c+3 = [v(i,j+1), v(i,j), m]`.
    Crossed,
}

/// A rectangular grid of `nx x ny` cells of total size `lx x ly`.
///
/// Vertex `(i, j)` has id `j (nx + 1) + i` and sits at `origin + (lx i / nx) e1 + (ly j / ny) e2`; its
/// material coordinate is `(lx i / nx, ly j / ny)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub cells: [usize; 2],
    pub size: [f64; 2],
    pub origin: Vector3<f64>,
    pub plane: Plane,
    pub diagonal: Diagonal,
}

impl Grid {
    /// A grid of `nx x ny` cells of size `lx x ly` in the XY plane at the origin, cut along `ij`.
    pub fn new(cells: [usize; 2], size: [f64; 2]) -> Grid {
        Grid {
            cells,
            size,
            origin: Vector3::zeros(),
            plane: Plane::XY,
            diagonal: Diagonal::IJ,
        }
    }

    /// The same grid in another plane.
    pub fn plane(self, plane: Plane) -> Grid {
        Grid { plane, ..self }
    }

    /// The same grid with another triangulation pattern.
    pub fn diagonal(self, diagonal: Diagonal) -> Grid {
        Grid { diagonal, ..self }
    }

    /// The same grid moved to `origin`.
    pub fn origin(self, origin: Vector3<f64>) -> Grid {
        Grid { origin, ..self }
    }

    /// Id of grid vertex `(i, j)`.
    pub fn vertex(&self, i: usize, j: usize) -> u32 {
        (j * (self.cells[0] + 1) + i) as u32
    }

    /// The corners of every cell, `[v(i,j), v(i+1,j), v(i+1,j+1), v(i,j+1)]`, in cell order `c = j nx + i`.
    pub fn quads(&self) -> Vec<[u32; 4]> {
        let [nx, ny] = self.cells;
        let mut q = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                q.push([
                    self.vertex(i, j),
                    self.vertex(i + 1, j),
                    self.vertex(i + 1, j + 1),
                    self.vertex(i, j + 1),
                ]);
            }
        }
        q
    }

    /// Builds the mesh, with material coordinates.
    pub fn build(&self) -> Result<TriMesh, GeneratorError> {
        let [nx, ny] = self.cells;
        let [lx, ly] = self.size;
        if nx == 0 || ny == 0 {
            return Err(GeneratorError::new(
                "grid",
                "cells",
                format!("{:?}", self.cells),
                "at least 1 cell in each direction",
            ));
        }
        // Checked: a huge cell count must be an error, not an overflow (a panic in debug builds).
        let vertices = (nx.checked_add(1))
            .zip(ny.checked_add(1))
            .and_then(|(a, b)| a.checked_mul(b))
            .zip(nx.checked_mul(ny))
            .and_then(|(corners, centres)| corners.checked_add(centres));
        if vertices.is_none_or(|v| v >= u32::MAX as usize / 4) {
            return Err(GeneratorError::new(
                "grid",
                "cells",
                format!("{:?}", self.cells),
                "fewer than 2^30 vertices",
            ));
        }
        for s in [lx, ly] {
            if !(s.is_finite() && s > 0.0) {
                return Err(GeneratorError::new(
                    "grid",
                    "size",
                    format!("{:?}", self.size),
                    "finite lengths > 0",
                ));
            }
        }
        if !self.origin.iter().all(|c| c.is_finite()) {
            return Err(GeneratorError::new(
                "grid",
                "origin",
                format!("{:?}", self.origin.as_slice()),
                "finite coordinates",
            ));
        }
        let (e1, e2) = self.plane.axes();
        let mut uv = Vec::with_capacity((nx + 1) * (ny + 1));
        for j in 0..=ny {
            for i in 0..=nx {
                uv.push(Vector2::new(
                    lx * i as f64 / nx as f64,
                    ly * j as f64 / ny as f64,
                ));
            }
        }
        let mut tris = Vec::with_capacity(2 * nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let (a, b, c, d) = (
                    self.vertex(i, j),
                    self.vertex(i + 1, j),
                    self.vertex(i + 1, j + 1),
                    self.vertex(i, j + 1),
                );
                let ij = match self.diagonal {
                    Diagonal::IJ => true,
                    Diagonal::JI => false,
                    Diagonal::Alternating => (i + j) % 2 == 0,
                    Diagonal::Crossed => {
                        let m = uv.len() as u32;
                        uv.push(Vector2::new(
                            lx * (i as f64 + 0.5) / nx as f64,
                            ly * (j as f64 + 0.5) / ny as f64,
                        ));
                        tris.extend([[a, b, m], [b, c, m], [c, d, m], [d, a, m]]);
                        continue;
                    }
                };
                if ij {
                    tris.extend([[a, b, c], [a, c, d]]);
                } else {
                    tris.extend([[a, b, d], [b, c, d]]);
                }
            }
        }
        let positions = uv
            .iter()
            .map(|p| self.origin + e1 * p.x + e2 * p.y)
            .collect();
        TriMesh::with_uv(positions, tris, uv).map_err(|e| {
            GeneratorError::new(
                "grid",
                "size",
                format!("{:?} ({e})", self.size),
                "cells that are not degenerate",
            )
        })
    }
}
