//! `drape.converge(...)` and `drape.stability(...)`: drape-study's convergence and stability studies
//! from Python, returning their tables.
//!
//! **The CLI's study, not a second one.** The keyword arguments fill drape-study's
//! [`ConvergeSpec`] and [`StabilitySpec`] as `drape converge` and `drape stability` fill them from their
//! options, and the studies run through the same [`cv::plan`] / [`st::run`], so
//! `to_json()` is study.json's (stability.json's) text and every float is the CLI's bit for bit
//! (validation/tests/test_python_study.py compares them).
//!
//! **Tables pandas takes, without pandas.** `ConvergeStudy.rows`, `StabilityStudy.cells` and
//! `StabilityStudy.critical` are dicts of equal-length 1-D numpy arrays, one per column, named and
//! ordered as study.csv's, stability.csv's and critical.csv's columns (a probe's vector value is split
//! into `value_0`, `value_1`, ... as in study.csv). A column is `int64` when every entry is an integer,
//! `float64` when it has a float or a missing entry (`None` in the JSON: an optional field, or a
//! non-finite float, which JSON cannot hold), `bool`, or `str`. The columns come from the tables' serde
//! form ([`columns`]), so a field added to a row in drape-study shows up here, and a test fails until
//! its place in the column order is written down.
//!
//! **Ctrl-C works.** A study runs on a worker thread with the GIL released; the calling thread polls
//! `check_signals` every 50 ms and, on Ctrl-C, raises a flag that the study's [`Progress`] reports as
//! [`Progress::cancelled`]: the study starts no new point or cell, the one running finishes, and the
//! call raises `KeyboardInterrupt`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use drape_study::converge::{
    self as cv, ConvergeSpec, ConvergeStudy, Probe, ReferenceChoice, Shard,
};
use drape_study::stability::{self as st, Scheme, StabilitySpec, StabilityStudy, Sweep};
use drape_study::{Progress, SceneSource, StudyError};
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

use crate::arrays;
use crate::errors::{Kind, OrRaise, error};
use crate::scene::PyScene;

/// study.csv's columns, in its order (`value` is split into `value_0`, ...).
pub const ROW_COLUMNS: &[&str] = &[
    "variant",
    "level",
    "cells_x",
    "cells_y",
    "dofs",
    "h",
    "dt",
    "error",
    "order",
    "wall_time_s",
    "runs",
    "concurrent",
    "newton_iterations",
    "value",
];

/// stability.csv's columns, in its order.
pub const CELL_COLUMNS: &[&str] = &[
    "stiffness",
    "dt",
    "integrator",
    "status",
    "steps",
    "energy_scale",
    "energy_drift",
    "max_step_gain",
    "max_step_gain_rel",
    "max_strain",
    "newton_mean",
    "newton_max",
    "nonconverged_steps",
    "max_residual",
    "wall_time",
    "reason",
];

/// The fields of a critical-time-step row, in their declaration order (drape-study's `Critical`).
pub const CRITICAL_COLUMNS: &[&str] = &[
    "stiffness",
    "integrator",
    "omega_max",
    "symplectic_estimate",
    "estimate",
    "estimate_kind",
    "drag_estimate",
    "horizon_estimate",
    "baseline_bound",
    "measured_stable",
    "measured_unstable",
    "ratio",
    "horizon_ratio",
    "bisection_runs",
];

/// StudyError as a Python exception: bad input is `drape.InputError` (a `ValueError`), a study that
/// started and failed `drape.SolveError` (a `RuntimeError`); the message is drape-study's, unchanged.
fn raise(e: StudyError) -> PyErr {
    match e {
        StudyError::Input(m) => error(Kind::Input, m),
        StudyError::Failed(m) => error(Kind::Solve, m),
    }
}

/// The progress of a study run from Python: reports nothing, and cancels when Ctrl-C was seen.
struct Interrupt {
    flag: AtomicBool,
}

impl Progress for Interrupt {
    fn cancelled(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }
}

/// Runs `work` on a worker thread with the GIL released, polling for Ctrl-C every 50 ms; on Ctrl-C the
/// study is told to stop ([`Interrupt`]) and, once it has, `KeyboardInterrupt` is raised (whatever the
/// study returned). Any other pending signal's exception is raised the same way.
fn run_interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&Interrupt) -> Result<T, StudyError> + Send,
) -> PyResult<T> {
    let progress = Interrupt {
        flag: AtomicBool::new(false),
    };
    let mut signal: Option<PyErr> = None;
    let result = std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel();
        // a Mutex makes the receiver Sync, so the GIL-free wait below may borrow it
        let rx = std::sync::Mutex::new(rx);
        let p = &progress;
        s.spawn(move || {
            let _ = tx.send(work(p));
        });
        loop {
            match py.detach(|| {
                rx.lock()
                    .expect("only this thread locks it")
                    .recv_timeout(Duration::from_millis(50))
            }) {
                Ok(r) => return Some(r),
                Err(mpsc::RecvTimeoutError::Disconnected) => return None,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if signal.is_none()
                        && let Err(e) = py.check_signals()
                    {
                        signal = Some(e);
                        progress.flag.store(true, Ordering::Relaxed);
                    }
                }
            }
        }
    });
    if let Some(e) = signal {
        return Err(e);
    }
    match result {
        Some(r) => r.map_err(raise),
        // The worker died without sending: only a panic inside drape, which the scope re-raises first.
        None => Err(PyKeyboardInterrupt::new_err("the study was stopped")),
    }
}

/// `scene` as a study reads it: a `drape.Scene`, or a path to a scene file.
fn scene_source(scene: &Bound<'_, PyAny>) -> PyResult<SceneSource> {
    if let Ok(s) = scene.cast::<PyScene>() {
        return Ok(s.get().source());
    }
    let path: PathBuf = scene.extract().map_err(|_| {
        error(
            Kind::Input,
            format!(
                "scene: expected a drape.Scene or a path to a scene file, got {}",
                scene
                    .get_type()
                    .name()
                    .map_or_else(|_| "?".to_string(), |n| n.to_string())
            ),
        )
    })?;
    // drape-scene's FILE:LINE:COL errors as SceneError, as Scene.from_toml raises them.
    drape_scene::Scene::from_file(&path).map_err(crate::errors::scene_load_error)?;
    SceneSource::from_file(&path).map_err(raise)
}

/// A JSON value (from a table's serde form) as a Python object: dicts, lists, `int`, `float`, `str`,
/// `bool`, `None`.
pub fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(to_py(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// `value` through serde as JSON data (no text: every float keeps its bits).
fn json_value(value: &impl serde::Serialize) -> PyResult<Value> {
    serde_json::to_value(value).or_raise(Kind::Input)
}

/// The numpy dtype of one column's entries (see the module's doc).
fn dtype(values: &[&Value]) -> Option<&'static str> {
    let ints = values.iter().all(|v| v.is_u64() || v.is_i64());
    if ints {
        return Some("int64");
    }
    if values.iter().all(|v| v.is_number() || v.is_null()) {
        return Some("float64");
    }
    if values.iter().all(|v| v.is_boolean()) {
        return Some("bool");
    }
    if values.iter().all(|v| v.is_string()) {
        return Some("str");
    }
    None
}

/// Records (serde objects, all of one type) as a dict of 1-D numpy arrays in `order`; a field holding a
/// list of numbers becomes `name_0`, `name_1`, ... (as many as the longest list, NaN-padded).
///
/// # Errors
/// `InputError` when the records hold a field that `order` does not name, or the reverse: a column list
/// that has fallen behind drape-study's rows (a test sees it).
pub fn columns<'py>(
    py: Python<'py>,
    records: &[Value],
    order: &[&str],
) -> PyResult<Bound<'py, PyDict>> {
    let np = py.import("numpy")?;
    let out = PyDict::new(py);
    for r in records {
        let Some(m) = r.as_object() else {
            return Err(error(Kind::Input, "a table row is not a record"));
        };
        if let Some(k) = m.keys().find(|k| !order.contains(&k.as_str())) {
            return Err(error(
                Kind::Input,
                format!(
                    "a table row has a field `{k}` the bindings do not place: add it to the column list"
                ),
            ));
        }
    }
    let null = Value::Null;
    for &name in order {
        let entries: Vec<&Value> = records
            .iter()
            .map(|r| r.get(name).unwrap_or(&null))
            .collect();
        if records.iter().any(|r| r.get(name).is_none()) {
            return Err(error(
                Kind::Input,
                format!("a table row has no field `{name}`: drop it from the column list"),
            ));
        }
        if entries.iter().any(|v| v.is_array()) {
            let width = entries
                .iter()
                .map(|v| v.as_array().map_or(0, Vec::len))
                .max()
                .unwrap_or(0);
            for k in 0..width {
                let col: Vec<f64> = entries
                    .iter()
                    .map(|v| {
                        v.as_array()
                            .and_then(|a| a.get(k))
                            .and_then(Value::as_f64)
                            .unwrap_or(f64::NAN)
                    })
                    .collect();
                out.set_item(format!("{name}_{k}"), numpy::PyArray1::from_vec(py, col))?;
            }
            continue;
        }
        let list = PyList::empty(py);
        for v in &entries {
            list.append(to_py(py, v)?)?;
        }
        let kwargs = PyDict::new(py);
        match dtype(&entries) {
            Some("float64") => {
                // None (a missing value) as NaN
                let floats: Vec<f64> = entries
                    .iter()
                    .map(|v| v.as_f64().unwrap_or(f64::NAN))
                    .collect();
                out.set_item(name, numpy::PyArray1::from_vec(py, floats))?;
                continue;
            }
            Some(t) => kwargs.set_item("dtype", t)?,
            None => kwargs.set_item("dtype", "object")?,
        }
        out.set_item(name, np.call_method("asarray", (list,), Some(&kwargs))?)?;
    }
    Ok(out)
}

/// The records of `rows` as JSON values.
fn records(rows: &[impl serde::Serialize]) -> PyResult<Vec<Value>> {
    rows.iter().map(json_value).collect()
}

/// A convergence study's result: what study.json holds, its table and its analysis.
#[pyclass(name = "ConvergeStudy", module = "drape", frozen)]
pub struct PyConvergeStudy {
    study: ConvergeStudy,
}

#[pymethods]
impl PyConvergeStudy {
    /// Reads study.json's text (as `drape converge` writes it, a shard's or a whole study's).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<PyConvergeStudy> {
        let study = ConvergeStudy::from_json(text)
            .map_err(|e| error(Kind::Input, format!("not a drape converge study: {e}")))?;
        Ok(PyConvergeStudy { study })
    }

    /// The table, one row per point, variant by variant, coarse to fine: a dict of equal-length numpy
    /// arrays named as study.csv's columns (`variant`, `level`, `cells_x`, `cells_y`, `dofs`, `h` (m),
    /// `dt` (s), `error` (probe's unit), `order`, `wall_time_s`, `runs`, `concurrent`,
    /// `newton_iterations`, `value_0`, ...). Missing entries (`h` of an OBJ mesh, the finest run's
    /// error) are NaN. `pandas.DataFrame(study.rows)` takes it as it is. Empty for a shard.
    #[getter]
    fn rows<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        columns(py, &records(&self.study.rows())?, ROW_COLUMNS)
    }

    /// The study's header (scene, probe, reference, what is refined, levels, variants).
    #[getter]
    fn header<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &json_value(&self.study.header)?)
    }

    /// The measured points, as study.json's `points`: a list of dicts.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &json_value(&self.study.points)?)
    }

    /// The analysis, as study.json's `analysis`: per variant its reference kind and value, the
    /// Richardson order and each point's error and order; `None` for a shard.
    #[getter]
    fn analysis<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &json_value(&self.study.analysis)?)
    }

    /// Per variant, the value errors are measured against (a list: 1 or 3 components).
    #[getter]
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for a in self.study.analysis.iter().flatten() {
            d.set_item(&a.variant, a.reference.clone())?;
        }
        Ok(d)
    }

    /// Per variant, the observed order of each level against the previous one (a float64 array, one
    /// entry per level; NaN where there is none: the coarsest level).
    #[getter]
    fn orders<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for a in self.study.analysis.iter().flatten() {
            let o: Vec<f64> = a.rows.iter().map(|r| r.order.unwrap_or(f64::NAN)).collect();
            d.set_item(&a.variant, numpy::PyArray1::from_vec(py, o))?;
        }
        Ok(d)
    }

    /// Per variant, the order fitted by Richardson extrapolation (`None` when it was not possible).
    #[getter]
    fn richardson_order<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for a in self.study.analysis.iter().flatten() {
            d.set_item(&a.variant, a.richardson_order)?;
        }
        Ok(d)
    }

    /// `"K/N"` for one shard of a study, else `None`.
    #[getter]
    fn shard(&self) -> Option<String> {
        self.study.shard.clone()
    }

    /// The table `drape converge` prints.
    fn table(&self) -> String {
        self.study.table()
    }

    /// study.csv's text.
    fn csv(&self) -> String {
        self.study.csv()
    }

    /// study.json's text, exactly as `drape converge` writes it.
    fn to_json(&self) -> PyResult<String> {
        self.study.to_json().or_raise(Kind::Input)
    }

    fn __repr__(&self) -> String {
        format!(
            "drape.ConvergeStudy(scene={:?}, points={}{})",
            self.study.header.scene,
            self.study.points.len(),
            self.study
                .shard
                .as_ref()
                .map_or_else(String::new, |s| format!(", shard={s:?}"))
        )
    }
}

/// A stability study's result: what stability.json holds, as tables.
#[pyclass(name = "StabilityStudy", module = "drape", frozen)]
pub struct PyStabilityStudy {
    study: StabilityStudy,
}

#[pymethods]
impl PyStabilityStudy {
    /// Reads stability.json's text.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<PyStabilityStudy> {
        let study = StabilityStudy::from_json(text)
            .map_err(|e| error(Kind::Input, format!("not a drape stability study: {e}")))?;
        Ok(PyStabilityStudy { study })
    }

    /// One row per cell (stiffness x integrator x dt), as stability.csv's columns: a dict of
    /// equal-length numpy arrays (`stiffness` (Pa or N/m), `dt` (s), `integrator`, `status`
    /// (`stable`/`unstable`/`failed`), `steps`, energies (J), ..., `reason`). A non-finite energy drift
    /// (a blow-up) is NaN, as in stability.json's `null`.
    #[getter]
    fn cells<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        columns(py, &records(&self.study.cells)?, CELL_COLUMNS)
    }

    /// One row per explicit integrator and stiffness: `omega_max` (rad/s), the estimates of the
    /// critical time step (s) and, with `bisect=True`, the measured bracket and its ratio to the
    /// estimate. Missing entries are NaN.
    #[getter]
    fn critical<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        columns(py, &records(&self.study.critical)?, CRITICAL_COLUMNS)
    }

    /// What was swept and how (stability.json's `parameters`).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &json_value(&self.study.parameters)?)
    }

    /// The scene's name.
    #[getter]
    fn scene(&self) -> &str {
        &self.study.scene
    }

    /// The table `drape stability` prints.
    fn table(&self) -> String {
        self.study.table()
    }

    /// stability.csv's text.
    fn cells_csv(&self) -> String {
        self.study.cells_csv()
    }

    /// critical.csv's text.
    fn critical_csv(&self) -> String {
        self.study.critical_csv()
    }

    /// stability.json's text, exactly as `drape stability` writes it.
    fn to_json(&self) -> PyResult<String> {
        self.study.to_json().or_raise(Kind::Input)
    }

    fn __repr__(&self) -> String {
        format!(
            "drape.StabilityStudy(scene={:?}, cells={}, critical={})",
            self.study.scene,
            self.study.cells.len(),
            self.study.critical.len()
        )
    }
}

/// Runs a convergence study (`drape converge`; docs/converge.md): the scene at each refinement level
/// (`refine`: cells along x) and/or time step (`dt`, s), its probe measured at the end of each run,
/// errors against `reference` (`"finest"`, `"analytic"` or a reference VTU path) and observed orders.
/// `probe` overrides the scene's `[reference] probe`; `jobs` runs points in parallel; `shard="K/N"` runs
/// one shard; each point is repeated until `time_budget` seconds or `max_runs` runs (its wall time is
/// the median). Raises `drape.InputError` for a bad option (the CLI's message), `drape.SceneError` for a
/// bad scene file, `drape.SolveError` when a point fails, `KeyboardInterrupt` on Ctrl-C.
#[pyfunction]
#[pyo3(signature = (scene, refine = None, dt = None, probe = None, reference = "finest",
    jobs = 1, shard = None, time_budget = 1.0, max_runs = 5))]
#[allow(clippy::too_many_arguments)]
pub fn converge(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    refine: Option<Vec<i128>>,
    dt: Option<Vec<f64>>,
    probe: Option<String>,
    reference: &str,
    jobs: i128,
    shard: Option<String>,
    time_budget: f64,
    max_runs: i128,
) -> PyResult<PyConvergeStudy> {
    let refine = refine.map(|r| arrays::counts(r, "refine")).transpose()?;
    let jobs: usize = arrays::count(jobs, "jobs")?;
    let max_runs: usize = arrays::count(max_runs, "max_runs")?;
    if jobs == 0 {
        return Err(error(
            Kind::Input,
            "--jobs 0 runs nothing: give --jobs 1 or more",
        ));
    }
    if !(time_budget.is_finite() && time_budget >= 0.0) {
        return Err(error(
            Kind::Input,
            format!("time_budget = {time_budget}: give a finite number of seconds >= 0"),
        ));
    }
    if max_runs == 0 {
        return Err(error(
            Kind::Input,
            "max_runs = 0: every point runs at least once; give max_runs >= 1",
        ));
    }
    let shard = shard
        .as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(raise)?;
    let source = scene_source(scene)?;
    let spec = ConvergeSpec {
        refine: refine.unwrap_or_default(),
        dt: dt.unwrap_or_default(),
        probe: probe
            .as_deref()
            .map(Probe::parse)
            .transpose()
            .map_err(raise)?,
        reference: ReferenceChoice::parse(reference),
        jobs,
        shard,
        time_budget,
        max_runs,
    };
    // Validated (every point's scene built) before the worker starts, as the CLI does.
    let plan = py.detach(|| cv::plan(&spec, &source, &())).map_err(raise)?;
    let study = run_interruptible(py, |p| plan.run(p))?;
    Ok(PyConvergeStudy { study })
}

/// Runs a stability study (`drape stability`; docs/stability.md): every stiffness (`young`, Pa, or
/// `spring_k`, N/m; default 1e2..1e8 of the scene's axis) x time step (`dt`, s; default 1e-5..1e-1) x
/// integrator (names as the CLI's `--integrators`) cell for `steps` steps from a seeded perturbation of
/// amplitude `perturbation` (fraction of the mean rest edge), classified stable / unstable / failed;
/// with `bisect=True` each explicit integrator's critical time step is measured. Raises
/// `drape.InputError` with the CLI's message for a bad option, `KeyboardInterrupt` on Ctrl-C.
#[pyfunction]
#[pyo3(signature = (scene, young = None, spring_k = None, dt = None, integrators = None, steps = 200,
    perturbation = 1e-3, bisect = false))]
#[allow(clippy::too_many_arguments)]
pub fn stability(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    young: Option<Vec<f64>>,
    spring_k: Option<Vec<f64>>,
    dt: Option<Vec<f64>>,
    integrators: Option<Vec<String>>,
    steps: i128,
    perturbation: f64,
    bisect: bool,
) -> PyResult<PyStabilityStudy> {
    let steps: usize = arrays::count(steps, "steps")?;
    let sweep = match (young, spring_k) {
        (Some(_), Some(_)) => {
            return Err(error(
                Kind::Input,
                "give young= or spring_k=, not both: a study sweeps one stiffness axis",
            ));
        }
        (Some(v), None) => Some(Sweep::Young(v)),
        (None, Some(v)) => Some(Sweep::SpringK(v)),
        (None, None) => None,
    };
    let integrators = integrators
        .map(|names| {
            names
                .iter()
                .map(|n| {
                    Scheme::parse(n.trim()).ok_or_else(|| {
                        error(
                            Kind::Input,
                            format!(
                                "--integrators: unknown integrator `{n}`; allowed: forward-euler, \
                                 symplectic-euler, backward-euler, baraff-witkin, bdf2, baseline"
                            ),
                        )
                    })
                })
                .collect::<PyResult<Vec<Scheme>>>()
        })
        .transpose()?;
    let source = scene_source(scene)?;
    let spec = StabilitySpec {
        sweep,
        dt,
        integrators,
        steps,
        perturbation,
        bisect,
    };
    let study = run_interruptible(py, |p| st::run(&spec, &source, p))?;
    Ok(PyStabilityStudy { study })
}

#[cfg(test)]
mod tests {
    use super::*;
    use drape_study::stability::{Critical, Status};

    /// Every field of the rows drape-study returns has its place in the bindings' column order, and
    /// the order names no field the rows lack: a field added to `StudyRow`, `Cell` or `Critical`
    /// fails here until the column list says where it goes.
    #[test]
    fn the_column_lists_name_exactly_the_rows_fields() {
        let row = cv::StudyRow {
            variant: "mesh".into(),
            level: 0,
            cells_x: Some(2),
            cells_y: Some(1),
            dofs: 18,
            h: Some(0.5),
            dt: None,
            error: Some(1e-3),
            order: None,
            wall_time_s: 0.1,
            runs: 1,
            concurrent: false,
            newton_iterations: 3,
            value: vec![1.0],
        };
        let cell = st::Cell {
            stiffness: 1e3,
            dt: 1e-3,
            integrator: Scheme::SymplecticEuler,
            status: Status::Stable,
            reason: String::new(),
            steps: 10,
            energy_scale: 1.0,
            energy_drift: 0.0,
            max_step_gain: 1.0,
            max_step_gain_rel: 1.0,
            max_strain: 0.0,
            newton_mean: 0.0,
            newton_max: 0,
            nonconverged_steps: 0,
            max_residual: 0.0,
            wall_time: 0.0,
        };
        let critical = Critical {
            stiffness: 1e3,
            integrator: Scheme::SymplecticEuler,
            omega_max: 1.0,
            symplectic_estimate: 2.0,
            estimate: Some(2.0),
            estimate_kind: "2 / omega_max".into(),
            drag_estimate: None,
            horizon_estimate: None,
            baseline_bound: None,
            measured_stable: None,
            measured_unstable: None,
            ratio: None,
            horizon_ratio: None,
            bisection_runs: 0,
        };
        let keys = |v: Value| {
            let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
            k.sort();
            k
        };
        let sorted = |c: &[&str]| {
            let mut k: Vec<String> = c.iter().map(|s| s.to_string()).collect();
            k.sort();
            k
        };
        assert_eq!(
            keys(serde_json::to_value(&row).unwrap()),
            sorted(ROW_COLUMNS)
        );
        assert_eq!(
            keys(serde_json::to_value(&cell).unwrap()),
            sorted(CELL_COLUMNS)
        );
        assert_eq!(
            keys(serde_json::to_value(&critical).unwrap()),
            sorted(CRITICAL_COLUMNS)
        );
    }

    /// A column's dtype is decided by all of its entries: one float or missing entry makes an integer
    /// column float64 (NaN for the missing one), mixed kinds fall back to object.
    #[test]
    fn column_dtypes_follow_all_entries() {
        let (i, f, n, s, b) = (
            Value::from(3u64),
            Value::from(0.5),
            Value::Null,
            Value::from("x"),
            Value::from(true),
        );
        assert_eq!(dtype(&[&i, &i]), Some("int64"));
        assert_eq!(dtype(&[&i, &f]), Some("float64"));
        assert_eq!(dtype(&[&i, &n]), Some("float64"));
        assert_eq!(dtype(&[&b, &b]), Some("bool"));
        assert_eq!(dtype(&[&s, &s]), Some("str"));
        assert_eq!(dtype(&[&s, &i]), None);
    }

    /// A Progress reports cancelled exactly when its flag is raised.
    #[test]
    fn the_interrupt_progress_cancels_when_flagged() {
        let p = Interrupt {
            flag: AtomicBool::new(false),
        };
        assert!(!p.cancelled());
        p.flag.store(true, Ordering::Relaxed);
        assert!(p.cancelled());
    }
}
