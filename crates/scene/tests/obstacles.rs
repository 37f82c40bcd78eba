//! `[[obstacle]]` and `[contact]` (docs/scene-format.md, "Obstacles" and "`[contact]`"): every kind
//! parses into its spec with its defaults, and every mistake gives its class, the scene's
//! `FILE:LINE:COL` of the key to change, and what to do.

use std::path::{Path, PathBuf};

use drape_scene::{
    ContactSpec, ObstacleKind, ObstacleSpec, Scene, SceneError, SceneErrorKind, StiffnessSpec,
    spec::{MotionSpec, ProjectionSpec},
};
use nalgebra::Vector3;

/// A square cloth in the xy plane, held by its two far corners; every obstacle below stays clear of it.
const CLOTH: &str = r#"[mesh]
grid = { size = [1.0, 1.0], cells = [4, 4] }

[mass]
density = 0.1

[[energy]]
kind = "stvk"
young = 500.0
poisson = 0.3
thickness = 0.001

[[pin]]
corners = ["x0y1", "x1y1"]

[load]
gravity = [0.0, 0.0, -9.81]

[solve]
kind = "backward-euler"
dt = 0.01
steps = 2
"#;

const PLANE: &str = r#"
[[obstacle]]
kind = "plane"
point = [0.0, 0.0, -0.5]
normal = [0.0, 0.0, 1.0]
"#;

const CONTACT: &str = "\n[contact]\ndistance = 1e-3\n";

/// A unit square at z = -0.5, below the cloth, what mesh obstacles read as `square.obj`.
const SQUARE: &str = "v 0 0 -0.5\nv 1 0 -0.5\nv 0 1 -0.5\nv 1 1 -0.5\nf 1 2 4\nf 1 4 3\n";

/// The scenes' folder, holding `square.obj` (one per test binary; the file never changes).
fn folder() -> &'static Path {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("drape-scene-obstacles-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("square.obj"), SQUARE).unwrap();
        d
    })
}

fn load(text: &str) -> Result<Scene, SceneError> {
    Scene::from_str(text, "scene.toml", folder())
}

fn accept(text: &str) -> Scene {
    load(text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn fail(text: &str) -> SceneError {
    match load(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

/// `text` with its first `from` replaced by `to`.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1)
}

/// The 1-based line and column of the first `needle` in `text`.
fn place(text: &str, needle: &str) -> (usize, usize) {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle} not in\n{text}"));
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    (
        text[..at].matches('\n').count() + 1,
        text[line_start..at].chars().count() + 1,
    )
}

/// `e` is placed at the first `needle` of `text`, its message starts with that `FILE:LINE:COL` and
/// contains every one of `says`.
fn assert_error(e: &SceneError, text: &str, needle: &str, says: &[&str]) {
    assert_error_at(e, place(text, needle), says);
}

/// `e` is placed at `(line, col)`, its message starts with that `FILE:LINE:COL` and contains every one
/// of `says`.
fn assert_error_at(e: &SceneError, (line, col): (usize, usize), says: &[&str]) {
    assert_eq!(e.position, Some((line, col)), "{e}");
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!("scene.toml:{line}:{col}: ")),
        "{msg}"
    );
    for s in says {
        assert!(msg.contains(s), "{s:?} not in: {msg}");
    }
}

fn obstacles(scene: &Scene) -> &[ObstacleSpec] {
    &scene.spec().obstacles
}

// ---------------------------------------------------------------------------------------------------
// What parses

#[test]
fn a_plane_a_sphere_and_a_mesh_parse_into_their_specs_with_the_defaults() {
    let text = format!(
        r#"{CLOTH}{PLANE}
[[obstacle]]
kind = "sphere"
centre = [0.5, 0.5, -1.0]
radius = 0.25

[[obstacle]]
kind = "mesh"
obj = "square.obj"
{CONTACT}"#
    );
    let scene = accept(&text);
    assert_eq!(
        obstacles(&scene),
        [
            ObstacleSpec {
                kind: ObstacleKind::Plane {
                    point: Vector3::new(0.0, 0.0, -0.5),
                    normal: Vector3::z(),
                },
                friction: 0.0,
                motion: MotionSpec::Fixed,
            },
            ObstacleSpec {
                kind: ObstacleKind::Sphere {
                    centre: Vector3::new(0.5, 0.5, -1.0),
                    radius: 0.25,
                },
                friction: 0.0,
                motion: MotionSpec::Fixed,
            },
            ObstacleSpec {
                kind: ObstacleKind::Mesh {
                    obj: folder().join("square.obj"),
                    translate: Vector3::zeros(),
                    scale: 1.0,
                },
                friction: 0.0,
                motion: MotionSpec::Fixed,
            },
        ]
    );
    assert_eq!(
        scene.spec().contact,
        Some(ContactSpec {
            distance: 1e-3,
            thickness: 0.0,
            stiffness: StiffnessSpec::Auto,
            friction_velocity: 1e-3,
            friction_iterations: 1,
            projection: ProjectionSpec::Clamp,
        })
    );
    let names: Vec<&str> = obstacles(&scene).iter().map(|o| o.kind.name()).collect();
    assert_eq!(names, ObstacleKind::NAMES);
}

#[test]
fn every_key_given_is_read() {
    let text = format!(
        r#"{CLOTH}
[[obstacle]]
kind = "plane"
point = [0.0, 0.0, -0.5]
normal = [0.0, 0.0, 3.0]
friction = 0.4
velocity = [0.0, 0.0, 0.1]

[[obstacle]]
kind = "mesh"
obj = "square.obj"
translate = [-0.5, -0.5, -0.2]
scale = 2
friction = 0.0
rotate = {{ axis = [0.0, 0.0, 1.0], centre = [0.5, 0.5, 0.0], angular_velocity = 1.5 }}

[contact]
distance = 2e-3
thickness = 1e-4
stiffness = 1e4
friction_velocity = 1e-2
friction_iterations = 3
projection = "abs"
"#
    );
    let scene = accept(&text);
    let o = obstacles(&scene);
    // the normal is kept as written: drape-contact normalises it
    assert_eq!(
        o[0].kind,
        ObstacleKind::Plane {
            point: Vector3::new(0.0, 0.0, -0.5),
            normal: Vector3::new(0.0, 0.0, 3.0),
        }
    );
    assert_eq!(o[0].friction, 0.4);
    assert_eq!(
        o[0].motion,
        MotionSpec::Translate(Vector3::new(0.0, 0.0, 0.1))
    );
    assert_eq!(
        o[1].kind,
        ObstacleKind::Mesh {
            obj: folder().join("square.obj"),
            translate: Vector3::new(-0.5, -0.5, -0.2),
            scale: 2.0,
        }
    );
    assert_eq!(
        o[1].motion,
        MotionSpec::Rotate {
            axis: Vector3::z(),
            centre: Vector3::new(0.5, 0.5, 0.0),
            angular_velocity: 1.5,
        }
    );
    assert_eq!(
        scene.spec().contact,
        Some(ContactSpec {
            distance: 2e-3,
            thickness: 1e-4,
            stiffness: StiffnessSpec::Value(1e4),
            friction_velocity: 1e-2,
            friction_iterations: 3,
            projection: ProjectionSpec::Abs,
        })
    );
    // "auto" spelt out is the default
    let auto = accept(&edit(&text, "stiffness = 1e4", "stiffness = \"auto\""));
    assert_eq!(auto.spec().contact.unwrap().stiffness, StiffnessSpec::Auto);
}

#[test]
fn a_scene_without_obstacles_has_no_contact() {
    let scene = accept(CLOTH);
    assert!(obstacles(&scene).is_empty());
    assert_eq!(scene.spec().contact, None);
}

#[test]
fn a_mesh_obstacles_obj_is_taken_from_the_scene_files_folder() {
    let text = format!("{CLOTH}\n[[obstacle]]\nkind = \"mesh\"\nobj = \"square.obj\"\n{CONTACT}");
    let path = folder().join("scene_with_mesh_obstacle.toml");
    std::fs::write(&path, &text).unwrap();
    let scene = Scene::from_file(&path).unwrap();
    let ObstacleKind::Mesh { obj, .. } = &obstacles(&scene)[0].kind else {
        panic!("{:?}", obstacles(&scene))
    };
    assert_eq!(obj, &folder().join("square.obj"));
}

#[test]
fn a_static_solve_takes_fixed_frictionless_obstacles() {
    let text = format!(
        "{}{PLANE}{CONTACT}",
        edit(
            CLOTH,
            "kind = \"backward-euler\"\ndt = 0.01\nsteps = 2",
            "kind = \"static\""
        )
    );
    assert_eq!(obstacles(&accept(&text)).len(), 1);
}

#[test]
fn a_variant_may_change_the_contact_parameters() {
    let text = format!(
        "{CLOTH}{PLANE}{CONTACT}\n[[variant]]\nname = \"wider\"\ncontact = {{ distance = 1e-2 }}\n"
    );
    accept(&text);
}

// ---------------------------------------------------------------------------------------------------
// Mistakes in an entry

#[test]
fn a_misspelt_key_suggests_the_closest_key_of_its_kind() {
    let text = format!(
        "{CLOTH}\n[[obstacle]]\nkind = \"sphere\"\ncentre = [0.5, 0.5, -1.0]\nradious = 0.25\n{CONTACT}"
    );
    let e = fail(&text);
    let SceneErrorKind::UnknownKey {
        key,
        table,
        suggestion,
        ..
    } = e.kind()
    else {
        panic!("{e}")
    };
    assert_eq!(
        (key.as_str(), table.as_str(), suggestion.as_deref()),
        ("radious", "`obstacle[0]`", Some("radius"))
    );
    assert_error(&e, &text, "radious", &["did you mean `radius`?"]);
    // British spelling, as the mesh generators take it
    let text = edit(&text, "centre = [0.5", "center = [0.5");
    let e = fail(&text);
    assert_error(&e, &text, "center", &["did you mean `centre`?"]);
}

#[test]
fn a_key_of_another_kind_is_unknown_and_the_kinds_keys_are_listed() {
    for (kind, extra, allowed) in [
        (
            "sphere",
            "centre = [0.0, 0.0, -1.0]\nradius = 0.5\nnormal = [0.0, 0.0, 1.0]",
            "allowed: kind, centre, radius, friction, velocity, rotate",
        ),
        (
            "plane",
            "point = [0.0, 0.0, -1.0]\nnormal = [0.0, 0.0, 1.0]\nscale = 2.0",
            "allowed: kind, point, normal, friction, velocity, rotate",
        ),
        (
            "mesh",
            "obj = \"square.obj\"\nradius = 0.5",
            "allowed: kind, obj, translate, scale, friction, velocity, rotate",
        ),
    ] {
        let text = format!("{CLOTH}\n[[obstacle]]\nkind = \"{kind}\"\n{extra}\n{CONTACT}");
        let e = fail(&text);
        assert!(
            matches!(e.kind(), SceneErrorKind::UnknownKey { .. }),
            "{kind}: {e}"
        );
        let bad = extra.lines().last().unwrap();
        assert_error(&e, &text, bad, &[allowed]);
    }
}

#[test]
fn an_unknown_or_missing_kind_names_the_kinds() {
    let text = edit(&format!("{CLOTH}{PLANE}{CONTACT}"), "\"plane\"", "\"plan\"");
    let e = fail(&text);
    let SceneErrorKind::UnknownName {
        key, suggestion, ..
    } = e.kind()
    else {
        panic!("{e}")
    };
    assert_eq!(
        (key.as_str(), suggestion.as_deref()),
        ("obstacle[0].kind", Some("plane"))
    );
    assert_error(&e, &text, "\"plan\"", &["allowed: plane, sphere, mesh"]);
    let text = edit(
        &format!("{CLOTH}{PLANE}{CONTACT}"),
        "kind = \"plane\"\n",
        "",
    );
    let e = fail(&text);
    assert!(
        matches!(e.kind(), SceneErrorKind::MissingKey { key, .. } if key == "kind"),
        "{e}"
    );
    assert!(e.to_string().contains("plane"), "{e}");
}

#[test]
fn a_required_key_of_each_kind_is_asked_for() {
    for (block, missing) in [
        ("kind = \"plane\"\nnormal = [0.0, 0.0, 1.0]", "point"),
        ("kind = \"plane\"\npoint = [0.0, 0.0, -1.0]", "normal"),
        ("kind = \"sphere\"\nradius = 0.5", "centre"),
        ("kind = \"sphere\"\ncentre = [0.0, 0.0, -1.0]", "radius"),
        ("kind = \"mesh\"\nscale = 2.0", "obj"),
    ] {
        let text = format!("{CLOTH}\n[[obstacle]]\n{block}\n{CONTACT}");
        let e = fail(&text);
        let SceneErrorKind::MissingKey { key, table, .. } = e.kind() else {
            panic!("{block}: {e}")
        };
        assert_eq!(
            (key.as_str(), table.as_str()),
            (missing, "`obstacle[0]`"),
            "{e}"
        );
        assert_eq!(e.line(), Some(place(&text, "[[obstacle]]").0), "{e}");
    }
}

#[test]
fn out_of_range_values_name_the_key_the_range_and_the_place() {
    let scene = format!(
        r#"{CLOTH}
[[obstacle]]
kind = "sphere"
centre = [0.5, 0.5, -1.0]
radius = 0.25
friction = 0.1

[[obstacle]]
kind = "mesh"
obj = "square.obj"
scale = 1.0

[[obstacle]]
kind = "plane"
point = [0.0, 0.0, -0.5]
normal = [0.0, 0.0, 1.0]

[contact]
distance = 1e-3
thickness = 0e0
friction_velocity = 1e-3
friction_iterations = 1
"#
    );
    accept(&scene);
    for (from, to, key, allowed) in [
        (
            "radius = 0.25",
            "radius = 0.0",
            "obstacle[0].radius",
            "> 0 (m)",
        ),
        (
            "radius = 0.25",
            "radius = nan",
            "obstacle[0].radius",
            "a finite number",
        ),
        (
            "friction = 0.1",
            "friction = -0.1",
            "obstacle[0].friction",
            ">= 0 (the Coulomb coefficient mu)",
        ),
        ("scale = 1.0", "scale = -2.0", "obstacle[1].scale", "> 0"),
        (
            "normal = [0.0, 0.0, 1.0]",
            "normal = [0.0, 0.0, 0.0]",
            "obstacle[2].normal",
            "a non-zero direction",
        ),
        (
            "normal = [0.0, 0.0, 1.0]",
            "normal = [1e200, 1e200, 0.0]",
            "obstacle[2].normal",
            "of finite length",
        ),
        (
            "distance = 1e-3",
            "distance = 0.0",
            "contact.distance",
            "> 0 (m)",
        ),
        (
            "distance = 1e-3",
            "distance = -1e-3",
            "contact.distance",
            "> 0 (m)",
        ),
        (
            "thickness = 0e0",
            "thickness = -1e-4",
            "contact.thickness",
            ">= 0 (m, the separation kept)",
        ),
        (
            "friction_velocity = 1e-3",
            "friction_velocity = 0.0",
            "contact.friction_velocity",
            "a finite speed > 0 (m/s)",
        ),
        (
            "friction_iterations = 1",
            "friction_iterations = 0",
            "contact.friction_iterations",
            "an integer in 1..=100",
        ),
        (
            "friction_iterations = 1",
            "friction_iterations = 101",
            "contact.friction_iterations",
            "an integer in 1..=100",
        ),
    ] {
        let text = edit(&scene, from, to);
        let e = fail(&text);
        let SceneErrorKind::OutOfRange { key: k, .. } = e.kind() else {
            panic!("{to}: {e}")
        };
        assert_eq!(k, key, "{e}");
        // at the value, after `key = `
        let (line, col) = place(&text, to);
        assert_error_at(
            &e,
            (line, col + to.find(" = ").unwrap() + 3),
            &[allowed, key],
        );
    }
    // a count is an integer
    let text = edit(
        &scene,
        "friction_iterations = 1",
        "friction_iterations = 1.5",
    );
    let e = fail(&text);
    assert!(
        matches!(e.kind(), SceneErrorKind::WrongType { expected, .. } if expected == "an integer"),
        "{e}"
    );
    let (line, col) = place(&text, "friction_iterations = 1.5");
    assert_error_at(&e, (line, col + 22), &["contact.friction_iterations"]);
    // an empty path
    let text = edit(&scene, "obj = \"square.obj\"", "obj = \"\"");
    let e = fail(&text);
    assert_error(
        &e,
        &text,
        "\"\"",
        &["obstacle[1].obj", "a path to an OBJ file"],
    );
}

#[test]
fn stiffness_is_auto_or_a_positive_number() {
    let scene = format!("{CLOTH}{PLANE}{CONTACT}");
    let text = edit(
        &scene,
        "distance = 1e-3",
        "distance = 1e-3\nstiffness = \"fast\"",
    );
    let e = fail(&text);
    let SceneErrorKind::UnknownName { key, value, .. } = e.kind() else {
        panic!("{e}")
    };
    assert_eq!(
        (key.as_str(), value.as_str()),
        ("contact.stiffness", "fast")
    );
    assert_error(&e, &text, "\"fast\"", &["allowed: auto, or a number > 0"]);
    // a near miss is suggested
    let text = edit(
        &scene,
        "distance = 1e-3",
        "distance = 1e-3\nstiffness = \"Auto \"",
    );
    assert_error(&fail(&text), &text, "\"Auto \"", &["did you mean `auto`?"]);
    for (bad, class) in [
        ("0e0", "out of range"),
        ("-5.0", "out of range"),
        ("true", "must be"),
    ] {
        let text = edit(
            &scene,
            "distance = 1e-3",
            &format!("distance = 1e-3\nstiffness = {bad}"),
        );
        let e = fail(&text);
        assert_error(
            &e,
            &text,
            bad,
            &[
                class,
                "contact.stiffness",
                "\"auto\" or a finite number > 0",
            ],
        );
    }
}

#[test]
fn an_obstacle_moves_one_way_about_a_real_axis() {
    let scene = format!("{CLOTH}{PLANE}{CONTACT}");
    let text = edit(
        &scene,
        "normal = [0.0, 0.0, 1.0]",
        "normal = [0.0, 0.0, 1.0]\nvelocity = [0.0, 0.0, 1.0]\nrotate = { axis = [0.0, 0.0, 1.0], angular_velocity = 1.0 }",
    );
    let e = fail(&text);
    assert!(matches!(e.kind(), SceneErrorKind::Conflict { .. }), "{e}");
    assert_error(
        &e,
        &text,
        "rotate",
        &["obstacle[0].rotate", "an obstacle moves one way"],
    );
    for axis in ["[0.0, 0.0, 0.0]", "[1e200, 1e200, 1e200]"] {
        let text = edit(
            &scene,
            "normal = [0.0, 0.0, 1.0]",
            &format!(
                "normal = [0.0, 0.0, 1.0]\nrotate = {{ axis = {axis}, angular_velocity = 1.0 }}"
            ),
        );
        let e = fail(&text);
        assert!(matches!(e.kind(), SceneErrorKind::OutOfRange { .. }), "{e}");
        assert_error(
            &e,
            &text,
            axis,
            &["obstacle[0].rotate.axis", "a non-zero direction"],
        );
    }
    let text = edit(
        &scene,
        "normal = [0.0, 0.0, 1.0]",
        "normal = [0.0, 0.0, 1.0]\nrotate = { axis = [0.0, 0.0, 1.0] }",
    );
    let e = fail(&text);
    assert!(
        matches!(e.kind(), SceneErrorKind::MissingKey { key, .. } if key == "angular_velocity"),
        "{e}"
    );
}

#[test]
fn obstacles_are_an_array_of_tables() {
    let text = format!("{CLOTH}\n[obstacle]\nkind = \"plane\"\n{CONTACT}");
    let e = fail(&text);
    assert!(matches!(e.kind(), SceneErrorKind::WrongType { .. }), "{e}");
    assert!(e.to_string().contains("write each entry as [[...]]"), "{e}");
}

// ---------------------------------------------------------------------------------------------------
// [contact] and obstacles together

#[test]
fn contact_without_an_obstacle_asks_for_one() {
    let text = format!("{CLOTH}{CONTACT}");
    let e = fail(&text);
    assert!(
        matches!(e.kind(), SceneErrorKind::MissingKey { key, .. } if key == "obstacle"),
        "{e}"
    );
    assert_error(
        &e,
        &text,
        "contact]",
        &[
            "no obstacle to act on",
            "add an [[obstacle]]",
            "or remove [contact]",
        ],
    );
    // an inline table too
    let text = format!("contact = {{ distance = 1e-3 }}\n{CLOTH}");
    assert_error(&fail(&text), &text, "contact =", &["no obstacle to act on"]);
}

#[test]
fn obstacles_need_a_contact_distance() {
    // no [contact] at all: the first obstacle is what needs it
    let text = format!("{CLOTH}{PLANE}");
    let e = fail(&text);
    let SceneErrorKind::MissingKey { key, table, .. } = e.kind() else {
        panic!("{e}")
    };
    assert_eq!((key.as_str(), table.as_str()), ("distance", "`contact`"));
    assert_error(
        &e,
        &text,
        "[[obstacle]]",
        &[
            "missing required key `distance` in `contact`: the activation distance d-hat (m), e.g. \
             distance = 1e-3",
            "add [contact]",
        ],
    );
    // [contact] without distance
    let text = format!("{CLOTH}{PLANE}\n[contact]\nthickness = 1e-4\n");
    let e = fail(&text);
    assert!(
        matches!(e.kind(), SceneErrorKind::MissingKey { key, .. } if key == "distance"),
        "{e}"
    );
    assert_error(
        &e,
        &text,
        "[contact]",
        &[
            "missing required key `distance` in `contact`: the activation distance d-hat (m), e.g. \
             distance = 1e-3",
        ],
    );
}

#[test]
fn solvers_without_a_line_search_refuse_obstacles() {
    for (kind, rest) in [
        ("forward-euler", "dt = 0.01\nsteps = 2"),
        ("symplectic-euler", "dt = 0.01\nsteps = 2"),
        ("baraff-witkin", "dt = 0.01\nsteps = 2"),
    ] {
        let cloth = edit(
            CLOTH,
            "kind = \"backward-euler\"\ndt = 0.01\nsteps = 2",
            &format!("kind = \"{kind}\"\n{rest}"),
        );
        accept(&cloth);
        let text = format!("{cloth}{PLANE}{CONTACT}");
        let e = fail(&text);
        assert!(
            matches!(e.kind(), SceneErrorKind::Unsupported { key, .. } if key == "solve.kind"),
            "{e}"
        );
        assert_error(
            &e,
            &text,
            &format!("\"{kind}\""),
            &[
                "contact needs a line search that stops every iterate short of the obstacles; use \
                 backward-euler or bdf2, or a static solve",
            ],
        );
    }
    // and those with one take them
    let bdf2 = edit(CLOTH, "\"backward-euler\"", "\"bdf2\"");
    accept(&format!("{bdf2}{PLANE}{CONTACT}"));
    accept(&format!("{CLOTH}{PLANE}{CONTACT}"));
}

/// `CLOTH` solved statically, with `extra` keys in `[solve]`.
fn static_cloth(extra: &str) -> String {
    edit(
        CLOTH,
        "kind = \"backward-euler\"\ndt = 0.01\nsteps = 2",
        &format!("kind = \"static\"{extra}"),
    )
}

#[test]
fn a_linear_static_solve_refuses_obstacles() {
    let text = format!("{}{PLANE}{CONTACT}", static_cloth("\nlinear = true"));
    let e = fail(&text);
    let SceneErrorKind::Conflict { key, other, .. } = e.kind() else {
        panic!("{e}")
    };
    assert_eq!((key.as_str(), other.as_str()), ("solve.linear", "obstacle"));
    assert_error(&e, &text, "linear", &["drop linear = true"]);
}

#[test]
fn a_static_solve_refuses_friction_and_motion() {
    let scene = format!("{}{PLANE}{CONTACT}", static_cloth(""));
    accept(&scene);
    let text = edit(
        &scene,
        "normal = [0.0, 0.0, 1.0]",
        "normal = [0.0, 0.0, 1.0]\nfriction = 0.2",
    );
    let e = fail(&text);
    let SceneErrorKind::Conflict { key, other, .. } = e.kind() else {
        panic!("{e}")
    };
    assert_eq!(
        (key.as_str(), other.as_str()),
        ("obstacle[0].friction", "solve.kind")
    );
    assert_error(
        &e,
        &text,
        "friction",
        &[
            "friction needs a time step",
            "set friction = 0, or use a dynamic solve",
        ],
    );
    // friction = 0 written out is frictionless
    accept(&edit(
        &scene,
        "normal = [0.0, 0.0, 1.0]",
        "normal = [0.0, 0.0, 1.0]\nfriction = 0",
    ));
    for (motion, key) in [
        ("velocity = [0.0, 0.0, 0.1]", "velocity"),
        (
            "rotate = { axis = [0.0, 0.0, 1.0], angular_velocity = 1.0 }",
            "rotate",
        ),
    ] {
        let text = edit(
            &scene,
            "normal = [0.0, 0.0, 1.0]",
            &format!("normal = [0.0, 0.0, 1.0]\n{motion}"),
        );
        let e = fail(&text);
        let SceneErrorKind::Conflict { key: k, other, .. } = e.kind() else {
            panic!("{e}")
        };
        assert_eq!(
            (k.as_str(), other.as_str()),
            (format!("obstacle[0].{key}").as_str(), "solve.kind")
        );
        assert_error(
            &e,
            &text,
            motion,
            &["a static solve has no time", &format!("remove `{key}`")],
        );
    }
}

#[test]
fn one_ring_finite_differences_refuse_obstacles() {
    let cloth = format!("forces = \"one-ring-fd\"\n{CLOTH}");
    accept(&cloth);
    let text = format!("{cloth}{PLANE}{CONTACT}");
    let e = fail(&text);
    assert!(
        matches!(e.kind(), SceneErrorKind::Unsupported { key, .. } if key == "forces"),
        "{e}"
    );
    assert_error(
        &e,
        &text,
        "\"one-ring-fd\"",
        &[
            "one-ring finite differences step each vertex by a share of its one-ring's size",
            "(d-hat)",
            "always differentiated by automatic differentiation",
            "use forces = \"ad\"",
        ],
    );
}
