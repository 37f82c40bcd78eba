//! Icospheres: closed, nearly uniform triangulations of a sphere.

use std::collections::HashMap;

use nalgebra::Vector3;

use crate::error::GeneratorError;
use crate::trimesh::TriMesh;

/// The largest accepted [`Sphere::subdivisions`]: 10 gives 10,485,762 vertices and 20,971,520 triangles.
pub const MAX_SPHERE_SUBDIVISIONS: u32 = 10;

/// An icosphere: the regular icosahedron, each triangle split into four `subdivisions` times with the new
/// vertices projected onto the sphere of radius `R` around `centre`.
///
/// Level `k` has `V = 10 4^k + 2` vertices, `E = 30 4^k` edges and `F = 20 4^k` triangles
/// (`V - E + F = 2`). It is closed (no boundary) and every normal `(x1 - x0) x (x2 - x0)` points
/// **outward**.
///
/// **No material coordinates.** A sphere has no global flat chart: any UV map needs a seam (a mesh can
/// carry one per triangle corner, but this generator builds none) and none is isometric, since the sphere's Gaussian curvature is not
/// zero (Gauss's Theorema Egregium). Energies therefore take the rest shape of each triangle from the rest
/// triangle itself, flattened into its own plane.
///
/// **Numbering.** Level 0: vertex `4 g + 2 s + t` (`g in 0..3`, `s, t in {0, 1}`, with `a = 2s - 1`,
/// `b = (2t - 1) phi`, `phi` the golden ratio) is the cyclic permutation `g` of `(0, a, b)`:
/// `g = 0: (0, a, b)`, `g = 1: (a, b, 0)`, `g = 2: (b, 0, a)`, normalised to radius `R`. Its 20 triangles
/// are the vertex triples at mutual distance 2 (before normalisation), in ascending order of their sorted
/// ids, each ordered to face outward. Level `k + 1` keeps every vertex of level `k` with its id and
/// appends one vertex per edge of level `k`, in the order the edges are first met walking triangles
/// `t = 0, 1, ...` and within each its sides `[v0, v1], [v1, v2], [v2, v0]`. Triangle `t = [a, b, c]`
/// with edge vertices `ab, bc, ca` becomes triangles `4t .. 4t + 3`:
/// `[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// `R > 0`, length units.
    pub radius: f64,
    /// The centre.
    pub centre: Vector3<f64>,
    /// How many times the icosahedron is subdivided, `0..=`[`MAX_SPHERE_SUBDIVISIONS`].
    pub subdivisions: u32,
}

impl Sphere {
    /// An icosphere of radius `radius` around the origin.
    pub fn new(radius: f64, subdivisions: u32) -> Sphere {
        Sphere {
            radius,
            centre: Vector3::zeros(),
            subdivisions,
        }
    }

    /// The same sphere around `centre`.
    pub fn centre(self, centre: Vector3<f64>) -> Sphere {
        Sphere { centre, ..self }
    }

    /// The number of vertices, `10 4^k + 2` (saturating at `usize::MAX`).
    pub fn num_vertices(&self) -> usize {
        4usize
            .saturating_pow(self.subdivisions)
            .saturating_mul(10)
            .saturating_add(2)
    }

    /// The number of triangles, `20 4^k` (saturating at `usize::MAX`).
    pub fn num_triangles(&self) -> usize {
        4usize.saturating_pow(self.subdivisions).saturating_mul(20)
    }

    /// Builds the mesh (no material coordinates, see the type's documentation).
    ///
    /// # Errors
    /// A [`GeneratorError`] naming the parameter: radius not finite and positive, centre not finite, or
    /// more than [`MAX_SPHERE_SUBDIVISIONS`] subdivisions.
    pub fn build(&self) -> Result<TriMesh, GeneratorError> {
        const NAME: &str = "sphere";
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(GeneratorError::new(
                NAME,
                "radius",
                self.radius,
                "a finite length > 0",
            ));
        }
        if !self.centre.iter().all(|c| c.is_finite()) {
            return Err(GeneratorError::new(
                NAME,
                "centre",
                format!("{:?}", self.centre.as_slice()),
                "finite coordinates",
            ));
        }
        if self.subdivisions > MAX_SPHERE_SUBDIVISIONS {
            return Err(GeneratorError::new(
                NAME,
                "subdivisions",
                self.subdivisions,
                "0 to 10 (10 already gives 21 million triangles)",
            ));
        }
        let (mut unit, mut triangles) = icosahedron();
        for _ in 0..self.subdivisions {
            (unit, triangles) = subdivide(unit, &triangles);
        }
        let positions = unit.iter().map(|p| self.centre + p * self.radius).collect();
        TriMesh::new(positions, triangles).map_err(|e| {
            GeneratorError::new(
                NAME,
                "radius",
                format!("{} ({e})", self.radius),
                "a radius whose triangles are not degenerate",
            )
        })
    }
}

/// The unit icosahedron in the documented numbering.
fn icosahedron() -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut raw = Vec::with_capacity(12);
    for g in 0..3 {
        for s in [-1.0, 1.0] {
            for t in [-phi, phi] {
                // Component k of the cyclic permutation g of p = (0, a, b) is p[(k + g) mod 3].
                let p = [0.0, s, t];
                raw.push(Vector3::new(p[g % 3], p[(g + 1) % 3], p[(g + 2) % 3]));
            }
        }
    }
    let edge = |a: usize, b: usize| ((raw[a] - raw[b]).norm_squared() - 4.0).abs() < 1e-9;
    let mut triangles = Vec::with_capacity(20);
    for a in 0..12 {
        for b in a + 1..12 {
            for c in b + 1..12 {
                if edge(a, b) && edge(b, c) && edge(a, c) {
                    let n = (raw[b] - raw[a]).cross(&(raw[c] - raw[a]));
                    let t = if n.dot(&raw[a]) > 0.0 {
                        [a, b, c]
                    } else {
                        [a, c, b]
                    };
                    triangles.push(t.map(|v| v as u32));
                }
            }
        }
    }
    (raw.iter().map(|p| p.normalize()).collect(), triangles)
}

/// One level of 1-to-4 subdivision in the documented numbering, midpoints projected to the unit sphere.
fn subdivide(
    mut unit: Vec<Vector3<f64>>,
    triangles: &[[u32; 3]],
) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
    let mut midpoint: HashMap<(u32, u32), u32> = HashMap::with_capacity(3 * triangles.len() / 2);
    let mut split = |a: u32, b: u32, unit: &mut Vec<Vector3<f64>>| {
        *midpoint.entry((a.min(b), a.max(b))).or_insert_with(|| {
            unit.push((unit[a as usize] + unit[b as usize]).normalize());
            (unit.len() - 1) as u32
        })
    };
    let mut out = Vec::with_capacity(4 * triangles.len());
    for &[a, b, c] in triangles {
        let ab = split(a, b, &mut unit);
        let bc = split(b, c, &mut unit);
        let ca = split(c, a, &mut unit);
        out.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    (unit, out)
}
