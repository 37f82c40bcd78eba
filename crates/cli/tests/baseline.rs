//! `drape run --baseline`, and a run that fails: the mass-spring baseline writes the same outputs as the
//! energy pipeline and, on the same springs-only scene with the same scheme, the same cloth; a diverging
//! run exits 1 with its complete frames and a summary saying why.

mod common;

use common::*;

#[test]
fn the_baseline_and_the_energy_pipeline_move_the_same_cloth() {
    let dir = temp_dir("baseline");
    let (energy, baseline) = (dir.join("energy"), dir.join("baseline"));
    let steps = "120";
    let scene = scene("mass_spring.toml");
    let o = run(drape()
        .args(["run", "-q", "--steps", steps, "--out"])
        .arg(&energy)
        .arg(&scene));
    assert_exit(&o, 0);
    let o = run(drape()
        .args(["run", "-q", "--baseline", "--steps", steps, "--out"])
        .arg(&baseline)
        .arg(&scene));
    assert_exit(&o, 0);
    let (se, sb) = (summary(&energy), summary(&baseline));
    assert_eq!(se["pipeline"], "energy");
    assert_eq!(sb["pipeline"], "baseline");
    assert_eq!(sb["status"], "completed");

    // The same files, frame for frame.
    let (fe, fb) = (
        pvd_frames(&energy.join("run.pvd")),
        pvd_frames(&baseline.join("run.pvd")),
    );
    assert_eq!(fe.len(), fb.len());
    assert!(fe.len() >= 2);
    // Both are symplectic Euler on the same springs, masses, gravity, drag and pins: the positions
    // agree to round-off (each pipeline computes its forces with its own code).
    for ((te, file_e), (tb, file_b)) in fe.iter().zip(&fb) {
        assert_eq!(file_e, file_b);
        assert!((te - tb).abs() <= 1e-12 * te.abs().max(1.0));
        let (a, b) = (
            Vtu::read(&energy.join(file_e)),
            Vtu::read(&baseline.join(file_b)),
        );
        assert_eq!(a.points.len(), b.points.len());
        for (p, q) in a.points.iter().zip(&b.points) {
            for k in 0..3 {
                assert!((p[k] - q[k]).abs() <= 1e-9, "{file_e}: {p:?} vs {q:?}");
            }
        }
    }
    // And the energies (kinetic, springs + gravity) agree record by record.
    let (ee, eb) = (
        se["energies"].as_array().unwrap(),
        sb["energies"].as_array().unwrap(),
    );
    assert_eq!(ee.len(), eb.len());
    for (a, b) in ee.iter().zip(eb) {
        for key in ["kinetic", "total"] {
            let (x, y) = (a[key].as_f64().unwrap(), b[key].as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-12),
                "{key}: {x} vs {y}"
            );
        }
    }
    assert!(eb.last().unwrap()["kinetic"].as_f64().unwrap() > 0.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn baseline_on_a_scene_with_continuum_terms_is_refused_and_writes_nothing() {
    let dir = temp_dir("baseline-refused");
    let out = dir.join("out");
    let o = run(drape()
        .args(["run", "--baseline", "--out"])
        .arg(&out)
        .arg(scene("default.toml")));
    assert_exit(&o, 2);
    assert!(stderr(&o).contains("springs"), "{}", stderr(&o));
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_diverging_run_exits_1_keeps_its_complete_frames_and_says_why() {
    let dir = temp_dir("diverge");
    // Forward Euler far above the critical step: the energy monitor stops the run.
    let text = std::fs::read_to_string(scene("mass_spring.toml")).unwrap();
    assert!(text.contains("kind = \"symplectic-euler\"") && text.contains("dt = 0.0005"));
    let text = text
        .replace("kind = \"symplectic-euler\"", "kind = \"forward-euler\"")
        .replace("dt = 0.0005", "dt = 0.02");
    let path = write_scene(&dir, "boom.toml", &text);
    let out = dir.join("out");
    let o = run(drape().arg("run").arg(&path).arg("--out").arg(&out));
    assert_exit(&o, 1);
    assert!(stderr(&o).contains("unstable"), "{}", stderr(&o));
    let s = summary(&out);
    let status = s["status"].as_str().unwrap();
    assert!(
        status.starts_with("failed: ") && status.contains("unstable"),
        "{status}"
    );
    assert_eq!(s["final_state"], serde_json::Value::Null);
    assert!(!out.join("final.vtu").exists());
    let frames = pvd_frames(&out.join("run.pvd"));
    assert!(!frames.is_empty());
    for (_, f) in &frames {
        assert!(!Vtu::read(&out.join(f)).points.is_empty());
    }
    assert!(s["steps_completed"].as_u64().unwrap() < s["steps_planned"].as_u64().unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}
