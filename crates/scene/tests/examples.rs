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
        "cloth_on_sphere.toml",
        "cloth_on_table.toml",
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
        // a free cloth is held by what it lands on
        assert!(
            info.pinned_dofs > 0 || !scene.obstacles().is_empty(),
            "{n} pins nothing and has no obstacle"
        );
        assert_eq!(
            scene.integrator().is_none(),
            info.solve == SolveKind::Static,
            "{n}"
        );
    }
}

#[test]
fn membrane_static_pins_the_left_edge_and_weighs_density_times_area() {
    let scene = load("membrane_static.toml");
    let info = scene.describe();
    // 12 x 6 cells: 13 x 7 vertices, the left column has 7.
    assert_eq!(info.vertices, 13 * 7);
    assert_eq!(info.pinned_dofs, 3 * 7);
    let pins = scene.model().pins();
    for v in 0..info.vertices {
        let left = scene.mesh().positions()[v].x == 0.0;
        assert_eq!(pins.is_pinned(v), left, "vertex {v}");
    }
    let expected_mass = 0.02 * 1.0 * 0.5;
    assert!((info.total_mass - expected_mass).abs() <= 1e-14 * expected_mass);
    assert_eq!(info.terms.len(), 1);
    assert_eq!(info.terms[0].name, "stvk");
    assert_eq!(info.terms[0].method, "reduced-ad");
    assert_eq!(info.terms[0].elements, 2 * 12 * 6);
    assert_eq!(info.gravity, nalgebra::Vector3::new(0.0, -1.0, 0.0));
    assert!(info.fields.is_empty());
}

#[test]
fn membrane_static_solves_to_an_equilibrium_that_sags_along_the_load() {
    let mut scene = load("membrane_static.toml");
    let params = scene.static_params().expect("a static scene");
    let mut state: State = scene.initial_state();
    let report =
        solve_static(scene.model_mut(), &mut state, &params).unwrap_or_else(|e| panic!("{e}"));
    assert!(report.converged, "{report:?}");
    let rest = scene.mesh().positions();
    // The free end moves down (along the in-plane load), the pinned edge does not move. (Out of plane
    // a membrane without bending has no stiffness where it is compressed, so z is not asserted.)
    let tip = (0..rest.len())
        .max_by(|&a, &b| rest[a].x.total_cmp(&rest[b].x))
        .unwrap();
    assert!(state.x[tip].y < rest[tip].y);
    for (x, x0) in state.x.iter().zip(rest) {
        if x0.x == 0.0 {
            assert_eq!(x, x0);
        }
    }
}

#[test]
fn the_mass_spring_scene_gives_the_same_forces_through_the_baseline_and_the_energy_pipeline() {
    let mut scene = load("mass_spring.toml");
    let baseline = scene
        .baseline()
        .expect("springs-only")
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(load("default.toml").baseline().is_none());
    // A seeded, deformed configuration, at rest.
    let mut x = scene.mesh().positions().to_vec();
    let mut s = 12345u64;
    for p in &mut x {
        for c in p.iter_mut() {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *c += 0.01 * ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
        }
    }
    let state = drape_springs::State::new(x.clone());
    let f_base = baseline.forces(&state).unwrap();
    let masses = scene.model().masses().to_vec();
    let g = scene.model().gravity();
    let (_, grad) = scene.model_mut().potential_mut().gradient(&x).unwrap();
    let mut diff = 0.0f64;
    let mut norm = 0.0f64;
    for v in 0..x.len() {
        for k in 0..3 {
            let f_energy = -grad[3 * v + k] + masses[v] * g[k];
            diff = diff.max((f_energy - f_base[v][k]).abs());
            norm = norm.max(f_base[v][k].abs());
        }
    }
    assert!(
        diff <= 1e-10 * norm,
        "max difference {diff:e} of forces up to {norm:e}"
    );
    assert_eq!(baseline.pins().len(), scene.model().pins().len());
}

#[test]
fn the_default_scene_takes_a_few_steps() {
    let mut scene = load("default.toml");
    let dt = scene.solve().dt.unwrap();
    assert!((scene.solve().duration() - 3.0).abs() < dt);
    let mut integrator = scene.integrator().unwrap();
    let mut state = scene.initial_state();
    for _ in 0..3 {
        let r = integrator
            .step(scene.model_mut(), &mut state, dt)
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(r.converged);
    }
    // The free cloth falls (gravity along -y, the cloth starts horizontal), the pinned corners stay.
    let rest = scene.mesh().positions();
    let mean_dy: f64 = state
        .x
        .iter()
        .zip(rest)
        .map(|(a, b)| a.y - b.y)
        .sum::<f64>()
        / rest.len() as f64;
    assert!(mean_dy < 0.0);
    for (v, (x, x0)) in state.x.iter().zip(rest).enumerate() {
        if scene.model().pins().is_pinned(v) {
            assert_eq!(x, x0);
        }
    }
}

#[test]
fn every_dynamic_example_takes_two_steps() {
    for name in [
        "default.toml",
        "hanging_cloth.toml",
        "wind_flag.toml",
        "cylinder_shell.toml",
        "mass_spring.toml",
        "cloth_on_sphere.toml",
        "cloth_on_table.toml",
    ] {
        let mut scene = load(name);
        let dt = scene.solve().dt.unwrap();
        let mut integrator = scene.integrator().unwrap();
        let mut state = scene.initial_state();
        for _ in 0..2 {
            integrator
                .step(scene.model_mut(), &mut state, dt)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        assert!(
            state.x.iter().all(|p| p.iter().all(|c| c.is_finite())),
            "{name}"
        );
        assert!(state.t > 0.0);
    }
}

/// The tablecloth lands within ten steps (it falls 2 cm; at 1/60 s it has fallen 14 cm unhindered by then):
/// the barrier holds every vertex over the table top above it, and some rest on it.
#[test]
fn the_tablecloth_lands_on_the_table_and_stays_above_its_top() {
    let mut scene = load("cloth_on_table.toml");
    assert_eq!(scene.obstacles().len(), 1);
    let dt = scene.solve().dt.unwrap();
    let mut integrator = scene.integrator().unwrap();
    let mut state = scene.initial_state();
    for _ in 0..10 {
        integrator
            .step(scene.model_mut(), &mut state, dt)
            .unwrap_or_else(|e| panic!("{e}"));
    }
    let over: Vec<f64> = state
        .x
        .iter()
        .filter(|p| p.x.abs() < 0.29 && p.y.abs() < 0.29)
        .map(|p| p.z)
        .collect();
    assert!(!over.is_empty());
    let lowest = over.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(lowest > 0.0, "a vertex over the table is at z = {lowest}");
    assert!(lowest < 1e-3, "nothing rests on the table: lowest {lowest}");
}

#[test]
fn the_explicit_mass_spring_example_steps_below_both_critical_time_steps() {
    let mut scene = load("mass_spring.toml");
    let dt = scene.solve().dt.unwrap();
    let rest = scene.mesh().positions().to_vec();
    let baseline = scene.baseline().unwrap().unwrap();
    let h_springs = baseline.stable_step(&rest).unwrap();
    let h_energy = drape_integrate::critical_time_step(scene.model_mut(), &rest).unwrap();
    assert!(
        dt < h_springs && dt < h_energy,
        "dt {dt}, baseline bound {h_springs}, energy bound {h_energy}"
    );
}
