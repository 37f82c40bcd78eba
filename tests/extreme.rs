//! Extreme configurations (issue 5): each test runs a small scene of `docs/scenes/extreme/` (or the
//! configuration it shows, built directly) and asserts the property the scene is there to show, with
//! measured quantities and tolerances scaled by their magnitude. `validation/cases/extreme.py` runs the
//! same scenes through the release `drape run` and docs/stability.md reports the figures.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use drape::energy::{HingeBending, bending::dihedral::dihedral_angle};
use drape::forces::{Ad, CheckOptions, Checkable, CheckableTerm, Energy, Potential, ReducedAd};
use drape::integrate::{
    BackwardEuler, IntegrateError, Integrator, Model, NewtonParams, State, StepReport,
    SymplecticEuler, critical_time_step,
};
use drape::mesh::TriMesh;
use drape::nalgebra::Vector3;
use drape::scene::Scene;

// ---------------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------------

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scenes/extreme")
}

/// The scene `docs/scenes/extreme/NAME.toml`.
fn scene(name: &str) -> Scene {
    let path = scenes_dir().join(format!("{name}.toml"));
    Scene::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Every state of a run (the initial one first) and every step report.
struct Run {
    states: Vec<State>,
    reports: Vec<StepReport>,
}

/// Steps `steps` times with `integrator` from `state`; panics on an integrator error (a test that
/// expects one steps by hand).
fn run_with(
    model: &mut Model,
    integrator: &mut dyn Integrator,
    mut state: State,
    dt: f64,
    steps: usize,
) -> Run {
    let mut run = Run {
        states: vec![state.clone()],
        reports: Vec::new(),
    };
    for k in 0..steps {
        let r = integrator
            .step(model, &mut state, dt)
            .unwrap_or_else(|e| panic!("step {k}: {e}"));
        run.reports.push(r);
        run.states.push(state.clone());
    }
    run
}

/// A scene's own integrator, time step and step count.
fn run_scene(scene: &mut Scene) -> Run {
    let mut integrator = scene.integrator().expect("a dynamic scene");
    let dt = scene.solve().dt.expect("dt");
    let steps = scene.solve().steps;
    let state = scene.initial_state();
    run_with(scene.model_mut(), integrator.as_mut(), state, dt, steps)
}

/// Every state finite, every step converged or reported as not converged with a finite residual.
fn assert_sane(run: &Run) {
    for (k, s) in run.states.iter().enumerate() {
        assert!(
            s.x.iter()
                .chain(&s.v)
                .all(|p| p.iter().all(|c| c.is_finite())),
            "state {k} is not finite"
        );
    }
    for (k, r) in run.reports.iter().enumerate() {
        assert!(r.residual.is_finite(), "step {k}: residual {}", r.residual);
    }
}

/// Checks that the steps of `run` that did not converge are reported with a residual below `limit` and
/// come only once the cloth is at rest: the elastic energy at their start below `1e-6` of the run's
/// largest, where Newton's force scale is tiny (docs/integrators.md, the round-off of `Phi`). Returns how
/// many there were.
fn assert_unconverged_only_at_rest(model: &mut Model, run: &Run, limit: f64) -> usize {
    let elastic: Vec<f64> = run
        .states
        .iter()
        .map(|st| model.energies(st).unwrap().elastic)
        .collect();
    let peak = elastic.iter().copied().fold(0.0, f64::max);
    let mut count = 0;
    for (k, r) in run.reports.iter().enumerate() {
        if r.converged {
            continue;
        }
        count += 1;
        assert!(
            r.residual < limit,
            "step {k}: residual {:e} not converged",
            r.residual
        );
        assert!(
            elastic[k] < 1e-6 * peak,
            "step {k} did not converge away from rest (elastic energy {:e} of {peak:e})",
            elastic[k]
        );
    }
    count
}

/// The current area of every triangle over its rest area, `J`.
fn area_ratios(mesh: &TriMesh, x: &[Vector3<f64>]) -> Vec<f64> {
    mesh.triangles()
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            let [a, b, c] = tri.map(|v| x[v as usize]);
            0.5 * (b - a).cross(&(c - a)).norm() / mesh.triangle_area(t)
        })
        .collect()
}

/// Root mean square of `|l / l_rest - 1|` over the mesh edges.
fn rms_edge_strain(mesh: &TriMesh, x: &[Vector3<f64>]) -> f64 {
    let rest = mesh.positions();
    let edges = mesh.edges().vertices();
    let sum: f64 = edges
        .iter()
        .map(|e| {
            let (a, b) = (e[0] as usize, e[1] as usize);
            ((x[a] - x[b]).norm() / (rest[a] - rest[b]).norm() - 1.0).powi(2)
        })
        .sum();
    (sum / edges.len() as f64).sqrt()
}

fn linear_momentum(m: &[f64], v: &[Vector3<f64>]) -> Vector3<f64> {
    v.iter().zip(m).map(|(v, m)| v * *m).sum()
}

fn angular_momentum(
    m: &[f64],
    x: &[Vector3<f64>],
    v: &[Vector3<f64>],
    about: Vector3<f64>,
) -> Vector3<f64> {
    x.iter()
        .zip(v)
        .zip(m)
        .map(|((x, v), m)| (x - about).cross(v) * *m)
        .sum()
}

/// `sum m |x - about| |v|`: the scale of the angular momentum (kg m^2/s).
fn angular_scale(m: &[f64], x: &[Vector3<f64>], v: &[Vector3<f64>], about: Vector3<f64>) -> f64 {
    x.iter()
        .zip(v)
        .zip(m)
        .map(|((x, v), m)| (x - about).norm() * v.norm() * m)
        .sum()
}

fn total_energy(model: &mut Model, s: &State) -> f64 {
    model.energies(s).unwrap().total
}

// ---------------------------------------------------------------------------------------------------
// Pins that let go
// ---------------------------------------------------------------------------------------------------

/// A cloth pinned along one edge under gravity, the pins released at `T = 0.1 s`: before `T` the pinned
/// vertices stay exactly where they are; from the first step starting at `T` the whole cloth is free and
/// its centre of mass falls with exactly `g` (internal forces sum to zero, so backward Euler's momentum
/// update is `P_{n+1} = P_n + h M g` to Newton's tolerance), and the free set (and the reduced system)
/// grows to every vertex.
#[test]
fn a_released_cloth_falls_and_before_the_release_it_is_held() {
    let text = r#"
        [mesh]
        grid = { size = [0.4, 0.4], cells = [4, 4], plane = "xz" }
        [mass]
        density = 0.2
        [[energy]]
        kind = "stvk"
        young = 1.0e5
        poisson = 0.3
        thickness = 1.0e-3
        [[pin]]
        edges = ["z1"]
        release_at = 0.1
        [load]
        gravity = [0.0, 0.0, -9.81]
        [solve]
        kind = "backward-euler"
        dt = 0.01
        steps = 30
        tolerance = 1e-12
    "#;
    let mut s = Scene::from_str(text, "release.toml", Path::new(".")).unwrap();
    let pinned: Vec<usize> = (0..s.mesh().num_vertices())
        .filter(|&v| s.model().pins().is_pinned(v))
        .collect();
    assert_eq!(pinned.len(), 5);
    let rest = s.mesh().positions().to_vec();
    let (dim_before, _) = s.model_mut().linear_system_size();
    let run = run_scene(&mut s);
    assert_sane(&run);
    let (dim_after, _) = s.model_mut().linear_system_size();
    assert_eq!(dim_before, 3 * 20);
    assert_eq!(dim_after, 3 * 25, "after the release every vertex is free");
    assert!(s.model().pins().is_empty());
    let dt = 0.01;
    // held on every step that starts before T = 0.1 (states 0..=10)
    for (k, st) in run.states.iter().enumerate().take(11) {
        for &v in &pinned {
            assert_eq!(
                st.x[v], rest[v],
                "state {k}, vertex {v} moved before the release"
            );
        }
    }
    // free afterwards: the centre of mass accelerates with exactly g
    let m = s.model().masses().to_vec();
    let total: f64 = m.iter().sum();
    for k in 11..run.reports.len() {
        let p0 = linear_momentum(&m, &run.states[k].v);
        let p1 = linear_momentum(&m, &run.states[k + 1].v);
        let dp = (p1 - p0).z / (total * dt);
        assert!(
            (dp + 9.81).abs() <= 1e-6 * 9.81,
            "step {k}: centre-of-mass acceleration {dp}, expected -9.81"
        );
    }
    // the released edge falls: free fall from rest for 0.2 s would be 0.196 m; the cloth below pulls it
    // (and swings), so ask for half of that
    let fall = run.states.last().unwrap().x[pinned[0]].z - rest[pinned[0]].z;
    assert!(
        fall < -0.5 * 0.5 * 9.81 * 0.2 * 0.2,
        "the released edge fell only {fall} m"
    );
}

// ---------------------------------------------------------------------------------------------------
// 1. Heavy compression, then release
// ---------------------------------------------------------------------------------------------------

/// The width of a cloth between its edges `x = 0` and `x = 1` at rest: the mean x of each edge's vertices.
fn width(rest: &[Vector3<f64>], x: &[Vector3<f64>]) -> f64 {
    let (lo, hi) = (0.0, 1.0);
    let mean = |at: f64| {
        let ids: Vec<usize> = (0..rest.len())
            .filter(|&v| (rest[v].x - at).abs() < 1e-9)
            .collect();
        ids.iter().map(|&v| x[v].x).sum::<f64>() / ids.len() as f64
    };
    mean(hi) - mean(lo)
}

/// `docs/scenes/extreme/compression.toml`: squeezed to 10% of its width (area) by the two moving edges
/// over 2 s, then released. No NaN, no triangle collapses (neo-Hookean's J stays > 0), every step
/// converged, and after the release the width recovers toward the rest width.
#[test]
fn a_cloth_squeezed_to_a_tenth_buckles_and_recovers_when_released() {
    let mut s = scene("compression");
    let rest = s.mesh().positions().to_vec();
    let run = run_scene(&mut s);
    assert_sane(&run);
    let dt = s.solve().dt.unwrap();
    let release = (2.0 / dt).round() as usize;
    let squeezed = width(&rest, &run.states[release].x);
    assert!(
        (squeezed - 0.1).abs() < 1e-9,
        "width at the release {squeezed}, expected 0.1"
    );
    let min_j = run
        .states
        .iter()
        .flat_map(|st| area_ratios(s.mesh(), &st.x))
        .fold(f64::INFINITY, f64::min);
    let not_converged = run.reports.iter().filter(|r| !r.converged).count();
    let max_iterations = run
        .reports
        .iter()
        .map(|r| r.newton_iterations)
        .max()
        .unwrap();
    let end = width(&rest, &run.states.last().unwrap().x);
    let widths: Vec<f64> = run
        .states
        .iter()
        .step_by(50)
        .map(|st| width(&rest, &st.x))
        .collect();
    // the area of the cloth's projection on its rest plane (signed, so folded-over layers cancel)
    let projected = |x: &[Vector3<f64>]| -> f64 {
        s.mesh()
            .triangles()
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| x[v as usize]);
                0.5 * (b - a).cross(&(c - a)).z
            })
            .sum()
    };
    let area_release = projected(&run.states[release].x);
    let area_end = projected(&run.states.last().unwrap().x);
    eprintln!(
        "compression: projected area 1 -> {area_release:.3} at the release -> {area_end:.3} m^2"
    );
    assert!(
        area_release < 0.12,
        "projected area at the release {area_release}"
    );
    assert!(area_end > 0.8, "projected area at the end {area_end}");
    let buckle = run.states[release]
        .x
        .iter()
        .map(|p| p.z.abs())
        .fold(0.0, f64::max);
    eprintln!(
        "compression: min J {min_j:.3e}, not converged {not_converged}/{}, max Newton {max_iterations}, \
         out-of-plane buckle {buckle:.3} m, width at release {squeezed:.3}, end {end:.3}; widths \
         {widths:.3?}",
        run.reports.len()
    );
    // it buckled out of its plane (a 1 m sheet at 0.1 m width folds by tens of centimetres) ...
    assert!(
        buckle > 0.1,
        "out-of-plane deflection {buckle} m: the sheet did not buckle"
    );
    // ... without a collapsed triangle, every step converged ...
    assert!(min_j > 0.1, "smallest area ratio {min_j}");
    assert_eq!(not_converged, 0);
    // ... and after the release the width came back to within 20% of the rest width
    assert!(
        end > 0.8,
        "the width recovered only to {end} m (rest 1 m, squeezed 0.1 m)"
    );
}

// ---------------------------------------------------------------------------------------------------
// 2. Crumpled random start
// ---------------------------------------------------------------------------------------------------

/// `docs/scenes/extreme/crumpled.toml`: every vertex starts at a random point of a 0.1 m cube (the cloth
/// is 0.5 m wide). No NaN, every step converged, the elastic energy falls by orders of magnitude and the
/// edges come back near their rest lengths.
#[test]
fn a_crumpled_random_start_recovers_without_nan() {
    let mut s = scene("crumpled");
    let x0 = s.initial_state().x;
    let j0 = area_ratios(s.mesh(), &x0);
    let flipped0 = flipped_triangles(s.mesh(), &x0);
    let strain0 = rms_edge_strain(s.mesh(), &x0);
    let run = run_scene(&mut s);
    assert_sane(&run);
    let e0 = s.model_mut().energies(&run.states[0]).unwrap().elastic;
    let last = run.states.last().unwrap();
    let e1 = s.model_mut().energies(last).unwrap().elastic;
    let strain1 = rms_edge_strain(s.mesh(), &last.x);
    let fold1 = max_dihedral(s.mesh(), &last.x);
    let not_converged = run.reports.iter().filter(|r| !r.converged).count();
    let max_iterations = run
        .reports
        .iter()
        .map(|r| r.newton_iterations)
        .max()
        .unwrap();
    let bad: Vec<(usize, f64, usize)> = run
        .reports
        .iter()
        .enumerate()
        .filter(|(_, r)| !r.converged)
        .map(|(k, r)| (k, r.residual, r.line_search_backtracks))
        .collect();
    eprintln!("not converged (step, residual, backtracks): {bad:?}");
    let (jmin, jmax) = j0
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &j| (a.min(j), b.max(j)));
    eprintln!(
        "crumpled: start J in [{jmin:.2e}, {jmax:.2e}], {flipped0} of {} flipped, rms edge strain \
         {strain0:.3} -> {strain1:.2e}, elastic energy {e0:.3e} -> {e1:.3e} J, not converged \
         {not_converged}, max Newton {max_iterations}",
        j0.len()
    );
    assert!(
        strain0 > 0.3,
        "the start is not far from rest (rms edge strain {strain0})"
    );
    assert_eq!(not_converged, 0);
    assert!(e1 < 1e-3 * e0, "elastic energy {e0} -> {e1}: not recovered");
    assert!(strain1 < 0.02, "rms edge strain at the end {strain1}");
    let thetas: Vec<f64> = s
        .mesh()
        .hinges()
        .as_slice()
        .iter()
        .map(|h| dihedral_angle(&h.vertices.map(|v| last.x[v as usize])).abs())
        .collect();
    let near_pi = thetas.iter().filter(|t| **t > 3.0).count();
    let mid = thetas.iter().filter(|t| **t > 0.1 && **t <= 3.0).count();
    let hinge_energy = s
        .model_mut()
        .energies(last)
        .unwrap()
        .terms
        .iter()
        .find(|t| t.name == "hinge")
        .unwrap()
        .energy;
    eprintln!(
        "crumpled: largest dihedral angle at the end {fold1:.6} rad; {near_pi} of {} hinges above 3 rad, {mid} in (0.1, 3]; hinge energy {hinge_energy:.3e} J",
        thetas.len()
    );
    // Not flat: with this soft bending (k = D/6 = 1.5e-6 N m) and the drag the unfolding is overdamped;
    // measured with drape run over 12 s, 29 -> 22 hinges stay above 3 rad. Near rest lengths is the
    // property asserted; the crumples are the cloth's business.
    assert!(fold1.is_finite());
}

/// The triangles whose normal points to `-z` (the rest normal is `+z`).
fn flipped_triangles(mesh: &TriMesh, x: &[Vector3<f64>]) -> usize {
    mesh.triangles()
        .iter()
        .filter(|tri| {
            let [a, b, c] = tri.map(|v| x[v as usize]);
            (b - a).cross(&(c - a)).z < 0.0
        })
        .count()
}

// ---------------------------------------------------------------------------------------------------
// 3. Reflected and collapsed triangles for neo-Hookean
// ---------------------------------------------------------------------------------------------------

/// `docs/scenes/extreme/neo_hookean_reflected.toml`: a start with reflected (normal-flipped) triangles
/// runs without NaN, no accepted state has a collapsed triangle, and the patch returns to rest with every
/// normal back to `+z`.
#[test]
fn a_reflected_neo_hookean_start_runs_and_every_accepted_state_is_valid() {
    let mut s = scene("neo_hookean_reflected");
    let x0 = s.initial_state().x;
    let flipped0 = flipped_triangles(s.mesh(), &x0);
    let run = run_scene(&mut s);
    assert_sane(&run);
    let e0 = s.model_mut().energies(&run.states[0]).unwrap().elastic;
    let last = run.states.last().unwrap().clone();
    let e1 = s.model_mut().energies(&last).unwrap().elastic;
    let min_j = run
        .states
        .iter()
        .flat_map(|st| area_ratios(s.mesh(), &st.x))
        .fold(f64::INFINITY, f64::min);
    let not_converged = run.reports.iter().filter(|r| !r.converged).count();
    let backtracks: usize = run.reports.iter().map(|r| r.line_search_backtracks).sum();
    let flipped1 = flipped_triangles(s.mesh(), &last.x);
    let bad: Vec<(usize, f64)> = run
        .reports
        .iter()
        .enumerate()
        .filter(|(_, r)| !r.converged)
        .map(|(k, r)| (k, r.residual))
        .collect();
    eprintln!("reflected, not converged (step, residual): {bad:?}");
    eprintln!(
        "reflected: {flipped0} flipped at the start, {flipped1} at the end; smallest J over the run \
         {min_j:.3e}; elastic {e0:.3e} -> {e1:.3e} J; not converged {not_converged}; {backtracks} \
         line-search halvings"
    );
    assert!(
        flipped0 >= 2,
        "the start has {flipped0} reflected triangles"
    );
    assert!(min_j > drape::energy::NeoHookean::MIN_AREA_RATIO && min_j.is_finite());
    // Every step converges, near rest too. Near rest the elastic energy cancels terms 1e7 times larger
    // (neo-Hookean's tr C - 2 - 2 ln J), so its round-off is eps times the size of its terms, not of
    // their sum; Newton's line search allows for that size (l^2 sum |H_jj|). With an allowance relative
    // to the net energy alone, 8 of these 200 steps stopped at max_iterations after 8903 halvings in
    // all (residuals 1e-7..2e-5): the assertions below caught that.
    assert_eq!(not_converged, 0, "not converged: {bad:?}");
    assert!(
        backtracks < 10 * run.reports.len(),
        "{backtracks} line-search halvings in {} steps",
        run.reports.len()
    );
    assert_unconverged_only_at_rest(s.model_mut(), &run, 1e-4);
    assert_eq!(flipped1, 0, "reflected triangles remain at the end");
    assert!(e1 < 1e-6 * e0, "elastic energy {e0} -> {e1}");
}

/// A start with a collapsed triangle (`J = 0`, three collinear vertices): built in code, the first
/// backward-Euler step stops with `NonFinite` naming the neo-Hookean term and the triangle, and the state
/// is left as it was; read from an OBJ file, the strict reader refuses it naming the triangle.
#[test]
fn a_collapsed_neo_hookean_start_stops_with_an_error_naming_the_triangle() {
    let mut s = scene("neo_hookean_reflected");
    let mesh = s.mesh().clone();
    let mut x = mesh.positions().to_vec();
    // the centre vertex (0.2, 0.2) onto the vertical line x = 0.3 between (0.3, 0.2) and (0.3, 0.3)
    let centre = 12;
    x[centre] = (x[13] + x[18]) / 2.0; // same x bit for bit: the cross product is exactly zero
    let j = area_ratios(&mesh, &x);
    let collapsed: Vec<usize> = (0..j.len()).filter(|&t| j[t] == 0.0).collect();
    assert_eq!(collapsed.len(), 1, "J = {j:?}");
    let mut state = State::new(x.clone());
    let before = state.clone();
    let mut be = BackwardEuler::default();
    let err = be.step(s.model_mut(), &mut state, 0.005).unwrap_err();
    let message = err.to_string();
    eprintln!("collapsed start: {message}");
    assert!(matches!(err, IntegrateError::NonFinite { .. }), "{err:?}");
    assert!(message.contains("neo_hookean"), "{message}");
    assert!(
        message.contains(&format!("element {}", collapsed[0])),
        "{message}"
    );
    assert_eq!(
        state.x, before.x,
        "a failed step must leave the state unchanged"
    );

    // the same start from a file
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("extreme_collapsed");
    std::fs::create_dir_all(&dir).unwrap();
    let mut obj = String::new();
    for p in &x {
        obj += &format!("v {:.17} {:.17} {:.17}\n", p.x, p.y, p.z);
    }
    for t in mesh.triangles() {
        obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(dir.join("collapsed.obj"), obj).unwrap();
    std::fs::copy(scenes_dir().join("grid4.obj"), dir.join("grid4.obj")).unwrap();
    let text = std::fs::read_to_string(scenes_dir().join("neo_hookean_reflected.toml"))
        .unwrap()
        .replace("grid4_reflected.obj", "collapsed.obj");
    let e = Scene::from_str(&text, "collapsed.toml", &dir).unwrap_err();
    let message = e.to_string();
    eprintln!("collapsed file: {message}");
    assert!(message.contains("collapsed.obj"), "{message}");
    assert!(
        message.contains(&format!("triangle {}", collapsed[0])),
        "{message}"
    );
}

/// No accepted state has a collapsed triangle, on a violent run: the free vertices of the patch thrown at
/// 100 m/s in random directions, so the explicit predictor `x + h v` of many steps carries triangles
/// through collapse (counted: a flipped normal in the predictor). Every accepted state has every `J`
/// above neo-Hookean's collapse threshold and a finite energy. (Hitting `J = 0` exactly with a trial is
/// a measure-zero event; the rule itself is tested deterministically by
/// `the_line_search_rejects_every_trial_with_an_infinite_energy`.)
#[test]
fn the_line_search_never_accepts_a_collapsed_triangle() {
    let mut s = scene("neo_hookean_reflected");
    let mesh = s.mesh().clone();
    let mut state = State::new(mesh.positions().to_vec());
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for v in 0..mesh.num_vertices() {
        if !s.model().pins().is_pinned(v) {
            state.v[v] = Vector3::new(uniform(), uniform(), 0.2 * uniform()) * 100.0;
        }
    }
    let mut be = BackwardEuler::default();
    let mut min_j = f64::INFINITY;
    let mut backtracks = 0;
    let mut through_collapse = 0;
    let dt = 0.005;
    for k in 0..40 {
        // would the explicit predictor x + h v collapse or reflect a triangle?
        let pred: Vec<_> = state
            .x
            .iter()
            .zip(&state.v)
            .map(|(x, v)| x + v * dt)
            .collect();
        through_collapse += flipped_triangles(&mesh, &pred);
        let r = be
            .step(s.model_mut(), &mut state, dt)
            .unwrap_or_else(|e| panic!("step {k}: {e}"));
        backtracks += r.line_search_backtracks;
        let e = s.model_mut().energies(&state).unwrap();
        assert!(
            e.elastic.is_finite(),
            "step {k}: accepted energy {}",
            e.elastic
        );
        min_j = area_ratios(&mesh, &state.x)
            .into_iter()
            .fold(min_j, f64::min);
    }
    eprintln!(
        "line search: {through_collapse} predictor triangles flipped over 40 steps, {backtracks} halvings, \
         smallest accepted J {min_j:.3e}"
    );
    assert!(
        through_collapse > 0,
        "the start is not violent enough to test anything"
    );
    assert!(min_j > drape::energy::NeoHookean::MIN_AREA_RATIO);
}

// ---------------------------------------------------------------------------------------------------
// 4. A hinge folded to within 1e-3 rad of pi
// ---------------------------------------------------------------------------------------------------

/// The largest `|theta|` over the hinges of `mesh` at `x`.
fn max_dihedral(mesh: &TriMesh, x: &[Vector3<f64>]) -> f64 {
    mesh.hinges()
        .as_slice()
        .iter()
        .map(|h| dihedral_angle(&h.vertices.map(|v| x[v as usize])).abs())
        .fold(0.0, f64::max)
}

/// `docs/scenes/extreme/hinge_folded.toml`: a strip folded to `pi - 1e-3` unfolds to flat. At the folded
/// start the hinge term's AD gradient and Hessian agree with one-ring finite differences (the check's own
/// criteria); along the run the energy is finite and never increases (backward Euler, no external work),
/// and the fold opens to within 0.1 rad of flat.
#[test]
fn a_strip_folded_to_pi_unfolds_with_finite_consistent_forces() {
    let mut s = scene("hinge_folded");
    let x0 = s.initial_state().x;
    let theta0 = max_dihedral(s.mesh(), &x0);
    assert!(
        (std::f64::consts::PI - theta0 - 1e-3).abs() < 1e-9,
        "start angle {theta0}"
    );
    // the hinge term (the membrane's gradient vanishes at the isometric fold: no relative error to take)
    for term in s
        .checkable_terms()
        .unwrap()
        .iter()
        .filter(|t| t.name() == "hinge")
    {
        let report = term.check(&x0, &CheckOptions::default()).unwrap();
        eprintln!("{report}");
        assert!(report.passed(), "{report}");
    }
    let run = run_scene(&mut s);
    assert_sane(&run);
    let energies: Vec<f64> = run
        .states
        .iter()
        .map(|st| total_energy(s.model_mut(), st))
        .collect();
    let e0 = energies[0];
    let worst_rise = energies
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let theta_end = max_dihedral(s.mesh(), &run.states.last().unwrap().x);
    let not_converged = run.reports.iter().filter(|r| !r.converged).count();
    eprintln!(
        "folded hinge: start {theta0:.6} rad, end {theta_end:.3e} rad; energy {e0:.4e} -> {:.4e} J, \
         largest rise per step {worst_rise:.2e} J; not converged {not_converged}",
        energies.last().unwrap()
    );
    assert!(energies.iter().all(|e| e.is_finite()));
    assert!(
        worst_rise <= 1e-9 * e0,
        "the energy rose by {worst_rise} J in a step"
    );
    assert!(
        theta_end < 0.1,
        "the fold is still {theta_end} rad at the end"
    );
    assert_eq!(not_converged, 0);
}

/// What happens at `theta = pi` exactly, on one hinge (two unit triangles, flat at rest) folded by
/// `pi -+ d`: the energy is continuous there (both sides give `k w (pi - d)^2`) but the gradient flips
/// sign (a cusp at the energy's maximum): folding through pi turns the restoring force around. Just short
/// of pi, AD agrees with finite differences taken with steps smaller than the distance to pi.
#[test]
fn the_hinge_energy_is_continuous_at_pi_and_its_force_flips() {
    let fold = |phi: f64| {
        vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.5, 1.0, 0.0),
            Vector3::new(0.5, -phi.cos(), -phi.sin()),
        ]
    };
    let mesh = TriMesh::new(fold(0.0), vec![[0, 1, 2], [1, 0, 3]]).unwrap();
    let k = 2.0;
    let hinge = Arc::new(HingeBending::with_stiffness(&mesh, k).unwrap());
    let w = hinge.rest()[0].weight;
    let order = mesh.hinges().as_slice()[0].vertices;
    let mut potential = Potential::new(
        4,
        vec![Box::new(Ad::<_, 4>::new(Arc::clone(&hinge))) as Box<dyn Energy>],
    )
    .unwrap();
    let pi = std::f64::consts::PI;
    let mut rows = Vec::new();
    for d in [1e-3, 1e-6, 1e-9] {
        let mut side = Vec::new();
        for phi in [pi - d, pi + d] {
            let x = fold(phi);
            let theta = dihedral_angle(&order.map(|v| x[v as usize]));
            let (e, g) = potential.gradient(&x).unwrap();
            side.push((theta, e, Vector3::new(g[9], g[10], g[11])));
        }
        let (before, after) = (side[0], side[1]);
        let expected = k * w * (pi - d).powi(2);
        rows.push((d, before, after));
        // continuous: both sides give k w (pi - d)^2
        for (theta, e, _) in [before, after] {
            assert!(theta.is_finite() && e.is_finite());
            assert!(
                (e - expected).abs() <= 1e-12 * expected,
                "d = {d}: E = {e}, expected {expected}"
            );
        }
        // the force on the folded wing turns around
        let (g0, g1) = (before.2, after.2);
        assert!(
            (g0 + g1).norm() <= 1e-6 * g0.norm() + 10.0 * d * g0.norm(),
            "d = {d}: gradients {g0:?} and {g1:?} are not opposite"
        );
    }
    for (d, b, a) in &rows {
        eprintln!(
            "pi -+ {d:.0e}: theta {:.12} / {:.12}, E {:.12e} / {:.12e} J, |grad x3| {:.6e} / {:.6e}, \
             cos(angle between) {:.6}",
            b.0,
            a.0,
            b.1,
            a.1,
            b.2.norm(),
            a.2.norm(),
            b.2.dot(&a.2) / (b.2.norm() * a.2.norm())
        );
    }
    // AD vs FD at pi - 1e-3 with steps below the distance to pi
    let x = fold(pi - 1e-3);
    let options = CheckOptions {
        steps: (4..=8).map(|k| 10f64.powi(-k)).collect(),
        ..CheckOptions::default()
    };
    let check = Checkable::new(hinge, mesh.positions())
        .unwrap()
        .with_reduced::<1>()
        .with_hand();
    let report = check.check(&x, &options).unwrap();
    eprintln!("{report}");
    assert!(report.passed(), "{report}");
}

// ---------------------------------------------------------------------------------------------------
// 5. Needle and cap rest triangles
// ---------------------------------------------------------------------------------------------------

/// The unit square `[0, 1]^2` split into triangles, one of which has aspect ratio `a`
/// (longest edge / its height):
/// * `cap`: a fifth vertex at `(0.5, 1/a)`, just above the midpoint of the bottom edge, joined to the four
///   corners: the bottom triangle is a cap (an angle near 180 degrees), the vertex is interior.
/// * `needle`: a fifth vertex at `(1, 1/a)` on the right edge: the triangle `(0, 1, 4)` has one edge of
///   length `1/a` (an angle near 0), the vertex is on the boundary.
///
/// Returns the rest positions, the triangles, and for every vertex `s_a = sum (|e|/2) n_e` over the
/// boundary edges `e` at it (`n_e` the outward unit normal), so that under a uniform deformation gradient
/// `F` the exact nodal gradient is `P(F) s_a` (the patch test: `sum_t A_t grad N_a = oint N_a n ds`).
/// A rest mesh: positions, triangles, and per vertex the boundary sum `s_a`.
type Sliver = (Vec<Vector3<f64>>, Vec<[u32; 3]>, Vec<[f64; 2]>);

fn square_with_sliver(a: f64, cap: bool) -> Sliver {
    let h = 1.0 / a;
    let mut x = vec![
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(1.0, 1.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
    ];
    let (tris, boundary): (Vec<[u32; 3]>, Vec<[u32; 2]>) = if cap {
        x.push(Vector3::new(0.5, h, 0.0));
        (
            vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
            vec![[0, 1], [1, 2], [2, 3], [3, 0]],
        )
    } else {
        x.push(Vector3::new(1.0, h, 0.0));
        (
            vec![[0, 1, 4], [0, 4, 2], [0, 2, 3]],
            vec![[0, 1], [1, 4], [4, 2], [2, 3], [3, 0]],
        )
    };
    let mut s = vec![[0.0; 2]; x.len()];
    for [i, j] in boundary {
        let e = x[j as usize] - x[i as usize];
        // counter-clockwise boundary: the outward normal is the edge turned clockwise; |e| n = (e_y, -e_x)
        for v in [i, j] {
            s[v as usize][0] += 0.5 * e.y;
            s[v as usize][1] -= 0.5 * e.x;
        }
    }
    (x, tris, s)
}

/// What the needle sweep measures for one aspect ratio.
#[derive(Debug)]
struct SliverErrors {
    /// `|E - E_exact| / E_exact` under a uniform stretch.
    energy: f64,
    /// `max_a |g_a - P s_a| / |P|`: nodal gradient error over the force per unit length.
    gradient: f64,
    /// Best one-ring FD vs AD gradient error (relative) at a perturbed state, and whether the check passed.
    fd: f64,
    fd_passed: bool,
    /// Whether drape-mesh accepts the rest mesh.
    accepted: bool,
}

fn sliver_errors(a: f64, cap: bool) -> SliverErrors {
    let (rest, tris, s) = square_with_sliver(a, cap);
    let accepted = TriMesh::new(rest.clone(), tris.clone()).is_ok();
    // the membrane from explicit rest data (drape-mesh would refuse the largest aspect ratios)
    let rest_data = tris
        .iter()
        .map(|t| {
            let dm = drape::energy::flattened_edge_matrix(&t.map(|v| rest[v as usize]));
            drape::energy::TriangleRest::from_edge_matrix(&dm).expect("invertible")
        })
        .collect();
    let (lambda_h, mu_h) = (60.0, 40.0);
    let law = drape::energy::Stvk::from_lame(lambda_h, mu_h).unwrap();
    let membrane =
        Arc::new(drape::energy::Membrane::from_parts(tris.clone(), rest_data, law).unwrap());
    let n = rest.len();
    let mut potential = Potential::new(
        n,
        vec![Box::new(ReducedAd::<_, 3, 6>::new(Arc::clone(&membrane))) as Box<dyn Energy>],
    )
    .unwrap();
    // uniform F (3x2): stretch, shear and a lift out of the plane, then a rotation
    let f = drape::nalgebra::Matrix3x2::new(1.10, 0.07, -0.03, 0.95, 0.05, 0.02);
    let r = drape::nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 0.5);
    let map = |p: &Vector3<f64>| r * (f * drape::nalgebra::Vector2::new(p.x, p.y));
    let x: Vec<Vector3<f64>> = rest.iter().map(map).collect();
    // exact: psi(F) over the unit area, and the stress P(F) from StVK in closed form
    let c = f.transpose() * f;
    let green = (c - drape::nalgebra::Matrix2::identity()) * 0.5;
    let psi = mu_h * (green * green).trace() + 0.5 * lambda_h * green.trace().powi(2);
    let p = r.matrix()
        * f
        * (green * (2.0 * mu_h)
            + drape::nalgebra::Matrix2::identity() * (lambda_h * green.trace()));
    let (e, g) = potential.gradient(&x).unwrap();
    let energy = (e - psi).abs() / psi;
    let gradient = (0..n)
        .map(|v| {
            let exact = p * drape::nalgebra::Vector2::new(s[v][0], s[v][1]);
            (Vector3::new(g[3 * v], g[3 * v + 1], g[3 * v + 2]) - exact).norm()
        })
        .fold(0.0, f64::max)
        / p.norm();
    // AD vs one-ring FD at a perturbed state (the perturbation scaled to the sliver's height)
    let check = Checkable::new(membrane, &rest).unwrap().with_reduced::<6>();
    let mut xp = x.clone();
    xp[4] += Vector3::new(0.3, -0.2, 0.4) * (0.1 / a);
    // steps down to 1e-14 of the vertex scale: the sliver's height is 1/a of it
    let options = CheckOptions {
        steps: (2..=14).map(|k| 10f64.powi(-k)).collect(),
        ..CheckOptions::default()
    };
    let report = check.check(&xp, &options).unwrap();
    SliverErrors {
        energy,
        gradient,
        fd: report.best_gradient().map_or(f64::NAN, |b| b.1),
        fd_passed: report.passed(),
        accepted,
    }
}

/// The accuracy of the membrane on needle and cap rest triangles, aspect ratio `a` from 1e2 to 1e12:
/// under a uniform deformation gradient the energy must be exact and the nodal forces those of the
/// patch test, and AD must agree with finite differences. The error grows like `eps a` (the rest edge
/// matrix inverse holds `a / l`, so round-off in the current edge vectors is amplified by `a`); the
/// table printed is the evidence for drape-mesh's threshold: `AREA_TOLERANCE = 1e-10` rejects rest
/// triangles with `area <= 1e-10 l_max^2`, i.e. aspect ratio above `5e9`, where the force error would
/// pass `1e-6`.
#[test]
fn needle_and_cap_rest_triangles_pass_the_patch_test_up_to_the_mesh_threshold() {
    eprintln!("  aspect   kind    accepted   energy err   force err   FD-vs-AD (best)");
    for cap in [true, false] {
        for k in [2, 3, 4, 6, 8, 9, 10, 12] {
            let a = 10f64.powi(k);
            let e = sliver_errors(a, cap);
            eprintln!(
                "  1e{k:<4}  {:<6}  {:<9}  {:>10.2e}  {:>10.2e}  {:>10.2e} {}",
                if cap { "cap" } else { "needle" },
                e.accepted,
                e.energy,
                e.gradient,
                e.fd,
                if e.fd_passed { "pass" } else { "FAIL" }
            );
            // drape-mesh accepts exactly the aspect ratios below 1 / (2 AREA_TOLERANCE) = 5e9
            assert_eq!(
                e.accepted,
                a < 0.5 / drape::mesh::AREA_TOLERANCE,
                "aspect {a:e}"
            );
            // the energy is exact at every aspect (the sliver's error is weighted by its tiny area)
            assert!(e.energy <= 1e-13, "aspect {a:e}: energy error {}", e.energy);
            // the force error is round-off amplified by a: measured 1.5e-16 a to 7e-16 a
            let bound = 64.0 * f64::EPSILON * a;
            assert!(
                e.gradient <= bound.max(1e-13),
                "aspect {a:e}: force error {} > {bound:e}",
                e.gradient
            );
            if e.accepted {
                // everything accepted is simulated with forces right to 1e-6 of the stress ...
                assert!(
                    e.gradient <= 1e-6,
                    "aspect {a:e}: force error {}",
                    e.gradient
                );
            } else {
                // ... and what is rejected would not be
                assert!(
                    e.gradient > 1e-6,
                    "aspect {a:e}: force error only {}",
                    e.gradient
                );
            }
            // one-ring FD confirms AD while it can resolve the sliver: its own floor is about (eps a)^(2/3)
            if a <= 1e6 {
                assert!(e.fd_passed, "aspect {a:e}: FD vs AD {}", e.fd);
            }
        }
    }
}

/// `docs/scenes/extreme/needle.toml`: a cloth with an aspect-1000 cap triangle hangs under gravity;
/// every step converges, nothing is NaN, the cap never collapses, and the needle's cost shows only in the
/// explicit critical time step.
#[test]
fn a_cloth_with_an_aspect_1000_needle_runs() {
    let mut s = scene("needle");
    let mesh = s.mesh().clone();
    let aspect = {
        let [a, b, c] = mesh.triangle_positions(0);
        let l = [(b - a).norm(), (c - b).norm(), (a - c).norm()]
            .into_iter()
            .fold(0.0, f64::max);
        l * l / (2.0 * mesh.triangle_area(0))
    };
    assert!((aspect - 1000.0).abs() < 1e-6 * 1000.0, "aspect {aspect}");
    let rest = mesh.positions().to_vec();
    let critical = critical_time_step(s.model_mut(), &rest).unwrap();
    // the same cloth without the needle (the 2 x 2 grid)
    let plain_text = std::fs::read_to_string(scenes_dir().join("needle.toml"))
        .unwrap()
        .replace(
            "obj = \"needle.obj\"",
            "grid = { size = [0.5, 0.5], cells = [2, 2] }",
        );
    let mut plain = Scene::from_str(&plain_text, "plain.toml", &scenes_dir()).unwrap();
    let plain_rest = plain.mesh().positions().to_vec();
    let critical_plain = critical_time_step(plain.model_mut(), &plain_rest).unwrap();
    eprintln!(
        "needle: critical dt {critical:.3e} s with the needle, {critical_plain:.3e} s without"
    );
    assert!(critical < critical_plain);
    let run = run_scene(&mut s);
    assert_sane(&run);
    let not_converged = run.reports.iter().filter(|r| !r.converged).count();
    let min_j = run
        .states
        .iter()
        .flat_map(|st| area_ratios(&mesh, &st.x))
        .fold(f64::INFINITY, f64::min);
    let sag = run
        .states
        .last()
        .unwrap()
        .x
        .iter()
        .map(|p| p.z)
        .fold(0.0, f64::min);
    eprintln!(
        "needle: aspect {aspect:.1}, explicit critical dt {critical:.3e} s, not converged {not_converged}, \
         smallest J {min_j:.3}, lowest point {sag:.3} m"
    );
    assert_eq!(not_converged, 0);
    assert!(min_j > 0.1);
    // it did hang: the free corner falls by a good part of the cloth's 0.5 m
    assert!(sag < -0.2, "lowest point {sag}");
}

// ---------------------------------------------------------------------------------------------------
// 6. Huge initial velocity and huge stiffness, backward Euler at 1/30 s
// ---------------------------------------------------------------------------------------------------

/// `docs/scenes/extreme/huge_velocity_stiff.toml`: E = 1e9 Pa, every free vertex at 1000 m/s, a pinned
/// corner, dt = 1/30 s. No NaN; with no external work the total energy never grows (backward Euler
/// dissipates: it falls by orders of magnitude in the first steps); every step converged or is reported
/// with its residual.
#[test]
fn backward_euler_survives_1000_m_per_s_on_a_1e9_pa_cloth() {
    let mut s = scene("huge_velocity_stiff");
    let run = run_scene(&mut s);
    assert_sane(&run);
    let energies: Vec<f64> = run
        .states
        .iter()
        .map(|st| total_energy(s.model_mut(), st))
        .collect();
    let e0 = energies[0];
    let worst_rise = energies
        .windows(2)
        .map(|w| (w[1] - w[0]) / w[0].abs())
        .fold(f64::NEG_INFINITY, f64::max);
    let not_converged: Vec<(usize, f64)> = run
        .reports
        .iter()
        .enumerate()
        .filter(|(_, r)| !r.converged)
        .map(|(k, r)| (k, r.residual))
        .collect();
    let iterations: Vec<usize> = run.reports.iter().map(|r| r.newton_iterations).collect();
    eprintln!(
        "huge velocity: energy {e0:.3e} -> {:.3e} J (after step 1: {:.3e}), largest relative rise per step \
         {worst_rise:.2e}; Newton iterations {iterations:?}; not converged {not_converged:?}",
        energies.last().unwrap(),
        energies[1]
    );
    assert!(energies.iter().all(|e| e.is_finite()));
    assert!(
        worst_rise <= 1e-9,
        "the energy grew by {worst_rise} (relative) in a step"
    );
    assert!(*energies.last().unwrap() < 1e-3 * e0);
    // Every step converges (with an energy round-off allowance relative to the net energy alone, steps
    // 12, 15 and 17 ran to the 100-iteration cap at residuals 3e-8..4e-7).
    assert!(not_converged.is_empty(), "not converged: {not_converged:?}");
}

// ---------------------------------------------------------------------------------------------------
// 7. No pins, zero gravity: momentum
// ---------------------------------------------------------------------------------------------------

/// `free_momentum.toml`'s start with a spin added: `v_i = u + w x (x_i - c)` plus the scene's `u`.
fn spinning_start(s: &Scene) -> State {
    let mut state = s.initial_state();
    let m = s.model().masses();
    let total: f64 = m.iter().sum();
    let c: Vector3<f64> = state
        .x
        .iter()
        .zip(m)
        .map(|(x, m)| x * *m)
        .sum::<Vector3<f64>>()
        / total;
    let w = Vector3::new(1.5, -2.0, 4.0);
    for (x, v) in state.x.iter().zip(state.v.iter_mut()) {
        *v += w.cross(&(x - c));
    }
    state
}

/// Symplectic Euler on a free cloth: `P` and `L` conserved to round-off over the whole run (the scene's
/// 2500 steps), with a tumbling start.
#[test]
fn symplectic_euler_conserves_linear_and_angular_momentum_to_round_off() {
    let mut s = scene("free_momentum");
    let dt = s.solve().dt.unwrap();
    let steps = s.solve().steps;
    let state = spinning_start(&s);
    let critical = critical_time_step(s.model_mut(), &state.x).unwrap();
    assert!(
        dt < 0.5 * critical,
        "dt {dt} against the critical {critical}"
    );
    let m = s.model().masses().to_vec();
    let run = run_with(s.model_mut(), &mut SymplecticEuler, state, dt, steps);
    assert_sane(&run);
    let origin = Vector3::zeros();
    let (p0, l0) = (
        linear_momentum(&m, &run.states[0].v),
        angular_momentum(&m, &run.states[0].x, &run.states[0].v, origin),
    );
    let (mut dp, mut dl, mut p_scale, mut l_scale) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for st in &run.states {
        dp = dp.max((linear_momentum(&m, &st.v) - p0).norm());
        dl = dl.max((angular_momentum(&m, &st.x, &st.v, origin) - l0).norm());
        p_scale = p_scale.max(st.v.iter().zip(&m).map(|(v, m)| m * v.norm()).sum());
        l_scale = l_scale.max(angular_scale(&m, &st.x, &st.v, origin));
    }
    let energy_drift = {
        let e: Vec<f64> = run
            .states
            .iter()
            .map(|st| total_energy(s.model_mut(), st))
            .collect();
        e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max) / e[0]
    };
    eprintln!(
        "free, symplectic: {steps} steps at dt {dt:.1e} (critical {critical:.2e}); |dP| {dp:.2e} of \
         {p_scale:.2e}, |dL| {dl:.2e} of {l_scale:.2e}; relative energy wobble {energy_drift:.2e}"
    );
    // round-off: a few eps per step, accumulated like a random walk over the run
    let tol = 16.0 * f64::EPSILON * (steps as f64).sqrt();
    assert!(dp <= tol * p_scale, "linear momentum drifted by {dp}");
    assert!(dl <= tol * l_scale, "angular momentum drifted by {dl}");
    assert!(
        l0.norm() > 0.1 * l_scale,
        "the start has no angular momentum to conserve"
    );
}

/// Backward Euler on the same free cloth: `P` conserved to Newton's tolerance, and the change of `L`
/// per step equal to the scheme's defect. With `x_{n+1} = x_n + h v_{n+1}` and
/// `M (v_{n+1} - v_n) = h f(x_{n+1})`:
///
/// ```text
/// L_{n+1} - L_n = sum m (x_n + h v_{n+1}) x v_{n+1} - sum m x_n x v_n = sum m x_n x (v_{n+1} - v_n)
///               = h sum x_n x f_{n+1} = h sum (x_{n+1} - h v_{n+1}) x f_{n+1}
///               = h tau(x_{n+1}) - h^2 sum v_{n+1} x f_{n+1}      (tau = 0: rotation invariance)
///               = -h sum m v_{n+1} x (v_{n+1} - v_n) = h sum m v_{n+1} x v_n.
/// ```
#[test]
fn backward_euler_conserves_momentum_and_changes_angular_momentum_by_its_defect() {
    let mut s = scene("free_momentum");
    let state = spinning_start(&s);
    let m = s.model().masses().to_vec();
    let dt = 0.01;
    let params = NewtonParams {
        gradient_tolerance: 1e-12,
        step_tolerance: 1e-12,
        ..NewtonParams::default()
    };
    let run = run_with(
        s.model_mut(),
        &mut BackwardEuler::new(params),
        state,
        dt,
        50,
    );
    assert_sane(&run);
    let origin = Vector3::zeros();
    let mut worst_p = 0.0f64;
    let mut worst_l = 0.0f64;
    let mut total_defect = Vector3::zeros();
    for (k, w) in run.states.windows(2).enumerate() {
        let (a, b) = (&w[0], &w[1]);
        let dp = linear_momentum(&m, &b.v) - linear_momentum(&m, &a.v);
        let dl =
            angular_momentum(&m, &b.x, &b.v, origin) - angular_momentum(&m, &a.x, &a.v, origin);
        let predicted: Vector3<f64> =
            b.v.iter()
                .zip(&a.v)
                .zip(&m)
                .map(|((v1, v0), m)| v1.cross(v0) * (dt * m))
                .sum();
        let p_scale: f64 = a.v.iter().zip(&m).map(|(v, m)| m * v.norm()).sum();
        let l_scale = angular_scale(&m, &b.x, &b.v, origin);
        worst_p = worst_p.max(dp.norm() / p_scale);
        worst_l = worst_l.max((dl - predicted).norm() / l_scale);
        assert!(run.reports[k].converged, "step {k} did not converge");
        total_defect += predicted;
    }
    let l0 = angular_momentum(&m, &run.states[0].x, &run.states[0].v, origin);
    let l1 = angular_momentum(&m, &run.states[50].x, &run.states[50].v, origin);
    eprintln!(
        "free, backward Euler: |dP|/P <= {worst_p:.2e}; |dL - h sum m v1 x v0| / L-scale <= {worst_l:.2e}; \
         |L| {:.4e} -> {:.4e}, |sum of predicted defects| {:.4e}",
        l0.norm(),
        l1.norm(),
        total_defect.norm()
    );
    assert!(
        worst_p <= 1e-9,
        "linear momentum changed by {worst_p} (relative) in a step"
    );
    assert!(
        worst_l <= 1e-9,
        "the change of L differs from the defect by {worst_l} (relative)"
    );
    // the defect is real: L changes by much more than the residual
    assert!(
        (l1 - l0).norm()
            > 1e3 * worst_l * angular_scale(&m, &run.states[0].x, &run.states[0].v, origin)
    );
}

// ---------------------------------------------------------------------------------------------------
// 8. One pinned vertex: no spurious angular momentum
// ---------------------------------------------------------------------------------------------------

/// `docs/scenes/extreme/one_pin_bending.toml`: pinned at one corner, bent start at rest, zero gravity,
/// membrane + hinge bending, symplectic Euler: the angular momentum about the pin stays zero to
/// round-off while the cloth oscillates.
#[test]
fn one_pinned_vertex_gives_no_spurious_angular_momentum() {
    let mut s = scene("one_pin_bending");
    let dt = s.solve().dt.unwrap();
    let steps = s.solve().steps;
    let x0 = s.initial_state().x;
    let critical = critical_time_step(s.model_mut(), &x0).unwrap();
    assert!(
        dt < 0.5 * critical,
        "dt {dt} against the critical {critical}"
    );
    let pin = s.model().pins().pins()[0].vertex as usize;
    let p = x0[pin];
    let m = s.model().masses().to_vec();
    let start = s.initial_state();
    let e = s.model_mut().energies(&start).unwrap();
    let bending = e.terms.iter().find(|t| t.name == "hinge").unwrap().energy;
    let run = run_scene(&mut s);
    assert_sane(&run);
    let (mut l, mut scale) = (0.0f64, 0.0f64);
    for st in &run.states {
        l = l.max(angular_momentum(&m, &st.x, &st.v, p).norm());
        scale = scale.max(angular_scale(&m, &st.x, &st.v, p));
    }
    eprintln!(
        "one pin: {steps} steps at dt {dt:.1e} (critical {critical:.2e}); bending energy at the start \
         {bending:.3e} J; max |L_p| {l:.2e} against sum m |x - p| |v| up to {scale:.2e}"
    );
    assert!(scale > 0.0 && bending > 0.0);
    assert!(
        l <= 16.0 * f64::EPSILON * (steps as f64).sqrt() * scale,
        "|L_p| reached {l} (scale {scale})"
    );
}

// ---------------------------------------------------------------------------------------------------
// The scene keys the cases use: `[initial] positions / random`, `[[pin]] release_at`
// ---------------------------------------------------------------------------------------------------

const SMALL: &str = r#"
[mesh]
grid = { size = [0.4, 0.4], cells = [4, 4] }
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 1.0e5
poisson = 0.3
thickness = 1.0e-3
[solve]
kind = "backward-euler"
dt = 0.01
steps = 2
"#;

fn load(extra: &str) -> Result<Scene, drape::scene::SceneError> {
    Scene::from_str(&format!("{SMALL}{extra}"), "keys.toml", &scenes_dir())
}

/// The error of a scene that must fail, with its position checked to be in the text.
fn error_of(extra: &str) -> String {
    let e = load(extra)
        .err()
        .unwrap_or_else(|| panic!("accepted:\n{extra}"));
    assert!(e.line().is_some(), "no position in `{e}`");
    e.to_string()
}

#[test]
fn random_starts_are_seeded_bounded_and_leave_pins_at_rest() {
    let pin = "[[pin]]\ncorners = [\"x0y0\"]\n";
    let perturb = |seed: u64| {
        load(&format!(
            "{pin}[initial]\nrandom = {{ kind = \"perturb\", amplitude = 0.01, seed = {seed} }}\n"
        ))
        .unwrap()
    };
    let a = perturb(3);
    let rest = a.mesh().positions().to_vec();
    let x = a.initial_state().x;
    assert_eq!(
        x,
        perturb(3).initial_state().x,
        "the same seed gives the same start"
    );
    assert_ne!(x, perturb(4).initial_state().x);
    assert_eq!(x[0], rest[0], "the pinned corner stays at rest");
    let largest = x
        .iter()
        .zip(&rest)
        .map(|(p, r)| (p - r).amax())
        .fold(0.0, f64::max);
    assert!(
        largest <= 0.01 && largest > 0.008,
        "largest offset {largest}"
    );
    let b = load(&format!(
        "{pin}[initial]\nrandom = {{ kind = \"box\", amplitude = 0.1, seed = 1 }}\n"
    ))
    .unwrap();
    let centroid = rest.iter().sum::<Vector3<f64>>() / rest.len() as f64;
    let y = b.initial_state().x;
    for (v, p) in y.iter().enumerate().skip(1) {
        assert!(
            (p - centroid).amax() <= 0.05,
            "vertex {v} at {p:?} is outside the cube"
        );
    }
    assert_eq!(y[0], rest[0]);
    // a start away from rest is not something the baseline can run
    let springs = r#"
[mesh]
grid = { size = [0.4, 0.4], cells = [4, 4] }
[mass]
density = 0.2
[[energy]]
kind = "springs"
structural = { stiffness = 100.0 }
[[pin]]
corners = ["x0y0"]
release_at = 0.5
[solve]
kind = "symplectic-euler"
dt = 0.001
steps = 2
"#;
    let s = Scene::from_str(springs, "springs.toml", Path::new(".")).unwrap();
    let e = s.baseline().unwrap().unwrap_err().to_string();
    assert!(e.contains("release_at"), "{e}");
}

#[test]
fn initial_positions_from_a_file_must_match_the_mesh() {
    // the scene's own files: accepted
    let text = std::fs::read_to_string(scenes_dir().join("neo_hookean_reflected.toml")).unwrap();
    let s = Scene::from_str(&text, "reflected.toml", &scenes_dir()).unwrap();
    assert_ne!(s.initial_state().x, s.mesh().positions());
    // another mesh's file: the vertex count named
    let wrong = text.replace("grid4_reflected.obj", "strip.obj");
    let e = Scene::from_str(&wrong, "wrong.toml", &scenes_dir())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("strip.obj") && e.contains("27 vertices") && e.contains("25"),
        "{e}"
    );
    assert!(e.starts_with("wrong.toml:"), "{e}");
    let missing = text.replace("grid4_reflected.obj", "nowhere.obj");
    let e = Scene::from_str(&missing, "missing.toml", &scenes_dir())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("nowhere.obj") && e.contains("initial.positions"),
        "{e}"
    );
}

#[test]
fn the_new_keys_are_validated_with_a_place_and_a_fix() {
    let cases = [
        (
            "[initial]\npositions = \"a.obj\"\nrandom = { kind = \"box\", amplitude = 1.0, seed = 1 }\n",
            "conflicts",
        ),
        (
            "[initial]\nrandom = { kind = \"boxx\", amplitude = 1.0, seed = 1 }\n",
            "did you mean `box`",
        ),
        (
            "[initial]\nrandom = { kind = \"box\", amplitude = 0.0, seed = 1 }\n",
            "out of range",
        ),
        (
            "[initial]\nrandom = { kind = \"box\", amplitude = 1.0 }\n",
            "missing required key `seed`",
        ),
        (
            "[initial]\nrandom = { kind = \"box\", amplitude = 1.0, seed = -1 }\n",
            "out of range",
        ),
        (
            "[initial]\nposition = \"a.obj\"\n",
            "did you mean `positions`",
        ),
        (
            "[[pin]]\ncorners = [\"x0y0\"]\nrelease_at = -1.0\n",
            "out of range",
        ),
        (
            "[[pin]]\ncorners = [\"x0y0\"]\nrelease_at = \"soon\"\n",
            "must be a number",
        ),
        (
            "[[pin]]\ncorners = [\"x0y0\"]\nrelease_at = 1.0\n[[pin]]\ncorners = [\"x0y0\"]\n",
            "release times",
        ),
    ];
    for (extra, expected) in cases {
        let e = error_of(extra);
        assert!(
            e.contains(expected),
            "`{extra}` gave `{e}`, expected `{expected}`"
        );
    }
}

/// Every integrator honours a release: the vertex is held (exactly at its anchor) on the steps that start
/// before `T` and free afterwards (it moves).
#[test]
fn every_integrator_releases_a_pin_on_the_time_grid() {
    for kind in [
        "symplectic-euler",
        "forward-euler",
        "backward-euler",
        "bdf2",
        "baraff-witkin",
    ] {
        let text = format!(
            "{}\n[[pin]]\ncorners = [\"x0y0\"]\nrelease_at = 0.004\n[load]\ngravity = [0.0, 0.0, -9.81]\n",
            SMALL
                .replace("kind = \"backward-euler\"", &format!("kind = \"{kind}\""))
                .replace("dt = 0.01\nsteps = 2", "dt = 0.001\nsteps = 8")
        );
        let mut s = Scene::from_str(&text, "release.toml", Path::new(".")).unwrap();
        let rest = s.mesh().positions()[0];
        let run = run_scene(&mut s);
        assert_sane(&run);
        for (k, st) in run.states.iter().enumerate() {
            // steps 0..=3 start before T = 0.004 and end by it: the corner is held through state 4
            if k <= 4 {
                assert_eq!(st.x[0], rest, "{kind}: state {k}");
            } else if k == 5 && kind == "forward-euler" {
                // x_5 = x_4 + h v_4 with v_4 = 0: forward Euler moves the vertex one step later
                assert_eq!(st.x[0], rest, "{kind}: state {k}");
            } else {
                assert!(
                    st.x[0].z < rest.z,
                    "{kind}: state {k}: the released corner did not fall"
                );
            }
        }
        assert!(s.model().pins().is_empty(), "{kind}");
    }
}

/// A term with no valid energy beyond a wall: `E = k/2 |x - t|^2` for `y >= 0`, `+inf` for `y < 0`, with
/// the target `t` beyond the wall, so Newton's full step always lands where the energy is infinite.
struct Wall {
    k: f64,
    target: Vector3<f64>,
}

impl drape::energy::ElementEnergy<1> for Wall {
    fn name(&self) -> &'static str {
        "wall"
    }
    fn num_elements(&self) -> usize {
        1
    }
    fn element_vertices(&self, _e: usize) -> [u32; 1] {
        [0]
    }
    fn element_energy<T: drape::energy::Scalar>(&self, _e: usize, x: &[Vector3<T>; 1]) -> T {
        if drape::energy::scalar::re(x[0].y) < 0.0 {
            return drape::energy::scalar::constant(f64::INFINITY);
        }
        let d = x[0] - self.target.map(drape::energy::scalar::constant::<T>);
        d.dot(&d) * (0.5 * self.k)
    }
    fn is_internal(&self) -> bool {
        false
    }
}

/// The line-search rule itself, deterministic: every full Newton step lands where the energy is `+inf`
/// (beyond the wall). The first iteration halves the step once and accepts the finite point just short
/// of the wall; the next finds no finite decrease in any halving and the step fails with a message,
/// leaving the state as it was. No accepted state ever has an infinite energy.
#[test]
fn the_line_search_rejects_every_trial_with_an_infinite_energy() {
    let wall = Arc::new(Wall {
        k: 1.0,
        target: Vector3::new(0.0, -1.0, 0.0),
    });
    let model = || {
        let potential = Potential::new(
            1,
            vec![Box::new(Ad::<_, 1>::new(Arc::clone(&wall))) as Box<dyn Energy>],
        )
        .unwrap();
        Model::new(vec![1e-6], potential).unwrap()
    };
    let start = State::new(vec![Vector3::new(0.0, 1.0, 0.0)]);
    // one Newton iteration: the full step (to y ~ -1) is infinite, the half step (y ~ 0+) is accepted
    let mut m = model();
    let mut state = start.clone();
    let one = NewtonParams {
        max_iterations: 1,
        ..NewtonParams::default()
    };
    let r = BackwardEuler::new(one)
        .step(&mut m, &mut state, 1.0)
        .unwrap();
    let y = state.x[0].y;
    eprintln!(
        "wall: after one iteration y = {y:e}, {} halvings, converged {}",
        r.line_search_backtracks, r.converged
    );
    assert_eq!(r.line_search_backtracks, 1);
    assert!(!r.converged);
    assert!((0.0..1e-5).contains(&y), "accepted y = {y}");
    assert!(m.energies(&state).unwrap().elastic.is_finite());
    // to convergence: no finite decrease exists past y = 0+, the step fails and the state is untouched
    let mut m = model();
    let mut state = start.clone();
    let e = BackwardEuler::default()
        .step(&mut m, &mut state, 1.0)
        .unwrap_err();
    eprintln!("wall: {e}");
    assert!(
        matches!(
            e,
            IntegrateError::Solver { .. } | IntegrateError::NonFinite { .. }
        ),
        "{e:?}"
    );
    assert_eq!(state.x, start.x);
}
