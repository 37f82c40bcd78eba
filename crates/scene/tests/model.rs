//! The model holds exactly what the scene declares; pin predicates select what a brute-force filter
//! selects; clamps build ghost hinges that pass the derivative check.

use std::path::Path;

use drape_forces::CheckOptions;
use drape_scene::predicate::{Predicate, TOLERANCE};
use drape_scene::{Scene, SceneErrorKind};
use nalgebra::Vector3;

fn scene(text: &str) -> Scene {
    Scene::from_str(text, "test.toml", Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

fn membrane(extra: &str) -> String {
    format!(
        r#"
[mesh]
grid = {{ size = [1.0, 1.0], cells = [10, 10] }}
[mass]
density = 0.1
[[energy]]
kind = "stvk"
young = 1.0e4
poisson = 0.3
thickness = 1.0e-3
[[pin]]
where = "x <= 0"
[solve]
kind = "symplectic-euler"
dt = 0.001
steps = 1
{extra}
"#
    )
}

const HINGE: &str = r#"
[[energy]]
kind = "hinge"
young = 1.0e4
poisson = 0.3
thickness = 1.0e-3
"#;

#[test]
fn a_scene_without_bending_builds_no_hinges() {
    let s = scene(&membrane(""));
    assert!(!s.mesh().built_topology().hinges);
    // The count of interior edges is reported without building them.
    // Interior edges of 10 x 10 cells: 90 horizontal, 90 vertical, 100 diagonals.
    assert_eq!(s.describe().hinges, 2 * 10 * 9 + 10 * 10);
    assert!(!s.mesh().built_topology().hinges);
    let s = scene(&format!("{}{HINGE}", membrane("")));
    assert!(s.mesh().built_topology().hinges);
    assert_eq!(s.describe().terms[1].elements, s.describe().hinges);
}

#[test]
fn a_scene_without_wind_evaluates_no_field() {
    let s = scene(&membrane(""));
    assert!(s.model().fields().is_empty());
    assert!(s.describe().fields.is_empty());
    let s = scene(&membrane(
        "[load]\nwind = { kind = \"classic\", scale = 0.1 }",
    ));
    assert_eq!(s.describe().fields, ["classic-wind"]);
    let s = scene(&membrane(
        "[load]\nwind = { kind = \"aerodynamic\", air_velocity = [1, 0, 0] }",
    ));
    assert_eq!(s.model().fields().len(), 1);
}

#[test]
fn one_ring_fd_is_built_only_when_chosen() {
    let s = scene(&format!("{}{HINGE}", membrane("")));
    let methods: Vec<String> = s
        .describe()
        .terms
        .iter()
        .map(|t| t.method.clone())
        .collect();
    assert_eq!(methods, ["reduced-ad", "reduced-ad"]);
    let s = scene(&format!(
        "forces = \"one-ring-fd\"\n{}{HINGE}",
        membrane("")
    ));
    let methods: Vec<String> = s
        .describe()
        .terms
        .iter()
        .map(|t| t.method.clone())
        .collect();
    assert_eq!(methods, ["one-ring-fd", "one-ring-fd"]);
    // Both give the same forces to finite-difference accuracy.
    let mut ad = scene(&format!("{}{HINGE}", membrane("")));
    let mut fd = scene(&format!(
        "forces = \"one-ring-fd\"\n{}{HINGE}",
        membrane("")
    ));
    let x: Vec<Vector3<f64>> = ad
        .mesh()
        .positions()
        .iter()
        .map(|p| Vector3::new(p.x * 1.01, p.y, 0.05 * (3.0 * p.x).sin() * p.y))
        .collect();
    let g_ad = ad
        .model_mut()
        .potential_mut()
        .gradient(&x)
        .unwrap()
        .1
        .to_vec();
    let g_fd = fd
        .model_mut()
        .potential_mut()
        .gradient(&x)
        .unwrap()
        .1
        .to_vec();
    let num: f64 = g_ad
        .iter()
        .zip(&g_fd)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let den: f64 = g_ad.iter().map(|a| a * a).sum::<f64>().sqrt();
    assert!(num <= 1e-6 * den, "relative difference {:e}", num / den);
}

#[test]
fn gravity_and_drag_appear_only_when_declared() {
    let s = scene(&membrane(""));
    assert_eq!(s.describe().gravity, Vector3::zeros());
    assert_eq!(s.describe().drag, 0.0);
    let s = scene(&membrane("[load]\ngravity = [0, 0, -9.81]\ndrag = 0.5"));
    assert_eq!(s.describe().gravity, Vector3::new(0.0, 0.0, -9.81));
    assert_eq!(s.describe().drag, 0.5);
}

/// A direct test of a position with tolerance `t`.
type Filter = fn(&Vector3<f64>, f64) -> bool;

/// A 10 x 10 grid of the unit square, with every predicate checked against a direct filter that applies
/// the documented tolerance rules.
#[test]
fn pin_predicates_select_exactly_what_a_brute_force_filter_selects() {
    let cases: [(&str, Filter); 5] = [
        ("x <= 0.0", |p, t| p.x <= t),
        ("x >= 1 and y <= 0", |p, t| p.x >= 1.0 - t && p.y <= t),
        ("x < 0.1 or x > 0.9", |p, t| p.x < 0.1 - t || p.x > 0.9 + t),
        ("(x < 0.35 or y == 0.5) and 0.2 <= y", |p, t| {
            (p.x < 0.35 - t || (p.y - 0.5).abs() <= t) && p.y >= 0.2 - t
        }),
        ("z == 0 and x > 0.45 and x < 0.55", |p, t| {
            p.z.abs() <= t && p.x > 0.45 + t && p.x < 0.55 - t
        }),
    ];
    for (text, brute) in cases {
        let s = scene(&membrane("").replace("where = \"x <= 0\"", &format!("where = \"{text}\"")));
        let x = s.mesh().positions();
        let tol = TOLERANCE * 2f64.sqrt();
        let expected: Vec<usize> = (0..x.len()).filter(|&v| brute(&x[v], tol)).collect();
        let got: Vec<usize> = (0..x.len())
            .filter(|&v| s.model().pins().is_pinned(v))
            .collect();
        assert!(!expected.is_empty(), "{text}");
        assert_eq!(got, expected, "{text}");
    }
    // The tolerance catches round-off: a coordinate 1e-12 off the boundary is on it.
    let p = Predicate::parse("x <= 0.3").unwrap();
    assert!(p.holds(&Vector3::new(0.3 + 1e-12, 0.0, 0.0), 1e-9));
    assert!(!p.holds(&Vector3::new(0.3 + 1e-6, 0.0, 0.0), 1e-9));
}

#[test]
fn named_grid_corners_and_edges_follow_the_grid_plane() {
    let base = membrane("").replace("cells = [10, 10] }", "cells = [4, 2], plane = \"xz\" }");
    let s = scene(&base.replace("where = \"x <= 0\"", "corners = [\"x0z1\", \"x1z1\"]"));
    let x = s.mesh().positions();
    let pinned: Vec<Vector3<f64>> = (0..x.len())
        .filter(|&v| s.model().pins().is_pinned(v))
        .map(|v| x[v])
        .collect();
    assert_eq!(
        pinned,
        [Vector3::new(0.0, 0.0, 1.0), Vector3::new(1.0, 0.0, 1.0)]
    );
    let s = scene(&base.replace("where = \"x <= 0\"", "edges = [\"z0\"]"));
    assert_eq!(s.describe().pinned_dofs, 3 * 5);
    // A corner name of another plane is an error that names the right ones.
    let e = Scene::from_str(
        &base.replace("where = \"x <= 0\"", "corners = [\"x0y1\"]"),
        "t.toml",
        Path::new("."),
    )
    .unwrap_err();
    assert!(
        matches!(e.kind(), SceneErrorKind::Unsupported { .. }),
        "{e}"
    );
    assert!(e.to_string().contains("x0z0"), "{e}");
}

#[test]
fn prescribed_motions_set_the_initial_velocity_of_pinned_vertices() {
    let text = membrane("[initial]\nvelocity = [0, 0, 1]").replace(
        "where = \"x <= 0\"",
        "where = \"x <= 0\"\nvelocity = [0.5, 0, 0]",
    );
    let s = scene(&text);
    let st = s.initial_state();
    for v in 0..st.x.len() {
        let expected = if s.model().pins().is_pinned(v) {
            Vector3::new(0.5, 0.0, 0.0)
        } else {
            Vector3::new(0.0, 0.0, 1.0)
        };
        assert_eq!(st.v[v], expected, "vertex {v}");
    }
}

#[test]
fn a_clamp_pins_its_edge_and_adds_ghost_hinges_that_pass_the_derivative_check() {
    let text = format!("{}{HINGE}\n[[clamp]]\nwhere = \"y <= 0\"\n", membrane(""));
    let s = scene(&text);
    let info = s.describe();
    let clamp = info
        .terms
        .iter()
        .find(|t| t.name == "clamp")
        .expect("a clamp term");
    assert_eq!(
        clamp.elements, 10,
        "one ghost hinge per boundary edge along y = 0"
    );
    // Pins: the left edge (11) and the bottom edge (11), sharing a corner.
    assert_eq!(info.pinned_dofs, 3 * 21);
    let terms = s.checkable_terms().unwrap();
    assert_eq!(terms.len(), 3);
    let options = CheckOptions::default();
    for t in &terms {
        let x = t.perturbed(s.mesh().positions(), 0.05, 7);
        let report = t.check(&x, &options).unwrap();
        assert!(report.passed(), "{report}");
    }
    // Without bending the clamp is its pins alone.
    let s = scene(&format!(
        "{}\n[[clamp]]\nwhere = \"y <= 0\"\n",
        membrane("")
    ));
    assert!(s.describe().terms.iter().all(|t| t.name != "clamp"));
}
