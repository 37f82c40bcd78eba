//! VTU frames and PVD series, read back with a tiny test-only reader of the XML and of the appended
//! binary layout: counts, exact values in every format, offsets, byte counts and zlib block headers,
//! validation errors naming the field, PVD listing exactly the finished frames.

mod common;

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use common::{listing, scratch_dir};
use drape_mesh::io::{Field, PvdIndex, VtuFormat, VtuFrame, WriteError, ZLIB_BLOCK_SIZE};
use drape_mesh::{Grid, TriMesh};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const FORMATS: [VtuFormat; 3] = [VtuFormat::Ascii, VtuFormat::Binary, VtuFormat::BinaryZlib];

// ---------------------------------------------------------------------------------------------------
// A minimal reader for the files we write: tags, attributes, and each DataArray's values, decoded from
// its text or from its bytes in <AppendedData encoding="raw">.

/// The attributes of a tag's text `<Name a="1" b="2">`.
fn attributes(tag: &str) -> HashMap<String, String> {
    let mut out = HashMap::new();
    let mut rest = tag;
    while let Some(eq) = rest.find("=\"") {
        let key = rest[..eq].rsplit(' ').next().unwrap().to_string();
        let after = &rest[eq + 2..];
        let end = after.find('"').unwrap();
        out.insert(key, after[..end].to_string());
        rest = &after[end + 1..];
    }
    out
}

/// The first tag named `name`, as attributes.
fn tag(xml: &str, name: &str) -> HashMap<String, String> {
    let start = xml
        .find(&format!("<{name} "))
        .unwrap_or_else(|| panic!("no <{name}>"));
    let end = start + xml[start..].find('>').unwrap();
    attributes(&xml[start..end])
}

/// A VTU file split into its XML text and its appended bytes (empty for an ASCII file).
struct VtuFile {
    xml: String,
    /// The bytes after the `_` of `<AppendedData>`, up to the newline before `</AppendedData>`.
    appended: Vec<u8>,
    /// What follows the appended bytes.
    tail: String,
}

fn read_vtu(path: &Path) -> VtuFile {
    let bytes = std::fs::read(path).unwrap();
    let open = b"<AppendedData encoding=\"raw\">\n   _";
    match bytes.windows(open.len()).position(|w| w == open) {
        None => VtuFile {
            xml: String::from_utf8(bytes).expect("an ASCII file is text"),
            appended: Vec::new(),
            tail: String::new(),
        },
        Some(at) => {
            let start = at + open.len();
            let close = b"\n  </AppendedData>\n</VTKFile>\n";
            assert!(
                bytes.ends_with(close),
                "the file ends with the appended data's closing tags"
            );
            VtuFile {
                xml: String::from_utf8(bytes[..at].to_vec()).expect("the XML part is text"),
                appended: bytes[start..bytes.len() - close.len()].to_vec(),
                tail: String::from_utf8(bytes[bytes.len() - close.len()..].to_vec()).unwrap(),
            }
        }
    }
}

/// The values of an array, in its declared type.
#[derive(Debug, PartialEq)]
enum Values {
    Float64(Vec<f64>),
    Int64(Vec<i64>),
    UInt8(Vec<u8>),
}

#[derive(Debug)]
struct Array {
    section: String,
    attrs: HashMap<String, String>,
    /// The little-endian bytes of the values (decoded from the text for an ASCII array).
    bytes: Vec<u8>,
    /// For an appended array, its bytes in the appended section: header(s) and data.
    encoded: Option<(usize, usize)>,
}

impl Array {
    fn values(&self) -> Values {
        match self.attrs["type"].as_str() {
            "Float64" => Values::Float64(
                self.bytes
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                    .collect(),
            ),
            "Int64" => Values::Int64(
                self.bytes
                    .chunks_exact(8)
                    .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
                    .collect(),
            ),
            "UInt8" => Values::UInt8(self.bytes.clone()),
            other => panic!("unexpected type {other}"),
        }
    }

    fn floats(&self) -> Vec<f64> {
        match self.values() {
            Values::Float64(v) => v,
            other => panic!("{} is not Float64: {other:?}", self.attrs["Name"]),
        }
    }

    fn ints(&self) -> Vec<i64> {
        match self.values() {
            Values::Int64(v) => v,
            other => panic!("{} is not Int64: {other:?}", self.attrs["Name"]),
        }
    }
}

fn u64_at(bytes: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap())
}

/// The text of an ASCII array as little-endian bytes of its type.
fn ascii_bytes(ty: &str, text: &str) -> Vec<u8> {
    let tokens = text.split_ascii_whitespace();
    match ty {
        "Float64" => tokens
            .flat_map(|t| t.parse::<f64>().unwrap().to_le_bytes())
            .collect(),
        "Int64" => tokens
            .flat_map(|t| t.parse::<i64>().unwrap().to_le_bytes())
            .collect(),
        "UInt8" => tokens.map(|t| t.parse::<u8>().unwrap()).collect(),
        other => panic!("unexpected type {other}"),
    }
}

/// An appended array at `offset`: its decoded bytes and the number of bytes it takes, read as a raw
/// `UInt64` byte count and data, or as VTK's zlib block header and blocks.
fn appended_bytes(appended: &[u8], offset: usize, zlib: bool) -> (Vec<u8>, usize) {
    if !zlib {
        let len = u64_at(appended, offset) as usize;
        return (appended[offset + 8..offset + 8 + len].to_vec(), 8 + len);
    }
    let blocks = u64_at(appended, offset) as usize;
    let header: Vec<usize> = (0..3 + blocks)
        .map(|k| u64_at(appended, offset + 8 * k) as usize)
        .collect();
    let mut at = offset + 8 * header.len();
    let mut out = Vec::new();
    for &size in &header[3..] {
        let mut block = Vec::new();
        flate2::read::ZlibDecoder::new(&appended[at..at + size])
            .read_to_end(&mut block)
            .unwrap();
        out.extend(block);
        at += size;
    }
    (out, at - offset)
}

/// Every DataArray with the section (Points, Cells, PointData, CellData) it sits in.
fn data_arrays(file: &VtuFile) -> Vec<Array> {
    let xml = &file.xml;
    let zlib =
        tag(xml, "VTKFile").get("compressor").map(String::as_str) == Some("vtkZLibDataCompressor");
    let mut out = Vec::new();
    let mut pos = 0;
    while let Some(off) = xml[pos..].find("<DataArray ") {
        let start = pos + off;
        let head_end = start + xml[start..].find('>').unwrap();
        let before = &xml[..start];
        let section = ["Points", "Cells", "PointData", "CellData"]
            .iter()
            .filter_map(|s| before.rfind(&format!("<{s}>")).map(|at| (at, *s)))
            .max()
            .unwrap()
            .1
            .to_string();
        let attrs = attributes(&xml[start..head_end]);
        let (bytes, encoded) = match attrs["format"].as_str() {
            "ascii" => {
                let body_end = head_end + xml[head_end..].find("</DataArray>").unwrap();
                pos = body_end;
                (
                    ascii_bytes(&attrs["type"], &xml[head_end + 1..body_end]),
                    None,
                )
            }
            "appended" => {
                assert!(
                    xml[..head_end].ends_with('/'),
                    "an appended array is an empty tag"
                );
                pos = head_end;
                let offset: usize = attrs["offset"].parse().unwrap();
                let (bytes, len) = appended_bytes(&file.appended, offset, zlib);
                (bytes, Some((offset, len)))
            }
            other => panic!("unexpected format {other}"),
        };
        out.push(Array {
            section,
            attrs,
            bytes,
            encoded,
        });
    }
    out
}

fn find<'a>(arrays: &'a [Array], section: &str, name: &str) -> &'a Array {
    arrays
        .iter()
        .find(|a| a.section == section && a.attrs["Name"] == name)
        .unwrap_or_else(|| panic!("no {section}/{name}"))
}

fn assert_bits(what: &str, got: &[f64], expected: impl IntoIterator<Item = f64>) {
    let expected: Vec<f64> = expected.into_iter().collect();
    assert_eq!(got.len(), expected.len(), "{what}: lengths");
    for (k, (g, e)) in got.iter().zip(&expected).enumerate() {
        assert_eq!(g.to_bits(), e.to_bits(), "{what}[{k}]: {g:e} vs {e:e}");
    }
}

fn flat(v: &[Vector3<f64>]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

// ---------------------------------------------------------------------------------------------------
// Fixtures.

struct Sample {
    mesh: TriMesh,
    x: Vec<Vector3<f64>>,
    u: Vec<Vector3<f64>>,
    v: Vec<Vector3<f64>>,
    f: Vec<Vector3<f64>>,
    area: Vec<f64>,
    normal: Vec<Vector3<f64>>,
}

fn sample(seed: u64) -> Sample {
    let mesh = Grid::new([5, 4], [1.0, 0.8]).build().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut random = |scale: f64| -> Vec<Vector3<f64>> {
        (0..mesh.num_vertices())
            .map(|_| Vector3::from_fn(|_, _| scale * rng.random_range(-1.0..1.0)))
            .collect()
    };
    let (u, v, f) = (random(1e-2), random(3.0), random(1e4));
    let x: Vec<Vector3<f64>> = mesh
        .positions()
        .iter()
        .zip(&u)
        .map(|(p, d)| p + d)
        .collect();
    let area = (0..mesh.num_triangles())
        .map(|t| mesh.triangle_area(t))
        .collect();
    let normal = mesh
        .triangles()
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| x[i as usize]);
            (b - a).cross(&(c - a)).normalize()
        })
        .collect();
    Sample {
        mesh,
        x,
        u,
        v,
        f,
        area,
        normal,
    }
}

fn frame(s: &Sample) -> VtuFrame<'_> {
    VtuFrame::from_mesh(&s.mesh, &s.x)
        .point_field(Field::vector("displacement", &s.u))
        .point_field(Field::vector("velocity", &s.v))
        .point_field(Field::vector("force", &s.f))
        .cell_field(Field::scalar("area", &s.area))
        .cell_field(Field::vector("normal", &s.normal))
}

// ---------------------------------------------------------------------------------------------------
// VTU.

/// Doubles a lossy writer would change: signed zero, the smallest subnormal, the extremes, values
/// with no short decimal form; cycled to `len` entries.
fn awkward(len: usize) -> Vec<f64> {
    let values = [
        -0.0,
        0.0,
        f64::from_bits(1),
        -f64::MIN_POSITIVE,
        f64::MAX,
        f64::MIN,
        0.1,
        1.0 / 3.0,
        -2.0f64.sqrt(),
        std::f64::consts::PI * 1e-300,
        6.02214076e23,
        1.0 + f64::EPSILON,
    ];
    values.iter().copied().cycle().take(len).collect()
}

/// Writes `frame` in `format` to `dir/NAME.vtu` and reads it back.
fn write_and_read(dir: &Path, frame: VtuFrame<'_>, format: VtuFormat) -> (VtuFile, Vec<Array>) {
    let path = dir.join(format!("{}.vtu", format.name()));
    frame.format(format).write(&path).unwrap();
    let file = read_vtu(&path);
    let arrays = data_arrays(&file);
    (file, arrays)
}

#[test]
fn vtu_header_counts_cells_and_values_round_trip_exactly_in_every_format() {
    let dir = scratch_dir("vtu_round_trip");
    let s = sample(1);
    let odd = awkward(s.mesh.num_triangles());
    for format in FORMATS {
        let (file, arrays) = write_and_read(
            &dir,
            frame(&s).cell_field(Field::scalar("awkward", &odd)),
            format,
        );
        let xml = &file.xml;
        let head = tag(xml, "VTKFile");
        assert_eq!(head["type"], "UnstructuredGrid");
        assert_eq!(head["version"], "1.0");
        assert_eq!(head["byte_order"], "LittleEndian");
        assert_eq!(head["header_type"], "UInt64");
        assert_eq!(
            head.get("compressor").map(String::as_str),
            (format == VtuFormat::BinaryZlib).then_some("vtkZLibDataCompressor"),
            "{format:?}"
        );
        let piece = tag(xml, "Piece");
        let (n, m) = (s.mesh.num_vertices(), s.mesh.num_triangles());
        assert_eq!(piece["NumberOfPoints"], n.to_string());
        assert_eq!(piece["NumberOfCells"], m.to_string());

        assert_eq!(
            arrays.len(),
            1 + 3 + 3 + 3,
            "points, 3 cell arrays, 6 fields"
        );
        let expected_format = match format {
            VtuFormat::Ascii => "ascii",
            _ => "appended",
        };
        for a in &arrays {
            assert_eq!(a.attrs["format"], expected_format, "{format:?}");
        }
        assert_eq!(file.appended.is_empty(), format == VtuFormat::Ascii);

        let points = find(&arrays, "Points", "Points");
        assert_eq!(points.attrs["NumberOfComponents"], "3");
        assert_eq!(points.attrs["type"], "Float64");
        assert_bits("points", &points.floats(), flat(&s.x));

        let conn = find(&arrays, "Cells", "connectivity");
        assert_eq!(conn.attrs["type"], "Int64");
        let corners: Vec<i64> = s
            .mesh
            .triangles()
            .iter()
            .flatten()
            .map(|&i| i64::from(i))
            .collect();
        assert_eq!(conn.ints(), corners, "{format:?}");
        let offsets = find(&arrays, "Cells", "offsets");
        assert_eq!(offsets.attrs["type"], "Int64");
        assert_eq!(
            offsets.ints(),
            (1..=m as i64).map(|t| 3 * t).collect::<Vec<_>>()
        );
        let types = find(&arrays, "Cells", "types");
        assert_eq!(types.attrs["type"], "UInt8");
        assert_eq!(types.values(), Values::UInt8(vec![5; m]));

        for (name, values) in [("displacement", &s.u), ("velocity", &s.v), ("force", &s.f)] {
            let a = find(&arrays, "PointData", name);
            assert_eq!(a.attrs["NumberOfComponents"], "3");
            assert_bits(name, &a.floats(), flat(values));
        }
        let area = find(&arrays, "CellData", "area");
        assert!(
            !area.attrs.contains_key("NumberOfComponents"),
            "scalars default to 1"
        );
        assert_bits("area", &area.floats(), s.area.iter().copied());
        assert_bits(
            "normal",
            &find(&arrays, "CellData", "normal").floats(),
            flat(&s.normal),
        );
        assert_bits(
            "awkward",
            &find(&arrays, "CellData", "awkward").floats(),
            odd.iter().copied(),
        );
    }
    assert_eq!(
        listing(&dir),
        ["ascii.vtu", "binary-zlib.vtu", "binary.vtu"]
    );
}

#[test]
fn vtu_formats_share_the_xml_apart_from_the_format_attributes() {
    let dir = scratch_dir("vtu_same_xml");
    let s = sample(9);
    let (ascii, _) = write_and_read(&dir, frame(&s), VtuFormat::Ascii);
    // The ASCII file with each array's text removed and `format="ascii">` made an empty tag.
    let mut skeleton = String::new();
    let mut rest = ascii.xml.as_str();
    while let Some(at) = rest.find(r#" format="ascii">"#) {
        skeleton.push_str(&rest[..at]);
        skeleton.push_str(" format=\"appended\"/>\n");
        let end = rest.find("</DataArray>\n").unwrap();
        rest = &rest[end + "</DataArray>\n".len()..];
    }
    skeleton.push_str(rest);
    for format in [VtuFormat::Binary, VtuFormat::BinaryZlib] {
        let (file, _) = write_and_read(&dir, frame(&s), format);
        let mut xml = file
            .xml
            .replace(r#" compressor="vtkZLibDataCompressor""#, "");
        while let Some(at) = xml.find(" offset=\"") {
            let end = at + xml[at..].find("\"/>").unwrap() + 1;
            xml.replace_range(at..end, "");
        }
        let xml = xml
            .strip_suffix("  ")
            .expect("<AppendedData> indented by two spaces");
        let expected = skeleton.trim_end_matches("</VTKFile>\n");
        assert_eq!(xml, expected, "{format:?}");
        assert_eq!(file.tail, "\n  </AppendedData>\n</VTKFile>\n");
    }
}

#[test]
fn vtu_binary_arrays_are_uint64_byte_counts_then_values_at_ascending_unpadded_offsets() {
    let dir = scratch_dir("vtu_binary_layout");
    let s = sample(10);
    let (file, arrays) = write_and_read(&dir, frame(&s), VtuFormat::Binary);
    let (n, m) = (s.mesh.num_vertices(), s.mesh.num_triangles());
    // The order of the file: point fields, cell fields, points, cells.
    let expected: Vec<(&str, usize)> = vec![
        ("displacement", 24 * n),
        ("velocity", 24 * n),
        ("force", 24 * n),
        ("area", 8 * m),
        ("normal", 24 * m),
        ("Points", 24 * n),
        ("connectivity", 24 * m),
        ("offsets", 8 * m),
        ("types", m),
    ];
    let mut offset = 0;
    for (a, (name, len)) in arrays.iter().zip(&expected) {
        assert_eq!(a.attrs["Name"], *name);
        assert_eq!(
            a.encoded,
            Some((offset, 8 + len)),
            "{name}: offset and size"
        );
        assert_eq!(
            u64_at(&file.appended, offset),
            *len as u64,
            "{name}: the UInt64 byte count"
        );
        assert_eq!(a.bytes.len(), *len);
        offset += 8 + len;
    }
    assert_eq!(
        file.appended.len(),
        offset,
        "no padding, nothing after the last array"
    );
    // The raw values are the little-endian bits of the input.
    let x: Vec<u8> = flat(&s.x).iter().flat_map(|v| v.to_le_bytes()).collect();
    assert_eq!(find(&arrays, "Points", "Points").bytes, x);
}

#[test]
fn vtu_zlib_arrays_carry_vtk_block_headers_and_decompress_to_the_raw_bytes() {
    let dir = scratch_dir("vtu_zlib_layout");
    // 64 x 32 cells: 2145 points (51480 bytes per vector array: one full block and a partial one) and
    // 4096 triangles (a scalar cell field of exactly one full block).
    let mesh = Grid::new([64, 32], [2.0, 1.0]).build().unwrap();
    let (n, m) = (mesh.num_vertices(), mesh.num_triangles());
    assert_eq!((n, m), (2145, 4096));
    let x: Vec<Vector3<f64>> = mesh
        .positions()
        .iter()
        .map(|p| p + Vector3::new(0.0, 0.0, (5.0 * p.x).sin() * 1e-2))
        .collect();
    let ids: Vec<f64> = (0..m).map(|t| t as f64).collect();
    let frame = VtuFrame::from_mesh(&mesh, &x).cell_field(Field::scalar("id", &ids));
    let (_, raw) = write_and_read(&dir, frame.clone(), VtuFormat::Binary);
    let (zfile, zlib) = write_and_read(&dir, frame, VtuFormat::BinaryZlib);
    let block = ZLIB_BLOCK_SIZE;
    assert_eq!(block, 32768, "VTK's default block size");
    let mut offset = 0;
    for (z, r) in zlib.iter().zip(&raw) {
        let name = &z.attrs["Name"];
        assert_eq!(z.bytes, r.bytes, "{name}: the same bytes as the raw file");
        let len = r.bytes.len();
        let (at, size) = z.encoded.unwrap();
        assert_eq!(at, offset, "{name}: ascending unpadded offsets");
        let header: Vec<usize> = (0..3)
            .map(|k| u64_at(&zfile.appended, at + 8 * k) as usize)
            .collect();
        let blocks = len.div_ceil(block);
        assert_eq!(
            header,
            [blocks, block, len % block],
            "{name}: [blocks, block size, last block]"
        );
        let sizes: Vec<usize> = (0..blocks)
            .map(|k| u64_at(&zfile.appended, at + 8 * (3 + k)) as usize)
            .collect();
        assert_eq!(
            size,
            8 * (3 + blocks) + sizes.iter().sum::<usize>(),
            "{name}: header + blocks"
        );
        // Each block is a zlib stream of its own holding `block` bytes (the last one may be shorter).
        let mut start = at + 8 * (3 + blocks);
        for (k, &c) in sizes.iter().enumerate() {
            let mut out = Vec::new();
            flate2::read::ZlibDecoder::new(&zfile.appended[start..start + c])
                .read_to_end(&mut out)
                .unwrap();
            let expected = if k + 1 < blocks || len % block == 0 {
                block
            } else {
                len % block
            };
            assert_eq!(
                out,
                r.bytes[k * block..k * block + expected],
                "{name} block {k}"
            );
            start += c;
        }
        offset += size;
    }
    assert_eq!(zfile.appended.len(), offset);
    let id = find(&zlib, "CellData", "id");
    assert_eq!(
        u64_at(&zfile.appended, id.encoded.unwrap().0 + 16),
        0,
        "a full last block is 0"
    );
    let points = find(&zlib, "Points", "Points");
    assert_eq!(
        u64_at(&zfile.appended, points.encoded.unwrap().0),
        2,
        "51480 bytes: two blocks"
    );
}

#[test]
fn vtu_without_fields_has_no_data_sections() {
    let dir = scratch_dir("vtu_bare");
    let s = sample(2);
    for format in FORMATS {
        let (file, arrays) = write_and_read(&dir, VtuFrame::from_mesh(&s.mesh, &s.x), format);
        assert!(!file.xml.contains("<PointData") && !file.xml.contains("<CellData"));
        assert_eq!(arrays.len(), 4);
    }
}

#[test]
fn vtu_rejects_fields_of_the_wrong_length_naming_them() {
    let dir = scratch_dir("vtu_length");
    let s = sample(3);
    let path = dir.join("f.vtu");
    let short = &s.v[1..];
    let e = frame(&s)
        .point_field(Field::vector("acceleration", short))
        .write(&path)
        .unwrap_err();
    match &e {
        WriteError::FieldLength {
            field,
            location,
            len,
            expected,
        } => assert_eq!(
            (field.as_str(), *location, *len, *expected),
            ("acceleration", "point", 29, 30)
        ),
        other => panic!("expected FieldLength, got {other:?}"),
    }
    assert!(e.to_string().contains("acceleration"), "{e}");
    // A per-point array passed as cell data.
    let per_point: Vec<f64> = vec![1.0; s.mesh.num_vertices()];
    let e = frame(&s)
        .cell_field(Field::scalar("pressure", &per_point))
        .write(&path)
        .unwrap_err();
    assert!(
        matches!(
            e,
            WriteError::FieldLength {
                location: "cell",
                len: 30,
                expected: 40,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(listing(&dir).is_empty(), "nothing written");
}

#[test]
fn vtu_refuses_non_finite_values_naming_field_and_index_in_every_format() {
    let dir = scratch_dir("vtu_non_finite");
    let path = dir.join("f.vtu");
    std::fs::write(&path, b"previous frame").unwrap();
    for format in FORMATS {
        let mut s = sample(4);
        s.v[7].z = f64::NAN;
        let e = frame(&s).format(format).write(&path).unwrap_err();
        match &e {
            WriteError::NonFinite {
                field,
                index,
                value,
                ..
            } => {
                assert_eq!((field.as_str(), *index), ("velocity", 7));
                assert!(value[2].is_nan());
            }
            other => panic!("expected NonFinite, got {other:?}"),
        }
        let msg = e.to_string();
        assert!(msg.contains("velocity") && msg.contains("point 7"), "{msg}");
        let mut s = sample(4);
        s.area[11] = f64::INFINITY;
        let e = frame(&s).format(format).write(&path).unwrap_err();
        assert!(
            matches!(&e, WriteError::NonFinite { field, index: 11, location: "cell", .. } if field == "area")
        );
        let mut s = sample(4);
        s.x[0].x = f64::NEG_INFINITY;
        let e = frame(&s).format(format).write(&path).unwrap_err();
        assert!(matches!(&e, WriteError::NonFinite { field, index: 0, .. } if field == "Points"));
        assert_eq!(
            std::fs::read(&path).unwrap(),
            b"previous frame",
            "{format:?}: the old file survives"
        );
    }
    assert_eq!(listing(&dir), ["f.vtu"], "no temporary file left behind");
}

#[test]
fn vtu_rejects_unusable_field_names_and_bad_triangles() {
    let s = sample(5);
    for (name, fragment) in [
        ("", "empty"),
        ("a<b", "<"),
        ("say \"hi\"", "<"),
        ("tab\there", "control"),
        ("velocity", "another field"),
    ] {
        let e = frame(&s)
            .point_field(Field::vector(name, &s.v))
            .validate()
            .unwrap_err();
        assert!(matches!(e, WriteError::FieldName { .. }), "{name:?}: {e:?}");
        assert!(e.to_string().contains(fragment), "{name:?}: {e}");
    }
    // The same name at two locations is fine (VTK keeps them apart).
    frame(&s)
        .point_field(Field::scalar("area", &vec![0.0; 30]))
        .validate()
        .unwrap();
    let bad = [[0u32, 1, 30]];
    let e = VtuFrame::new(&s.x, &bad).validate().unwrap_err();
    assert!(
        matches!(
            e,
            WriteError::TriangleIndex {
                triangle: 0,
                index: 30,
                points: 30
            }
        ),
        "{e:?}"
    );
}

// ---------------------------------------------------------------------------------------------------
// PVD.

/// `(timestep, file)` of every DataSet in a PVD file.
fn pvd_entries(path: &Path) -> Vec<(f64, String)> {
    let xml = std::fs::read_to_string(path).unwrap();
    assert_eq!(tag(&xml, "VTKFile")["type"], "Collection");
    xml.match_indices("<DataSet ")
        .map(|(at, _)| {
            let end = at + xml[at..].find("/>").unwrap();
            let a = attributes(&xml[at..end]);
            (a["timestep"].parse().unwrap(), a["file"].clone())
        })
        .collect()
}

#[test]
fn pvd_lists_exactly_the_finished_frames_in_order_with_relative_paths() {
    let dir = scratch_dir("pvd_series");
    let s = sample(6);
    let mut index = PvdIndex::new(dir.join("run.pvd"));
    let dt = 1.0 / 3.0;
    for k in 0..4 {
        let file = format!("frames/frame_{k:04}.vtu");
        index.write_frame(k as f64 * dt, &file, &frame(&s)).unwrap();
        let on_disk = pvd_entries(&dir.join("run.pvd"));
        assert_eq!(
            on_disk.len(),
            k + 1,
            "the index is rewritten after every frame"
        );
        for (j, (t, f)) in on_disk.iter().enumerate() {
            assert_eq!(t.to_bits(), (j as f64 * dt).to_bits(), "time of frame {j}");
            assert_eq!(f, &format!("frames/frame_{j:04}.vtu"));
            assert!(dir.join(f).is_file(), "{f} exists relative to the index");
        }
    }
    assert_eq!(index.frames().len(), 4);
    assert_eq!(listing(&dir), ["frames", "run.pvd"]);
    assert_eq!(listing(&dir.join("frames")).len(), 4);
}

#[test]
fn pvd_rejects_bad_times_and_leaves_the_index_unchanged() {
    let dir = scratch_dir("pvd_times");
    let s = sample(7);
    let mut index = PvdIndex::new(dir.join("run.pvd"));
    index.write_frame(0.5, "a.vtu", &frame(&s)).unwrap();
    for t in [0.5, 0.25, f64::NAN, f64::INFINITY] {
        let e = index.write_frame(t, "b.vtu", &frame(&s)).unwrap_err();
        assert!(
            matches!(
                e,
                WriteError::PvdTime {
                    previous: Some(0.5),
                    ..
                }
            ),
            "{t}: {e:?}"
        );
        assert!(e.to_string().contains("run.pvd"), "{e}");
    }
    assert!(
        !dir.join("b.vtu").exists(),
        "a rejected frame is not written"
    );
    assert_eq!(index.frames().len(), 1);
    assert_eq!(pvd_entries(&dir.join("run.pvd")).len(), 1);
}

#[test]
fn pvd_rejects_absolute_missing_or_xml_unsafe_frame_paths() {
    let dir = scratch_dir("pvd_paths");
    let s = sample(8);
    frame(&s).write(dir.join("exists.vtu")).unwrap();
    let mut index = PvdIndex::new(dir.join("run.pvd"));
    let absolute = dir.join("exists.vtu").to_string_lossy().into_owned();
    for (file, fragment) in [
        ("", "empty"),
        (absolute.as_str(), "absolute"),
        ("missing.vtu", "does not exist"),
        ("a\"b.vtu", "contains"),
        ("a&b.vtu", "contains"),
    ] {
        let e = index.push(1.0, file).unwrap_err();
        assert!(matches!(e, WriteError::PvdFile { .. }), "{file:?}: {e:?}");
        assert!(e.to_string().contains(fragment), "{file:?}: {e}");
    }
    assert!(
        !dir.join("run.pvd").exists(),
        "nothing listed, nothing written"
    );
    index.push(1.0, "exists.vtu").unwrap();
    assert_eq!(
        pvd_entries(&dir.join("run.pvd")),
        [(1.0, "exists.vtu".to_string())]
    );
}
