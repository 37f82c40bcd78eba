//! `drape.Scene`, `drape.Simulation` and the reports of steps and static solves.
//!
//! **Same steps as `drape run`.** A simulation is built from the scene exactly as the CLI builds its
//! run (crates/cli/src/run.rs): [`Scene::initial_state`], [`Scene::integrator`], `[solve] dt`, and its
//! steps go through the same [`Integrator::step`] on the same [`drape_integrate::Model`]. The one thing
//! the CLI's time loop (crates/cli/src/driver.rs) adds to the physics is [`Model::drop_factor`] at every
//! frame (step 0, every `[output] every` steps and the last planned step), so that a resumed run repeats
//! the uninterrupted one bit for bit; with `solver = "reused-cholesky"` or `"pcg"` a step depends on
//! the factor it inherits, so [`PySimulation`] drops it on the same schedule. That is what makes the
//! final positions bit-identical to `drape run`'s final.vtu (validation/tests/test_python_parity.py).
//!
//! **The interpreter stays responsive.** Each step runs with the GIL released (`py.detach`); between
//! steps `run` polls `py.check_signals()`, so Ctrl-C in a notebook raises `KeyboardInterrupt` with the
//! simulation at the state after its last completed step.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use drape_integrate::{Integrator, Model, State, StaticReport, StepReport, solve_static};
use drape_scene::{Scene, SolveKind};
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays;
use crate::errors::{Kind, OrRaise, error};
use crate::mesh::PyTriMesh;
use crate::model::PyModel;

/// A validated scene file (docs/scene-format.md). Each `model()`, `simulate()` and `solve_static()`
/// builds its own fresh copy of the scene from the text, so they never share state.
#[pyclass(name = "Scene", module = "drape", frozen)]
pub struct PyScene {
    text: String,
    name: String,
    base_dir: PathBuf,
    scene: Scene,
}

fn build(text: &str, name: &str, base: &Path) -> PyResult<Scene> {
    Scene::from_str(text, name, base).or_raise(Kind::Scene)
}

impl PyScene {
    fn rebuild(&self) -> PyResult<Scene> {
        build(&self.text, &self.name, &self.base_dir)
    }

    /// The scene with `forces` replaced (the text re-written with that top-level key).
    fn rebuild_with_forces(&self, forces: &str) -> PyResult<Scene> {
        let mut table: toml::Table = self
            .text
            .parse()
            .map_err(|e| error(Kind::Scene, format!("{}: {e}", self.name)))?;
        table.insert("forces".into(), toml::Value::String(forces.into()));
        let text = toml::to_string(&table)
            .map_err(|e| error(Kind::Scene, format!("{}: {e}", self.name)))?;
        build(
            &text,
            &format!("{} (forces = {forces:?})", self.name),
            &self.base_dir,
        )
    }
}

#[pymethods]
impl PyScene {
    /// Reads, validates and builds the scene file at `path` (an OBJ path in it is relative to the
    /// file's folder). Errors raise `drape.SceneError` with drape's `FILE:LINE:COL: message`.
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<PyScene> {
        let scene = Scene::from_file(&path).map_err(crate::errors::scene_load_error)?;
        let base = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Ok(PyScene {
            text: scene.echo().to_string(),
            name: scene.name().to_string(),
            base_dir: base,
            scene,
        })
    }

    /// Validates and builds a scene from its text; an OBJ path in it is relative to `base_dir`;
    /// `name` is used in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, base_dir = PathBuf::from("."), name = "<string>".to_string()))]
    fn from_str(text: String, base_dir: PathBuf, name: String) -> PyResult<PyScene> {
        let scene = build(&text, &name, &base_dir)?;
        Ok(PyScene {
            text,
            name,
            base_dir,
            scene,
        })
    }

    /// The scene's name (its path for `from_toml`).
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// The scene text.
    #[getter]
    fn text(&self) -> &str {
        &self.text
    }

    /// The rest mesh.
    #[getter]
    fn mesh(&self) -> PyTriMesh {
        PyTriMesh::wrap(self.scene.mesh().clone())
    }

    /// The rest positions, `(n, 3)` float64 (m).
    #[getter]
    fn rest_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        arrays::vectors_out(py, self.scene.mesh().positions())
    }

    /// The triangles, `(m, 3)` int64.
    #[getter]
    fn triangles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mesh = Bound::new(py, self.mesh())?;
        mesh.getattr("triangles")
    }

    /// The positions at `t = 0` (`[initial]`: the rest mesh unless the scene says otherwise), `(n, 3)`.
    #[getter]
    fn initial_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.scene.model().num_vertices();
        arrays::vectors_out(py, &self.scene.initial_state().x[..n])
    }

    /// The velocities at `t = 0`, `(n, 3)` (m/s).
    #[getter]
    fn initial_velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.scene.model().num_vertices();
        arrays::vectors_out(py, &self.scene.initial_state().v[..n])
    }

    /// `[solve] kind`: `"static"`, `"backward-euler"`, ...
    #[getter]
    fn solve_kind(&self) -> &'static str {
        SolveKind::NAMES[self.scene.solve().kind as usize]
    }

    #[getter]
    fn is_static(&self) -> bool {
        self.scene.solve().kind == SolveKind::Static
    }

    /// `[solve] dt` (s), `None` for a static scene.
    #[getter]
    fn dt(&self) -> Option<f64> {
        self.scene.solve().dt
    }

    /// The steps a run takes (`[solve] steps`, or `ceil(duration / dt)`); 0 for a static scene.
    #[getter]
    fn steps(&self) -> usize {
        if self.is_static() {
            0
        } else {
            self.scene.solve().steps
        }
    }

    /// What the scene builds, in numbers (as `drape info`): a dict.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let i = self.scene.describe();
        let d = PyDict::new(py);
        d.set_item("vertices", i.vertices)?;
        d.set_item("triangles", i.triangles)?;
        d.set_item("hinges", i.hinges)?;
        d.set_item("dofs", i.dofs)?;
        d.set_item("pinned_dofs", i.pinned_dofs)?;
        let terms = PyList::empty(py);
        for t in &i.terms {
            let td = PyDict::new(py);
            td.set_item("name", &t.name)?;
            td.set_item("method", &t.method)?;
            td.set_item("elements", t.elements)?;
            terms.append(td)?;
        }
        d.set_item("terms", terms)?;
        d.set_item("fields", i.fields.clone())?;
        d.set_item("total_mass", i.total_mass)?;
        d.set_item("gravity", [i.gravity.x, i.gravity.y, i.gravity.z])?;
        d.set_item("drag", i.drag)?;
        d.set_item("solve", SolveKind::NAMES[i.solve as usize])?;
        d.set_item("obstacles", obstacle_list(py, self.scene.obstacles())?)?;
        let contact = match &self.scene.spec().contact {
            None => None,
            Some(c) => {
                let cd = PyDict::new(py);
                cd.set_item("distance", c.distance)?;
                cd.set_item("thickness", c.thickness)?;
                match c.stiffness {
                    drape_scene::StiffnessSpec::Auto => cd.set_item("stiffness", "auto")?,
                    drape_scene::StiffnessSpec::Value(k) => cd.set_item("stiffness", k)?,
                }
                cd.set_item("friction_velocity", c.friction_velocity)?;
                cd.set_item("friction_iterations", c.friction_iterations)?;
                Some(cd)
            }
        };
        d.set_item("contact", contact)?;
        Ok(d)
    }

    /// The sum of the scene's `[[energy]]` terms (and clamps), loads excluded; `forces` overrides the
    /// scene's differentiation method (`"ad"` or `"one-ring-fd"`).
    #[pyo3(signature = (forces = None))]
    fn model(&self, forces: Option<&str>) -> PyResult<PyModel> {
        let scene = match forces {
            None => self.rebuild()?,
            Some(f) => self.rebuild_with_forces(f)?,
        };
        Ok(PyModel::from_scene(scene))
    }

    /// A simulation of the scene's dynamic `[solve]`, at its initial state, as `drape run` steps it.
    fn simulate(&self) -> PyResult<PySimulation> {
        if self.is_static() {
            return Err(error(
                Kind::Scene,
                format!(
                    "{}: a static solve (`[solve] kind = \"static\"`) has no time steps: call \
                     scene.solve_static()",
                    self.name
                ),
            ));
        }
        let scene = self.rebuild()?;
        let dt = scene
            .solve()
            .dt
            .filter(|dt| dt.is_finite() && *dt > 0.0)
            .ok_or_else(|| {
                error(
                    Kind::Scene,
                    format!(
                        "{}: the dynamic solve has no usable time step: set `[solve] dt`",
                        self.name
                    ),
                )
            })?;
        let integrator = scene.integrator().ok_or_else(|| {
            error(
                Kind::Scene,
                format!("{}: the dynamic solve has no integrator", self.name),
            )
        })?;
        let state = scene.initial_state();
        let planned = scene.solve().steps as u64;
        let every = (scene.output().every as u64).max(1);
        let mut sim = PySimulation {
            name: integrator.name(),
            integrator: Mutex::new(integrator),
            state,
            dt,
            steps_taken: 0,
            planned,
            every,
            scene,
        };
        // `drape run` drops the factor at frame 0 too (there is none yet: kept for the schedule's sake)
        sim.scene.model_mut().drop_factor();
        Ok(sim)
    }

    /// The static equilibrium of a `kind = "static"` scene, as `drape run` solves it. Raises
    /// `drape.SolveError` when the solve fails or does not converge, unless `check = False`, which returns
    /// the unconverged state with `converged = False`.
    #[pyo3(signature = (check = true))]
    fn solve_static(&self, py: Python<'_>, check: bool) -> PyResult<StaticSolution> {
        if !self.is_static() {
            return Err(error(
                Kind::Scene,
                format!(
                    "{}: a dynamic scene (`[solve] kind = \"{}\"`): call scene.simulate()",
                    self.name,
                    self.solve_kind()
                ),
            ));
        }
        let mut scene = self.rebuild()?;
        let params = scene.static_params().unwrap_or_default();
        let mut state = scene.initial_state();
        let model = scene.model_mut();
        let report = py
            .detach(|| solve_static(model, &mut state, &params))
            .map_err(|e| error(Kind::Solve, format!("static solve: {e}")))?;
        if check && !report.converged {
            return Err(error(
                Kind::Solve,
                format!(
                    "the static solve did not converge: relative residual {:.3e} after {} Newton \
                     iterations over {} load steps ({} cut), at {:.6} of the load; raise `[solve] \
                     max_iterations` or `load_steps`",
                    report.residual,
                    report.newton_iterations,
                    report.load_steps,
                    report.load_cuts,
                    report.load_fraction
                ),
            ));
        }
        let n = scene.model().num_vertices();
        Ok(StaticSolution {
            x: state.x[..n].to_vec(),
            directors: state.x[n..].iter().map(|d| d.x).collect(),
            report,
            linear: params.linear,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "drape.Scene({:?}: {} vertices, {})",
            self.name,
            self.scene.mesh().num_vertices(),
            self.solve_kind()
        )
    }
}

/// What one time step did (drape-integrate's `StepReport`).
#[pyclass(name = "StepReport", module = "drape", frozen, get_all)]
#[derive(Clone, Debug)]
pub struct PyStepReport {
    /// The step's number (1 for the first step of the simulation).
    step: u64,
    /// The time at the end of the step (s).
    time: f64,
    /// Newton iterations (linear solves); 1 for Baraff-Witkin, 0 for explicit schemes.
    newton_iterations: usize,
    line_search_backtracks: usize,
    /// The final relative residual `|grad Phi| / F` (0 for explicit schemes and Baraff-Witkin).
    residual: f64,
    converged: bool,
    /// Factorisations retried with a larger diagonal shift.
    regularizations: usize,
    /// Element Hessians changed by the PSD projection.
    projected: usize,
    /// CG iterations (0 with Cholesky).
    linear_iterations: usize,
    /// Numeric Cholesky factorisations.
    factorizations: usize,
    /// Seconds spent assembling, factoring and solving.
    assembly_seconds: f64,
    factorization_seconds: f64,
    solve_seconds: f64,
    /// Wall time of the whole step (s).
    wall_seconds: f64,
    /// Collisions active at the end of the step (`None` for a scene without obstacles).
    contact_active: Option<usize>,
    /// The most collisions active at any accepted iterate of the step.
    contact_active_max: Option<usize>,
    /// The smallest cloth-obstacle distance over the step (m; `inf` with no pair within reach).
    contact_min_distance: Option<f64>,
    /// The barrier stiffness kappa at the end of the step.
    contact_kappa: Option<f64>,
    /// Times kappa was raised within the step.
    contact_kappa_raises: Option<usize>,
    /// Line searches the CCD step bound cut (0 without obstacles).
    contact_bounded_line_searches: usize,
    /// The smallest fraction a cut line search started from (`None` when none was cut).
    contact_smallest_bound: Option<f64>,
}

impl PyStepReport {
    fn new(step: u64, r: &StepReport, wall: f64) -> PyStepReport {
        let a = r.active_set;
        PyStepReport {
            step,
            time: r.t,
            newton_iterations: r.newton_iterations,
            line_search_backtracks: r.line_search_backtracks,
            residual: r.residual,
            converged: r.converged,
            regularizations: r.regularizations,
            projected: r.projected,
            linear_iterations: r.linear_iterations,
            factorizations: r.factorizations,
            assembly_seconds: r.timings.assembly.as_secs_f64(),
            factorization_seconds: r.timings.factorization.as_secs_f64(),
            solve_seconds: r.timings.solve.as_secs_f64(),
            wall_seconds: wall,
            contact_active: a.map(|a| a.active),
            contact_active_max: a.map(|a| a.max_active),
            contact_min_distance: a.map(|a| a.min_distance),
            contact_kappa: a.map(|a| a.stiffness),
            contact_kappa_raises: a.map(|a| a.stiffness_updates),
            contact_bounded_line_searches: r.bounded_steps,
            contact_smallest_bound: r.smallest_bound,
        }
    }
}

/// The contact columns of a step table, in order (present when the scene has obstacles).
const CONTACT_COLUMNS: [&str; 7] = [
    "contact_active",
    "contact_active_max",
    "contact_min_distance",
    "contact_kappa",
    "contact_kappa_raises",
    "contact_bounded_line_searches",
    "contact_smallest_bound",
];

/// The columns of a step table, in order.
const STEP_COLUMNS: [&str; 14] = [
    "step",
    "time",
    "newton_iterations",
    "line_search_backtracks",
    "residual",
    "converged",
    "regularizations",
    "projected",
    "linear_iterations",
    "factorizations",
    "assembly_seconds",
    "factorization_seconds",
    "solve_seconds",
    "wall_seconds",
];

#[pymethods]
impl PyStepReport {
    /// The report as a dict (one row of `Simulation.run`'s table).
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let s = Bound::new(py, self.clone())?;
        for c in STEP_COLUMNS {
            d.set_item(c, s.getattr(c)?)?;
        }
        if self.contact_active.is_some() {
            for c in CONTACT_COLUMNS {
                d.set_item(c, s.getattr(c)?)?;
            }
            // as the table's column: NaN where no line search was cut
            d.set_item(
                "contact_smallest_bound",
                self.contact_smallest_bound.unwrap_or(f64::NAN),
            )?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "drape.StepReport(step={}, time={}, newton_iterations={}, residual={:e}, converged={})",
            self.step,
            self.time,
            self.newton_iterations,
            self.residual,
            if self.converged { "True" } else { "False" }
        )
    }
}

/// The result of `Scene.solve_static()`.
#[pyclass(name = "StaticSolution", module = "drape", frozen)]
pub struct StaticSolution {
    x: Vec<Vector3<f64>>,
    directors: Vec<f64>,
    report: StaticReport,
    linear: bool,
}

#[pymethods]
impl StaticSolution {
    /// The equilibrium positions, `(n, 3)` (m).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        arrays::vectors_out(py, &self.x)
    }

    /// The director angles, `(e,)` (rad); empty without a midedge shell.
    #[getter]
    fn directors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.directors)
    }

    #[getter]
    fn converged(&self) -> bool {
        self.report.converged
    }

    /// The solve's figures (as summary.json's `static_report`): a dict.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.report;
        let d = PyDict::new(py);
        d.set_item("linear", self.linear)?;
        d.set_item("load_steps", r.load_steps)?;
        d.set_item("load_cuts", r.load_cuts)?;
        d.set_item("exact_retries", r.exact_retries)?;
        d.set_item("load_fraction", r.load_fraction)?;
        d.set_item("newton_iterations", r.newton_iterations)?;
        d.set_item("residual", r.residual)?;
        d.set_item("converged", r.converged)?;
        d.set_item("regularizations", r.regularizations)?;
        d.set_item("line_search_backtracks", r.line_search_backtracks)?;
        d.set_item("factorizations", r.factorizations)?;
        d.set_item("cg_iterations", r.linear_iterations)?;
        d.set_item("assembly_seconds", r.timings.assembly.as_secs_f64())?;
        d.set_item(
            "factorization_seconds",
            r.timings.factorization.as_secs_f64(),
        )?;
        d.set_item("solve_seconds", r.timings.solve.as_secs_f64())?;
        // as summary.json's static_report.contact; `None` without obstacles
        let contact = match r.active_set {
            None => None,
            Some(a) => {
                let c = PyDict::new(py);
                c.set_item("active", a.active)?;
                c.set_item("active_max", a.max_active)?;
                c.set_item("min_distance", a.min_distance)?;
                c.set_item("kappa", a.stiffness)?;
                c.set_item("kappa_raises", a.stiffness_updates)?;
                c.set_item("bounded_line_searches", r.bounded_steps)?;
                c.set_item("smallest_bound", r.smallest_bound)?;
                Some(c)
            }
        };
        d.set_item("contact", contact)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "drape.StaticSolution({} vertices, converged={}, newton_iterations={})",
            self.x.len(),
            if self.report.converged {
                "True"
            } else {
                "False"
            },
            self.report.newton_iterations
        )
    }
}

/// The energies (J) of one state, as a table row.
struct EnergyRow {
    kinetic: f64,
    elastic: f64,
    gravity: f64,
    total: f64,
    /// Each term's, in term order.
    terms: Vec<f64>,
}

/// A running simulation of a scene: its model, integrator and state. Built by `Scene.simulate()`.
#[pyclass(name = "Simulation", module = "drape")]
pub struct PySimulation {
    scene: Scene,
    name: &'static str,
    // `dyn Integrator` is `Send` but not `Sync`; only `&mut self` methods touch it (`get_mut`, no lock)
    integrator: Mutex<Box<dyn Integrator>>,
    state: State,
    dt: f64,
    steps_taken: u64,
    planned: u64,
    every: u64,
}

impl PySimulation {
    /// One step, the GIL released, then the CLI's factor-dropping schedule.
    fn advance(&mut self, py: Python<'_>) -> PyResult<PyStepReport> {
        let integrator = self
            .integrator
            .get_mut()
            .map_err(|_| error(Kind::Solve, "the integrator was poisoned by a panic"))?;
        let model: &mut Model = self.scene.model_mut();
        let state = &mut self.state;
        let dt = self.dt;
        let start = std::time::Instant::now();
        let report = py.detach(|| integrator.step(model, state, dt));
        let wall = start.elapsed().as_secs_f64();
        let report = report.map_err(|e| {
            error(
                Kind::Solve,
                format!("{e} (after {} complete steps)", self.steps_taken),
            )
        })?;
        self.steps_taken += 1;
        let k = self.steps_taken;
        if k % self.every == 0 || k == self.planned {
            model.drop_factor();
        }
        Ok(PyStepReport::new(k, &report, wall))
    }

    /// Whether the model has state-dependent terms (contact with obstacles).
    fn has_contact(&self) -> bool {
        self.scene.model().potential().has_state_dependent()
    }

    fn energy_row(&mut self) -> PyResult<EnergyRow> {
        let e = self
            .scene
            .model_mut()
            .energies(&self.state)
            .or_raise(Kind::Eval)?;
        Ok(EnergyRow {
            kinetic: e.kinetic,
            elastic: e.elastic,
            gravity: e.gravity,
            total: e.total,
            terms: e.terms.iter().map(|t| t.energy).collect(),
        })
    }

    fn term_columns(&self) -> Vec<String> {
        let terms = self.scene.model().potential().terms();
        terms
            .iter()
            .enumerate()
            .map(|(k, t)| {
                let dup = terms.iter().filter(|u| u.name() == t.name()).count() > 1;
                if dup {
                    format!("energy_{}_{k}", t.name())
                } else {
                    format!("energy_{}", t.name())
                }
            })
            .collect()
    }
}

#[pymethods]
impl PySimulation {
    /// Advances one time step and returns its `StepReport`. Raises `drape.SolveError` if the step
    /// fails; the state is then that at the start of the step.
    fn step(&mut self, py: Python<'_>) -> PyResult<PyStepReport> {
        self.advance(py)
    }

    /// Takes `steps` steps (default: to the scene's planned end, `scene.steps`) and returns a table (a
    /// dict of numpy arrays, one row per step, which `pandas.DataFrame` takes as is). With
    /// `energies=True` it also records the kinetic, elastic, gravity and total energy and each term's
    /// energy after every step. `callback(sim, report)` is called after each step; returning `False`
    /// stops the run. Ctrl-C raises `KeyboardInterrupt` between steps, with the state of the last
    /// completed step.
    #[pyo3(signature = (steps = None, callback = None, energies = false))]
    fn run<'py>(
        slf: &Bound<'py, Self>,
        steps: Option<i128>,
        callback: Option<Bound<'py, PyAny>>,
        energies: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let py = slf.py();
        let steps: Option<u64> = steps.map(|s| arrays::count(s, "steps")).transpose()?;
        let steps = match steps {
            Some(s) => s,
            None => {
                let s = slf.borrow();
                s.planned.saturating_sub(s.steps_taken)
            }
        };
        let terms = slf.borrow().term_columns();
        let mut rows: Vec<PyStepReport> = Vec::with_capacity(steps as usize);
        let mut energy_rows = Vec::new();
        for _ in 0..steps {
            py.check_signals()?;
            let (report, row) = {
                let mut s = slf.try_borrow_mut()?;
                let report = s.advance(py)?;
                let row = if energies {
                    Some(s.energy_row()?)
                } else {
                    None
                };
                (report, row)
            };
            rows.push(report.clone());
            if let Some(r) = row {
                energy_rows.push(r);
            }
            if let Some(cb) = &callback {
                let out = cb.call1((slf, report))?;
                if out.is_instance_of::<pyo3::types::PyBool>() && !out.is_truthy()? {
                    break;
                }
            }
        }
        py.check_signals()?;
        let table = PyDict::new(py);
        let column =
            |f: &dyn Fn(&PyStepReport) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
        let int_column =
            |f: &dyn Fn(&PyStepReport) -> i64| -> Vec<i64> { rows.iter().map(f).collect() };
        table.set_item(
            "step",
            PyArray1::from_vec(py, int_column(&|r| r.step as i64)),
        )?;
        table.set_item("time", PyArray1::from_vec(py, column(&|r| r.time)))?;
        table.set_item(
            "newton_iterations",
            PyArray1::from_vec(py, int_column(&|r| r.newton_iterations as i64)),
        )?;
        table.set_item(
            "line_search_backtracks",
            PyArray1::from_vec(py, int_column(&|r| r.line_search_backtracks as i64)),
        )?;
        table.set_item("residual", PyArray1::from_vec(py, column(&|r| r.residual)))?;
        let converged: Vec<bool> = rows.iter().map(|r| r.converged).collect();
        table.set_item("converged", PyArray1::from_vec(py, converged))?;
        table.set_item(
            "regularizations",
            PyArray1::from_vec(py, int_column(&|r| r.regularizations as i64)),
        )?;
        table.set_item(
            "projected",
            PyArray1::from_vec(py, int_column(&|r| r.projected as i64)),
        )?;
        table.set_item(
            "linear_iterations",
            PyArray1::from_vec(py, int_column(&|r| r.linear_iterations as i64)),
        )?;
        table.set_item(
            "factorizations",
            PyArray1::from_vec(py, int_column(&|r| r.factorizations as i64)),
        )?;
        table.set_item(
            "assembly_seconds",
            PyArray1::from_vec(py, column(&|r| r.assembly_seconds)),
        )?;
        table.set_item(
            "factorization_seconds",
            PyArray1::from_vec(py, column(&|r| r.factorization_seconds)),
        )?;
        table.set_item(
            "solve_seconds",
            PyArray1::from_vec(py, column(&|r| r.solve_seconds)),
        )?;
        table.set_item(
            "wall_seconds",
            PyArray1::from_vec(py, column(&|r| r.wall_seconds)),
        )?;
        if slf.borrow().has_contact() {
            let count = |f: &dyn Fn(&PyStepReport) -> Option<usize>| -> Vec<i64> {
                rows.iter().map(|r| f(r).unwrap_or(0) as i64).collect()
            };
            let real = |f: &dyn Fn(&PyStepReport) -> Option<f64>| -> Vec<f64> {
                rows.iter().map(|r| f(r).unwrap_or(f64::NAN)).collect()
            };
            table.set_item(
                "contact_active",
                PyArray1::from_vec(py, count(&|r| r.contact_active)),
            )?;
            table.set_item(
                "contact_active_max",
                PyArray1::from_vec(py, count(&|r| r.contact_active_max)),
            )?;
            table.set_item(
                "contact_min_distance",
                PyArray1::from_vec(py, real(&|r| r.contact_min_distance)),
            )?;
            table.set_item(
                "contact_kappa",
                PyArray1::from_vec(py, real(&|r| r.contact_kappa)),
            )?;
            table.set_item(
                "contact_kappa_raises",
                PyArray1::from_vec(py, count(&|r| r.contact_kappa_raises)),
            )?;
            table.set_item(
                "contact_bounded_line_searches",
                PyArray1::from_vec(py, int_column(&|r| r.contact_bounded_line_searches as i64)),
            )?;
            table.set_item(
                "contact_smallest_bound",
                PyArray1::from_vec(py, real(&|r| r.contact_smallest_bound)),
            )?;
        }
        if energies {
            let pick =
                |f: &dyn Fn(&EnergyRow) -> f64| -> Vec<f64> { energy_rows.iter().map(f).collect() };
            table.set_item("kinetic", PyArray1::from_vec(py, pick(&|r| r.kinetic)))?;
            table.set_item("elastic", PyArray1::from_vec(py, pick(&|r| r.elastic)))?;
            table.set_item("gravity", PyArray1::from_vec(py, pick(&|r| r.gravity)))?;
            table.set_item("total", PyArray1::from_vec(py, pick(&|r| r.total)))?;
            for (k, name) in terms.iter().enumerate() {
                table.set_item(name, PyArray1::from_vec(py, pick(&|r| r.terms[k])))?;
            }
        }
        Ok(table)
    }

    /// The energies (J) at the current state: a dict with `kinetic`, `elastic`, `gravity`, `total` and
    /// `terms` (term name -> energy; names repeated in the model get `_INDEX`).
    fn energies<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let row = self.energy_row()?;
        let d = PyDict::new(py);
        d.set_item("kinetic", row.kinetic)?;
        d.set_item("elastic", row.elastic)?;
        d.set_item("gravity", row.gravity)?;
        d.set_item("total", row.total)?;
        let t = PyDict::new(py);
        for (name, e) in self.term_columns().iter().zip(row.terms) {
            t.set_item(name.trim_start_matches("energy_"), e)?;
        }
        d.set_item("terms", t)?;
        Ok(d)
    }

    /// The current positions, `(n, 3)` (m).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.scene.model().num_vertices();
        arrays::vectors_out(py, &self.state.x[..n])
    }

    /// The contact force on each vertex after the last step, `(n, 3)` (N): minus the gradient of the
    /// barrier and friction terms at the current state, as `drape run`'s `contact-force` field. Zeros
    /// before the first step (no step has chosen the barrier's stiffness or lagged friction yet) and
    /// for a scene without obstacles.
    #[getter]
    fn contact_forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let model = self.scene.model();
        let n = model.num_vertices();
        let mut g = vec![0.0; 3 * model.num_nodes()];
        if self.steps_taken > 0 && self.has_contact() {
            let x = &self.state.x;
            py.detach(|| -> Result<(), drape_forces::EvalError> {
                for term in model.potential().terms() {
                    if term.state_dependent().is_some() || term.is_dissipative() {
                        term.add_gradient(x, &mut g)?;
                    }
                }
                Ok(())
            })
            .or_raise(Kind::Eval)?;
        }
        // `0 - g`, not `-g`: where no contact acts the force is +0, not -0
        let f: Vec<Vector3<f64>> = (0..n)
            .map(|i| Vector3::zeros() - Vector3::new(g[3 * i], g[3 * i + 1], g[3 * i + 2]))
            .collect();
        arrays::vectors_out(py, &f)
    }

    /// The current velocities, `(n, 3)` (m/s).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.scene.model().num_vertices();
        arrays::vectors_out(py, &self.state.v[..n])
    }

    /// The current director angles, `(e,)` (rad); empty without a midedge shell.
    #[getter]
    fn directors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let n = self.scene.model().num_vertices();
        let d: Vec<f64> = self.state.x[n..].iter().map(|d| d.x).collect();
        PyArray1::from_vec(py, d)
    }

    /// The current time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.state.t
    }

    /// The number of steps taken.
    #[getter]
    fn step_count(&self) -> u64 {
        self.steps_taken
    }

    /// The steps the scene plans (`scene.steps`); `run()` without `steps` goes there.
    #[getter]
    fn steps(&self) -> u64 {
        self.planned
    }

    /// The time step (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }

    /// The integrator's name (`"backward-euler"`, ...).
    #[getter]
    fn integrator(&self) -> &'static str {
        self.name
    }

    fn __repr__(&self) -> String {
        format!(
            "drape.Simulation({}, step {} of {}, t = {} s)",
            self.name, self.steps_taken, self.planned, self.state.t
        )
    }
}

impl PyScene {
    /// The scene as a study reads it (its text, name and base folder), for `drape.converge` and
    /// `drape.stability`.
    pub(crate) fn source(&self) -> drape_study::SceneSource {
        drape_study::SceneSource::from_str(
            self.text.clone(),
            self.name.clone(),
            self.base_dir.clone(),
        )
    }
}

/// `scene.info()["obstacles"]`: one dict per obstacle, as `drape info` lists them.
fn obstacle_list<'py>(
    py: Python<'py>,
    obstacles: &[drape_contact::Obstacle],
) -> PyResult<Bound<'py, PyList>> {
    use drape_contact::Shape;
    use drape_mesh::Motion;
    let v3 = |v: &Vector3<f64>| [v.x, v.y, v.z];
    let list = PyList::empty(py);
    for o in obstacles {
        let d = PyDict::new(py);
        d.set_item("name", &o.name)?;
        d.set_item("kind", o.kind())?;
        match &o.shape {
            Shape::Plane { point, normal } => {
                d.set_item("point", v3(point))?;
                d.set_item("normal", v3(normal))?;
            }
            Shape::Sphere { centre, radius } => {
                d.set_item("centre", v3(centre))?;
                d.set_item("radius", *radius)?;
            }
            Shape::Mesh(m) => {
                let p = m.positions();
                let (lo, hi) = p.iter().fold(
                    (
                        Vector3::repeat(f64::INFINITY),
                        Vector3::repeat(f64::NEG_INFINITY),
                    ),
                    |(lo, hi), q| (lo.inf(q), hi.sup(q)),
                );
                d.set_item("triangles", m.triangles().len())?;
                d.set_item("vertices", p.len())?;
                d.set_item("bounding_box", [v3(&lo), v3(&hi)])?;
            }
        }
        d.set_item("friction", o.friction)?;
        let motion = PyDict::new(py);
        match o.motion {
            Motion::Fixed => motion.set_item("kind", "fixed")?,
            Motion::Translate { velocity } => {
                motion.set_item("kind", "translate")?;
                motion.set_item("velocity", v3(&velocity))?;
            }
            Motion::Rotate {
                centre,
                axis,
                angular_velocity,
            } => {
                motion.set_item("kind", "rotate")?;
                motion.set_item("centre", v3(&centre))?;
                motion.set_item("axis", v3(&axis))?;
                motion.set_item("angular_velocity", angular_velocity)?;
            }
        }
        d.set_item("motion", motion)?;
        list.append(d)?;
    }
    Ok(list)
}
