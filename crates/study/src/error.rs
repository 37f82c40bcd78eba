//! What can go wrong in a study, sorted by who has to act.

use std::fmt;

/// An error of a study. The message says what was wrong, where (the scene's `FILE:LINE:COL`, the point
/// or cell) and how to fix it. Options are named as the `drape` command line spells them (`--refine`,
/// `--dt`, ...); each is the field of the same name in [`crate::converge::ConvergeSpec`] or
/// [`crate::stability::StabilitySpec`] (`--spring-k` is [`crate::stability::Sweep::SpringK`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StudyError {
    /// Bad input (spec, scene, probe, reference file, shards that do not make one study): found before
    /// anything ran.
    Input(String),
    /// The study started and failed: a point's solve did not converge, a critical time step could not be
    /// computed.
    Failed(String),
}

impl StudyError {
    /// A bad-input error from anything displayable (a [`drape_scene::SceneError`], say).
    pub fn input(e: impl fmt::Display) -> StudyError {
        StudyError::Input(e.to_string())
    }

    /// A run failure from anything displayable.
    pub fn failed(e: impl fmt::Display) -> StudyError {
        StudyError::Failed(e.to_string())
    }

    /// The message.
    pub fn message(&self) -> &str {
        match self {
            StudyError::Input(m) | StudyError::Failed(m) => m,
        }
    }
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.message())
    }
}

impl std::error::Error for StudyError {}
