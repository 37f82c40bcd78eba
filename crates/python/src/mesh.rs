//! `drape.TriMesh`, the generators (`Grid`, `Cylinder`, `Sphere`) and OBJ files.

use std::path::PathBuf;

use drape_mesh::{Cylinder, Diagonal, Grid, Plane, Sphere, TriMesh};
use nalgebra::{Vector2, Vector3};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::arrays;
use crate::errors::{Kind, OrRaise, error};

/// A validated triangle mesh: `(n, 3)` vertex positions (m) and `(m, 3)` triangles (0-based vertex
/// ids, counter-clockwise seen from the normal), optionally one material coordinate (UV, m) per vertex.
///
/// Construction runs drape-mesh's validation: an empty mesh, a non-finite coordinate, an index out of
/// range, a repeated vertex, a duplicate or degenerate triangle, a non-manifold edge, an inconsistent
/// orientation and an unreferenced vertex each raise `drape.MeshError` with drape-mesh's message.
#[pyclass(name = "TriMesh", module = "drape", frozen)]
#[derive(Clone)]
pub struct PyTriMesh {
    pub mesh: TriMesh,
}

impl PyTriMesh {
    pub fn wrap(mesh: TriMesh) -> PyTriMesh {
        PyTriMesh { mesh }
    }
}

#[pymethods]
impl PyTriMesh {
    #[new]
    #[pyo3(signature = (vertices, triangles, uv = None))]
    fn new(
        vertices: &Bound<'_, PyAny>,
        triangles: &Bound<'_, PyAny>,
        uv: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyTriMesh> {
        let v = arrays::real_array(vertices, "vertices")?;
        let shape = v.shape().to_vec();
        if !matches!(shape.as_slice(), [_, 3]) {
            return Err(error(
                Kind::Input,
                format!(
                    "vertices: an array of shape {}: give shape (n, 3), one row of x, y, z per vertex",
                    arrays::shape_text(&shape)
                ),
            ));
        }
        // finiteness is drape-mesh's check, with its message (vertex id and value)
        let positions = arrays::as_vectors(v.try_readonly()?.as_slice()?).to_vec();
        let tris = arrays::triangles(triangles, "triangles")?;
        let mesh = match uv {
            None => TriMesh::new(positions, tris),
            Some(uv) => {
                let u = arrays::real_array(uv, "uv")?;
                let ushape = u.shape().to_vec();
                if !matches!(ushape.as_slice(), [_, 2]) {
                    return Err(error(
                        Kind::Input,
                        format!(
                            "uv: an array of shape {}: give shape (n, 2), one material coordinate per \
                             vertex",
                            arrays::shape_text(&ushape)
                        ),
                    ));
                }
                let flat = u.try_readonly()?.as_slice()?.to_vec();
                let uv: Vec<Vector2<f64>> = flat
                    .chunks_exact(2)
                    .map(|c| Vector2::new(c[0], c[1]))
                    .collect();
                TriMesh::with_uv(positions, tris, uv)
            }
        }
        .or_raise(Kind::Mesh)?;
        Ok(PyTriMesh { mesh })
    }

    /// Reads an OBJ file (drape-mesh's strict reader: the file's vertex order is kept, UV read where
    /// every corner has it; errors name the file and line).
    #[staticmethod]
    fn read_obj(path: PathBuf) -> PyResult<PyTriMesh> {
        let read = drape_mesh::io::read_obj(&path);
        match read {
            Ok(o) => Ok(PyTriMesh { mesh: o.mesh }),
            Err(e @ drape_mesh::io::ObjError::Read { .. }) => Err(error(Kind::File, e.to_string())),
            Err(e) => Err(error(Kind::Mesh, e.to_string())),
        }
    }

    /// Writes the mesh as OBJ (atomically: a temporary file renamed), at `positions` (`(n, 3)`, default
    /// the mesh's own). Numbers are written so that `read_obj` gives the same bits back.
    #[pyo3(signature = (path, positions = None))]
    fn write_obj(&self, path: PathBuf, positions: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let n = self.mesh.num_vertices();
        match positions {
            None => drape_mesh::io::write_obj(&path, &self.mesh, self.mesh.positions()),
            Some(p) => {
                let view = arrays::positions(p, "positions", n)?;
                drape_mesh::io::write_obj(&path, &self.mesh, arrays::as_vectors(view.as_slice()?))
            }
        }
        .or_raise(Kind::File)
    }

    /// The vertex positions, `(n, 3)` float64 (a copy).
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        arrays::vectors_out(py, self.mesh.positions())
    }

    /// The triangles, `(m, 3)` int64.
    #[getter]
    fn triangles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let flat: Vec<i64> = self
            .mesh
            .triangles()
            .iter()
            .flat_map(|t| t.map(i64::from))
            .collect();
        PyArray1::from_vec(py, flat).reshape([self.mesh.num_triangles(), 3])
    }

    /// The material coordinates, `(n, 2)` float64, or `None`.
    #[getter]
    fn uv<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        self.mesh
            .uv()
            .map(|uv| {
                let flat: Vec<f64> = uv.iter().flat_map(|t| [t.x, t.y]).collect();
                PyArray1::from_vec(py, flat).reshape([uv.len(), 2])
            })
            .transpose()
    }

    /// The edges, `(e, 2)` int64, each with its smaller vertex id first, in drape's edge order (the order
    /// of a midedge shell's director unknowns).
    #[getter]
    fn edges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let edges = self.mesh.edges();
        let flat: Vec<i64> = edges
            .vertices()
            .iter()
            .flat_map(|e| e.map(i64::from))
            .collect();
        PyArray1::from_vec(py, flat).reshape([edges.len(), 2])
    }

    #[getter]
    fn num_vertices(&self) -> usize {
        self.mesh.num_vertices()
    }

    #[getter]
    fn num_triangles(&self) -> usize {
        self.mesh.num_triangles()
    }

    /// The area of each triangle (m^2), `(m,)`.
    fn triangle_areas<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let areas: Vec<f64> = (0..self.mesh.num_triangles())
            .map(|t| self.mesh.triangle_area(t))
            .collect();
        PyArray1::from_vec(py, areas)
    }

    fn __repr__(&self) -> String {
        format!(
            "drape.TriMesh({} vertices, {} triangles{})",
            self.mesh.num_vertices(),
            self.mesh.num_triangles(),
            if self.mesh.uv().is_some() { ", uv" } else { "" }
        )
    }
}

fn vector3(v: [f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// A sequence argument of fixed length `N`: `drape.InputError` naming `name` for any other length (PyO3's
/// own `[T; N]` conversion raises a bare `ValueError`).
fn fixed<T: Copy, const N: usize>(v: Vec<T>, name: &str) -> PyResult<[T; N]> {
    <[T; N]>::try_from(v.as_slice()).map_err(|_| {
        error(
            Kind::Input,
            format!("`{name}` has {} entries; give {N}", v.len()),
        )
    })
}

fn parse_plane(s: &str) -> PyResult<Plane> {
    Ok(match s {
        "xy" => Plane::XY,
        "xz" => Plane::XZ,
        "yz" => Plane::YZ,
        _ => {
            return Err(error(
                Kind::Input,
                format!("plane = {s:?}: give \"xy\", \"xz\" or \"yz\""),
            ));
        }
    })
}

fn parse_diagonal(s: &str) -> PyResult<Diagonal> {
    Ok(match s {
        "ij" => Diagonal::IJ,
        "ji" => Diagonal::JI,
        "alternating" => Diagonal::Alternating,
        "crossed" => Diagonal::Crossed,
        _ => {
            return Err(error(
                Kind::Input,
                format!(
                    "diagonal = {s:?}: give \"ij\", \"ji\", \"alternating\" or \"crossed\" (as in a scene \
                     file's mesh.grid)"
                ),
            ));
        }
    })
}

/// A rectangle of `cells[0] x cells[1]` cells of total size `size[0] x size[1]` (m), as a scene's
/// `mesh.grid`: vertex `(i, j)` has id `j (nx + 1) + i` ([`Grid::vertex`]) and sits at
/// `origin + size[0] i/nx e1 + size[1] j/ny e2`; `plane` picks `(e1, e2)`, `diagonal` how cells are cut.
#[pyclass(name = "Grid", module = "drape", frozen)]
pub struct PyGrid {
    grid: Grid,
}

#[pymethods]
impl PyGrid {
    #[new]
    #[pyo3(signature = (cells, size, diagonal = "ij", plane = "xy", origin = vec![0.0, 0.0, 0.0]))]
    fn new(
        cells: Vec<i128>,
        size: Vec<f64>,
        diagonal: &str,
        plane: &str,
        origin: Vec<f64>,
    ) -> PyResult<PyGrid> {
        let cells: [i128; 2] = fixed(cells, "cells")?;
        let size: [f64; 2] = fixed(size, "size")?;
        let origin: [f64; 3] = fixed(origin, "origin")?;
        let cells = [
            arrays::count(cells[0], "cells[0]")?,
            arrays::count(cells[1], "cells[1]")?,
        ];
        let grid = Grid::new(cells, size)
            .diagonal(parse_diagonal(diagonal)?)
            .plane(parse_plane(plane)?)
            .origin(vector3(origin));
        Ok(PyGrid { grid })
    }

    /// The mesh (drape-mesh's checks on the parameters raise `drape.MeshError`).
    fn build(&self) -> PyResult<PyTriMesh> {
        self.grid.build().or_raise(Kind::Mesh).map(PyTriMesh::wrap)
    }

    /// The id of vertex `(i, j)`, `0 <= i <= nx`, `0 <= j <= ny`.
    fn vertex(&self, i: i128, j: i128) -> PyResult<u32> {
        let [nx, ny] = self.grid.cells;
        if i < 0 || j < 0 || i > nx as i128 || j > ny as i128 {
            return Err(error(
                Kind::Input,
                format!(
                    "vertex ({i}, {j}) of a {nx} x {ny} grid: give 0 <= i <= {nx}, 0 <= j <= {ny}"
                ),
            ));
        }
        Ok(self.grid.vertex(i as usize, j as usize))
    }

    fn __repr__(&self) -> String {
        format!("drape.Grid({:?})", self.grid)
    }
}

/// A cylinder around the axis through `origin` along +z, covering `[0, angle]` from +x towards +y; the
/// default `angle = 2 pi` closes the tube, a smaller one gives an open panel with UV `(R phi, z)`.
#[pyclass(name = "Cylinder", module = "drape", frozen)]
pub struct PyCylinder {
    cylinder: Cylinder,
}

#[pymethods]
impl PyCylinder {
    #[new]
    #[pyo3(signature = (radius, length, segments_around, segments_along, angle = std::f64::consts::TAU, origin = vec![0.0, 0.0, 0.0]))]
    fn new(
        radius: f64,
        length: f64,
        segments_around: i128,
        segments_along: i128,
        angle: f64,
        origin: Vec<f64>,
    ) -> PyResult<PyCylinder> {
        let origin: [f64; 3] = fixed(origin, "origin")?;
        let around = arrays::count(segments_around, "segments_around")?;
        let along = arrays::count(segments_along, "segments_along")?;
        let cylinder =
            Cylinder::panel(radius, length, angle, around, along).origin(vector3(origin));
        Ok(PyCylinder { cylinder })
    }

    fn build(&self) -> PyResult<PyTriMesh> {
        self.cylinder
            .build()
            .or_raise(Kind::Mesh)
            .map(PyTriMesh::wrap)
    }

    fn __repr__(&self) -> String {
        format!("drape.Cylinder({:?})", self.cylinder)
    }
}

/// An icosphere of `radius` (m) about `centre`, `subdivisions` times refined.
#[pyclass(name = "Sphere", module = "drape", frozen)]
pub struct PySphere {
    sphere: Sphere,
}

#[pymethods]
impl PySphere {
    #[new]
    #[pyo3(signature = (radius, subdivisions = 3, centre = vec![0.0, 0.0, 0.0]))]
    fn new(radius: f64, subdivisions: i128, centre: Vec<f64>) -> PyResult<PySphere> {
        let centre: [f64; 3] = fixed(centre, "centre")?;
        let subdivisions = arrays::count(subdivisions, "subdivisions")?;
        Ok(PySphere {
            sphere: Sphere::new(radius, subdivisions).centre(vector3(centre)),
        })
    }

    fn build(&self) -> PyResult<PyTriMesh> {
        self.sphere
            .build()
            .or_raise(Kind::Mesh)
            .map(PyTriMesh::wrap)
    }

    fn __repr__(&self) -> String {
        format!("drape.Sphere({:?})", self.sphere)
    }
}
