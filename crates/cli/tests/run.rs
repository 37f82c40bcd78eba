//! `drape run`: the outputs of a dynamic run and of a static solve, read back from disk.

mod common;

use common::*;

/// The default scene's mesh size, read from its own output rather than assumed.
fn check_dynamic_outputs(out: &std::path::Path, steps: u64) -> serde_json::Value {
    let s = summary(out);
    assert_eq!(s["status"], "completed", "{s:#}");
    assert_eq!(s["steps_completed"].as_u64(), Some(steps));
    let every = s["output_every"].as_u64().expect("output_every") as usize;
    assert!(every >= 1);

    // run.pvd lists frame 0, every `every` steps and the last step, each file complete, times
    // increasing.
    let frame_steps: Vec<u64> = (0..=steps)
        .filter(|&k| k % every as u64 == 0 || k == steps)
        .collect();
    let frames = pvd_frames(&out.join("run.pvd"));
    assert_eq!(frames.len(), frame_steps.len());
    for w in frames.windows(2) {
        assert!(w[1].0 > w[0].0, "PVD times increase: {frames:?}");
    }
    let listed: Vec<&str> = frames.iter().map(|(_, f)| f.as_str()).collect();
    let on_disk = std::fs::read_dir(out.join("frames")).unwrap().count();
    assert_eq!(on_disk, frames.len(), "no unlisted frame files");

    // One energy record per output step, at the frames' steps and times.
    let energies = s["energies"].as_array().unwrap();
    assert_eq!(energies.len(), frames.len());
    let summary_frames = s["frames"].as_array().unwrap();
    for (k, ((t, file), e)) in frames.iter().zip(energies).enumerate() {
        assert_eq!(e["step"].as_u64(), Some(frame_steps[k]));
        let te = e["time"].as_f64().unwrap();
        assert!((te - t).abs() <= 1e-12 * t.abs().max(1.0));
        assert_eq!(summary_frames[k]["file"].as_str(), Some(file.as_str()));
        let kinetic = e["kinetic"].as_f64().unwrap();
        assert!(kinetic >= 0.0 && kinetic.is_finite());
        let potential = e["potential"].as_object().unwrap();
        assert!(!potential.is_empty());
        let sum: f64 = kinetic + potential.values().map(|v| v.as_f64().unwrap()).sum::<f64>();
        let total = e["total"].as_f64().unwrap();
        assert!((sum - total).abs() <= 1e-12 * total.abs().max(1.0));
    }
    // The cloth was at rest at step 0 and moves afterwards.
    assert_eq!(energies[0]["kinetic"].as_f64(), Some(0.0));
    assert!(energies.last().unwrap()["kinetic"].as_f64().unwrap() > 0.0);

    // Every frame has the mesh's points, and final.vtu is the last frame's state with a displacement.
    let first = Vtu::read(&out.join(listed[0]));
    let last = Vtu::read(&out.join(listed[listed.len() - 1]));
    let fin = Vtu::read(&out.join("final.vtu"));
    assert_eq!(fin.points.len(), first.points.len());
    assert_eq!(fin.cells, first.cells);
    let u = fin.vectors("displacement");
    for ((p, p0), u) in fin.points.iter().zip(&first.points).zip(&u) {
        for k in 0..3 {
            assert!((p[k] - p0[k] - u[k]).abs() <= 1e-12 * (1.0 + p0[k].abs()));
        }
    }
    assert_eq!(
        fin.points, last.points,
        "final.vtu is the last frame's state"
    );
    s
}

#[test]
fn run_without_a_scene_runs_the_embedded_default_and_reports_where_it_wrote() {
    let cwd = temp_dir("default");
    let steps = 5;
    let o = run(drape()
        .current_dir(&cwd)
        .args(["run", "--steps", &steps.to_string()]));
    assert_exit(&o, 0);
    let out = cwd.join("drape-out/default");
    assert!(
        stdout(&o).contains("drape-out/default"),
        "stdout names the output directory: {}",
        stdout(&o)
    );
    let s = check_dynamic_outputs(&out, steps);
    assert_eq!(s["scene"]["file"], serde_json::Value::Null);
    assert_eq!(s["pipeline"], "energy");
    // The default scene is implicit: Newton iterated on every step.
    assert!(s["newton"]["iterations_total"].as_u64().unwrap() >= steps);
    // at least once per Newton iteration (solver = "cholesky"; more with regularised retries), no CG
    assert!(
        s["newton"]["factorizations"].as_u64().unwrap()
            >= s["newton"]["iterations_total"].as_u64().unwrap(),
        "{:#}",
        s["newton"]
    );
    assert_eq!(s["newton"]["cg_iterations"], 0);
    // and it factored: the linear system says how (24^2 cells, two corners pinned: auto picks AMD)
    let ls = &s["linear_system"];
    assert_eq!(ls["unknowns"].as_u64(), Some(3 * (25 * 25 - 2)), "{ls:#}");
    assert_eq!(ls["ordering"], "amd");
    let (a, l) = (
        ls["matrix_entries"].as_u64().unwrap(),
        ls["factor_entries"].as_u64().unwrap(),
    );
    assert!(l >= a && a > 0, "{ls:#}");
    assert!((ls["factor_mib"].as_f64().unwrap() - l as f64 * 8.0 / 1048576.0).abs() < 1e-9);
    assert!(ls["analysis_seconds"].as_f64().unwrap() > 0.0);
    std::fs::remove_dir_all(&cwd).unwrap();
}

/// Every file under `dir` with its bytes, sorted by path.
fn snapshot(dir: &std::path::Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    files.sort();
    files
}

#[test]
fn a_directory_holding_another_run_is_refused_without_force_and_left_as_it_was() {
    let out = temp_dir("refuse").join("out");
    let scene = scene("default.toml");
    let first = run(drape()
        .args(["run", "--quiet", "--steps", "3", "--out"])
        .arg(&out)
        .arg(&scene));
    assert_exit(&first, 0);
    let before = snapshot(&out);
    // Each of drape's outputs alone marks the directory as another run's.
    for keep in [
        "summary.json",
        "run.pvd",
        "final.vtu",
        "frames",
        "checkpoint.bin",
        "record.bin",
    ] {
        let dir = out.parent().unwrap().join(format!("only-{keep}"));
        std::fs::create_dir_all(dir.join("frames")).unwrap();
        let (from, to) = if keep == "frames" {
            ("frames/frame_000000.vtu", "frames/frame_000000.vtu")
        } else {
            (keep, keep)
        };
        std::fs::copy(out.join(from), dir.join(to)).unwrap();
        let held = snapshot(&dir);
        let o = run(drape()
            .args(["run", "--quiet", "--steps", "2", "--out"])
            .arg(&dir)
            .arg(&scene));
        assert_exit(&o, 2);
        let e = stderr(&o);
        assert!(
            e.contains(&dir.display().to_string())
                && e.contains("--force")
                && e.contains("--out")
                && !e.contains("  "),
            "{keep}: the message names the directory and both fixes: {e}"
        );
        assert_eq!(snapshot(&dir), held, "{keep}: nothing was touched");
    }
    let o = run(drape()
        .args(["run", "--quiet", "--steps", "2", "--out"])
        .arg(&out)
        .arg(&scene));
    assert_exit(&o, 2);
    assert_eq!(snapshot(&out), before, "the earlier run is intact");
    std::fs::remove_dir_all(out.parent().unwrap()).unwrap();
}

#[test]
fn a_directory_with_only_other_files_is_used_and_they_are_kept() {
    let out = temp_dir("foreign").join("out");
    std::fs::create_dir_all(out.join("frames")).unwrap();
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    std::fs::write(out.join("frames/sketch.vtu"), b"also mine").unwrap();
    let o = run(drape()
        .args(["run", "--quiet", "--steps", "2", "--out"])
        .arg(&out)
        .arg(scene("default.toml")));
    assert_exit(&o, 0);
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
    assert_eq!(
        std::fs::read(out.join("frames/sketch.vtu")).unwrap(),
        b"also mine"
    );
    assert_eq!(summary(&out)["status"], "completed");
    std::fs::remove_dir_all(out.parent().unwrap()).unwrap();
}

#[test]
fn force_replaces_another_run_leaving_no_stale_frames_and_keeping_other_files() {
    let out = temp_dir("rerun").join("out");
    let scene = scene("default.toml");
    let first = run(drape()
        .args(["run", "--quiet", "--steps", "8", "--out"])
        .arg(&out)
        .arg(&scene));
    assert_exit(&first, 0);
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    let second = run(drape()
        .args(["run", "--quiet", "--force", "--steps", "2", "--out"])
        .arg(&out)
        .arg(&scene));
    assert_exit(&second, 0);
    std::fs::remove_file(out.join("notes.txt")).unwrap();
    check_dynamic_outputs(&out, 2);
    // a static run in its place writes no frames and leaves no empty frames/ folder; a user's file in
    // frames/ keeps the folder (and the file)
    let membrane = common::scene("membrane_static.toml");
    let static_run = |out: &std::path::Path| {
        run(drape()
            .args(["run", "--quiet", "--force", "--out"])
            .arg(out)
            .arg(&membrane))
    };
    assert_exit(&static_run(&out), 0);
    assert!(!out.join("frames").exists(), "an empty frames/ was left");
    assert!(out.join("final.vtu").is_file() && out.join("summary.json").is_file());
    let first = run(drape()
        .args(["run", "--quiet", "--force", "--steps", "2", "--out"])
        .arg(&out)
        .arg(&scene));
    assert_exit(&first, 0);
    std::fs::write(out.join("frames").join("mine.txt"), b"mine").unwrap();
    assert_exit(&static_run(&out), 0);
    let left: Vec<_> = std::fs::read_dir(out.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["mine.txt"], "only the user's file stays in frames/");
    std::fs::remove_dir_all(out.parent().unwrap()).unwrap();
}

#[test]
fn quiet_prints_nothing_on_success() {
    let out = temp_dir("quiet").join("out");
    let o = run(drape()
        .args(["run", "--quiet", "--steps", "2", "--out"])
        .arg(&out)
        .arg(scene("default.toml")));
    assert_exit(&o, 0);
    assert_eq!(stdout(&o), "");
    assert_eq!(stderr(&o), "");
    assert!(out.join("summary.json").is_file());
    std::fs::remove_dir_all(out.parent().unwrap()).unwrap();
}

#[test]
fn membrane_static_sags_down_and_pinned_vertices_stay() {
    let out = temp_dir("static").join("sag");
    let o = run(drape()
        .args(["run", "--quiet"])
        .arg(scene("membrane_static.toml"))
        .arg("--out")
        .arg(&out));
    assert_exit(&o, 0);
    let s = summary(&out);
    assert_eq!(s["status"], "completed", "{s:#}");
    assert_eq!(s["pipeline"], "static");
    let r = &s["static_report"];
    assert!(r.is_object(), "{s:#}");
    // adaptive load stepping from the full load: every accepted increment carried it to 1
    assert_eq!(r["load_fraction"], 1.0, "{r:#}");
    assert!(
        r["load_steps"].as_u64().unwrap() >= 1 && r["load_cuts"].as_u64().is_some(),
        "{r:#}"
    );
    assert!(r["factorizations"].as_u64().unwrap() >= r["newton_iterations"].as_u64().unwrap());
    assert_eq!(r["cg_iterations"], 0);
    assert_eq!(s["newton"]["factorizations"], r["factorizations"]);
    assert_eq!(
        s["linear_system"]["unknowns"].as_u64(),
        Some(3 * (13 * 7 - 7)),
        "{s:#}"
    );
    assert!(!out.join("run.pvd").exists() && !out.join("frames").exists());

    let fin = Vtu::read(&out.join("final.vtu"));
    assert_eq!(fin.points.len(), 13 * 7);
    let u = fin.vectors("displacement");
    let scale = u
        .iter()
        .map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
        .fold(0.0, f64::max);
    assert!(scale > 0.0, "the membrane moved");
    // Gravity is -y: the displacement points down on the whole, and no vertex rises noticeably.
    let mean_y: f64 = u.iter().map(|d| d[1]).sum::<f64>() / u.len() as f64;
    assert!(mean_y < 0.0, "mean vertical displacement {mean_y}");
    assert!(u.iter().all(|d| d[1] <= 1e-9 * scale));
    // Pinned vertices: the scene's own info lists how many DOFs are pinned; exactly those vertices
    // have zero displacement.
    let info = run(drape().arg("info").arg(scene("membrane_static.toml")));
    assert_exit(&info, 0);
    let pinned_dofs = number_after(&stdout(&info), "pinned DOFs");
    let fixed = u.iter().filter(|d| d.iter().all(|c| *c == 0.0)).count();
    assert!(pinned_dofs > 0.0);
    assert_eq!(
        3 * fixed,
        pinned_dofs as usize,
        "zero displacement exactly at the pins"
    );
    std::fs::remove_dir_all(out.parent().unwrap()).unwrap();
}

/// The first number on the line of `text` containing `label`.
pub fn number_after(text: &str, label: &str) -> f64 {
    let line = text
        .lines()
        .find(|l| l.contains(label))
        .unwrap_or_else(|| panic!("no line with {label:?} in\n{text}"));
    let rest = &line[line.find(label).unwrap() + label.len()..];
    rest.split(|c: char| !(c.is_ascii_digit() || ".eE+-".contains(c)))
        .find_map(|t| t.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no number after {label:?} in {line:?}"))
}

/// The default scene with `[output] format = "FORMAT"` (or none), written to `dir`.
fn default_scene_in(dir: &std::path::Path, format: Option<&str>) -> std::path::PathBuf {
    let text = std::fs::read_to_string(scene("default.toml")).unwrap();
    assert!(
        text.contains("[output]\n"),
        "default.toml has an [output] table"
    );
    let text = match format {
        Some(f) => text.replacen("[output]\n", &format!("[output]\nformat = \"{f}\"\n"), 1),
        None => text,
    };
    write_scene(dir, &format!("{}.toml", format.unwrap_or("unset")), &text)
}

#[test]
fn every_vtu_of_a_run_is_in_the_scenes_output_format_binary_by_default() {
    let dir = temp_dir("formats");
    let steps = 3;
    let mut finals = Vec::new();
    for (format, array_format, compressor) in [
        (None, "appended", None),
        (Some("ascii"), "ascii", None),
        (Some("binary"), "appended", None),
        (
            Some("binary-zlib"),
            "appended",
            Some("vtkZLibDataCompressor"),
        ),
    ] {
        let out = dir.join(format!("out-{}", format.unwrap_or("unset")));
        let o = run(drape()
            .arg("run")
            .arg(default_scene_in(&dir, format))
            .args(["--quiet", "--steps", &steps.to_string(), "--out"])
            .arg(&out));
        assert_exit(&o, 0);
        check_dynamic_outputs(&out, steps);
        let mut files: Vec<_> = pvd_frames(&out.join("run.pvd"))
            .into_iter()
            .map(|(_, f)| out.join(f))
            .collect();
        files.push(out.join("final.vtu"));
        for f in &files {
            let vtu = Vtu::read(f);
            assert_eq!(
                (vtu.array_format.as_str(), vtu.compressor.as_deref()),
                (array_format, compressor),
                "{format:?}: {}",
                f.display()
            );
        }
        finals.push((format, Vtu::read(&out.join("final.vtu"))));
    }
    // The runs are the same computation; each format carries its numbers exactly.
    let (_, ascii) = &finals[1];
    for (format, vtu) in &finals {
        assert_eq!(vtu.points, ascii.points, "{format:?}");
        assert_eq!(vtu.fields, ascii.fields, "{format:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A 1 m x 0.5 m StVK sheet pinned along x = 0 under in-plane gravity, `[solve] linear = true`; with
/// `plane` every vertex's z is held too (the plane-stress problem).
fn linear_membrane_scene(plane: bool) -> String {
    let z_pins = if plane {
        "[[pin]]\nwhere = \"z == 0.0\"\ncomponents = [\"z\"]\n"
    } else {
        ""
    };
    format!(
        "[mesh]\ngrid = {{ size = [1.0, 0.5], cells = [8, 4], diagonal = \"ij\", plane = \"xy\" }}\n\
         [mass]\ndensity = 0.02\n\
         [[energy]]\nkind = \"stvk\"\nyoung = 500.0\npoisson = 0.25\nthickness = 0.02\n\
         [[pin]]\nwhere = \"x <= 0.0\"\n{z_pins}\
         [load]\ngravity = [0.0, -5.0, 0.0]\n\
         [solve]\nkind = \"static\"\nlinear = true\n"
    )
}

#[test]
fn a_linear_static_run_is_one_solve_and_a_mechanism_fails_naming_the_fix() {
    let dir = temp_dir("linear");
    // writes the scene and runs it into dir/NAME; the output and the run's output directory
    let run_linear = |name: &str, plane: bool| {
        let scene = dir.join(format!("{name}.toml"));
        std::fs::write(&scene, linear_membrane_scene(plane)).unwrap();
        let out = dir.join(name);
        let o = run(drape()
            .args(["run", "--quiet"])
            .arg(&scene)
            .arg("--out")
            .arg(&out));
        (o, out)
    };
    let (o, out) = run_linear("plane", true);
    assert_exit(&o, 0);
    let s = summary(&out);
    let r = &s["static_report"];
    assert_eq!(s["status"], "completed", "{s:#}");
    assert_eq!(r["linear"], true, "{r:#}");
    assert_eq!(
        (
            r["newton_iterations"].as_u64(),
            r["factorizations"].as_u64()
        ),
        (Some(1), Some(1)),
        "{r:#}"
    );
    // 2 unknowns per free vertex: 9 x 5 vertices, 5 of them on the pinned edge
    assert_eq!(
        s["linear_system"]["unknowns"].as_u64(),
        Some(2 * 40),
        "{s:#}"
    );
    // the finite load is some way from linear: the nonlinear residual at the answer says how far
    assert!(r["residual"].as_f64().unwrap() > 1e-3, "{r:#}");
    let fin = Vtu::read(&out.join("final.vtu"));
    assert!(fin.points.iter().all(|p| p[2] == 0.0));

    let (o, out) = run_linear("mechanism", false);
    assert_exit(&o, 1);
    let err = stderr(&o);
    assert!(
        err.contains("not positive definite") && err.contains("components = [\"z\"]"),
        "{err}"
    );
    assert!(!out.join("final.vtu").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The default scene at 12^2 cells with `solve_keys` added to `[solve]`.
fn default_scene_with(solve_keys: &str) -> String {
    let text = include_str!("../../../docs/scenes/default.toml")
        .replace("cells = [24, 24]", "cells = [12, 12]")
        .replace("duration = 3.0\n", &format!("duration = 3.0\n{solve_keys}"));
    assert!(text.contains(solve_keys) && text.contains("[12, 12]"));
    text
}

#[test]
fn the_iterative_path_and_auto_report_what_ran_and_a_starved_cg_fails_by_name() {
    let dir = temp_dir("pcg");
    let go = |name: &str, keys: &str| {
        let scene = dir.join(format!("{name}.toml"));
        std::fs::write(&scene, default_scene_with(keys)).unwrap();
        let out = dir.join(name);
        let o = run(drape()
            .args(["run", "--quiet", "--steps", "4"])
            .arg(&scene)
            .arg("--out")
            .arg(&out));
        (o, out)
    };
    let final_u = |out: &std::path::Path| Vtu::read(&out.join("final.vtu")).vectors("displacement");

    let (o, chol) = go("cholesky", "");
    assert_exit(&o, 0);
    let (o, pcg) = go("pcg", "solver = \"pcg\"\n");
    assert_exit(&o, 0);
    let s = summary(&pcg);
    let ls = &s["linear_system"];
    assert_eq!(ls["solver"], "pcg", "{ls:#}");
    assert_eq!(ls["preconditioner"], "component-factor", "{ls:#}");
    // the preconditioner's factor is on the node graph: one unknown per free vertex
    assert_eq!(ls["unknowns"].as_u64(), Some(13 * 13 - 2), "{ls:#}");
    assert!(
        s["newton"]["cg_iterations"].as_u64().unwrap() > 0,
        "{:#}",
        s["newton"]
    );
    let (a, b) = (final_u(&chol), final_u(&pcg));
    let moved = a.iter().map(|p| p[1].abs()).fold(0.0, f64::max);
    assert!(moved > 1e-3, "the cloth fell ({moved})");
    let d = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(d < 1e-5 * moved, "pcg and cholesky differ by {d:e}");

    // auto with room picks Cholesky; with a tiny budget PCG; and says why
    for (budget, picked) in [("1000.0", "cholesky"), ("1e-6", "pcg")] {
        let (o, out) = go(
            &format!("auto-{picked}"),
            &format!("solver = \"auto\"\nmemory_budget = {budget}\n"),
        );
        assert_exit(&o, 0);
        let s = summary(&out);
        let auto = &s["linear_system"]["auto"];
        assert_eq!(auto["picked"], picked, "{auto:#}");
        assert_eq!(s["linear_system"]["solver"], picked, "{auto:#}");
        assert_eq!(
            auto["budget_gb"].as_f64(),
            budget.parse::<f64>().ok(),
            "{auto:#}"
        );
        assert!(
            auto["predicted_factor_mib"].as_f64().unwrap() > 0.0,
            "{auto:#}"
        );
    }

    // a CG that runs out of iterations is a failed run naming the fix, not a converged step
    let (o, out) = go(
        "starved",
        "solver = \"pcg\"\npreconditioner = \"jacobi\"\npcg_max_iterations = 1\n",
    );
    assert_ne!(o.status.code(), Some(0));
    let err = String::from_utf8_lossy(&o.stderr);
    for want in ["pcg", "step 0", "pcg_max_iterations"] {
        assert!(err.contains(want), "{want:?} missing from: {err}");
    }
    assert!(
        !out.join("final.vtu").exists(),
        "no final state from a failed step"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
