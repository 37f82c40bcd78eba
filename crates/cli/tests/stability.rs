//! `drape stability` through the real binary: the issue's three claims on a 7 x 5 x 5 sweep of a tiny
//! membrane (explicit critical dt = 2 / omega_max within 10%, no implicit cell unstable, backward Euler
//! never gains energy without external work), the baseline on a springs scene, failures carrying their
//! residual, bad inputs refused before anything is written, and --force.

mod common;

use std::path::{Path, PathBuf};

use common::*;
use serde_json::Value;

/// A 4 x 4 StVK + hinge cloth pinned at two corners: no gravity, no drag, no wind (no external work).
const MEMBRANE: &str = r#"
[mesh]
grid = { size = [1.0, 1.0], cells = [4, 4], diagonal = "alternating", plane = "xz" }
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 1.0e5
poisson = 0.3
thickness = 1.0e-3
[[energy]]
kind = "hinge"
young = 1.0e5
poisson = 0.3
thickness = 1.0e-3
[[pin]]
corners = ["x0z1", "x1z1"]
[solve]
kind = "backward-euler"
dt = 1.0e-3
steps = 1
"#;

/// A 4 x 4 springs-only cloth (it has a mass-spring baseline), with a little drag.
const SPRINGS: &str = r#"
[mesh]
grid = { size = [1.0, 1.0], cells = [4, 4], diagonal = "ij", plane = "xz" }
[mass]
density = 0.2
[[energy]]
kind = "springs"
structural = { stiffness = 1000.0 }
shear = { stiffness = 250.0 }
bend = { stiffness = 25.0 }
[[pin]]
corners = ["x0z1", "x1z1"]
[load]
drag = 0.01
[solve]
kind = "symplectic-euler"
dt = 1.0e-4
steps = 1
"#;

fn write_scene(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn study(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("stability.json")).expect("stability.json");
    serde_json::from_str(&text).expect("stability.json is JSON")
}

fn f(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {v}"))
}

fn cells<'a>(s: &'a Value, integrator: &'a str) -> impl Iterator<Item = &'a Value> + 'a {
    s["cells"]
        .as_array()
        .unwrap()
        .iter()
        .filter(move |c| c["integrator"] == integrator)
}

/// Asserts the critical rows of `integrator`: the bisected critical dt within 10% of `2 / omega_max`
/// at every stiffness, and the map stable below the measured critical dt and unstable above it.
fn assert_critical_matches_estimate(s: &Value, integrator: &str) {
    let rows: Vec<&Value> = s["critical"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["integrator"] == integrator)
        .collect();
    assert_eq!(
        rows.len(),
        s["parameters"]["stiffness"].as_array().unwrap().len()
    );
    for r in rows {
        let (k, estimate) = (f(r, "stiffness"), f(r, "symplectic_estimate"));
        let (lo, hi) = (f(r, "measured_stable"), f(r, "measured_unstable"));
        assert!(
            hi > lo && hi / lo <= 1.02,
            "bracket {lo:e}..{hi:e} at {k:e} is not 2% wide"
        );
        let ratio = lo / estimate;
        assert!(
            (ratio - 1.0).abs() <= 0.10,
            "{integrator} at stiffness {k:e}: measured critical dt {lo:e} vs 2/omega_max {estimate:e} \
             (ratio {ratio:.4})"
        );
        assert_stable_below_unstable_above(s, integrator, k, lo, hi);
    }
}

fn assert_stable_below_unstable_above(s: &Value, integrator: &str, k: f64, lo: f64, hi: f64) {
    for c in cells(s, integrator).filter(|c| f(c, "stiffness") == k) {
        let dt = f(c, "dt");
        if dt <= lo {
            assert_eq!(
                c["status"], "stable",
                "{integrator} at {k:e}, dt {dt:e} <= {lo:e}: {c}"
            );
        } else if dt >= hi {
            assert_eq!(
                c["status"], "unstable",
                "{integrator} at {k:e}, dt {dt:e} >= {hi:e}: {c}"
            );
        }
    }
}

/// The issue's sweep on a membrane: seven decades of Young's modulus, five of dt, five integrators.
#[test]
fn membrane_sweep_meets_the_three_claims() {
    let dir = temp_dir("stability-membrane");
    let scene = write_scene(&dir, "membrane.toml", MEMBRANE);
    let out = dir.join("out");
    let o = run(drape()
        .arg("stability")
        .arg(&scene)
        .args(["--bisect", "-q", "--out"])
        .arg(&out));
    assert_exit(&o, 0);
    assert!(stdout(&o).is_empty(), "-q prints nothing: {}", stdout(&o));
    let s = study(&out);
    let p = &s["parameters"];
    assert_eq!(p["axis"], "young");
    assert_eq!(p["stiffness"].as_array().unwrap().len(), 7);
    assert_eq!(p["dt"].as_array().unwrap().len(), 5);
    assert_eq!(p["integrators"].as_array().unwrap().len(), 5);
    let all = s["cells"].as_array().unwrap();
    assert_eq!(all.len(), 7 * 5 * 5);

    // 1. Symplectic Euler's critical dt is 2 / omega_max, within 10%, at every stiffness; the map agrees.
    assert_critical_matches_estimate(&s, "symplectic-euler");
    // Forward Euler: no 2/omega_max claim, but its map must agree with its own measured bracket.
    for r in s["critical"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["integrator"] == "forward-euler")
    {
        assert!(
            r["estimate"].is_null(),
            "undamped forward Euler has no estimate: {r}"
        );
        let (lo, hi) = (f(r, "measured_stable"), f(r, "measured_unstable"));
        assert!(
            lo < f(r, "symplectic_estimate"),
            "forward Euler is not stable up to 2/omega_max"
        );
        assert_stable_below_unstable_above(&s, "forward-euler", f(r, "stiffness"), lo, hi);
    }

    // 2. No implicit cell is ever unstable; every failed cell says why, with its residual.
    for c in all {
        let name = c["integrator"].as_str().unwrap();
        if ["backward-euler", "baraff-witkin", "bdf2"].contains(&name) {
            assert_ne!(c["status"], "unstable", "an implicit cell blew up: {c}");
        }
        if c["status"] == "failed" {
            let reason = c["reason"].as_str().unwrap();
            let nonconverged = c["nonconverged_steps"].as_u64().unwrap();
            let residual = f(c, "max_residual");
            assert!(
                (nonconverged > 0
                    && residual > 0.0
                    && residual.is_finite()
                    && reason.contains("residual"))
                    || reason.contains("failed"),
                "a failed cell without its residual or solver message: {c}"
            );
        } else {
            assert_eq!(
                c["nonconverged_steps"], 0,
                "a non-converged step hidden in a {} cell: {c}",
                c["status"]
            );
        }
    }

    // 3. Backward Euler with no external work never gains energy, beyond Newton's force-balance
    // tolerance (1e-8 relative) times the energy scale: the energy error of a step stopped at
    // |grad Phi| <= 1e-8 F is at most |grad Phi| |dx| <= 1e-8 of the energies in balance.
    let mut checked = 0;
    for c in cells(&s, "backward-euler").filter(|c| c["status"] == "stable") {
        let gain = f(c, "max_step_gain_rel");
        assert!(
            gain <= 1e-8,
            "backward Euler gained {gain:e} of its energy scale in one step: {c}"
        );
        assert!(
            f(c, "energy_drift") <= 1e-8,
            "backward Euler drifted up: {c}"
        );
        checked += 1;
    }
    assert!(
        checked >= 30,
        "only {checked} backward Euler cells were stable"
    );

    // The outputs: one csv row per cell and per critical row, an SVG with a panel per integrator.
    let csv = std::fs::read_to_string(out.join("stability.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + all.len());
    let critical = std::fs::read_to_string(out.join("critical.csv")).unwrap();
    assert_eq!(
        critical.lines().count(),
        1 + s["critical"].as_array().unwrap().len()
    );
    let svg = std::fs::read_to_string(out.join("stability.svg")).unwrap();
    assert!(svg.trim_end().ends_with("</svg>"));
    for name in [
        "forward-euler",
        "symplectic-euler",
        "backward-euler",
        "baraff-witkin",
        "bdf2",
    ] {
        assert!(svg.contains(name), "no {name} panel");
    }
    // a legend names every colour and mark, and every decade of both axes is labelled, on each panel
    let texts: Vec<&str> = svg
        .split("</text>")
        .filter_map(|t| t.rsplit('>').next())
        .map(str::trim)
        .collect();
    for label in ["stable", "unstable", "failed", "estimate 2/ω_max"] {
        assert!(
            texts.contains(&label),
            "no legend entry {label:?}: {texts:?}"
        );
    }
    for label in ["10⁻⁵", "10⁻⁴", "10⁻³", "10⁻²", "10⁻¹", "10²", "10⁵", "10⁸"]
    {
        let n = texts.iter().filter(|t| **t == label).count();
        assert_eq!(n, 5, "{label} on {n} of the 5 panels");
    }
}

/// On a springs-only scene the baseline is swept too, and its symplectic Euler has the same critical
/// dt as drape's, both 2 / omega_max of the springs' Hessian.
#[test]
fn springs_sweep_includes_the_baseline_with_the_same_limit() {
    let dir = temp_dir("stability-springs");
    let scene = write_scene(&dir, "springs.toml", SPRINGS);
    let out = dir.join("out");
    let o = run(drape()
        .arg("stability")
        .arg(&scene)
        .args([
            "--spring-k",
            "1e2,1e5,1e8",
            "--dt",
            "1e-5,1e-3",
            "--integrators",
            "symplectic-euler,baseline",
            "--bisect",
            "-q",
            "--out",
        ])
        .arg(&out));
    assert_exit(&o, 0);
    let s = study(&out);
    assert_eq!(s["parameters"]["axis"], "spring-k");
    assert_critical_matches_estimate(&s, "symplectic-euler");
    assert_critical_matches_estimate(&s, "baseline");
    let rows = s["critical"].as_array().unwrap();
    for k in [1e2, 1e5, 1e8] {
        let at = |name: &str| {
            rows.iter()
                .find(|r| r["integrator"] == name && f(r, "stiffness") == k)
                .map(|r| f(r, "measured_stable"))
                .unwrap()
        };
        let (se, base) = (at("symplectic-euler"), at("baseline"));
        assert!(
            (se / base - 1.0).abs() <= 0.01,
            "drape {se:e} vs baseline {base:e} at k = {k:e}"
        );
    }
}

/// Every bad input exits 2 with a message naming the option, and writes nothing.
#[test]
fn bad_inputs_exit_2_and_write_nothing() {
    let dir = temp_dir("stability-bad");
    let membrane = write_scene(&dir, "membrane.toml", MEMBRANE);
    let springs = write_scene(&dir, "springs.toml", SPRINGS);
    let plate = "young = 1.0e5\npoisson = 0.3\nthickness = 1.0e-3";
    let explicit_constants = MEMBRANE
        .replacen(plate, "lambda = 10.0\nmu = 10.0", 1)
        .replacen(plate, "stiffness = 1e-3", 1);
    assert!(!explicit_constants.contains("young"));
    let explicit = write_scene(&dir, "explicit.toml", &explicit_constants);
    let cases: [(&Path, &[&str], &str); 9] = [
        (&membrane, &["--integrators", "leapfrog"], "--integrators"),
        (&membrane, &["--integrators", "baseline"], "baseline"),
        (&membrane, &["--dt", "0"], "--dt"),
        (&membrane, &["--dt", "1e-3,NaN"], "--dt"),
        (&membrane, &["--young=-5"], "--young"),
        (&membrane, &["--spring-k", "1e3"], "--spring-k"),
        (&springs, &["--young", "1e5"], "--young"),
        (&explicit, &["--young", "1e5"], "--young"),
        (&membrane, &["--steps", "0"], "--steps"),
    ];
    for (i, (scene, extra, named)) in cases.iter().enumerate() {
        let out = dir.join(format!("out{i}"));
        let o = run(drape()
            .arg("stability")
            .arg(scene)
            .args(*extra)
            .arg("--out")
            .arg(&out));
        assert_exit(&o, 2);
        let err = stderr(&o);
        assert!(
            err.contains(named),
            "{extra:?}: the message does not name {named}: {err}"
        );
        assert!(!out.exists(), "{extra:?} wrote {}", out.display());
    }
    // An empty list is refused by the parser, also with 2.
    let out = dir.join("empty");
    let o = run(drape()
        .arg("stability")
        .arg(&membrane)
        .args(["--dt", ""])
        .arg("--out")
        .arg(&out));
    assert_exit(&o, 2);
    assert!(!out.exists());
}

/// A directory holding an earlier study is refused (exit 2, naming --force) and left as it was;
/// with --force it is overwritten.
#[test]
fn an_earlier_study_is_kept_unless_force() {
    let dir = temp_dir("stability-force");
    let scene = write_scene(&dir, "membrane.toml", MEMBRANE);
    let out = dir.join("out");
    let args = [
        "--young",
        "1e4",
        "--dt",
        "1e-3",
        "--integrators",
        "symplectic-euler",
        "-q",
    ];
    assert_exit(
        &run(drape()
            .arg("stability")
            .arg(&scene)
            .args(args)
            .arg("--out")
            .arg(&out)),
        0,
    );
    let first = std::fs::read_to_string(out.join("stability.json")).unwrap();
    let o = run(drape()
        .arg("stability")
        .arg(&scene)
        .args([
            "--young",
            "1e6",
            "--dt",
            "1e-3",
            "--integrators",
            "symplectic-euler",
            "-q",
        ])
        .arg("--out")
        .arg(&out));
    assert_exit(&o, 2);
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("stability.json")).unwrap(),
        first
    );
    let o = run(drape()
        .arg("stability")
        .arg(&scene)
        .args([
            "--young",
            "1e6",
            "--dt",
            "1e-3",
            "--integrators",
            "symplectic-euler",
            "-q",
            "--force",
        ])
        .arg("--out")
        .arg(&out));
    assert_exit(&o, 0);
    let s = study(&out);
    assert_eq!(f(&s["cells"][0], "stiffness"), 1e6);
}

/// A Newton iteration capped at one iteration cannot converge on a stiff cloth at large steps: every such
/// cell must come out `failed`, with the count of non-converged steps and their largest residual, never
/// `stable`.
#[test]
fn non_converged_newton_steps_make_a_failed_cell_with_its_residual() {
    let dir = temp_dir("stability-newton");
    let capped = MEMBRANE.replace("steps = 1\n", "steps = 1\nmax_iterations = 1\n");
    assert!(capped.contains("max_iterations = 1"));
    let scene = write_scene(&dir, "capped.toml", &capped);
    let out = dir.join("out");
    let o = run(drape()
        .arg("stability")
        .arg(&scene)
        .args([
            "--young",
            "1e6",
            "--dt",
            "1e-2,1e-1",
            "--integrators",
            "backward-euler,bdf2",
        ])
        .args(["--steps", "20", "-q", "--out"])
        .arg(&out));
    assert_exit(&o, 0);
    let s = study(&out);
    let all = s["cells"].as_array().unwrap();
    assert_eq!(all.len(), 4);
    for c in all {
        assert_eq!(c["status"], "failed", "{c}");
        assert!(c["nonconverged_steps"].as_u64().unwrap() > 0, "{c}");
        let residual = f(c, "max_residual");
        assert!(residual > 1e-8 && residual.is_finite(), "{c}");
        assert!(
            c["reason"].as_str().unwrap().contains("did not converge"),
            "{c}"
        );
        assert!(c["newton_max"].as_u64().unwrap() <= 1, "{c}");
    }
}

#[test]
fn a_midedge_shell_is_swept_by_the_implicit_integrators_only() {
    let dir = temp_dir("stability-midedge");
    let text = MEMBRANE.replace("kind = \"hinge\"", "kind = \"midedge-bending\"");
    let scene = write_scene(&dir, "shell.toml", &text);
    let out = dir.join("out");
    let o = run(drape()
        .arg("stability")
        .arg(&scene)
        .args([
            "--young",
            "1e4,1e6",
            "--dt",
            "1e-3,1e-1",
            "--steps",
            "20",
            "-q",
            "--out",
        ])
        .arg(&out));
    assert_exit(&o, 0);
    let s = study(&out);
    let integrators: Vec<&str> = s["parameters"]["integrators"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(integrators, ["backward-euler", "baraff-witkin", "bdf2"]);
    let all = s["cells"].as_array().unwrap();
    assert_eq!(all.len(), 2 * 2 * 3);
    for c in all {
        assert_eq!(c["status"], "stable", "{c}");
    }
    assert!(s["critical"].as_array().is_none_or(|c| c.is_empty()));
    // Asking for an explicit one is refused before anything is written.
    let refused = dir.join("refused");
    let o = run(drape()
        .arg("stability")
        .arg(&scene)
        .args(["--integrators", "symplectic-euler,bdf2", "-q", "--out"])
        .arg(&refused));
    assert_exit(&o, 2);
    assert!(stderr(&o).contains("midedge-bending"), "{}", stderr(&o));
    assert!(!refused.exists());
}
