//! `drape.Model`: a scene's potential (the sum of its `[[energy]]` terms), evaluated from numpy.
//!
//! A model owns a built drape-scene [`Scene`], so that its terms are exactly what drape-scene builds from
//! the same keys (one source of truth: `drape.Model(mesh, energies=[...])` writes the mesh to an OBJ
//! file drape reads back bit for bit and the energies to `[[energy]]` tables, and goes through
//! [`Scene::from_str`]). Loads (gravity, drag, wind, point forces) and masses are not part of it.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use drape_forces::{ElementBlocks, HessianPattern, Projection, SparseHessian};
use drape_scene::Scene;
use nalgebra::Vector3;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList, PyTuple, PyType};

use crate::arrays;
use crate::errors::{Kind, OrRaise, error};
use crate::hessian::{FullCsc, Indices};
use crate::mesh::PyTriMesh;

/// One term's own Hessian storage (built on the first per-term Hessian).
struct TermHessian {
    hessian: SparseHessian,
    blocks: ElementBlocks,
    full: FullCsc,
}

/// The potential energy of a mesh: the sum of the energy terms of a scene (or of the `energies` given),
/// each differentiated as the scene's `forces` says. See docs/python.md.
#[pyclass(name = "Model", module = "drape")]
pub struct PyModel {
    scene: Scene,
    vertices: usize,
    nodes: usize,
    full: Option<FullCsc>,
    term_hessians: Vec<Option<TermHessian>>,
    /// Seconds the last `gradient`/`hessian`/`hessian_values` call spent in drape's own evaluation (the
    /// Rust a Rust caller makes: the evaluation and, for a Hessian, the gather to the full matrix), as
    /// f64 bits: the benchmark subtracts it from the call's time seen from Python to get the boundary's
    /// cost on that very call.
    core: AtomicU64,
    /// How `hessian` builds its scipy matrix, per structure: the whole model's at 0, term `k`'s at
    /// `k + 1`.
    templates: Vec<Template>,
}

/// How `hessian` builds `scipy.sparse.csc_matrix` objects of one structure. scipy's constructor costs
/// 20-35 us per call in Python-level checks of arrays drape made and checked itself (the whole 8^2
/// budget); a matrix is its `__dict__` (`_shape`, `maxprint`, `data`, `indices`, `indptr`), so after
/// one matrix built by the constructor, later ones are made with that attribute set and fresh arrays,
/// which scipy cannot tell apart (validation/tests/test_python_model.py checks it). If a scipy version
/// stores anything else on a new matrix, the constructor is used on every call.
#[derive(Default)]
enum Template {
    /// No matrix of this structure built yet.
    #[default]
    Unknown,
    /// The attributes other than the three arrays, as the constructor set them.
    Attributes(Py<PyDict>),
    /// This scipy stores more than drape knows of: always call the constructor.
    Constructor,
}

/// The attributes scipy's constructor sets on a new `csc_matrix` (scipy 1.11 to 1.17): the arrays and
/// the two the template keeps.
const ARRAYS: [&str; 3] = ["data", "indices", "indptr"];
const KEPT: [&str; 2] = ["_shape", "maxprint"];

/// The unknowns a call was given, as drape's nodes: the vertices, then (for a midedge shell) one node
/// per director whose first slot is the angle.
enum Nodes<'a> {
    /// Borrowed from the caller's array (no copy).
    Borrowed(&'a [Vector3<f64>]),
    Owned(Vec<Vector3<f64>>),
}

impl Nodes<'_> {
    fn get(&self) -> &[Vector3<f64>] {
        match self {
            Nodes::Borrowed(x) => x,
            Nodes::Owned(x) => x,
        }
    }
}

pub fn parse_projection(s: &str) -> PyResult<Projection> {
    Ok(match s {
        "none" => Projection::None,
        "clamp" => Projection::Clamp,
        "abs" => Projection::Abs,
        "out-of-plane" => Projection::OutOfPlane,
        _ => {
            return Err(error(
                Kind::Input,
                format!(
                    "projection = {s:?}: give \"none\", \"clamp\", \"abs\" or \"out-of-plane\" (as a \
                     scene's [solve] projection)"
                ),
            ));
        }
    })
}

impl PyModel {
    pub fn from_scene(scene: Scene) -> PyModel {
        let vertices = scene.model().num_vertices();
        let nodes = scene.model().num_nodes();
        let terms = scene.model().potential().terms().len();
        PyModel {
            scene,
            vertices,
            nodes,
            full: None,
            term_hessians: (0..terms).map(|_| None).collect(),
            core: AtomicU64::new(0),
            templates: (0..=terms).map(|_| Template::Unknown).collect(),
        }
    }

    fn directors(&self) -> usize {
        self.nodes - self.vertices
    }

    /// The number of unknowns of the Python vectors: `3n + e`.
    fn dim(&self) -> usize {
        3 * self.vertices + self.directors()
    }

    /// Reads `x` (and `directors`) and calls `f` with drape's node array, without copying `x` when the
    /// model has no directors and `x` is C-contiguous float64.
    fn with_nodes<R>(
        &self,
        x: &Bound<'_, PyAny>,
        directors: Option<&Bound<'_, PyAny>>,
        f: impl FnOnce(&[Vector3<f64>]) -> PyResult<R>,
    ) -> PyResult<R> {
        let view = arrays::positions(x, "x", self.vertices)?;
        let xs = arrays::as_vectors(view.as_slice()?);
        let e = self.directors();
        let nodes = match (e, directors) {
            (0, None) => Nodes::Borrowed(xs),
            (0, Some(_)) => {
                return Err(error(
                    Kind::Input,
                    "directors: this model has no director unknowns (no midedge-bending term): drop \
                     the argument",
                ));
            }
            (_, d) => {
                let mut all = Vec::with_capacity(self.nodes);
                all.extend_from_slice(xs);
                match d {
                    None => all.resize(self.nodes, Vector3::zeros()),
                    Some(d) => {
                        let dv =
                            arrays::scalars(d, "directors", e, "edges (director angles, rad)")?;
                        all.extend(dv.as_slice()?.iter().map(|&a| Vector3::new(a, 0.0, 0.0)));
                    }
                }
                Nodes::Owned(all)
            }
        };
        f(nodes.get())
    }

    /// The index of a term from an int or a name.
    /// Records the seconds since `start` as the last call's own evaluation time.
    fn record_core(&self, start: Instant) {
        self.core
            .store(start.elapsed().as_secs_f64().to_bits(), Ordering::Relaxed);
    }

    fn term_index(&self, term: &Bound<'_, PyAny>) -> PyResult<usize> {
        let terms = self.scene.model().potential().terms();
        if let Ok(k) = term.extract::<i64>() {
            let n = terms.len() as i64;
            if k < 0 || k >= n {
                return Err(error(
                    Kind::Input,
                    format!("term = {k}: this model has {n} terms, give 0..{n} (see model.terms)"),
                ));
            }
            return Ok(k as usize);
        }
        let name: String = term.extract().map_err(|_| {
            error(
                Kind::Input,
                "term: give a term's index or name (see model.terms)",
            )
        })?;
        // a term's own name (model.terms), or the scene's kind for it: `neo-hookean` for `neo_hookean`,
        // `quadratic-bending` for `quadratic`
        let kind = |s: &str| s.replace('-', "_").trim_end_matches("_bending").to_string();
        let mut found: Vec<usize> = (0..terms.len())
            .filter(|&k| terms[k].name() == name)
            .collect();
        if found.is_empty() {
            found = (0..terms.len())
                .filter(|&k| kind(terms[k].name()) == kind(&name))
                .collect();
        }
        match found.as_slice() {
            [k] => Ok(*k),
            [] => Err(error(
                Kind::Input,
                format!(
                    "term = {name:?}: no such term; this model has {}",
                    terms
                        .iter()
                        .map(|t| t.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )),
            _ => Err(error(
                Kind::Input,
                format!(
                    "term = {name:?}: {} terms have that name; give the index ({found:?})",
                    found.len()
                ),
            )),
        }
    }

    /// drape's gradient (`3 nodes` entries) as the Python unknowns: `(3n,)`, or `((3n,), (e,))` with
    /// directors.
    fn split_gradient<'py>(&self, py: Python<'py>, g: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
        let n3 = 3 * self.vertices;
        if self.directors() == 0 {
            return Ok(PyArray1::from_vec(py, g).into_any());
        }
        let d: Vec<f64> = g[n3..].iter().step_by(3).copied().collect();
        let x = PyArray1::from_slice(py, &g[..n3]);
        Ok(PyTuple::new(py, [x.into_any(), PyArray1::from_vec(py, d).into_any()])?.into_any())
    }

    /// The full-matrix structure of the whole model, built on first use.
    fn total_structure(&mut self) -> &FullCsc {
        let vertices = self.vertices;
        let potential = self.scene.model().potential();
        self.full
            .get_or_insert_with(|| FullCsc::new(potential.pattern_arc(), vertices))
    }

    /// Term `k`'s own Hessian storage, built on first use.
    fn term_storage(&mut self, k: usize) -> PyResult<&mut TermHessian> {
        if self.term_hessians[k].is_none() {
            let term = self.scene.model().potential().terms()[k].as_ref();
            let (pattern, mut blocks) =
                HessianPattern::build(self.nodes, &[term]).or_raise(Kind::Eval)?;
            let pattern = std::sync::Arc::new(pattern);
            let full = FullCsc::new(&pattern, self.vertices);
            self.term_hessians[k] = Some(TermHessian {
                hessian: SparseHessian::zeros(pattern),
                blocks: blocks.pop().expect("one term, one block list"),
                full,
            });
        }
        Ok(self.term_hessians[k].as_mut().expect("built above"))
    }

    /// Evaluates the Hessian (of the model or of one term) at `x` and hands its structure and upper
    /// values to `out`.
    fn with_hessian<'py, R>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        directors: Option<&Bound<'py, PyAny>>,
        term: Option<&Bound<'py, PyAny>>,
        projection: &str,
        out: impl FnOnce(Python<'py>, &FullCsc, &[f64], &AtomicU64, &mut Template) -> PyResult<R>,
    ) -> PyResult<R> {
        let projection = parse_projection(projection)?;
        let k = term.map(|t| self.term_index(t)).transpose()?;
        let view = arrays::positions(x, "x", self.vertices)?;
        let xs = arrays::as_vectors(view.as_slice()?);
        let owned;
        let nodes: &[Vector3<f64>] = if self.directors() == 0 {
            if directors.is_some() {
                return Err(error(
                    Kind::Input,
                    "directors: this model has no director unknowns (no midedge-bending term): drop \
                     the argument",
                ));
            }
            xs
        } else {
            owned = self.with_nodes(x, directors, |n| Ok(n.to_vec()))?;
            &owned
        };
        match k {
            None => {
                self.total_structure();
                let full = self.full.as_ref().expect("built above");
                let potential = self.scene.model_mut().potential_mut();
                let start = Instant::now();
                let eval = py.detach(|| potential.gradient_hessian(nodes, projection));
                self.core
                    .store(start.elapsed().as_secs_f64().to_bits(), Ordering::Relaxed);
                let values = eval.or_raise(Kind::Eval)?;
                out(
                    py,
                    full,
                    values.hessian.values(),
                    &self.core,
                    &mut self.templates[0],
                )
            }
            Some(k) => {
                let mut g = vec![0.0; 3 * self.nodes];
                self.term_storage(k)?;
                let term = self.scene.model().potential().terms()[k].as_ref();
                let th = self.term_hessians[k].as_mut().expect("built above");
                let TermHessian {
                    hessian, blocks, ..
                } = th;
                let start = Instant::now();
                hessian.fill_zero();
                let done = py.detach(|| {
                    let sink = hessian
                        .sink(term.name(), blocks)
                        .expect("offsets built on this pattern");
                    term.add_hessian(nodes, &mut g, sink, projection)
                });
                self.core
                    .store(start.elapsed().as_secs_f64().to_bits(), Ordering::Relaxed);
                done.or_raise(Kind::Eval)?;
                out(
                    py,
                    &th.full,
                    th.hessian.values(),
                    &self.core,
                    &mut self.templates[k + 1],
                )
            }
        }
    }

    /// The structure as numpy arrays `(indices, indptr)` (copies of the cached ones).
    fn structure<'py>(py: Python<'py>, full: &FullCsc) -> (Bound<'py, PyAny>, Bound<'py, PyAny>) {
        match &full.structure {
            Indices::I32 { indptr, indices } => (
                PyArray1::from_slice(py, indices).into_any(),
                PyArray1::from_slice(py, indptr).into_any(),
            ),
            Indices::I64 { indptr, indices } => (
                PyArray1::from_slice(py, indices).into_any(),
                PyArray1::from_slice(py, indptr).into_any(),
            ),
        }
    }

    /// The full matrix's values from the upper ones, as a new array.
    /// The gather's time is added to `core`.
    fn values<'py>(
        py: Python<'py>,
        full: &FullCsc,
        upper: &[f64],
        core: &AtomicU64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let data = PyArray1::<f64>::zeros(py, full.src.len(), false);
        {
            let mut w = data.try_readwrite()?;
            let out = w.as_slice_mut()?;
            let start = Instant::now();
            py.detach(|| full.gather(upper, out));
            add_seconds(core, start);
        }
        Ok(data)
    }

    /// A `scipy.sparse.csc_matrix` from a structure and the upper values (see [`Template`]).
    fn csc<'py>(
        py: Python<'py>,
        full: &FullCsc,
        upper: &[f64],
        core: &AtomicU64,
        template: &mut Template,
    ) -> PyResult<Bound<'py, PyAny>> {
        let data = Self::values(py, full, upper, core)?;
        let (indices, indptr) = Self::structure(py, full);
        // the class looked up once per process (an import per call cost about 10 us at 8^2)
        static CSC: PyOnceLock<Py<PyType>> = PyOnceLock::new();
        let csc = CSC.import(py, "scipy.sparse", "csc_matrix")?;
        if let Template::Attributes(kept) = template {
            let matrix = csc.call_method1(intern!(py, "__new__"), (csc,))?;
            let attributes = matrix
                .getattr(intern!(py, "__dict__"))?
                .cast_into::<PyDict>()?;
            attributes.update(kept.bind(py).as_mapping())?;
            for (name, array) in ARRAYS.iter().zip([data.into_any(), indices, indptr]) {
                attributes.set_item(name, array)?;
            }
            return Ok(matrix);
        }
        let kwargs = PyDict::new(py);
        kwargs.set_item(intern!(py, "shape"), (full.dim, full.dim))?;
        let matrix = csc.call(((data, indices, indptr),), Some(&kwargs))?;
        if matches!(template, Template::Unknown) {
            *template = Self::template(&matrix).unwrap_or(Template::Constructor);
        }
        Ok(matrix)
    }

    /// The template of a matrix the constructor just built, if its attributes are exactly those drape
    /// knows of.
    fn template(matrix: &Bound<'_, PyAny>) -> Option<Template> {
        let attributes = matrix
            .getattr("__dict__")
            .ok()?
            .cast_into::<PyDict>()
            .ok()?;
        let mut names: Vec<String> = attributes
            .keys()
            .iter()
            .map(|k| k.extract::<String>())
            .collect::<PyResult<_>>()
            .ok()?;
        names.sort();
        let mut known: Vec<&str> = ARRAYS.iter().chain(KEPT.iter()).copied().collect();
        known.sort();
        if names != known {
            return None;
        }
        let kept = PyDict::new(matrix.py());
        for name in KEPT {
            kept.set_item(name, attributes.get_item(name).ok()??).ok()?;
        }
        Some(Template::Attributes(kept.unbind()))
    }
}

/// Adds the seconds since `start` to the f64 held as bits in `slot`.
fn add_seconds(slot: &AtomicU64, start: Instant) {
    let t = f64::from_bits(slot.load(Ordering::Relaxed)) + start.elapsed().as_secs_f64();
    slot.store(t.to_bits(), Ordering::Relaxed);
}

static MODEL_DIRS: AtomicU64 = AtomicU64::new(0);

/// A fresh empty folder under the system's temporary folder.
fn temp_dir() -> PyResult<std::path::PathBuf> {
    let base = std::env::temp_dir();
    for _ in 0..100 {
        let k = MODEL_DIRS.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let dir = base.join(format!("drape-model-{}-{k}-{nanos}", std::process::id()));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(error(
                    Kind::File,
                    format!(
                        "cannot create a temporary folder in {}: {e}; set TMPDIR to a writable folder",
                        base.display()
                    ),
                ));
            }
        }
    }
    Err(error(
        Kind::File,
        format!("cannot create a temporary folder in {}", base.display()),
    ))
}

/// A Python value as a TOML value (for an `[[energy]]` entry), naming `key` on failure.
fn toml_value(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if let Ok(b) = v.cast::<pyo3::types::PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if let Ok(s) = v.extract::<String>() {
        return Ok(toml::Value::String(s));
    }
    if v.is_instance_of::<pyo3::types::PyInt>() {
        if let Ok(i) = v.extract::<i64>() {
            return Ok(toml::Value::Integer(i));
        }
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, val) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| error(Kind::Input, format!("{key}: table keys must be strings")))?;
            let sub = format!("{key}.{k}");
            t.insert(k, toml_value(&val, &sub)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() || v.hasattr("__array__")? {
        if let Ok(items) = v.try_iter() {
            let mut a = Vec::new();
            for (i, item) in items.enumerate() {
                a.push(toml_value(&item?, &format!("{key}[{i}]"))?);
            }
            return Ok(toml::Value::Array(a));
        }
    }
    // numpy scalars: by their dtype, so that a complex number is refused rather than cast
    let kind: Option<String> = if v.hasattr("dtype")? {
        Some(v.getattr("dtype")?.getattr("kind")?.extract()?)
    } else {
        None
    };
    match kind.as_deref() {
        Some("i" | "u") => {
            if let Ok(i) = v.extract::<i64>() {
                return Ok(toml::Value::Integer(i));
            }
        }
        Some("b") => return Ok(toml::Value::Boolean(v.is_truthy()?)),
        Some("f") | None => {
            if let Ok(f) = v.extract::<f64>() {
                return Ok(toml::Value::Float(f));
            }
        }
        Some(_) => {}
    }
    Err(error(
        Kind::Input,
        format!(
            "{key}: a {} cannot be a scene value: give a number, a string, a bool, a list or a dict",
            v.get_type().name()?
        ),
    ))
}

/// The scene text of a bare model: `mesh.obj` (written by the caller), the energies, no loads.
fn model_scene_text(energies: &Bound<'_, PyAny>, forces: &str) -> PyResult<String> {
    if energies.cast::<PyDict>().is_ok() || energies.cast::<pyo3::types::PyString>().is_ok() {
        // iterable, but as keys or characters: say what to give rather than "energies[0]: a str"
        return Err(error(
            Kind::Input,
            format!(
                "energies: a {}; give a list of dicts, one per [[energy]] entry (one term: energies=[{{...}}])",
                energies.get_type().name()?
            ),
        ));
    }
    let mut list = Vec::new();
    for (i, item) in energies
        .try_iter()
        .map_err(|_| {
            error(
                Kind::Input,
                "energies: give a list of dicts, one per [[energy]] entry",
            )
        })?
        .enumerate()
    {
        let item = item?;
        if item.cast::<PyDict>().is_err() {
            return Err(error(
                Kind::Input,
                format!(
                    "energies[{i}]: a {}; give a dict with `kind` and the keys of that kind, as a \
                     scene file's [[energy]] (docs/scene-format.md)",
                    item.get_type().name()?
                ),
            ));
        }
        list.push(toml_value(&item, &format!("energies[{i}]"))?);
    }
    let mut root = toml::Table::new();
    root.insert("forces".into(), toml::Value::String(forces.into()));
    let mut mesh = toml::Table::new();
    mesh.insert("obj".into(), toml::Value::String("mesh.obj".into()));
    root.insert("mesh".into(), toml::Value::Table(mesh));
    let mut mass = toml::Table::new();
    mass.insert("per_vertex".into(), toml::Value::Float(1.0));
    root.insert("mass".into(), toml::Value::Table(mass));
    root.insert("energy".into(), toml::Value::Array(list));
    let mut solve = toml::Table::new();
    solve.insert("kind".into(), toml::Value::String("static".into()));
    root.insert("solve".into(), toml::Value::Table(solve));
    toml::to_string(&root).map_err(|e| error(Kind::Input, format!("energies: {e}")))
}

#[pymethods]
impl PyModel {
    /// The sum of `energies` (a list of dicts with the keys of a scene file's `[[energy]]` entries) on
    /// `mesh`, differentiated by `forces` (`"ad"` or `"one-ring-fd"`).
    #[new]
    #[pyo3(signature = (mesh, energies, forces = "ad"))]
    fn new(mesh: &PyTriMesh, energies: &Bound<'_, PyAny>, forces: &str) -> PyResult<PyModel> {
        let text = model_scene_text(energies, forces)?;
        let dir = temp_dir()?;
        let built = (|| {
            drape_mesh::io::write_obj(dir.join("mesh.obj"), &mesh.mesh, mesh.mesh.positions())
                .or_raise(Kind::File)?;
            Scene::from_str(&text, "drape.Model", &dir).map_err(|e| {
                // the text is generated: its line numbers mean nothing to the caller, the key does;
                // nor does the temporary OBJ's path, which is the caller's mesh
                let obj = dir.join("mesh.obj").display().to_string();
                let message = e.kind.to_string().replace(&obj, "the mesh");
                error(Kind::Scene, format!("drape.Model energies: {message}"))
            })
        })();
        let _ = std::fs::remove_dir_all(&dir);
        let scene = built?;
        if scene.mesh().positions() != mesh.mesh.positions() {
            return Err(error(
                Kind::Mesh,
                "drape.Model: the mesh did not survive its OBJ round trip bit for bit (please report)",
            ));
        }
        Ok(PyModel::from_scene(scene))
    }

    /// The terms, in evaluation order: a list of dicts `{index, name, method, elements}`.
    #[getter]
    fn terms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for (k, t) in self.scene.model().potential().terms().iter().enumerate() {
            let d = PyDict::new(py);
            d.set_item("index", k)?;
            d.set_item("name", t.name())?;
            d.set_item("method", t.method().as_str())?;
            d.set_item("elements", t.num_elements())?;
            list.append(d)?;
        }
        Ok(list)
    }

    #[getter]
    fn num_vertices(&self) -> usize {
        self.vertices
    }

    /// The number of director unknowns (one per edge with a midedge-bending term, else 0).
    #[getter]
    fn num_directors(&self) -> usize {
        self.directors()
    }

    /// The number of unknowns of gradients and Hessians: `3 n + num_directors`.
    #[getter]
    fn num_dofs(&self) -> usize {
        self.dim()
    }

    /// The rest mesh.
    #[getter]
    fn mesh(&self) -> PyTriMesh {
        PyTriMesh::wrap(self.scene.mesh().clone())
    }

    /// The energy (J) at positions `x` (`(n, 3)` or `(3n,)`) and, for a midedge shell, the director
    /// angles (`(e,)`, rad, default 0); of one term if `term` (index or name) is given.
    #[pyo3(signature = (x, directors = None, term = None))]
    fn energy(
        &self,
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        directors: Option<&Bound<'_, PyAny>>,
        term: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<f64> {
        let k = term.map(|t| self.term_index(t)).transpose()?;
        let potential = self.scene.model().potential();
        self.with_nodes(x, directors, |nodes| {
            py.detach(|| match k {
                None => potential.value(nodes),
                Some(k) => potential.terms()[k].value(nodes),
            })
            .or_raise(Kind::Eval)
        })
    }

    /// The gradient (N, minus the force): `(3n,)`, vertex `v` at `3v..3v+3`; with directors a tuple
    /// `(g_x (3n,), g_directors (e,))` (N m per rad). Of one term if `term` is given.
    #[pyo3(signature = (x, directors = None, term = None))]
    fn gradient<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        directors: Option<&Bound<'py, PyAny>>,
        term: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let k = term.map(|t| self.term_index(t)).transpose()?;
        let potential = self.scene.model().potential();
        let n3 = 3 * self.nodes;
        if self.directors() == 0 {
            // written straight into the numpy array's buffer
            let out = PyArray1::<f64>::zeros(py, n3, false);
            {
                let mut w = out.try_readwrite()?;
                let g = w.as_slice_mut()?;
                self.with_nodes(x, directors, |nodes| {
                    let start = Instant::now();
                    let done = py.detach(|| match k {
                        None => potential.add_gradient(nodes, g),
                        Some(k) => potential.terms()[k].add_gradient(nodes, g),
                    });
                    self.record_core(start);
                    done.or_raise(Kind::Eval)
                })?;
            }
            return Ok(out.into_any());
        }
        let g = self.with_nodes(x, directors, |nodes| {
            let mut g = vec![0.0; n3];
            let start = Instant::now();
            let done = py.detach(|| match k {
                None => potential.add_gradient(nodes, &mut g),
                Some(k) => potential.terms()[k].add_gradient(nodes, &mut g),
            });
            self.record_core(start);
            done.or_raise(Kind::Eval)?;
            Ok(g)
        })?;
        self.split_gradient(py, g)
    }

    /// The Hessian (N/m), the full symmetric matrix as `scipy.sparse.csc_matrix` of shape
    /// `(3n + e, 3n + e)` (vertex DOFs first, then the director angles), each element's block projected
    /// to PSD as `projection` says (`"none"` by default). Of one term if `term` is given.
    #[pyo3(signature = (x, directors = None, term = None, projection = "none"))]
    fn hessian<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        directors: Option<&Bound<'py, PyAny>>,
        term: Option<&Bound<'py, PyAny>>,
        projection: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.with_hessian(py, x, directors, term, projection, Self::csc)
    }

    /// The values of `hessian(...)` alone, `(nnz,)`, aligned with `hessian_structure(term)`: for loops
    /// that evaluate many Hessians of one model (the structure never changes), without building a
    /// scipy matrix each time.
    #[pyo3(signature = (x, directors = None, term = None, projection = "none"))]
    fn hessian_values<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        directors: Option<&Bound<'py, PyAny>>,
        term: Option<&Bound<'py, PyAny>>,
        projection: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.with_hessian(
            py,
            x,
            directors,
            term,
            projection,
            |py, full, upper, core, _| Ok(Self::values(py, full, upper, core)?.into_any()),
        )
    }

    /// The structure of `hessian(...)` (of the whole model, or of one term): `(indices, indptr, shape)`
    /// of its CSC form, so that `scipy.sparse.csc_matrix((hessian_values(x), indices, indptr), shape)`
    /// is `hessian(x)`.
    #[pyo3(signature = (term = None))]
    fn hessian_structure<'py>(
        &mut self,
        py: Python<'py>,
        term: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let k = term.map(|t| self.term_index(t)).transpose()?;
        let full = match k {
            None => self.total_structure(),
            Some(k) => &self.term_storage(k)?.full,
        };
        let (indices, indptr) = Self::structure(py, full);
        PyTuple::new(
            py,
            [
                indices,
                indptr,
                PyTuple::new(py, [full.dim, full.dim])?.into_any(),
            ],
        )
    }

    /// The largest fraction `t <= 1` of the step `dx` (`(n, 3)` or `(3n,)`, m) from `x` that keeps every
    /// state on the way admissible for the contact terms (their continuous collision detection, with the
    /// conservative margin Newton uses: a pair may close at most 90% of its gap); 1 for a model without
    /// contact. The obstacles stay where they are (docs/contact.md).
    #[pyo3(signature = (x, dx))]
    fn step_bound(
        &self,
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        dx: &Bound<'_, PyAny>,
    ) -> PyResult<f64> {
        let potential = self.scene.model().potential();
        let step = arrays::positions(dx, "dx", self.vertices)?;
        let mut d = arrays::as_vectors(step.as_slice()?).to_vec();
        d.resize(self.nodes, Vector3::zeros());
        self.with_nodes(x, None, |nodes| {
            py.detach(|| potential.max_step(nodes, &d, false))
                .or_raise(Kind::Eval)
        })
    }

    /// Starts a backward-Euler step of `dt` (s) at positions `x` and time `t` (s) as an integrator does:
    /// the obstacles placed for the step from `t` to `t + dt`, the barrier's stiffness set (a fixed
    /// `[contact] stiffness` as given; `"auto"` at its lower bound, since no other forces are known here),
    /// and friction lagged at `x` (normal forces, tangent planes, contact points). Afterwards
    /// `energy(x1, term="friction")` is the lagged friction potential of the end positions `x1`: `dt`
    /// times ipctk's `FrictionPotential` of the velocities `(x1 - x) / dt`. Raises `drape.EvalError` when
    /// `x` touches an obstacle.
    #[pyo3(signature = (x, dt, t = 0.0))]
    fn begin_step(
        &mut self,
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        dt: f64,
        t: f64,
    ) -> PyResult<()> {
        if !(dt.is_finite() && dt > 0.0 && t.is_finite()) {
            return Err(error(
                Kind::Input,
                format!("dt = {dt}, t = {t}: give a finite time and a time step > 0 (s)"),
            ));
        }
        let nodes = self.with_nodes(x, None, |nodes| Ok(nodes.to_vec()))?;
        let free: Vec<u32> = self.scene.model().pins().free_dofs().to_vec();
        let potential = self.scene.model_mut().potential_mut();
        py.detach(|| {
            let start = drape_forces::StepStart {
                x: &nodes,
                t,
                h: Some(dt),
                z: &nodes,
                z_times: &[(1.0, t)],
                tau: dt,
                inertia: 1.0 / (dt * dt),
            };
            potential.begin_step(&start)?;
            potential.init_stiffness(&nodes, &vec![0.0; 3 * nodes.len()], &free)
        })
        .or_raise(Kind::Eval)
    }

    /// Benchmark helper (crates/python/bench/overhead.py): seconds the last `gradient`, `hessian` or
    /// `hessian_values` call spent in drape's own evaluation, the part a Rust caller also pays (for a
    /// Hessian the evaluation plus the gather to the full symmetric matrix). The call's time seen from
    /// Python minus this is what the boundary cost on that call.
    #[getter]
    fn _core_seconds(&self) -> f64 {
        f64::from_bits(self.core.load(Ordering::Relaxed))
    }

    fn __repr__(&self) -> String {
        let names: Vec<String> = self
            .scene
            .model()
            .potential()
            .terms()
            .iter()
            .map(|t| format!("{} ({})", t.name(), t.method().as_str()))
            .collect();
        format!(
            "drape.Model({} vertices, {} directors: {})",
            self.vertices,
            self.directors(),
            names.join(" + ")
        )
    }
}
