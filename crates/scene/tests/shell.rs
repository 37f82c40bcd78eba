//! What shell problems need from a scene: the midedge shell's edge unknowns (built only when declared),
//! pins that hold some coordinates, point loads, and clamps on a midedge shell.

use std::path::Path;

use drape_integrate::{IntegrateError, solve_static};
use drape_scene::{Scene, SceneErrorKind};
use nalgebra::Vector3;

fn scene(text: &str) -> Scene {
    Scene::from_str(text, "test.toml", Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

fn error(text: &str) -> drape_scene::SceneError {
    match Scene::from_str(text, "test.toml", Path::new(".")) {
        Ok(_) => panic!("the scene was accepted:\n{text}"),
        Err(e) => e,
    }
}

/// A unit plate, `n x n` cells of `pattern`, StVK + `bending`, with `extra` appended.
fn plate(n: usize, pattern: &str, bending: &str, extra: &str) -> String {
    format!(
        r#"
[mesh]
grid = {{ size = [1.0, 1.0], cells = [{n}, {n}], diagonal = "{pattern}" }}
[mass]
density = 1.0
[[energy]]
kind = "stvk"
young = 1.0e6
poisson = 0.3
thickness = 0.01
[[energy]]
kind = "{bending}"
young = 1.0e6
poisson = 0.3
thickness = 0.01
{extra}
"#
    )
}

const STATIC: &str = r#"
[load]
gravity = [0.0, 0.0, -7e-4]
[solve]
kind = "static"
load_steps = 1
projection = "none"
tolerance = 1e-7
"#;

const D: f64 = 1.0e6 * 1e-6 / (12.0 * (1.0 - 0.09));
const Q: f64 = 7e-4;
const NAVIER: f64 = 0.004_062_35;
const CLAMPED: f64 = 0.001_265_32;

/// The centre deflection after a static solve, as `w D / (q a^4)`.
fn centre_coefficient(mut s: Scene) -> f64 {
    let mut state = s.initial_state();
    let params = s.static_params().expect("a static scene");
    let r = solve_static(s.model_mut(), &mut state, &params).unwrap();
    assert!(r.converged, "{r:?}");
    let centre = s
        .mesh()
        .positions()
        .iter()
        .position(|p| (p - Vector3::new(0.5, 0.5, 0.0)).norm() < 1e-9)
        .expect("a vertex at the centre");
    -(state.x[centre].z - s.mesh().positions()[centre].z) * D / Q
}

#[test]
fn only_a_midedge_scene_has_edge_unknowns() {
    let pins = "[[pin]]\nwhere = \"x <= 0\"\n";
    let hinge = scene(&(plate(4, "ij", "hinge", pins) + STATIC));
    let m = hinge.model();
    assert_eq!(m.num_nodes(), m.num_vertices());
    assert!(!m.has_directors());
    assert_eq!(hinge.initial_state().x.len(), hinge.mesh().num_vertices());
    assert_eq!(m.free_dofs(), 3 * (25 - 5));

    let shell = scene(&(plate(4, "ij", "midedge-bending", pins) + STATIC));
    let (m, mesh) = (shell.model(), shell.mesh());
    assert_eq!(m.num_vertices(), mesh.num_vertices());
    assert_eq!(m.num_nodes(), mesh.num_vertices() + mesh.edges().len());
    assert!(m.has_directors());
    let x0 = shell.initial_state();
    assert_eq!(x0.x.len(), m.num_nodes());
    assert!(
        x0.x[m.num_vertices()..]
            .iter()
            .all(|d| *d == Vector3::zeros())
    );
    // every director is free in its slot x only
    assert_eq!(m.free_dofs(), 3 * 20 + mesh.edges().len());
}

#[test]
fn explicit_integrators_refuse_director_unknowns_by_name() {
    // In a scene: an Unsupported error at the solve kind, before anything is built or written.
    for kind in ["forward-euler", "symplectic-euler"] {
        let text = plate(3, "ij", "midedge-bending", "")
            + &format!("[solve]\nkind = \"{kind}\"\ndt = 1e-4\nsteps = 1\n");
        let e = error(&text);
        match e.kind() {
            SceneErrorKind::Unsupported { key, why } => {
                assert_eq!(key, "solve.kind");
                assert!(
                    why.contains("director") && why.contains("backward-euler"),
                    "{why}"
                );
            }
            other => panic!("{other:?}"),
        }
        assert!(e.line().is_some(), "{e}");
    }
    // In the library: the integrator itself refuses the model.
    let text = plate(3, "ij", "midedge-bending", "")
        + "[solve]\nkind = \"backward-euler\"\ndt = 1e-4\nsteps = 1\n";
    let mut s = scene(&text);
    let mut state = s.initial_state();
    for mut integrator in [
        Box::new(drape_integrate::ForwardEuler) as Box<dyn drape_integrate::Integrator>,
        Box::new(drape_integrate::SymplecticEuler),
    ] {
        let e = integrator
            .step(s.model_mut(), &mut state, 1e-4)
            .unwrap_err();
        assert!(matches!(e, IntegrateError::Unsupported { .. }), "{e:?}");
        assert!(e.to_string().contains("backward-euler"), "{e}");
    }
    assert!(drape_integrate::critical_time_step(s.model_mut(), &state.x).is_err());
}

#[test]
fn midedge_simply_supported_plate_is_near_navier_and_improves_with_refinement() {
    // Linear regime (w ~ 0.3% of h). The figures of docs/validation.md: 1.051 at n = 8, 1.013 at 16.
    let support = "[[pin]]\nwhere = \"x <= 0 or x >= 1 or y <= 0 or y >= 1\"\n";
    let c8 = centre_coefficient(scene(
        &(plate(8, "alternating", "midedge-bending", support) + STATIC),
    ));
    let c16 = centre_coefficient(scene(
        &(plate(16, "alternating", "midedge-bending", support) + STATIC),
    ));
    let (r8, r16) = (c8 / NAVIER, c16 / NAVIER);
    assert!(
        (r8 - 1.051).abs() < 0.01 && (r16 - 1.013).abs() < 0.005,
        "{r8} {r16}"
    );
    let order = ((r8 - 1.0) / (r16 - 1.0)).log2();
    assert!(order > 1.8, "observed order {order}");
}

#[test]
fn a_clamp_on_a_midedge_plate_holds_the_slope() {
    // Clamped on all four sides: within 10% of the clamped value at n = 16 (1.083 in docs/validation.md),
    // far below the simply supported deflection (3.2x), so the clamp holds rotation, not only w.
    let clamp = "[[clamp]]\nwhere = \"x <= 0 or x >= 1 or y <= 0 or y >= 1\"\n";
    let c = centre_coefficient(scene(
        &(plate(16, "alternating", "midedge-bending", clamp) + STATIC),
    ));
    let r = c / CLAMPED;
    assert!(r > 1.0 && r < 1.1, "clamped / exact = {r}");
}

#[test]
fn a_component_pin_holds_only_its_coordinates() {
    // z-rollers on all four sides: a simply supported plate again, but free to slide in its plane.
    let rollers = "[[pin]]\nwhere = \"x <= 0 or x >= 1 or y <= 0 or y >= 1\"\ncomponents = [\"z\"]\n\
                   [[pin]]\nvertices = [0]\ncomponents = [\"x\", \"y\"]\n\
                   [[pin]]\nvertices = [8]\ncomponents = [\"y\"]\n";
    let s = scene(&(plate(8, "ij", "midedge-bending", rollers) + STATIC));
    let boundary = 32;
    assert_eq!(
        s.model().free_dofs(),
        3 * 81 - boundary - 3 + s.mesh().edges().len(),
        "vertex 0 combines z with x, y; vertex 8 holds y and z"
    );
    assert_eq!(
        s.model().pins().held_components(0).map(|c| c.names()),
        Some("xyz".to_string())
    );
    assert_eq!(
        s.model().pins().held_components(8).map(|c| c.names()),
        Some("yz".to_string())
    );
    let r = centre_coefficient(s) / NAVIER;
    // in the linear regime the in-plane freedom changes nothing: the same answer as full pins
    assert!((r - 1.05).abs() < 0.02, "{r}");
}

#[test]
fn a_moving_partial_pin_moves_only_its_components() {
    let pull = "[[pin]]\nwhere = \"x <= 0\"\n\
                [[pin]]\nwhere = \"x >= 1\"\ncomponents = [\"x\"]\nvelocity = [0.1, 0.2, 0.3]\n\
                [solve]\nkind = \"backward-euler\"\ndt = 0.01\nsteps = 1\n";
    let mut s = scene(&plate(4, "ij", "hinge", pull));
    let mut state = s.initial_state();
    let right: Vec<usize> = (0..25)
        .filter(|&v| s.mesh().positions()[v].x >= 1.0 - 1e-12)
        .collect();
    let mut integrator = s.integrator().unwrap();
    for _ in 0..3 {
        integrator.step(s.model_mut(), &mut state, 0.01).unwrap();
    }
    for &v in &right {
        let (x, x0) = (state.x[v], s.mesh().positions()[v]);
        assert!(
            (x.x - (x0.x + 0.1 * 0.03)).abs() < 1e-12,
            "held x follows the motion"
        );
        assert!(
            (x.y - x0.y - 0.2 * 0.03).abs() > 1e-6,
            "free y does not follow it: {x:?}"
        );
        assert!((state.v[v].x - 0.1).abs() < 1e-12);
    }
}

#[test]
fn bad_components_are_named_errors() {
    for (bad, what) in [
        ("components = []", "component"),
        ("components = [\"x\", \"x\"]", "twice"),
        ("components = [\"w\"]", "w"),
    ] {
        let text = plate(
            3,
            "ij",
            "hinge",
            &format!("[[pin]]\nvertices = [0]\n{bad}\n"),
        ) + STATIC;
        let e = error(&text);
        let msg = e.to_string();
        assert!(e.line().is_some(), "{msg}");
        assert!(msg.contains(what) && msg.contains("components"), "{msg}");
    }
}

#[test]
fn point_loads_equal_the_gravity_they_replace() {
    // Constant masses, so gravity is the same force on every vertex: [[force]] on every vertex with m g
    // must give the same static answer (a clamped cantilever, large deflection, two load steps).
    let base = |load: &str| {
        format!(
            r#"
[mesh]
grid = {{ size = [1.0, 1.0], cells = [6, 6] }}
[mass]
per_vertex = 1.0e-4
[[energy]]
kind = "stvk"
young = 1.0e6
poisson = 0.3
thickness = 1.0e-2
[[energy]]
kind = "midedge-bending"
young = 1.0e6
poisson = 0.3
thickness = 1.0e-2
[[clamp]]
where = "x <= 0"
{load}
[solve]
kind = "static"
load_steps = 2
tolerance = 1e-10
"#
        )
    };
    let solve = |text: String| {
        let mut s = scene(&text);
        let mut state = s.initial_state();
        let p = s.static_params().unwrap();
        let r = solve_static(s.model_mut(), &mut state, &p).unwrap();
        assert!(r.converged);
        state.x
    };
    let a = solve(base("[load]\ngravity = [0.0, 0.0, -9.81]"));
    let b = solve(base(
        "[[force]]\nwhere = \"x >= 0\"\nforce = [0.0, 0.0, -9.81e-4]",
    ));
    let tip = a.iter().take(49).map(|p| p.z.abs()).fold(0.0, f64::max);
    assert!(tip > 1e-3, "the load bends the sheet: {tip}");
    for (p, q) in a.iter().zip(&b) {
        assert!((p - q).norm() <= 1e-9 * tip, "{p:?} vs {q:?}");
    }
}

#[test]
fn a_force_without_a_force_key_or_with_nan_is_an_error() {
    let e = error(&(plate(3, "ij", "hinge", "[[force]]\nvertices = [0]\n") + STATIC));
    assert!(e.to_string().contains("force"), "{e}");
    let e = error(
        &(plate(
            3,
            "ij",
            "hinge",
            "[[force]]\nvertices = [0]\nforce = [0, nan, 0]\n",
        ) + STATIC),
    );
    assert!(e.to_string().contains("force"), "{e}");
}

#[test]
fn the_baseline_refuses_component_pins_point_loads_and_mirror_planes() {
    let springs = |extra: &str| {
        format!(
            r#"
[mesh]
grid = {{ size = [1.0, 1.0], cells = [3, 3] }}
[mass]
density = 0.1
[[energy]]
kind = "springs"
structural = {{ stiffness = 100.0 }}
{extra}
[solve]
kind = "symplectic-euler"
dt = 0.001
steps = 1
"#
        )
    };
    // each refusal names the key and its place: (extra text, key, line of the refused value counted from
    // the first line of `extra`, which is line 9 of the scene)
    for (extra, key, line) in [
        (
            "[[pin]]\nvertices = [0]\ncomponents = [\"z\"]",
            "pin.components",
            2,
        ),
        (
            "[[pin]]\nvertices = [0]\n[[pin]]\nvertices = [1]\nrelease_at = 0.5",
            "pin",
            4,
        ),
        ("[[force]]\nvertices = [0]\nforce = [0, 0, 1]", "force", 0),
        (
            "[[symmetry]]\nwhere = \"x <= 0\"\nnormal = \"x\"",
            "symmetry",
            0,
        ),
        (
            "[load]\nwind = { kind = \"constant\", force_per_area = [0, 0, 1] }",
            "load.wind",
            1,
        ),
    ] {
        let text = springs(extra);
        let s = Scene::from_str(&text, "test.toml", Path::new("."))
            .unwrap_or_else(|e| panic!("{extra}: {e}"));
        let e = s
            .baseline()
            .expect("a springs scene has a baseline")
            .unwrap_err();
        match e.kind() {
            SceneErrorKind::Unsupported { key: k, .. } => assert_eq!(k, key),
            other => panic!("{other:?}"),
        }
        assert_eq!(e.line(), Some(9 + line), "{extra}: {e}");
        assert!(
            e.to_string()
                .starts_with(&format!("test.toml:{}:", 9 + line)),
            "{e}"
        );
    }
}

#[test]
fn the_tan_range_guard_makes_newton_backtrack_not_fail() {
    // A cantilever strip under a tip load of K = P L^2 / (E I) = 18 in one load step: Newton's steps from
    // the flat strip overshoot to rotations of higher (or, past tan's range, infinite) energy; the line
    // search must cut them (it never accepts a non-finite energy) and still reach the equilibrium.
    let text = r#"
[mesh]
grid = { size = [1.0, 0.1], cells = [20, 2], diagonal = "crossed" }
[mass]
density = 1.0
[[energy]]
kind = "stvk"
young = 1.0e6
poisson = 0.0
thickness = 0.01
[[energy]]
kind = "midedge-bending"
young = 1.0e6
poisson = 0.0
thickness = 0.01
[[clamp]]
where = "x <= 0"
[[force]]
where = "x >= 1"
force = [0.0, 0.0, -0.05]
[solve]
kind = "static"
load_steps = 1
max_iterations = 200
tolerance = 1e-9
"#;
    let mut s = scene(text);
    let mut state = s.initial_state();
    let p = s.static_params().unwrap();
    let r = solve_static(s.model_mut(), &mut state, &p).unwrap();
    assert!(r.converged, "{r:?}");
    assert!(
        r.line_search_backtracks > 0,
        "the line search had to cut steps: {r:?}"
    );
    let e = s.model_mut().energies(&state).unwrap();
    assert!(e.elastic.is_finite() && e.elastic > 0.0, "{e:?}");
    // the tip went far down and back: a large rotation, not a small-deflection answer
    let tip = state.x[..s.mesh().num_vertices()]
        .iter()
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min);
    assert!(tip < -0.5, "tip deflection {tip}");
}

#[test]
fn a_quarter_plate_with_two_mirror_planes_equals_the_whole_plate() {
    // The alternating pattern is mirror symmetric about every grid line, so the 8 x 8 quarter of the
    // 16 x 16 simply supported plate, with [[symmetry]] on x = 1/2 and y = 1/2, is the same discrete
    // problem: the same centre deflection, to the solver's tolerance. With component pins alone the
    // symmetry edges would be hinges (docs/shells.md measured 2.2-2.8x on the pinched cylinder).
    let support = "[[pin]]\nwhere = \"x <= 0 or x >= 1 or y <= 0 or y >= 1\"\n";
    let whole = centre_coefficient(scene(
        &(plate(16, "alternating", "midedge-bending", support) + STATIC),
    ));
    let quarter = |mirror: &str| {
        let text = plate(8, "alternating", "midedge-bending", mirror)
            .replace("size = [1.0, 1.0]", "size = [0.5, 0.5]")
            + STATIC;
        let mut s = scene(&text);
        let mut state = s.initial_state();
        let params = s.static_params().unwrap();
        let r = solve_static(s.model_mut(), &mut state, &params).unwrap();
        assert!(r.converged, "{r:?}");
        let corner = s
            .mesh()
            .positions()
            .iter()
            .position(|p| (p - Vector3::new(0.5, 0.5, 0.0)).norm() < 1e-9)
            .unwrap();
        (-state.x[corner].z * D / Q, s)
    };
    let (q, s) = quarter(
        "[[pin]]\nwhere = \"x <= 0 or y <= 0\"\n\
         [[symmetry]]\nwhere = \"x >= 0.5\"\nnormal = \"x\"\n\
         [[symmetry]]\nwhere = \"y >= 0.5\"\nnormal = \"y\"\n",
    );
    assert!(
        (q / whole - 1.0).abs() < 1e-6,
        "quarter {q} vs whole {whole}"
    );
    // the mirror planes hold their normal coordinate only; the corner vertex both
    let corner = (0..81).find(|&v| s.mesh().positions()[v] == Vector3::new(0.5, 0.5, 0.0));
    assert_eq!(
        s.model()
            .pins()
            .held_components(corner.unwrap())
            .map(|c| c.names()),
        Some("xy".to_string())
    );
    // component pins alone: the symmetry edges are hinges, and the plate is far too soft
    let (hinged, _) = quarter(
        "[[pin]]\nwhere = \"x <= 0 or y <= 0\"\n\
         [[pin]]\nwhere = \"x >= 0.5\"\ncomponents = [\"x\"]\n\
         [[pin]]\nwhere = \"y >= 0.5\"\ncomponents = [\"y\"]\n",
    );
    assert!(hinged > 1.5 * whole, "hinged {hinged} vs whole {whole}");
}

#[test]
fn a_mirror_plane_with_hinge_bending_or_without_a_normal_is_refused() {
    let mirror = "[[symmetry]]\nwhere = \"x >= 1\"\nnormal = \"x\"\n[[pin]]\nwhere = \"x <= 0\"\n";
    let e = error(&(plate(4, "ij", "hinge", mirror) + STATIC));
    match e.kind() {
        SceneErrorKind::Unsupported { key, why } => {
            assert_eq!(key, "symmetry[0].where");
            assert!(why.contains("midedge-bending"), "{why}");
        }
        other => panic!("{other:?}"),
    }
    let e = error(
        &(plate(
            4,
            "ij",
            "midedge-bending",
            "[[symmetry]]\nwhere = \"x >= 1\"\n",
        ) + STATIC),
    );
    assert!(e.to_string().contains("normal"), "{e}");
}

/// A static solve that starts at its own equilibrium with no load (a clamped or pinned sheet at rest)
/// converges at once and leaves the sheet where it was, for every bending model and for a membrane alone.
/// Its forces are round-off, so only the stagnation rule can end it: before that rule every load step ran
/// to its iteration limit and the solve failed after 1400 iterations.
#[test]
fn a_static_solve_from_a_load_free_equilibrium_converges_at_once() {
    for bending in ["", "hinge", "quadratic-bending", "midedge-bending"] {
        for support in ["[[clamp]]\nedges = [\"x0\"]", "[[pin]]\nedges = [\"x0\"]"] {
            if bending == "quadratic-bending" && support.starts_with("[[clamp]]") {
                continue; // clamps with quadratic bending are refused by the scene (Unsupported)
            }
            if bending.is_empty() && support.starts_with("[[clamp]]") {
                continue; // a clamp needs a bending term
            }
            let term = if bending.is_empty() {
                String::new()
            } else {
                format!(
                    "[[energy]]\nkind = \"{bending}\"\nyoung = 1.0e5\npoisson = 0.3\nthickness = 1.0e-3\n"
                )
            };
            let text = format!(
                r#"
[mesh]
grid = {{ size = [1.0, 0.5], cells = [4, 2] }}
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 1.0e5
poisson = 0.3
thickness = 1.0e-3
{term}
{support}
[solve]
kind = "static"
"#
            );
            let mut s = scene(&text);
            let mut state = s.initial_state();
            let start = state.x.clone();
            let params = s.static_params().expect("a static scene");
            let r = solve_static(s.model_mut(), &mut state, &params)
                .unwrap_or_else(|e| panic!("{bending} {support}: {e}"));
            assert!(r.converged, "{bending} {support}: {r:?}");
            assert!(
                r.newton_iterations <= 3 * r.load_steps.max(1),
                "{bending} {support}: {} Newton iterations over {} load steps",
                r.newton_iterations,
                r.load_steps
            );
            let moved = start
                .iter()
                .zip(&state.x)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            assert!(moved < 1e-12, "{bending} {support}: moved {moved:e}");
        }
    }
}

/// A static solve's reported residual is that of the state it returns, also when Newton stopped on its
/// step criterion: the free-DOF force imbalance recomputed here from the energy's gradient and the load
/// is the same size. (It was the residual before the last Newton step, orders of magnitude larger.)
#[test]
fn a_static_reports_the_residual_of_the_state_it_returns() {
    for bending in ["midedge-bending", "hinge"] {
        let text = format!(
            r#"
[mesh]
grid = {{ size = [1.0, 1.0], cells = [8, 8] }}
[mass]
density = 1.0
[[energy]]
kind = "stvk"
young = 1.0e7
poisson = 0.3
thickness = 0.01
[[energy]]
kind = "{bending}"
young = 1.0e7
poisson = 0.3
thickness = 0.01
[[pin]]
where = "x == 0 or x == 1 or y == 0 or y == 1"
[load]
gravity = [0.0, 0.0, -1e-3]
[solve]
kind = "static"
"#
        );
        let mut s = scene(&text);
        let mut state = s.initial_state();
        // a loose step tolerance, so that Newton stops on its step criterion well before round-off
        let mut params = s.static_params().expect("a static scene");
        params.newton.step_tolerance = 0.05;
        params.newton.gradient_tolerance = 1e-14;
        let r = solve_static(s.model_mut(), &mut state, &params).unwrap();
        assert!(r.converged, "{bending}: {r:?}");
        let model = s.model_mut();
        let g = model.gravity();
        let masses = model.masses().to_vec();
        let free = model.pins().free_dofs().to_vec();
        let n = masses.len();
        let (_, gradient) = model.potential_mut().gradient(&state.x).unwrap();
        let (mut imbalance, mut load) = (0.0, 0.0);
        for &d in free.iter().filter(|&&d| (d as usize) < 3 * n) {
            let (i, c) = (d as usize / 3, d as usize % 3);
            let f = masses[i] * g[c];
            imbalance += (gradient[d as usize] - f).powi(2);
            load += f * f;
        }
        let independent = (imbalance / load).sqrt();
        assert!(
            r.residual <= 4.0 * independent && r.residual >= independent / 10.0,
            "{bending}: reported {:e}, recomputed {independent:e}",
            r.residual
        );
    }
}

/// A midedge cantilever bent to 73% of its length: the scene's default static solve (`abs`) converges
/// only linearly near the bent answer and runs out of its 100 iterations; the retry of that increment on
/// the exact tangent solves it, to the answer `projection = "none"` finds. Without the retry the solve
/// cuts the load again and again and fails.
#[test]
fn a_failed_projected_increment_is_retried_on_the_exact_tangent() {
    let text = |projection: &str| {
        format!(
            r#"
[mesh]
grid = {{ size = [1.0, 0.2], cells = [20, 4], diagonal = "alternating" }}
[mass]
density = 1.0
[[energy]]
kind = "stvk"
young = 1e6
poisson = 0.3
thickness = 1e-2
[[energy]]
kind = "midedge-bending"
young = 1e6
poisson = 0.3
thickness = 1e-2
[[clamp]]
where = "x <= 0"
[load]
gravity = [0.0, 0.0, -1.0]
[solve]
kind = "static"
{projection}
"#
        )
    };
    let solve = |text: &str, retry: bool| {
        let mut s = scene(text);
        let mut state = s.initial_state();
        let mut params = s.static_params().expect("a static scene");
        params.exact_retry = retry;
        // a bound on the failing variant's cuts, to keep the test short
        params.min_increment = 0.1;
        let r = solve_static(s.model_mut(), &mut state, &params).unwrap();
        (r, state.x)
    };
    let (exact, x_exact) = solve(&text("projection = \"none\""), true);
    assert!(exact.converged && exact.exact_retries == 0, "{exact:?}");
    let tip = x_exact.iter().map(|p| -p.z).fold(0.0, f64::max);
    assert!(tip > 0.5, "the cantilever bends far: tip {tip}");

    let (r, x) = solve(&text(""), true);
    assert!(r.converged && r.exact_retries == 1, "{r:?}");
    assert!(r.residual < 1e-10, "{r:?}");
    let d = x
        .iter()
        .zip(&x_exact)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(d < 1e-8 * tip, "{d:e} from the exact tangent's answer");

    let (r, _) = solve(&text(""), false);
    assert!(!r.converged && r.exact_retries == 0, "{r:?}");
}
