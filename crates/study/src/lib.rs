//! # drape-study: convergence and stability studies as a library
//!
//! A discretisation is judged by two studies. A **convergence study** ([`converge`]) runs one scene at
//! a sequence of mesh sizes h and/or time steps dt, measures one quantity at the end of each run, and
//! reports the error against a reference (analytic, a reference solution file, or the
//! Richardson-extrapolated finest run), the observed order between levels, and what each digit of
//! accuracy costs in wall time. A **stability study** ([`stability`]) sweeps stiffness against time step
//! for every integrator, classifies each cell as stable, unstable or failed by one energy bound applied
//! to every scheme, and bisects the explicit integrators' critical time steps against `2 / omega_max`.
//!
//! They used to live inside the `drape` binary, so only someone at a terminal could run one. Here they
//! are plain functions over plain data, for a Rust program, the Python bindings and the binary alike:
//!
//! - **A spec in, typed tables out.** [`converge::ConvergeSpec`] and [`stability::StabilitySpec`] hold
//!   the parameters, with `Default`; [`converge::run`] and [`stability::run`] return
//!   [`converge::ConvergeStudy`] and [`stability::StabilityStudy`]: rows with named fields, `serde`
//!   `Serialize`, exactly what study.json and stability.json hold. Nothing here writes a file, draws a
//!   plot or knows about a terminal: the `drape` binary writes the files and the plots.
//! - **Progress through a trait.** A running study reports to a [`Progress`] (`()` reports nothing), so
//!   the binary draws an indicatif bar and a notebook whatever it likes.
//! - **Validated before anything runs.** Every point's or cell's scene is built before the first solve,
//!   so a bad spec is a [`StudyError::Input`] at once, never a failure an hour in.
//! - **Bit-identical wherever it is run.** The analysis is a pure function of the measured values, and
//!   every float survives its JSON round trip ([`json`]), so a study run in shards on a cluster and
//!   merged ([`converge::merge`]) equals the unsharded study bit for bit.
//!
//! ```
//! use drape_study::{SceneSource, converge::{self, ConvergeSpec, Probe, ReferenceChoice}};
//!
//! // A clamped membrane under an in-plane load, refined 2 -> 4 -> 8 cells along x.
//! let scene = SceneSource::from_str(
//!     r#"
//!     [mesh]
//!     grid = { size = [1.0, 0.5], cells = [2, 1], diagonal = "ij", plane = "xy" }
//!     [mass]
//!     density = 0.02
//!     [[energy]]
//!     kind = "stvk"
//!     young = 500.0
//!     poisson = 0.25
//!     thickness = 0.02
//!     [[pin]]
//!     where = "x <= 0.0"
//!     [load]
//!     gravity = [0.0, -1.0, 0.0]
//!     [solve]
//!     kind = "static"
//!     "#,
//!     "membrane",
//!     ".",
//! );
//! let spec = ConvergeSpec {
//!     refine: vec![2, 4, 8],
//!     probe: Some(Probe::MaxDisplacement),
//!     reference: ReferenceChoice::Finest,
//!     max_runs: 1,
//!     ..ConvergeSpec::default()
//! };
//! let study = converge::run(&spec, &scene, &())?;
//! let rows = study.rows();
//! assert_eq!(rows.len(), 3);
//! // h halves at every level, and the error against the Richardson reference falls.
//! assert_eq!(rows[1].h, Some(0.25));
//! assert!(rows[2].error.unwrap() < rows[1].error.unwrap());
//! # Ok::<(), drape_study::StudyError>(())
//! ```

pub mod converge;
mod error;
pub mod json;
mod progress;
pub mod stability;

use std::path::{Path, PathBuf};

pub use error::StudyError;
pub use progress::Progress;

/// A scene as a study reads it: its TOML text, the name its errors are reported under, and the folder
/// relative paths in it (an OBJ mesh) are resolved against. A study rewrites the text per point or
/// cell (cells, dt, stiffness), so it takes the text, not a built [`drape_scene::Scene`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneSource {
    /// The scene's TOML.
    pub text: String,
    /// The name in messages and in the outputs' headers (the path as given, for a file).
    pub name: String,
    /// Where relative paths in the scene are resolved.
    pub base_dir: PathBuf,
}

impl SceneSource {
    /// A scene file. It is validated here (drape-scene's `FILE:LINE:COL` errors); its name is the path
    /// as given and its base folder the file's.
    ///
    /// # Errors
    /// [`StudyError::Input`] when the file cannot be read or is not a valid scene.
    pub fn from_file(path: impl AsRef<Path>) -> Result<SceneSource, StudyError> {
        let path = path.as_ref();
        drape_scene::Scene::from_file(path).map_err(StudyError::input)?;
        let text = std::fs::read_to_string(path)
            .map_err(|e| StudyError::Input(format!("cannot read {}: {e}", path.display())))?;
        let base_dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."))
            .to_path_buf();
        Ok(SceneSource {
            text,
            name: path.display().to_string(),
            base_dir,
        })
    }

    /// A scene given as text, named `name` in messages, with relative paths resolved against
    /// `base_dir`. Validated when a study is planned.
    #[allow(clippy::should_implement_trait)]
    pub fn from_str(
        text: impl Into<String>,
        name: impl Into<String>,
        base_dir: impl Into<PathBuf>,
    ) -> SceneSource {
        SceneSource {
            text: text.into(),
            name: name.into(),
            base_dir: base_dir.into(),
        }
    }

    /// Builds the scene as it is.
    fn build(&self) -> Result<drape_scene::Scene, StudyError> {
        drape_scene::Scene::from_str(&self.text, &self.name, &self.base_dir)
            .map_err(StudyError::input)
    }
}
