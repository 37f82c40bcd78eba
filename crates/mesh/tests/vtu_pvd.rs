//! VTU frames and PVD series, read back with a tiny test-only XML reader: counts, exact values,
//! validation errors naming the field, PVD listing exactly the finished frames.

mod common;

use std::collections::HashMap;
use std::path::Path;

use common::{listing, scratch_dir};
use drape_mesh::io::{Field, PvdIndex, VtuFrame, WriteError};
use drape_mesh::{Grid, TriMesh};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

// ---------------------------------------------------------------------------------------------------
// A minimal reader for the XML we write: tags, attributes and DataArray contents.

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

#[derive(Debug)]
struct Array {
    section: String,
    attrs: HashMap<String, String>,
    tokens: Vec<String>,
}

/// Every DataArray with the section (Points, Cells, PointData, CellData) it sits in.
fn data_arrays(xml: &str) -> Vec<Array> {
    let mut out = Vec::new();
    let mut pos = 0;
    while let Some(off) = xml[pos..].find("<DataArray ") {
        let start = pos + off;
        let head_end = start + xml[start..].find('>').unwrap();
        let body_end = head_end + xml[head_end..].find("</DataArray>").unwrap();
        let before = &xml[..start];
        let section = ["Points", "Cells", "PointData", "CellData"]
            .iter()
            .filter_map(|s| before.rfind(&format!("<{s}>")).map(|at| (at, *s)))
            .max()
            .unwrap()
            .1
            .to_string();
        out.push(Array {
            section,
            attrs: attributes(&xml[start..head_end]),
            tokens: xml[head_end + 1..body_end]
                .split_ascii_whitespace()
                .map(String::from)
                .collect(),
        });
        pos = body_end;
    }
    out
}

fn find<'a>(arrays: &'a [Array], section: &str, name: &str) -> &'a Array {
    arrays
        .iter()
        .find(|a| a.section == section && a.attrs["Name"] == name)
        .unwrap_or_else(|| panic!("no {section}/{name}"))
}

fn floats(a: &Array) -> Vec<f64> {
    a.tokens.iter().map(|t| t.parse().unwrap()).collect()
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

#[test]
fn vtu_header_counts_cells_and_values_round_trip_exactly() {
    let dir = scratch_dir("vtu_round_trip");
    let s = sample(1);
    let path = dir.join("frame.vtu");
    frame(&s).write(&path).unwrap();
    let xml = std::fs::read_to_string(&path).unwrap();

    let file = tag(&xml, "VTKFile");
    assert_eq!(file["type"], "UnstructuredGrid");
    assert_eq!(file["version"], "1.0");
    assert_eq!(file["byte_order"], "LittleEndian");
    assert_eq!(file["header_type"], "UInt64");
    let piece = tag(&xml, "Piece");
    let (n, m) = (s.mesh.num_vertices(), s.mesh.num_triangles());
    assert_eq!(piece["NumberOfPoints"], n.to_string());
    assert_eq!(piece["NumberOfCells"], m.to_string());

    let arrays = data_arrays(&xml);
    assert_eq!(
        arrays.len(),
        1 + 3 + 3 + 2,
        "points, 3 cell arrays, 5 fields"
    );
    for a in &arrays {
        assert_eq!(a.attrs["format"], "ascii");
    }
    let points = find(&arrays, "Points", "Points");
    assert_eq!(points.attrs["NumberOfComponents"], "3");
    assert_eq!(points.attrs["type"], "Float64");
    assert_bits("points", &floats(points), flat(&s.x));

    let conn = find(&arrays, "Cells", "connectivity");
    let ids: Vec<u32> = conn.tokens.iter().map(|t| t.parse().unwrap()).collect();
    assert_eq!(
        ids,
        s.mesh
            .triangles()
            .iter()
            .flatten()
            .copied()
            .collect::<Vec<_>>()
    );
    let offsets = find(&arrays, "Cells", "offsets");
    let offsets: Vec<usize> = offsets.tokens.iter().map(|t| t.parse().unwrap()).collect();
    assert_eq!(offsets, (1..=m).map(|t| 3 * t).collect::<Vec<_>>());
    let types = find(&arrays, "Cells", "types");
    assert_eq!(types.attrs["type"], "UInt8");
    assert!(types.tokens.len() == m && types.tokens.iter().all(|t| t == "5"));

    for (name, values) in [("displacement", &s.u), ("velocity", &s.v), ("force", &s.f)] {
        let a = find(&arrays, "PointData", name);
        assert_eq!(a.attrs["NumberOfComponents"], "3");
        assert_bits(name, &floats(a), flat(values));
    }
    let area = find(&arrays, "CellData", "area");
    assert!(
        !area.attrs.contains_key("NumberOfComponents"),
        "scalars default to 1"
    );
    assert_bits("area", &floats(area), s.area.iter().copied());
    assert_bits(
        "normal",
        &floats(find(&arrays, "CellData", "normal")),
        flat(&s.normal),
    );
    assert_eq!(listing(&dir), ["frame.vtu"]);
}

#[test]
fn vtu_without_fields_has_no_data_sections() {
    let dir = scratch_dir("vtu_bare");
    let s = sample(2);
    VtuFrame::from_mesh(&s.mesh, &s.x)
        .write(dir.join("bare.vtu"))
        .unwrap();
    let xml = std::fs::read_to_string(dir.join("bare.vtu")).unwrap();
    assert!(!xml.contains("<PointData") && !xml.contains("<CellData"));
    assert_eq!(data_arrays(&xml).len(), 4);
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
fn vtu_refuses_non_finite_values_naming_field_and_index() {
    let dir = scratch_dir("vtu_non_finite");
    let path = dir.join("f.vtu");
    std::fs::write(&path, b"previous frame").unwrap();
    let mut s = sample(4);
    s.v[7].z = f64::NAN;
    let e = frame(&s).write(&path).unwrap_err();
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
    let e = frame(&s).write(&path).unwrap_err();
    assert!(
        matches!(&e, WriteError::NonFinite { field, index: 11, location: "cell", .. } if field == "area")
    );
    let mut s = sample(4);
    s.x[0].x = f64::NEG_INFINITY;
    let e = frame(&s).write(&path).unwrap_err();
    assert!(matches!(&e, WriteError::NonFinite { field, index: 0, .. } if field == "Points"));
    assert_eq!(
        std::fs::read(&path).unwrap(),
        b"previous frame",
        "the old file survives"
    );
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
