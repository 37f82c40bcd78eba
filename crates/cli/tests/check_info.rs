//! `drape check` and `drape info` on shipped scenes.

mod common;

use common::*;

#[test]
fn check_passes_on_a_valid_scene_with_a_table_per_term_and_state() {
    let o = run(drape().arg("check").arg(scene("membrane_static.toml")));
    assert_exit(&o, 0);
    let out = stdout(&o);
    // One table per term at each of the two states: the term names come from `info`.
    let info = stdout(&run(drape().arg("info").arg(scene("membrane_static.toml"))));
    let terms = term_names(&info);
    assert!(!terms.is_empty(), "info lists terms:\n{info}");
    for t in &terms {
        let tables = out.matches(&format!("{t}: ")).count();
        assert!(tables >= 2, "term {t}: {tables} tables in\n{out}");
    }
    assert!(
        out.contains("rest state") && out.contains("perturbed state"),
        "{out}"
    );
    assert!(
        out.contains("step") && out.contains("gradient FD/AD"),
        "{out}"
    );
    assert!(!out.contains("FAIL"), "{out}");
}

#[test]
fn check_exits_1_and_says_fail_when_a_comparison_misses_its_tolerance() {
    // Central differences cannot reach 1e-14 relative (their best is near 1e-10): every term fails.
    let o = run(drape()
        .arg("check")
        .arg(scene("membrane_static.toml"))
        .args(["--fd-tolerance", "1e-14"]));
    assert_exit(&o, 1);
    let out = stdout(&o);
    assert!(out.contains("FAIL: FD Hessian"), "{out}");
    assert!(out.contains("FAIL: one-ring FD gradient"), "{out}");
    assert!(
        out.contains("FAILED: stvk at the rest state; stvk at the perturbed state"),
        "{out}"
    );
}

#[test]
fn check_refuses_bad_options_with_2() {
    for args in [
        &["--amplitude", "0"][..],
        &["--amplitude", "nan"],
        &["--fd-tolerance=-1"],
        &["--max-vertices", "0"],
    ] {
        let o = run(drape()
            .arg("check")
            .arg(scene("membrane_static.toml"))
            .args(args));
        assert_exit(&o, 2);
        let option = args[0].split('=').next().unwrap();
        assert!(stderr(&o).contains(option), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn check_runs_the_default_scene_when_none_is_given() {
    let o = run(drape().arg("check"));
    assert_exit(&o, 0);
    assert!(stdout(&o).contains("PASS"));
}

#[test]
fn info_counts_match_the_membrane_static_scene() {
    let o = run(drape().arg("info").arg(scene("membrane_static.toml")));
    assert_exit(&o, 0);
    let out = stdout(&o);
    // A 12 x 6 cell grid: 13 x 7 vertices, 2 triangles per cell.
    assert_eq!(number(&out, "vertices"), 91.0);
    assert_eq!(number(&out, "triangles"), 144.0);
    assert_eq!(number(&out, "DOFs"), 273.0);
    // Interior edges of the grid: edges - boundary edges; every interior edge is a hinge.
    let edges = number(&out, "edges");
    let boundary = 2.0 * (12.0 + 6.0);
    assert_eq!(edges, 12.0 * 7.0 + 13.0 * 6.0 + 12.0 * 6.0);
    assert_eq!(number(&out, "hinges"), edges - boundary);
    let mass = number(&out, "total mass");
    assert!(mass > 0.0);
    let dt = number(&out, "critical time step");
    assert!(dt > 0.0 && dt.is_finite(), "{out}");
}

#[test]
fn info_runs_the_default_scene_when_none_is_given() {
    let o = run(drape().arg("info"));
    assert_exit(&o, 0);
    assert!(number(&stdout(&o), "critical time step") > 0.0);
}

/// The first number after `label:` on its line.
fn number(text: &str, label: &str) -> f64 {
    let key = format!("{label}:");
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with(&key))
        .unwrap_or_else(|| panic!("no line starting with {key:?} in\n{text}"));
    line.trim_start()[key.len()..]
        .split_whitespace()
        .find_map(|t| t.trim_end_matches(',').parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no number in {line:?}"))
}

/// The term names of `info`'s term table (lines `  - NAME (method ..., N elements)`).
fn term_names(info: &str) -> Vec<String> {
    info.lines()
        .filter_map(|l| l.trim_start().strip_prefix("- "))
        .filter_map(|l| l.split_whitespace().next())
        .map(String::from)
        .collect()
}

#[test]
fn check_and_info_cover_the_director_unknowns_of_a_midedge_shell() {
    // cylinder_shell.toml: a curved, clamped midedge shell. `drape check` differentiates at every node
    // (vertices and directors): reduced AD against plain AD, one-ring FD against both.
    let o = run(drape()
        .arg("check")
        .arg(scene("cylinder_shell.toml"))
        .args(["--max-vertices", "400"]));
    assert_exit(&o, 0);
    let out = stdout(&o);
    assert!(out.contains("midedge-bending: "), "{out}");
    assert!(out.contains("reduced-ad vs ad"), "{out}");
    assert!(out.contains("PASSED"), "{out}");
    let info = stdout(&run(drape().arg("info").arg(scene("cylinder_shell.toml"))));
    // 16 x 12 cells of an open half-cylinder: 17 x 13 vertices, 3 x 16 x 12 + 16 + 12 edges
    let (v, e) = (17 * 13, 3 * 16 * 12 + 16 + 12);
    assert!(info.contains(&format!("director unknowns: {e}")), "{info}");
    assert!(info.contains(&format!("DOFs: {}", 3 * v + e)), "{info}");
    assert!(info.contains("critical time step: none"), "{info}");
}
