//! # drape-python: drape in-process from Python (the `drape` package)
//!
//! Notebooks used to reach drape by writing TOML, starting the `drape` process and parsing VTU back. This
//! crate is the extension module `drape._drape` of the Python package `drape` (built by maturin from
//! `pyproject.toml` beside this file; the pure-Python part is `python/drape/`): meshes from numpy arrays,
//! every energy term of the scene format, energies, gradients and Hessians (`scipy.sparse`) at any state,
//! simulations stepped and read back, static solves, all without leaving the interpreter.
//!
//! **No second implementation of anything.** Every object wraps the Rust one: `TriMesh` is drape-mesh's
//! (validated by the same code, raising the same messages), a `Model` is the potential of a drape-scene
//! [`Scene`](drape_scene::Scene) (a `drape.Model(mesh, energies=[...])` is turned into a scene's
//! `[[energy]]` tables and built by drape-scene, so the names, keys, defaults and errors are the scene
//! format's), and a `Simulation` steps drape-integrate's model with the scene's integrator exactly as
//! `drape run` does, so the final positions are bit-identical (tested against the CLI).
//!
//! **Cheap at the boundary.** Positions that are already C-contiguous `float64` are read in place; other
//! arrays are converted once ([`arrays`]). Gradients are written by drape straight into a new numpy
//! array; the full symmetric Hessian is gathered from drape's upper triangle through a map built once per
//! model ([`hessian`]). drape's work runs with the GIL released, and long runs poll for Ctrl-C between
//! steps. docs/python.md is the user's guide; `crates/python/bench/overhead.py` measures the overhead.
//!
//! **Errors are Python exceptions with drape's messages.** Every class derives from `drape.DrapeError`
//! and from the built-in class a Python user would catch ([`errors`]); no input makes the interpreter
//! crash (validation/tests/test_python_errors.py feeds wrong shapes, dtypes, strides, NaN, indices).
//!
//! **The studies too.** `drape.converge(...)` and `drape.stability(...)` run drape-study's convergence
//! and stability studies, the engines of `drape converge` and `drape stability`, and return their tables
//! as dicts of numpy arrays that pandas takes as they are, plus study.json's exact text ([`study`]).

pub mod arrays;
pub mod errors;
pub mod hessian;
pub mod mesh;
pub mod model;
pub mod scene;
pub mod study;

use pyo3::prelude::*;

/// The extension module `drape._drape` (re-exported by `drape/__init__.py`).
#[pymodule]
fn _drape(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<mesh::PyTriMesh>()?;
    m.add_class::<mesh::PyGrid>()?;
    m.add_class::<mesh::PyCylinder>()?;
    m.add_class::<mesh::PySphere>()?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<scene::PyScene>()?;
    m.add_class::<scene::PySimulation>()?;
    m.add_class::<scene::PyStepReport>()?;
    m.add_class::<scene::StaticSolution>()?;
    m.add_class::<study::PyConvergeStudy>()?;
    m.add_class::<study::PyStabilityStudy>()?;
    m.add_function(wrap_pyfunction!(study::converge, m)?)?;
    m.add_function(wrap_pyfunction!(study::stability, m)?)?;
    m.add_function(wrap_pyfunction!(_read_positions, m)?)?;
    m.add_function(wrap_pyfunction!(_copy_positions, m)?)?;
    Ok(())
}

/// Benchmark helper (crates/python/bench/overhead.py): reads `(n, 3)` positions exactly as every model
/// call does (in place when C-contiguous float64, shape and finiteness checked) and returns `n`.
#[pyfunction]
fn _read_positions(x: &Bound<'_, PyAny>) -> PyResult<usize> {
    let view = arrays::positions(x, "x", rows(x))?;
    Ok(arrays::as_vectors(view.as_slice()?).len())
}

/// Benchmark helper: reads positions as [`_read_positions`] and hands them back as a new array, as
/// `Simulation.positions` does.
#[pyfunction]
fn _copy_positions<'py>(x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let view = arrays::positions(x, "x", rows(x))?;
    arrays::vectors_out(x.py(), arrays::as_vectors(view.as_slice()?))
}

/// The benchmark helpers' `n`: the array's leading dimension (0 if it has none, which
/// `arrays::positions` then reports as a shape error).
fn rows(x: &Bound<'_, PyAny>) -> usize {
    x.getattr("shape")
        .and_then(|s| s.get_item(0))
        .and_then(|n| n.extract::<usize>())
        .unwrap_or(0)
}
