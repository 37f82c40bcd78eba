//! [`SceneError`]: what is wrong with a scene file, where, and how to fix it.

use std::fmt;
use std::path::PathBuf;

use thiserror::Error;

/// A scene could not be read, validated or built.
///
/// `Display` gives `FILE:LINE:COL: message` (or `FILE: message` when no place in the scene text applies,
/// for instance an unreadable file), with the message of [`SceneErrorKind`]: what is wrong, what is
/// allowed, and for a misspelt key or name the closest valid one.
#[derive(Debug)]
pub struct SceneError {
    /// The scene's name as given to [`crate::Scene::from_str`] (the path for [`crate::Scene::from_file`]).
    pub file: String,
    /// 1-based line and column (in characters) in the scene text, if the error has a place there.
    pub position: Option<(usize, usize)>,
    /// What is wrong (boxed: errors travel through many `Result`s and should stay small).
    pub kind: Box<SceneErrorKind>,
}

impl SceneError {
    /// An error in `file` at `position`.
    pub fn new(
        file: impl Into<String>,
        position: Option<(usize, usize)>,
        kind: SceneErrorKind,
    ) -> Self {
        SceneError {
            file: file.into(),
            position,
            kind: Box::new(kind),
        }
    }

    /// What is wrong.
    pub fn kind(&self) -> &SceneErrorKind {
        &self.kind
    }

    /// The 1-based line, if any.
    pub fn line(&self) -> Option<usize> {
        self.position.map(|p| p.0)
    }

    /// The 1-based column, if any.
    pub fn column(&self) -> Option<usize> {
        self.position.map(|p| p.1)
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.position {
            Some((line, col)) => write!(f, "{}:{line}:{col}: {}", self.file, self.kind),
            None => write!(f, "{}: {}", self.file, self.kind),
        }
    }
}

impl std::error::Error for SceneError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &*self.kind {
            SceneErrorKind::Obj(e) => Some(e),
            _ => None,
        }
    }
}

/// `; did you mean `x`?` or nothing.
fn suggest(s: &Option<String>) -> String {
    s.as_ref()
        .map(|s| format!("; did you mean `{s}`?"))
        .unwrap_or_default()
}

/// One variant per class of mistake; each has its own message.
#[derive(Debug, Error)]
pub enum SceneErrorKind {
    /// The scene file could not be read.
    #[error("cannot read the scene file: {message}")]
    Read { message: String },

    /// The text is not valid TOML.
    #[error("TOML syntax error: {message}")]
    Syntax { message: String },

    /// A key the table does not have.
    #[error(
        "unknown key `{key}` in {table}; allowed: {allowed}{}",
        suggest(suggestion)
    )]
    UnknownKey {
        key: String,
        table: String,
        allowed: String,
        suggestion: Option<String>,
    },

    /// A value of the wrong TOML type.
    #[error("`{key}` must be {expected}, found {found}")]
    WrongType {
        key: String,
        expected: String,
        found: String,
    },

    /// A required key is absent.
    #[error("missing required key `{key}` in {table}: {hint}")]
    MissingKey {
        key: String,
        table: String,
        hint: String,
    },

    /// A number (or count) outside its allowed range.
    #[error("`{key}` = {value} is out of range; allowed: {allowed}")]
    OutOfRange {
        key: String,
        value: String,
        allowed: String,
    },

    /// Keys that exclude each other, or a key that needs another.
    #[error("`{key}` conflicts with `{other}`: {hint}")]
    Conflict {
        key: String,
        other: String,
        hint: String,
    },

    /// A name (energy kind, solve kind, plane, ...) that is not one of the allowed names.
    #[error(
        "unknown {what} `{value}` for `{key}`; allowed: {allowed}{}",
        suggest(suggestion)
    )]
    UnknownName {
        what: &'static str,
        key: String,
        value: String,
        allowed: String,
        suggestion: Option<String>,
    },

    /// A `where` predicate that does not parse.
    #[error("bad predicate in `{key}` at column {column} of the predicate: {message}")]
    Predicate {
        key: String,
        column: usize,
        message: String,
    },

    /// A vertex selection (pin, clamp) that selects nothing.
    #[error("`{key}` selects no {what}: {hint}")]
    EmptySelection {
        key: String,
        what: &'static str,
        hint: String,
    },

    /// The OBJ file named by the scene does not exist or cannot be opened.
    #[error("cannot open the mesh file {} named by `{key}`: {message} (a relative path is taken from the scene file's folder, or from the base folder a scene given as text was read with)", path.display())]
    MeshFile {
        /// The key that names it (`mesh.obj`, `obstacle[0].obj`).
        key: String,
        path: PathBuf,
        message: String,
    },

    /// The OBJ file is malformed or describes an invalid mesh (drape-mesh's error, with its file and line).
    #[error("{0}")]
    Obj(drape_mesh::io::ObjError),

    /// The generated or loaded mesh is invalid.
    #[error("invalid mesh from `{key}`: {message}")]
    Mesh { key: String, message: String },

    /// An energy term (or the masses) could not be built from valid-looking parameters.
    #[error("cannot build `{key}`: {message}")]
    Term { key: String, message: String },

    /// A combination the chosen pipeline cannot represent.
    #[error("`{key}` is not supported here: {why}")]
    Unsupported { key: String, why: String },

    /// The initial state already touches or passes through an obstacle (drape-contact's refusal, naming
    /// the obstacle, the cloth's primitive and its distance).
    #[error("`{key}`: {message}")]
    Contact { key: String, message: String },

    /// The model (pins, fields, drag, potential) could not be assembled.
    #[error("cannot build the model: {message}")]
    Model { message: String },
}
