//! # Mesh files: OBJ in and out, VTU frames and PVD series out
//!
//! **Every write is atomic.** [`atomic_write`] fills a temporary file beside the target and renames it
//! over the target only once everything is written and synced. A crash, a full disk or an error halfway
//! through a frame never leaves a truncated file under the final name, and an existing file survives a
//! failed rewrite. The PVD index is rewritten this way after every frame, so a run that dies still leaves
//! a valid series of the frames it finished.
//!
//! **Refuse garbage instead of writing it.** Writers validate everything before the first byte: field
//! lengths against the number of points or cells, finite values (a NaN in a frame is a bug upstream and
//! is reported with the field and index), triangle indices, field names, PVD times. The error is a
//! [`WriteError`] naming the field or path.
//!
//! **Exact numbers.** Reading a file back (with drape, numpy or meshio) gives the same bits, in every
//! format. A VTU frame is written in one of three [`VtuFormat`]s: raw little-endian binary (the
//! default: the bits themselves, the smallest and fastest to write), the same zlib-compressed, or ASCII
//! with every `f64` in Rust's shortest round-tripping form (`{:e}`), for people who diff or grep
//! frames, at about 1.75 times the bytes and 30 times the encoding time of binary (docs/performance.md,
//! "Frame output"). OBJ
//! and PVD are text, `{:e}` throughout. That is what makes the written files checkable against a
//! reference with plain equality (`validation/tests/test_meshio_roundtrip.py` does so through meshio,
//! for every format).
//!
//! **Hand-written, small, and read by meshio.** VTU output is the XML `UnstructuredGrid` format,
//! version 1.0, `header_type="UInt64"`, with ASCII arrays or every array appended raw after the grid
//! (`<AppendedData encoding="raw">`), optionally in zlib blocks with VTK's block header: what meshio
//! 5.3, ParaView and VTK all read. The layout is in [`VtuFormat`]'s documentation. zlib comes from
//! flate2 with its pure-Rust miniz_oxide backend (no C compiler or system zlib). vtkio 0.6 was not
//! used: its compressed output has a block header no reader parses, and it pulls in nom 3. The OBJ
//! reader is our own too, for reasons given in [`read_obj`]'s module: tobj 4
//! renumbers vertices, drops unused ones, splits groups and reports no line numbers.

mod atomic;
mod obj;
mod pvd;
mod vtu;

use std::io;
use std::path::PathBuf;

use thiserror::Error;

pub use atomic::atomic_write;
pub use obj::{MissingUv, ObjError, ObjMesh, parse_obj, read_obj, write_obj};
pub use pvd::{PvdFrame, PvdIndex};
pub use vtu::{Field, FieldValues, VtuFormat, VtuFrame, ZLIB_BLOCK_SIZE};

/// Why a file was not written. Validation errors are raised before anything touches the disk.
#[derive(Debug, Error)]
pub enum WriteError {
    /// The file system refused (missing directory, permissions, full disk) or the writer failed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },

    /// A per-point or per-cell array has the wrong number of entries.
    #[error(
        "{location} field `{field}` has {len} entries, but the mesh has {expected} {location}s: give one value per {location}"
    )]
    FieldLength {
        field: String,
        location: &'static str,
        len: usize,
        expected: usize,
    },

    /// An entry of an array is NaN or infinite.
    #[error(
        "{location} field `{field}` has a non-finite value {value:?} at {location} {index}: \
         a frame with NaN or infinity is a bug upstream (check the step that produced it)"
    )]
    NonFinite {
        field: String,
        location: &'static str,
        index: usize,
        value: Vec<f64>,
    },

    /// A field name that would break the XML or collide with another.
    #[error("{location} field name {field:?} is not usable: {reason}")]
    FieldName {
        field: String,
        location: &'static str,
        reason: &'static str,
    },

    /// A triangle refers to a point that the frame does not have.
    #[error(
        "triangle {triangle} refers to point {index}, but the frame has {points} points: pass the positions of the mesh the triangles belong to"
    )]
    TriangleIndex {
        triangle: usize,
        index: u32,
        points: usize,
    },

    /// A PVD time that is not finite or not after the previous frame's.
    #[error(
        "PVD {}: time {time:e} {reason} (previous frame at {previous:?}): times must be finite and strictly increasing",
        index.display()
    )]
    PvdTime {
        index: PathBuf,
        time: f64,
        previous: Option<f64>,
        reason: &'static str,
    },

    /// A PVD entry whose file name is unusable or whose file does not exist.
    #[error("PVD {}: frame file {file:?} {reason}", index.display())]
    PvdFile {
        index: PathBuf,
        file: String,
        reason: &'static str,
    },
}
