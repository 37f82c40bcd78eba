//! [`ContactError`]: an obstacle or contact parameter that cannot be built, named for people.

use thiserror::Error;

/// An obstacle, a contact parameter or a contact model could not be built.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum ContactError {
    /// A value out of its range.
    #[error("{what}: {reason}")]
    Invalid {
        /// What was given (`"plane"`, `"contact distance"`).
        what: String,
        /// What is wrong and what is allowed.
        reason: String,
    },

    /// The cloth already touches or passes through an obstacle where the run would start.
    #[error(
        "the cloth starts in contact with {obstacle}: {primitive} is {distance:e} m from it, not more than \
         the contact thickness {thickness:e} m; move the cloth or the obstacle apart (every distance must \
         start above the thickness)"
    )]
    Touching {
        /// The obstacle's name.
        obstacle: String,
        /// The cloth's primitive (`"vertex 12"`, `"edge (3, 4)"`, `"triangle 7 (vertices 3, 4, 9)"`).
        primitive: String,
        /// Its distance to the obstacle (m; negative inside a plane or a sphere).
        distance: f64,
        /// The thickness (m).
        thickness: f64,
    },
}
