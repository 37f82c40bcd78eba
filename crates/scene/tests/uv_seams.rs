//! Scenes on meshes with UV seams: a seamed garment loads whatever the rest frame, `rest = "uv"` and
//! Baraff-Witkin take each triangle's rest shape from its own corners' UVs, and what needs UV names the
//! faces at fault when the file's UVs cannot give it.
//!
//! The fixture `validation/scenes/seamed_skirt.obj` (libigl 2.6.3 `igl.writeOBJ`, per-corner `f v/vt`;
//! see `validation/scenes/make_seamed_obj.py`) is a tube of radius 0.2 m and length 0.3 m along z, two
//! flat panels of 8 x 6 cells stitched along two UV seams, UV in metres.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use drape_energy::PlaneStress;
use drape_scene::Scene;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../validation/scenes")
}

fn skirt_scene(energies: &str) -> Result<Scene, String> {
    skirt_scene_with(energies, "")
}

fn skirt_scene_with(energies: &str, mesh_extra: &str) -> Result<Scene, String> {
    let text = format!(
        r#"
[mesh]
obj = "seamed_skirt.obj"
{mesh_extra}
[mass]
density = 0.2
{energies}
[[pin]]
where = "z >= 0.3"
[load]
gravity = [0.0, 0.0, -9.81]
[solve]
kind = "backward-euler"
dt = 0.01
steps = 3
"#
    );
    Scene::from_str(&text, "skirt.toml", &fixtures()).map_err(|e| e.to_string())
}

const STVK: &str = r#"
[[energy]]
kind = "stvk"
young = 1.0e6
poisson = 0.4
thickness = 1.0e-3
"#;

fn stvk_uv() -> String {
    format!("{STVK}rest = \"uv\"\n")
}

const BW: &str = r#"
[[energy]]
kind = "baraff-witkin"
young = 1.0e6
poisson = 0.4
thickness = 1.0e-3
[[energy]]
kind = "hinge"
stiffness = 1.0e-4
"#;

fn rest_energy(scene: &Scene) -> f64 {
    scene
        .model()
        .potential()
        .value(scene.mesh().positions())
        .unwrap()
}

#[test]
fn the_default_flattened_scene_loads_the_seamed_skirt_stress_free() {
    let scene = skirt_scene(STVK).unwrap_or_else(|e| panic!("{e}"));
    let mesh = scene.mesh();
    assert!(mesh.has_uv_seams());
    assert_eq!((mesh.num_vertices(), mesh.num_triangles()), (112, 192));
    let e = rest_energy(&scene);
    assert!(e.abs() < 1e-15, "flattened rest energy {e:e} J");
}

#[test]
fn rest_uv_gives_each_triangle_its_own_panel_pattern_as_rest_shape() {
    // The 3D triangles are chords, the patterns arc length: uniaxial Green strain g = (s^2 - 1)/2 with
    // s = sin(d/2)/(d/2), d = pi/8, on every triangle, over the patterns' area 2 pi R L.
    let scene = skirt_scene(&stvk_uv()).unwrap_or_else(|e| panic!("{e}"));
    let d = PI / 8.0;
    let s = (d / 2.0).sin() / (d / 2.0);
    let g = (s * s - 1.0) / 2.0;
    let (lambda_h, mu_h) = PlaneStress::new("t", 1.0e6, 0.4, 1.0e-3)
        .unwrap()
        .membrane_lame();
    let expected = (mu_h + lambda_h / 2.0) * g * g * 2.0 * PI * 0.2 * 0.3;
    let e = rest_energy(&scene);
    assert!(
        (e - expected).abs() <= 1e-9 * expected,
        "UV rest energy {e:e} J, expected {expected:e} J"
    );
}

#[test]
fn baraff_witkin_steps_the_seamed_skirt_under_gravity() {
    let mut scene = skirt_scene(BW).unwrap_or_else(|e| panic!("{e}"));
    let dt = scene.solve().dt.unwrap();
    let mut integrator = scene.integrator().unwrap();
    let mut state = scene.initial_state();
    for _ in 0..3 {
        let r = integrator
            .step(scene.model_mut(), &mut state, dt)
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(r.converged);
    }
    let rest = scene.mesh().positions();
    assert!(state.x.iter().all(|p| p.iter().all(|c| c.is_finite())));
    let (mut pinned_moved, mut free_dz) = (0.0f64, 0.0);
    for (p, q) in state.x.iter().zip(rest) {
        if q.z >= 0.3 - 1e-9 {
            pinned_moved = pinned_moved.max((p - q).norm());
        } else {
            free_dz += (p.z - q.z) / rest.len() as f64;
        }
    }
    assert_eq!(pinned_moved, 0.0, "the top ring is pinned");
    assert!(
        free_dz < -1e-6,
        "the skirt sags under gravity: mean dz {free_dz:e} m"
    );
}

/// Writes an OBJ file into a fresh folder and returns the folder.
fn with_obj(tag: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("drape-scene-uv-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("m.obj"), text).unwrap();
    dir
}

fn obj_scene(dir: &Path, energies: &str) -> Result<Scene, String> {
    let text = format!(
        "[mesh]\nobj = \"m.obj\"\n[mass]\ndensity = 0.1\n{energies}\n[solve]\nkind = \"backward-euler\"\ndt = 0.01\nsteps = 1\n"
    );
    Scene::from_str(&text, "m.toml", dir).map_err(|e| e.to_string())
}

const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

#[test]
fn a_degenerate_uv_triangle_is_refused_only_where_rest_uv_needs_it_naming_its_face_line() {
    // face on line 9 has collinear UVs (0,0) (1,1) (2,2)
    let dir = with_obj(
        "degenerate",
        &format!("{SQUARE}vt 0 0\nvt 1 0\nvt 1 1\nvt 2 2\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"),
    );
    obj_scene(&dir, STVK).unwrap_or_else(|e| panic!("flattened must load: {e}"));
    let e = obj_scene(&dir, &stvk_uv()).unwrap_err();
    assert!(e.contains("degenerate UV triangle"), "{e}");
    assert!(e.contains("triangle 1 is the face on line 10 of"), "{e}");
    assert!(e.contains("rest = \"flattened\""), "{e}");
    let e = obj_scene(&dir, BW).unwrap_err();
    assert!(e.contains("face on line 10"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn rest_uv_on_a_file_where_some_faces_lack_vt_names_them() {
    let dir = with_obj(
        "partial",
        &format!("{SQUARE}vt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\nf 1 3 4\n"),
    );
    obj_scene(&dir, STVK).unwrap_or_else(|e| panic!("flattened must load: {e}"));
    let e = obj_scene(&dir, &stvk_uv()).unwrap_err();
    assert!(e.contains("no material coordinates"), "{e}");
    assert!(
        e.contains("1 faces give texture coordinates (vt) but 1 give none (the first on line 9)"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
    let dir = with_obj("none", &format!("{SQUARE}f 1 2 3\nf 1 3 4\n"));
    let e = obj_scene(&dir, BW).unwrap_err();
    assert!(e.contains("no face gives texture coordinates"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_old_seam_refusal_is_gone_a_seam_in_a_small_file_loads_for_every_rest_frame() {
    // vertex 1 has UV (0, 0) in the first face and (9, 9) in the second
    let dir = with_obj(
        "seam",
        &format!(
            "{SQUARE}vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt -1 -1\nf 1/1 2/2 3/3\nf 1/5 3/3 4/4\n"
        ),
    );
    for energies in [STVK.to_string(), stvk_uv(), BW.to_string()] {
        let s = obj_scene(&dir, &energies).unwrap_or_else(|e| panic!("{e}"));
        assert!(s.mesh().has_uv_seams());
        assert_eq!(s.mesh().num_vertices(), 4);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn uv_scale_multiplies_every_rest_area_by_its_square_and_sets_the_pattern_size() {
    // The skirt's patterns drawn at half size (uv_scale = 0.5 m per UV unit): rest areas are the UV
    // areas x 0.25, and at the 3D rest positions F = diag(s / k, 1 / k) with k = 0.5 on every triangle.
    let k = 0.5;
    let plain = skirt_scene(&stvk_uv()).unwrap();
    let scaled = skirt_scene_with(&stvk_uv(), "uv_scale = 0.5").unwrap_or_else(|e| panic!("{e}"));
    for t in 0..plain.mesh().num_triangles() {
        let area = |sc: &Scene| {
            let [a, b, c] = sc.mesh().triangle_uv(t).unwrap();
            let (e1, e2) = (b - a, c - a);
            (e1.x * e2.y - e1.y * e2.x).abs() / 2.0
        };
        let (a0, a1) = (area(&plain), area(&scaled));
        assert!(
            (a1 - k * k * a0).abs() <= 1e-15 * a0,
            "triangle {t}: {a1:e} vs {a0:e} x {}",
            k * k
        );
    }
    let d = PI / 8.0;
    let s = (d / 2.0).sin() / (d / 2.0);
    let (g1, g2) = (
        ((s / k).powi(2) - 1.0) / 2.0,
        ((1.0 / k).powi(2) - 1.0) / 2.0,
    );
    let (lambda_h, mu_h) = PlaneStress::new("t", 1.0e6, 0.4, 1.0e-3)
        .unwrap()
        .membrane_lame();
    let psi = mu_h * (g1 * g1 + g2 * g2) + lambda_h / 2.0 * (g1 + g2).powi(2);
    let expected = psi * k * k * 2.0 * PI * 0.2 * 0.3;
    let e = rest_energy(&scaled);
    assert!(
        (e - expected).abs() <= 1e-9 * expected,
        "scaled UV rest energy {e:e} J, expected {expected:e} J"
    );
    for bad in ["uv_scale = 0.0", "uv_scale = -1.0", "uv_scale = nan"] {
        let e = skirt_scene_with(&stvk_uv(), bad).map(|_| ()).unwrap_err();
        assert!(
            e.contains("skirt.toml:4:") && e.contains("mesh.uv_scale"),
            "{bad}: {e}"
        );
        assert!(
            bad.ends_with("nan") || e.contains("metres per UV unit"),
            "{bad}: {e}"
        );
    }
}
