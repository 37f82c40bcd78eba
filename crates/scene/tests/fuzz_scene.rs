//! Fuzzing the scene reader with proptest (stable Rust), and the corpus of nasty scenes as regression
//! tests.
//!
//! Property, for every input: [`Scene::from_str`] returns (never panics); an error's message is
//! non-empty, starts with the scene's name, has a 1-based line that exists in the text when it has a
//! place, and for a TOML syntax error always has that place; an error from the OBJ file the scene names
//! names that file; an accepted scene has finite positive masses and a finite initial state.
//!
//! Inputs: (a) arbitrary bytes (as text, lossily), (b) structured mutations (drape-mesh's
//! `tests/fuzz/mutate.rs`, included by path) of the valid scenes in `docs/scenes/`, of five scenes that use nearly every key ([`RICH`]), and of scenes that
//! read an OBJ file, whose OBJ is mutated too. Cases (1000, 2000, 2000) are counted so that the file
//! runs in about a second in the test profile; `PROPTEST_CASES=N` runs longer (docs/robustness.md).

#[path = "../../mesh/tests/fuzz/mutate.rs"]
mod mutate;

use std::path::{Path, PathBuf};

use drape_scene::{Scene, SceneError, SceneErrorKind};
use mutate::{config, line_count, mutated};
use proptest::prelude::*;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus")
}

/// A scene on an OBJ mesh `m.obj`, pinned at vertex 0, with bending and a wind: what a mutated OBJ is
/// read through.
const OBJ_SCENE: &str = r#"description = "an OBJ cloth"
[mesh]
obj = "m.obj"

[mass]
density = 0.1

[[energy]]
kind = "stvk"
young = 500.0
poisson = 0.3
thickness = 0.001

[[energy]]
kind = "hinge"
young = 500.0
poisson = 0.3
thickness = 0.001

[[pin]]
vertices = [0]

[load]
gravity = [0.0, -9.81, 0.0]
wind = { kind = "classic", scale = 0.5 }

[initial]
velocity = [0.0, 0.0, 0.1]

[solve]
kind = "backward-euler"
dt = 0.01
steps = 2
"#;

/// Scenes that use, between them, nearly every key of docs/scene-format.md (the docs/scenes examples
/// use few of them): explicit constants, `rest = "uv"`, moving and released pins, clamps, every wind,
/// random and file initial positions, Newton options, output, `[reference]` and `[[variant]]`, every
/// obstacle kind with friction and motion, and `[contact]` (its mesh obstacle reads `m.obj`, placed
/// clear of the cloth).
const RICH: &[&str] = &[
    r#"description = "rich grid"
forces = "ad"
[mesh]
grid = { size = [1.0, 0.5], cells = [4, 2], diagonal = "alternating", plane = "xz", origin = [0.0, 1.0, 0.0] }
[mass]
per_vertex = 0.001
[[energy]]
kind = "neo-hookean"
lambda = 10.0
mu = 5.0
rest = "uv"
[[energy]]
kind = "hinge"
stiffness = 1e-4
[[pin]]
corners = ["x0z0"]
velocity = [0.1, 0.0, 0.0]
release_at = 0.05
[[pin]]
where = "x >= 1.0 and z < 0.1"
rotate = { axis = [0.0, 1.0, 0.0], centre = [0.5, 1.0, 0.25], angular_velocity = 0.5 }
[[clamp]]
edges = ["z1"]
[load]
gravity = [0.0, -9.81, 0.0]
drag = 0.01
wind = { kind = "aerodynamic", air_velocity = [1.0, 0.0, 0.5], density = 1.2, drag_coefficient = 1.0, lift_coefficient = 0.3 }
[initial]
random = { kind = "perturb", amplitude = 0.001, seed = 3 }
[solve]
kind = "bdf2"
dt = 0.01
steps = 3
max_iterations = 20
tolerance = 1e-6
step_tolerance = 1e-7
projection = "clamp"
solver = "cg"
[output]
every = 1
fields = ["displacement", "velocity", "force"]
[reference]
value = [0.0, -0.1, 0.0]
probe = "vertex:1,0.5,0"
[[variant]]
name = "be"
solve = { kind = "backward-euler" }
"#,
    r#"[mesh]
grid = { size = [1.0, 1.0], cells = [3, 3], diagonal = "ij", plane = "xy" }
[mass]
density = 0.1
[[energy]]
kind = "springs"
structural = { stiffness = 100.0 }
shear = { stiffness = 10.0, damping = 0.0 }
bend = { stiffness = 1.0 }
[[pin]]
vertices = [12, 15]
[load]
gravity = [0.0, 0.0, -9.81]
wind = { kind = "classic", scale = 0.1 }
[solve]
kind = "symplectic-euler"
dt = 0.001
duration = 0.01
"#,
    r#"[mesh]
sphere = { radius = 0.5, subdivisions = 1, centre = [0.0, 0.0, 1.0] }
[mass]
density = 0.2
[[energy]]
kind = "ds-membrane"
young = 1000.0
poisson = 0.4
thickness = 0.001
[[energy]]
kind = "hinge"
young = 1000.0
poisson = 0.4
thickness = 0.001
[[pin]]
where = "z <= 0.5"
[load]
wind = { kind = "constant", force_per_area = [0.0, 1.0, 0.0] }
[initial]
velocity = [0.0, 0.0, -1.0]
[solve]
kind = "static"
load_steps = 2
projection = "abs"
"#,
    r#"[mesh]
obj = "m.obj"
[mass]
density = 0.1
[[energy]]
kind = "baraff-witkin"
k_u = 100.0
k_v = 80.0
k_s = 10.0
b_u = 1.0
b_v = 0.9
rest = "uv"
[[energy]]
kind = "quadratic-bending"
stiffness = 0.001
[[pin]]
vertices = [0, 1]
[initial]
positions = "m.obj"
[solve]
kind = "baraff-witkin"
dt = 0.01
steps = 1
"#,
    r#"description = "obstacles"
[mesh]
grid = { size = [1.0, 1.0], cells = [4, 4], diagonal = "ij", plane = "xy" }
[mass]
density = 0.1
[[energy]]
kind = "stvk"
young = 500.0
poisson = 0.3
thickness = 0.001
[[pin]]
corners = ["x0y1", "x1y1"]
[load]
gravity = [0.0, 0.0, -9.81]
[[obstacle]]
kind = "plane"
point = [0.0, 0.0, -0.5]
normal = [0.0, 0.0, 1.0]
friction = 0.3
[[obstacle]]
kind = "sphere"
centre = [0.5, 0.5, -1.0]
radius = 0.25
velocity = [0.0, 0.0, 0.1]
[[obstacle]]
kind = "mesh"
obj = "m.obj"
translate = [-0.5, -0.5, -0.2]
scale = 2.0
rotate = { axis = [0.0, 0.0, 1.0], centre = [0.5, 0.5, 0.0], angular_velocity = 1.0 }
[contact]
distance = 1e-3
thickness = 1e-4
stiffness = "auto"
friction_velocity = 1e-3
friction_iterations = 2
[solve]
kind = "backward-euler"
dt = 0.01
steps = 2
[[variant]]
name = "stiff contact"
contact = { distance = 1e-3, stiffness = 1e6 }
"#,
];

/// The scenes of docs/scenes/, with their grids made small (the mutations, not the mesh size, are
/// what is fuzzed; a 24 x 24 grid costs 30x more per case for no new code path).
fn toml_seeds() -> Vec<String> {
    let dir = workspace().join("docs/scenes");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let mut out: Vec<String> = files
        .iter()
        .map(|p| {
            let text = std::fs::read_to_string(p).unwrap();
            shrink_grid(&text)
        })
        .collect();
    out.push(OBJ_SCENE.to_string());
    out.extend(RICH.iter().map(|s| s.to_string()));
    out
}

/// `cells = [a, b]` -> `cells = [4, 3]`, and cylinder segment counts -> 6 and 3.
fn shrink_grid(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        let mut l = line.to_string();
        if let Some(a) = l.find("cells = [") {
            let b = a + l[a..].find(']').unwrap();
            l.replace_range(a..=b, "cells = [4, 3]");
        }
        for (key, n) in [("segments_around = ", "6"), ("segments_along = ", "3")] {
            if let Some(a) = l.find(key) {
                let s = a + key.len();
                let e = s + l[s..]
                    .find(|c: char| !c.is_ascii_digit())
                    .unwrap_or(l.len() - s);
                l.replace_range(s..e, n);
            }
        }
        out.push_str(&l);
        out.push('\n');
    }
    out
}

/// The OBJ seeds of drape-mesh's corpus, the grid with UV first (the one the TOML seeds read as m.obj).
fn obj_seeds() -> Vec<Vec<u8>> {
    let dir = workspace().join("crates/mesh/tests/corpus/obj/seeds");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort_by_key(|p| (!p.ends_with("square_uv.obj"), p.clone()));
    files.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

struct Seeds {
    toml: Vec<String>,
    obj: Vec<Vec<u8>>,
}

fn seeds() -> &'static Seeds {
    static SEEDS: std::sync::OnceLock<Seeds> = std::sync::OnceLock::new();
    SEEDS.get_or_init(|| Seeds {
        toml: toml_seeds(),
        obj: obj_seeds(),
    })
}

/// A scratch folder per test (tests run in parallel; the cases of one test run in turn).
fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("drape-fuzz-scene-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The property every scene must satisfy; returns whether it was accepted.
fn check(text: &str, base: &Path) -> Result<bool, TestCaseError> {
    match Scene::from_str(text, "fuzz.toml", base) {
        Ok(scene) => {
            let masses = scene.model().masses();
            prop_assert!(masses.iter().all(|m| m.is_finite() && *m > 0.0));
            let s = scene.initial_state();
            prop_assert!(s.x.iter().chain(&s.v).flatten().all(|c| c.is_finite()));
            Ok(true)
        }
        Err(e) => {
            check_error(&e, text)?;
            Ok(false)
        }
    }
}

fn check_error(e: &SceneError, text: &str) -> Result<(), TestCaseError> {
    let msg = e.to_string();
    prop_assert!(msg.starts_with("fuzz.toml"), "{msg}");
    prop_assert!(
        msg.len() > "fuzz.toml:1:1: ".len() + 10,
        "empty message: {msg}"
    );
    prop_assert!(!msg.contains("panicked"), "{msg}");
    if let Some((line, col)) = e.position {
        prop_assert!(
            (1..=line_count(text.as_bytes())).contains(&line) && col >= 1,
            "place {line}:{col} outside the text: {msg}"
        );
        prop_assert!(
            msg.starts_with(&format!("fuzz.toml:{line}:{col}: ")),
            "{msg}"
        );
    }
    match e.kind() {
        SceneErrorKind::Syntax { .. } => prop_assert!(e.position.is_some(), "{msg}"),
        SceneErrorKind::Obj(_) => prop_assert!(msg.contains(".obj"), "{msg}"),
        _ => {}
    }
    Ok(())
}

/// Writes `obj` as `m.obj` in `dir` and checks `text` against it.
fn check_with_obj(text: &str, obj: &[u8], dir: &Path) -> Result<bool, TestCaseError> {
    std::fs::write(dir.join("m.obj"), obj).unwrap();
    // the OBJ files docs/scenes' examples read beside them (cloth_on_table.toml's table.obj)
    for (name, bytes) in scene_objs() {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    check(text, dir)
}

/// The OBJ files in docs/scenes, by name.
fn scene_objs() -> &'static [(String, Vec<u8>)] {
    static OBJS: std::sync::OnceLock<Vec<(String, Vec<u8>)>> = std::sync::OnceLock::new();
    OBJS.get_or_init(|| {
        let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(workspace().join("docs/scenes"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "obj"))
            .map(|p| {
                let name = p.file_name().unwrap().to_string_lossy().into_owned();
                (name, std::fs::read(&p).unwrap())
            })
            .collect();
        out.sort();
        out
    })
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn arbitrary_text_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let text = String::from_utf8_lossy(&bytes);
        check(&text, Path::new("/nonexistent-dir"))?;
    }
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn mutations_of_valid_scenes_never_panic(which in any::<usize>(), ms in mutate::mutations()) {
        let s = seeds();
        let seed = &s.toml[which % s.toml.len()];
        let text = String::from_utf8_lossy(&mutated(seed.as_bytes(), &ms)).into_owned();
        let dir = scratch("toml");
        let result = check_with_obj(&text, &s.obj[0], &dir);
        std::fs::remove_dir_all(&dir).ok();
        result?;
    }

    #[test]
    fn mutations_of_the_obj_a_scene_reads_never_panic(
        which in any::<usize>(),
        obj_ms in mutate::mutations(),
        toml_ms in proptest::option::weighted(0.25, mutate::mutations()),
    ) {
        let s = seeds();
        let obj = mutated(&s.obj[which % s.obj.len()], &obj_ms);
        // The OBJ as the mesh, as both the mesh and the initial positions, or as an obstacle.
        let scene = match which % 6 {
            0 | 3 => RICH[3],
            5 => RICH[4],
            _ => OBJ_SCENE,
        };
        let text = match toml_ms {
            None => scene.to_string(),
            Some(ms) => String::from_utf8_lossy(&mutated(scene.as_bytes(), &ms)).into_owned(),
        };
        let dir = scratch("obj");
        let result = check_with_obj(&text, &obj, &dir);
        std::fs::remove_dir_all(&dir).ok();
        result?;
    }
}

#[test]
fn every_seed_builds() {
    let s = seeds();
    assert!(s.toml.len() >= 11 && s.obj.len() >= 4);
    let dir = scratch("seeds");
    for obj in &s.obj {
        assert!(check_with_obj(OBJ_SCENE, obj, &dir).unwrap());
    }
    for text in &s.toml {
        assert!(check_with_obj(text, &s.obj[0], &dir).unwrap(), "{text}");
    }
    std::fs::remove_dir_all(dir).ok();
}

// ---------------------------------------------------------------------------------------------------
// The corpus: tests/corpus/scene/*.toml, each with the error it must give (tests/corpus/scene/expected.tsv).

#[test]
fn every_corpus_scene_gives_its_expected_error() {
    let dir = corpus_dir().join("scene");
    let table = std::fs::read_to_string(dir.join("expected.tsv")).unwrap();
    let entries: Vec<Vec<&str>> = table
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| l.split('\t').collect())
        .collect();
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    files.sort();
    let mut listed: Vec<String> = entries.iter().map(|f| f[0].to_string()).collect();
    listed.sort();
    assert_eq!(
        files, listed,
        "tests/corpus/scene and expected.tsv disagree"
    );
    assert!(entries.len() >= 12, "{} entries", entries.len());
    for f in &entries {
        assert!(
            f.len() >= 3,
            "expected.tsv: file, line, substring, origin: {f:?}"
        );
        let (name, line, expected) = (f[0], f[1], f[2]);
        let path = dir.join(name);
        let e = match Scene::from_file(&path) {
            Ok(_) => panic!("{name}: accepted, expected an error containing {expected:?}"),
            Err(e) => e,
        };
        let msg = e.to_string();
        assert!(msg.contains(expected), "{name}: {msg}");
        assert!(
            msg.starts_with(&path.display().to_string()),
            "{name}: {msg}"
        );
        if line != "-" {
            let line: usize = line.parse().unwrap();
            assert_eq!(e.line(), Some(line), "{name}: {msg}");
        }
        // The same text through from_str obeys the fuzz property.
        if let Ok(text) = std::fs::read_to_string(&path) {
            check(&text, &dir).unwrap();
        }
    }
}
