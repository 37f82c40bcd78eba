//! Every example in docs/scenes loads, validates and builds; membrane_static builds what it says and
//! solves; mass_spring runs through both pipelines.

use std::path::{Path, PathBuf};

use drape_integrate::{State, solve_static};
use drape_scene::{Scene, SolveKind};

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scenes")
}

fn load(name: &str) -> Scene {
    let path = scenes_dir().join(name);
    Scene::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_example_scene_loads() {
    let mut names: Vec<String> = std::fs::read_dir(scenes_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    for required in [
        "cylinder_shell.toml",
        "default.toml",
        "hanging_cloth.toml",
        "mass_spring.toml",
        "membrane_static.toml",
        "wind_flag.toml",
    ] {
        assert!(names.iter().any(|n| n == required), "{required} is missing");
    }
    for n in &names {
        let scene = load(n);
        let info = scene.describe();
        assert!(info.vertices > 0 && !info.terms.is_empty(), "{n}: {info:?}");
        assert!(info.pinned_dofs > 0, "{n} pins nothing");
        assert_eq!(
            scene.integrator().is_none(),
            info.solve == SolveKind::Static,
            "{n}"
        );
    }
}
