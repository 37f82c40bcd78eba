//! # drape-scene: TOML scene files, validated key by key, built into a model
//!
//! A scene file says everything a run needs: the mesh (a generator with its parameters, or an OBJ file),
//! the masses, the `[[energy]]` terms with their material constants, pins and clamps, loads, the initial
//! velocity, the solver and the output. This crate turns that text into a [`Scene`]: a validated mesh, a
//! [`Model`] holding exactly the terms, fields and pins the file declares, the initial [`State`] and the
//! solve and output settings. `docs/scene-format.md` documents every key.
//!
//! **Errors are for people, and each class has its own message.** The file is read with toml's spanned
//! document tree and walked by hand (not `#[derive(Deserialize)]`): every key is checked against the
//! keys its table allows *for that kind* (an `stvk` entry does not take `stiffness`), so a misspelt key is
//! reported with its line, column and the closest valid key by edit distance; a wrong type, a missing key,
//! a value out of range (with the allowed range), a `where` predicate that does not parse (with its
//! column) or selects nothing, an unknown energy or solve kind, a missing or malformed OBJ file and an
//! invalid mesh are each a [`SceneErrorKind`] variant. `Display` reads `FILE:LINE:COL: message`. Nothing
//! panics on any input (a test feeds mutated and truncated scenes).
//!
//! **Two stages, one direction.** [`spec`] validates the text into a [`SceneSpec`] without building
//! anything; the build stage then makes the mesh, the terms (each from drape-energy's own constructors, so
//! the physics lives in one place), resolves selections against the mesh, and assembles the model.
//! Errors found only once the mesh exists (a pin selecting nothing, a vertex id out of range, a clamp on
//! no boundary edge) still point at the key that caused them.
//!
//! **Only what is declared is built.** Terms are summed trait objects, never flags: a scene without
//! bending builds no hinges (the mesh's lazily built tables stay empty), a scene without wind has no field,
//! one-ring finite-difference tables exist only when `forces = "one-ring-fd"` is chosen. Forces default to
//! automatic differentiation in each term's reduced coordinates (the same numbers as plain AD, faster).
//!
//! **Clamps are a boundary treatment, not a double row of pins.** `[[clamp]]` pins the selected vertices
//! and, when the scene has `hinge` bending, adds [`drape_energy::ClampedEdges`]: a ghost hinge per clamped
//! boundary edge that holds its rotation at the rest state, with the hinge term's stiffness.
//!
//! **Starts away from rest, pins that let go.** `[initial]` can give the positions at `t = 0` from an
//! OBJ file of the same mesh or as a seeded random start (SplitMix64, so the same start on every
//! platform), while the rest mesh stays the reference of every term; `[[pin]] release_at` hands a pin's
//! release time to drape-integrate's [`Pins`], which frees the vertex on the time grid.
//!
//! **The baseline runs the same cloth.** A springs-only scene also builds drape-springs' own
//! [`MassSpring`](drape_springs::MassSpring) ([`Scene::baseline`]), with the same springs, masses,
//! gravity, drag and pins, so the two pipelines can be compared on one file.

mod build;
mod doc;
mod error;
mod obstacle;
pub mod predicate;
pub mod spec;

use std::path::Path;

use drape_forces::{CheckableTerm, Energy, Potential};
use drape_integrate::{
    Aerodynamic, AerodynamicParams, ClassicWind, ConstantWind, Integrator, Model, Pin, Pins,
    PointLoads, State,
};
use drape_mesh::{Grid, TriMesh};
use nalgebra::Vector3;

pub use error::{SceneError, SceneErrorKind};
pub use obstacle::{ContactSpec, ObstacleKind, ObstacleSpec, StiffnessSpec};
pub use predicate::{Predicate, PredicateError};
pub use spec::{
    EnergySpec, ForcesMethod, InitialPositions, LinearSolverSpec, MassSpec, MeshSource, NewtonSpec,
    OutputSpec, ProjectionSpec, RandomStart, SceneSpec, SolveKind, SolveSpec, WindSpec,
};

use build::Term;
use doc::Doc;

/// One term of a built model, as [`Scene::describe`] lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct TermInfo {
    /// The term's kind (`"stvk"`, `"hinge"`, `"clamp"`, ...).
    pub name: String,
    /// How its derivatives are computed (`"reduced-ad"`, `"ad"`, `"one-ring-fd"`).
    pub method: String,
    /// The number of elements.
    pub elements: usize,
}

/// What a scene builds, in numbers (for `drape info` and run summaries).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneInfo {
    pub vertices: usize,
    pub triangles: usize,
    /// Interior edges of the mesh (the hinges a bending term would have), whether or not built.
    pub hinges: usize,
    /// The unknowns: `3 x vertices`, plus one per edge director of a midedge shell.
    pub dofs: usize,
    /// The DOFs held by pins (components, clamped directors).
    pub pinned_dofs: usize,
    pub terms: Vec<TermInfo>,
    /// The force fields (wind) of the model, by name.
    pub fields: Vec<String>,
    /// Sum of the vertex masses (kg).
    pub total_mass: f64,
    /// m/s^2.
    pub gravity: Vector3<f64>,
    /// N s/m.
    pub drag: f64,
    pub solve: SolveKind,
}

/// A fully validated, built scene.
pub struct Scene {
    name: String,
    text: String,
    spec: SceneSpec,
    mesh: TriMesh,
    model: Model,
    terms: Vec<Term>,
    obstacles: Vec<drape_contact::Obstacle>,
    initial: State,
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene")
            .field("name", &self.name)
            .field("vertices", &self.mesh.num_vertices())
            .field("model", &self.model)
            .finish()
    }
}

impl Scene {
    /// Reads, validates and builds the scene file at `path`; an OBJ path in it is relative to the
    /// file's folder. Errors name `path`.
    ///
    /// # Errors
    /// [`SceneErrorKind::Read`] if the file cannot be read, else as [`Scene::from_str`].
    pub fn from_file(path: &Path) -> Result<Scene, SceneError> {
        let name = path.display().to_string();
        let read_error =
            |message: String| SceneError::new(name.clone(), None, SceneErrorKind::Read { message });
        if path.is_dir() {
            return Err(read_error(
                "it is a folder, not a file: give the scene's TOML file".into(),
            ));
        }
        let bytes = std::fs::read(path).map_err(|e| read_error(e.to_string()))?;
        let text = String::from_utf8(bytes).map_err(|e| {
            // name the line and column of the first byte that is not UTF-8, as a TOML error would
            let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            let line = 1 + valid.iter().filter(|&&b| b == b'\n').count();
            let column = 1 + valid.iter().rev().take_while(|&&b| b != b'\n').count();
            read_error(format!(
                "line {line}, column {column}: the file is not UTF-8 text (a binary file, or text \
                 in another encoding): save the scene as UTF-8 TOML"
            ))
        })?;
        let base = path.parent().unwrap_or_else(|| Path::new("."));
        Scene::from_str(&text, &name, base)
    }

    /// Validates and builds a scene from its text. `name` is used in error messages; an OBJ path is
    /// resolved against `base_dir`.
    ///
    /// # Errors
    /// A [`SceneError`] naming the place in the text and the class of mistake ([`SceneErrorKind`]).
    #[allow(clippy::should_implement_trait)]
    pub fn from_str(text: &str, name: &str, base_dir: &Path) -> Result<Scene, SceneError> {
        let doc = Doc::new(name, text);
        let spec = spec::parse(&doc, base_dir)?;
        let (mesh, mesh_file) = build::build_mesh(&doc, &spec)?;
        let grid: Option<Grid> = match &spec.mesh {
            MeshSource::Grid(g) => Some(*g),
            _ => None,
        };
        let masses = build::masses(&doc, &spec, &mesh)?;
        let (pins, release_at, clamped, mirrored) = build::pins(&doc, &spec, &mesh, grid.as_ref())?;
        let mut terms = build::terms(&doc, &spec, &mesh, mesh_file.as_ref())?;
        let clamps = build::clamp_terms(&doc, &spec, &mesh, &terms, &clamped)?;
        let clamped_directors =
            build::midedge_boundaries(&doc, &spec, &mesh, &mut terms, &clamped, &mirrored)?;
        terms.extend(clamps);
        // the unknowns: the vertices, then a midedge shell's director nodes (docs/architecture.md)
        let num_vertices = mesh.num_vertices();
        let num_nodes = terms
            .iter()
            .map(|t| t.num_nodes(num_vertices))
            .max()
            .unwrap_or(num_vertices);
        let model_error = |message: String| doc.error_at(None, SceneErrorKind::Model { message });
        let energies: Vec<Box<dyn Energy>> = terms
            .iter()
            .map(|t| t.energy(spec.forces, mesh.positions()))
            .collect::<Result<_, _>>()
            .map_err(|e| model_error(e.to_string()))?;
        // contact: the barrier (and lagged friction) against the scene's obstacles
        let obstacles = obstacle::build_obstacles(&doc, &spec)?;
        let mut energies = energies;
        if let Some(params) = spec.contact.filter(|_| !obstacles.is_empty()) {
            let (barrier, friction) = drape_contact::contact_terms(
                &mesh,
                &masses,
                obstacles.clone(),
                obstacle::contact_params(&params),
            )
            .map_err(|e| {
                doc.error_at(
                    doc.offset_of(&["contact"]),
                    SceneErrorKind::Term {
                        key: "contact".into(),
                        message: e.to_string(),
                    },
                )
            })?;
            energies.push(Box::new(barrier));
            if let Some(f) = friction {
                energies.push(Box::new(f));
            }
        }
        let potential =
            Potential::new(num_nodes, energies).map_err(|e| model_error(e.to_string()))?;
        let mut model = Model::new(masses, potential).map_err(|e| model_error(e.to_string()))?;
        if let Some(g) = spec.load.gravity {
            model = model.with_gravity(g);
        }
        model = model
            .with_drag(spec.load.drag)
            .map_err(|e| model_error(e.to_string()))?;
        if let Some(w) = spec.load.wind {
            let field: Box<dyn drape_integrate::ForceField> = match w {
                WindSpec::Classic { scale } => Box::new(ClassicWind { scale }),
                WindSpec::Constant { force_per_area } => Box::new(
                    ConstantWind::new(&mesh, force_per_area)
                        .map_err(|e| model_error(e.to_string()))?,
                ),
                WindSpec::Aerodynamic {
                    air_velocity,
                    density,
                    drag_coefficient,
                    lift_coefficient,
                } => Box::new(
                    Aerodynamic::new(
                        &mesh,
                        AerodynamicParams {
                            density,
                            drag_coefficient,
                            lift_coefficient,
                            air_velocity,
                        },
                    )
                    .map_err(|e| model_error(e.to_string()))?,
                ),
            };
            model = model.with_field(field);
        }
        let loads = build::point_loads(&doc, &spec, &mesh, grid.as_ref())?;
        if !loads.is_empty() {
            model = model.with_field(Box::new(
                PointLoads::new(num_vertices, loads).map_err(|e| model_error(e.to_string()))?,
            ));
        }
        let mut initial = State::at_rest(&mesh);
        let (mut pins, mut release_at) = (pins, release_at);
        for &d in &clamped_directors {
            pins.push(Pin::fixed(d));
            release_at.push(None);
        }
        let pins = Pins::new(num_nodes, pins)
            .and_then(|p| p.with_release_times(release_at))
            .map_err(|e| model_error(e.to_string()))?;
        initial.x = build::initial_positions(&doc, &spec, &mesh, &|v| pins.is_pinned(v))?;
        // director nodes start at their rest value 0, at rest
        initial.x.resize(num_nodes, Vector3::zeros());
        initial.v.resize(num_nodes, Vector3::zeros());
        for (v, vel) in initial.v.iter_mut().enumerate().take(num_vertices) {
            if !pins.is_pinned(v) {
                *vel = spec.initial_velocity;
            }
        }
        for pin in pins.pins() {
            let v = pin.vertex as usize;
            initial.v[v] = pin.motion.velocity(initial.x[v], 0.0);
        }
        // Each number is finite, but products of them need not be (a rotation about a centre at 1e308
        // at 1e308 rad/s): refuse a state the integrators would only report as NaN at step 1.
        let finite = |p: &Vector3<f64>| p.iter().all(|c| c.is_finite());
        if let Some(v) =
            (0..initial.x.len()).find(|&v| !finite(&initial.x[v]) || !finite(&initial.v[v]))
        {
            let (key, fix) = if pins.is_pinned(v) {
                (
                    "pin",
                    "the motion of the pin holding it overflows: reduce its `velocity`, `rotate.centre` or `rotate.angular_velocity`",
                )
            } else {
                (
                    "initial",
                    "reduce `initial.velocity` or the `initial.random` amplitude",
                )
            };
            return Err(doc.error_at(
                None,
                SceneErrorKind::OutOfRange {
                    key: key.into(),
                    value: format!(
                        "vertex {v} starting at x = {:?}, v = {:?}",
                        initial.x[v].as_slice(),
                        initial.v[v].as_slice()
                    ),
                    allowed: format!("a finite initial state; {fix}"),
                },
            ));
        }
        if let Some(params) = spec.contact.filter(|_| !obstacles.is_empty()) {
            obstacle::check_start(&doc, &mesh, &initial.x[..num_vertices], &obstacles, &params)?;
        }
        model = model
            .with_pins(pins)
            .map_err(|e| model_error(e.to_string()))?;
        Ok(Scene {
            name: name.to_string(),
            text: text.to_string(),
            spec,
            mesh,
            model,
            terms,
            obstacles,
            initial,
        })
    }

    /// The obstacles of `[[obstacle]]`, as built (their shapes at `t = 0`, friction and motion); empty
    /// for a scene without contact.
    pub fn obstacles(&self) -> &[drape_contact::Obstacle] {
        &self.obstacles
    }

    /// The validated specification the scene was built from.
    pub fn spec(&self) -> &SceneSpec {
        &self.spec
    }

    /// The scene's name (its path for [`Scene::from_file`]).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The rest mesh.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// The model: masses, the potential of the declared terms, gravity, drag, fields, pins.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The model, mutable (integrators step it).
    pub fn model_mut(&mut self) -> &mut Model {
        &mut self.model
    }

    /// The state at `t = 0`: the positions of `[initial]` (the rest mesh by default, else an OBJ file's
    /// vertices or a seeded random start of the free vertices); free vertices at `initial.velocity`,
    /// pinned ones at their prescribed velocity.
    pub fn initial_state(&self) -> State {
        self.initial.clone()
    }

    /// The solver settings.
    pub fn solve(&self) -> &SolveSpec {
        &self.spec.solve
    }

    /// The output settings.
    pub fn output(&self) -> &OutputSpec {
        &self.spec.output
    }

    /// The scene text as read.
    pub fn echo(&self) -> &str {
        &self.text
    }

    /// Every elastic term of the model, wrapped for the derivative check (plain AD vs one-ring FD, and
    /// reduced AD and hand-derived forms where the term has them), and the contact barrier of a scene
    /// with obstacles (AD against finite differences with steps scaled to each pair's gap).
    ///
    /// # Errors
    /// [`SceneErrorKind::Model`] if a check adapter cannot be built (cannot happen for a built scene).
    pub fn checkable_terms(&self) -> Result<Vec<Box<dyn CheckableTerm>>, SceneError> {
        let model_error = |message: String| {
            SceneError::new(self.name.clone(), None, SceneErrorKind::Model { message })
        };
        let mut terms: Vec<Box<dyn CheckableTerm>> = self
            .terms
            .iter()
            .map(|t| t.checkable(self.mesh.positions()))
            .collect::<Result<_, _>>()
            .map_err(|e| model_error(e.to_string()))?;
        // the contact barrier, checked with steps scaled to each pair's gap (drape-contact's check)
        if let Some(params) = self.spec.contact.filter(|_| !self.obstacles.is_empty()) {
            let check = drape_contact::ContactCheck::new(
                &self.mesh,
                self.model.masses(),
                self.obstacles.clone(),
                obstacle::contact_params(&params),
            )
            .map_err(|e| model_error(e.to_string()))?;
            terms.push(Box::new(check));
        }
        Ok(terms)
    }

    /// Sizes, terms and masses of the built scene.
    pub fn describe(&self) -> SceneInfo {
        let edges = self.mesh.edges();
        let hinges = (0..edges.len()).filter(|&e| edges.is_interior(e)).count();
        // the unknowns: three per vertex and one per midedge director (their unused slots are not DOFs)
        let directors = self.model.num_nodes() - self.model.num_vertices();
        let dofs = 3 * self.mesh.num_vertices() + directors;
        SceneInfo {
            vertices: self.mesh.num_vertices(),
            triangles: self.mesh.num_triangles(),
            hinges,
            dofs,
            pinned_dofs: dofs - self.model.free_dofs(),
            terms: self
                .model
                .potential()
                .terms()
                .iter()
                .map(|t| TermInfo {
                    name: t.name().to_string(),
                    method: t.method().as_str().to_string(),
                    elements: t.num_elements(),
                })
                .collect(),
            fields: self
                .model
                .fields()
                .iter()
                .map(|f| f.name().to_string())
                .collect(),
            total_mass: self.model.masses().iter().sum(),
            gravity: self.model.gravity(),
            drag: self.model.drag(),
            solve: self.spec.solve.kind,
        }
    }

    /// The static solve's parameters (`load_steps` and Newton options over drape-integrate's defaults);
    /// `None` for a dynamic scene.
    pub fn static_params(&self) -> Option<drape_integrate::StaticParams> {
        let solve = &self.spec.solve;
        if solve.kind != SolveKind::Static {
            return None;
        }
        let mut base = drape_integrate::StaticParams::default();
        // A flat sheet under in-plane load has no stiffness out of its plane and is indefinite where
        // compressed: without inertia, Newton on the raw Hessian stalls (measured on membrane_static:
        // no convergence in 400 iterations; `clamp` 247 without converging, `abs` 18). The mirrored
        // projection is the scene default for static solves; it changes the path, not the equilibrium.
        base.newton.projection = drape_forces::Projection::Abs;
        Some(drape_integrate::StaticParams {
            load_steps: solve.load_steps.unwrap_or(base.load_steps),
            adaptive: solve.adaptive_load.unwrap_or(base.adaptive),
            linear: solve.linear,
            newton: newton_params(&solve.newton, base.newton),
            ..base
        })
    }

    /// The integrator `[solve]` names, with its Newton options; `None` for a static solve.
    pub fn integrator(&self) -> Option<Box<dyn Integrator>> {
        integrator(&self.spec.solve)
    }

    /// For a scene whose only energy is `springs`: the same cloth as drape-springs' own
    /// [`MassSpring`](drape_springs::MassSpring) (same springs, masses, gravity, drag, classic wind and
    /// fixed pins), for its own integrator. `None` for any other scene.
    ///
    /// # Errors (inside the `Some`)
    /// [`SceneErrorKind::Unsupported`] for what the baseline cannot represent: pins with a prescribed
    /// motion or a release time, a start away from the rest mesh, a wind other than `classic`, clamps.
    pub fn baseline(&self) -> Option<Result<drape_springs::MassSpring, SceneError>> {
        let [EnergySpec::Springs { params }] = self.spec.energies.as_slice() else {
            return None;
        };
        Some(self.build_baseline(params))
    }

    fn build_baseline(
        &self,
        params: &drape_springs::SpringParams,
    ) -> Result<drape_springs::MassSpring, SceneError> {
        // the place of the offending value in the scene text: `path` as Doc::offset_of takes it
        let doc = Doc::new(&self.name, &self.text);
        let unsupported_at = |path: &[&str], key: &str, why: &str| {
            doc.error_at(
                doc.offset_of(path),
                SceneErrorKind::Unsupported {
                    key: key.to_string(),
                    why: why.to_string(),
                },
            )
        };
        let unsupported = |key: &str, why: &str| unsupported_at(&[key], key, why);
        let first = |f: &dyn Fn(&spec::PinSpec) -> bool| {
            self.spec.pins.iter().position(f).unwrap_or(0).to_string()
        };
        let other = |e: drape_springs::SpringError| {
            SceneError::new(
                self.name.clone(),
                None,
                SceneErrorKind::Model {
                    message: format!("mass-spring baseline: {e}"),
                },
            )
        };
        if !self.spec.clamps.is_empty() {
            return Err(unsupported(
                "clamp",
                "the mass-spring baseline has no bending to clamp; use [[pin]]",
            ));
        }
        if self.spec.pins.iter().any(|p| p.release_at.is_some()) {
            let k = first(&|p| p.release_at.is_some());
            return Err(unsupported_at(
                &["pin", &k, "release_at"],
                "pin",
                "the mass-spring baseline holds its pins for the whole run; remove `release_at`",
            ));
        }
        if self
            .spec
            .pins
            .iter()
            .any(|p| p.components != drape_integrate::Components::ALL)
        {
            let k = first(&|p| p.components != drape_integrate::Components::ALL);
            return Err(unsupported_at(
                &["pin", &k, "components"],
                "pin.components",
                "the mass-spring baseline pins whole vertices; remove `components` (hold x, y and z)",
            ));
        }
        if !self.spec.symmetries.is_empty() {
            return Err(unsupported(
                "symmetry",
                "the mass-spring baseline has no mirror planes; model the whole cloth",
            ));
        }
        if !self.spec.point_forces.is_empty() {
            return Err(unsupported(
                "force",
                "the mass-spring baseline has no point loads; remove [[force]] or use gravity",
            ));
        }
        if self.spec.initial_positions != spec::InitialPositions::Rest {
            return Err(unsupported_at(
                &["initial"],
                "initial",
                "the mass-spring baseline starts at the rest mesh; remove `initial.positions` / \
                 `initial.random`",
            ));
        }
        let mut pinned = Vec::new();
        for pin in self.model.pins().pins() {
            if pin.motion != drape_integrate::Motion::Fixed {
                let k = first(&|p| p.motion != spec::MotionSpec::default());
                return Err(unsupported_at(
                    &["pin", &k],
                    "pin",
                    "the mass-spring baseline holds pins fixed; remove `velocity` / `rotate`",
                ));
            }
            pinned.push(pin.vertex);
        }
        let springs = build::baseline_springs(&self.spec, &self.mesh, params).map_err(other)?;
        let masses = match self.spec.mass {
            MassSpec::Density(d) => drape_springs::Masses::lumped(&self.mesh, d),
            MassSpec::PerVertex(m) => drape_springs::Masses::uniform(self.mesh.num_vertices(), m),
        }
        .map_err(other)?;
        let mut system = drape_springs::MassSpring::new(springs, masses).map_err(other)?;
        if let Some(g) = self.spec.load.gravity {
            system = system.with_gravity(g).map_err(other)?;
        }
        system = system.with_drag(self.spec.load.drag).map_err(other)?;
        match self.spec.load.wind {
            None => {}
            Some(WindSpec::Classic { scale }) => {
                system = system.with_wind(drape_springs::ClassicWind { amplitude: scale })
            }
            Some(_) => {
                return Err(unsupported_at(
                    &["load", "wind"],
                    "load.wind",
                    "the mass-spring baseline has only the classic wind",
                ));
            }
        }
        system.with_pins(&pinned).map_err(other)
    }
}

/// The integrator of a solve spec, `None` for static.
fn integrator(solve: &SolveSpec) -> Option<Box<dyn Integrator>> {
    use drape_integrate::{BackwardEuler, BaraffWitkin, Bdf2, ForwardEuler, SymplecticEuler};
    let newton = newton_params(&solve.newton, drape_integrate::NewtonParams::default());
    Some(match solve.kind {
        SolveKind::Static => return None,
        SolveKind::ForwardEuler => Box::new(ForwardEuler),
        SolveKind::SymplecticEuler => Box::new(SymplecticEuler),
        SolveKind::BackwardEuler => Box::new(BackwardEuler::new(newton)),
        SolveKind::BaraffWitkin => Box::new(BaraffWitkin::new(baraff_witkin_params(&solve.newton))),
        SolveKind::Bdf2 => Box::new(Bdf2::new(newton)),
    })
}

/// Baraff-Witkin's parameters from a scene's `[solve]` keys: `projection` and `solver` as given, the
/// projection defaulting to drape-integrate's [`LinearParams`] default (`clamp`: one linear solve with an
/// indefinite matrix has no descent guarantee), not to Newton's `none`.
pub fn baraff_witkin_params(spec: &NewtonSpec) -> drape_integrate::LinearParams {
    let defaults = drape_integrate::LinearParams::default();
    let newton = newton_params(spec, drape_integrate::NewtonParams::default());
    drape_integrate::LinearParams {
        projection: if spec.projection.is_some() {
            newton.projection
        } else {
            defaults.projection
        },
        solver: newton.solver,
        ordering: newton.ordering,
        ..defaults
    }
}

/// `base` with the scene's Newton overrides.
pub fn newton_params(
    spec: &NewtonSpec,
    base: drape_integrate::NewtonParams,
) -> drape_integrate::NewtonParams {
    let mut p = base;
    if let Some(n) = spec.max_iterations {
        p.max_iterations = n;
    }
    if let Some(t) = spec.tolerance {
        p.gradient_tolerance = t;
    }
    if let Some(t) = spec.step_tolerance {
        p.step_tolerance = t;
    }
    if let Some(pr) = spec.projection {
        p.projection = match pr {
            ProjectionSpec::None => drape_forces::Projection::None,
            ProjectionSpec::Clamp => drape_forces::Projection::Clamp,
            ProjectionSpec::Abs => drape_forces::Projection::Abs,
            ProjectionSpec::OutOfPlane => drape_forces::Projection::OutOfPlane,
        };
    }
    if let Some(o) = spec.ordering {
        p.ordering = o;
    }
    if let Some(s) = spec.solver {
        p.solver = match s {
            LinearSolverSpec::Cholesky => drape_integrate::SolverKind::Cholesky,
            LinearSolverSpec::ReusedCholesky => drape_integrate::SolverKind::REUSED_CHOLESKY,
            LinearSolverSpec::Cg => drape_integrate::SolverKind::ConjugateGradient {
                tolerance: 1e-10,
                max_iterations: 10_000,
            },
            LinearSolverSpec::Pcg => {
                let drape_integrate::SolverKind::Pcg {
                    preconditioner,
                    max_iterations,
                    forcing_max,
                    reuse_iterations,
                } = drape_integrate::SolverKind::PCG
                else {
                    unreachable!("SolverKind::PCG is a Pcg")
                };
                drape_integrate::SolverKind::Pcg {
                    preconditioner: spec.preconditioner.unwrap_or(preconditioner),
                    max_iterations: spec.pcg_max_iterations.unwrap_or(max_iterations),
                    forcing_max,
                    reuse_iterations: spec.pcg_reuse_iterations.unwrap_or(reuse_iterations),
                }
            }
            LinearSolverSpec::Auto => drape_integrate::SolverKind::Auto {
                memory_budget: spec.memory_budget.map(|gb| gb * 1e9),
            },
        };
    }
    p
}
