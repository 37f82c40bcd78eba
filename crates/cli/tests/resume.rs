//! `drape run --resume DIR`: a run stopped part way (fewer steps than planned, or Ctrl-C) and continued
//! ends in exactly the state of an uninterrupted run (final.vtu byte for byte: its floats are written
//! in shortest round-trip form, so equal bytes are equal bits), with a summary covering the whole run;
//! every directory that cannot be resumed is refused with exit 2 and left untouched.

mod common;

use std::path::{Path, PathBuf};

use common::*;

/// A small cloth scene with `kind` as integrator: one corner fixed, the other turning about the
/// vertical (a moving pin, so the pins' anchors matter), gravity, drag, frames every 4 steps.
fn scene_text(kind: &str, dt: f64, young: f64) -> String {
    scene_text_with(kind, dt, young, "hinge")
}

/// As [`scene_text`], with `bending` as the bending kind.
fn scene_text_with(kind: &str, dt: f64, young: f64, bending: &str) -> String {
    format!(
        r#"description = "resume test cloth"

[mesh]
grid = {{ size = [1.0, 1.0], cells = [6, 6], diagonal = "alternating", plane = "xz" }}

[mass]
density = 0.2

[[energy]]
kind = "stvk"
young = {young:e}
poisson = 0.3
thickness = 1.0e-3

[[energy]]
kind = "{bending}"
young = {young:e}
poisson = 0.3
thickness = 1.0e-3

[[pin]]
corners = ["x0z1"]

[[pin]]
corners = ["x1z1"]
rotate = {{ axis = [0.0, 1.0, 0.0], centre = [0.5, 0.0, 1.0], angular_velocity = 0.7 }}

[load]
gravity = [0.0, -9.81, 0.0]
drag = 0.002

[solve]
kind = "{kind}"
dt = {dt:e}
duration = 1.0

[output]
every = 4
fields = ["displacement", "velocity"]
"#
    )
}

/// Writes the scene for `kind` into `dir/scene.toml`.
fn write_scene(dir: &Path, kind: &str) -> PathBuf {
    let text = match kind {
        "symplectic-euler" => scene_text(kind, 1e-3, 2e4),
        // the midedge shell: director unknowns in the state, the checkpoint and BDF2's history
        "bdf2-midedge" => scene_text_with("bdf2", 1e-2, 5e5, "midedge-bending"),
        // a step depends on the factor it inherits: the factor is dropped at every checkpoint
        "backward-euler-reused" => scene_text("backward-euler", 1e-2, 5e5).replace(
            "duration = 1.0\n",
            "duration = 1.0\nsolver = \"reused-cholesky\"\n",
        ),
        // the iterative path: CG preconditioned by the component factor, on a midedge shell
        "bdf2-midedge-pcg" => scene_text_with("bdf2", 1e-2, 5e5, "midedge-bending")
            .replace("duration = 1.0\n", "duration = 1.0\nsolver = \"pcg\"\n"),
        // auto chooses by the memory available, which a resume may not have
        "backward-euler-auto" => scene_text("backward-euler", 1e-2, 5e5)
            .replace("duration = 1.0\n", "duration = 1.0\nsolver = \"auto\"\n"),
        _ => scene_text(kind, 1e-2, 5e5),
    };
    assert!(
        !kind.ends_with("pcg") || text.contains("solver = \"pcg\""),
        "the scene asks for pcg"
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn drape_run(scene: &Path, out: &Path, steps: u64) -> std::process::Output {
    run(drape()
        .args(["run", "-q", "--steps", &steps.to_string(), "--out"])
        .arg(out)
        .arg(scene))
}

fn drape_resume(out: &Path, steps: Option<u64>) -> std::process::Output {
    let mut cmd = drape();
    cmd.args(["run", "-q", "--resume"]).arg(out);
    if let Some(n) = steps {
        cmd.args(["--steps", &n.to_string()]);
    }
    run(&mut cmd)
}

/// Panics unless the two runs' final.vtu are the same bytes; says where the points first differ.
fn assert_same_final_state(a: &Path, b: &Path) {
    let (fa, fb) = (a.join("final.vtu"), b.join("final.vtu"));
    let (ba, bb) = (std::fs::read(&fa).unwrap(), std::fs::read(&fb).unwrap());
    if ba != bb {
        let (va, vb) = (Vtu::read(&fa), Vtu::read(&fb));
        let first = va.points.iter().zip(&vb.points).position(|(p, q)| p != q);
        panic!(
            "final states differ: {} vs {} (first differing vertex {first:?})",
            fa.display(),
            fb.display()
        );
    }
    // Points and velocities were both written (so both were compared).
    let v = Vtu::read(&fa);
    assert!(!v.points.is_empty() && !v.vectors("velocity").is_empty());
}

/// Every file under `dir` with its bytes, sorted by path.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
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

/// Runs `kind` N = 22 steps uninterrupted, and 9 steps then resumed to 22; the final states are
/// identical and the resumed summary covers the whole run with the uninterrupted run's numbers.
fn resumed_equals_uninterrupted(kind: &str) {
    let dir = temp_dir(&format!("resume-{kind}"));
    let scene = write_scene(&dir, kind);
    let (whole, parts) = (dir.join("whole"), dir.join("parts"));
    // A reused factor crosses steps: it is dropped at every frame (every 4 steps), so a run stopped at a
    // frame of the uninterrupted run resumes bit for bit; elsewhere it agrees to Newton's tolerance
    // (docs/cli.md).
    let (n, m) = (
        22,
        if kind == "backward-euler-reused" || kind.ends_with("pcg") {
            8
        } else {
            9
        },
    );
    assert_exit(&drape_run(&scene, &whole, n), 0);
    assert_exit(&drape_run(&scene, &parts, m), 0);
    let first = summary(&parts);
    assert_eq!(first["steps_completed"], m);
    let o = drape_resume(&parts, Some(n));
    assert_exit(&o, 0);
    assert_eq!(stdout(&o), "", "-q prints nothing");
    assert_same_final_state(&whole, &parts);

    let (sw, sp) = (summary(&whole), summary(&parts));
    assert_eq!(sp["status"], "completed", "{sp:#}");
    assert_eq!(sp["steps_completed"], n);
    assert_eq!(sp["steps_planned"], n);
    assert_eq!(sp["resumed_from_step"], m);
    assert_eq!(sw["resumed_from_step"], serde_json::Value::Null);
    assert_eq!(sp["integrator"], sw["integrator"]);
    assert_eq!(sp["time"], sw["time"]);
    assert_eq!(sp["final_state"], "final.vtu");
    // Frames: the uninterrupted run's, plus the last frame of the first part (step m) if it is not one.
    let steps_of = |s: &serde_json::Value, key: &str| -> Vec<u64> {
        s[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["step"].as_u64().unwrap())
            .collect()
    };
    let mut expected = steps_of(&sw, "frames");
    expected.push(m);
    expected.sort_unstable();
    expected.dedup(); // m may be a frame of the uninterrupted run too
    assert_eq!(steps_of(&sp, "frames"), expected);
    assert_eq!(steps_of(&sp, "energies"), expected);
    // Each energy record at a step both runs wrote is the same numbers.
    for e in sw["energies"].as_array().unwrap() {
        let twin = sp["energies"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["step"] == e["step"])
            .unwrap();
        assert_eq!(e, twin, "energies at step {}", e["step"]);
    }
    // The PVD index lists exactly the summary's frames, all on disk; no other frame file is left.
    let pvd = pvd_frames(&parts.join("run.pvd"));
    let listed: Vec<&str> = sp["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["file"].as_str().unwrap())
        .collect();
    assert_eq!(
        pvd.iter().map(|(_, f)| f.as_str()).collect::<Vec<_>>(),
        listed
    );
    assert_eq!(
        std::fs::read_dir(parts.join("frames")).unwrap().count(),
        listed.len()
    );
    // Newton statistics merged over both parts: the same steps, so the same counts.
    for key in [
        "iterations_total",
        "iterations_max",
        "iterations_mean",
        "line_search_backtracks",
        "unconverged_steps",
        "factorizations",
        "cg_iterations",
    ] {
        assert_eq!(sp["newton"][key], sw["newton"][key], "newton.{key}");
    }
    let count = |key: &str| sw["newton"][key].as_u64().unwrap();
    if kind == "backward-euler-reused" {
        assert!(
            count("factorizations") < count("iterations_total") && count("cg_iterations") > 0,
            "{:#}",
            sw["newton"]
        );
    } else if kind.ends_with("pcg") {
        // CG ran, on component factors rebuilt only when a held one no longer serves
        assert!(
            count("cg_iterations") > 0 && count("factorizations") > 0,
            "{:#}",
            sw["newton"]
        );
        assert_eq!(sw["linear_system"]["solver"], "pcg");
    } else if kind.starts_with("backward-euler") || kind.starts_with("bdf2") {
        assert_eq!(count("cg_iterations"), 0);
        assert!(count("factorizations") >= count("iterations_total"));
    }
    if kind != "symplectic-euler" {
        assert!(sp["newton"]["iterations_total"].as_u64().unwrap() >= n);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn backward_euler_resumed_equals_uninterrupted_bit_for_bit() {
    resumed_equals_uninterrupted("backward-euler");
}

#[test]
fn backward_euler_on_a_reused_factor_resumed_equals_uninterrupted_bit_for_bit() {
    resumed_equals_uninterrupted("backward-euler-reused");
}

#[test]
fn bdf2_resumed_equals_uninterrupted_bit_for_bit() {
    resumed_equals_uninterrupted("bdf2");
}

#[test]
fn a_midedge_shell_with_bdf2_resumed_equals_uninterrupted_bit_for_bit() {
    resumed_equals_uninterrupted("bdf2-midedge");
}

#[test]
fn a_midedge_shell_on_the_iterative_path_resumed_equals_uninterrupted_bit_for_bit() {
    resumed_equals_uninterrupted("bdf2-midedge-pcg");
}

#[test]
fn symplectic_euler_resumed_equals_uninterrupted_bit_for_bit() {
    resumed_equals_uninterrupted("symplectic-euler");
}

/// A resumed run stopped again and resumed again is still the uninterrupted run.
#[test]
fn a_run_resumed_twice_equals_the_uninterrupted_run() {
    let dir = temp_dir("resume-twice");
    let scene = write_scene(&dir, "bdf2");
    let (whole, parts) = (dir.join("whole"), dir.join("parts"));
    assert_exit(&drape_run(&scene, &whole, 22), 0);
    assert_exit(&drape_run(&scene, &parts, 6), 0);
    assert_exit(&drape_resume(&parts, Some(15)), 0);
    assert_exit(&drape_resume(&parts, Some(22)), 0);
    assert_same_final_state(&whole, &parts);
    let (sw, sp) = (summary(&whole), summary(&parts));
    assert_eq!(sp["resumed_from_step"], 15);
    assert_eq!(
        sp["newton"], sw["newton"],
        "every Newton figure, over the three parts"
    );
    assert_eq!(
        sp["frames"].as_array().unwrap().len(),
        sw["frames"].as_array().unwrap().len() + 2,
        "the uninterrupted run's frames and those of steps 6 and 15"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_mass_spring_baseline_resumes_bit_for_bit() {
    let dir = temp_dir("resume-baseline");
    let scene = scene("mass_spring.toml");
    let (whole, parts) = (dir.join("whole"), dir.join("parts"));
    let base = |out: &Path, steps: &str| {
        run(drape()
            .args(["run", "-q", "--baseline", "--steps", steps, "--out"])
            .arg(out)
            .arg(&scene))
    };
    assert_exit(&base(&whole, "100"), 0);
    assert_exit(&base(&parts, "50"), 0);
    assert_exit(&drape_resume(&parts, Some(100)), 0);
    assert_same_final_state(&whole, &parts);
    let s = summary(&parts);
    assert_eq!(s["pipeline"], "baseline");
    assert_eq!(s["resumed_from_step"], 50);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A real SIGINT part way, then --resume to a step past it: the same final state as a run that was
/// never interrupted.
#[test]
fn a_run_stopped_by_sigint_resumes_to_the_uninterrupted_state() {
    let dir = temp_dir("resume-sigint");
    let scene = write_scene(&dir, "bdf2");
    let parts = dir.join("parts");
    let mut child = drape()
        .args(["run", "--quiet", "--steps", "1000000", "--out"])
        .arg(&parts)
        .arg(&scene)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pvd = parts.join("run.pvd");
    wait_for_frames(&mut child, &pvd, 3);
    let o = interrupt(child);
    assert_exit(&o, 130);
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    let stopped = summary(&parts)["steps_completed"].as_u64().unwrap();
    // Continue to a few steps past where it stopped, off the frame grid.
    let n = stopped + 5;
    assert_exit(&drape_resume(&parts, Some(n)), 0);
    let whole = dir.join("whole");
    assert_exit(&drape_run(&scene, &whole, n), 0);
    assert_same_final_state(&whole, &parts);
    let s = summary(&parts);
    assert_eq!(s["steps_completed"], n);
    assert!(s["resumed_from_step"].as_u64().unwrap() <= stopped);
    assert_eq!(
        s["newton"]["iterations_total"],
        summary(&whole)["newton"]["iterations_total"]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An explicit run that blows up: resumed before the blow-up, it fails on the same step with the same
/// energies, measured against the run's first state (the energy monitor's reference is rebuilt, not
/// taken from the checkpoint's state).
#[test]
fn an_unstable_explicit_run_resumed_fails_where_the_uninterrupted_one_does() {
    let dir = temp_dir("resume-unstable");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, scene_text("symplectic-euler", 1e-3, 5e6)).unwrap();
    let (whole, parts) = (dir.join("whole"), dir.join("parts"));
    assert_exit(&drape_run(&scene, &whole, 2000), 1);
    assert_exit(&drape_run(&scene, &parts, 5), 0);
    assert_exit(&drape_resume(&parts, Some(2000)), 1);
    let (sw, sp) = (summary(&whole), summary(&parts));
    assert!(sw["steps_completed"].as_u64().unwrap() > 5, "{sw:#}");
    assert_eq!(sp["steps_completed"], sw["steps_completed"]);
    // "the total energy grew from A J to B J": the same A and B.
    let energies = |s: &serde_json::Value| -> String {
        let m = s["status"].as_str().unwrap();
        let a = m.find("grew from").unwrap_or_else(|| panic!("{m}"));
        m[a..a + m[a..].find(" with dt").unwrap()].to_string()
    };
    assert_eq!(energies(&sp), energies(&sw));
    assert!(
        sp["status"]
            .as_str()
            .unwrap()
            .contains("resumed from step 5")
    );
    assert_eq!(sp["final_state"], serde_json::Value::Null);
    assert!(!parts.join("final.vtu").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGKILL leaves no summary and perhaps a frame not yet listed: the checkpoint alone is enough, and the
/// unlisted frame is dropped.
#[test]
fn a_killed_run_without_a_summary_resumes_from_its_checkpoint() {
    let dir = temp_dir("resume-sigkill");
    let scene = write_scene(&dir, "backward-euler");
    let parts = dir.join("parts");
    let mut child = drape()
        .args(["run", "--quiet", "--steps", "1000000", "--out"])
        .arg(&parts)
        .arg(&scene)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pvd = parts.join("run.pvd");
    wait_for_frames(&mut child, &pvd, 3);
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!parts.join("summary.json").exists());
    let last_listed = pvd_frames(&pvd).len() as u64 - 1;
    // frames every 4 steps: the checkpoint is at the last listed frame or the one before
    let n = 4 * last_listed + 7;
    assert_exit(&drape_resume(&parts, Some(n)), 0);
    let whole = dir.join("whole");
    assert_exit(&drape_run(&scene, &whole, n), 0);
    assert_same_final_state(&whole, &parts);
    let s = summary(&parts);
    assert_eq!(
        (s["status"].as_str(), s["steps_completed"].as_u64()),
        (Some("completed"), Some(n))
    );
    let listed = pvd_frames(&pvd);
    assert_eq!(listed.len(), s["frames"].as_array().unwrap().len());
    for (_, f) in &listed {
        assert!(!Vtu::read(&parts.join(f)).points.is_empty());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Exit 2, a message containing `needle`, and `dir` exactly as it was.
fn assert_refused(out: &Path, steps: Option<u64>, needle: &str) {
    let before = out.is_dir().then(|| snapshot(out));
    let o = drape_resume(out, steps);
    assert_exit(&o, 2);
    let e = stderr(&o);
    assert!(e.contains(needle), "expected {needle:?} in: {e}");
    assert!(!e.contains("panicked"), "{e}");
    if let Some(before) = before {
        assert_eq!(
            snapshot(out),
            before,
            "the refusal touched {}",
            out.display()
        );
    } else {
        assert!(!out.exists());
    }
}

#[test]
fn directories_that_cannot_be_resumed_are_refused_and_left_untouched() {
    let dir = temp_dir("resume-refuse");
    let scene = write_scene(&dir, "backward-euler");

    // No such directory.
    assert_refused(&dir.join("nowhere"), None, "no such directory");

    // A directory that is not a run's, and a static solve's: no checkpoint.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::write(empty.join("notes.txt"), b"mine").unwrap();
    assert_refused(&empty, None, "no checkpoint");
    let stat = dir.join("static");
    assert_exit(
        &run(drape()
            .args(["run", "-q", "--out"])
            .arg(&stat)
            .arg(common::scene("membrane_static.toml"))),
        0,
    );
    assert_refused(&stat, None, "static solve");

    // A completed run: nothing to continue without a larger --steps, and --steps at or below its
    // checkpoint is refused too.
    let done = dir.join("done");
    assert_exit(&drape_run(&scene, &done, 6), 0);
    assert_refused(&done, None, "is complete");
    assert_refused(&done, Some(6), "already at step 6");
    assert_refused(&done, Some(3), "already at step 6");

    // A damaged checkpoint.
    let damaged = dir.join("damaged");
    assert_exit(&drape_run(&scene, &damaged, 6), 0);
    let ckpt = damaged.join("checkpoint.bin");
    let bytes = std::fs::read(&ckpt).unwrap();
    std::fs::write(&ckpt, &bytes[..bytes.len() / 2]).unwrap();
    assert_refused(&damaged, Some(10), "damaged");

    // A record log altered after its checkpoint was written.
    let altered = dir.join("altered");
    assert_exit(&drape_run(&scene, &altered, 6), 0);
    let log = altered.join("record.bin");
    let mut bytes = std::fs::read(&log).unwrap();
    bytes[9] ^= 1;
    std::fs::write(&log, &bytes).unwrap();
    assert_refused(&altered, Some(10), "does not match");

    // The scene edited since the run started: even one appended comment changes its hash.
    let mut text = std::fs::read_to_string(&scene).unwrap();
    text.push_str("# edited\n");
    std::fs::write(&scene, &text).unwrap();
    assert_refused(&done, Some(10), "changed since the run");
    // An edit that breaks the scene is reported as an edit, not as the breakage.
    std::fs::write(&scene, &text[..text.len() / 2]).unwrap();
    assert_refused(&done, Some(10), "changed since the run");
    // ... and a scene that is gone.
    std::fs::remove_file(&scene).unwrap();
    assert_refused(&done, Some(10), "cannot be read");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn resume_conflicts_with_a_scene_an_out_and_force() {
    let dir = temp_dir("resume-args");
    for extra in [
        vec!["scene.toml"],
        vec!["--out", "x"],
        vec!["--force"],
        vec!["--baseline"],
    ] {
        let o = run(drape()
            .current_dir(&dir)
            .args(["run", "--resume", "somewhere"])
            .args(&extra));
        assert_exit(&o, 2);
    }
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "nothing written"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn auto_keeps_its_choice_when_a_run_resumes_on_a_machine_with_other_memory() {
    let dir = temp_dir("resume-auto");
    let scene = write_scene(&dir, "backward-euler-auto");
    let go = |memory_gb: &str, out: &Path, steps: u64, resume: bool| {
        let mut cmd = drape();
        cmd.env("DRAPE_MEMORY_AVAILABLE", memory_gb).args([
            "run",
            "-q",
            "--steps",
            &steps.to_string(),
        ]);
        if resume {
            cmd.arg("--resume").arg(out);
        } else {
            cmd.arg("--out").arg(out).arg(&scene);
        }
        let o = run(&mut cmd);
        assert_exit(&o, 0);
    };
    let picked = |out: &Path| {
        let s = summary(out);
        (
            s["linear_system"]["auto"]["picked"]
                .as_str()
                .unwrap()
                .to_string(),
            s["linear_system"]["auto"]["kept"].as_bool().unwrap(),
        )
    };
    // the memory decides: a roomy machine picks Cholesky, a tiny one PCG
    let (whole, tiny, parts) = (dir.join("whole"), dir.join("tiny"), dir.join("parts"));
    go("1000", &whole, 22, false);
    assert_eq!(picked(&whole), ("cholesky".into(), false));
    go("1e-9", &tiny, 4, false);
    assert_eq!(picked(&tiny), ("pcg".into(), false));
    // stopped on the roomy machine, resumed on the tiny one: Cholesky still, bit for bit
    go("1000", &parts, 9, false);
    go("1e-9", &parts, 22, true);
    assert_same_final_state(&whole, &parts);
    assert_eq!(picked(&parts), ("cholesky".into(), true));
    std::fs::remove_dir_all(&dir).unwrap();
}
