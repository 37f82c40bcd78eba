//! Contact through the whole pipeline: scenes with obstacles, every linear solver and integrator that
//! takes contact, the fixed Hessian pattern, thread-count identity, and the invariant that no accepted
//! state is ever closer to an obstacle than the thickness.

use std::path::PathBuf;

use drape::integrate::{Integrator, SolverKind, StaticParams, solve_static};
use drape::nalgebra::Vector3;
use drape::scene::Scene;

/// A fresh folder for one test's files.
fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("drape-contact-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A closed box `[-a, a] x [-a, a] x [z0, z1]` as OBJ text (outward faces).
fn box_obj(a: f64, z0: f64, z1: f64) -> String {
    let mut s = String::new();
    for &z in &[z0, z1] {
        for &(x, y) in &[(-a, -a), (a, -a), (a, a), (-a, a)] {
            s += &format!("v {x} {y} {z}\n");
        }
    }
    for f in [
        [1, 3, 2],
        [1, 4, 3],
        [5, 6, 7],
        [5, 7, 8],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 4, 8],
        [3, 8, 7],
        [4, 1, 5],
        [4, 5, 8],
    ] {
        s += &format!("f {} {} {}\n", f[0], f[1], f[2]);
    }
    s
}

/// A cloth of `cells^2` over `[-0.5, 0.5]^2` at height `z`, falling onto `obstacles` (TOML).
fn scene_text(cells: usize, z: f64, obstacles: &str, solve: &str) -> String {
    format!(
        r#"
[mesh]
grid = {{ size = [1.0, 1.0], cells = [{cells}, {cells}], origin = [-0.5, -0.5, {z}] }}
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
{obstacles}
[load]
gravity = [0.0, 0.0, -9.81]
drag = 0.002
{solve}
"#
    )
}

const SPHERE: &str = r#"
[[obstacle]]
kind = "sphere"
centre = [0.0, 0.0, 0.0]
radius = 0.3
[contact]
distance = 1e-3
"#;

const DYNAMIC: &str = r#"
[solve]
kind = "backward-euler"
dt = 0.01
duration = 0.2
"#;

/// The smallest distance of any vertex to the sphere of [`SPHERE`].
fn sphere_gap(x: &[Vector3<f64>]) -> f64 {
    x.iter()
        .map(|p| p.norm() - 0.3)
        .fold(f64::INFINITY, f64::min)
}

fn run(scene: &mut Scene, steps: usize, solver: Option<SolverKind>) -> Vec<Vector3<f64>> {
    let mut integrator = scene.integrator().unwrap();
    if let Some(solver) = solver {
        // every implicit integrator of a scene is Newton-based here; set the solver on a fresh one
        let mut be = drape::integrate::BackwardEuler::default();
        be.params.solver = solver;
        integrator = Box::new(be);
    }
    let dt = scene.solve().dt.unwrap();
    let mut state = scene.initial_state();
    for step in 0..steps {
        let r = integrator.step(scene.model_mut(), &mut state, dt).unwrap();
        assert!(r.converged, "step {step}: {r:?}");
        assert!(
            sphere_gap(&state.x) > 0.0,
            "step {step}: a vertex inside the sphere"
        );
    }
    state.x
}

#[test]
fn obstacle_contact_leaves_the_hessian_pattern_of_the_cloth_unchanged() {
    let dir = folder("pattern");
    std::fs::write(dir.join("table.obj"), box_obj(0.3, -0.4, -0.1)).unwrap();
    let plain = Scene::from_str(&scene_text(6, 0.2, "", DYNAMIC), "plain", &dir).unwrap();
    let obstacles = format!(
        "{SPHERE}\n[[obstacle]]\nkind = \"mesh\"\nobj = \"table.obj\"\n[[obstacle]]\nkind = \"plane\"\npoint = [0, 0, -1]\nnormal = [0, 0, 1]\nfriction = 0.3\n"
    );
    let with = Scene::from_str(&scene_text(6, 0.6, &obstacles, DYNAMIC), "with", &dir).unwrap();
    let (a, b) = (
        plain.model().potential().pattern(),
        with.model().potential().pattern(),
    );
    assert_eq!(a.nnz(), b.nnz());
    assert_eq!(a.col_ptr(), b.col_ptr());
    assert_eq!(a.row_idx(), b.row_idx());
    let names: Vec<_> = with
        .model()
        .potential()
        .terms()
        .iter()
        .map(|t| t.name())
        .collect();
    assert_eq!(names, ["stvk", "hinge", "contact", "friction"]);
    assert_eq!(
        with.model().potential().state_dependent_names(),
        ["contact"]
    );
    assert!(!plain.model().potential().has_state_dependent());
}

#[test]
fn every_linear_solver_takes_contact_and_they_agree() {
    let dir = folder("solvers");
    let text = scene_text(8, 0.32, SPHERE, DYNAMIC);
    let reference = run(&mut Scene::from_str(&text, "s", &dir).unwrap(), 12, None);
    for solver in [
        SolverKind::REUSED_CHOLESKY,
        SolverKind::PCG,
        SolverKind::Auto {
            memory_budget: None,
        },
    ] {
        let x = run(
            &mut Scene::from_str(&text, "s", &dir).unwrap(),
            12,
            Some(solver),
        );
        let diff = x
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(diff < 1e-5, "{solver:?}: {diff} m from Cholesky's answer");
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let dir = folder("threads");
    std::fs::write(dir.join("table.obj"), box_obj(0.25, -0.4, -0.05)).unwrap();
    let obstacles = "[[obstacle]]\nkind = \"mesh\"\nobj = \"table.obj\"\nfriction = 0.2\n[contact]\ndistance = 1e-3\n";
    let text = scene_text(8, 0.01, obstacles, DYNAMIC);
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut scene = Scene::from_str(&text, "t", &dir).unwrap();
                let mut integrator = scene.integrator().unwrap();
                let mut state = scene.initial_state();
                for _ in 0..10 {
                    integrator
                        .step(scene.model_mut(), &mut state, 0.01)
                        .unwrap();
                }
                state.x
            })
    };
    let one = on(1);
    for threads in [2, 3] {
        let other = on(threads);
        let same = one.iter().zip(&other).all(|(a, b)| {
            a.iter()
                .zip(b.iter())
                .all(|(p, q)| p.to_bits() == q.to_bits())
        });
        assert!(same, "{threads} threads changed the answer");
    }
    // and the cloth lies on the table top (z = -0.05), above it
    assert!(
        one.iter()
            .all(|p| p.z > -0.05 || p.x.abs() > 0.25 || p.y.abs() > 0.25)
    );
}

#[test]
fn bdf2_takes_contact_and_friction() {
    let dir = folder("bdf2");
    let obstacles = "[[obstacle]]\nkind = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\nfriction = 0.4\n[contact]\ndistance = 1e-3\n";
    let solve = "[solve]\nkind = \"bdf2\"\ndt = 0.005\nduration = 0.1\n";
    let mut scene = Scene::from_str(&scene_text(6, 0.01, obstacles, solve), "b", &dir).unwrap();
    let mut integrator = scene.integrator().unwrap();
    let mut state = scene.initial_state();
    for step in 0..40 {
        let r = integrator
            .step(scene.model_mut(), &mut state, 0.005)
            .unwrap();
        assert!(r.converged, "step {step}: {r:?}");
        assert!(
            state.x.iter().all(|p| p.z > 0.0),
            "step {step}: below the plane"
        );
    }
    let stats = scene.model().potential().active_stats().unwrap();
    assert!(
        stats.active > 0,
        "the cloth never reached the plane: {stats:?}"
    );
}

#[test]
fn a_static_solve_drapes_a_pinned_cloth_over_a_sphere_in_contact_with_it() {
    let dir = folder("static");
    let solve = "[solve]\nkind = \"static\"\nload_steps = 4\n";
    // the cloth just above the sphere's top, pinned at its four corners well above it
    let text = scene_text(8, 0.301, SPHERE, solve).replace(
        "[load]",
        "[[pin]]\ncorners = [\"x0y0\", \"x1y0\", \"x0y1\", \"x1y1\"]\n[load]",
    );
    let mut scene = Scene::from_str(&text, "st", &dir).unwrap();
    let mut state = scene.initial_state();
    let params = scene.static_params().unwrap();
    let r = solve_static(scene.model_mut(), &mut state, &StaticParams { ..params }).unwrap();
    assert!(r.converged, "{r:?}");
    assert!(sphere_gap(&state.x) > 0.0);
    let stats = r
        .active_set
        .expect("a contact model reports its collisions");
    assert!(stats.active > 0, "{stats:?}");
}

#[test]
fn explicit_integrators_and_baraff_witkin_refuse_contact_naming_one_that_takes_it() {
    let dir = folder("refuse");
    let mut scene = Scene::from_str(&scene_text(4, 0.5, SPHERE, DYNAMIC), "r", &dir).unwrap();
    let mut state = scene.initial_state();
    for mut integrator in [
        Box::new(drape::integrate::SymplecticEuler) as Box<dyn Integrator>,
        Box::new(drape::integrate::ForwardEuler),
        Box::new(drape::integrate::BaraffWitkin::default()),
    ] {
        let e = integrator
            .step(scene.model_mut(), &mut state, 0.01)
            .unwrap_err()
            .to_string();
        assert!(e.contains("backward-euler") && e.contains("bdf2"), "{e}");
    }
}
