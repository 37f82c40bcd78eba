//! OBJ reading and writing: vertex order, indices, groups, polygons, UV, every error class, round trip,
//! and no panic on arbitrary bytes.

mod common;

use common::{listing, scratch_dir};
use drape_mesh::io::{MissingUv, ObjError, ObjMesh, WriteError, parse_obj, read_obj, write_obj};
use drape_mesh::{Grid, MeshError, Sphere, TriMesh};
use nalgebra::{Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn parse(text: &str) -> Result<ObjMesh, ObjError> {
    parse_obj(text.as_bytes(), "test.obj")
}

fn ok(text: &str) -> ObjMesh {
    parse(text).unwrap_or_else(|e| panic!("expected a mesh, got: {e}"))
}

fn err(text: &str) -> ObjError {
    match parse(text) {
        Ok(m) => panic!(
            "expected an error, got a mesh with {} triangles",
            m.mesh.num_triangles()
        ),
        Err(e) => e,
    }
}

const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

// ---------------------------------------------------------------------------------------------------
// What is read.

#[test]
fn vertex_order_is_kept_as_in_the_file() {
    // Faces use the vertices in the order 4, 3, 1, 2: tobj would renumber them, drape must not.
    let m = ok("v 0 0 0\nv 2 0 0\nv 2 2 0\nv 0 2 0\nf 4 1 3\nf 3 1 2\n");
    let expected = [
        [0.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [2.0, 2.0, 0.0],
        [0.0, 2.0, 0.0],
    ];
    for (k, e) in expected.iter().enumerate() {
        assert_eq!(m.mesh.positions()[k], Vector3::from(*e), "vertex {k}");
    }
    assert_eq!(m.mesh.triangles(), &[[3, 0, 2], [2, 0, 1]]);
    assert_eq!(m.vertex_lines, [1, 2, 3, 4]);
    assert_eq!(m.triangle_lines, [5, 6]);
}

#[test]
fn faces_may_refer_to_vertices_defined_further_down() {
    let m = ok("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
    assert_eq!(m.mesh.triangles(), &[[0, 1, 2]]);
    assert_eq!(m.triangle_lines, [1]);
}

#[test]
fn negative_indices_count_back_from_the_last_vertex_defined_so_far() {
    // At line 4, -3 -2 -1 are vertices 1 2 3; at line 6 (after a fourth vertex) -4 -2 -1 are 1 3 4.
    let m = ok("v 0 0 0\nv 1 0 0\nv 1 1 0\nf -3 -2 -1\nv 0 1 0\nf -4 -2 -1\n");
    assert_eq!(m.mesh.triangles(), &[[0, 1, 2], [0, 2, 3]]);
    let m = ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf -3/-3 -2/-2 -1/-1\n");
    assert_eq!(m.mesh.uv().unwrap()[2], Vector2::new(0.0, 1.0));
}

#[test]
fn groups_and_objects_share_one_global_vertex_list() {
    let m = ok(&format!(
        "{SQUARE}o first\ng left\nf 1 2 3\no second\ng right\ns off\nf 1 3 4\n"
    ));
    assert_eq!(
        m.mesh.num_vertices(),
        4,
        "shared vertices are not duplicated"
    );
    assert_eq!(m.mesh.num_triangles(), 2);
    assert_eq!(m.mesh.hinges().len(), 1, "the groups are welded along 1-3");
}

#[test]
fn polygons_are_fan_triangulated_from_their_first_corner() {
    let m = ok("v 0 0 0\nv 2 0 0\nv 3 1 0\nv 1 3 0\nv -1 1 0\nf 1 2 3 4 5\n");
    assert_eq!(m.mesh.triangles(), &[[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
    assert_eq!(m.triangle_lines, [6, 6, 6]);
}

#[test]
fn uv_is_read_when_every_corner_has_one() {
    let m = ok(&format!(
        "{SQUARE}vt 0 0\nvt 0.5 0\nvt 0.5 0.5\nvt 0 0.5\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\nf 1/1 3/3 4/4\n"
    ));
    let uv = m.mesh.uv().expect("complete vt");
    assert_eq!(uv[1], Vector2::new(0.5, 0.0));
    assert_eq!(uv[3], Vector2::new(0.0, 0.5));
}

#[test]
fn uv_is_dropped_when_some_faces_have_none_and_the_faces_are_named() {
    let m = ok(&format!(
        "{SQUARE}vt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\nf 1 3 4\n"
    ));
    assert!(!m.mesh.has_uv());
    assert_eq!(
        m.missing_uv,
        Some(MissingUv {
            faces: 1,
            faces_with_uv: 1,
            first_line: 9
        })
    );
    let m = ok(&format!(
        "{SQUARE}vn 0 0 1\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n"
    ));
    assert!(!m.mesh.has_uv());
    assert_eq!(m.missing_uv, None, "no face has vt: nothing is missing");
}

#[test]
fn a_face_with_vt_on_some_corners_only_is_an_error_naming_the_line_and_corner() {
    let e = err(&format!(
        "{SQUARE}vt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\nf 1/1 3 4/3\n"
    ));
    match &e {
        ObjError::PartialFaceUv {
            line,
            with_uv,
            corners,
            first_without,
            ..
        } => assert_eq!((*line, *with_uv, *corners, *first_without), (9, 2, 3, 2)),
        other => panic!("expected PartialFaceUv, got {other:?}"),
    }
    let text = e.to_string();
    assert!(text.starts_with("test.obj:9:"), "{text}");
    assert!(
        text.contains("give every corner of the face a vt index"),
        "{text}"
    );
}

#[test]
fn a_vt_index_out_of_range_is_an_error_naming_the_line() {
    let e = err(&format!(
        "{SQUARE}vt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/4\nf 1/1 3/3 4/2\n"
    ));
    assert!(
        matches!(
            e,
            ObjError::IndexOutOfRange {
                line: 8,
                kind: "vt",
                index: 4,
                count: 3,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("`vt` index 4 refers to no `vt` statement"),
        "{e}"
    );
}

#[test]
fn a_uv_seam_loads_with_one_vertex_and_a_uv_per_corner() {
    // Vertex 1 (v number 1) has UV (0, 0) in the first face and (9, 9) in the second: a seam.
    let m = ok(&format!(
        "{SQUARE}vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 9 9\nf 1/1 2/2 3/3\nf 1/5 3/3 4/4\n"
    ));
    let mesh = &m.mesh;
    assert_eq!(mesh.num_vertices(), 4, "a seam does not split the vertex");
    assert!(mesh.has_uv() && mesh.has_uv_seams());
    assert!(mesh.uv().is_none(), "no per-vertex UV on a seamed mesh");
    let v2 = |x: f64, y: f64| Vector2::new(x, y);
    assert_eq!(
        mesh.triangle_uv(0),
        Some([v2(0., 0.), v2(1., 0.), v2(1., 1.)])
    );
    assert_eq!(
        mesh.triangle_uv(1),
        Some([v2(9., 9.), v2(1., 1.), v2(0., 1.)])
    );
    assert_eq!(mesh.triangle_uv_ids(1), Some([4, 2, 3]));
    // the two triangles stay connected in 3D: they share the edge (0, 2)
    assert_eq!(mesh.edges().len(), 5);
}

#[test]
fn a_degenerate_uv_triangle_does_not_refuse_the_mesh() {
    // collinear UVs on the first face: only an energy that takes its rest shape from UV refuses it
    let m = ok(&format!(
        "{SQUARE}vt 0 0\nvt 1 0\nvt 2 0\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"
    ));
    assert!(m.mesh.has_uv());
    let uv = m.mesh.triangle_uv(0).unwrap();
    assert!(drape_mesh::uv_triangle_degeneracy(&uv).is_some());
    assert!(drape_mesh::uv_triangle_degeneracy(&m.mesh.triangle_uv(1).unwrap()).is_none());
}

#[test]
fn repeated_vt_entries_with_equal_values_are_not_a_seam() {
    let m = ok(&format!(
        "{SQUARE}vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0 0\nf 1/1 2/2 3/3\nf 1/5 3/3 4/4\n"
    ));
    assert_eq!(m.mesh.uv().unwrap()[0], Vector2::new(0.0, 0.0));
}

#[test]
fn comments_blank_lines_crlf_and_ignored_statements_are_accepted() {
    let text = "# exported by hand\r\nmtllib cloth.mtl\r\n\r\n   \r\nv 0 0 0 # origin\r\nv 1 0 0\r\n\
                v 0 1 0\r\nusemtl cotton\r\ns 1\r\n\tf 1 2 3\t\r\n# the end";
    let m = ok(text);
    assert_eq!(m.mesh.num_vertices(), 3);
    assert_eq!(m.mesh.positions()[1], Vector3::new(1.0, 0.0, 0.0));
    assert_eq!(m.triangle_lines, [10]);
}

#[test]
fn numbers_in_every_float_syntax_are_read_exactly() {
    let m = ok("v 1e0 -2.5E-3 +.5\nv 1.0000000000000002 0 0\nv 0 7. 1e-310\nf 1 2 3\n");
    let p = m.mesh.positions();
    assert_eq!(p[0], Vector3::new(1.0, -2.5e-3, 0.5));
    assert_eq!(p[1].x, 1.0 + f64::EPSILON);
    assert_eq!(p[2].z, 1e-310, "subnormals survive");
}

// ---------------------------------------------------------------------------------------------------
// Every error class, with its line.

fn assert_line(e: &ObjError, line: usize) {
    let prefix = format!("test.obj:{line}:");
    assert!(
        e.to_string().starts_with(&prefix),
        "expected the message to start with {prefix}: {e}"
    );
}

#[test]
fn malformed_numbers_name_the_line_and_token() {
    for (text, line, token) in [
        ("v 0 0 0\nv 1 0 0\nv 0 x 0\nf 1 2 3\n", 3, "x"),
        ("v 0 0 0\nv 1,5 0 0\n", 2, "1,5"),
        ("vt 0 zero\n", 1, "zero"),
        ("vn 0 0 1.0.0\n", 1, "1.0.0"),
    ] {
        let e = err(text);
        match &e {
            ObjError::Number {
                line: l, token: t, ..
            } => assert_eq!((*l, t.as_str()), (line, token)),
            other => panic!("{text:?}: expected Number, got {other:?}"),
        }
        assert_line(&e, line);
    }
}

#[test]
fn nan_and_infinity_are_rejected_with_the_line() {
    for (text, line) in [
        ("v 0 0 0\nv nan 1 0\n", 2),
        ("v inf 0 0\n", 1),
        ("v 0 -Infinity 0\n", 1),
        ("v 0 0 1e400\n", 1),
        ("v 0 0 0\nvt NaN 0\n", 2),
    ] {
        let e = err(text);
        assert!(
            matches!(e, ObjError::NonFinite { line: l, .. } if l == line),
            "{text:?}: {e:?}"
        );
        assert_line(&e, line);
    }
}

#[test]
fn wrong_arity_is_rejected_with_the_line() {
    for (text, line, keyword, found) in [
        ("v 0 0\n", 1, "v", 2),
        ("v 0 0 0 1\n", 1, "v", 4),
        ("v 0 0 0\nvt 0\n", 2, "vt", 1),
        ("vt 0 0 0 0\n", 1, "vt", 4),
        ("vn 0 1\n", 1, "vn", 2),
        ("v 0 0 0\nv 1 0 0\nf 1 2\n", 3, "f", 2),
        ("f\n", 1, "f", 0),
    ] {
        let e = err(text);
        match &e {
            ObjError::Arity {
                line: l,
                keyword: k,
                found: n,
                ..
            } => assert_eq!((*l, *k, *n), (line, keyword, found), "{text:?}"),
            other => panic!("{text:?}: expected Arity, got {other:?}"),
        }
        assert_line(&e, line);
    }
}

#[test]
fn malformed_face_corners_are_rejected_with_the_line() {
    for token in [
        "1/2/3/4",
        "a",
        "1/",
        "1/1/",
        "/1",
        "1.5",
        "",
        "99999999999999999999",
    ] {
        let text = format!("{SQUARE}vt 0 0\nvn 0 0 1\nf 1 2 {token}/\n");
        let text = if token.is_empty() {
            format!("{SQUARE}f 1 2 //\n")
        } else {
            text.replace(&format!("{token}/\n"), &format!("{token}\n"))
        };
        let e = err(&text);
        assert!(
            matches!(
                e,
                ObjError::Corner { line: 7, .. } | ObjError::Corner { line: 5, .. }
            ),
            "{token:?}: {e:?}"
        );
    }
}

#[test]
fn index_zero_is_rejected_with_the_line() {
    for text in [
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/0 2/1 3/1\n",
    ] {
        let e = err(text);
        assert!(matches!(e, ObjError::ZeroIndex { .. }), "{e:?}");
        assert_line(&e, text.lines().count());
    }
}

#[test]
fn out_of_range_indices_are_rejected_with_the_line() {
    let cases: [(&str, usize, &str, i64, usize); 5] = [
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", 4, "v", 7, 3),
        ("v 0 0 0\nv 1 0 0\nf -3 -2 -1\nv 0 1 0\n", 3, "v", -3, 2),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/2\n",
            5,
            "vt",
            2,
            1,
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//3 3//1\n",
            5,
            "vn",
            3,
            1,
        ),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/-1 2 3\n", 4, "vt", -1, 0),
    ];
    for (text, line, kind, index, count) in cases {
        let e = err(text);
        match &e {
            ObjError::IndexOutOfRange {
                line: l,
                kind: k,
                index: i,
                count: c,
                ..
            } => assert_eq!((*l, *k, *i, *c), (line, kind, index, count), "{text:?}"),
            other => panic!("{text:?}: expected IndexOutOfRange, got {other:?}"),
        }
        assert_line(&e, line);
    }
}

#[test]
fn unsupported_statements_are_rejected_not_skipped() {
    for (text, keyword) in [
        ("v 0 0 0\nv 1 0 0\nl 1 2\n", "l"),
        ("p 1\n", "p"),
        ("vp 0.5\n", "vp"),
        ("v 0 0 0 \\\n", "\\"),
    ] {
        let e = err(text);
        match &e {
            ObjError::Unsupported {
                keyword: k, line, ..
            } => {
                assert_eq!(k, keyword);
                assert_eq!(*line, text.lines().count());
            }
            // A continuation backslash is caught as a bad number on the v line.
            ObjError::Number { token, .. } if keyword == "\\" => assert_eq!(token, "\\"),
            other => panic!("{text:?}: expected Unsupported, got {other:?}"),
        }
    }
}

#[test]
fn mesh_validation_errors_are_wrapped_with_file_and_lines() {
    // An unused vertex (line 4) is rejected: dropping it would shift every later vertex number.
    let e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nf 1 2 3\n");
    match &e {
        ObjError::Mesh { source, .. } => {
            assert!(matches!(
                source,
                MeshError::UnreferencedVertices { first: 3, count: 1 }
            ))
        }
        other => panic!("expected Mesh, got {other:?}"),
    }
    let msg = e.to_string();
    assert!(msg.starts_with("test.obj: "), "{msg}");
    assert!(msg.contains("OBJ v number 4 on line 4"), "{msg}");

    // Two faces traversing 1 -> 2 in the same direction (lines 5 and 6).
    let e = err(&format!("{SQUARE}f 1 2 3\nf 1 2 4\n"));
    let msg = e.to_string();
    assert!(matches!(
        e,
        ObjError::Mesh {
            source: MeshError::InconsistentOrientation { .. },
            ..
        }
    ));
    assert!(
        msg.contains("face on line 5") && msg.contains("face on line 6"),
        "{msg}"
    );

    // A degenerate (collinear) triangle.
    let e = err("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    assert!(matches!(
        e,
        ObjError::Mesh {
            source: MeshError::DegenerateTriangle { .. },
            ..
        }
    ));
    assert!(e.to_string().contains("face on line 4"));

    // A polygon that repeats a corner.
    let e = err(&format!("{SQUARE}f 1 2 2 3\n"));
    assert!(matches!(
        e,
        ObjError::Mesh {
            source: MeshError::RepeatedVertex { .. },
            ..
        }
    ));

    // Nothing at all.
    let e = err("# only a comment\n");
    assert!(matches!(
        e,
        ObjError::Mesh {
            source: MeshError::Empty { .. },
            ..
        }
    ));
}

#[test]
fn an_unreadable_file_is_an_error_naming_it() {
    let dir = scratch_dir("obj_missing");
    let path = dir.join("absent.obj");
    let e = read_obj(&path).unwrap_err();
    assert!(matches!(e, ObjError::Read { .. }));
    assert!(e.to_string().contains("absent.obj"), "{e}");
}

// ---------------------------------------------------------------------------------------------------
// Writing, and the round trip.

/// A perturbation of every coordinate with values across many binades, so that any lossy formatting
/// would show.
fn perturbed(mesh: &TriMesh, rng: &mut ChaCha8Rng) -> Vec<Vector3<f64>> {
    mesh.positions()
        .iter()
        .map(|p| {
            p + Vector3::from_fn(|_, _| {
                let scale = 10f64.powi(rng.random_range(-12..=3));
                scale * rng.random_range(-1.0..1.0)
            })
        })
        .collect()
}

fn assert_bitwise_equal(what: &str, a: &[Vector3<f64>], b: &[Vector3<f64>]) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (p, q)) in a.iter().zip(b).enumerate() {
        for c in 0..3 {
            assert_eq!(
                p[c].to_bits(),
                q[c].to_bits(),
                "{what}: vertex {k} component {c}"
            );
        }
    }
}

#[test]
fn write_then_read_gives_identical_positions_triangles_and_uv() {
    let dir = scratch_dir("obj_round_trip");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let grid = Grid::new([7, 5], [1.3, 0.9]).build().unwrap();
    let sphere = Sphere::new(0.25, 2).build().unwrap();
    let seamed = seamed_strip();
    for (name, mesh) in [
        ("grid.obj", &grid),
        ("sphere.obj", &sphere),
        ("seamed.obj", &seamed),
    ] {
        let x = perturbed(mesh, &mut rng);
        let path = dir.join(name);
        write_obj(&path, mesh, &x).unwrap();
        let back = read_obj(&path).unwrap();
        assert_bitwise_equal(name, &x, back.mesh.positions());
        assert_eq!(back.mesh.triangles(), mesh.triangles(), "{name}");
        assert_eq!(
            back.mesh.has_uv(),
            mesh.has_uv(),
            "{name}: UV presence changed"
        );
        assert_eq!(
            back.mesh.has_uv_seams(),
            mesh.has_uv_seams(),
            "{name}: seams changed"
        );
        assert_eq!(back.mesh.uv().is_some(), mesh.uv().is_some(), "{name}");
        for t in 0..mesh.num_triangles() {
            let bits = |m: &TriMesh| {
                m.triangle_uv(t)
                    .map(|c| c.map(|p| [p.x.to_bits(), p.y.to_bits()]))
            };
            assert_eq!(bits(&back.mesh), bits(mesh), "{name}: UV of triangle {t}");
        }
    }
}

/// Two triangles sharing the edge (1, 2), each with its own UV chart: vertices 1 and 2 are seam vertices.
fn seamed_strip() -> TriMesh {
    let p = vec![
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(1.0, 1.0, 0.3),
    ];
    let uv = vec![
        Vector2::new(0.0, 0.0),
        Vector2::new(1.0, 0.0),
        Vector2::new(0.0, 1.0),
        Vector2::new(3.0, 0.0),
        Vector2::new(2.0, 1.0),
        Vector2::new(3.0, 1.0),
        Vector2::new(1.0, 0.0), // an equal duplicate: the writer writes it once
    ];
    TriMesh::with_corner_uv(
        p,
        vec![[0, 1, 2], [1, 3, 2]],
        uv,
        vec![[0, 6, 2], [3, 5, 4]],
    )
    .unwrap()
}

#[test]
fn a_seamed_mesh_is_written_with_per_corner_vt_indices_each_distinct_uv_once() {
    let dir = scratch_dir("obj_seam_write");
    let mesh = seamed_strip();
    let path = dir.join("seam.obj");
    write_obj(&path, &mesh, mesh.positions()).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let vt: Vec<&str> = text.lines().filter(|l| l.starts_with("vt ")).collect();
    let f: Vec<&str> = text.lines().filter(|l| l.starts_with("f ")).collect();
    assert_eq!(vt.len(), 6, "the duplicate (1, 0) is written once:\n{text}");
    assert_eq!(f, ["f 1/1 2/2 3/3", "f 2/4 4/5 3/6"], "{text}");
}

#[test]
fn extreme_but_finite_values_round_trip_too() {
    let dir = scratch_dir("obj_round_trip_extreme");
    let tri = TriMesh::new(
        vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let x = vec![
        Vector3::new(f64::MIN_POSITIVE, -0.0, 5e-324),
        Vector3::new(f64::MAX, 1.0 / 3.0, -f64::MAX),
        Vector3::new(0.1, 0.2, 0.30000000000000004),
    ];
    let path = dir.join("extreme.obj");
    write_obj(&path, &tri, &x).unwrap();
    let text = std::fs::read(&path).unwrap();
    // Read through the parser (validation would reject this shape's overflowing area, not its numbers).
    let lines: Vec<&[u8]> = text
        .split(|&b| b == b'\n')
        .filter(|l| l.starts_with(b"v "))
        .collect();
    assert_eq!(lines.len(), 3);
    for (k, l) in lines.iter().enumerate() {
        let s = std::str::from_utf8(l).unwrap();
        let parsed: Vec<f64> = s[2..].split(' ').map(|t| t.parse().unwrap()).collect();
        for c in 0..3 {
            assert_eq!(parsed[c].to_bits(), x[k][c].to_bits(), "{s}");
        }
    }
}

#[test]
fn write_refuses_wrong_length_and_non_finite_positions_without_touching_disk() {
    let dir = scratch_dir("obj_write_refuses");
    let mesh = Grid::new([2, 2], [1.0, 1.0]).build().unwrap();
    let path = dir.join("out.obj");
    let short = &mesh.positions()[..5];
    let e = write_obj(&path, &mesh, short).unwrap_err();
    assert!(
        matches!(
            e,
            WriteError::FieldLength {
                len: 5,
                expected: 9,
                ..
            }
        ),
        "{e:?}"
    );
    let mut x = mesh.positions().to_vec();
    x[4].y = f64::NAN;
    let e = write_obj(&path, &mesh, &x).unwrap_err();
    assert!(matches!(e, WriteError::NonFinite { index: 4, .. }), "{e:?}");
    assert!(e.to_string().contains("positions"), "{e}");
    assert!(listing(&dir).is_empty());
}

// ---------------------------------------------------------------------------------------------------
// Never panic.

/// A valid OBJ file written by drape (in the caller's own scratch directory), plus a second object.
fn valid_sample(test: &str) -> Vec<u8> {
    let mesh = Grid::new([3, 2], [1.0, 0.5]).build().unwrap();
    let dir = scratch_dir(test);
    let path = dir.join("sample.obj");
    write_obj(&path, &mesh, mesh.positions()).unwrap();
    let mut text = std::fs::read(&path).unwrap();
    // A second object: a quad over its own four vertices, with relative indices and a normal.
    text.extend_from_slice(
        b"o extra\nv 5 0 0\nv 6 0 0\nv 6 1 0\nv 5 1 0\nvt 5 0\nvt 6 0\nvt 6 1\nvt 5 1\nvn 0 0 1\n\
          f -4/-4/1 -3/-3/1 -2/-2/1 -1/-1/1\n",
    );
    text
}

/// Parses and, on error, formats the message (which must name the file): both must not panic.
fn parse_any(bytes: &[u8]) -> bool {
    match parse_obj(bytes, "fuzz.obj") {
        Ok(m) => {
            assert_eq!(m.triangle_lines.len(), m.mesh.num_triangles());
            assert_eq!(m.vertex_lines.len(), m.mesh.num_vertices());
            true
        }
        Err(e) => {
            assert!(e.to_string().contains("fuzz.obj"), "{e}");
            false
        }
    }
}

#[test]
fn no_panic_on_any_truncation_of_a_valid_file() {
    let text = valid_sample("obj_fuzz_truncation");
    let mut accepted = 0;
    for end in 0..=text.len() {
        if parse_any(&text[..end]) {
            accepted += 1;
        }
    }
    // The whole file parses, and so do the prefixes that end between the grid's last face and the
    // extra object's first vertex (with or without the final newline, with or without `o extra`).
    assert!(parse_any(&text));
    let grid_end = text.windows(7).position(|w| w == b"o extra").unwrap();
    for end in [grid_end - 1, grid_end, grid_end + 8] {
        assert!(parse_any(&text[..end]), "prefix of {end} bytes");
    }
    assert!(accepted >= 4, "{accepted} prefixes accepted");
}

#[test]
fn no_panic_on_random_bytes_or_random_mutations() {
    let mut rng = ChaCha8Rng::seed_from_u64(20240611);
    let sample = valid_sample("obj_fuzz_mutation");
    let alphabet: &[u8] = b"vtnfogs 0123456789-+.eE/#\n\r\tnaif\\x\xff\xc3";
    let tokens: [&[u8]; 12] = [
        b"v ",
        b"vt ",
        b"vn ",
        b"f ",
        b"-1",
        b"0",
        b"1e400",
        b"nan",
        b"/",
        b"//",
        b"\n",
        b"99999999999999999999",
    ];
    for case in 0..3000 {
        let bytes: Vec<u8> = match case % 3 {
            // Uniform random bytes.
            0 => (0..rng.random_range(0..200))
                .map(|_| rng.random())
                .collect(),
            // Random OBJ-ish characters and tokens.
            1 => {
                let mut b = Vec::new();
                for _ in 0..rng.random_range(0..80) {
                    if rng.random_bool(0.5) {
                        b.push(alphabet[rng.random_range(0..alphabet.len())]);
                    } else {
                        b.extend_from_slice(tokens[rng.random_range(0..tokens.len())]);
                    }
                }
                b
            }
            // A valid file with a few bytes replaced, inserted or deleted.
            _ => {
                let mut b = sample.clone();
                for _ in 0..rng.random_range(1..6) {
                    let at = rng.random_range(0..b.len());
                    match rng.random_range(0..3) {
                        0 => b[at] = alphabet[rng.random_range(0..alphabet.len())],
                        1 => b.insert(at, rng.random()),
                        _ => {
                            b.remove(at);
                        }
                    }
                }
                b
            }
        };
        parse_any(&bytes);
    }
    assert!(parse_any(&sample), "the unmutated sample parses");
}
