//! `drape info`: what a scene builds, in numbers.

use std::fmt::Write;

use drape_integrate::critical_time_step;
use drape_scene::SolveKind;

use crate::args::InfoArgs;
use crate::config::load_scene;
use crate::error::CliError;

/// Prints the scene's sizes, terms, mass and the explicit critical time step.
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
