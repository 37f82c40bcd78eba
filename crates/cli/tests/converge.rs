//! `drape converge` through the real binary: a mesh-refinement study against the Richardson-extrapolated
//! finest run, a time-step study against an analytic answer, sharding + merging, and bad inputs.

mod common;

use std::path::{Path, PathBuf};

use common::*;

fn converge_scene(name: &str) -> PathBuf {
    workspace().join("validation/scenes").join(name)
}

fn study(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("study.json")).expect("study.json");
    serde_json::from_str(&text).expect("study.json is JSON")
}

/// The `error` of every row, variant by variant, as f64 bit patterns (None for a reference row).
fn error_bits(s: &serde_json::Value) -> Vec<(String, Option<u64>)> {
    s["analysis"]
        .as_array()
        .expect("analysis")
        .iter()
        .flat_map(|a| {
            let name = a["variant"].as_str().unwrap().to_string();
            a["rows"]
                .as_array()
                .unwrap()
                .iter()
                .map(move |r| (name.clone(), r["error"].as_f64().map(f64::to_bits)))
        })
        .collect()
}

/// Checks that `text` is well-formed XML as far as element nesting goes: every start tag is closed, in
/// order, and there is exactly one root element.
fn assert_well_formed_xml(text: &str) {
    let mut stack: Vec<String> = Vec::new();
    let mut roots = 0;
    let mut rest = text;
    while let Some(start) = rest.find('<') {
        let end = rest[start..].find('>').expect("an unterminated tag") + start;
        let tag = &rest[start + 1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack
                .pop()
                .unwrap_or_else(|| panic!("</{name}> closes nothing"));
            assert_eq!(open, name.trim(), "mismatched closing tag");
            continue;
        }
        let name = tag
            .split_whitespace()
            .next()
            .unwrap_or("")
            .trim_end_matches('/');
        assert!(!name.is_empty(), "an empty tag");
        if stack.is_empty() {
            roots += 1;
        }
        if !tag.ends_with('/') {
            stack.push(name.to_string());
        }
    }
    assert!(stack.is_empty(), "unclosed elements {stack:?}");
    assert_eq!(roots, 1, "one root element");
}

#[test]
fn membrane_mesh_refinement_against_the_finest_run() {
    let out = temp_dir("converge-membrane").join("study");
    let o = run(drape()
        .args(["converge", "--refine", "4,8,16", "--quiet", "--out"])
        .arg(&out)
        .arg(converge_scene("converge_membrane.toml")));
    assert_exit(&o, 0);
    assert!(stdout(&o).is_empty(), "--quiet prints nothing");

    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4, "a header and 3 rows:\n{csv}");
    assert!(lines[0].starts_with("variant,level,cells_x,cells_y,dofs,h,dt,error,order"));

    let s = study(&out);
    let a = &s["analysis"][0];
    assert_eq!(a["reference_kind"], "richardson", "{a}");
    let rows = a["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    let errors: Vec<f64> = rows.iter().map(|r| r["error"].as_f64().unwrap()).collect();
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "{errors:?}");
    for r in &rows[1..] {
        let p = r["order"].as_f64().unwrap();
        assert!((0.5..=3.0).contains(&p), "observed order {p}");
    }
    // DOFs follow the grid: (n + 1)(n/2 + 1) vertices.
    let points = s["points"].as_array().unwrap();
    for (p, n) in points.iter().zip([4usize, 8, 16]) {
        assert_eq!(
            p["dofs"].as_u64().unwrap() as usize,
            3 * (n + 1) * (n / 2 + 1)
        );
        assert!(p["runs"].as_u64().unwrap() >= 1);
        assert!(p["newton_iterations"].as_u64().unwrap() >= 1);
    }

    let svg = std::fs::read_to_string(out.join("study.svg")).unwrap();
    assert!(
        svg.trim_start().starts_with("<svg"),
        "{}",
        &svg[..100.min(svg.len())]
    );
    assert_well_formed_xml(&svg);
    assert!(svg.contains("error against wall time"));
    assert!(svg.contains("error against h"));
    let texts: Vec<&str> = svg
        .split("</text>")
        .filter_map(|t| t.rsplit('>').next())
        .map(str::trim)
        .collect();
    // reference slopes to read the order against, in the legend
    assert!(
        texts.contains(&"O(h)") && texts.contains(&"O(h²)"),
        "no reference slopes: {texts:?}"
    );
    // every decade the errors reach is labelled (10⁻ⁿ in superscript), and no two tick labels of one
    // axis print alike: each label appears once per panel at most
    let labels: Vec<&str> = texts
        .iter()
        .copied()
        .filter(|t| t.starts_with("10") || t.contains("×10"))
        .collect();
    let errors: Vec<f64> = error_bits(&s)
        .iter()
        .filter_map(|(_, b)| b.map(f64::from_bits))
        .collect();
    let (lo, hi) = errors
        .iter()
        .fold((f64::MAX, 0f64), |(a, b), e| (a.min(*e), b.max(*e)));
    for k in (lo.log10().floor() as i32 + 1)..=(hi.log10().floor() as i32) {
        let sup: String = k
            .to_string()
            .chars()
            .map(|c| match c {
                '-' => '⁻',
                d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹']
                    [d.to_digit(10).unwrap() as usize],
            })
            .collect();
        let label = format!("10{sup}");
        assert!(
            labels.contains(&label.as_str()),
            "no {label} label among {labels:?}"
        );
    }
    for l in &labels {
        let n = labels.iter().filter(|m| *m == l).count();
        assert!(n <= 3, "{l} printed {n} times: {labels:?}");
    }
}

/// A directory that holds another study is refused (exit 2, untouched) unless --force, which replaces the
/// study and keeps the other files.
#[test]
fn a_directory_holding_another_study_needs_force() {
    let out = temp_dir("converge-reuse").join("study");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("study.json"), b"{\"earlier\": true}").unwrap();
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    let study_args = [
        "converge",
        "-q",
        "--dt",
        "0.1,0.05",
        "--reference",
        "analytic",
    ];
    let o = run(drape()
        .args(study_args)
        .arg("--out")
        .arg(&out)
        .arg(converge_scene("converge_free_fall.toml")));
    assert_exit(&o, 2);
    let e = stderr(&o);
    assert!(
        e.contains(&out.display().to_string()) && e.contains("--force"),
        "{e}"
    );
    assert_eq!(
        std::fs::read(out.join("study.json")).unwrap(),
        b"{\"earlier\": true}"
    );
    assert!(!out.join("study.csv").exists());
    let o = run(drape()
        .args(study_args)
        .args(["--force", "--out"])
        .arg(&out)
        .arg(converge_scene("converge_free_fall.toml")));
    assert_exit(&o, 0);
    assert!(
        study(&out)["points"]
            .as_array()
            .is_some_and(|p| p.len() >= 2)
    );
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
    std::fs::remove_dir_all(out.parent().unwrap()).unwrap();
}

/// Free fall: both integrators end at g T (T + dt) / 2, an error of |g| T dt / 2, exactly first order.
#[test]
fn free_fall_time_step_refinement_against_the_analytic_answer() {
    let out = temp_dir("converge-fall").join("study");
    let o = run(drape()
        .args([
            "converge",
            "--dt",
            "0.1,0.05,0.025",
            "--reference",
            "analytic",
            "--out",
        ])
        .arg(&out)
        .arg(converge_scene("converge_free_fall.toml")));
    assert_exit(&o, 0);
    let table = stdout(&o);
    assert!(
        table.contains("backward-euler") && table.contains("symplectic-euler"),
        "{table}"
    );
    assert!(table.contains("runs"), "{table}");

    let s = study(&out);
    let analysis = s["analysis"].as_array().unwrap();
    assert_eq!(analysis.len(), 2);
    for a in analysis {
        let rows = a["rows"].as_array().unwrap();
        for (r, dt) in rows.iter().zip([0.1, 0.05, 0.025]) {
            let expected = 9.81 * 1.0 * dt / 2.0;
            let e = r["error"].as_f64().unwrap();
            assert!(
                (e - expected).abs() < 1e-9 * expected.max(1.0),
                "{e} vs {expected}"
            );
        }
        for r in &rows[1..] {
            let p = r["order"].as_f64().unwrap();
            assert!((p - 1.0).abs() < 0.02, "{} order {p}", a["variant"]);
        }
    }
    let svg = std::fs::read_to_string(out.join("study.svg")).unwrap();
    assert_well_formed_xml(&svg);
}

#[test]
fn the_midedge_plate_converges_at_order_two_and_the_hinge_plate_does_not() {
    // validation/scenes/converge_plate.toml: the simply supported plate against Navier's series.
    let out = temp_dir("converge-plate").join("study");
    let o = run(drape()
        .args([
            "converge",
            "--refine",
            "8,16,32",
            "--reference",
            "analytic",
            "-q",
            "--out",
        ])
        .arg(&out)
        .arg(converge_scene("converge_plate.toml")));
    assert_exit(&o, 0);
    let s = study(&out);
    let w = 3.105262373820011e-5;
    let rows = |name: &str| -> Vec<serde_json::Value> {
        s["analysis"]
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["variant"] == name)
            .unwrap_or_else(|| panic!("variant {name}"))["rows"]
            .as_array()
            .unwrap()
            .clone()
    };
    let midedge = rows("midedge-bending");
    for r in &midedge[1..] {
        let p = r["order"].as_f64().unwrap();
        assert!(p > 1.9, "midedge order {p}");
    }
    let finest = midedge.last().unwrap()["error"].as_f64().unwrap() / w;
    assert!(finest < 4e-3, "midedge relative error at 32: {finest}");
    let hinge = rows("hinge");
    let h = hinge.last().unwrap()["error"].as_f64().unwrap() / w;
    assert!(
        h > 0.2,
        "the hinge stalls near 25% on alternating grids: {h}"
    );
    // the DOFs column counts the directors: 3 per vertex + 1 per edge
    let (v, e) = (33 * 33, 3 * 32 * 32 + 2 * 32);
    let dofs = |name: &str| {
        s["points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["variant"] == name && p["cells"][0] == 32)
            .map(|p| p["dofs"].as_u64().unwrap())
            .next()
            .unwrap()
    };
    assert_eq!(dofs("midedge-bending"), (3 * v + e) as u64);
    assert_eq!(dofs("hinge"), 3 * v as u64);
}

#[test]
fn two_shards_merged_equal_the_unsharded_study() {
    let root = temp_dir("converge-shards");
    let scene = converge_scene("converge_free_fall.toml");
    let base = [
        "converge",
        "--dt",
        "0.1,0.05,0.025",
        "--reference",
        "analytic",
        "-q",
    ];
    let whole = root.join("whole");
    assert_exit(
        &run(drape().args(base).arg("--out").arg(&whole).arg(&scene)),
        0,
    );
    for k in 0..2 {
        let dir = root.join(format!("shard{k}"));
        let o = run(drape()
            .args(base)
            .args(["--shard", &format!("{k}/2"), "--out"])
            .arg(&dir)
            .arg(&scene));
        assert_exit(&o, 0);
        let part = study(&dir);
        let n = part["points"].as_array().unwrap().len();
        assert_eq!(n, 3, "6 points, every second one");
        assert!(
            !dir.join("study.csv").exists(),
            "a shard writes only its partial study.json"
        );
    }
    // One shard alone is not a study.
    let lone = root.join("lone");
    let o = run(drape()
        .args(["converge", "--merge"])
        .arg(root.join("shard0"))
        .arg("--out")
        .arg(&lone));
    assert_exit(&o, 2);
    assert!(stderr(&o).contains("miss points"), "{}", stderr(&o));
    assert!(!lone.exists());

    // A shard of another study (other time steps) does not merge with these.
    let other = root.join("other");
    assert_exit(
        &run(drape()
            .args([
                "converge",
                "--dt",
                "0.1,0.02",
                "--reference",
                "analytic",
                "-q",
            ])
            .args(["--shard", "1/2", "--out"])
            .arg(&other)
            .arg(&scene)),
        0,
    );
    let o = run(drape()
        .args(["converge", "--merge"])
        .arg(root.join("shard0"))
        .arg(&other)
        .arg("--out")
        .arg(&lone));
    assert_exit(&o, 2);
    assert!(stderr(&o).contains("another study"), "{}", stderr(&o));
    assert!(!lone.exists());

    let merged = root.join("merged");
    let o = run(drape()
        .args(["converge", "-q", "--merge"])
        .arg(root.join("shard0"))
        .arg(root.join("shard1"))
        .arg("--out")
        .arg(&merged));
    assert_exit(&o, 0);
    let (a, b) = (study(&whole), study(&merged));
    assert_eq!(error_bits(&a), error_bits(&b));
    assert_eq!(error_bits(&a).len(), 6);
    assert_eq!(a["header"], b["header"]);
    for f in ["study.csv", "study.svg"] {
        assert!(merged.join(f).is_file(), "{f}");
    }
    let rows = |dir: &Path| {
        std::fs::read_to_string(dir.join("study.csv"))
            .unwrap()
            .lines()
            .count()
    };
    assert_eq!(rows(&whole), rows(&merged));
}

#[test]
fn bad_inputs_exit_2_and_write_nothing() {
    let root = temp_dir("converge-bad");
    let membrane = converge_scene("converge_membrane.toml");
    let fall = converge_scene("converge_free_fall.toml");
    let cylinder = scene("cylinder_shell.toml");
    let cases: Vec<(Vec<&str>, &Path, &str)> = vec![
        (vec!["--refine", "4,8,0"], &membrane, "--refine 0"),
        (vec!["--refine", "3,6"], &membrane, "not an integer"),
        (vec![], &membrane, "nothing to refine"),
        (
            vec!["--refine", "4,8", "--probe", "max-displacement"],
            &cylinder,
            "no `[mesh] grid`",
        ),
        (vec!["--dt", "0.1,0.05"], &membrane, "static solve"),
        (
            vec!["--refine", "4,8", "--reference", "analytic"],
            &membrane,
            "[reference] value",
        ),
        (
            vec!["--refine", "4,8", "--probe", "vertex:2,0,0"],
            &membrane,
            "outside the mesh",
        ),
        (
            vec!["--refine", "4,8", "--probe", "energy:bending"],
            &membrane,
            "names no term",
        ),
        (
            vec!["--refine", "4,8", "--probe", "speed"],
            &membrane,
            "unknown probe",
        ),
        (
            vec!["--refine", "4,8", "--reference", "no-such.vtu"],
            &membrane,
            "existing file",
        ),
        (vec!["--dt", "0.1,0.03"], &fall, "does not divide"),
        (vec!["--dt", "0.1,-0.05"], &fall, "finite numbers > 0"),
        (vec!["--dt", "0.1,0.05", "--shard", "2/2"], &fall, "--shard"),
        (vec!["--dt", "0.1,0.05", "--jobs", "0"], &fall, "--jobs 0"),
        (vec!["--refine", "4,8", "--dt", "0.1"], &fall, "paired"),
    ];
    for (k, (args, scene, message)) in cases.iter().enumerate() {
        let out = root.join(format!("out{k}"));
        let o = run(drape()
            .arg("converge")
            .args(args)
            .arg("--out")
            .arg(&out)
            .arg(scene));
        assert_exit(&o, 2);
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    let o = run(drape()
        .args(["converge", "--merge"])
        .arg(root.join("nowhere"))
        .arg("--out")
        .arg(root.join("m")));
    assert_exit(&o, 2);
    assert!(!root.join("m").exists());
}

/// An ASCII VTU (meshio's `binary=False` layout) of the square [0, side]^2 in n x n cells, two triangles
/// per cell, with the constant displacement `u`.
fn reference_vtu(path: &Path, side: f64, n: usize, u: [f64; 3], format: &str) {
    let mut points = String::new();
    let mut disp = String::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (side * i as f64 / n as f64, side * j as f64 / n as f64);
            points.push_str(&format!("{x} {y} 0\n"));
            disp.push_str(&format!("{} {} {}\n", u[0], u[1], u[2]));
        }
    }
    let (mut conn, mut offsets, mut types) = (String::new(), String::new(), String::new());
    let id = |i: usize, j: usize| j * (n + 1) + i;
    let mut k = 0;
    for j in 0..n {
        for i in 0..n {
            for t in [
                [id(i, j), id(i + 1, j), id(i + 1, j + 1)],
                [id(i, j), id(i + 1, j + 1), id(i, j + 1)],
            ] {
                conn.push_str(&format!("{} {} {}\n", t[0], t[1], t[2]));
                k += 3;
                offsets.push_str(&format!("{k}\n"));
                types.push_str("5\n");
            }
        }
    }
    let cells = 2 * n * n;
    let np = (n + 1) * (n + 1);
    let text = format!(
        r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="0.1">
<UnstructuredGrid>
<Piece NumberOfPoints="{np}" NumberOfCells="{cells}">
<Points>
<DataArray type="Float64" NumberOfComponents="3" format="{format}">
{points}</DataArray>
</Points>
<Cells>
<DataArray type="Int64" Name="connectivity" format="ascii">
{conn}</DataArray>
<DataArray type="Int64" Name="offsets" format="ascii">
{offsets}</DataArray>
<DataArray type="UInt8" Name="types" format="ascii">
{types}</DataArray>
</Cells>
<PointData>
<DataArray type="Float64" Name="displacement" NumberOfComponents="3" format="ascii">
{disp}</DataArray>
</PointData>
</Piece>
</UnstructuredGrid>
</VTKFile>
"#
    );
    std::fs::write(path, text).unwrap();
}

/// A reference file holding the exact free-fall displacement g T^2 / 2 on a different (3 x 3) mesh:
/// the vertex probe reproduces the analytic study, the field probe's RMS error is |g| T dt / 2 too.
#[test]
fn a_reference_file_is_interpolated_and_matches_the_analytic_answer() {
    let root = temp_dir("converge-file");
    let reference = root.join("reference.vtu");
    reference_vtu(&reference, 1.0, 3, [0.0, 0.0, -4.905], "ascii");
    let scene = converge_scene("converge_free_fall.toml");
    let dts = "0.1,0.05,0.025";
    let analytic = root.join("analytic");
    assert_exit(
        &run(drape()
            .args([
                "converge",
                "-q",
                "--dt",
                dts,
                "--reference",
                "analytic",
                "--out",
            ])
            .arg(&analytic)
            .arg(&scene)),
        0,
    );
    let by_file = root.join("file");
    let mut cmd = drape();
    cmd.args(["converge", "-q", "--dt", dts, "--reference"])
        .arg(&reference)
        .arg("--out")
        .arg(&by_file)
        .arg(&scene);
    assert_exit(&run(&mut cmd), 0);
    let errors = |dir: &Path| -> Vec<f64> {
        error_bits(&study(dir))
            .into_iter()
            .map(|(_, b)| f64::from_bits(b.unwrap()))
            .collect()
    };
    for (a, b) in errors(&analytic).iter().zip(errors(&by_file)) {
        assert!((a - b).abs() <= 1e-12 * a, "{a} vs {b}");
    }
    let field = root.join("field");
    let mut cmd = drape();
    cmd.args([
        "converge",
        "-q",
        "--dt",
        dts,
        "--probe",
        "field",
        "--reference",
    ])
    .arg(&reference)
    .arg("--out")
    .arg(&field)
    .arg(&scene);
    assert_exit(&run(&mut cmd), 0);
    let e = errors(&field);
    assert_eq!(e.len(), 6);
    for (e, dt) in e.iter().zip([0.1, 0.05, 0.025, 0.1, 0.05, 0.025]) {
        let expected = 9.81 * dt / 2.0;
        assert!((e - expected).abs() < 1e-9 * expected, "{e} vs {expected}");
    }

    // A binary file, a reference that does not cover the mesh, a field probe without a file.
    let binary = root.join("binary.vtu");
    reference_vtu(&binary, 1.0, 2, [0.0; 3], "binary");
    let small = root.join("small.vtu");
    reference_vtu(&small, 0.5, 2, [0.0; 3], "ascii");
    for (extra, message) in [
        (
            vec!["--reference", binary.to_str().unwrap()],
            "binary=False",
        ),
        (
            vec!["--probe", "field", "--reference", small.to_str().unwrap()],
            "outside the reference mesh",
        ),
        (vec!["--probe", "field"], "give --reference FILE"),
        (
            vec![
                "--probe",
                "energy",
                "--reference",
                reference.to_str().unwrap(),
            ],
            "has no value in a reference file",
        ),
    ] {
        let out = root.join("bad");
        let o = run(drape()
            .args(["converge", "--dt", dts])
            .args(&extra)
            .arg("--out")
            .arg(&out)
            .arg(&scene));
        assert_exit(&o, 2);
        assert!(stderr(&o).contains(message), "{extra:?}: {}", stderr(&o));
        assert!(!out.exists());
    }
}

#[test]
fn parallel_points_are_marked_concurrent_and_give_the_same_errors() {
    let root = temp_dir("converge-jobs");
    let scene = converge_scene("converge_free_fall.toml");
    let args = [
        "converge",
        "--dt",
        "0.1,0.05,0.025",
        "--reference",
        "analytic",
    ];
    let (serial, parallel) = (root.join("serial"), root.join("parallel"));
    assert_exit(
        &run(drape()
            .args(args)
            .arg("-q")
            .arg("--out")
            .arg(&serial)
            .arg(&scene)),
        0,
    );
    let o = run(drape()
        .args(args)
        .args(["--jobs", "2", "--out"])
        .arg(&parallel)
        .arg(&scene));
    assert_exit(&o, 0);
    assert!(stdout(&o).contains("ran concurrently"), "{}", stdout(&o));
    let (a, b) = (study(&serial), study(&parallel));
    assert_eq!(error_bits(&a), error_bits(&b));
    for p in b["points"].as_array().unwrap() {
        assert_eq!(p["concurrent"], true);
    }
    for p in a["points"].as_array().unwrap() {
        assert_eq!(p["concurrent"], false);
    }
    let csv = std::fs::read_to_string(parallel.join("study.csv")).unwrap();
    assert!(csv.lines().skip(1).all(|l| l.contains(",true,")), "{csv}");
}
