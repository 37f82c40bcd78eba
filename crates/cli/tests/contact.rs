//! `drape run` and `drape info` on scenes with obstacles: the `contact-force` field, the contact figures
//! of summary.json (whole run, per frame, static solve), resumed runs, and what is refused before
//! anything is written (a cloth that starts inside an obstacle, `contact-force` without obstacles,
//! `--baseline` with obstacles).

mod common;

use std::path::{Path, PathBuf};

use common::*;

/// A 0.6 m square cloth (8 x 8 cells) `gap` m above a sphere of radius 0.25 m at the origin, dropped
/// under gravity with backward Euler (dt 0.01 s), frames every 5 steps; `extra` is appended (more
/// obstacles, friction).
fn drop_scene(gap: f64, friction: f64, fields: &str, extra: &str) -> String {
    format!(
        r#"description = "a cloth dropped on a sphere"
[mesh]
grid = {{ size = [0.6, 0.6], cells = [8, 8], origin = [-0.3, -0.3, {z}] }}
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 5.0e5
poisson = 0.3
thickness = 1.0e-3
[[energy]]
kind = "hinge"
young = 5.0e5
poisson = 0.3
thickness = 1.0e-3
[[obstacle]]
kind = "sphere"
centre = [0.0, 0.0, 0.0]
radius = 0.25
friction = {friction}
{extra}
[contact]
distance = 1e-3
[load]
gravity = [0.0, 0.0, -9.81]
drag = 0.002
[solve]
kind = "backward-euler"
dt = 0.01
duration = 0.3
[output]
every = 5
fields = [{fields}]
"#,
        z = 0.25 + gap
    )
}

fn write(dir: &Path, text: &str) -> PathBuf {
    write_scene(dir, "scene.toml", text)
}

/// Panics unless nothing but the scene file is in `dir` (no output directory, no stray file).
fn assert_only_the_scene_in(dir: &Path) {
    let entries: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(entries, ["scene.toml"], "{entries:?}");
}

/// The 1-based line and column of the first `needle` in `text`.
fn line_col(text: &str, needle: &str) -> (usize, usize) {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle} in the scene"));
    let before = &text[..at];
    (
        before.matches('\n').count() + 1,
        before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1,
    )
}

#[test]
fn a_cloth_that_starts_inside_a_sphere_is_refused_at_the_obstacle_and_nothing_is_written() {
    let dir = temp_dir("contact-inside");
    // the sphere's centre is inside the cloth's square, 0.02 m under its plane: the middle vertices
    // are inside the ball
    let text = drop_scene(-0.02, 0.0, r#""displacement""#, "");
    let scene = write(&dir, &text);
    let out = dir.join("out");
    let o = run(drape().arg("run").arg(&scene).arg("--out").arg(&out));
    assert_exit(&o, 2);
    let err = stderr(&o);
    let (line, col) = line_col(&text, "[[obstacle]]");
    let place = format!("{}:{line}:{col}: ", scene.display());
    assert!(err.starts_with(&format!("drape: error: {place}")), "{err}");
    assert!(err.contains("obstacle[0] (sphere)"), "{err}");
    assert!(
        err.contains("move the cloth or the obstacle apart"),
        "{err}"
    );
    assert!(!out.exists(), "no output directory");
    assert_only_the_scene_in(&dir);
    // `drape info` and `drape check` read the same scene and refuse it the same way
    for cmd in ["info", "check"] {
        let o = run(drape().arg(cmd).arg(&scene));
        assert_exit(&o, 2);
        assert!(stderr(&o).contains(&place), "{cmd}: {}", stderr(&o));
    }
    assert_only_the_scene_in(&dir);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn contact_force_without_obstacles_is_refused_at_the_fields_entry_and_nothing_is_written() {
    let dir = temp_dir("contact-no-obstacle");
    let text = std::fs::read_to_string(scene("default.toml")).unwrap();
    let (start, end) = (text.find("[output]").unwrap(), text.len());
    let text = format!(
        "{}[output]\nevery = 2\nfields = [\"displacement\",\n          \"contact-force\"]\n",
        &text[..start]
    );
    assert!(text.len() < end + 200 && !text.contains("[[obstacle]]"));
    let scene = write(&dir, &text);
    let out = dir.join("out");
    let o = run(drape().arg("run").arg(&scene).arg("--out").arg(&out));
    assert_exit(&o, 2);
    let err = stderr(&o);
    let (line, col) = line_col(&text, "\"contact-force\"");
    assert!(
        err.starts_with(&format!(
            "drape: error: {}:{line}:{col}: `output.fields`",
            scene.display()
        )),
        "{err}"
    );
    assert!(err.contains("add an [[obstacle]]"), "{err}");
    assert!(err.contains("remove \"contact-force\""), "{err}");
    assert!(
        !err.contains("  "),
        "one paragraph, no runs of spaces: {err}"
    );
    assert!(!out.exists());
    assert_only_the_scene_in(&dir);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_mass_spring_baseline_refuses_a_scene_with_obstacles() {
    let dir = temp_dir("contact-baseline");
    let text = std::fs::read_to_string(scene("mass_spring.toml"))
        .unwrap()
        .replace("kind = \"symplectic-euler\"", "kind = \"backward-euler\"");
    assert!(text.contains("backward-euler"));
    let text = format!(
        "{text}\n[[obstacle]]\nkind = \"plane\"\npoint = [0.0, -5.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\n\
         [contact]\ndistance = 1e-3\n"
    );
    let scene = write(&dir, &text);
    let out = dir.join("out");
    let o = run(drape()
        .args(["run", "--baseline", "--steps", "2"])
        .arg(&scene)
        .arg("--out")
        .arg(&out));
    assert_exit(&o, 2);
    let err = stderr(&o);
    assert!(
        err.contains("--baseline") && err.contains("no contact"),
        "{err}"
    );
    assert!(err.contains("1 [[obstacle]]"), "{err}");
    assert!(
        !err.contains("  "),
        "one paragraph, no runs of spaces: {err}"
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_drop_on_a_sphere_writes_radial_contact_forces_and_its_contact_figures() {
    let dir = temp_dir("contact-drop");
    let scene = write(
        &dir,
        &drop_scene(0.02, 0.0, r#""displacement", "force", "contact-force""#, ""),
    );
    let out = dir.join("out");
    let o = run(drape()
        .args(["run", "-q"])
        .arg(&scene)
        .arg("--out")
        .arg(&out));
    assert_exit(&o, 0);
    let s = summary(&out);
    assert_eq!(s["status"], "completed");

    // every frame and final.vtu carry the field; the initial frame's is zero (no step has set the
    // barrier's stiffness yet), the last one pushes the cloth off the sphere, radially (frictionless)
    let frames = pvd_frames(&out.join("run.pvd"));
    assert_eq!(frames.len(), 7);
    let first = Vtu::read(&out.join(&frames[0].1));
    assert!(
        first
            .vectors("contact-force")
            .iter()
            .all(|f| *f == [0.0; 3])
    );
    let fin = Vtu::read(&out.join("final.vtu"));
    let names: Vec<&str> = fin.fields.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["displacement", "force", "contact-force"]);
    let (mut touching, mut free) = (0, 0);
    for (p, f) in fin.points.iter().zip(fin.vectors("contact-force")) {
        let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        if r - 0.25 > 1e-3 {
            // beyond the activation distance: no barrier, exactly
            assert_eq!(f, [0.0; 3], "vertex at distance {}", r - 0.25);
            free += 1;
        } else if norm > 0.0 {
            let radial = (f[0] * p[0] + f[1] * p[1] + f[2] * p[2]) / (norm * r);
            assert!(
                radial > 1.0 - 1e-9,
                "contact force not along the normal: {radial}"
            );
            touching += 1;
        }
    }
    assert!(
        touching >= 4 && free > 0,
        "{touching} touching, {free} free"
    );

    // the run's figures are the fold of the frames' (each over the steps since the previous frame)
    let c = &s["contact"];
    let energies = s["energies"].as_array().unwrap();
    assert!(energies[0]["contact"].is_null(), "no step before frame 0");
    let per: Vec<&serde_json::Value> = energies[1..].iter().map(|e| &e["contact"]).collect();
    let u = |v: &serde_json::Value, k: &str| v[k].as_u64().unwrap();
    assert_eq!(c["steps"].as_u64(), Some(30));
    assert_eq!(
        u(c, "active_max"),
        per.iter().map(|p| u(p, "active_max")).max().unwrap()
    );
    assert!(u(c, "active_max") >= touching as u64);
    assert_eq!(
        u(c, "bounded_line_searches"),
        per.iter()
            .map(|p| u(p, "bounded_line_searches"))
            .sum::<u64>()
    );
    assert_eq!(
        u(c, "kappa_raises"),
        per.iter().map(|p| u(p, "kappa_raises")).sum::<u64>()
    );
    let dmin = per
        .iter()
        .filter_map(|p| p["min_distance"].as_f64())
        .fold(f64::INFINITY, f64::min);
    let d = c["min_distance"].as_f64().unwrap();
    assert_eq!(d, dmin);
    assert!(
        d > 0.0 && d < 1e-3,
        "the cloth came within reach and stayed outside: {d}"
    );
    assert_eq!(c["kappa_last"], per.last().unwrap()["kappa"]);
    let (kmin, kmax) = (
        c["kappa_min"].as_f64().unwrap(),
        c["kappa_max"].as_f64().unwrap(),
    );
    for k in ["kappa_first", "kappa_last"] {
        let v = c[k].as_f64().unwrap();
        assert!(kmin <= v && v <= kmax && kmin > 0.0, "{k} {v}");
    }
    let mean = c["active_mean"].as_f64().unwrap();
    assert!(mean > 0.0 && mean <= u(c, "active_max") as f64);
    // the last frame's count is the contacts at the final state
    assert_eq!(u(per.last().unwrap(), "active"), {
        let f = fin.vectors("contact-force");
        f.iter().filter(|f| **f != [0.0; 3]).count() as u64
    });
    if u(c, "bounded_line_searches") > 0 {
        let b = c["smallest_bound"].as_f64().unwrap();
        assert!(b > 0.0 && b < 1.0);
    }
    // the contact force is part of the total force: where the cloth is free of contact they differ
    // by nothing, and at a contact the total is smaller than the gravity-free contact push
    let total = fin.vectors("force");
    assert!(
        total
            .iter()
            .zip(fin.vectors("contact-force"))
            .any(|(t, f)| f[2] > 0.0 && t[2] < f[2])
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scene_without_obstacles_has_null_contact_figures() {
    let dir = temp_dir("contact-none");
    let out = dir.join("out");
    let o = run(drape()
        .args(["run", "-q", "--steps", "2"])
        .arg(scene("default.toml"))
        .arg("--out")
        .arg(&out));
    assert_exit(&o, 0);
    let s = summary(&out);
    assert!(s["contact"].is_null(), "{}", s["contact"]);
    assert!(s.as_object().unwrap().contains_key("contact"));
    for e in s["energies"].as_array().unwrap() {
        assert!(e["contact"].is_null());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_resumed_contact_run_ends_in_the_same_state_with_the_same_figures() {
    let dir = temp_dir("contact-resume");
    // friction and a rising plane: lagged friction and a moving obstacle across the checkpoint
    let plane = "[[obstacle]]\nkind = \"plane\"\npoint = [0.0, 0.0, -0.3]\nnormal = [0.0, 0.0, 1.0]\n\
                 velocity = [0.0, 0.0, 0.1]";
    let scene = write(
        &dir,
        &drop_scene(0.005, 0.3, r#""displacement", "contact-force""#, plane),
    );
    let (whole, parts) = (dir.join("whole"), dir.join("parts"));
    let run_to = |out: &Path, steps: u64| {
        run(drape()
            .args(["run", "-q", "--steps", &steps.to_string()])
            .arg(&scene)
            .arg("--out")
            .arg(out))
    };
    assert_exit(&run_to(&whole, 20), 0);
    assert_exit(&run_to(&parts, 10), 0);
    let o = run(drape()
        .args(["run", "-q", "--resume"])
        .arg(&parts)
        .args(["--steps", "20"]));
    assert_exit(&o, 0);
    let (a, b) = (summary(&whole), summary(&parts));
    assert_eq!(b["resumed_from_step"].as_u64(), Some(10));
    assert_eq!(
        std::fs::read(whole.join("final.vtu")).unwrap(),
        std::fs::read(parts.join("final.vtu")).unwrap(),
        "final.vtu byte for byte"
    );
    assert!(a["contact"]["active_max"].as_u64().unwrap() > 0);
    assert_eq!(a["contact"], b["contact"]);
    let contacts = |s: &serde_json::Value| -> Vec<serde_json::Value> {
        s["energies"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["contact"].clone())
            .collect()
    };
    assert_eq!(contacts(&a), contacts(&b));
    // the friction term acted (the cloth slid on the sphere under a lagged normal force)
    assert!(
        a["energies"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["potential"]["friction"]
                .as_f64()
                .is_some_and(|f| f != 0.0)),
        "friction did work"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_static_solve_against_a_sphere_reports_its_contact_figures() {
    let dir = temp_dir("contact-static");
    let text = r#"[mesh]
grid = { size = [1.0, 1.0], cells = [6, 6], origin = [-0.5, -0.5, 0.0] }
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 1.0e4
poisson = 0.3
thickness = 1.0e-3
[[pin]]
corners = ["x0y0", "x1y0", "x0y1", "x1y1"]
[[obstacle]]
kind = "sphere"
centre = [0.0, 0.0, -0.32]
radius = 0.3
[contact]
distance = 1e-3
[load]
gravity = [0.0, 0.0, -9.81]
[solve]
kind = "static"
load_steps = 2
[output]
fields = ["displacement", "contact-force"]
"#;
    let scene = write(&dir, text);
    let out = dir.join("out");
    let o = run(drape()
        .args(["run", "-q"])
        .arg(&scene)
        .arg("--out")
        .arg(&out));
    assert_exit(&o, 0);
    let s = summary(&out);
    let c = &s["static_report"]["contact"];
    assert!(c["active"].as_u64().unwrap() > 0, "{c}");
    assert!(c["min_distance"].as_f64().unwrap() < 1e-3);
    assert_eq!(s["energies"][0]["contact"], *c);
    assert_eq!(s["contact"]["steps"].as_u64(), Some(1));
    assert_eq!(s["contact"]["active_max"], c["active_max"]);
    assert_eq!(s["contact"]["kappa_last"], c["kappa"]);
    // the sphere holds the sagging middle up: its push is upward, where the cloth touches it
    let fin = Vtu::read(&out.join("final.vtu"));
    let f = fin.vectors("contact-force");
    let up: f64 = f.iter().map(|f| f[2]).sum();
    assert!(up > 0.0);
    assert_eq!(
        f.iter().filter(|f| **f != [0.0; 3]).count() as u64,
        c["active"].as_u64().unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn info_lists_every_obstacle_with_its_shape_friction_motion_and_the_contact_parameters() {
    let dir = temp_dir("contact-info");
    // a mesh obstacle: a 2 x 1 m rectangle of two triangles under the cloth
    std::fs::write(
        dir.join("floor.obj"),
        "v -1 -0.5 -0.4\nv 1 -0.5 -0.4\nv 1 0.5 -0.4\nv -1 0.5 -0.4\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    let extra = "[[obstacle]]\nkind = \"plane\"\npoint = [0.0, 0.0, -1.0]\nnormal = [0.0, 0.0, 2.0]\n\
                 velocity = [0.0, 0.0, 0.5]\n\
                 [[obstacle]]\nkind = \"mesh\"\nobj = \"floor.obj\"\ntranslate = [0.0, 0.0, 0.1]\n\
                 rotate = { axis = [0.0, 0.0, 1.0], centre = [0.0, 0.0, 0.0], angular_velocity = 0.5 }";
    let text = drop_scene(0.02, 0.4, r#""displacement""#, extra).replace(
        "distance = 1e-3",
        "distance = 2e-3\nthickness = 1e-4\nstiffness = 1e3",
    );
    let scene = write(&dir, &text);
    let o = run(drape().arg("info").arg(&scene));
    assert_exit(&o, 0);
    let out = stdout(&o);
    for line in [
        "  obstacles: 3",
        "    - obstacle[0] (sphere): centre [0, 0, 0] m, radius 0.25 m; friction 0.4; fixed",
        "    - obstacle[1] (plane): point [0, 0, -1] m, normal [0, 0, 1]; friction 0; moving at [0, 0, 0.5] m/s",
        "    - obstacle[2] (mesh): 2 triangles, 4 vertices, bounding box [-1, -0.5, -0.30000000000000004] .. \
         [1, 0.5, -0.30000000000000004] m; friction 0; rotating at 0.5 rad/s about axis [0, 0, 1] through [0, 0, 0] m",
        "  contact: distance 0.002 m, thickness 0.0001 m, stiffness 1000, friction_velocity 0.001 m/s, \
         friction_iterations 1, projection clamp",
        "    - contact (method ad,",
        "    - friction (method ad,",
    ] {
        assert!(out.contains(line), "missing {line:?} in\n{out}");
    }
    // a scene without obstacles says so
    let o = run(drape().arg("info").arg(common::scene("default.toml")));
    assert!(stdout(&o).contains("  obstacles: none\n"), "{}", stdout(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_pin_driven_into_an_obstacle_fails_the_run_like_any_failed_step() {
    let dir = temp_dir("contact-pin");
    // a corner pinned and pushed down at 0.1 m/s onto a floor 2 mm below: inadmissible in the 2nd step
    let text = r#"[mesh]
grid = { size = [0.5, 0.5], cells = [4, 4], origin = [-0.25, -0.25, 0.002] }
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 1.0e5
poisson = 0.3
thickness = 1.0e-3
[[pin]]
corners = ["x0y0"]
velocity = [0.0, 0.0, -0.1]
[[obstacle]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[contact]
distance = 1e-3
[load]
gravity = [0.0, 0.0, -9.81]
[solve]
kind = "backward-euler"
dt = 0.01
duration = 0.1
"#;
    let scene = write(&dir, text);
    let out = dir.join("out");
    let o = run(drape()
        .args(["run", "-q"])
        .arg(&scene)
        .arg("--out")
        .arg(&out));
    assert_exit(&o, 1);
    assert!(stderr(&o).contains("not admissible"), "{}", stderr(&o));
    let s = summary(&out);
    let status = s["status"].as_str().unwrap();
    assert!(
        status.starts_with("failed: ") && status.contains("pin"),
        "{status}"
    );
    assert!(s["final_state"].is_null() && !out.join("final.vtu").exists());
    // the steps taken before the failure are counted, and their frames are on disk (every step)
    let done = s["steps_completed"].as_u64().unwrap();
    assert!(done < 10);
    assert_eq!(s["contact"]["steps"].as_u64(), Some(done));
    assert_eq!(pvd_frames(&out.join("run.pvd")).len() as u64, done + 1);
    let _ = std::fs::remove_dir_all(&dir);
}
