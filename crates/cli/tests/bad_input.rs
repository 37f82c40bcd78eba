//! Malformed input at the command line, one table row per class: broken OBJ meshes read through a scene
//! (`[mesh] obj = "..."`) and broken scene files, each run through `drape run`, `drape info` and `drape
//! check`. Every command must exit with 2, name the file and the place (line, or the triangle / edge /
//! vertex with its OBJ line), say how to fix it, never print a panic, and create no output directory.
//!
//! tests/errors.rs covers a missing scene, a TOML syntax error on one line, an unknown key and bad
//! usage; this file covers the rest of the bad-input classes of issue 5. Fixtures are in
//! tests/fixtures/bad/ (`obj/*.obj` are read through `obj_scene.toml`).

mod common;

use std::path::{Path, PathBuf};

use common::*;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bad")
}

/// One bad input: the fixture, what stderr must contain to name the place (`:LINE:` right after the
/// file name, or the element and its OBJ line), and what it must contain to say how to fix it.
struct Case {
    file: &'static str,
    place: &'static str,
    fix: &'static str,
}

const fn case(file: &'static str, place: &'static str, fix: &'static str) -> Case {
    Case { file, place, fix }
}

/// OBJ meshes, read through obj_scene.toml. `place` follows the OBJ file's name.
const OBJ_CASES: &[Case] = &[
    case("truncated_mid_line.obj", ":3:", "expected 3 coordinates"),
    case(
        "truncated_mid_token.obj",
        ":4:",
        "write `v`, `v/vt`, `v//vn` or `v/vt/vn`",
    ),
    case(
        "truncated_mid_face.obj",
        ":4:",
        "expected at least 3 corners",
    ),
    case("nan.obj", ":2:", "coordinates must be finite"),
    case("inf.obj", ":3:", "coordinates must be finite"),
    case("overflow_1e400.obj", ":1:", "coordinates must be finite"),
    case("huge_1e308.obj", ":1:", "rescale the mesh"),
    case("wrong_type.obj", ":2:", "write a decimal number"),
    case("index_u32_overflow.obj", ":4:", "3 are defined in the file"),
    case("index_2_pow_64.obj", ":4:", "check the index"),
    case(
        "index_negative.obj",
        ":4:",
        "3 are defined before this line",
    ),
    case("index_zero.obj", ":4:", "OBJ indices start at 1"),
    case(
        "empty.obj",
        ": the mesh is empty",
        "a cloth needs at least one triangle",
    ),
    case(
        "duplicate_faces.obj",
        "triangle 1: face on line 5",
        "remove the duplicate",
    ),
    case(
        "non_manifold.obj",
        "triangle 2: face on line 8",
        "allows at most two (non-manifold edge)",
    ),
    case(
        "inconsistent_orientation.obj",
        "triangle 1: face on line 6",
        "reverse the vertex order of one of them",
    ),
    case(
        "unreferenced_vertex.obj",
        "OBJ v number 4 on line 4",
        "remove them or add the triangles that use them",
    ),
    case(
        "degenerate.obj",
        "triangle 0: face on line 4",
        "move its vertices apart",
    ),
    case(
        "uv_partial_face.obj",
        ":9:",
        "give every corner of the face a vt index",
    ),
    case("binary_garbage.obj", ":1:1:", "export it again as text OBJ"),
    case("non_utf8.obj", ":4:8:", "export it again as text OBJ"),
];

/// Scene files. `place` follows the scene file's name.
const SCENE_CASES: &[Case] = &[
    case(
        "midedge_explicit.toml",
        ":12:",
        "use backward-euler, bdf2 or baraff-witkin",
    ),
    case("pin_components_repeated.toml", ":13:", "at most once"),
    case("force_nan.toml", ":15:", "a finite number"),
    case("truncated_mid_table.toml", ":7:", "expected `]]`"),
    case("truncated_mid_string.toml", ":14:", "expected `\"`"),
    case("truncated_mid_number.toml", ":21:", "expected digits"),
    case("truncated_mid_array.toml", ":17:", "expected `]`"),
    case(
        "truncated_before_solve.toml",
        ":1:1:",
        "add [solve] with `kind`",
    ),
    case(
        "wrong_type_string.toml",
        ":9:",
        "must be a number, found a string",
    ),
    case(
        "wrong_type_float_count.toml",
        ":22:",
        "must be an integer, found a float",
    ),
    case(
        "wrong_type_table.toml",
        ":17:",
        "must be an array of 3 numbers",
    ),
    case("nan.toml", ":5:", "allowed: a finite number"),
    case("inf.toml", ":9:", "allowed: a finite number"),
    case("overflow_1e400.toml", ":21:", "allowed: a finite number"),
    case(
        "steps_2_pow_64.toml",
        ":22:",
        "allowed: an integer below 2^63",
    ),
    case(
        "cells_u32_overflow.toml",
        ":2:",
        "allowed: two counts in 1..=100000",
    ),
    case("pin_negative.toml", ":14:", "allowed: an integer >= 0"),
    case(
        "pin_u32_overflow.toml",
        ":14:",
        "allowed: a vertex id below 2^32",
    ),
    case("pin_beyond_mesh.toml", ":14:", "allowed: vertex ids 0..15"),
    case("empty.toml", ":1:1:", "add a [mesh] table"),
    // A scene that is not UTF-8 gets the line and column of its first non-UTF-8 byte.
    case(
        "binary_garbage.toml",
        ": cannot read",
        "save the scene as UTF-8",
    ),
    case("non_utf8.toml", ": cannot read", "save the scene as UTF-8"),
];

/// Runs `run --out`, `info` and `check` on `scene` from `dir`, asserting the contract for each.
fn assert_refused(dir: &Path, scene: &Path, named: &str, c: &Case) {
    let out = dir.join("out");
    let commands: [Vec<std::ffi::OsString>; 3] = [
        vec![
            "run".into(),
            scene.into(),
            "--out".into(),
            out.clone().into(),
        ],
        vec!["info".into(), scene.into()],
        vec!["check".into(), scene.into()],
    ];
    for args in commands {
        let o = run(drape().current_dir(dir).args(&args));
        let what = format!("{} {:?}", c.file, args[0]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{what}: exit status {:?}\n{}",
            o.status,
            stderr(&o)
        );
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "{what}: {err}");
        // A place starting with `:` is the line right after the file name; otherwise an element with
        // its OBJ line, later in the message.
        let at = if c.place.starts_with(':') {
            format!("{named}{}", c.place)
        } else {
            c.place.to_string()
        };
        assert!(err.contains(named), "{what}: expected {named:?} in\n{err}");
        assert!(err.contains(&at), "{what}: expected {at:?} in\n{err}");
        assert!(
            err.contains(c.fix),
            "{what}: expected {:?} in\n{err}",
            c.fix
        );
        assert_eq!(err.lines().count(), 1, "{what}: one line of error:\n{err}");
        assert!(!out.exists(), "{what}: {} was created", out.display());
        assert!(
            !dir.join("drape-out").exists(),
            "{what}: drape-out was created"
        );
    }
}

/// The fixture folder `kind` holds exactly the files `cases` lists: no fixture without a row, no row
/// without a fixture.
fn assert_every_fixture_has_a_row(kind: &str, cases: &[Case]) {
    let mut listed: Vec<&str> = cases.iter().map(|c| c.file).collect();
    listed.sort();
    let mut files: Vec<String> = std::fs::read_dir(fixtures().join(kind))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files, listed,
        "every fixture has a row and every row a fixture"
    );
}

#[test]
fn every_malformed_obj_is_refused_with_its_line_or_element_and_a_fix() {
    let template = std::fs::read_to_string(fixtures().join("obj_scene.toml")).unwrap();
    assert!(template.contains("obj = \"mesh.obj\""));
    assert_every_fixture_has_a_row("obj", OBJ_CASES);
    for c in OBJ_CASES {
        let dir = temp_dir("bad-obj");
        let obj = fixtures().join("obj").join(c.file);
        let text = template.replace(
            "obj = \"mesh.obj\"",
            &format!("obj = \"{}\"", obj.display()),
        );
        let scene = write_scene(&dir, "scene.toml", &text);
        assert_refused(&dir, &scene, c.file, c);
        // The scene's own place (the `obj` key) is named too.
        let o = run(drape().arg("info").arg(&scene));
        assert!(stderr(&o).contains("scene.toml:2:"), "{}", stderr(&o));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn every_malformed_scene_is_refused_with_its_line_and_a_fix() {
    assert_every_fixture_has_a_row("scene", SCENE_CASES);
    for c in SCENE_CASES {
        let dir = temp_dir("bad-scene");
        let scene = fixtures().join("scene").join(c.file);
        assert_refused(&dir, &scene, c.file, c);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn a_folder_instead_of_a_file_is_refused() {
    // A folder as the scene.
    let dir = temp_dir("folder");
    let folder = dir.join("looks_like.toml");
    std::fs::create_dir(&folder).unwrap();
    let c = case(
        "looks_like.toml",
        ": cannot read",
        "it is a folder, not a file",
    );
    assert_refused(&dir, &folder, "looks_like.toml", &c);
    // A folder as the mesh.
    std::fs::create_dir(dir.join("mesh.obj")).unwrap();
    let text = std::fs::read_to_string(fixtures().join("obj_scene.toml")).unwrap();
    let scene = write_scene(&dir, "scene.toml", &text);
    let c = case("mesh.obj", ": is a directory", "not of a folder");
    assert_refused(&dir, &scene, "mesh.obj", &c);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_missing_obj_is_refused_with_the_key_and_the_path_rule() {
    let dir = temp_dir("missing-obj");
    let text = std::fs::read_to_string(fixtures().join("obj_scene.toml")).unwrap();
    let scene = write_scene(&dir, "scene.toml", &text);
    let c = case(
        "scene.toml",
        ":2:",
        "a relative path is taken from the scene file's folder",
    );
    assert_refused(&dir, &scene, "scene.toml", &c);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_obj_scene_template_itself_is_valid() {
    // So that every refusal above is the fixture's fault, not the template's.
    let dir = temp_dir("template");
    let text = std::fs::read_to_string(fixtures().join("obj_scene.toml")).unwrap();
    std::fs::write(
        dir.join("mesh.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4\nf 1 4 3\n",
    )
    .unwrap();
    let scene = write_scene(&dir, "scene.toml", &text);
    let o = run(drape().arg("info").arg(&scene));
    assert_exit(&o, 0);
    assert!(stdout(&o).contains("triangles: 2"), "{}", stdout(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}
