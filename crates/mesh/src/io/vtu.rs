//! VTK XML unstructured grids (`.vtu`): one frame of a simulation, with named point and cell fields.

use std::io::{self, Write};
use std::path::Path;

use nalgebra::Vector3;

use super::{WriteError, atomic_write};
use crate::trimesh::TriMesh;

/// The values of a field: one scalar or one 3-vector per point (or per cell).
#[derive(Clone, Copy, Debug)]
pub enum FieldValues<'a> {
    /// One component (written without `NumberOfComponents`, which VTK then takes as 1).
    Scalar(&'a [f64]),
    /// Three components, `NumberOfComponents="3"`.
    Vector(&'a [Vector3<f64>]),
}

impl FieldValues<'_> {
    /// The number of entries (points or cells covered).
    pub fn len(&self) -> usize {
        match self {
            FieldValues::Scalar(s) => s.len(),
            FieldValues::Vector(v) => v.len(),
        }
    }

    /// Whether there are no entries.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// 1 or 3.
    pub fn components(&self) -> usize {
        match self {
            FieldValues::Scalar(_) => 1,
            FieldValues::Vector(_) => 3,
        }
    }

    /// The first entry that is not finite, with its components.
    fn first_non_finite(&self) -> Option<(usize, Vec<f64>)> {
        match self {
            FieldValues::Scalar(s) => s
                .iter()
                .position(|x| !x.is_finite())
                .map(|i| (i, vec![s[i]])),
            FieldValues::Vector(v) => v
                .iter()
                .position(|x| !x.iter().all(|c| c.is_finite()))
                .map(|i| (i, v[i].iter().copied().collect())),
        }
    }
}

/// A named `f64` field, for example `displacement` (3 components, length units) or `area` (1 component).
#[derive(Clone, Debug)]
pub struct Field<'a> {
    /// The `Name` attribute: non-empty, without `<`, `>`, `&`, `"`, `'` or control characters, unique
    /// among the fields at the same location.
    pub name: String,
    pub values: FieldValues<'a>,
}

impl<'a> Field<'a> {
    /// A one-component field.
    pub fn scalar(name: impl Into<String>, values: &'a [f64]) -> Field<'a> {
        Field {
            name: name.into(),
            values: FieldValues::Scalar(values),
        }
    }

    /// A three-component field.
    pub fn vector(name: impl Into<String>, values: &'a [Vector3<f64>]) -> Field<'a> {
        Field {
            name: name.into(),
            values: FieldValues::Vector(values),
        }
    }
}

/// One frame as a VTK XML `UnstructuredGrid` (`.vtu`): the current positions, the triangles (VTK cell
/// type 5), and any number of point fields (one entry per point) and cell fields (one per triangle).
///
/// The file is `version="1.0"`, `byte_order="LittleEndian"`, `header_type="UInt64"`, with ASCII data
/// arrays: connectivity and offsets as `Int64`, types as `UInt8`, every field and the points as
/// `Float64` written with `{:e}` (shortest round-trip), so a reader gets the same bits back. meshio 5.3,
/// ParaView and VTK read it. Point `i` is vertex `i` of the mesh; cell `t` is triangle `t`.
///
/// ```no_run
/// # use drape_mesh::{Grid, io::{Field, VtuFrame}};
/// let mesh = Grid::new([4, 4], [1.0, 1.0]).build().unwrap();
/// let x = mesh.positions().to_vec();
/// let u: Vec<_> = x.iter().map(|p| p - p).collect();
/// VtuFrame::new(&x, mesh.triangles())
///     .point_field(Field::vector("displacement", &u))
///     .write("frame_0000.vtu")?;
/// # Ok::<(), drape_mesh::io::WriteError>(())
/// ```
#[derive(Clone, Debug)]
pub struct VtuFrame<'a> {
    /// Current positions, one per point.
    pub points: &'a [Vector3<f64>],
    /// Triangles as point ids (counter-clockwise, as in [`TriMesh`]).
    pub triangles: &'a [[u32; 3]],
    pub point_data: Vec<Field<'a>>,
    pub cell_data: Vec<Field<'a>>,
}

impl<'a> VtuFrame<'a> {
    /// A frame of `points` and `triangles` with no fields.
    pub fn new(points: &'a [Vector3<f64>], triangles: &'a [[u32; 3]]) -> VtuFrame<'a> {
        VtuFrame {
            points,
            triangles,
            point_data: Vec::new(),
            cell_data: Vec::new(),
        }
    }

    /// A frame of `mesh`'s triangles at the current `points`.
    pub fn from_mesh(mesh: &'a TriMesh, points: &'a [Vector3<f64>]) -> VtuFrame<'a> {
        VtuFrame::new(points, mesh.triangles())
    }

    /// Adds a point field.
    pub fn point_field(mut self, field: Field<'a>) -> VtuFrame<'a> {
        self.point_data.push(field);
        self
    }

    /// Adds a cell field.
    pub fn cell_field(mut self, field: Field<'a>) -> VtuFrame<'a> {
        self.cell_data.push(field);
        self
    }

    /// Checks what [`VtuFrame::write`] checks, without writing.
    ///
    /// # Errors
    /// [`WriteError::NonFinite`] for a non-finite point or field value (field `Points` for the
    /// positions), [`WriteError::TriangleIndex`], [`WriteError::FieldLength`] and
    /// [`WriteError::FieldName`] (empty, XML-unsafe or duplicate names).
    pub fn validate(&self) -> Result<(), WriteError> {
        let points = FieldValues::Vector(self.points);
        if let Some((index, value)) = points.first_non_finite() {
            return Err(WriteError::NonFinite {
                field: "Points".into(),
                location: "point",
                index,
                value,
            });
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= self.points.len()) {
                return Err(WriteError::TriangleIndex {
                    triangle: t,
                    index,
                    points: self.points.len(),
                });
            }
        }
        for (location, fields, expected) in [
            ("point", &self.point_data, self.points.len()),
            ("cell", &self.cell_data, self.triangles.len()),
        ] {
            for (k, f) in fields.iter().enumerate() {
                let name_error = |reason| WriteError::FieldName {
                    field: f.name.clone(),
                    location,
                    reason,
                };
                if f.name.is_empty() {
                    return Err(name_error("it is empty"));
                }
                if f.name
                    .chars()
                    .any(|c| c.is_control() || "<>&\"'".contains(c))
                {
                    return Err(name_error(
                        "it contains one of < > & \" ' or a control character",
                    ));
                }
                if fields[..k].iter().any(|g| g.name == f.name) {
                    return Err(name_error("another field at the same location has it"));
                }
                if f.values.len() != expected {
                    return Err(WriteError::FieldLength {
                        field: f.name.clone(),
                        location,
                        len: f.values.len(),
                        expected,
                    });
                }
                if let Some((index, value)) = f.values.first_non_finite() {
                    return Err(WriteError::NonFinite {
                        field: f.name.clone(),
                        location,
                        index,
                        value,
                    });
                }
            }
        }
        Ok(())
    }

    /// Validates the frame, then writes it to `path` atomically.
    ///
    /// # Errors
    /// Those of [`VtuFrame::validate`] (nothing is written then), and [`WriteError::Io`].
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), WriteError> {
        self.validate()?;
        atomic_write(path, |w| self.write_xml(w))
    }

    /// Writes the XML to `w` without validating (for in-memory use after [`VtuFrame::validate`]).
    pub fn write_xml(&self, w: &mut dyn Write) -> io::Result<()> {
        let (n, m) = (self.points.len(), self.triangles.len());
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
        )?;
        writeln!(w, "  <UnstructuredGrid>")?;
        writeln!(w, r#"    <Piece NumberOfPoints="{n}" NumberOfCells="{m}">"#)?;
        for (tag, fields) in [
            ("PointData", &self.point_data),
            ("CellData", &self.cell_data),
        ] {
            if fields.is_empty() {
                continue;
            }
            writeln!(w, "      <{tag}>")?;
            for f in fields {
                write_f64_array(w, &f.name, f.values)?;
            }
            writeln!(w, "      </{tag}>")?;
        }
        writeln!(w, "      <Points>")?;
        write_f64_array(w, "Points", FieldValues::Vector(self.points))?;
        writeln!(w, "      </Points>")?;
        writeln!(w, "      <Cells>")?;
        writeln!(
            w,
            r#"        <DataArray type="Int64" Name="connectivity" format="ascii">"#
        )?;
        for [a, b, c] in self.triangles {
            writeln!(w, "{a} {b} {c}")?;
        }
        writeln!(w, "        </DataArray>")?;
        writeln!(
            w,
            r#"        <DataArray type="Int64" Name="offsets" format="ascii">"#
        )?;
        for t in 1..=m {
            writeln!(w, "{}", 3 * t)?;
        }
        writeln!(w, "        </DataArray>")?;
        writeln!(
            w,
            r#"        <DataArray type="UInt8" Name="types" format="ascii">"#
        )?;
        for _ in 0..m {
            // VTK_TRIANGLE
            writeln!(w, "5")?;
        }
        writeln!(w, "        </DataArray>")?;
        writeln!(w, "      </Cells>")?;
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </UnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    }
}

fn write_f64_array(w: &mut dyn Write, name: &str, values: FieldValues<'_>) -> io::Result<()> {
    match values {
        FieldValues::Scalar(s) => {
            writeln!(
                w,
                r#"        <DataArray type="Float64" Name="{name}" format="ascii">"#
            )?;
            for x in s {
                writeln!(w, "{x:e}")?;
            }
        }
        FieldValues::Vector(v) => {
            writeln!(
                w,
                r#"        <DataArray type="Float64" Name="{name}" NumberOfComponents="3" format="ascii">"#
            )?;
            for p in v {
                writeln!(w, "{:e} {:e} {:e}", p.x, p.y, p.z)?;
            }
        }
    }
    writeln!(w, "        </DataArray>")
}
