//! `drape run` end to end on a garment with UV seams: the seamed skirt written by libigl
//! (`validation/scenes/seamed_skirt.obj`, two panels stitched along two seams), with Baraff-Witkin in its
//! UV frame plus hinge bending, hung by its top ring. The old refusal ("drape keeps one UV per vertex (a seam would tear the cloth)")
//! must be gone and the run must write its frames.

mod common;

use common::*;

#[test]
fn drape_run_hangs_a_seamed_skirt_with_baraff_witkin() {
    let dir = temp_dir("uv-seams");
    let obj = workspace().join("validation/scenes/seamed_skirt.obj");
    let text = format!(
        r#"
[mesh]
obj = "{}"
[mass]
density = 0.2
[[energy]]
kind = "baraff-witkin"
young = 1.0e6
poisson = 0.4
thickness = 1.0e-3
[[energy]]
kind = "hinge"
stiffness = 1.0e-4
[[pin]]
where = "z >= 0.3"
[load]
gravity = [0.0, 0.0, -9.81]
[solve]
kind = "backward-euler"
dt = 0.01
steps = 4
"#,
        obj.display()
    );
    let scene = write_scene(&dir, "skirt.toml", &text);
    let out = dir.join("out");
    let o = run(drape()
        .args(["run", "-q"])
        .arg(&scene)
        .arg("--out")
        .arg(&out));
    assert_exit(&o, 0);
    assert!(
        !stderr(&o).contains("a seam would tear the cloth"),
        "{}",
        stderr(&o)
    );
    let fin = Vtu::read(&out.join("final.vtu"));
    assert_eq!(
        fin.points.len(),
        112,
        "one point per vertex: the seams are not split"
    );
    let s = summary(&out);
    assert_eq!(s["pipeline"], "energy");
    // the free vertices sagged (z down), the pinned ring did not move
    let frames = pvd_frames(&out.join("run.pvd"));
    let rest = Vtu::read(&out.join(&frames[0].1));
    let (mut sag, mut ring) = (0.0f64, 0.0f64);
    for (p, q) in fin.points.iter().zip(&rest.points) {
        if q[2] >= 0.3 - 1e-9 {
            ring = ring.max((p[2] - q[2]).abs());
        } else {
            sag = sag.min(p[2] - q[2]);
        }
    }
    assert_eq!(ring, 0.0, "the pinned top ring stays");
    assert!(sag < -1e-5, "the skirt sags: lowest dz {sag:e} m");
    std::fs::remove_dir_all(&dir).ok();
}
