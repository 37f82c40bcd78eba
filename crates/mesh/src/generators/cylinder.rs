//! Cylinders: a full tube or an open curved panel, the curved rest shapes of thin-shell tests.

use std::f64::consts::TAU;

use nalgebra::{Vector2, Vector3};

use crate::error::GeneratorError;
use crate::trimesh::TriMesh;

/// A cylinder of radius `R` and length `L` around the axis through `origin` along `+z`, covering the
/// angle `phi in [0, angle]` measured from `+x` towards `+y`.
///
/// **Closed or open.** `angle == TAU` (exactly `2.0 * std::f64::consts::PI`) gives a tube that is closed
/// around: the seam at `phi = 0 = 2pi` is shared, not duplicated, so the tube has two boundary loops and
/// Euler characteristic 0. The generator gives such a tube **no material coordinates**: a chart of it
/// needs a UV seam (the vertices on `phi = 0` would need `u = 0` and `u = 2 pi R` at once), which a mesh
/// can carry per triangle corner ([`TriMesh::with_corner_uv`](crate::TriMesh::with_corner_uv), as an OBJ
/// file's `f v/vt` does) but this generator does not build; energies take their rest shape from each rest
/// triangle flattened. Any `angle < TAU` gives an open panel (a disc topologically,
/// Euler characteristic 1) with a slit of arc length `R (2 pi - angle)`, and carries the UV
/// `(R phi, z)`: arc length around and the axial coordinate. That chart is isometric on the smooth
/// cylinder, so a panel's UV rest shape is the flat sheet it was rolled from.
///
/// **Numbering.** With `n = segments_around`, `m = segments_along`, and `columns = n` (closed) or `n + 1`
/// (open), vertex `(i, j)`, `i in 0..columns`, `j in 0..=m`, has id `j * columns + i` and sits at
/// `origin + (R cos phi_i, R sin phi_i, L j / m)` with `phi_i = angle * i / n`. Cell `c = j n + i`
/// (`i in 0..n`, `j in 0..m`) has the corners `a = (i, j)`, `b = (i + 1, j)`, `c = (i + 1, j + 1)`,
/// `d = (i, j + 1)`, the column `i + 1` taken modulo `n` on a closed tube, and is cut along `a - c`:
/// triangle `2c = [a, b, c]`, triangle `2c + 1 = [a, c, d]` (as [`Diagonal::IJ`](super::Diagonal::IJ)
/// on a grid).
///
/// **Orientation.** Triangles are counter-clockwise in the `(phi, z)` chart. Since
/// `d/dphi x d/dz = (R cos phi, R sin phi, 0)`, every normal `(x1 - x0) x (x2 - x0)` points **outward**,
/// away from the axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    /// `R > 0`, length units.
    pub radius: f64,
    /// `L > 0`, length units, along `+z`.
    pub length: f64,
    /// `n`: cells around (`>= 3` for a closed tube, `>= 1` for a panel).
    pub segments_around: usize,
    /// `m >= 1`: cells along the axis.
    pub segments_along: usize,
    /// Angle covered, radians, in `(0, 2 pi]`; exactly `TAU` closes the tube.
    pub angle: f64,
    /// The centre of the circle at `z = 0` (the axis runs from `origin` to `origin + L e_z`).
    pub origin: Vector3<f64>,
}

impl Cylinder {
    /// A closed tube (`angle = 2 pi`), without material coordinates, at the origin.
    pub fn closed(radius: f64, length: f64, segments_around: usize, segments_along: usize) -> Self {
        Cylinder {
            radius,
            length,
            segments_around,
            segments_along,
            angle: TAU,
            origin: Vector3::zeros(),
        }
    }

    /// An open panel covering `angle < 2 pi` radians, with UV `(R phi, z)`, at the origin.
    pub fn panel(
        radius: f64,
        length: f64,
        angle: f64,
        segments_around: usize,
        segments_along: usize,
    ) -> Self {
        Cylinder {
            angle,
            ..Cylinder::closed(radius, length, segments_around, segments_along)
        }
    }

    /// The same cylinder with its axis starting at `origin`.
    pub fn origin(self, origin: Vector3<f64>) -> Self {
        Cylinder { origin, ..self }
    }

    /// Whether the tube is closed around (`angle == TAU`).
    pub fn is_closed(&self) -> bool {
        self.angle == TAU
    }

    /// The number of vertex columns around: `n` when closed, `n + 1` when open.
    pub fn columns(&self) -> usize {
        if self.is_closed() {
            self.segments_around
        } else {
            self.segments_around.saturating_add(1)
        }
    }

    /// Id of vertex `(i, j)` (`i` around, taken modulo `n` when closed; `j` along).
    pub fn vertex(&self, i: usize, j: usize) -> u32 {
        let i = if self.is_closed() {
            i % self.segments_around.max(1)
        } else {
            i
        };
        (j * self.columns() + i) as u32
    }

    /// Builds the mesh: with UV `(R phi, z)` for an open panel, without for a closed tube.
    ///
    /// # Errors
    /// A [`GeneratorError`] naming the parameter: radius or length not finite and positive, angle outside
    /// `(0, 2 pi]`, too few segments (`segments_around >= 3` closed, `>= 1` open; `segments_along >= 1`),
    /// more than `2^30` vertices, non-finite origin, or cells so thin they are degenerate.
    pub fn build(&self) -> Result<TriMesh, GeneratorError> {
        const NAME: &str = "cylinder";
        for (parameter, value) in [("radius", self.radius), ("length", self.length)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(GeneratorError::new(
                    NAME,
                    parameter,
                    value,
                    "a finite length > 0",
                ));
            }
        }
        if !(self.angle > 0.0 && self.angle <= TAU) {
            return Err(GeneratorError::new(
                NAME,
                "angle",
                self.angle,
                "radians in (0, 2 pi]; exactly 2 pi (TAU) closes the tube",
            ));
        }
        let (n, m) = (self.segments_around, self.segments_along);
        let closed = self.is_closed();
        if n < if closed { 3 } else { 1 } {
            return Err(GeneratorError::new(
                NAME,
                "segments_around",
                n,
                "at least 3 for a closed tube, at least 1 for an open panel",
            ));
        }
        if m == 0 {
            return Err(GeneratorError::new(NAME, "segments_along", m, "at least 1"));
        }
        let columns = self.columns();
        let too_many = m
            .checked_add(1)
            .and_then(|rows| columns.checked_mul(rows))
            .is_none_or(|v| v >= 1 << 30);
        if too_many {
            return Err(GeneratorError::new(
                NAME,
                "segments_around x segments_along",
                format!("{n} x {m}"),
                "fewer than 2^30 vertices",
            ));
        }
        if !self.origin.iter().all(|c| c.is_finite()) {
            return Err(GeneratorError::new(
                NAME,
                "origin",
                format!("{:?}", self.origin.as_slice()),
                "finite coordinates",
            ));
        }
        let (r, l) = (self.radius, self.length);
        let mut positions = Vec::with_capacity(columns * (m + 1));
        let mut uv = Vec::with_capacity(if closed { 0 } else { columns * (m + 1) });
        for j in 0..=m {
            let z = l * j as f64 / m as f64;
            for i in 0..columns {
                let phi = self.angle * i as f64 / n as f64;
                positions.push(self.origin + Vector3::new(r * phi.cos(), r * phi.sin(), z));
                if !closed {
                    uv.push(Vector2::new(r * phi, z));
                }
            }
        }
        let mut triangles = Vec::with_capacity(2 * n * m);
        for j in 0..m {
            for i in 0..n {
                let (a, b, c, d) = (
                    self.vertex(i, j),
                    self.vertex(i + 1, j),
                    self.vertex(i + 1, j + 1),
                    self.vertex(i, j + 1),
                );
                triangles.extend([[a, b, c], [a, c, d]]);
            }
        }
        let mesh = if closed {
            TriMesh::new(positions, triangles)
        } else {
            TriMesh::with_uv(positions, triangles, uv)
        };
        mesh.map_err(|e| {
            GeneratorError::new(
                NAME,
                "segments_around x segments_along",
                format!("{n} x {m} for R = {r}, L = {l} ({e})"),
                "cells that are not degenerate",
            )
        })
    }
}
