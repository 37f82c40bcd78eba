//! Ctrl-C: SIGINT during a run keeps every complete frame, writes a summary saying where the run
//! stopped and a checkpoint to resume it from (tests/resume.rs resumes one), and exits with 130.

mod common;

use common::*;

#[test]
fn sigint_after_the_first_frames_keeps_them_and_says_where_the_run_stopped() {
    let out = temp_dir("sigint").join("out");
    // Far more steps than the test will let it take.
    let mut child = drape()
        .args(["run", "--quiet", "--steps", "1000000", "--out"])
        .arg(&out)
        .arg(scene("default.toml"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for a frame after the initial one to be listed.
    let pvd = out.join("run.pvd");
    wait_for_frames(&mut child, &pvd, 2);
    let o = interrupt(child);
    assert_exit(&o, 130);
    // The run can be continued: a checkpoint is there and the message says how.
    assert!(out.join("checkpoint.bin").is_file());
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));

    let s = summary(&out);
    let status = s["status"].as_str().unwrap();
    let n = s["steps_completed"].as_u64().unwrap();
    assert_eq!(status, format!("interrupted at step {n}"));
    assert!((1..1_000_000).contains(&n));

    // Every listed frame exists and is complete; the summary lists the same frames, none past step n.
    let frames = pvd_frames(&pvd);
    assert!(frames.len() >= 2);
    let listed = s["frames"].as_array().unwrap();
    assert_eq!(listed.len(), frames.len());
    for ((_, file), rec) in frames.iter().zip(listed) {
        let v = Vtu::read(&out.join(file));
        assert!(!v.points.is_empty());
        assert_eq!(rec["file"].as_str(), Some(file.as_str()));
        assert!(rec["step"].as_u64().unwrap() <= n);
    }
    assert_eq!(s["energies"].as_array().unwrap().len(), frames.len());
    // The final state of the last complete step was written.
    let fin = Vtu::read(&out.join("final.vtu"));
    assert_eq!(
        fin.points.len(),
        Vtu::read(&out.join(&frames[0].1)).points.len()
    );
    std::fs::remove_dir_all(out.parent().unwrap()).unwrap();
}
