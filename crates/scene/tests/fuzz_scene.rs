//! Fuzzing the scene reader with proptest (stable Rust), and the corpus of nasty scenes as regression
//! tests.
//!
//! Property, for every input: [`Scene::from_str`] returns (never panics); an error's message is
//! non-empty, starts with the scene's name, has a 1-based line that exists in the text when it has a
//! place, and for a TOML syntax error always has that place; an error from the OBJ file the scene names
//! names that file; an accepted scene has finite positive masses and a finite initial state.
//!
//! Inputs: (a) arbitrary bytes (as text, lossily), (b) structured mutations (drape-mesh's
//! `tests/fuzz/mutate.rs`, included by path) of the valid scenes in `docs/scenes/`, of a scene close to
//! the one in `tests/errors.rs`, and of scenes that read an OBJ file, whose OBJ is mutated too. Cases
//! are counted so that each target takes a few seconds in the test profile; `PROPTEST_CASES=N` runs
//! longer (docs/robustness.md).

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

/// The OBJ seeds of drape-mesh's corpus.
fn obj_seeds() -> Vec<Vec<u8>> {
    let dir = workspace().join("crates/mesh/tests/corpus/obj/seeds");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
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
    check(text, dir)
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
    #![proptest_config(config(1000))]

    #[test]
    fn mutations_of_valid_scenes_never_panic(which in any::<usize>(), ms in mutate::mutations()) {
        let s = seeds();
        let seed = &s.toml[which % s.toml.len()];
        let text = String::from_utf8_lossy(&mutated(seed.as_bytes(), &ms)).into_owned();
        let dir = scratch("toml");
        check_with_obj(&text, &s.obj[0], &dir)?;
    }

    #[test]
    fn mutations_of_the_obj_a_scene_reads_never_panic(
        which in any::<usize>(),
        obj_ms in mutate::mutations(),
        toml_ms in proptest::option::weighted(0.25, mutate::mutations()),
    ) {
        let s = seeds();
        let obj = mutated(&s.obj[which % s.obj.len()], &obj_ms);
        let text = match toml_ms {
            None => OBJ_SCENE.to_string(),
            Some(ms) => String::from_utf8_lossy(&mutated(OBJ_SCENE.as_bytes(), &ms)).into_owned(),
        };
        let dir = scratch("obj");
        check_with_obj(&text, &obj, &dir)?;
    }
}

#[test]
fn every_seed_builds() {
    let s = seeds();
    assert!(s.toml.len() >= 7 && s.obj.len() >= 4);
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
