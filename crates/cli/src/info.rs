//! `drape info`: what a scene builds, in numbers.

use std::fmt::Write;

use drape_contact::{Obstacle, Shape};
use drape_integrate::critical_time_step;
use drape_mesh::Motion;
use drape_scene::{ContactSpec, ProjectionSpec, SolveKind, StiffnessSpec};
use nalgebra::Vector3;

use crate::args::InfoArgs;
use crate::config::load_scene;
use crate::error::CliError;

/// Prints the scene's sizes, terms, obstacles and contact parameters, mass and the explicit critical
/// time step.
///
/// # Errors
/// [`CliError::Input`] for a bad scene; [`CliError::Failed`] if the critical step cannot be evaluated.
pub fn info(args: InfoArgs) -> Result<(), CliError> {
    let mut loaded = load_scene(args.scene.as_deref())?;
    let scene = &mut loaded.scene;
    let d = scene.describe();
    let edges = scene.mesh().edges().len();
    let rest = scene.mesh().positions().to_vec();
    let solve = *scene.solve();
    let description = scene.spec().description.clone();
    let directors = scene.model().num_nodes() - scene.model().num_vertices();
    // a midedge shell has no explicit critical time step (its directors carry no mass)
    let critical = if directors > 0 {
        None
    } else {
        Some(critical_time_step(scene.model_mut(), &rest).map_err(|e| {
            CliError::Failed(format!(
                "cannot estimate the critical time step of {}: {e}",
                scene.name()
            ))
        })?)
    };

    let mut s = String::new();
    let _ = writeln!(s, "scene: {}", scene.name());
    if let Some(text) = description {
        let _ = writeln!(s, "  description: {text}");
    }
    let _ = writeln!(s, "  vertices: {}", d.vertices);
    let _ = writeln!(s, "  triangles: {}", d.triangles);
    let _ = writeln!(s, "  edges: {edges}");
    let _ = writeln!(s, "  hinges: {} (interior edges)", d.hinges);
    let _ = writeln!(s, "  DOFs: {}", d.dofs);
    if directors > 0 {
        let _ = writeln!(
            s,
            "  director unknowns: {directors} (one per edge, midedge-bending; massless, solved with the positions)"
        );
    }
    let pinned_vertices = (0..d.vertices)
        .filter(|&v| scene.model().pins().is_pinned(v))
        .count();
    let _ = writeln!(
        s,
        "  pinned DOFs: {} ({} vertices); free DOFs {}",
        d.pinned_dofs,
        pinned_vertices,
        d.dofs - d.pinned_dofs
    );
    let _ = writeln!(s, "  terms: {}", d.terms.len());
    for t in &d.terms {
        let _ = writeln!(
            s,
            "    - {} (method {}, {} elements)",
            t.name, t.method, t.elements
        );
    }
    let fields = if d.fields.is_empty() {
        "none".to_string()
    } else {
        d.fields.join(", ")
    };
    let _ = writeln!(s, "  force fields: {fields}");
    write_contact(&mut s, scene.obstacles(), scene.spec().contact.as_ref());
    let _ = writeln!(s, "  total mass: {:e} kg", d.total_mass);
    let g = d.gravity;
    let _ = writeln!(s, "  gravity: [{}, {}, {}] m/s^2", g.x, g.y, g.z);
    let _ = writeln!(s, "  drag: {} N s/m per vertex", d.drag);
    let _ = writeln!(s, "  solve: {}", d.solve.name());
    if let Some(dt) = solve.dt {
        let _ = writeln!(
            s,
            "  time step: {dt:e} s, {} steps, {} s",
            solve.steps,
            solve.duration()
        );
    }
    if let Some(critical) = critical.filter(|c| c.is_finite()) {
        let _ = writeln!(
            s,
            "  critical time step: {critical:.4e} s (explicit schemes, 2 / omega_max at the rest state)"
        );
        if let Some(dt) = solve.dt
            && !solve.kind.is_implicit()
            && d.solve != SolveKind::Static
            && dt > critical
        {
            let _ = writeln!(
                s,
                "  warning: dt = {dt:e} s is above the critical time step: the explicit run will be unstable"
            );
        }
    } else if critical.is_none() {
        let _ = writeln!(
            s,
            "  critical time step: none (explicit schemes cannot step massless directors: use an implicit one)"
        );
    } else {
        let _ = writeln!(
            s,
            "  critical time step: unbounded (no free vertex has stiffness)"
        );
    }
    print!("{s}");
    Ok(())
}

/// `[a, b, c]`, each number in Rust's shortest round-trip form.
fn vector(v: &Vector3<f64>) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}

/// One obstacle's shape at `t = 0`.
fn shape(o: &Obstacle) -> String {
    match &o.shape {
        Shape::Plane { point, normal } => {
            format!("point {} m, normal {}", vector(point), vector(normal))
        }
        Shape::Sphere { centre, radius } => {
            format!("centre {} m, radius {radius} m", vector(centre))
        }
        Shape::Mesh(m) => {
            let p = m.positions();
            let (lo, hi) = p.iter().fold(
                (
                    Vector3::repeat(f64::INFINITY),
                    Vector3::repeat(f64::NEG_INFINITY),
                ),
                |(lo, hi), q| (lo.inf(q), hi.sup(q)),
            );
            format!(
                "{} triangles, {} vertices, bounding box {} .. {} m",
                m.triangles().len(),
                p.len(),
                vector(&lo),
                vector(&hi)
            )
        }
    }
}

/// A scripted motion, as the scene gives it.
fn motion(m: &Motion) -> String {
    match m {
        Motion::Fixed => "fixed".into(),
        Motion::Translate { velocity } => format!("moving at {} m/s", vector(velocity)),
        Motion::Rotate {
            centre,
            axis,
            angular_velocity,
        } => format!(
            "rotating at {angular_velocity} rad/s about axis {} through {} m",
            vector(axis),
            vector(centre)
        ),
    }
}

/// The obstacles and `[contact]`'s parameters, or `obstacles: none`.
fn write_contact(s: &mut String, obstacles: &[Obstacle], contact: Option<&ContactSpec>) {
    if obstacles.is_empty() {
        let _ = writeln!(s, "  obstacles: none");
        return;
    }
    let _ = writeln!(s, "  obstacles: {}", obstacles.len());
    for o in obstacles {
        let _ = writeln!(
            s,
            "    - {}: {}; friction {}; {}",
            o.name,
            shape(o),
            o.friction,
            motion(&o.motion)
        );
    }
    if let Some(c) = contact {
        let stiffness = match c.stiffness {
            StiffnessSpec::Auto => "auto".to_string(),
            StiffnessSpec::Value(k) => format!("{k}"),
        };
        let projection = match c.projection {
            ProjectionSpec::None => "none",
            ProjectionSpec::Clamp => "clamp",
            ProjectionSpec::Abs => "abs",
            ProjectionSpec::OutOfPlane => "out-of-plane",
        };
        let _ = writeln!(
            s,
            "  contact: distance {} m, thickness {} m, stiffness {stiffness}, friction_velocity {} m/s, \
             friction_iterations {}, projection {projection}",
            c.distance, c.thickness, c.friction_velocity, c.friction_iterations
        );
    }
}
