//! Every class of scene-file mistake gives its own message, with the line (and column where it means
//! something); no input panics.

use std::path::Path;

use drape_scene::{Scene, SceneError, SceneErrorKind};

const VALID: &str = r#"[mesh]
grid = { size = [1.0, 0.5], cells = [12, 6], diagonal = "ij", plane = "xy" }

[mass]
density = 0.02

[[energy]]
kind = "stvk"
young = 500.0
poisson = 0.25
thickness = 0.02

[[energy]]
kind = "hinge"
young = 500.0
poisson = 0.25
thickness = 0.02

[[pin]]
where = "x <= 0.0"

[load]
gravity = [0.0, -1.0, 0.0]

[solve]
kind = "backward-euler"
dt = 0.01
steps = 10
"#;

fn parse(text: &str) -> Result<Scene, SceneError> {
    Scene::from_str(text, "scene.toml", Path::new("/nonexistent-dir"))
}

fn fail(text: &str) -> SceneError {
    match parse(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

/// `VALID` with the first occurrence of `from` replaced by `to`.
fn edit(from: &str, to: &str) -> String {
    assert!(VALID.contains(from), "{from}");
    VALID.replacen(from, to, 1)
}

/// The 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).unwrap()].matches('\n').count() + 1
}

#[test]
fn the_valid_scene_builds() {
    parse(VALID).unwrap();
}

#[test]
fn an_unknown_key_is_named_with_its_line_and_the_closest_valid_key() {
    let text = edit("poisson = 0.25", "poison = 0.25");
    let e = fail(&text);
    let SceneErrorKind::UnknownKey {
        key, suggestion, ..
    } = e.kind()
    else {
        panic!("{e}")
    };
    assert_eq!(key, "poison");
    assert_eq!(suggestion.as_deref(), Some("poisson"));
    assert_eq!(e.position, Some((line_of(&text, "poison"), 1)));
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!("scene.toml:{}:1: ", line_of(&text, "poison"))),
        "{msg}"
    );
    assert!(msg.contains("did you mean `poisson`?"), "{msg}");
    // A key valid for another kind is unknown here: a membrane has no `stiffness`.
    let e = fail(&edit("young = 500.0", "stiffness = 1.0\nyoung = 500.0"));
    assert!(
        matches!(e.kind(), SceneErrorKind::UnknownKey { key, .. } if key == "stiffness"),
        "{e}"
    );
    // Top level and inline tables too.
    let e = fail(&edit("[mass]", "[masss]"));
    assert!(
        matches!(e.kind(), SceneErrorKind::UnknownKey { suggestion: Some(s), .. } if s == "mass"),
        "{e}"
    );
    let text = edit("cells = [12, 6]", "cels = [12, 6]");
    let e = fail(&text);
    assert!(
        matches!(e.kind(), SceneErrorKind::UnknownKey { suggestion: Some(s), .. } if s == "cells"),
        "{e}"
    );
    assert_eq!(
        e.position.unwrap().1,
        text.lines().nth(1).unwrap().find("cels").unwrap() + 1
    );
}

#[test]
fn a_wrong_type_names_the_key_and_what_was_found() {
    let text = edit("young = 500.0", "young = \"stiff\"");
    let e = fail(&text);
    let SceneErrorKind::WrongType {
        key,
        expected,
        found,
    } = e.kind()
    else {
        panic!("{e}")
    };
    assert_eq!(key, "energy[0].young");
    assert_eq!(expected, "a number");
    assert!(found.contains("string"), "{found}");
    assert_eq!(e.line(), Some(line_of(&text, "\"stiff\"")));
    let e = fail(&edit("cells = [12, 6]", "cells = [12.5, 6]"));
    assert!(
        matches!(e.kind(), SceneErrorKind::WrongType { expected, .. } if expected == "an integer"),
        "{e}"
    );
    let e = fail(&edit("gravity = [0.0, -1.0, 0.0]", "gravity = [0.0, -1.0]"));
    assert!(matches!(e.kind(), SceneErrorKind::WrongType { .. }), "{e}");
    assert!(e.to_string().contains("3 numbers"), "{e}");
}

#[test]
fn a_missing_key_names_the_table() {
    let e = fail(&edit("thickness = 0.02\n", ""));
    let SceneErrorKind::MissingKey { key, table, .. } = e.kind() else {
        panic!("{e}")
    };
    assert_eq!((key.as_str(), table.as_str()), ("thickness", "`energy[0]`"));
    assert!(e.line().is_some());
    let e = fail(&edit("dt = 0.01\n", ""));
    assert!(
        matches!(e.kind(), SceneErrorKind::MissingKey { key, .. } if key == "dt"),
        "{e}"
    );
    let e = fail(&edit("[mass]\ndensity = 0.02\n", ""));
    assert!(
        matches!(e.kind(), SceneErrorKind::MissingKey { key, .. } if key == "mass"),
        "{e}"
    );
}

#[test]
fn out_of_range_values_name_the_key_the_range_and_the_line() {
    let cases = [
        (
            "poisson = 0.25",
            "poisson = 0.5",
            "energy[0].poisson",
            "0.5",
        ),
        (
            "thickness = 0.02",
            "thickness = -0.02",
            "energy[0].thickness",
            "> 0",
        ),
        ("young = 500.0", "young = 0.0", "energy[0].young", "> 0"),
        ("dt = 0.01", "dt = 0.0", "solve.dt", "> 0"),
        ("density = 0.02", "density = -1", "mass.density", "> 0"),
        (
            "size = [1.0, 0.5]",
            "size = [1.0, 0.0]",
            "mesh.grid.size",
            "> 0",
        ),
        (
            "cells = [12, 6]",
            "cells = [0, 6]",
            "mesh.grid.cells",
            "1..=100000",
        ),
        ("steps = 10", "steps = 0", "solve.steps", "1..="),
    ];
    for (from, to, key, allowed_part) in cases {
        let text = edit(from, to);
        let e = fail(&text);
        let SceneErrorKind::OutOfRange {
            key: k, allowed, ..
        } = e.kind()
        else {
            panic!("{to}: {e}")
        };
        assert_eq!(k, key, "{e}");
        assert!(allowed.contains(allowed_part), "{to}: {e}");
        assert_eq!(e.line(), Some(line_of(&text, to)), "{e}");
    }
    // Non-finite numbers are out of range too.
    let e = fail(&edit("young = 500.0", "young = nan"));
    assert!(matches!(e.kind(), SceneErrorKind::OutOfRange { .. }), "{e}");
}

#[test]
fn a_bad_predicate_names_the_column() {
    let text = edit("where = \"x <= 0.0\"", "where = \"x <= 0.0 annd y > 1\"");
    let e = fail(&text);
    let SceneErrorKind::Predicate {
        column, message, ..
    } = e.kind()
    else {
        panic!("{e}")
    };
    // `annd` starts at predicate column 10; in the file, after `where = "`.
    assert_eq!(*column, 10);
    let line = line_of(&text, "annd");
    let file_col = text.lines().nth(line - 1).unwrap().find("annd").unwrap() + 1;
    assert_eq!(e.position, Some((line, file_col)));
    assert!(message.contains("annd"), "{message}");
    for bad in ["x <=", "(x < 1", "x = 1", "w < 1", "x < 1 or", "1 < 2"] {
        let e = fail(&edit("where = \"x <= 0.0\"", &format!("where = \"{bad}\"")));
        assert!(
            matches!(e.kind(), SceneErrorKind::Predicate { .. }),
            "{bad}: {e}"
        );
    }
}

#[test]
fn a_selection_that_selects_nothing_is_an_error() {
    let text = edit("where = \"x <= 0.0\"", "where = \"x < -1.0\"");
    let e = fail(&text);
    let SceneErrorKind::EmptySelection { key, .. } = e.kind() else {
        panic!("{e}")
    };
    assert_eq!(key, "pin[0].where");
    assert_eq!(e.line(), Some(line_of(&text, "x < -1.0")));
    assert!(e.to_string().contains("x in [0.000000, 1.000000]"), "{e}");
    // A clamp must hold a boundary edge: a single corner holds none.
    let e = fail(&format!("{VALID}\n[[clamp]]\ncorners = [\"x1y1\"]\n"));
    assert!(
        matches!(
            e.kind(),
            SceneErrorKind::EmptySelection {
                what: "boundary edge",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn unknown_energy_and_solve_kinds_are_named_with_a_suggestion() {
    let text = edit("kind = \"stvk\"", "kind = \"stvkk\"");
    let e = fail(&text);
    let SceneErrorKind::UnknownName {
        what,
        value,
        suggestion,
        ..
    } = e.kind()
    else {
        panic!("{e}")
    };
    assert_eq!(
        (*what, value.as_str(), suggestion.as_deref()),
        ("energy kind", "stvkk", Some("stvk"))
    );
    assert_eq!(e.line(), Some(line_of(&text, "stvkk")));
    let e = fail(&edit(
        "kind = \"backward-euler\"",
        "kind = \"backwards-euler\"",
    ));
    let SceneErrorKind::UnknownName {
        what, suggestion, ..
    } = e.kind()
    else {
        panic!("{e}")
    };
    assert_eq!(
        (*what, suggestion.as_deref()),
        ("solve kind", Some("backward-euler"))
    );
    assert_ne!(
        fail(&edit("kind = \"stvk\"", "kind = \"x\"")).to_string(),
        e.to_string()
    );
}

#[test]
fn the_output_format_defaults_to_binary_and_an_unknown_one_names_key_value_and_choices() {
    use drape_mesh::io::VtuFormat;
    assert_eq!(parse(VALID).unwrap().output().format, VtuFormat::Binary);
    for (name, format) in [
        ("ascii", VtuFormat::Ascii),
        ("binary", VtuFormat::Binary),
        ("binary-zlib", VtuFormat::BinaryZlib),
    ] {
        let text = format!("{VALID}\n[output]\nformat = \"{name}\"\n");
        assert_eq!(parse(&text).unwrap().output().format, format, "{name}");
    }
    let text = format!("{VALID}\n[output]\nevery = 2\nformat = \"binary-gzip\"\n");
    let e = fail(&text);
    let SceneErrorKind::UnknownName {
        what,
        key,
        value,
        allowed,
        suggestion,
    } = e.kind()
    else {
        panic!("{e}")
    };
    assert_eq!(
        (
            *what,
            value.as_str(),
            allowed.as_str(),
            suggestion.as_deref()
        ),
        (
            "output format",
            "binary-gzip",
            "ascii, binary, binary-zlib",
            Some("binary-zlib")
        )
    );
    assert!(key.ends_with("format"), "{key}");
    assert_eq!(e.line(), Some(line_of(&text, "binary-gzip")));
    let msg = e.to_string();
    assert!(
        msg.contains("format")
            && msg.contains("binary-gzip")
            && msg.contains("ascii, binary, binary-zlib"),
        "{msg}"
    );
    let e = fail(&format!("{VALID}\n[output]\nformat = 1\n"));
    assert!(matches!(e.kind(), SceneErrorKind::WrongType { .. }), "{e}");
}

#[test]
fn conflicting_keys_are_an_error() {
    let e = fail(&edit(
        "density = 0.02",
        "density = 0.02\nper_vertex = 0.001",
    ));
    assert!(matches!(e.kind(), SceneErrorKind::Conflict { .. }), "{e}");
    let e = fail(&edit("steps = 10", "steps = 10\nduration = 1.0"));
    assert!(matches!(e.kind(), SceneErrorKind::Conflict { .. }), "{e}");
    let e = fail(&edit(
        "young = 500.0",
        "young = 500.0\nlambda = 1.0\nmu = 1.0",
    ));
    assert!(matches!(e.kind(), SceneErrorKind::Conflict { .. }), "{e}");
}

#[test]
fn spring_damping_is_rejected_through_the_energy_pipeline() {
    let text = edit(
        "kind = \"stvk\"\nyoung = 500.0\npoisson = 0.25\nthickness = 0.02",
        "kind = \"springs\"\nstructural = { stiffness = 10.0, damping = 0.1 }",
    );
    let e = fail(&text);
    assert!(
        matches!(e.kind(), SceneErrorKind::Unsupported { key, .. } if key.ends_with("damping")),
        "{e}"
    );
}

#[test]
fn a_missing_obj_file_names_the_path() {
    let text = edit(
        "grid = { size = [1.0, 0.5], cells = [12, 6], diagonal = \"ij\", plane = \"xy\" }",
        "obj = \"cloth.obj\"",
    );
    let e = fail(&text);
    let SceneErrorKind::MeshFile { path, .. } = e.kind() else {
        panic!("{e}")
    };
    assert_eq!(path, &Path::new("/nonexistent-dir").join("cloth.obj"));
    assert!(e.to_string().contains("cloth.obj"), "{e}");
    assert_eq!(e.line(), Some(2));
}

fn obj_scene(dir: &Path, obj: &str) -> Result<Scene, SceneError> {
    std::fs::write(dir.join("m.obj"), obj).unwrap();
    let text = VALID
        .replacen(
            "grid = { size = [1.0, 0.5], cells = [12, 6], diagonal = \"ij\", plane = \"xy\" }",
            "obj = \"m.obj\"",
            1,
        )
        .replace("where = \"x <= 0.0\"", "vertices = [0]");
    Scene::from_str(&text, "obj.toml", dir)
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("drape-scene-test-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_malformed_obj_passes_the_mesh_error_through_with_file_and_line() {
    let dir = temp_dir("malformed");
    let e = obj_scene(&dir, "v 0 0 0\nv 1 0 0\nv 0 one 0\nf 1 2 3\n").unwrap_err();
    assert!(matches!(e.kind(), SceneErrorKind::Obj(_)), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("m.obj:3:"), "{msg}");
    // A valid OBJ builds.
    let ok = obj_scene(
        &dir,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4\nf 1 4 3\n",
    );
    assert_eq!(ok.unwrap().mesh().num_triangles(), 2);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn an_invalid_mesh_is_reported() {
    let dir = temp_dir("invalid");
    // Three triangles on one edge: non-manifold.
    let e = obj_scene(
        &dir,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
    )
    .unwrap_err();
    assert!(matches!(e.kind(), SceneErrorKind::Obj(_)), "{e}");
    assert!(e.to_string().contains("non-manifold"), "{e}");
    std::fs::remove_dir_all(dir).ok();
    // A generator with parameters that describe no mesh (a closed tube needs 3 segments around).
    let e = fail(&edit(
        "grid = { size = [1.0, 0.5], cells = [12, 6], diagonal = \"ij\", plane = \"xy\" }",
        "cylinder = { radius = 1.0, length = 1.0, segments_around = 2, segments_along = 2 }",
    ));
    assert!(
        matches!(e.kind(), SceneErrorKind::OutOfRange { key, .. } if key.ends_with("segments_around")),
        "{e}"
    );
}

#[test]
fn toml_syntax_errors_have_a_line() {
    let e = fail("[mesh\ngrid = 1\n");
    assert!(matches!(e.kind(), SceneErrorKind::Syntax { .. }), "{e}");
    assert_eq!(e.line(), Some(1));
}

#[test]
fn every_error_class_has_its_own_message() {
    let errors = [
        fail(&edit("poisson = 0.25", "poison = 0.25")),
        fail(&edit("young = 500.0", "young = \"a\"")),
        fail(&edit("dt = 0.01\n", "")),
        fail(&edit("dt = 0.01", "dt = -1.0")),
        fail(&edit("where = \"x <= 0.0\"", "where = \"x <<= 0\"")),
        fail(&edit("where = \"x <= 0.0\"", "where = \"x < -5\"")),
        fail(&edit("kind = \"stvk\"", "kind = \"stvkk\"")),
        fail(&edit("density = 0.02", "density = 0.02\nper_vertex = 1.0")),
        fail("[mesh\n"),
    ];
    let mut heads: Vec<String> = errors
        .iter()
        .map(|e| {
            let m = e.to_string();
            // The message with its place and quoted values removed: the class's wording.
            m.split(": ")
                .skip(1)
                .collect::<Vec<_>>()
                .join(": ")
                .split('`')
                .step_by(2)
                .collect()
        })
        .collect();
    heads.sort();
    heads.dedup();
    assert_eq!(heads.len(), errors.len(), "{heads:#?}");
}

/// A tiny seeded generator (no dependency needed for this).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[test]
fn no_mutation_or_truncation_of_a_valid_scene_panics() {
    let pieces = [
        "",
        "0",
        "-1",
        "1e400",
        "nan",
        "\"\"",
        "[",
        "]",
        "{",
        "}",
        "=",
        "\"x\"",
        "[[energy]]",
        "[solve]",
        "kind",
        "where = \"(\"",
        "cells = [0, 0]",
        "true",
        "1.5",
        "\n",
        "#",
        "\"",
        "'",
        ",",
        "inf",
        "[1, 2, 3]",
        "{ a = 1 }",
        "vertices = [99999]",
        "corners = [\"x1z1\"]",
        "edges = [\"y9\"]",
        "obj = \"../../x.obj\"",
    ];
    let bytes = VALID.as_bytes();
    let mut rng = Lcg(20240607);
    let mut accepted = 0;
    for i in 0..600 {
        let text: String = if i % 3 == 0 {
            // Truncation at a random character boundary.
            let mut cut = rng.below(bytes.len());
            while !VALID.is_char_boundary(cut) {
                cut -= 1;
            }
            VALID[..cut].to_string()
        } else {
            // Replace a random span with a random piece.
            let mut a = rng.below(bytes.len());
            let mut b = (a + rng.below(12)).min(bytes.len());
            while !VALID.is_char_boundary(a) {
                a -= 1;
            }
            while !VALID.is_char_boundary(b) {
                b -= 1;
            }
            format!(
                "{}{}{}",
                &VALID[..a],
                pieces[rng.below(pieces.len())],
                &VALID[b.max(a)..]
            )
        };
        let result =
            std::panic::catch_unwind(|| parse(&text).map(|_| ()).map_err(|e| e.to_string()));
        match result {
            Ok(Ok(())) => accepted += 1,
            Ok(Err(msg)) => assert!(msg.starts_with("scene.toml"), "{msg}"),
            Err(_) => panic!("panicked on:\n{text}"),
        }
    }
    // Some mutations (in comments, or harmless) still build; most do not.
    assert!(accepted < 600);
}

#[test]
fn study_tables_are_accepted_and_checked_for_shape() {
    let with = format!(
        "{VALID}\n[reference]\nvalue = [0.0, -0.5, 0.0]\nprobe = \"vertex:1,0.5,0\"\n\n\
         [[variant]]\nname = \"bdf2\"\nsolve = {{ kind = \"bdf2\" }}\n"
    );
    assert!(parse(&with).is_ok(), "{:?}", parse(&with).err());
    let scalar = format!("{VALID}\n[reference]\nvalue = 2.5\n");
    assert!(parse(&scalar).is_ok());
    // A misspelt key in [reference], a variant without a name, a variant key that is no top-level key.
    for bad in [
        format!("{VALID}\n[reference]\nvalu = 1.0\n"),
        format!("{VALID}\n[reference]\nvalue = \"one\"\n"),
        format!("{VALID}\n[[variant]]\nsolve = {{ kind = \"bdf2\" }}\n"),
        format!("{VALID}\n[[variant]]\nname = \"x\"\nsolver = {{ kind = \"bdf2\" }}\n"),
    ] {
        let e = parse(&bad).expect_err(&bad);
        assert!(e.to_string().contains("scene.toml:"), "{e}");
    }
}

#[test]
fn a_pin_motion_that_overflows_is_refused_naming_the_vertex() {
    // every number is finite; the rotation's velocity w x (p - c) is not (found by fuzzing)
    let text = edit(
        "where = \"x <= 0.0\"",
        "where = \"x <= 0.0\"\nrotate = { axis = [1.0, 0.0, 0.0], centre = [0.5, 1.0, 1e308], angular_velocity = 1e308 }",
    );
    let e = fail(&text);
    assert!(matches!(e.kind(), SceneErrorKind::OutOfRange { .. }), "{e}");
    let m = e.to_string();
    assert!(
        m.contains("vertex 0") && m.contains("finite initial state"),
        "{m}"
    );
    assert!(m.contains("rotate"), "the fix names the key: {m}");
}

#[test]
fn an_error_in_the_obj_points_at_the_mesh_obj_key_not_at_the_first_obj_in_the_text() {
    let dir = std::env::temp_dir().join(format!("drape-scene-objspan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("bad.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let text = VALID
        .replace(
            "[mesh]\ngrid = { size = [1.0, 0.5], cells = [12, 6], diagonal = \"ij\", plane = \"xy\" }",
            "description = \"an obj mesh\"\n[mesh]\nobj = \"bad.obj\"",
        )
        .replace("[[pin]]\nwhere = \"x <= 0.0\"\n", "");
    let e = Scene::from_str(&text, "scene.toml", &dir).expect_err("index 9 of 3 vertices");
    let m = e.to_string();
    assert!(
        m.starts_with(&format!("scene.toml:{}:", line_of(&text, "obj = "))),
        "{m}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_scene_file_that_is_not_utf8_or_is_a_folder_says_so_with_the_place() {
    let dir = std::env::temp_dir().join(format!("drape-scene-utf8-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("latin1.toml");
    std::fs::write(&file, b"description = \"ok\"\n# caf\xe9\n").unwrap();
    let m = Scene::from_file(&file).expect_err("not UTF-8").to_string();
    assert!(m.contains("line 2, column 6") && m.contains("UTF-8"), "{m}");
    let m = Scene::from_file(&dir).expect_err("a folder").to_string();
    assert!(m.contains("folder"), "{m}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_ordering_is_read_named_when_unknown_and_refused_with_cg() {
    use drape_integrate::{NewtonParams, Ordering};
    for (name, want) in [
        ("auto", Ordering::Auto),
        ("metis", Ordering::Metis),
        ("amd", Ordering::Amd),
    ] {
        let text = edit(
            "steps = 10\n",
            &format!("steps = 10\nordering = \"{name}\"\n"),
        );
        let scene = parse(&text).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(scene.spec().solve.newton.ordering, Some(want));
        let p = drape_scene::newton_params(&scene.spec().solve.newton, NewtonParams::default());
        assert_eq!(p.ordering, want);
    }
    let text = edit("steps = 10\n", "steps = 10\nordering = \"metiss\"\n");
    let e = fail(&text);
    let SceneErrorKind::UnknownName {
        what, suggestion, ..
    } = e.kind()
    else {
        panic!("{e}")
    };
    assert_eq!((*what, suggestion.as_deref()), ("ordering", Some("metis")));
    assert_eq!(e.line(), Some(line_of(&text, "metiss")));
    let text = edit(
        "steps = 10\n",
        "steps = 10\nsolver = \"cg\"\nordering = \"amd\"\n",
    );
    let e = fail(&text);
    assert!(
        matches!(e.kind(), SceneErrorKind::Conflict { key, .. } if key == "ordering"),
        "{e}"
    );
    assert!(e.to_string().contains("solver = \"cholesky\""), "{e}");
    assert_eq!(e.line(), Some(line_of(&text, "ordering")));
    // an explicit integrator takes no Newton keys
    let text = edit("kind = \"backward-euler\"", "kind = \"symplectic-euler\"")
        .replace("steps = 10\n", "steps = 10\nordering = \"amd\"\n");
    assert!(matches!(
        fail(&text).kind(),
        SceneErrorKind::UnknownKey { .. }
    ));
}

#[test]
fn the_reused_cholesky_solver_is_read_takes_an_ordering_and_a_typo_is_named() {
    use drape_integrate::{NewtonParams, Ordering, SolverKind};
    let text = edit(
        "steps = 10\n",
        "steps = 10\nsolver = \"reused-cholesky\"\nordering = \"metis\"\n",
    );
    let scene = parse(&text).unwrap_or_else(|e| panic!("{e}"));
    let p = drape_scene::newton_params(&scene.spec().solve.newton, NewtonParams::default());
    assert_eq!(p.solver, SolverKind::REUSED_CHOLESKY);
    assert_eq!(p.ordering, Ordering::Metis);
    assert!(p.solver.factors());
    let text = edit("steps = 10\n", "steps = 10\nsolver = \"reused-cholesk\"\n");
    let e = fail(&text);
    let SceneErrorKind::UnknownName {
        what, suggestion, ..
    } = e.kind()
    else {
        panic!("{e}")
    };
    assert_eq!(
        (*what, suggestion.as_deref()),
        ("linear solver", Some("reused-cholesky"))
    );
    assert_eq!(e.line(), Some(line_of(&text, "reused-cholesk")));
}

#[test]
fn a_linear_static_analysis_is_read_and_refuses_the_keys_it_has_no_use_for() {
    let static_scene = |extra: &str| {
        edit(
            "kind = \"backward-euler\"\ndt = 0.01\nsteps = 10\n",
            &format!("kind = \"static\"\n{extra}"),
        )
    };
    let scene = parse(&static_scene("linear = true\n")).unwrap_or_else(|e| panic!("{e}"));
    assert!(scene.static_params().expect("static").linear);
    let scene = parse(&static_scene("")).unwrap_or_else(|e| panic!("{e}"));
    assert!(!scene.static_params().expect("static").linear);
    for key in [
        "projection = \"abs\"",
        "load_steps = 4",
        "load_stepping = \"fixed\"",
        "max_iterations = 3",
        "tolerance = 1e-6",
        "step_tolerance = 1e-6",
    ] {
        let text = static_scene(&format!("linear = true\n{key}\n"));
        let e = fail(&text);
        assert!(
            matches!(e.kind(), SceneErrorKind::Conflict { .. }),
            "{key}: {e}"
        );
        assert!(e.to_string().contains("exact tangent"), "{key}: {e}");
        assert_eq!(e.line(), Some(line_of(&text, key)), "{key}: {e}");
    }
    // a wrong type, and a dynamic scene, are named too
    let e = fail(&static_scene("linear = \"yes\"\n"));
    assert!(e.to_string().contains("true or false"), "{e}");
    let e = fail(&edit("steps = 10\n", "steps = 10\nlinear = true\n"));
    assert!(matches!(e.kind(), SceneErrorKind::UnknownKey { .. }), "{e}");
}

#[test]
fn the_iterative_solvers_are_read_and_their_keys_need_their_solver() {
    use drape_integrate::{NewtonParams, Preconditioner, SolverKind};
    let with = |keys: &str| edit("steps = 10\n", &format!("steps = 10\n{keys}"));
    let params = |keys: &str| {
        let scene = parse(&with(keys)).unwrap_or_else(|e| panic!("{keys}: {e}"));
        drape_scene::newton_params(&scene.spec().solve.newton, NewtonParams::default())
    };
    assert_eq!(params("solver = \"pcg\"\n").solver, SolverKind::PCG);
    assert_eq!(
        params("solver = \"pcg\"\npreconditioner = \"block-jacobi\"\npcg_max_iterations = 50\n")
            .solver,
        SolverKind::Pcg {
            preconditioner: Preconditioner::BlockJacobi,
            max_iterations: 50,
            forcing_max: 0.1,
            // the default, which a preconditioner that factors nothing ignores
            reuse_iterations: 12,
        }
    );
    assert_eq!(
        params("solver = \"auto\"\nmemory_budget = 8\n").solver,
        SolverKind::Auto {
            memory_budget: Some(8e9)
        }
    );
    assert_eq!(
        params("solver = \"auto\"\n").solver,
        SolverKind::Auto {
            memory_budget: None
        }
    );
    let SolverKind::Pcg {
        reuse_iterations, ..
    } = params("solver = \"pcg\"\npcg_reuse_iterations = 0\n").solver
    else {
        panic!("pcg")
    };
    assert_eq!(reuse_iterations, 0);
    let text =
        with("solver = \"pcg\"\npreconditioner = \"block-jacobi\"\npcg_reuse_iterations = 4\n");
    let e = fail(&text);
    assert!(matches!(e.kind(), SceneErrorKind::Conflict { .. }), "{e}");
    assert_eq!(e.line(), Some(line_of(&text, "pcg_reuse_iterations")));
    // a factoring preconditioner takes an ordering; one that factors nothing does not
    params("solver = \"pcg\"\nordering = \"metis\"\n");
    let text = with("solver = \"pcg\"\npreconditioner = \"jacobi\"\nordering = \"metis\"\n");
    let e = fail(&text);
    assert!(matches!(e.kind(), SceneErrorKind::Conflict { .. }), "{e}");
    assert_eq!(e.line(), Some(line_of(&text, "ordering")));
    // each key names the solver it belongs to
    for (keys, key, needs) in [
        ("preconditioner = \"jacobi\"\n", "preconditioner", "pcg"),
        (
            "solver = \"auto\"\npcg_max_iterations = 5\n",
            "pcg_max_iterations",
            "pcg",
        ),
        (
            "solver = \"pcg\"\nmemory_budget = 4\n",
            "memory_budget",
            "auto",
        ),
    ] {
        let text = with(keys);
        let e = fail(&text);
        assert!(
            matches!(e.kind(), SceneErrorKind::Conflict { .. }),
            "{keys}: {e}"
        );
        assert!(
            e.to_string().contains(&format!("solver = \"{needs}\"")),
            "{keys}: {e}"
        );
        assert_eq!(e.line(), Some(line_of(&text, key)), "{keys}: {e}");
    }
    // impossible values and typos
    for (keys, says) in [
        (
            "solver = \"auto\"\nmemory_budget = -1\n",
            "positive number of gigabytes",
        ),
        (
            "solver = \"auto\"\nmemory_budget = 0\n",
            "positive number of gigabytes",
        ),
        (
            "solver = \"pcg\"\npcg_max_iterations = 0\n",
            "pcg_max_iterations",
        ),
    ] {
        let e = fail(&with(keys));
        assert!(e.to_string().contains(says), "{keys}: {e}");
    }
    let e = fail(&with(
        "solver = \"pcg\"\npreconditioner = \"component-factr\"\n",
    ));
    let SceneErrorKind::UnknownName { suggestion, .. } = e.kind() else {
        panic!("{e}")
    };
    assert_eq!(suggestion.as_deref(), Some("component-factor"));
}
