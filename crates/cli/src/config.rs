//! Raw arguments -> a validated configuration. Everything a command needs is loaded and checked here,
//! before anything is written: the scene (read, validated and built by drape-scene), the options against
//! the scene (`--steps` on a static scene, `--baseline` on a scene with other terms), the output
//! directory (including that it holds no other run's outputs, unless `--force`). A command that receives
//! a configuration can only fail for reasons of the run itself.

use std::path::{Path, PathBuf};

use drape_mesh::io::VtuFormat;
use drape_scene::{Scene, SceneError, SceneErrorKind, SolveKind};
use drape_springs::MassSpring;

use crate::args::RunArgs;
use crate::driver::PointField;
use crate::error::CliError;
use crate::outdir::{OutputDir, RUN_OUTPUTS, default_dir};

/// The embedded default scene: `docs/scenes/default.toml`, compiled in.
pub const DEFAULT_SCENE: &str = include_str!("../../../docs/scenes/default.toml");

/// The name the embedded scene goes by in messages and summaries.
pub const DEFAULT_NAME: &str = "<default scene>";

/// A scene with where it came from.
pub struct LoadedScene {
    pub scene: Scene,
    /// The file, `None` for the embedded default.
    pub file: Option<PathBuf>,
}

impl LoadedScene {
    /// The scene's short name: the file stem, or `default`.
    pub fn short_name(&self) -> String {
        self.file
            .as_deref()
            .and_then(Path::file_stem)
            .map_or_else(|| "default".into(), |s| s.to_string_lossy().into_owned())
    }
}

/// Reads, validates and builds the scene at `path`, or the embedded default.
///
/// # Errors
/// [`CliError::Input`] with drape-scene's `FILE:LINE:COL: message`.
pub fn load_scene(path: Option<&Path>) -> Result<LoadedScene, CliError> {
    let scene = match path {
        Some(p) => Scene::from_file(p),
        None => Scene::from_str(DEFAULT_SCENE, DEFAULT_NAME, Path::new(".")),
    }
    .map_err(CliError::input)?;
    Ok(LoadedScene {
        scene,
        file: path.map(Path::to_path_buf),
    })
}

/// Which pipeline a run uses, with what it needs.
pub enum Pipeline {
    /// drape-integrate's integrator named by the scene, with time step `dt` (s).
    Energy { dt: f64 },
    /// drape-springs' mass-spring model and symplectic Euler step, with time step `dt` (s).
    Baseline { system: Box<MassSpring>, dt: f64 },
    /// drape-integrate's static solve.
    Static,
}

/// A validated `drape run`.
pub struct RunConfig {
    pub loaded: LoadedScene,
    pub pipeline: Pipeline,
    /// Steps to take (0 for static).
    pub steps: u64,
    /// Frame interval, `>= 1`.
    pub every: u64,
    /// Fields of every frame, as the scene declares them.
    pub fields: Vec<PointField>,
    /// How every VTU file of the run stores its arrays (`[output] format`).
    pub format: VtuFormat,
    pub out: OutputDir,
    pub quiet: bool,
}

impl RunConfig {
    /// Validates `args`: loads the scene, checks the options against it and the output directory.
    /// Creates nothing.
    ///
    /// # Errors
    /// [`CliError::Input`] naming the option or the scene's place and the fix.
    pub fn new(args: RunArgs) -> Result<RunConfig, CliError> {
        let loaded = load_scene(args.scene.as_deref())?;
        let scene = &loaded.scene;
        let solve = scene.solve();
        let is_static = solve.kind == SolveKind::Static;
        if is_static && args.steps.is_some() {
            return Err(CliError::Input(format!(
                "--steps applies to dynamic scenes, and {} is a static solve (`[solve] kind = \"static\"`): \
                 drop --steps",
                scene.name()
            )));
        }
        if args.steps == Some(0) {
            return Err(CliError::Input(
                "--steps 0 takes no step: give --steps 1 or more".into(),
            ));
        }
        let dt = solve.dt.filter(|dt| dt.is_finite() && *dt > 0.0);
        let pipeline = match (args.baseline, is_static, dt) {
            (true, true, _) => {
                return Err(CliError::Input(format!(
                    "--baseline runs drape-springs' explicit integrator, and {} is a static solve: \
                     give a dynamic springs-only scene (see docs/scenes/mass_spring.toml)",
                    scene.name()
                )));
            }
            (true, false, Some(_)) if !scene.obstacles().is_empty() => {
                return Err(CliError::Input(format!(
                    "--baseline runs drape-springs' mass-spring model, which has no contact, and {} has \
                     {} [[obstacle]] entries: run it without --baseline (the energy pipeline has the \
                     contact barrier), or remove the obstacles",
                    scene.name(),
                    scene.obstacles().len()
                )));
            }
            (true, false, Some(dt)) => match scene.baseline() {
                None => {
                    return Err(CliError::Input(format!(
                        "--baseline needs a scene whose only energy is `springs`; {} has {}: run it \
                         without --baseline, or use a springs-only scene (docs/scenes/mass_spring.toml)",
                        scene.name(),
                        term_list(scene)
                    )));
                }
                Some(system) => Pipeline::Baseline {
                    system: Box::new(system.map_err(CliError::input)?),
                    dt,
                },
            },
            (false, true, _) => Pipeline::Static,
            (_, false, Some(dt)) => Pipeline::Energy { dt },
            (_, false, None) => {
                return Err(CliError::Input(format!(
                    "{}: the dynamic solve has no usable time step: set `[solve] dt`",
                    scene.name()
                )));
            }
        };
        let steps = match &pipeline {
            Pipeline::Static => 0,
            _ => args.steps.unwrap_or(solve.steps as u64),
        };
        let output = scene.output();
        let mut fields = Vec::with_capacity(output.fields.len());
        for name in &output.fields {
            let f = PointField::parse(name).ok_or_else(|| {
                CliError::Input(format!(
                    "{}: `[output] fields` has {name:?}, which this drape cannot write; allowed: \
                     displacement, velocity, force, contact-force",
                    scene.name()
                ))
            })?;
            if !fields.contains(&f) {
                fields.push(f);
            }
        }
        if fields.contains(&PointField::ContactForce) && scene.obstacles().is_empty() {
            return Err(CliError::Input(
                contact_force_without_obstacles(scene).to_string(),
            ));
        }
        let every = (output.every as u64).max(1);
        let format = output.format;
        let out_path = args
            .out
            .unwrap_or_else(|| default_dir(loaded.file.as_deref()));
        let out = OutputDir::validate(out_path)?;
        out.refuse_reuse(args.force, RUN_OUTPUTS, true)?;
        Ok(RunConfig {
            loaded,
            pipeline,
            steps,
            every,
            fields,
            format,
            out,
            quiet: args.quiet,
        })
    }
}

/// `stvk, hinge` (the scene's terms, for messages).
fn term_list(scene: &Scene) -> String {
    let names: Vec<String> = scene.describe().terms.into_iter().map(|t| t.name).collect();
    if names.is_empty() {
        "no energy terms".into()
    } else {
        format!("terms {}", names.join(", "))
    }
}

/// The error for `[output] fields = [..., "contact-force"]` in a scene without obstacles, at the
/// `contact-force` entry (drape-scene's `FILE:LINE:COL` form): the field would be zero everywhere,
/// which reads as "no contact happened" rather than "there was nothing to touch".
fn contact_force_without_obstacles(scene: &Scene) -> SceneError {
    SceneError::new(
        scene.name(),
        field_position(scene.echo(), "contact-force"),
        SceneErrorKind::Unsupported {
            key: "output.fields".into(),
            why: "\"contact-force\" is the barrier and friction force from [[obstacle]]s, and the scene \
                  has none, so it would be zero everywhere: add an [[obstacle]] (with [contact] distance), \
                  or remove \"contact-force\" from [output] fields"
                .into(),
        },
    )
}

/// The 1-based line and column (in characters) of the entry `name` of `[output] fields` in `text`, or
/// of the `fields` array if the entry is not found.
fn field_position(text: &str, name: &str) -> Option<(usize, usize)> {
    use toml::de::{DeTable, DeValue};
    let root = DeTable::parse(text).ok()?;
    let output = root.get_ref().get("output")?;
    let DeValue::Table(output) = output.get_ref() else {
        return None;
    };
    let fields = output.get("fields")?;
    let span = match fields.get_ref() {
        DeValue::Array(items) => items
            .iter()
            .find(|v| matches!(v.get_ref(), DeValue::String(s) if s == name))
            .map_or_else(|| fields.span(), |v| v.span()),
        _ => fields.span(),
    };
    let before = text.get(..span.start)?;
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    Some((line, column))
}
