//! The validated scene: what the TOML file says, every key checked, before any mesh or term is built.
//! docs/scene-format.md documents every key read here.

use std::f64::consts::TAU;
use std::ops::Range;
use std::path::PathBuf;

use drape_energy::{BaraffWitkin, MidedgeFormulation, PlaneStress, RestFrame};
use drape_integrate::{Components, Ordering};
use drape_mesh::io::VtuFormat;
use drape_mesh::{Cylinder, Diagonal, Grid, Plane, Sphere};
use drape_springs::{FamilyParams, SpringParams};
use nalgebra::Vector3;
use toml::de::DeTable;

use crate::doc::{Doc, Table, Value};
use crate::error::{SceneError, SceneErrorKind};
use crate::obstacle::{self, ContactSpec, ObstacleSpec};
use crate::predicate::Predicate;

/// Where the mesh comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshSource {
    /// `mesh.grid`.
    Grid(Grid),
    /// `mesh.cylinder`.
    Cylinder(Cylinder),
    /// `mesh.sphere`.
    Sphere(Sphere),
    /// `mesh.obj`, resolved against the scene file's folder, and where the path is written in the file
    /// (so an error in the OBJ points at it).
    Obj(PathBuf, Range<usize>),
}

/// How vertex masses are given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MassSpec {
    /// `mass.density`: kg/m^2, lumped (each triangle's mass split equally over its vertices).
    Density(f64),
    /// `mass.per_vertex`: kg, the same for every vertex.
    PerVertex(f64),
}

/// How every elastic term is differentiated (`forces`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ForcesMethod {
    /// `"ad"`: automatic differentiation, in the term's reduced coordinates where it has them.
    #[default]
    Ad,
    /// `"one-ring-fd"`: one-ring central finite differences.
    OneRingFd,
}

/// A membrane law's constants: from the plate, or explicit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MembraneConstants {
    /// `young`, `poisson`, `thickness`.
    Plate(PlaneStress),
    /// `lambda`, `mu`: `h lambda*`, `h mu` in N/m.
    Lame { lambda: f64, mu: f64 },
}

/// Discrete-shells membrane constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DsConstants {
    /// Matched to plane stress (needs `poisson >= 1/3`).
    Plate(PlaneStress),
    /// `k_length`, `k_area` (N/m).
    Explicit { k_length: f64, k_area: f64 },
}

/// A bending stiffness: the plate's `k = D/6`, or explicit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BendingStiffness {
    /// `young`, `poisson`, `thickness`: `k = E h^3 / (72 (1 - nu^2))`.
    Plate(PlaneStress),
    /// `stiffness` (N m).
    Explicit(f64),
}

/// One `[[energy]]` entry.
#[derive(Clone, Debug, PartialEq)]
pub enum EnergySpec {
    Stvk {
        constants: MembraneConstants,
        rest: RestFrame,
    },
    NeoHookean {
        constants: MembraneConstants,
        rest: RestFrame,
    },
    DsMembrane {
        constants: DsConstants,
        rest: RestFrame,
    },
    BaraffWitkin {
        law: BaraffWitkin,
    },
    Hinge {
        stiffness: BendingStiffness,
    },
    QuadraticBending {
        stiffness: BendingStiffness,
    },
    /// `midedge-bending`: the midedge-director shell (`young`, `poisson`, `thickness`, `formulation`).
    MidedgeBending {
        material: PlaneStress,
        formulation: MidedgeFormulation,
    },
    Springs {
        params: SpringParams,
    },
}

impl EnergySpec {
    /// The kind, as the scene names it.
    pub fn kind(&self) -> &'static str {
        match self {
            EnergySpec::Stvk { .. } => "stvk",
            EnergySpec::NeoHookean { .. } => "neo-hookean",
            EnergySpec::DsMembrane { .. } => "ds-membrane",
            EnergySpec::BaraffWitkin { .. } => "baraff-witkin",
            EnergySpec::Hinge { .. } => "hinge",
            EnergySpec::QuadraticBending { .. } => "quadratic-bending",
            EnergySpec::MidedgeBending { .. } => "midedge-bending",
            EnergySpec::Springs { .. } => "springs",
        }
    }
}

/// A named grid corner or side, by world axes (0 = x, 1 = y, 2 = z); resolved against the grid's plane
/// when the mesh is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridPlace {
    /// `corners = ["x0y1"]`: where axis `axes[k]` is at its low (`false`) or high (`true`) end.
    Corner { axes: [usize; 2], high: [bool; 2] },
    /// `edges = ["x0"]`: every vertex where `axis` is at its low or high end.
    Side { axis: usize, high: bool },
}

/// How a `[[pin]]` or `[[clamp]]` selects vertices.
#[derive(Clone, Debug, PartialEq)]
pub enum Selector {
    /// `where = "..."`.
    Where(Predicate),
    /// `vertices = [...]`.
    Vertices(Vec<u32>),
    /// `corners = [...]` or `edges = [...]` of a grid mesh.
    Grid(Vec<GridPlace>),
}

/// A selection with where it was written, for errors found once the mesh exists.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectionSpec {
    pub selector: Selector,
    /// The key path, e.g. `pin[0].where`.
    pub key: String,
    /// Span of the selecting value.
    pub span: Range<usize>,
}

/// A pin's or an obstacle's prescribed rigid motion (drape-mesh's [`Motion`](drape_mesh::Motion)).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum MotionSpec {
    #[default]
    Fixed,
    /// `velocity = [..]` (m/s).
    Translate(Vector3<f64>),
    /// `rotate = { axis, centre, angular_velocity }`.
    Rotate {
        axis: Vector3<f64>,
        centre: Vector3<f64>,
        angular_velocity: f64,
    },
}

/// One `[[pin]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct PinSpec {
    pub selection: SelectionSpec,
    /// `components = ["x", "y"]`: the coordinates held (all three by default).
    pub components: Components,
    pub motion: MotionSpec,
    /// `release_at = T` (s): the pin lets go of its vertices at `T` (drape-integrate
    /// [`Pins::with_release_times`](drape_integrate::Pins::with_release_times)).
    pub release_at: Option<f64>,
}

/// One `[[symmetry]]`: the selected vertices lie on a mirror plane normal to coordinate axis `axis`
/// (0, 1, 2 for x, y, z); they are held in that coordinate, and a midedge shell's boundary edges on the
/// plane continue as their mirror image (no rotation about them).
#[derive(Clone, Debug, PartialEq)]
pub struct SymmetrySpec {
    pub selection: SelectionSpec,
    pub axis: usize,
}

/// One `[[force]]`: a dead load `force` (N) on each selected vertex, scaled with gravity by load stepping.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceSpec {
    pub selection: SelectionSpec,
    /// The force on each selected vertex (N).
    pub force: Vector3<f64>,
}

/// A seeded random start of `[initial] random`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RandomStart {
    /// `kind = "perturb"`: rest positions plus independent uniform noise in `[-A, A]` per coordinate.
    Perturb,
    /// `kind = "box"`: every free vertex uniformly in the cube of side `A` centred on the rest centroid.
    Box,
}

/// Where the positions at `t = 0` come from (`[initial]`).
#[derive(Clone, Debug, PartialEq, Default)]
pub enum InitialPositions {
    /// The rest mesh (the default).
    #[default]
    Rest,
    /// `positions = "file.obj"`: the vertices of an OBJ file with the mesh's vertex count and triangles.
    File {
        /// The path, resolved against the scene's folder.
        path: std::path::PathBuf,
        /// Span of the value, for errors found when the file is read.
        span: Range<usize>,
    },
    /// `random = { kind, amplitude, seed }`.
    Random {
        kind: RandomStart,
        /// A (m): the noise amplitude (perturb) or the cube's side (box).
        amplitude: f64,
        /// The seed of the generator (SplitMix64, the same stream on every platform).
        seed: u64,
    },
}

/// The wind field of `load.wind`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WindSpec {
    /// `kind = "classic"`: the tutorial's per-vertex field, `scale` in N.
    Classic { scale: f64 },
    /// `kind = "constant"`: a uniform traction `force_per_area` (Pa).
    Constant { force_per_area: Vector3<f64> },
    /// `kind = "aerodynamic"`: per-triangle drag and lift.
    Aerodynamic {
        air_velocity: Vector3<f64>,
        density: f64,
        drag_coefficient: f64,
        lift_coefficient: f64,
    },
}

/// `[load]`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LoadSpec {
    /// m/s^2; `None` for no gravity.
    pub gravity: Option<Vector3<f64>>,
    /// Air drag `a` (N s/m per vertex, force `-a v`); 0 for none.
    pub drag: f64,
    pub wind: Option<WindSpec>,
}

/// Which solver a scene asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveKind {
    Static,
    ForwardEuler,
    SymplecticEuler,
    BackwardEuler,
    BaraffWitkin,
    Bdf2,
}

impl SolveKind {
    /// The names a scene uses, in the order of the variants.
    pub const NAMES: [&'static str; 6] = [
        "static",
        "forward-euler",
        "symplectic-euler",
        "backward-euler",
        "baraff-witkin",
        "bdf2",
    ];

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// Whether the kind solves Newton systems (static and the implicit integrators).
    pub fn is_implicit(self) -> bool {
        !matches!(self, SolveKind::ForwardEuler | SolveKind::SymplecticEuler)
    }
}

/// `solve.projection`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ProjectionSpec {
    None,
    #[default]
    Clamp,
    Abs,
    /// `"out-of-plane"`: [`drape_forces::Projection::OutOfPlane`].
    OutOfPlane,
}

/// `solve.solver`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LinearSolverSpec {
    #[default]
    Cholesky,
    Cg,
    /// Inexact Newton on a reused factor ([`drape_integrate::SolverKind::ReusedCholesky`]).
    ReusedCholesky,
    /// Inexact Newton by preconditioned CG ([`drape_integrate::SolverKind::Pcg`]).
    Pcg,
    /// Cholesky or PCG by the predicted factor memory ([`drape_integrate::SolverKind::Auto`]).
    Auto,
}

/// Newton options of `[solve]`; `None` keeps drape-integrate's default.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct NewtonSpec {
    pub max_iterations: Option<usize>,
    /// Relative force-balance (gradient) tolerance.
    pub tolerance: Option<f64>,
    /// Relative step tolerance.
    pub step_tolerance: Option<f64>,
    pub projection: Option<ProjectionSpec>,
    pub solver: Option<LinearSolverSpec>,
    /// The Cholesky factor's ordering (`[solve] ordering`).
    pub ordering: Option<Ordering>,
    /// `solver = "pcg"`'s preconditioner.
    pub preconditioner: Option<drape_integrate::Preconditioner>,
    /// `solver = "pcg"`'s CG iteration limit per solve.
    pub pcg_max_iterations: Option<usize>,
    /// `solver = "pcg"`'s CG iterations on a held preconditioner factor before it is rebuilt.
    pub pcg_reuse_iterations: Option<usize>,
    /// `solver = "auto"`'s memory budget (GB, 1e9 bytes).
    pub memory_budget: Option<f64>,
}

/// `[solve]`: the solver, its time stepping and its Newton options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveSpec {
    pub kind: SolveKind,
    /// Time step (s); `None` for static.
    pub dt: Option<f64>,
    /// Number of steps (dynamic: `duration / dt` rounded up, or `steps`); 0 for static.
    pub steps: usize,
    /// Load steps of a static solve (the largest load increment is `1/load_steps`); `None` keeps
    /// drape-integrate's default (1: the full load first).
    pub load_steps: Option<usize>,
    /// `load_stepping = "adaptive"` (`Some(true)`, the default) or `"fixed"` (`Some(false)`).
    pub adaptive_load: Option<bool>,
    /// `linear = true`: a linear static analysis ([`drape_integrate::StaticParams::linear`]).
    pub linear: bool,
    pub newton: NewtonSpec,
}

impl SolveSpec {
    /// The simulated duration, `steps dt` (s); 0 for static.
    pub fn duration(&self) -> f64 {
        self.dt.map_or(0.0, |dt| dt * self.steps as f64)
    }
}

/// The point fields an output frame may carry (`contact-force`: the barrier and friction force, for a
/// scene with obstacles; drape run refuses it in a scene without).
pub const FIELDS: [&str; 4] = ["displacement", "velocity", "force", "contact-force"];

/// `[output]`.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSpec {
    /// Write a frame every `every` steps (and always the first and last).
    pub every: usize,
    /// Point fields, a subset of [`FIELDS`], in the order given.
    pub fields: Vec<String>,
    /// How the VTU files of a run (frames and final.vtu) store their arrays: `format = "ascii"`,
    /// `"binary"` (the default) or `"binary-zlib"` ([`VtuFormat::NAMES`]).
    pub format: VtuFormat,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            every: 1,
            fields: vec!["displacement".to_string()],
            format: VtuFormat::default(),
        }
    }
}

/// A whole scene, validated key by key.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSpec {
    pub description: Option<String>,
    pub mesh: MeshSource,
    /// `[mesh] uv_scale`: metres per UV unit, applied to the mesh's material coordinates (default 1; a
    /// pattern exported with UV normalised to `[0, 1]` needs its size here for `rest = "uv"`).
    pub uv_scale: f64,
    pub mass: MassSpec,
    pub forces: ForcesMethod,
    pub energies: Vec<EnergySpec>,
    pub pins: Vec<PinSpec>,
    pub clamps: Vec<SelectionSpec>,
    /// `[[symmetry]]`: mirror planes normal to a coordinate axis.
    pub symmetries: Vec<SymmetrySpec>,
    /// `[[force]]`: point loads.
    pub point_forces: Vec<ForceSpec>,
    pub load: LoadSpec,
    pub initial_velocity: Vector3<f64>,
    /// `[initial] positions` or `random`: the positions at `t = 0` (the rest mesh by default).
    pub initial_positions: InitialPositions,
    pub solve: SolveSpec,
    pub output: OutputSpec,
    /// `[[obstacle]]`: planes, spheres and fixed surfaces the cloth cannot pass.
    pub obstacles: Vec<ObstacleSpec>,
    /// `[contact]`: the barrier's parameters; `Some` exactly when the scene has an obstacle.
    pub contact: Option<ContactSpec>,
}

/// The largest number of cells a generated mesh may have (a typo must not allocate gigabytes).
const MAX_CELLS: usize = 1 << 24;

const TOP: &[&str] = &[
    "description",
    "mesh",
    "mass",
    "forces",
    "energy",
    "pin",
    "clamp",
    "symmetry",
    "force",
    "load",
    "initial",
    "solve",
    "output",
    "obstacle",
    "contact",
    "reference",
    "variant",
];

pub(crate) const ENERGY_KINDS: [&str; 8] = [
    "stvk",
    "neo-hookean",
    "ds-membrane",
    "baraff-witkin",
    "hinge",
    "quadratic-bending",
    "midedge-bending",
    "springs",
];

/// Parses and validates the scene text.
pub(crate) fn parse(doc: &Doc<'_>, base_dir: &std::path::Path) -> Result<SceneSpec, SceneError> {
    let root = DeTable::parse(doc.text).map_err(|e| {
        doc.error_at(
            e.span().map(|s| s.start),
            SceneErrorKind::Syntax {
                message: e.message().trim().to_string(),
            },
        )
    })?;
    let top = Table::new(doc, root.get_ref(), 0..0, "");
    top.check_keys(TOP)?;
    let description = top
        .get("description")
        .map(|v| v.str().map(str::to_string))
        .transpose()?;
    let mesh_table = top
        .req(
            "mesh",
            "add a [mesh] table with one of grid, cylinder, sphere or obj",
        )?
        .table()?;
    let mesh = parse_mesh(&mesh_table, base_dir)?;
    let uv_scale = check(
        &mesh_table,
        "uv_scale",
        |s| s > 0.0 && s.is_finite(),
        "a length > 0: metres per UV unit (1, the default, reads UV as metres)",
    )?
    .unwrap_or(1.0);
    let mass = parse_mass(
        &top.req(
            "mass",
            "add [mass] with `density` (kg/m^2) or `per_vertex` (kg)",
        )?
        .table()?,
    )?;
    let forces = match top.get("forces") {
        None => ForcesMethod::Ad,
        Some(v) => match v.name("forces method", &["ad", "one-ring-fd"])? {
            "ad" => ForcesMethod::Ad,
            _ => ForcesMethod::OneRingFd,
        },
    };
    let mut energies = Vec::new();
    if let Some(v) = top.get("energy") {
        for item in array_of_tables(&v)? {
            energies.push(parse_energy(&item, &mesh)?);
        }
    }
    let mut pins = Vec::new();
    if let Some(v) = top.get("pin") {
        for item in array_of_tables(&v)? {
            pins.push(parse_pin(&item)?);
        }
    }
    let mut clamps = Vec::new();
    if let Some(v) = top.get("clamp") {
        for item in array_of_tables(&v)? {
            item.check_keys(&["where", "vertices", "corners", "edges"])?;
            clamps.push(parse_selection(&item)?);
        }
    }
    let mut symmetries = Vec::new();
    if let Some(v) = top.get("symmetry") {
        for item in array_of_tables(&v)? {
            item.check_keys(&["where", "vertices", "corners", "edges", "normal"])?;
            let selection = parse_selection(&item)?;
            let axis = match item
                .req(
                    "normal",
                    "the mirror plane's normal axis: normal = \"x\", \"y\" or \"z\"",
                )?
                .name("symmetry normal", &["x", "y", "z"])?
            {
                "x" => 0,
                "y" => 1,
                _ => 2,
            };
            symmetries.push(SymmetrySpec { selection, axis });
        }
    }
    let mut point_forces = Vec::new();
    if let Some(v) = top.get("force") {
        for item in array_of_tables(&v)? {
            item.check_keys(&["where", "vertices", "corners", "edges", "force"])?;
            let selection = parse_selection(&item)?;
            let fv = item.req(
                "force",
                "the force on each selected vertex, e.g. force = [0, 0, -1] (N)",
            )?;
            let force = fv.vec3()?;
            point_forces.push(ForceSpec { selection, force });
        }
    }
    let load = match top.get("load") {
        None => LoadSpec::default(),
        Some(v) => parse_load(&v.table()?)?,
    };
    let (initial_velocity, initial_positions) = match top.get("initial") {
        None => (Vector3::zeros(), InitialPositions::Rest),
        Some(v) => parse_initial(&v.table()?, base_dir)?,
    };
    let solve = parse_solve(
        &top.req(
            "solve",
            "add [solve] with `kind` = static, forward-euler, symplectic-euler, backward-euler, \
             baraff-witkin or bdf2",
        )?
        .table()?,
    )?;
    let explicit = !solve.kind.is_implicit();
    if explicit
        && energies
            .iter()
            .any(|e| matches!(e, EnergySpec::MidedgeBending { .. }))
    {
        let kind_v = top
            .get("solve")
            .expect("parsed above")
            .table()?
            .get("kind")
            .expect("parsed above");
        return Err(doc.error(
            &kind_v.span(),
            SceneErrorKind::Unsupported {
                key: kind_v.key.clone(),
                why: format!(
                    "`{}` with midedge-bending: the directors carry no mass, so an explicit step has no \
                     acceleration for them; use backward-euler, bdf2 or baraff-witkin (they solve for the \
                     directors with the positions), or hinge bending",
                    solve.kind.name()
                ),
            },
        ));
    }
    let obstacles = obstacle::parse_obstacles(&top, base_dir)?;
    let contact = obstacle::parse_contact(&top, &obstacles)?;
    obstacle::check_with_solve(&top, &obstacles, &solve, forces)?;
    let output = match top.get("output") {
        None => OutputSpec::default(),
        Some(v) => parse_output(&v.table()?)?,
    };
    check_study_keys(&top)?;
    Ok(SceneSpec {
        description,
        mesh,
        uv_scale,
        mass,
        forces,
        energies,
        pins,
        clamps,
        symmetries,
        point_forces,
        load,
        initial_velocity,
        initial_positions,
        solve,
        output,
        obstacles,
        contact,
    })
}

/// `[reference]` and `[[variant]]`, read by `drape converge` (docs/converge.md) and ignored by a run:
/// checked here only for their shape, so a typo is caught by `drape run` and `drape check` too.
/// `[reference]` takes `value` (a number, or three numbers for a vertex probe) and `probe` (a string);
/// each `[[variant]]` takes a `name` (string) and tables of top-level keys merged over the scene.
fn check_study_keys(top: &Table<'_, '_>) -> Result<(), SceneError> {
    if let Some(v) = top.get("reference") {
        let t = v.table()?;
        t.check_keys(&["value", "probe"])?;
        if let Some(value) = t.get("value")
            && value.f64().is_err()
        {
            value.numbers::<3>()?;
        }
        if let Some(probe) = t.get("probe") {
            probe.str()?;
        }
    }
    if let Some(v) = top.get("variant") {
        let allowed: Vec<&str> = TOP
            .iter()
            .copied()
            .filter(|k| !["reference", "variant"].contains(k))
            .chain(["name"])
            .collect();
        for item in array_of_tables(&v)? {
            item.check_keys(&allowed)?;
            item.req(
                "name",
                "a name for the variant, e.g. name = \"backward Euler\"",
            )?
            .str()?;
        }
    }
    Ok(())
}

/// `[[name]]` entries (an array of tables).
pub(crate) fn array_of_tables<'d, 'a>(v: &Value<'d, 'a>) -> Result<Vec<Table<'d, 'a>>, SceneError> {
    let items = v
        .array()
        .map_err(|_| v.wrong_type("an array of tables (write each entry as [[...]])"))?;
    items.iter().map(|i| i.table()).collect()
}

// ---------------------------------------------------------------------------------------------------
// Ranges
// ---------------------------------------------------------------------------------------------------

pub(crate) fn positive(
    t: &Table<'_, '_>,
    key: &str,
    unit: &str,
) -> Result<Option<f64>, SceneError> {
    check(
        t,
        key,
        |v| v > 0.0,
        &format!("a finite number > 0 ({unit})"),
    )
}

pub(crate) fn non_negative(
    t: &Table<'_, '_>,
    key: &str,
    unit: &str,
) -> Result<Option<f64>, SceneError> {
    check(
        t,
        key,
        |v| v >= 0.0,
        &format!("a finite number >= 0 ({unit})"),
    )
}

pub(crate) fn check(
    t: &Table<'_, '_>,
    key: &str,
    ok: impl Fn(f64) -> bool,
    allowed: &str,
) -> Result<Option<f64>, SceneError> {
    let Some(v) = t.get(key) else { return Ok(None) };
    let x = v.f64()?;
    if ok(x) {
        Ok(Some(x))
    } else {
        Err(v.out_of_range(x, allowed))
    }
}

pub(crate) fn req_positive(
    t: &Table<'_, '_>,
    key: &str,
    unit: &str,
    hint: &str,
) -> Result<f64, SceneError> {
    positive(t, key, unit)?.ok_or_else(|| t.missing(key, hint))
}

pub(crate) fn count(
    t: &Table<'_, '_>,
    key: &str,
    min: usize,
    max: usize,
) -> Result<Option<usize>, SceneError> {
    let Some(v) = t.get(key) else { return Ok(None) };
    let n = v.usize()?;
    if (min..=max).contains(&n) {
        Ok(Some(n))
    } else {
        Err(v.out_of_range(n, &format!("an integer in {min}..={max}")))
    }
}

// ---------------------------------------------------------------------------------------------------
// Mesh and mass
// ---------------------------------------------------------------------------------------------------

fn parse_mesh(t: &Table<'_, '_>, base_dir: &std::path::Path) -> Result<MeshSource, SceneError> {
    let sources = ["grid", "cylinder", "sphere", "obj"];
    t.check_keys(&["grid", "cylinder", "sphere", "obj", "uv_scale"])?;
    let which = t
        .one_of(&sources, "give exactly one mesh source")?
        .ok_or_else(|| t.missing("grid", "give one of grid, cylinder, sphere or obj"))?;
    let v = t.get(which).expect("present");
    match which {
        "grid" => {
            let g = v.table()?;
            g.check_keys(&["size", "cells", "diagonal", "plane", "origin"])?;
            let size_v = g.req(
                "size",
                "the grid's side lengths, e.g. size = [1.0, 1.0] (m)",
            )?;
            let size = size_v.numbers::<2>()?;
            if !size.iter().all(|s| *s > 0.0) {
                return Err(size_v.out_of_range(format!("{size:?}"), "two lengths > 0 (m)"));
            }
            let cells_v = g.req("cells", "the cell counts, e.g. cells = [16, 16]")?;
            let cells = cells_v.counts::<2>()?;
            if !cells.iter().all(|&c| (1..=100_000).contains(&c)) || cells[0] * cells[1] > MAX_CELLS
            {
                return Err(cells_v.out_of_range(
                    format!("{cells:?}"),
                    "two counts in 1..=100000 with at most 2^24 cells in all",
                ));
            }
            let diagonal = match g.get("diagonal") {
                None => Diagonal::IJ,
                Some(d) => {
                    match d.name("grid diagonal", &["ij", "ji", "alternating", "crossed"])? {
                        "ij" => Diagonal::IJ,
                        "ji" => Diagonal::JI,
                        "alternating" => Diagonal::Alternating,
                        _ => Diagonal::Crossed,
                    }
                }
            };
            let plane = match g.get("plane") {
                None => Plane::XY,
                Some(p) => match p.name("grid plane", &["xy", "xz", "yz"])? {
                    "xy" => Plane::XY,
                    "xz" => Plane::XZ,
                    _ => Plane::YZ,
                },
            };
            let origin = g
                .get("origin")
                .map(|o| o.vec3())
                .transpose()?
                .unwrap_or_else(Vector3::zeros);
            Ok(MeshSource::Grid(
                Grid::new(cells, size)
                    .plane(plane)
                    .diagonal(diagonal)
                    .origin(origin),
            ))
        }
        "cylinder" => {
            let c = v.table()?;
            c.check_keys(&[
                "radius",
                "length",
                "segments_around",
                "segments_along",
                "angle",
                "origin",
            ])?;
            let radius = req_positive(&c, "radius", "m", "the cylinder's radius (m)")?;
            let length = req_positive(&c, "length", "m", "the cylinder's length along z (m)")?;
            let around = count(&c, "segments_around", 1, 100_000)?
                .ok_or_else(|| c.missing("segments_around", "cells around the axis, e.g. 32"))?;
            let along = count(&c, "segments_along", 1, 100_000)?
                .ok_or_else(|| c.missing("segments_along", "cells along the axis, e.g. 16"))?;
            let angle = check(
                &c,
                "angle",
                |a| a > 0.0 && a <= TAU,
                "an angle in (0, 2 pi] radians (2 pi, the default, closes the tube)",
            )?
            .unwrap_or(TAU);
            if around * along > MAX_CELLS {
                let s = c.get("segments_along").expect("present");
                return Err(s.out_of_range(
                    along,
                    "at most 2^24 cells in all (segments_around x segments_along)",
                ));
            }
            if angle == TAU && around < 3 {
                let s = c.get("segments_around").expect("present");
                return Err(s.out_of_range(around, "at least 3 for a closed tube"));
            }
            let origin = c
                .get("origin")
                .map(|o| o.vec3())
                .transpose()?
                .unwrap_or_else(Vector3::zeros);
            Ok(MeshSource::Cylinder(
                Cylinder::panel(radius, length, angle, around, along).origin(origin),
            ))
        }
        "sphere" => {
            let s = v.table()?;
            s.check_keys(&["radius", "subdivisions", "centre"])?;
            let radius = req_positive(&s, "radius", "m", "the sphere's radius (m)")?;
            let sub = count(
                &s,
                "subdivisions",
                0,
                drape_mesh::MAX_SPHERE_SUBDIVISIONS as usize,
            )?
            .unwrap_or(3) as u32;
            let centre = s
                .get("centre")
                .map(|o| o.vec3())
                .transpose()?
                .unwrap_or_else(Vector3::zeros);
            Ok(MeshSource::Sphere(Sphere::new(radius, sub).centre(centre)))
        }
        _ => {
            let p = v.str()?;
            if p.is_empty() {
                return Err(v.out_of_range("\"\"", "a path to an OBJ file"));
            }
            Ok(MeshSource::Obj(base_dir.join(p), v.span()))
        }
    }
}

fn parse_mass(t: &Table<'_, '_>) -> Result<MassSpec, SceneError> {
    t.check_keys(&["density", "per_vertex"])?;
    match t.one_of(
        &["density", "per_vertex"],
        "give either an areal density or a vertex mass",
    )? {
        Some("density") => Ok(MassSpec::Density(
            positive(t, "density", "kg/m^2, mass per unit reference area")?.expect("present"),
        )),
        Some(_) => Ok(MassSpec::PerVertex(
            positive(t, "per_vertex", "kg")?.expect("present"),
        )),
        None => Err(t.missing("density", "give `density` (kg/m^2) or `per_vertex` (kg)")),
    }
}

// ---------------------------------------------------------------------------------------------------
// Energies
// ---------------------------------------------------------------------------------------------------

const PLATE: [&str; 3] = ["young", "poisson", "thickness"];

/// `young`, `poisson`, `thickness` if any is present (then all must be), range-checked.
fn plate(
    t: &Table<'_, '_>,
    kind: &'static str,
    min_poisson: f64,
) -> Result<Option<PlaneStress>, SceneError> {
    if !PLATE.iter().any(|k| t.has(k)) {
        return Ok(None);
    }
    let young = positive(t, "young", "Pa")?.ok_or_else(|| {
        t.missing(
            "young",
            "Young's modulus E (Pa) completes young, poisson, thickness",
        )
    })?;
    let poisson_allowed = if min_poisson > 0.0 {
        format!("{min_poisson:.4} <= poisson < 0.5 for {kind}")
    } else {
        "0 <= poisson < 0.5".to_string()
    };
    let poisson = check(
        t,
        "poisson",
        |nu| (min_poisson..0.5).contains(&nu),
        &poisson_allowed,
    )?
    .ok_or_else(|| {
        t.missing(
            "poisson",
            "Poisson's ratio nu in [0, 0.5) completes young, poisson, thickness",
        )
    })?;
    let thickness = positive(t, "thickness", "m")?.ok_or_else(|| {
        t.missing(
            "thickness",
            "the sheet thickness h (m) completes young, poisson, thickness",
        )
    })?;
    PlaneStress::new(kind, young, poisson, thickness)
        .map(Some)
        .map_err(|e| {
            t.doc.error(
                t.span(),
                SceneErrorKind::Term {
                    key: t.key("young"),
                    message: e.to_string(),
                },
            )
        })
}

/// The plate keys or the explicit ones, never both, one of the two required.
fn plate_or(
    t: &Table<'_, '_>,
    kind: &'static str,
    explicit: &[&str],
    min_poisson: f64,
) -> Result<Option<PlaneStress>, SceneError> {
    let p = plate(t, kind, min_poisson)?;
    if let (Some(_), Some(k)) = (p, explicit.iter().find(|k| t.has(k))) {
        return Err(t.conflict(
            k,
            "young",
            &format!(
                "give either young, poisson, thickness or {}, not both",
                explicit.join(", ")
            ),
        ));
    }
    if p.is_none() && !explicit.iter().any(|k| t.has(k)) {
        return Err(t.missing(
            "young",
            &format!(
                "{kind} takes young, poisson, thickness, or {}",
                explicit.join(", ")
            ),
        ));
    }
    Ok(p)
}

fn rest_frame(t: &Table<'_, '_>) -> Result<RestFrame, SceneError> {
    Ok(match t.get("rest") {
        None => RestFrame::Flattened,
        Some(v) => match v.name("rest frame", &["flattened", "uv"])? {
            "flattened" => RestFrame::Flattened,
            _ => RestFrame::Uv,
        },
    })
}

fn parse_energy(t: &Table<'_, '_>, mesh: &MeshSource) -> Result<EnergySpec, SceneError> {
    let kind_v = t.req(
        "kind",
        &format!("name the energy: one of {}", ENERGY_KINDS.join(", ")),
    )?;
    let kind = kind_v.name("energy kind", &ENERGY_KINDS)?;
    let keys: &[&str] = match kind {
        "stvk" | "neo-hookean" => &[
            "kind",
            "young",
            "poisson",
            "thickness",
            "lambda",
            "mu",
            "rest",
        ],
        "ds-membrane" => &[
            "kind",
            "young",
            "poisson",
            "thickness",
            "k_length",
            "k_area",
            "rest",
        ],
        "baraff-witkin" => &[
            "kind",
            "young",
            "poisson",
            "thickness",
            "k_u",
            "k_v",
            "k_s",
            "b_u",
            "b_v",
            "rest",
        ],
        "hinge" | "quadratic-bending" => &["kind", "young", "poisson", "thickness", "stiffness"],
        "midedge-bending" => &["kind", "young", "poisson", "thickness", "formulation"],
        _ => &["kind", "structural", "shear", "bend"],
    };
    t.check_keys(keys)?;
    let need = |key: &str, what: &str| t.missing(key, what);
    Ok(match kind {
        "stvk" | "neo-hookean" => {
            let constants = match plate_or(t, kind, &["lambda", "mu"], 0.0)? {
                Some(p) => MembraneConstants::Plate(p),
                None => MembraneConstants::Lame {
                    lambda: non_negative(t, "lambda", "N/m, h lambda*")?
                        .ok_or_else(|| need("lambda", "h lambda* (N/m) completes lambda, mu"))?,
                    mu: positive(t, "mu", "N/m, h mu")?
                        .ok_or_else(|| need("mu", "h mu (N/m) completes lambda, mu"))?,
                },
            };
            let rest = rest_frame(t)?;
            if kind == "stvk" {
                EnergySpec::Stvk { constants, rest }
            } else {
                EnergySpec::NeoHookean { constants, rest }
            }
        }
        "ds-membrane" => {
            let constants = match plate_or(t, "ds-membrane", &["k_length", "k_area"], 1.0 / 3.0)? {
                Some(p) => DsConstants::Plate(p),
                None => DsConstants::Explicit {
                    k_length: non_negative(t, "k_length", "N/m")?
                        .ok_or_else(|| need("k_length", "the edge stiffness k_L (N/m)"))?,
                    k_area: non_negative(t, "k_area", "N/m")?
                        .ok_or_else(|| need("k_area", "the area stiffness k_A (N/m)"))?,
                },
            };
            EnergySpec::DsMembrane {
                constants,
                rest: rest_frame(t)?,
            }
        }
        "baraff-witkin" => {
            if let Some(v) = t.get("rest")
                && v.str()? != "uv"
            {
                return Err(v.out_of_range(
                    format!("\"{}\"", v.str()?),
                    "\"uv\" only: the Baraff-Witkin law needs the global material axes of UV",
                ));
            }
            let law = match plate_or(t, kind, &["k_u", "k_v", "k_s"], 0.0)? {
                Some(p) => BaraffWitkin::new(p),
                None => {
                    let k = |key: &str| {
                        non_negative(t, key, "N/m")?
                            .ok_or_else(|| need(key, "k_u, k_v, k_s (N/m) go together"))
                    };
                    BaraffWitkin::from_stiffness(k("k_u")?, k("k_v")?, k("k_s")?).map_err(|e| {
                        t.doc.error(
                            t.span(),
                            SceneErrorKind::Term {
                                key: t.key("k_u"),
                                message: e.to_string(),
                            },
                        )
                    })?
                }
            };
            let b_u = positive(t, "b_u", "rest stretch, 1 = unstretched")?.unwrap_or(1.0);
            let b_v = positive(t, "b_v", "rest stretch, 1 = unstretched")?.unwrap_or(1.0);
            let law = law.with_rest_stretch(b_u, b_v).map_err(|e| {
                t.doc.error(
                    t.span(),
                    SceneErrorKind::Term {
                        key: t.key("b_u"),
                        message: e.to_string(),
                    },
                )
            })?;
            EnergySpec::BaraffWitkin { law }
        }
        "hinge" | "quadratic-bending" => {
            let stiffness = match plate_or(t, kind, &["stiffness"], 0.0)? {
                Some(p) => BendingStiffness::Plate(p),
                None => BendingStiffness::Explicit(
                    positive(t, "stiffness", "N m; the plate value is D/6")?.expect("present"),
                ),
            };
            if kind == "hinge" {
                EnergySpec::Hinge { stiffness }
            } else {
                EnergySpec::QuadraticBending { stiffness }
            }
        }
        "midedge-bending" => {
            let material = plate_or(t, kind, &[], 0.0)?.ok_or_else(|| {
                need(
                    "young",
                    "midedge-bending takes young, poisson and thickness",
                )
            })?;
            let formulation = match t.get("formulation") {
                None => MidedgeFormulation::Tan,
                Some(v) => match v.name("midedge formulation", &["tan", "sin", "angle"])? {
                    "tan" => MidedgeFormulation::Tan,
                    "sin" => MidedgeFormulation::Sin,
                    _ => MidedgeFormulation::Angle,
                },
            };
            EnergySpec::MidedgeBending {
                material,
                formulation,
            }
        }
        _ => {
            let mut params = SpringParams::uniform(FamilyParams::new(0.0, 0.0));
            if !["structural", "shear", "bend"].iter().any(|k| t.has(k)) {
                return Err(need(
                    "structural",
                    "springs take structural, shear and bend = { stiffness, damping } families",
                ));
            }
            for (name, slot) in [
                ("structural", &mut params.structural),
                ("shear", &mut params.shear),
                ("bend", &mut params.bend),
            ] {
                let Some(v) = t.get(name) else { continue };
                let f = v.table()?;
                f.check_keys(&["stiffness", "damping"])?;
                let stiffness = non_negative(&f, "stiffness", "N/m")?.ok_or_else(|| {
                    f.missing("stiffness", "the family's spring stiffness k (N/m)")
                })?;
                let damping = non_negative(&f, "damping", "N s/m")?.unwrap_or(0.0);
                if damping != 0.0 {
                    return Err(f.doc.error(
                        &f.get("damping").expect("present").span(),
                        SceneErrorKind::Unsupported {
                            key: f.key("damping"),
                            why: "spring damping is a force of the mass-spring baseline, not an energy; \
                                  the energy pipeline cannot represent it. Set damping = 0 and use \
                                  [load] drag for air damping"
                                .to_string(),
                        },
                    ));
                }
                if name == "shear" && stiffness > 0.0 && !matches!(mesh, MeshSource::Grid(_)) {
                    return Err(f.doc.error(
                        &v.span(),
                        SceneErrorKind::Unsupported {
                            key: f.key("stiffness"),
                            why: "shear springs need the quad cells of a grid mesh; this mesh has none"
                                .to_string(),
                        },
                    ));
                }
                *slot = FamilyParams::new(stiffness, damping);
            }
            EnergySpec::Springs { params }
        }
    })
}

// ---------------------------------------------------------------------------------------------------
// Pins and clamps
// ---------------------------------------------------------------------------------------------------

fn parse_selection(t: &Table<'_, '_>) -> Result<SelectionSpec, SceneError> {
    let which = t
        .one_of(&["where", "vertices", "corners", "edges"], "select vertices one way per entry")?
        .ok_or_else(|| {
            t.missing(
                "where",
                "select vertices with where = \"...\", vertices = [...], corners = [...] or edges = [...]",
            )
        })?;
    let v = t.get(which).expect("present");
    let selector = match which {
        "where" => {
            let text = v.str()?;
            let p = Predicate::parse(text).map_err(|e| {
                // The predicate starts one character after the opening quote.
                let offset = v.span().start + 1 + e.offset;
                t.doc.error_at(
                    Some(offset),
                    SceneErrorKind::Predicate {
                        key: v.key.clone(),
                        column: e.offset + 1,
                        message: e.message,
                    },
                )
            })?;
            Selector::Where(p)
        }
        "vertices" => {
            let items = v.array()?;
            if items.is_empty() {
                return Err(t.doc.error(
                    &v.span(),
                    SceneErrorKind::EmptySelection {
                        key: v.key.clone(),
                        what: "vertex",
                        hint: "list at least one vertex id".to_string(),
                    },
                ));
            }
            let mut ids = Vec::with_capacity(items.len());
            for i in &items {
                let id = i.usize()?;
                ids.push(
                    u32::try_from(id).map_err(|_| i.out_of_range(id, "a vertex id below 2^32"))?,
                );
            }
            Selector::Vertices(ids)
        }
        _ => {
            let items = v.array()?;
            if items.is_empty() {
                return Err(t.doc.error(
                    &v.span(),
                    SceneErrorKind::EmptySelection {
                        key: v.key.clone(),
                        what: "grid place",
                        hint: format!("list at least one grid {which} name"),
                    },
                ));
            }
            let mut places = Vec::new();
            for i in &items {
                places.push(grid_place(i, which == "corners")?);
            }
            Selector::Grid(places)
        }
    };
    Ok(SelectionSpec {
        selector,
        key: v.key.clone(),
        span: v.span(),
    })
}

/// Corner names `a0b0`, `a1b0`, `a0b1`, `a1b1` and side names `a0`, `a1`, `b0`, `b1`, where `a`, `b`
/// are the grid's plane axes (`0` the low end, `1` the high end); whether the axes belong to the grid's
/// plane is checked when the mesh is built.
fn grid_place(v: &Value<'_, '_>, corner: bool) -> Result<GridPlace, SceneError> {
    let names: &[&'static str] = if corner {
        &[
            "x0y0", "x1y0", "x0y1", "x1y1", "x0z0", "x1z0", "x0z1", "x1z1", "y0z0", "y1z0", "y0z1",
            "y1z1",
        ]
    } else {
        &["x0", "x1", "y0", "y1", "z0", "z1"]
    };
    let name = v.name(if corner { "grid corner" } else { "grid edge" }, names)?;
    let b = name.as_bytes();
    let axis = |c: u8| (c - b'x') as usize;
    Ok(if corner {
        GridPlace::Corner {
            axes: [axis(b[0]), axis(b[2])],
            high: [b[1] == b'1', b[3] == b'1'],
        }
    } else {
        GridPlace::Side {
            axis: axis(b[0]),
            high: b[1] == b'1',
        }
    })
}

/// `[initial]`: `velocity`, and at most one of `positions` and `random`.
fn parse_initial(
    t: &Table<'_, '_>,
    base_dir: &std::path::Path,
) -> Result<(Vector3<f64>, InitialPositions), SceneError> {
    t.check_keys(&["velocity", "positions", "random"])?;
    let velocity = t
        .get("velocity")
        .map(|v| v.vec3())
        .transpose()?
        .unwrap_or_else(Vector3::zeros);
    let positions = match t.one_of(
        &["positions", "random"],
        "the initial positions come from a file or from a random start, not both",
    )? {
        None => InitialPositions::Rest,
        Some("positions") => {
            let v = t.get("positions").expect("present");
            let p = v.str()?;
            if p.is_empty() {
                return Err(v.out_of_range("\"\"", "a path to an OBJ file"));
            }
            InitialPositions::File {
                path: base_dir.join(p),
                span: v.span(),
            }
        }
        Some(_) => {
            let r = t.get("random").expect("present").table()?;
            r.check_keys(&["kind", "amplitude", "seed"])?;
            let kind = match r
                .req(
                    "kind",
                    "\"perturb\" (rest + noise) or \"box\" (crumpled in a cube)",
                )?
                .name("random start", &["perturb", "box"])?
            {
                "perturb" => RandomStart::Perturb,
                _ => RandomStart::Box,
            };
            let amplitude = req_positive(
                &r,
                "amplitude",
                "m",
                "the noise amplitude (perturb) or the cube's side (box), in m",
            )?;
            let seed = r.req("seed", "an integer seed, e.g. seed = 1")?.usize()? as u64;
            InitialPositions::Random {
                kind,
                amplitude,
                seed,
            }
        }
    };
    Ok((velocity, positions))
}

/// `components = ["x", "z"]`: a non-empty list of distinct coordinate names.
fn parse_components(t: &Table<'_, '_>) -> Result<Components, SceneError> {
    let Some(v) = t.get("components") else {
        return Ok(Components::ALL);
    };
    let items = v.array()?;
    if items.is_empty() {
        return Err(t.doc.error(
            &v.span(),
            SceneErrorKind::EmptySelection {
                key: v.key.clone(),
                what: "component",
                hint: "list the coordinates the pin holds, e.g. components = [\"z\"], or drop the key to \
                       hold all three"
                    .to_string(),
            },
        ));
    }
    let mut held = [false; 3];
    for i in &items {
        let c = match i.name("pin component", &["x", "y", "z"])? {
            "x" => 0,
            "y" => 1,
            _ => 2,
        };
        if held[c] {
            return Err(i.out_of_range(
                format!("\"{}\" twice", ["x", "y", "z"][c]),
                "each of \"x\", \"y\", \"z\" at most once",
            ));
        }
        held[c] = true;
    }
    Ok(Components::new(held[0], held[1], held[2]).expect("non-empty"))
}

/// The prescribed motion of a `[[pin]]` or an `[[obstacle]]`: `velocity = [..]` (m/s) or `rotate = { axis,
/// centre, angular_velocity }`, at most one; `what` names the entry in the conflict's hint (`"a pin"`).
pub(crate) fn parse_motion(t: &Table<'_, '_>, what: &str) -> Result<MotionSpec, SceneError> {
    Ok(
        match t.one_of(
            &["velocity", "rotate"],
            &format!("{what} moves one way: translate or rotate"),
        )? {
            None => MotionSpec::Fixed,
            Some("velocity") => MotionSpec::Translate(t.get("velocity").expect("present").vec3()?),
            Some(_) => {
                let r = t.get("rotate").expect("present").table()?;
                r.check_keys(&["axis", "centre", "angular_velocity"])?;
                let axis_v = r.req("axis", "the rotation axis direction, e.g. [0, 0, 1]")?;
                let axis = axis_v.vec3()?;
                if axis.norm() == 0.0 {
                    return Err(axis_v
                        .out_of_range(format!("{:?}", axis.as_slice()), "a non-zero direction"));
                }
                let centre = r
                    .get("centre")
                    .map(|c| c.vec3())
                    .transpose()?
                    .unwrap_or_else(Vector3::zeros);
                let angular_velocity = r
                    .req("angular_velocity", "rad/s, right-handed about the axis")?
                    .f64()?;
                MotionSpec::Rotate {
                    axis,
                    centre,
                    angular_velocity,
                }
            }
        },
    )
}

fn parse_pin(t: &Table<'_, '_>) -> Result<PinSpec, SceneError> {
    t.check_keys(&[
        "where",
        "vertices",
        "corners",
        "edges",
        "components",
        "velocity",
        "rotate",
        "release_at",
    ])?;
    let release_at = non_negative(t, "release_at", "s")?;
    let selection = parse_selection(t)?;
    let components = parse_components(t)?;
    let motion = parse_motion(t, "a pin")?;
    Ok(PinSpec {
        selection,
        components,
        motion,
        release_at,
    })
}

// ---------------------------------------------------------------------------------------------------
// Loads, solve, output
// ---------------------------------------------------------------------------------------------------

fn parse_load(t: &Table<'_, '_>) -> Result<LoadSpec, SceneError> {
    t.check_keys(&["gravity", "drag", "wind"])?;
    let gravity = t.get("gravity").map(|g| g.vec3()).transpose()?;
    let drag = non_negative(t, "drag", "N s/m per vertex")?.unwrap_or(0.0);
    let wind = match t.get("wind") {
        None => None,
        Some(w) => {
            let w = w.table()?;
            let kind = w
                .req("kind", "the wind field: classic, constant or aerodynamic")?
                .name("wind kind", &["classic", "constant", "aerodynamic"])?;
            Some(match kind {
                "classic" => {
                    w.check_keys(&["kind", "scale"])?;
                    let scale = w.opt_f64("scale")?.map_or(1.0, |s| s.0);
                    WindSpec::Classic { scale }
                }
                "constant" => {
                    w.check_keys(&["kind", "force_per_area"])?;
                    WindSpec::Constant {
                        force_per_area: w
                            .req(
                                "force_per_area",
                                "the traction vector (Pa), e.g. [0.0, 0.0, 0.5]",
                            )?
                            .vec3()?,
                    }
                }
                _ => {
                    w.check_keys(&[
                        "kind",
                        "air_velocity",
                        "density",
                        "drag_coefficient",
                        "lift_coefficient",
                    ])?;
                    WindSpec::Aerodynamic {
                        air_velocity: w
                            .req(
                                "air_velocity",
                                "the air velocity (m/s), e.g. [3.0, 0.0, 0.0]",
                            )?
                            .vec3()?,
                        density: non_negative(&w, "density", "kg/m^3")?.unwrap_or(1.2),
                        drag_coefficient: non_negative(&w, "drag_coefficient", "dimensionless")?
                            .unwrap_or(1.0),
                        lift_coefficient: non_negative(&w, "lift_coefficient", "dimensionless")?
                            .unwrap_or(0.3),
                    }
                }
            })
        }
    };
    Ok(LoadSpec {
        gravity,
        drag,
        wind,
    })
}

fn parse_solve(t: &Table<'_, '_>) -> Result<SolveSpec, SceneError> {
    let kind_v = t.req("kind", "the solver: static, forward-euler, symplectic-euler, backward-euler, baraff-witkin or bdf2")?;
    let kind = match kind_v.name("solve kind", &SolveKind::NAMES)? {
        "static" => SolveKind::Static,
        "forward-euler" => SolveKind::ForwardEuler,
        "symplectic-euler" => SolveKind::SymplecticEuler,
        "backward-euler" => SolveKind::BackwardEuler,
        "baraff-witkin" => SolveKind::BaraffWitkin,
        _ => SolveKind::Bdf2,
    };
    let newton_keys = [
        "max_iterations",
        "tolerance",
        "step_tolerance",
        "projection",
        "solver",
        "ordering",
        "preconditioner",
        "pcg_max_iterations",
        "pcg_reuse_iterations",
        "memory_budget",
    ];
    let mut keys: Vec<&str> = vec!["kind"];
    if kind == SolveKind::Static {
        keys.extend(["load_steps", "load_stepping", "linear"]);
    } else {
        keys.extend(["dt", "duration", "steps"]);
    }
    if kind.is_implicit() {
        keys.extend(newton_keys);
    }
    t.check_keys(&keys)?;
    let (dt, steps) = if kind == SolveKind::Static {
        (None, 0)
    } else {
        let dt = positive(t, "dt", "s")?
            .ok_or_else(|| t.missing("dt", "the time step (s), e.g. dt = 0.01"))?;
        let steps = match t.one_of(&["duration", "steps"], "give the run length once")? {
            Some("duration") => {
                let d = positive(t, "duration", "s")?.expect("present");
                let n = (d / dt - 1e-9).ceil().max(1.0);
                if n > 1e9 {
                    return Err(t
                        .get("duration")
                        .expect("present")
                        .out_of_range(d, "at most 1e9 time steps (duration / dt)"));
                }
                n as usize
            }
            Some(_) => count(t, "steps", 1, 1_000_000_000)?.expect("present"),
            None => {
                return Err(t.missing("duration", "the simulated time (s), or `steps`"));
            }
        };
        (Some(dt), steps)
    };
    let load_steps = count(t, "load_steps", 1, 10_000)?;
    let adaptive_load = t
        .get("load_stepping")
        .map(|v| {
            v.name("load stepping", &["adaptive", "fixed"])
                .map(|n| n == "adaptive")
        })
        .transpose()?;
    let newton = NewtonSpec {
        max_iterations: count(t, "max_iterations", 1, 100_000)?,
        tolerance: check(
            t,
            "tolerance",
            |v| v > 0.0 && v < 1.0,
            "a relative tolerance in (0, 1)",
        )?,
        step_tolerance: check(
            t,
            "step_tolerance",
            |v| v > 0.0 && v < 1.0,
            "a relative tolerance in (0, 1)",
        )?,
        projection: t
            .get("projection")
            .map(|v| {
                v.name("projection", &["none", "clamp", "abs", "out-of-plane"])
                    .map(|n| match n {
                        "none" => ProjectionSpec::None,
                        "clamp" => ProjectionSpec::Clamp,
                        "abs" => ProjectionSpec::Abs,
                        _ => ProjectionSpec::OutOfPlane,
                    })
            })
            .transpose()?,
        solver: t
            .get("solver")
            .map(|v| {
                v.name(
                    "linear solver",
                    &["cholesky", "reused-cholesky", "cg", "pcg", "auto"],
                )
                .map(|n| match n {
                    "cholesky" => LinearSolverSpec::Cholesky,
                    "reused-cholesky" => LinearSolverSpec::ReusedCholesky,
                    "pcg" => LinearSolverSpec::Pcg,
                    "auto" => LinearSolverSpec::Auto,
                    _ => LinearSolverSpec::Cg,
                })
            })
            .transpose()?,
        ordering: t
            .get("ordering")
            .map(|v| {
                v.name("ordering", &Ordering::NAMES)
                    .map(|n| Ordering::from_name(n).expect("one of Ordering::NAMES"))
            })
            .transpose()?,
        preconditioner: t
            .get("preconditioner")
            .map(|v| {
                v.name("preconditioner", &drape_integrate::Preconditioner::NAMES)
                    .map(|n| {
                        drape_integrate::Preconditioner::from_name(n)
                            .expect("one of Preconditioner::NAMES")
                    })
            })
            .transpose()?,
        pcg_max_iterations: count(t, "pcg_max_iterations", 1, 10_000_000)?,
        pcg_reuse_iterations: count(t, "pcg_reuse_iterations", 0, 10_000_000)?,
        memory_budget: check(
            t,
            "memory_budget",
            |v| v > 0.0 && v.is_finite(),
            "a positive number of gigabytes (1e9 bytes)",
        )?,
    };
    let linear = t
        .get("linear")
        .map(|v| v.bool())
        .transpose()?
        .unwrap_or(false);
    if linear {
        // a linear analysis is one solve with the exact tangent: nothing to step, project or iterate
        for key in [
            "load_steps",
            "load_stepping",
            "projection",
            "max_iterations",
            "tolerance",
            "step_tolerance",
        ] {
            if t.has(key) {
                return Err(t.conflict(
                    key,
                    "linear",
                    "linear = true is one solve with the exact tangent stiffness at rest (no load steps, \
                     projection or Newton iterations): remove this key, or drop linear = true for the nonlinear \
                     equilibrium",
                ));
            }
        }
    }
    let solver = newton.solver.unwrap_or_default();
    for (key, wants, hint) in [
        (
            "preconditioner",
            LinearSolverSpec::Pcg,
            "preconditioner chooses what solver = \"pcg\" preconditions with: add solver = \"pcg\", or \
             remove preconditioner",
        ),
        (
            "pcg_max_iterations",
            LinearSolverSpec::Pcg,
            "pcg_max_iterations limits solver = \"pcg\"'s CG: add solver = \"pcg\", or remove it",
        ),
        (
            "pcg_reuse_iterations",
            LinearSolverSpec::Pcg,
            "pcg_reuse_iterations bounds solver = \"pcg\"'s CG on a held preconditioner factor: add \
             solver = \"pcg\", or remove it",
        ),
        (
            "memory_budget",
            LinearSolverSpec::Auto,
            "memory_budget is what solver = \"auto\" weighs the Cholesky factor against: add solver = \
             \"auto\", or remove memory_budget",
        ),
    ] {
        if t.has(key) && solver != wants {
            return Err(t.conflict(key, "solver", hint));
        }
    }
    let unfactored_pcg =
        solver == LinearSolverSpec::Pcg && newton.preconditioner.is_some_and(|p| !p.factors());
    if newton.pcg_reuse_iterations.is_some() && unfactored_pcg {
        return Err(t.conflict(
            "pcg_reuse_iterations",
            "preconditioner",
            "pcg_reuse_iterations bounds CG on a held preconditioner factor, and this preconditioner \
             factors nothing: remove pcg_reuse_iterations, or use preconditioner = \"component-factor\"",
        ));
    }
    if newton.ordering.is_some() && unfactored_pcg {
        return Err(t.conflict(
            "ordering",
            "preconditioner",
            "ordering orders a sparse factor, and this preconditioner factors nothing: remove ordering, or \
             use preconditioner = \"component-factor\"",
        ));
    }
    if newton.ordering.is_some() && newton.solver == Some(LinearSolverSpec::Cg) {
        let v = t.get("ordering").expect("read above");
        return Err(v.error(SceneErrorKind::Conflict {
            key: "ordering".into(),
            other: "solver".into(),
            hint: "ordering orders the Cholesky factor, and solver = \"cg\" factors nothing: remove ordering, \
                   or use solver = \"cholesky\""
                .into(),
        }));
    }
    Ok(SolveSpec {
        kind,
        dt,
        steps,
        load_steps,
        adaptive_load,
        linear,
        newton,
    })
}

fn parse_output(t: &Table<'_, '_>) -> Result<OutputSpec, SceneError> {
    t.check_keys(&["every", "fields", "format"])?;
    let every = count(t, "every", 1, usize::MAX)?.unwrap_or(1);
    let format = match t.get("format") {
        None => VtuFormat::default(),
        Some(v) => {
            let name = v.name("output format", &VtuFormat::NAMES)?;
            VtuFormat::from_name(name).expect("one of VtuFormat::NAMES")
        }
    };
    let fields = match t.get("fields") {
        None => OutputSpec::default().fields,
        Some(v) => {
            let mut out: Vec<String> = Vec::new();
            for f in v.array()? {
                let name = f.name("output field", &FIELDS)?;
                if !out.iter().any(|o| o == name) {
                    out.push(name.to_string());
                }
            }
            out
        }
    };
    Ok(OutputSpec {
        every,
        fields,
        format,
    })
}
