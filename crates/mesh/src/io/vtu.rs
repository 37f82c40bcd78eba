//! VTK XML unstructured grids (`.vtu`): one frame of a simulation, with named point and cell fields.

use std::io::{self, Write};
use std::path::Path;

use flate2::{Compress, Compression, FlushCompress, Status};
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

/// How a frame's data arrays are stored. The XML around them, the array types and the validation are
/// the same in every format; only the encoding of the numbers differs.
///
/// * [`VtuFormat::Ascii`]: `format="ascii"` arrays, every `f64` in Rust's shortest round-trip form
///   (`{:e}`), one point or cell per line. For people who diff or grep frames; about 1.75 times the
///   bytes of [`VtuFormat::Binary`] and 30 times its encoding time (docs/performance.md).
/// * [`VtuFormat::Binary`] (the default): every array `format="appended"` in one
///   `<AppendedData encoding="raw">` section after the grid. Each array is a `UInt64` byte count
///   followed by its values, little-endian; the `offset` attributes count bytes from the first byte
///   after the `_` that opens the section, ascending, unpadded. A newline follows the last array
///   (meshio 5.3 cuts the data at the last newline before `</AppendedData>`).
/// * [`VtuFormat::BinaryZlib`]: the same layout with `compressor="vtkZLibDataCompressor"` on
///   `<VTKFile>`: each array is cut into blocks of [`ZLIB_BLOCK_SIZE`] uncompressed bytes (the last one
///   shorter), each block zlib-compressed on its own, and the array's bytes are VTK's block header of
///   `UInt64`s `[blocks, ZLIB_BLOCK_SIZE, uncompressed bytes of the last block (0 when it is full),
///   compressed size of each block...]` followed by the compressed blocks. Lossless: the values read
///   back are the same bits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum VtuFormat {
    /// Text arrays, exact shortest round-trip floats.
    Ascii,
    /// Appended raw little-endian arrays.
    #[default]
    Binary,
    /// Appended raw arrays, zlib-compressed in VTK's blocks.
    BinaryZlib,
}

/// The uncompressed size (bytes) of a [`VtuFormat::BinaryZlib`] block: VTK's default, 32 KiB.
pub const ZLIB_BLOCK_SIZE: usize = 1 << 15;

/// zlib level 1 (fastest). Deflate shrinks `f64` field values little at any level; levels 6 and 9 took
/// 7 and 20 times as long for 11-14% fewer bytes on the benchmark grid (docs/performance.md).
const ZLIB_LEVEL: u32 = 1;

impl VtuFormat {
    /// The names a scene's `[output] format` takes, in the order of the variants.
    pub const NAMES: [&'static str; 3] = ["ascii", "binary", "binary-zlib"];

    /// `ascii`, `binary` or `binary-zlib`.
    pub fn name(self) -> &'static str {
        match self {
            VtuFormat::Ascii => "ascii",
            VtuFormat::Binary => "binary",
            VtuFormat::BinaryZlib => "binary-zlib",
        }
    }

    /// The format of a name of [`VtuFormat::NAMES`], `None` for any other.
    pub fn from_name(name: &str) -> Option<VtuFormat> {
        match name {
            "ascii" => Some(VtuFormat::Ascii),
            "binary" => Some(VtuFormat::Binary),
            "binary-zlib" => Some(VtuFormat::BinaryZlib),
            _ => None,
        }
    }
}

/// One frame as a VTK XML `UnstructuredGrid` (`.vtu`): the current positions, the triangles (VTK cell
/// type 5), and any number of point fields (one entry per point) and cell fields (one per triangle).
///
/// The file is `version="1.0"`, `byte_order="LittleEndian"`, `header_type="UInt64"`. The arrays have the
/// same types in every [`VtuFormat`]: the points and every field `Float64`, connectivity and offsets
/// `Int64` (VTK's own id type: no overflow question for any `u32` vertex id, and a reader gets the same
/// integer dtype from every format), types `UInt8`. Binary data is little-endian whatever the host.
/// Every format gives a reader the same bits back. meshio 5.3, ParaView and VTK read all three. Point
/// `i` is vertex `i` of the mesh; cell `t` is triangle `t`. The arrays come in the order PointData (if
/// any), CellData (if any), Points, Cells (connectivity, offsets, types).
///
/// ```no_run
/// # use drape_mesh::{Grid, io::{Field, VtuFormat, VtuFrame}};
/// let mesh = Grid::new([4, 4], [1.0, 1.0]).build().unwrap();
/// let x = mesh.positions().to_vec();
/// let u: Vec<_> = x.iter().map(|p| p - p).collect();
/// VtuFrame::new(&x, mesh.triangles())
///     .point_field(Field::vector("displacement", &u))
///     .format(VtuFormat::BinaryZlib)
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
    /// How the arrays are stored ([`VtuFormat::Binary`] unless set).
    pub format: VtuFormat,
}

impl<'a> VtuFrame<'a> {
    /// A frame of `points` and `triangles` with no fields.
    pub fn new(points: &'a [Vector3<f64>], triangles: &'a [[u32; 3]]) -> VtuFrame<'a> {
        VtuFrame {
            points,
            triangles,
            point_data: Vec::new(),
            cell_data: Vec::new(),
            format: VtuFormat::default(),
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

    /// Sets how the arrays are stored.
    pub fn format(mut self, format: VtuFormat) -> VtuFrame<'a> {
        self.format = format;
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

    /// Writes the file to `w` in the frame's [`VtuFormat`] without validating (for in-memory use after
    /// [`VtuFrame::validate`]). The XML text is the same for every format up to the `format` attributes
    /// (and the compressor and `<AppendedData>` of the binary ones).
    pub fn write_xml(&self, w: &mut dyn Write) -> io::Result<()> {
        let (n, m) = (self.points.len(), self.triangles.len());
        let sections = self.sections();
        // The appended encodings are made before the XML, which carries their offsets.
        let blocks: Vec<Block<'_>> = match self.format {
            VtuFormat::Ascii => Vec::new(),
            VtuFormat::Binary => sections
                .iter()
                .flat_map(|(_, arrays)| arrays)
                .map(|a| Block::Raw(a.data))
                .collect(),
            VtuFormat::BinaryZlib => {
                let mut zlib = Compress::new(Compression::new(ZLIB_LEVEL), true);
                let mut blocks = Vec::new();
                for a in sections.iter().flat_map(|(_, arrays)| arrays) {
                    blocks.push(Block::Zlib(zlib_blocks(&mut zlib, a.data)?));
                }
                blocks
            }
        };
        let compressor = match self.format {
            VtuFormat::BinaryZlib => r#" compressor="vtkZLibDataCompressor""#,
            _ => "",
        };
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64"{compressor}>"#
        )?;
        writeln!(w, "  <UnstructuredGrid>")?;
        writeln!(w, r#"    <Piece NumberOfPoints="{n}" NumberOfCells="{m}">"#)?;
        let mut offsets = blocks.iter().scan(0, |offset, b| {
            let at = *offset;
            *offset += b.len();
            Some(at)
        });
        for (tag, arrays) in &sections {
            writeln!(w, "      <{tag}>")?;
            for a in arrays {
                write!(
                    w,
                    r#"        <DataArray type="{}" Name="{}""#,
                    a.data.vtk_type(),
                    a.name
                )?;
                if a.data.components() == 3 {
                    write!(w, r#" NumberOfComponents="3""#)?;
                }
                match offsets.next() {
                    None => {
                        writeln!(w, r#" format="ascii">"#)?;
                        a.data.write_ascii(w)?;
                        writeln!(w, "        </DataArray>")?;
                    }
                    Some(offset) => writeln!(w, r#" format="appended" offset="{offset}"/>"#)?,
                }
            }
            writeln!(w, "      </{tag}>")?;
        }
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </UnstructuredGrid>")?;
        if !blocks.is_empty() {
            writeln!(w, r#"  <AppendedData encoding="raw">"#)?;
            write!(w, "   _")?;
            for b in &blocks {
                b.write(w)?;
            }
            writeln!(w)?;
            writeln!(w, "  </AppendedData>")?;
        }
        writeln!(w, "</VTKFile>")
    }

    /// The sections of the piece in file order, each with its arrays: PointData and CellData only when
    /// they have fields, then Points and Cells.
    fn sections(&self) -> Vec<(&'static str, Vec<Array<'_>>)> {
        fn fields<'b>(fs: &'b [Field<'_>]) -> Vec<Array<'b>> {
            fs.iter()
                .map(|f| Array {
                    name: &f.name,
                    data: Data::Float64(f.values),
                })
                .collect()
        }
        let m = self.triangles.len();
        let mut out = Vec::with_capacity(4);
        if !self.point_data.is_empty() {
            out.push(("PointData", fields(&self.point_data)));
        }
        if !self.cell_data.is_empty() {
            out.push(("CellData", fields(&self.cell_data)));
        }
        out.push((
            "Points",
            vec![Array {
                name: "Points",
                data: Data::Float64(FieldValues::Vector(self.points)),
            }],
        ));
        out.push((
            "Cells",
            vec![
                Array {
                    name: "connectivity",
                    data: Data::Connectivity(self.triangles),
                },
                Array {
                    name: "offsets",
                    data: Data::Offsets(m),
                },
                Array {
                    name: "types",
                    data: Data::Types(m),
                },
            ],
        ));
        out
    }
}

/// One `<DataArray>`: its `Name` and its values.
struct Array<'a> {
    name: &'a str,
    data: Data<'a>,
}

/// The values of a `<DataArray>`, with everything every format needs to know about them.
#[derive(Clone, Copy)]
enum Data<'a> {
    /// Points or a field.
    Float64(FieldValues<'a>),
    /// The triangles' corners, three per cell.
    Connectivity(&'a [[u32; 3]]),
    /// `3, 6, ..., 3 m`: where each of `m` cells ends in the connectivity.
    Offsets(usize),
    /// `m` times VTK_TRIANGLE (5).
    Types(usize),
}

/// VTK's cell type of a linear triangle.
const VTK_TRIANGLE: u8 = 5;

impl Data<'_> {
    fn vtk_type(&self) -> &'static str {
        match self {
            Data::Float64(_) => "Float64",
            Data::Connectivity(_) | Data::Offsets(_) => "Int64",
            Data::Types(_) => "UInt8",
        }
    }

    /// Values per tuple (`NumberOfComponents`, written only when it is 3).
    fn components(&self) -> usize {
        match self {
            Data::Float64(v) => v.components(),
            _ => 1,
        }
    }

    /// The size of the binary values, bytes.
    fn byte_len(&self) -> usize {
        match self {
            Data::Float64(v) => 8 * v.components() * v.len(),
            Data::Connectivity(t) => 8 * 3 * t.len(),
            Data::Offsets(m) => 8 * m,
            Data::Types(m) => *m,
        }
    }

    /// The text of the values, one tuple per line.
    fn write_ascii(&self, w: &mut dyn Write) -> io::Result<()> {
        match *self {
            Data::Float64(FieldValues::Scalar(s)) => {
                for x in s {
                    writeln!(w, "{x:e}")?;
                }
            }
            Data::Float64(FieldValues::Vector(v)) => {
                for p in v {
                    writeln!(w, "{:e} {:e} {:e}", p.x, p.y, p.z)?;
                }
            }
            Data::Connectivity(t) => {
                for [a, b, c] in t {
                    writeln!(w, "{a} {b} {c}")?;
                }
            }
            Data::Offsets(m) => {
                for t in 1..=m {
                    writeln!(w, "{}", 3 * t)?;
                }
            }
            Data::Types(m) => {
                for _ in 0..m {
                    writeln!(w, "{VTK_TRIANGLE}")?;
                }
            }
        }
        Ok(())
    }

    /// The values as little-endian bytes ([`Data::byte_len`] of them).
    fn write_le(&self, w: &mut dyn Write) -> io::Result<()> {
        match *self {
            Data::Float64(FieldValues::Scalar(s)) => write_le(w, s.iter().map(|x| x.to_le_bytes())),
            Data::Float64(FieldValues::Vector(v)) => write_le(
                w,
                v.iter().flat_map(|p| [p.x, p.y, p.z]).map(f64::to_le_bytes),
            ),
            Data::Connectivity(t) => {
                write_le(w, t.iter().flatten().map(|&i| i64::from(i).to_le_bytes()))
            }
            Data::Offsets(m) => write_le(w, (1..=m as i64).map(|t| (3 * t).to_le_bytes())),
            Data::Types(m) => write_le(w, std::iter::repeat_n([VTK_TRIANGLE], m)),
        }
    }
}

/// Writes `items` through a 64 KiB buffer (one `write_all` per value to a `dyn Write` costs more than
/// the conversion).
fn write_le<const N: usize>(
    w: &mut dyn Write,
    items: impl Iterator<Item = [u8; N]>,
) -> io::Result<()> {
    const CHUNK: usize = 1 << 16;
    let mut buf = Vec::with_capacity(CHUNK);
    for bytes in items {
        buf.extend_from_slice(&bytes);
        if buf.len() > CHUNK - N {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}

/// One array's bytes in `<AppendedData>`.
enum Block<'a> {
    /// `UInt64` byte count, then the values.
    Raw(Data<'a>),
    /// VTK's compression header, then the compressed blocks.
    Zlib(ZlibArray),
}

impl Block<'_> {
    /// Bytes in the appended section (what the next array's offset adds).
    fn len(&self) -> usize {
        match self {
            Block::Raw(d) => 8 + d.byte_len(),
            Block::Zlib(z) => 8 * z.header.len() + z.blocks.iter().map(Vec::len).sum::<usize>(),
        }
    }

    fn write(&self, w: &mut dyn Write) -> io::Result<()> {
        match self {
            Block::Raw(d) => {
                w.write_all(&(d.byte_len() as u64).to_le_bytes())?;
                d.write_le(w)
            }
            Block::Zlib(z) => {
                write_le(w, z.header.iter().map(|h| h.to_le_bytes()))?;
                z.blocks.iter().try_for_each(|b| w.write_all(b))
            }
        }
    }
}

/// An array compressed for [`VtuFormat::BinaryZlib`].
struct ZlibArray {
    /// `[blocks, ZLIB_BLOCK_SIZE, bytes of the last block or 0 when it is full, compressed sizes...]`.
    header: Vec<u64>,
    /// Each block, a complete zlib stream.
    blocks: Vec<Vec<u8>>,
}

/// `data`'s little-endian bytes cut into [`ZLIB_BLOCK_SIZE`] blocks, each compressed by `zlib` (reset
/// before each block, so every block is a stream of its own, as VTK reads them).
fn zlib_blocks(zlib: &mut Compress, data: Data<'_>) -> io::Result<ZlibArray> {
    struct Blocks<'z> {
        zlib: &'z mut Compress,
        pending: Vec<u8>,
        blocks: Vec<Vec<u8>>,
    }
    impl Blocks<'_> {
        fn compress_pending(&mut self) -> io::Result<()> {
            self.zlib.reset();
            let input = &self.pending;
            let mut out = Vec::with_capacity(input.len() + input.len() / 16 + 64);
            loop {
                let consumed = self.zlib.total_in() as usize;
                match self
                    .zlib
                    .compress_vec(&input[consumed..], &mut out, FlushCompress::Finish)?
                {
                    Status::StreamEnd => break,
                    Status::Ok | Status::BufError => out.reserve(out.capacity()),
                }
            }
            self.blocks.push(out);
            self.pending.clear();
            Ok(())
        }
    }
    impl Write for Blocks<'_> {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            let take = buf.len().min(ZLIB_BLOCK_SIZE - self.pending.len());
            self.pending.extend_from_slice(&buf[..take]);
            if self.pending.len() == ZLIB_BLOCK_SIZE {
                self.compress_pending()?;
            }
            Ok(take)
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    let mut b = Blocks {
        zlib,
        pending: Vec::with_capacity(ZLIB_BLOCK_SIZE),
        blocks: Vec::new(),
    };
    data.write_le(&mut b)?;
    if !b.pending.is_empty() {
        b.compress_pending()?;
    }
    let last = (data.byte_len() % ZLIB_BLOCK_SIZE) as u64;
    let mut header = vec![b.blocks.len() as u64, ZLIB_BLOCK_SIZE as u64, last];
    header.extend(b.blocks.iter().map(|c| c.len() as u64));
    Ok(ZlibArray {
        header,
        blocks: b.blocks,
    })
}
