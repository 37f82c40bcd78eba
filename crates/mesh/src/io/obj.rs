//! Wavefront OBJ: a strict reader for the subset a cloth needs, and a writer that round-trips exactly.
//!
//! **Why not tobj.** A throwaway test against tobj 4.0.5 (`use_f64`, `single_index: false`) showed that
//! it (1) renumbers positions in order of first use by a face, so `f 4 3 2` makes the file's vertex 4 the
//! mesh's vertex 0, (2) silently drops vertices no face uses, (3) returns each `o`/`g` group as a separate
//! model with its own copy of the shared vertices, (4) reports errors as bare variants without file or
//! line (`PositionParseError`, `FaceVertexOutOfBounds`, the latter also for index 0), (5) accepts `nan`
//! coordinates, and (6) silently drops a face with two corners. drape needs OBJ vertex `k` to be mesh
//! vertex `k - 1` (pins, loads and reference data are given by vertex number), one mesh per file, and
//! errors that name the line. The reader below does that for a small subset, and rejects the rest.
//!
//! **Accepted statements.** `v x y z`; `vt u v [w]` (w ignored); `vn x y z` (counted, so that face
//! references to it can be checked, otherwise ignored); `f` with 3 or more corners, each `v`, `v/vt`,
//! `v//vn` or `v/vt/vn`; blank lines and comments (`#` to the end of any line); `o`, `g`, `s`, `usemtl`,
//! `mtllib` (ignored: every group goes into one mesh over the one global vertex list). Anything else
//! (`l`, `p`, curves, line continuations) is an error naming the line, not silently skipped.
//!
//! **Text.** A UTF-8 byte order mark at the start is skipped. Comments and the names of ignored
//! statements may hold any bytes (old exporters write Latin-1 group names); anywhere else, invalid UTF-8
//! or a control character (C0 but tab, CR and form feed; DEL; C1) is [`ObjError::NotText`] with its line
//! and byte column, which is how a binary or UTF-16 file is reported. Tokens quoted in messages show
//! anything but printable ASCII escaped (`\u{200b}`), so an invisible character cannot hide in them.
//!
//! **Numbers** are Rust's `f64` syntax; NaN and infinities (also from overflow, `1e400`) are refused,
//! and so are magnitudes above `1e150`, whose squared lengths and cross products would overflow during
//! validation (a NaN area would otherwise be reported as a degenerate triangle).
//!
//! **Indices.** Positive indices are 1-based into the whole file's list (a face may name a vertex defined
//! further down); negative indices are relative, `-1` being the last one defined *before* that line.
//!
//! **Polygons** with more than three corners are fan-triangulated: corners `c0 .. c(k-1)` give triangles
//! `[c0, c(i), c(i+1)]` for `i = 1 .. k-2`, in that order, all tagged with the face's line. That is exact
//! for convex planar polygons; a non-convex one may give overlapping or degenerate triangles, which mesh
//! validation then reports with the line.
//!
//! **Material coordinates.** `vt` become the mesh's UV (in the file's units, as drape writes them),
//! **per triangle corner**: corner `k` of a face takes the `vt` its `v/vt` names, so a vertex on a UV
//! seam (different `vt` in the faces on either side, as garment exporters write every stitched panel
//! edge) keeps one position and one vertex, and each triangle gets its own corners' UVs ([`UvMap`]).
//! A file whose faces all give `vt` has UV; one where no face does has none. A file where some faces give
//! `vt` and others none is read without UV, and [`ObjMesh::missing_uv`] says which faces lack it, so that
//! what needs UV (`rest = "uv"`, Baraff-Witkin) can name them. A face that gives `vt` for some of its
//! corners and not others is malformed ([`ObjError::PartialFaceUv`]), and so is a `vt` index that names
//! no `vt` statement. A degenerate UV triangle is not an error here: only an energy that takes its rest
//! shape from UV refuses it, naming the triangle.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use nalgebra::{Vector2, Vector3};
use thiserror::Error;

use super::{WriteError, atomic_write};
use crate::error::MeshError;
use crate::trimesh::TriMesh;
use crate::uv::UvMap;

/// A mesh read from an OBJ file, with the line of every vertex and triangle for error messages.
#[derive(Clone, Debug)]
pub struct ObjMesh {
    /// The validated mesh: vertex `k - 1` is the file's `k`-th `v` statement; UV from `vt` where complete.
    pub mesh: TriMesh,
    /// `vertex_lines[v]`: the 1-based line of vertex `v`'s `v` statement.
    pub vertex_lines: Vec<usize>,
    /// `triangle_lines[t]`: the 1-based line of the `f` statement triangle `t` came from (a polygon's
    /// fan triangles share one).
    pub triangle_lines: Vec<usize>,
    /// `Some` when some faces give `vt` and others do not, so the mesh was read without UV: which faces
    /// lack it, for the error of whatever needs UV.
    pub missing_uv: Option<MissingUv>,
}

/// Faces without texture coordinates in a file where other faces have them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MissingUv {
    /// How many `f` statements give no `vt`.
    pub faces: usize,
    /// How many `f` statements give `vt` on every corner.
    pub faces_with_uv: usize,
    /// The 1-based line of the first face without `vt`.
    pub first_line: usize,
}

impl std::fmt::Display for MissingUv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} faces give texture coordinates (vt) but {} give none (the first on line {}), so the mesh \
             was read without UV; give every face `v/vt` corners",
            self.faces_with_uv, self.faces, self.first_line
        )
    }
}

/// Why an OBJ file could not be read. Every variant names the file, and all but [`ObjError::Read`] the
/// 1-based line or the mesh element at fault.
#[derive(Debug, Error)]
pub enum ObjError {
    /// The file could not be opened or read (missing, a directory, no permission).
    #[error("cannot read OBJ file {}: {source}{}", file.display(), read_hint(source))]
    Read {
        file: PathBuf,
        #[source]
        source: io::Error,
    },

    /// A token that should be a number is not one.
    #[error(
        "{}:{line}: `{token}` in a `{keyword}` statement is not a number: write a decimal number \
         such as 1.5 or -2e-3",
        file.display()
    )]
    Number {
        file: PathBuf,
        line: usize,
        keyword: &'static str,
        token: String,
    },

    /// A number is NaN or infinite (or overflows `f64`).
    #[error(
        "{}:{line}: `{token}` in a `{keyword}` statement is not a finite number: coordinates must be finite",
        file.display()
    )]
    NonFinite {
        file: PathBuf,
        line: usize,
        keyword: &'static str,
        token: String,
    },

    /// A finite number too large for the geometry computed from it.
    #[error(
        "{}:{line}: `{token}` in a `{keyword}` statement is too large: coordinates must be at most {MAX_COORDINATE:e} \
         in magnitude, beyond which the squared lengths and areas drape computes overflow f64; rescale the mesh \
         (use other length units)",
        file.display()
    )]
    Magnitude {
        file: PathBuf,
        line: usize,
        keyword: &'static str,
        token: String,
    },

    /// A statement with the wrong number of entries.
    #[error("{}:{line}: `{keyword}` statement with {found} entries; expected {expected}", file.display())]
    Arity {
        file: PathBuf,
        line: usize,
        keyword: &'static str,
        found: usize,
        expected: &'static str,
    },

    /// A face corner that is not `v`, `v/vt`, `v//vn` or `v/vt/vn` with integer indices, or whose
    /// index does not fit a 64-bit integer (`reason` says which).
    #[error("{}:{line}: face corner `{token}` {reason}", file.display())]
    Corner {
        file: PathBuf,
        line: usize,
        token: String,
        reason: &'static str,
    },

    /// Something that cannot be in an OBJ text line outside a comment: invalid UTF-8, NUL or another
    /// control character (C0, DEL or C1). The file is binary, in another encoding, or damaged.
    #[error(
        "{}:{line}:{column}: {what} is not OBJ text: an OBJ file is UTF-8 (or ASCII) text; \
         this looks like a binary, damaged or differently encoded file (export it again as text OBJ, \
         or remove the stray byte)",
        file.display()
    )]
    NotText {
        file: PathBuf,
        line: usize,
        /// 1-based byte column.
        column: usize,
        /// `byte 0xff (invalid UTF-8)` or `control character U+0000`.
        what: String,
    },

    /// Index 0, which OBJ does not have (indices start at 1; negative ones count back from the last).
    #[error(
        "{}:{line}: `{kind}` index 0 in face corner `{token}`: OBJ indices start at 1 (or count back from -1)",
        file.display()
    )]
    ZeroIndex {
        file: PathBuf,
        line: usize,
        kind: &'static str,
        token: String,
    },

    /// An index naming a `v`, `vt` or `vn` statement that does not exist.
    #[error(
        "{}:{line}: `{kind}` index {index} refers to no `{kind}` statement: {count} are defined{}",
        file.display(),
        if *index < 0 { " before this line" } else { " in the file" }
    )]
    IndexOutOfRange {
        file: PathBuf,
        line: usize,
        kind: &'static str,
        index: i64,
        count: usize,
    },

    /// A statement outside the supported subset.
    #[error(
        "{}:{line}: unsupported statement `{keyword}`: drape reads v, vt, vn, f, o, g, s, usemtl, mtllib and comments",
        file.display()
    )]
    Unsupported {
        file: PathBuf,
        line: usize,
        keyword: String,
    },

    /// A face that gives texture coordinates for some of its corners and not for others.
    #[error(
        "{}:{line}: face gives texture coordinates (vt) for {with_uv} of its {corners} corners (corner {first_without} \
         has none): give every corner of the face a vt index (`v/vt` or `v/vt/vn`), or none (`v` or `v//vn`)",
        file.display()
    )]
    PartialFaceUv {
        file: PathBuf,
        line: usize,
        with_uv: usize,
        corners: usize,
        /// 1-based position of the first corner without `vt`.
        first_without: usize,
    },

    /// More vertices than `u32` indices can address.
    #[error("{}: {count} vertices; drape addresses at most 2^32 - 2", file.display())]
    TooLarge { file: PathBuf, count: usize },

    /// The file parsed, but the mesh is not valid (see [`MeshError`]); `context` gives the OBJ lines of
    /// the elements it names.
    #[error("{}: {source}{context}", file.display())]
    Mesh {
        file: PathBuf,
        context: String,
        #[source]
        source: MeshError,
    },
}

/// The fix for a read error, by its kind.
fn read_hint(e: &io::Error) -> &'static str {
    match e.kind() {
        io::ErrorKind::NotFound => {
            "; check the path (a relative path is relative to the current folder, or to the scene file's)"
        }
        io::ErrorKind::IsADirectory => "; give the path of an .obj file, not of a folder",
        io::ErrorKind::PermissionDenied => "; make the file readable",
        _ => "",
    }
}

/// Reads an OBJ file into a validated mesh, keeping the file's vertex order. See the module
/// documentation for the accepted subset.
///
/// # Errors
/// [`ObjError`]: the file cannot be read; a line with a malformed number, wrong arity, malformed
/// corner, zero or out-of-range index, non-finite value, unsupported statement, or a face with `vt` on
/// some corners only; or the mesh
/// fails validation ([`ObjError::Mesh`], with the lines of the elements at fault).
pub fn read_obj(path: impl AsRef<Path>) -> Result<ObjMesh, ObjError> {
    let path = path.as_ref();
    // `fs::read` on a folder fails with `IsADirectory` on Linux but not everywhere: check first.
    let read = match fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(io::Error::from(io::ErrorKind::IsADirectory)),
        _ => fs::read(path),
    };
    let bytes = read.map_err(|source| ObjError::Read {
        file: path.to_path_buf(),
        source,
    })?;
    parse_obj(&bytes, path)
}

/// The largest coordinate magnitude read (m, or the file's length unit): squared lengths and cross
/// products of edge vectors then stay below about `1.2e301`, well inside `f64` (max `1.8e308`; its square
/// root `1.3e154` is where they would overflow to infinity and validation would see a NaN area).
const MAX_COORDINATE: f64 = 1e150;

/// Statements read and ignored (every group goes into the one mesh).
const IGNORED: [&str; 5] = ["o", "g", "s", "usemtl", "mtllib"];

/// A face corner: 0-based vertex and texture indices (not yet range-checked against the whole file).
#[derive(Clone, Copy)]
struct Corner {
    v: usize,
    vt: Option<usize>,
}

/// Parses OBJ text already in memory; `file` is used only in error messages. Never panics, whatever the
/// bytes. A UTF-8 byte order mark at the start is skipped; comments and the names in ignored statements
/// (`o`, `g`, `usemtl`, ...) may hold any bytes; elsewhere invalid UTF-8 and control characters other
/// than tab, CR and form feed are [`ObjError::NotText`].
///
/// # Errors
/// As [`read_obj`], without [`ObjError::Read`].
pub fn parse_obj(bytes: &[u8], file: impl AsRef<Path>) -> Result<ObjMesh, ObjError> {
    let file = file.as_ref();
    let mut positions: Vec<Vector3<f64>> = Vec::new();
    let mut vertex_lines = Vec::new();
    let mut texcoords: Vec<Vector2<f64>> = Vec::new();
    let mut normals = 0usize;
    let mut max_normal: Option<(usize, usize, i64)> = None; // (0-based index, line, as written)
    let mut triangles: Vec<[Corner; 3]> = Vec::new();
    let mut triangle_lines = Vec::new();
    let mut corners = Vec::new();
    let (mut faces_with_uv, mut faces_without_uv) = (0usize, 0usize);
    let mut first_face_without_uv: Option<usize> = None;

    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    for (k, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = k + 1;
        // `#` is ASCII, so cutting the comment off the raw bytes never splits a UTF-8 sequence.
        let raw = raw.split(|&b| b == b'#').next().unwrap_or(&[]);
        // The names of ignored statements may be in any encoding (old exporters write Latin-1).
        let first = raw.split(u8::is_ascii_whitespace).find(|t| !t.is_empty());
        if first.is_some_and(|k| IGNORED.iter().any(|i| i.as_bytes() == k)) {
            continue;
        }
        let content = text_of(raw).map_err(|(column, what)| ObjError::NotText {
            file: file.to_path_buf(),
            line,
            column,
            what,
        })?;
        let mut tokens = content.split_ascii_whitespace();
        let Some(keyword) = tokens.next() else {
            continue;
        };
        let numbers = |keyword: &'static str, tokens: std::str::SplitAsciiWhitespace<'_>| {
            tokens
                .map(|token| parse_number(file, line, keyword, token))
                .collect::<Result<Vec<f64>, ObjError>>()
        };
        let arity = |keyword: &'static str, found: usize, expected: &'static str| ObjError::Arity {
            file: file.to_path_buf(),
            line,
            keyword,
            found,
            expected,
        };
        match keyword {
            "v" => {
                let c = numbers("v", tokens)?;
                if c.len() != 3 {
                    return Err(arity(
                        "v",
                        c.len(),
                        "3 coordinates (x y z); homogeneous w and vertex colours are not supported",
                    ));
                }
                positions.push(Vector3::new(c[0], c[1], c[2]));
                vertex_lines.push(line);
            }
            "vt" => {
                let c = numbers("vt", tokens)?;
                if !(2..=3).contains(&c.len()) {
                    return Err(arity("vt", c.len(), "2 or 3 (u v [w])"));
                }
                texcoords.push(Vector2::new(c[0], c[1]));
            }
            "vn" => {
                let c = numbers("vn", tokens)?;
                if c.len() != 3 {
                    return Err(arity("vn", c.len(), "3 (x y z)"));
                }
                normals += 1;
            }
            "f" => {
                corners.clear();
                for token in tokens {
                    let counts = [positions.len(), texcoords.len(), normals];
                    let (corner, normal) = parse_corner(file, line, token, counts)?;
                    if let Some((n, written)) = normal
                        && max_normal.is_none_or(|(m, _, _)| n > m)
                    {
                        max_normal = Some((n, line, written));
                    }
                    corners.push(corner);
                }
                if corners.len() < 3 {
                    return Err(arity("f", corners.len(), "at least 3 corners"));
                }
                let with_uv = corners.iter().filter(|c| c.vt.is_some()).count();
                if with_uv != 0 && with_uv != corners.len() {
                    return Err(ObjError::PartialFaceUv {
                        file: file.to_path_buf(),
                        line,
                        with_uv,
                        corners: corners.len(),
                        first_without: corners.iter().position(|c| c.vt.is_none()).unwrap_or(0) + 1,
                    });
                }
                if with_uv == 0 {
                    faces_without_uv += 1;
                    first_face_without_uv.get_or_insert(line);
                } else {
                    faces_with_uv += 1;
                }
                for i in 1..corners.len() - 1 {
                    triangles.push([corners[0], corners[i], corners[i + 1]]);
                    triangle_lines.push(line);
                }
            }
            other => {
                return Err(ObjError::Unsupported {
                    file: file.to_path_buf(),
                    line,
                    keyword: shown(other),
                });
            }
        }
    }

    if positions.len() >= u32::MAX as usize {
        return Err(ObjError::TooLarge {
            file: file.to_path_buf(),
            count: positions.len(),
        });
    }
    let out_of_range =
        |line: usize, kind: &'static str, index: usize, count: usize| ObjError::IndexOutOfRange {
            file: file.to_path_buf(),
            line,
            kind,
            index: index as i64 + 1,
            count,
        };
    if let Some((n, line, written)) = max_normal
        && n >= normals
    {
        return Err(ObjError::IndexOutOfRange {
            file: file.to_path_buf(),
            line,
            kind: "vn",
            index: written,
            count: normals,
        });
    }
    for (tri, &line) in triangles.iter().zip(&triangle_lines) {
        for c in tri {
            if c.v >= positions.len() {
                return Err(out_of_range(line, "v", c.v, positions.len()));
            }
            if let Some(t) = c.vt
                && t >= texcoords.len()
            {
                return Err(out_of_range(line, "vt", t, texcoords.len()));
            }
        }
    }

    let tris: Vec<[u32; 3]> = triangles.iter().map(|t| t.map(|c| c.v as u32)).collect();
    // Per corner, as the file gives it; the mesh stores a map without seams per vertex.
    let uv = (faces_with_uv > 0 && faces_without_uv == 0).then(|| {
        let corners = triangles
            .iter()
            .map(|t| t.map(|c| c.vt.unwrap_or_default() as u32))
            .collect();
        UvMap::per_corner(texcoords, corners)
    });
    let missing_uv = match (faces_with_uv, first_face_without_uv) {
        (w, Some(first_line)) if w > 0 => Some(MissingUv {
            faces: faces_without_uv,
            faces_with_uv: w,
            first_line,
        }),
        _ => None,
    };
    let built = TriMesh::from_uv_map(positions, tris, uv);
    match built {
        Ok(mesh) => Ok(ObjMesh {
            mesh,
            vertex_lines,
            triangle_lines,
            missing_uv,
        }),
        Err(source) => Err(ObjError::Mesh {
            file: file.to_path_buf(),
            context: mesh_error_lines(&source, &vertex_lines, &triangle_lines),
            source,
        }),
    }
}

/// The line as text, or the 1-based byte column and a description of the first thing that is not
/// text: invalid UTF-8, or a control character (C0, DEL, C1) other than tab, CR and form feed (the
/// ASCII whitespace OBJ allows besides the space).
fn text_of(raw: &[u8]) -> Result<&str, (usize, String)> {
    let (text, invalid) = match std::str::from_utf8(raw) {
        Ok(text) => (text, None),
        Err(e) => {
            let at = e.valid_up_to();
            let valid = std::str::from_utf8(&raw[..at]).unwrap_or_default();
            (valid, Some(at))
        }
    };
    // The first fault on the line: a control character before the first invalid byte, or that byte.
    if let Some((i, c)) = text
        .char_indices()
        .find(|&(_, c)| c.is_control() && !matches!(c, '\t' | '\r' | '\x0c'))
    {
        return Err((i + 1, format!("control character U+{:04X}", c as u32)));
    }
    match invalid {
        Some(at) => Err((at + 1, format!("byte {:#04x} (invalid UTF-8)", raw[at]))),
        None => Ok(text),
    }
}

/// A token as shown in a message: at most 40 characters, anything but printable ASCII escaped
/// (`\u{200b}`), so that an invisible or look-alike character cannot hide in the quoted token.
fn shown(token: &str) -> String {
    token
        .chars()
        .take(40)
        .map(|c| {
            if c.is_ascii_graphic() || c == ' ' {
                c.to_string()
            } else {
                c.escape_unicode().to_string()
            }
        })
        .collect()
}

fn parse_number(
    file: &Path,
    line: usize,
    keyword: &'static str,
    token: &str,
) -> Result<f64, ObjError> {
    let short = || shown(token);
    match token.parse::<f64>() {
        Ok(x) if x.abs() <= MAX_COORDINATE => Ok(x),
        Ok(x) if x.is_finite() => Err(ObjError::Magnitude {
            file: file.to_path_buf(),
            line,
            keyword,
            token: short(),
        }),
        Ok(_) => Err(ObjError::NonFinite {
            file: file.to_path_buf(),
            line,
            keyword,
            token: short(),
        }),
        Err(_) => Err(ObjError::Number {
            file: file.to_path_buf(),
            line,
            keyword,
            token: short(),
        }),
    }
}

/// Parses one face corner. `counts` = (v, vt, vn) defined so far, for negative (relative) indices.
/// Returns the corner and, if given, the 0-based normal index with the index as written.
fn parse_corner(
    file: &Path,
    line: usize,
    token: &str,
    counts: [usize; 3],
) -> Result<(Corner, Option<(usize, i64)>), ObjError> {
    let short = || shown(token);
    let corner = |reason| ObjError::Corner {
        file: file.to_path_buf(),
        line,
        token: short(),
        reason,
    };
    let malformed =
        || corner("is malformed; write `v`, `v/vt`, `v//vn` or `v/vt/vn` with integer indices");
    let mut parts = token.split('/');
    let v = parts.next().unwrap_or("");
    let vt = parts.next();
    let vn = parts.next();
    if parts.next().is_some() {
        return Err(malformed());
    }
    const KINDS: [&str; 3] = ["v", "vt", "vn"];
    // Resolves an index as written to a 0-based one; positive ones are checked against the file later.
    let resolve = |which: usize, text: &str| -> Result<(usize, i64), ObjError> {
        let written: i64 = text.parse().map_err(|_| {
            let digits = text.strip_prefix(['-', '+']).unwrap_or(text);
            if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) {
                corner(
                    "has an index beyond the 64-bit range, so it names no vertex: \
                     check the index (1-based, or negative counting back from -1)",
                )
            } else {
                malformed()
            }
        })?;
        let kind = KINDS[which];
        match written {
            0 => Err(ObjError::ZeroIndex {
                file: file.to_path_buf(),
                line,
                kind,
                token: short(),
            }),
            i if i > 0 => usize::try_from(i - 1)
                .map(|i| (i, written))
                .map_err(|_| malformed()),
            i => {
                let back = i.unsigned_abs();
                let count = counts[which] as u64;
                if back > count {
                    Err(ObjError::IndexOutOfRange {
                        file: file.to_path_buf(),
                        line,
                        kind,
                        index: written,
                        count: counts[which],
                    })
                } else {
                    Ok(((count - back) as usize, written))
                }
            }
        }
    };
    let (v, _) = resolve(0, v)?;
    let vt = match vt {
        None => None,
        Some("") if vn.is_some() => None,
        Some(t) => Some(resolve(1, t)?.0),
    };
    let vn = match vn {
        None => None,
        Some(n) => Some(resolve(2, n)?),
    };
    Ok((Corner { v, vt }, vn))
}

/// The OBJ lines of the vertices and triangles a mesh error names, e.g. ` (triangle 3: line 12)`.
fn mesh_error_lines(err: &MeshError, vertex_lines: &[usize], triangle_lines: &[usize]) -> String {
    let tri = |t: u32| {
        triangle_lines
            .get(t as usize)
            .map(|l| format!("triangle {t}: face on line {l}"))
    };
    let vert = |v: u32| {
        vertex_lines
            .get(v as usize)
            .map(|l| format!("vertex {v}: OBJ v number {} on line {l}", v + 1))
    };
    let named: Vec<String> = match err {
        MeshError::Empty { .. }
        | MeshError::MaterialCoordinateCount { .. }
        | MeshError::UvCornerCount { .. } => vec![],
        MeshError::NonFiniteCoordinate { vertex, .. }
        | MeshError::NonFiniteMaterialCoordinate { vertex, .. } => {
            vert(*vertex).into_iter().collect()
        }
        MeshError::UnreferencedVertices { first, .. } => vert(*first).into_iter().collect(),
        MeshError::IndexOutOfRange { triangle, .. }
        | MeshError::RepeatedVertex { triangle, .. }
        | MeshError::DegenerateTriangle { triangle, .. }
        | MeshError::UvIndexOutOfRange { triangle, .. }
        | MeshError::NonFiniteUv { triangle, .. } => tri(*triangle).into_iter().collect(),
        MeshError::DuplicateTriangle { first, second, .. } => {
            [*first, *second].into_iter().filter_map(tri).collect()
        }
        MeshError::NonManifoldEdge { triangles, .. } => {
            triangles.iter().copied().filter_map(tri).collect()
        }
        MeshError::InconsistentOrientation { triangles, .. } => {
            triangles.iter().copied().filter_map(tri).collect()
        }
    };
    if named.is_empty() {
        String::new()
    } else {
        format!(" ({})", named.join("; "))
    }
}

/// Writes `mesh` with the given current `positions` as OBJ, atomically: a header comment, one
/// `v x y z` per vertex in vertex order, then the faces, 1-based. Without UV: `f a b c`. With UV stored
/// per vertex: one `vt u v` per vertex and `f a/a b/b c/c`. With UV seams: one `vt` per distinct UV
/// (equal bits written once, in order of first use by a corner) and `f a/ta b/tb c/tc` per corner, so
/// every triangle's corners keep their own UVs and [`read_obj`] gives the same per-corner map back.
/// Numbers use `{:e}`, the shortest form that parses back to the same `f64`, so [`read_obj`] returns the
/// same bits.
///
pub fn write_obj(
    path: impl AsRef<Path>,
    mesh: &TriMesh,
    positions: &[Vector3<f64>],
) -> Result<(), WriteError> {
    if positions.len() != mesh.num_vertices() {
        return Err(WriteError::FieldLength {
            field: "positions".into(),
            location: "point",
            len: positions.len(),
            expected: mesh.num_vertices(),
        });
    }
    if let Some(v) = positions
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        return Err(WriteError::NonFinite {
            field: "positions".into(),
            location: "point",
            index: v,
            value: positions[v].iter().copied().collect(),
        });
    }
    atomic_write(path, |w: &mut dyn Write| {
        writeln!(
            w,
            "# drape-mesh OBJ: {} vertices, {} triangles{}",
            mesh.num_vertices(),
            mesh.num_triangles(),
            if mesh.has_uv() {
                "; vt = material coordinates (length units)"
            } else {
                ""
            }
        )?;
        for p in positions {
            writeln!(w, "v {:e} {:e} {:e}", p.x, p.y, p.z)?;
        }
        if let Some(uv) = mesh.uv() {
            for t in uv {
                writeln!(w, "vt {:e} {:e}", t.x, t.y)?;
            }
            for [a, b, c] in mesh.triangles() {
                let (a, b, c) = (a + 1, b + 1, c + 1);
                writeln!(w, "f {a}/{a} {b}/{b} {c}/{c}")?;
            }
        } else if mesh.has_uv() {
            let (coords, corners) = distinct_corner_uvs(mesh);
            for t in &coords {
                writeln!(w, "vt {:e} {:e}", t.x, t.y)?;
            }
            for (tri, c) in mesh.triangles().iter().zip(&corners) {
                let [a, b, c] = [0, 1, 2].map(|k| (tri[k] + 1, c[k] + 1));
                writeln!(w, "f {}/{} {}/{} {}/{}", a.0, a.1, b.0, b.1, c.0, c.1)?;
            }
        } else {
            for [a, b, c] in mesh.triangles() {
                writeln!(w, "f {} {} {}", a + 1, b + 1, c + 1)?;
            }
        }
        Ok(())
    })
}

/// The distinct corner UVs of a mesh with UV (equal bit patterns once, in order of first use) and each
/// triangle's indices into them.
fn distinct_corner_uvs(mesh: &TriMesh) -> (Vec<Vector2<f64>>, Vec<[u32; 3]>) {
    let mut index: std::collections::HashMap<[u64; 2], u32> = std::collections::HashMap::new();
    let mut coords = Vec::new();
    let corners = (0..mesh.num_triangles())
        .map(|t| {
            mesh.triangle_uv(t).unwrap_or_default().map(|p| {
                *index
                    .entry([p.x.to_bits(), p.y.to_bits()])
                    .or_insert_with(|| {
                        coords.push(p);
                        (coords.len() - 1) as u32
                    })
            })
        })
        .collect();
    (coords, corners)
}
