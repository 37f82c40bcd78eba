//! [`UvMap`]: a mesh's material coordinates, one `(u, v)` per triangle corner.
//!
//! **Why per corner.** A membrane's rest data is per triangle: `Dm = [u1 - u0, u2 - u0]` needs only the
//! UVs of that triangle's own three corners. Keeping UV per corner therefore costs nothing in the physics
//! and lets a mesh carry a **UV seam**: a vertex on a stitched panel edge has one position (the cloth stays
//! connected in 3D) and a different `(u, v)` in the triangles on either side (each panel keeps its own flat
//! pattern). Garment meshes exported from pattern tools and DCC packages have one seam per stitched edge,
//! and a closed surface (a tube, a sphere) needs at least one cut to have any flat chart.
//!
//! **Why indexed, and per vertex where possible.** The corners index a list of distinct coordinates, as an
//! OBJ file's `f v/vt` does: 12 bytes per triangle for the indices plus 16 bytes per distinct UV, about
//! 40 bytes per vertex on a typical mesh instead of 96 for three `Vector2<f64>` per triangle. A map
//! without a seam (every vertex has one `(u, v)` wherever it is used) is stored per vertex with no corner
//! indices at all, 16 bytes per vertex, and [`TriMesh::uv`](crate::TriMesh::uv) then still returns the
//! per-vertex slice that older callers read. [`TriMesh`](crate::TriMesh) makes that choice itself when it
//! validates the map, comparing coordinate values (not indices), so a file whose seamless map names equal
//! UVs through different `vt` numbers is still stored per vertex.

use nalgebra::Vector2;

/// Material coordinates (UV, in length units) of a mesh, per triangle corner. See the [module docs](self).
///
/// Build one with [`UvMap::per_vertex`] or [`UvMap::per_corner`] and hand it to
/// [`TriMesh::from_uv_map`](crate::TriMesh::from_uv_map) or
/// [`TriMesh::with_uv_map`](crate::TriMesh::with_uv_map), which validate it against the triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct UvMap {
    pub(crate) coords: Vec<Vector2<f64>>,
    /// `None`: `coords[v]` is vertex `v`'s UV in every triangle. `Some(c)`: corner `k` of triangle `t` has
    /// UV `coords[c[t][k]]`.
    pub(crate) corners: Option<Vec<[u32; 3]>>,
}

impl UvMap {
    /// One UV per vertex: vertex `v` has `coords[v]` in every triangle (no seam).
    pub fn per_vertex(coords: Vec<Vector2<f64>>) -> UvMap {
        UvMap {
            coords,
            corners: None,
        }
    }

    /// UV per triangle corner: corner `k` of triangle `t` has `coords[corners[t][k]]`, in the order of the
    /// triangle's vertices. `coords` may list each distinct UV once (as OBJ `vt` do) or hold unused entries.
    pub fn per_corner(coords: Vec<Vector2<f64>>, corners: Vec<[u32; 3]>) -> UvMap {
        UvMap {
            coords,
            corners: Some(corners),
        }
    }

    /// The coordinates the corners index (for a per-vertex map: one per vertex, in vertex order).
    pub fn coords(&self) -> &[Vector2<f64>] {
        &self.coords
    }

    /// The corner indices into [`UvMap::coords`], one `[u32; 3]` per triangle; `None` for a per-vertex
    /// map, whose corners are the triangles' vertex ids.
    pub fn corners(&self) -> Option<&[[u32; 3]]> {
        self.corners.as_deref()
    }

    /// Whether the map is stored per vertex (no seam). [`TriMesh`](crate::TriMesh) stores every seamless
    /// map per vertex, so on a mesh's map `false` means that some vertex has two different UVs.
    pub fn is_per_vertex(&self) -> bool {
        self.corners.is_none()
    }

    /// The same map with every coordinate transformed by `f` (for example scaled to length units).
    pub fn map_coords(&self, f: impl Fn(Vector2<f64>) -> Vector2<f64>) -> UvMap {
        UvMap {
            coords: self.coords.iter().map(|&c| f(c)).collect(),
            corners: self.corners.clone(),
        }
    }

    /// The corner indices of triangle `t` whose vertices are `tri`.
    #[inline]
    pub(crate) fn corner_ids(&self, t: usize, tri: &[u32; 3]) -> [u32; 3] {
        match &self.corners {
            Some(c) => c[t],
            None => *tri,
        }
    }
}
