//! drape's errors as Python exceptions.
//!
//! The exception classes are defined in Python (`drape/_errors.py`), because each is both a
//! `drape.DrapeError` and the built-in exception a Python user would catch for that kind of mistake
//! (`MeshError` is a `ValueError`, `DtypeError` a `TypeError`, `SolveError` a `RuntimeError`), and a
//! class with two bases is plain Python but not something `create_exception!` makes. Rust raises them by
//! name; the message is the Rust error's `Display`, unchanged, so Python and Rust users read the same text.

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyType;

/// The exception classes of `drape._errors`, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A mesh was rejected (drape-mesh's `MeshError`, a generator's parameters).
    Mesh,
    /// A scene file or a model's energy list was rejected (drape-scene's `SceneError`).
    Scene,
    /// An array of the wrong shape or length, or with NaN, or an impossible argument value.
    Input,
    /// An array of a dtype drape cannot read (object, complex, bool, strings).
    Dtype,
    /// An energy or a derivative could not be evaluated (a non-finite element, an inverted triangle).
    Eval,
    /// A step or a static solve failed (Newton, the linear solver, an explicit blow-up).
    Solve,
    /// A file could not be read or written.
    File,
}

impl Kind {
    fn class_name(self) -> &'static str {
        match self {
            Kind::Mesh => "MeshError",
            Kind::Scene => "SceneError",
            Kind::Input => "InputError",
            Kind::Dtype => "DtypeError",
            Kind::Eval => "EvalError",
            Kind::Solve => "SolveError",
            Kind::File => "FileError",
        }
    }
}

/// A Python exception of class `kind` with `message`. Falls back to `RuntimeError` (with the same
/// message) if `drape._errors` cannot be imported, which only happens when the extension module is
/// loaded on its own, outside the `drape` package.
pub fn error(kind: Kind, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| {
        let class = py
            .import("drape._errors")
            .and_then(|m| m.getattr(kind.class_name()))
            .and_then(|c| c.cast_into::<PyType>().map_err(PyErr::from));
        match class {
            Ok(class) => PyErr::from_type(class, message),
            Err(_) => PyRuntimeError::new_err(message),
        }
    })
}

/// `Result<T, E: Display>` into a Python exception of one kind.
pub trait OrRaise<T> {
    /// Maps the error to an exception of class `kind` with its `Display`.
    fn or_raise(self, kind: Kind) -> PyResult<T>;
}

impl<T, E: std::fmt::Display> OrRaise<T> for Result<T, E> {
    fn or_raise(self, kind: Kind) -> PyResult<T> {
        self.map_err(|e| error(kind, e.to_string()))
    }
}

/// A scene file that cannot be loaded: `FileError` when the file itself cannot be read (missing, a
/// folder, not UTF-8), `SceneError` for what is wrong in its text.
pub fn scene_load_error(e: drape_scene::SceneError) -> PyErr {
    let kind = match e.kind() {
        drape_scene::SceneErrorKind::Read { .. } => Kind::File,
        _ => Kind::Scene,
    };
    error(kind, e.to_string())
}
