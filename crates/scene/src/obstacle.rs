//! `[[obstacle]]` and `[contact]`: the obstacles a scene's cloth cannot pass and the parameters of the
//! barrier that keeps it out (docs/scene-format.md, "Obstacles" and "`[contact]`").
//!
//! The scene file's side of contact, in the two stages of the rest of the crate: [`parse_obstacles`],
//! [`parse_contact`] and [`check_with_solve`] validate the text into [`ObstacleSpec`]s and a
//! [`ContactSpec`] (every key by kind, with its line and the fix; nothing is read from disk), and
//! [`build_obstacles`] turns them into drape-contact's [`Obstacle`]s, reading a mesh obstacle's OBJ with
//! drape-mesh's strict reader exactly as `[mesh] obj` is read. Motions are the pins' ([`MotionSpec`], the
//! same keys and the same [`Motion`]), so an obstacle and a pin given the same `velocity` move alike.

use std::path::{Path, PathBuf};

use drape_contact::{ContactError, Obstacle};
use drape_mesh::{Motion, TriMesh};
use nalgebra::Vector3;

use crate::doc::{Doc, Table, closest};
use crate::error::{SceneError, SceneErrorKind};
use crate::spec::{
    ForcesMethod, MotionSpec, SceneSpec, SolveKind, SolveSpec, array_of_tables, check, count,
    non_negative, parse_motion, positive, req_positive,
};

/// One `[[obstacle]]`: a shape the cloth stays out of, its Coulomb coefficient and its scripted rigid
/// motion.
#[derive(Clone, Debug, PartialEq)]
pub struct ObstacleSpec {
    /// The shape, where it is at `t = 0`.
    pub kind: ObstacleKind,
    /// `friction`: the Coulomb coefficient `mu` between it and the cloth (>= 0; 0, the default, is
    /// frictionless).
    pub friction: f64,
    /// `velocity` or `rotate`, as a pin's: every point `p0` of the shape is at
    /// `Motion::position(p0, t)` at time `t` ([`MotionSpec::Fixed`] by default).
    pub motion: MotionSpec,
}

/// The shape of an `[[obstacle]]` (`kind`).
#[derive(Clone, Debug, PartialEq)]
pub enum ObstacleKind {
    /// `kind = "plane"`: the cloth stays on the side of the plane through `point` that `normal` points to.
    Plane {
        /// A point of the plane (m).
        point: Vector3<f64>,
        /// The side the cloth stays on (non-zero, finite; any length).
        normal: Vector3<f64>,
    },
    /// `kind = "sphere"`: the cloth stays outside the ball.
    Sphere {
        /// Its centre (m).
        centre: Vector3<f64>,
        /// Its radius (m, > 0).
        radius: f64,
    },
    /// `kind = "mesh"`: a fixed triangle surface, open or closed, repelling from both sides; each vertex
    /// `p` of the file is placed at `scale p + translate`.
    Mesh {
        /// The OBJ file, resolved against the scene's folder (read when the scene is built).
        obj: PathBuf,
        /// Added after scaling (m; default zero).
        translate: Vector3<f64>,
        /// Applied about the origin before `translate` (> 0; default 1).
        scale: f64,
    },
}

impl ObstacleKind {
    /// The kinds a scene names, as [`ObstacleKind::name`] gives them.
    pub const NAMES: [&'static str; 3] = ["plane", "sphere", "mesh"];

    /// The kind as the scene names it: `"plane"`, `"sphere"` or `"mesh"`.
    pub fn name(&self) -> &'static str {
        match self {
            ObstacleKind::Plane { .. } => "plane",
            ObstacleKind::Sphere { .. } => "sphere",
            ObstacleKind::Mesh { .. } => "mesh",
        }
    }
}

/// `[contact] stiffness`: the barrier stiffness `kappa`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum StiffnessSpec {
    /// `"auto"` (the default): IPC's initial value, which balances the barrier's gradient against the
    /// other forces within bounds set by the masses and `distance`, and its update rule, which doubles
    /// `kappa` while a pair closes in far below `distance` (drape-contact's `barrier` module).
    #[default]
    Auto,
    /// A fixed `kappa` (> 0, in ipctk's convention: the energy is `kappa` times barriers of squared
    /// distances).
    Value(f64),
}

/// `[contact]`: the barrier and friction parameters of a scene with obstacles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSpec {
    /// `distance`: the activation distance `d_hat` (m, > 0): a pair farther apart than
    /// `thickness + distance` feels nothing.
    pub distance: f64,
    /// `thickness`: the separation kept, `xi` (m, >= 0; default 0): the barrier is infinite at distance
    /// `xi`.
    pub thickness: f64,
    /// `stiffness`: `kappa`, `"auto"` by default.
    pub stiffness: StiffnessSpec,
    /// `friction_velocity`: `eps_v` (m/s, > 0; default 1e-3), the slip speed below which friction is
    /// smoothed from static to kinetic.
    pub friction_velocity: f64,
    /// `friction_iterations`: lagged friction solves per time step (1..=100; default 1, as IPC and
    /// C-IPC).
    pub friction_iterations: usize,
    /// `projection`: how each collision's (and lagged contact's) Hessian is made positive
    /// semi-definite, whatever Newton does with the elastic terms' (`"clamp"`, the default, as IPC; `"abs"`;
    /// `"none"`: the exact Hessian, for comparisons).
    pub projection: crate::spec::ProjectionSpec,
}

/// The keys of an obstacle of `kind`: its shape's, then those of every kind.
fn obstacle_keys(kind: &str) -> &'static [&'static str] {
    match kind {
        "plane" => &["kind", "point", "normal", "friction", "velocity", "rotate"],
        "sphere" => &["kind", "centre", "radius", "friction", "velocity", "rotate"],
        _ => &[
            "kind",
            "obj",
            "translate",
            "scale",
            "friction",
            "velocity",
            "rotate",
        ],
    }
}

const CONTACT_KEYS: [&str; 6] = [
    "distance",
    "thickness",
    "stiffness",
    "friction_velocity",
    "friction_iterations",
    "projection",
];

/// What `[contact] distance` is, for the errors that ask for it.
const DISTANCE_HINT: &str = "the activation distance d-hat (m), e.g. distance = 1e-3";

/// Why `forces = "one-ring-fd"` cannot differentiate contact.
const ONE_RING_FD_REASON: &str = "one-ring finite differences step each vertex by a share of its \
     one-ring's size, while the barrier's curvature changes over the gap to the obstacle, which is far \
     smaller (d-hat): central differences across it are meaningless or step into the obstacle; the \
     contact term is always differentiated by automatic differentiation, and `drape check` checks it \
     with steps scaled to each pair's gap; use forces = \"ad\"";

/// A direction that can be normalised: finite and non-zero length.
fn is_direction(d: &Vector3<f64>) -> bool {
    let n = d.norm();
    n > 0.0 && n.is_finite()
}

/// Every `[[obstacle]]` entry, in file order; a mesh obstacle's `obj` is resolved against `base_dir`
/// (and not read here).
pub(crate) fn parse_obstacles(
    top: &Table<'_, '_>,
    base_dir: &Path,
) -> Result<Vec<ObstacleSpec>, SceneError> {
    let Some(v) = top.get("obstacle") else {
        return Ok(Vec::new());
    };
    array_of_tables(&v)?
        .iter()
        .map(|t| parse_obstacle(t, base_dir))
        .collect()
}

fn parse_obstacle(t: &Table<'_, '_>, base_dir: &Path) -> Result<ObstacleSpec, SceneError> {
    let kind = t
        .req(
            "kind",
            "the obstacle's shape: kind = \"plane\", \"sphere\" or \"mesh\"",
        )?
        .name("obstacle kind", &ObstacleKind::NAMES)?;
    t.check_keys(obstacle_keys(kind))?;
    let kind = match kind {
        "plane" => {
            let point = t
                .req("point", "a point of the plane (m), e.g. point = [0, 0, 0]")?
                .vec3()?;
            let normal_v = t.req(
                "normal",
                "the side of the plane the cloth stays on, e.g. normal = [0, 0, 1]",
            )?;
            let normal = normal_v.vec3()?;
            if !is_direction(&normal) {
                return Err(normal_v.out_of_range(
                    format!("{:?}", normal.as_slice()),
                    "a non-zero direction of finite length: the side the cloth stays on",
                ));
            }
            ObstacleKind::Plane { point, normal }
        }
        "sphere" => ObstacleKind::Sphere {
            centre: t
                .req("centre", "the sphere's centre (m), e.g. centre = [0, 0, 0]")?
                .vec3()?,
            radius: req_positive(
                t,
                "radius",
                "m",
                "the sphere's radius (m), e.g. radius = 0.5",
            )?,
        },
        _ => {
            let v = t.req(
                "obj",
                "the OBJ file of the surface, relative to the scene's folder, e.g. obj = \"table.obj\"",
            )?;
            let p = v.str()?;
            if p.is_empty() {
                return Err(v.out_of_range("\"\"", "a path to an OBJ file"));
            }
            ObstacleKind::Mesh {
                obj: base_dir.join(p),
                translate: t
                    .get("translate")
                    .map(|v| v.vec3())
                    .transpose()?
                    .unwrap_or_else(Vector3::zeros),
                scale: positive(
                    t,
                    "scale",
                    "a factor, applied about the origin before translate",
                )?
                .unwrap_or(1.0),
            }
        }
    };
    let friction = non_negative(t, "friction", "the Coulomb coefficient mu")?.unwrap_or(0.0);
    let motion = parse_motion(t, "an obstacle")?;
    if let MotionSpec::Rotate { axis, .. } = motion
        && !is_direction(&axis)
    {
        // a pin's check is `!= 0`; an axis whose length overflows would turn the obstacle into NaN
        let r = t.get("rotate").expect("parsed").table()?;
        return Err(r.get("axis").expect("parsed").out_of_range(
            format!("{:?}", axis.as_slice()),
            "a non-zero direction of finite length",
        ));
    }
    Ok(ObstacleSpec {
        kind,
        friction,
        motion,
    })
}

/// `[contact]`: `Some` when the scene has obstacles (then `distance` is required, with or without the
/// table), `None` when it has neither; a `[contact]` without an obstacle is an error.
pub(crate) fn parse_contact(
    top: &Table<'_, '_>,
    obstacles: &[ObstacleSpec],
) -> Result<Option<ContactSpec>, SceneError> {
    let Some(v) = top.get("contact") else {
        if obstacles.is_empty() {
            return Ok(None);
        }
        // point at the first obstacle: it is what needs the table
        let first = array_of_tables(&top.get("obstacle").expect("has obstacles"))?[0]
            .span()
            .clone();
        return Err(top.doc.error(
            &first,
            SceneErrorKind::MissingKey {
                key: "distance".into(),
                table: "`contact`".into(),
                hint: format!(
                    "{DISTANCE_HINT}; the scene has obstacles and no [contact] table: add [contact] with \
                     distance"
                ),
            },
        ));
    };
    let t = v.table()?;
    t.check_keys(&CONTACT_KEYS)?;
    if obstacles.is_empty() {
        let span = top.key_span("contact").unwrap_or_else(|| v.span());
        return Err(top.doc.error(
            &span,
            SceneErrorKind::MissingKey {
                key: "obstacle".into(),
                table: top.describe(),
                hint: "[contact] sets how contact acts, and the scene has no obstacle to act on: add an \
                       [[obstacle]] (kind = \"plane\", \"sphere\" or \"mesh\"), or remove [contact]"
                    .into(),
            },
        ));
    }
    let distance = req_positive(&t, "distance", "m", DISTANCE_HINT)?;
    let thickness = non_negative(&t, "thickness", "m, the separation kept")?.unwrap_or(0.0);
    let stiffness = match t.get("stiffness") {
        None => StiffnessSpec::Auto,
        Some(v) => match v.str() {
            Ok("auto") => StiffnessSpec::Auto,
            Ok(s) => {
                return Err(v.error(SceneErrorKind::UnknownName {
                    what: "contact stiffness",
                    key: v.key.clone(),
                    value: s.to_string(),
                    allowed: "auto, or a number > 0 (the barrier stiffness kappa)".into(),
                    suggestion: closest(s, &["auto"]).map(str::to_string),
                }));
            }
            Err(_) => {
                let allowed = "\"auto\" or a finite number > 0 (the barrier stiffness kappa)";
                let kappa = v.f64().map_err(|e| match e.kind() {
                    SceneErrorKind::WrongType { .. } => v.wrong_type(allowed),
                    _ => e,
                })?;
                if kappa <= 0.0 {
                    return Err(v.out_of_range(kappa, allowed));
                }
                StiffnessSpec::Value(kappa)
            }
        },
    };
    let friction_velocity = check(
        &t,
        "friction_velocity",
        |v| v > 0.0,
        "a finite speed > 0 (m/s): the slip speed below which friction is smoothed from static to kinetic",
    )?
    .unwrap_or(1e-3);
    let friction_iterations = count(&t, "friction_iterations", 1, 100)?.unwrap_or(1);
    let projection = match t.get("projection") {
        None => crate::spec::ProjectionSpec::Clamp,
        Some(v) => match v.name("contact projection", &["clamp", "abs", "none"])? {
            "none" => crate::spec::ProjectionSpec::None,
            "abs" => crate::spec::ProjectionSpec::Abs,
            _ => crate::spec::ProjectionSpec::Clamp,
        },
    };
    Ok(Some(ContactSpec {
        distance,
        thickness,
        stiffness,
        friction_velocity,
        friction_iterations,
        projection,
    }))
}

/// What obstacles need from the rest of the scene: the AD forces, a solve with a line search, and for
/// a static solve a nonlinear one without friction or motion. Each error points at the key to change.
pub(crate) fn check_with_solve(
    top: &Table<'_, '_>,
    obstacles: &[ObstacleSpec],
    solve: &SolveSpec,
    forces: ForcesMethod,
) -> Result<(), SceneError> {
    if obstacles.is_empty() {
        return Ok(());
    }
    if forces == ForcesMethod::OneRingFd {
        let v = top.get("forces").expect("not the default");
        return Err(v.error(SceneErrorKind::Unsupported {
            key: v.key.clone(),
            why: format!("`one-ring-fd` with [[obstacle]]: {ONE_RING_FD_REASON}"),
        }));
    }
    let solve_t = top.get("solve").expect("parsed").table()?;
    if matches!(
        solve.kind,
        SolveKind::ForwardEuler | SolveKind::SymplecticEuler | SolveKind::BaraffWitkin
    ) {
        let v = solve_t.get("kind").expect("parsed");
        return Err(v.error(SceneErrorKind::Unsupported {
            key: v.key.clone(),
            why: format!(
                "`{}` with [[obstacle]]: contact needs a line search that stops every iterate short of the \
                 obstacles; use backward-euler or bdf2, or a static solve",
                solve.kind.name()
            ),
        }));
    }
    if solve.kind != SolveKind::Static {
        return Ok(());
    }
    let conflict = |t: &Table<'_, '_>, key: &str, other: &str, hint: &str| {
        let span = t.key_span(key).unwrap_or_else(|| t.span().clone());
        t.doc.error(
            &span,
            SceneErrorKind::Conflict {
                key: t.key(key),
                other: other.to_string(),
                hint: hint.to_string(),
            },
        )
    };
    if solve.linear {
        return Err(conflict(
            &solve_t,
            "linear",
            "obstacle",
            "a linear analysis is one solve at rest, with no line search to stop it short of the \
             obstacles: drop linear = true (a nonlinear static solve), or remove the [[obstacle]]s",
        ));
    }
    let tables = array_of_tables(&top.get("obstacle").expect("has obstacles"))?;
    for (o, t) in obstacles.iter().zip(&tables) {
        if o.friction > 0.0 {
            return Err(conflict(
                t,
                "friction",
                "solve.kind",
                "friction needs a time step (it acts against the slip velocity), and a static solve has \
                 none: set friction = 0, or use a dynamic solve (backward-euler or bdf2)",
            ));
        }
        if o.motion != MotionSpec::Fixed {
            let key = if t.has("velocity") {
                "velocity"
            } else {
                "rotate"
            };
            return Err(conflict(
                t,
                key,
                "solve.kind",
                &format!(
                    "a static solve has no time, so an obstacle cannot move: remove `{key}`, or use a \
                     dynamic solve (backward-euler or bdf2)"
                ),
            ));
        }
    }
    Ok(())
}

/// drape-mesh's [`Motion`] of a [`MotionSpec`] (as a pin's is built).
pub(crate) fn motion(spec: MotionSpec) -> Motion {
    match spec {
        MotionSpec::Fixed => Motion::Fixed,
        MotionSpec::Translate(velocity) => Motion::Translate { velocity },
        MotionSpec::Rotate {
            axis,
            centre,
            angular_velocity,
        } => Motion::Rotate {
            centre,
            axis,
            angular_velocity,
        },
    }
}

/// The scene's obstacles, as drape-contact builds them: each named `obstacle[i] (kind)`, with its
/// friction and motion; a mesh obstacle's OBJ read by drape-mesh's strict reader (its errors point at
/// the obstacle's `obj` key, as `[mesh] obj`'s do), scaled about the origin, then translated.
///
/// # Errors
/// [`SceneErrorKind::MeshFile`] for an OBJ that cannot be opened, [`SceneErrorKind::Obj`] for a
/// malformed one or an invalid mesh (naming the OBJ file and line), [`SceneErrorKind::Mesh`] when the
/// placed vertices are not a valid mesh (scaled to overflow or to collapse), and
/// [`SceneErrorKind::Term`] for what drape-contact refuses.
pub(crate) fn build_obstacles(
    doc: &Doc<'_>,
    spec: &SceneSpec,
) -> Result<Vec<Obstacle>, SceneError> {
    spec.obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| build_obstacle(doc, i, o))
        .collect()
}

fn build_obstacle(doc: &Doc<'_>, i: usize, o: &ObstacleSpec) -> Result<Obstacle, SceneError> {
    let index = i.to_string();
    let entry = doc.offset_of(&["obstacle", &index]);
    let refused = |e: ContactError| {
        doc.error_at(
            entry,
            SceneErrorKind::Term {
                key: format!("obstacle[{i}]"),
                message: e.to_string(),
            },
        )
    };
    let obstacle = match &o.kind {
        ObstacleKind::Plane { point, normal } => {
            Obstacle::plane(*point, *normal).map_err(refused)?
        }
        ObstacleKind::Sphere { centre, radius } => {
            Obstacle::sphere(*centre, *radius).map_err(refused)?
        }
        ObstacleKind::Mesh {
            obj,
            translate,
            scale,
        } => Obstacle::mesh(read_mesh(doc, i, obj, *translate, *scale)?),
    };
    Ok(obstacle
        .with_friction(o.friction)
        .map_err(refused)?
        .with_motion(motion(o.motion))
        .named(format!("obstacle[{i}] ({})", o.kind.name())))
}

/// A mesh obstacle's surface: the OBJ at `path`, each vertex placed at `scale p + translate`.
fn read_mesh(
    doc: &Doc<'_>,
    i: usize,
    path: &Path,
    translate: Vector3<f64>,
    scale: f64,
) -> Result<TriMesh, SceneError> {
    let index = i.to_string();
    let at = |key: &str| doc.offset_of(&["obstacle", &index, key]);
    if let Err(e) = std::fs::metadata(path) {
        return Err(doc.error_at(
            at("obj"),
            SceneErrorKind::MeshFile {
                key: format!("obstacle[{i}].obj"),
                path: path.to_path_buf(),
                message: e.to_string(),
            },
        ));
    }
    let mesh = drape_mesh::io::read_obj(path)
        .map_err(|e| doc.error_at(at("obj"), SceneErrorKind::Obj(e)))?
        .mesh;
    if scale == 1.0 && translate == Vector3::zeros() {
        return Ok(mesh);
    }
    let placed = mesh
        .positions()
        .iter()
        .map(|p| p * scale + translate)
        .collect();
    mesh.with_positions(placed).map_err(|e| {
        let key = if scale != 1.0 { "scale" } else { "translate" };
        doc.error_at(
            at(key).or(at("obj")),
            SceneErrorKind::Mesh {
                key: format!("obstacle[{i}].{key}"),
                message: format!(
                    "{e} (the surface of {} scaled by {scale} and translated by {:?})",
                    path.display(),
                    translate.as_slice()
                ),
            },
        )
    })
}

/// drape-contact's parameters of a `[contact]` table.
pub(crate) fn contact_params(c: &ContactSpec) -> drape_contact::ContactParams {
    drape_contact::ContactParams {
        barrier: drape_contact::barrier::BarrierParams {
            dhat: c.distance,
            thickness: c.thickness,
        },
        stiffness: match c.stiffness {
            StiffnessSpec::Auto => drape_contact::Stiffness::Auto,
            StiffnessSpec::Value(k) => drape_contact::Stiffness::Fixed(k),
        },
        friction_velocity: c.friction_velocity,
        friction_iterations: c.friction_iterations,
        projection: match c.projection {
            crate::spec::ProjectionSpec::None => drape_forces::Projection::None,
            crate::spec::ProjectionSpec::Abs => drape_forces::Projection::Abs,
            _ => drape_forces::Projection::Clamp,
        },
    }
}

/// Refuses an initial state that touches or passes through an obstacle (drape-contact's
/// [`check_start`](drape_contact::check_start)), pointing at the obstacle's entry in the scene.
pub(crate) fn check_start(
    doc: &Doc<'_>,
    mesh: &TriMesh,
    x: &[Vector3<f64>],
    obstacles: &[Obstacle],
    params: &ContactSpec,
) -> Result<(), SceneError> {
    drape_contact::check_start(mesh, x, obstacles, params.thickness).map_err(|e| {
        let index = match &e {
            ContactError::Touching { obstacle, .. } => {
                obstacles.iter().position(|o| &o.name == obstacle)
            }
            _ => None,
        };
        let (offset, key) = match index {
            Some(i) => (
                doc.offset_of(&["obstacle", &i.to_string()]),
                format!("obstacle[{i}]"),
            ),
            None => (doc.offset_of(&["contact"]), "contact".to_string()),
        };
        doc.error_at(
            offset,
            SceneErrorKind::Contact {
                key,
                message: e.to_string(),
            },
        )
    })
}

#[cfg(test)]
mod tests {
    //! [`build_obstacles`] on scenes with every kind.

    use super::*;
    use crate::spec::parse;
    use drape_contact::Shape;

    const SCENE: &str = r#"[mesh]
grid = { size = [1.0, 1.0], cells = [2, 2] }
[mass]
density = 0.1
[[energy]]
kind = "stvk"
young = 500.0
poisson = 0.3
thickness = 0.001
[solve]
kind = "backward-euler"
dt = 0.01
steps = 1
[contact]
distance = 1e-3
"#;

    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!(
            "drape-scene-obstacle-{name}-{}",
            std::process::id()
        ));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// The obstacles of `SCENE` followed by `obstacles`, with `dir` as the scene's folder.
    fn build(obstacles: &str, dir: &Path) -> Result<Vec<Obstacle>, SceneError> {
        let text = format!("{SCENE}{obstacles}");
        let doc = Doc::new("scene.toml", &text);
        let spec = parse(&doc, dir).unwrap_or_else(|e| panic!("{e}"));
        build_obstacles(&doc, &spec)
    }

    const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4\nf 1 4 3\n";

    #[test]
    fn every_kind_is_built_with_its_name_friction_and_motion() {
        let dir = temp_dir("kinds");
        std::fs::write(dir.join("square.obj"), SQUARE).unwrap();
        let built = build(
            r#"
[[obstacle]]
kind = "plane"
point = [0.0, 0.0, -0.5]
normal = [0.0, 0.0, 2.0]
friction = 0.3
[[obstacle]]
kind = "sphere"
centre = [0.5, 0.5, -1.0]
radius = 0.25
velocity = [0.0, 0.0, 0.1]
[[obstacle]]
kind = "mesh"
obj = "square.obj"
scale = 2.0
translate = [-0.5, -0.5, -0.2]
rotate = { axis = [0.0, 0.0, 1.0], centre = [0.5, 0.5, 0.0], angular_velocity = 1.5 }
"#,
            &dir,
        )
        .unwrap();
        std::fs::remove_dir_all(&dir).ok();
        let names: Vec<&str> = built.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "obstacle[0] (plane)",
                "obstacle[1] (sphere)",
                "obstacle[2] (mesh)"
            ]
        );
        let Shape::Plane { point, normal } = &built[0].shape else {
            panic!("{:?}", built[0])
        };
        assert_eq!(
            (*point, *normal),
            (Vector3::new(0.0, 0.0, -0.5), Vector3::z())
        );
        assert_eq!(built[0].friction, 0.3);
        assert_eq!(built[0].motion, Motion::Fixed);
        let Shape::Sphere { centre, radius } = &built[1].shape else {
            panic!("{:?}", built[1])
        };
        assert_eq!((*centre, *radius), (Vector3::new(0.5, 0.5, -1.0), 0.25));
        assert_eq!(built[1].friction, 0.0);
        assert_eq!(
            built[1].motion,
            Motion::Translate {
                velocity: Vector3::new(0.0, 0.0, 0.1)
            }
        );
        let Shape::Mesh(m) = &built[2].shape else {
            panic!("{:?}", built[2])
        };
        // scaled about the origin, then translated
        let expected = [
            [-0.5, -0.5, -0.2],
            [1.5, -0.5, -0.2],
            [-0.5, 1.5, -0.2],
            [1.5, 1.5, -0.2],
        ]
        .map(Vector3::from);
        assert_eq!(m.positions(), &expected);
        assert_eq!(m.triangles(), &[[0, 1, 3], [0, 3, 2]]);
        assert_eq!(
            built[2].motion,
            Motion::Rotate {
                centre: Vector3::new(0.5, 0.5, 0.0),
                axis: Vector3::z(),
                angular_velocity: 1.5
            }
        );
    }

    #[test]
    fn a_missing_obstacle_obj_names_its_path_at_the_obj_key() {
        let dir = temp_dir("missing");
        let e = build(
            "\n[[obstacle]]\nkind = \"mesh\"\nobj = \"no_such.obj\"\n",
            &dir,
        )
        .unwrap_err();
        std::fs::remove_dir_all(&dir).ok();
        let SceneErrorKind::MeshFile { path, .. } = e.kind() else {
            panic!("{e}")
        };
        assert_eq!(path, &dir.join("no_such.obj"));
        let line = SCENE.lines().count() + 4;
        assert_eq!(e.position, Some((line, 7)), "{e}");
        let msg = e.to_string();
        assert!(msg.starts_with(&format!("scene.toml:{line}:7: ")), "{msg}");
        assert!(msg.contains("no_such.obj"), "{msg}");
    }

    #[test]
    fn a_malformed_or_invalid_obstacle_obj_gives_the_readers_error_with_file_and_line() {
        let dir = temp_dir("malformed");
        let line = SCENE.lines().count() + 4;
        for (obj, expected) in [
            ("v 0 0 0\nv 1 0 0\nv 0 one 0\nf 1 2 3\n", "bad.obj:3:"),
            // a collapsed triangle: a valid file, an invalid mesh
            ("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "bad.obj"),
        ] {
            std::fs::write(dir.join("bad.obj"), obj).unwrap();
            let e =
                build("\n[[obstacle]]\nkind = \"mesh\"\nobj = \"bad.obj\"\n", &dir).unwrap_err();
            assert!(matches!(e.kind(), SceneErrorKind::Obj(_)), "{e}");
            let msg = e.to_string();
            assert!(msg.starts_with(&format!("scene.toml:{line}:7: ")), "{msg}");
            assert!(msg.contains(expected), "{msg}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_scale_that_collapses_the_surface_names_the_scale() {
        let dir = temp_dir("scale");
        std::fs::write(dir.join("square.obj"), SQUARE).unwrap();
        let e = build(
            "\n[[obstacle]]\nkind = \"mesh\"\nobj = \"square.obj\"\nscale = 1e-320\n",
            &dir,
        )
        .unwrap_err();
        std::fs::remove_dir_all(&dir).ok();
        let SceneErrorKind::Mesh { key, .. } = e.kind() else {
            panic!("{e}")
        };
        assert_eq!(key, "obstacle[0].scale");
        assert_eq!(e.line(), Some(SCENE.lines().count() + 5), "{e}");
    }

    #[test]
    fn a_scene_without_obstacles_builds_none() {
        let text = SCENE.replace("[contact]\ndistance = 1e-3\n", "");
        let doc = Doc::new("scene.toml", &text);
        let spec = parse(&doc, Path::new("/nonexistent-dir")).unwrap();
        assert!(build_obstacles(&doc, &spec).unwrap().is_empty());
    }
}
