//! What the benchmarks share: the default scene's model on a `cells x cells` grid, and the peak RSS.
#![allow(dead_code)]

use std::sync::Arc;

use drape_energy::{
    HingeBending, MidedgeBending, MidedgeFormulation, PlaneStress, RestFrame, StvkMembrane,
    lumped_masses,
};
use drape_forces::{Energy, Potential, ReducedAd, SparseReducedAd};
use drape_integrate::{BackwardEuler, Integrator, Model, NewtonParams, Pins, State};
use drape_mesh::{Diagonal, Grid};
use nalgebra::Vector3;

/// The default scene's time step (s).
pub const DT: f64 = 1.0 / 60.0;

/// [`default_scene_model`] with backward Euler on `newton` (`projection = "none"`, the shipped dynamic
/// scenes' choice, unless `newton` says otherwise) after its first step of [`DT`]: the step that pays the
/// symbolic analysis and the first factorisation, which no benchmark times.
pub fn after_first_step(
    bending: &str,
    diagonal: Diagonal,
    cells: usize,
    newton: NewtonParams,
) -> Result<(Model, State, BackwardEuler), Box<dyn std::error::Error>> {
    let (mut model, mut state) = default_scene_model(bending, diagonal, cells)?;
    let mut be = BackwardEuler::new(newton);
    be.step(&mut model, &mut state, DT)?;
    Ok((model, state, be))
}

/// The cloth of issue 10's comparison with NVIDIA Warp: 1 m x 1 m, `cells x cells` (alternating),
/// 0.1 kg/m^2, StVK + hinge with E = 2.6e7 Pa, nu = 0.3, h = 1 mm, two corners pinned, gravity, no
/// drag; the model and its rest state.
pub fn stiff_cloth_model(cells: usize) -> Result<(Model, State), Box<dyn std::error::Error>> {
    let grid = Grid::new([cells, cells], [1.0, 1.0]).diagonal(Diagonal::Alternating);
    let mesh = grid.build()?;
    let n = mesh.num_vertices();
    let material = PlaneStress::new("stiff", 2.6e7, 0.3, 1.0e-3)?;
    let terms: Vec<Box<dyn Energy>> = vec![
        Box::new(ReducedAd::new(Arc::new(StvkMembrane::new(
            &mesh,
            material,
            RestFrame::Flattened,
        )?))),
        Box::new(ReducedAd::new(Arc::new(HingeBending::new(
            &mesh, material,
        )?))),
    ];
    let pins = Pins::fixed(n, &[grid.vertex(0, cells), grid.vertex(cells, cells)])?;
    let model = Model::new(lumped_masses(&mesh, 0.1)?, Potential::new(n, terms)?)?
        .with_gravity(Vector3::new(0.0, 0.0, -9.81))
        .with_pins(pins)?;
    let state = model.state(mesh.positions().to_vec())?;
    Ok((model, state))
}

/// The default scene's constants (StVK E = 5e5 Pa, nu = 0.3, h = 1 mm, 0.2 kg/m^2, drag 0.002, two
/// pinned corners) on a 1 m square `cells x cells` grid, with `bending` = `"hinge"` or `"midedge"`;
/// the model and its rest state.
pub fn default_scene_model(
    bending: &str,
    diagonal: Diagonal,
    cells: usize,
) -> Result<(Model, State), Box<dyn std::error::Error>> {
    let grid = Grid::new([cells, cells], [1.0, 1.0]).diagonal(diagonal);
    let mesh = grid.build()?;
    let n = mesh.num_vertices();
    let material = PlaneStress::new("cloth", 5.0e5, 0.3, 1.0e-3)?;
    let membrane: Box<dyn Energy> = Box::new(ReducedAd::new(Arc::new(StvkMembrane::new(
        &mesh,
        material,
        RestFrame::Flattened,
    )?)));
    let (bend, nodes): (Box<dyn Energy>, usize) = if bending == "hinge" {
        (
            Box::new(ReducedAd::new(Arc::new(HingeBending::new(
                &mesh, material,
            )?))),
            n,
        )
    } else {
        let m = Arc::new(MidedgeBending::new(
            &mesh,
            material,
            MidedgeFormulation::Tan,
        )?);
        let nodes = m.num_nodes();
        (Box::new(SparseReducedAd::<_, 9, 3>::new(m)), nodes)
    };
    let potential = Potential::new(nodes, vec![membrane, bend])?;
    let pins = Pins::fixed(n, &[grid.vertex(0, cells), grid.vertex(cells, cells)])?;
    let model = Model::new(lumped_masses(&mesh, 0.2)?, potential)?
        .with_gravity(Vector3::new(0.0, 0.0, -9.81))
        .with_drag(0.002)?
        .with_pins(pins)?;
    let state: State = model.state(mesh.positions().to_vec())?;
    Ok((model, state))
}

/// The process's peak resident set so far (MB; `VmHWM` of /proc/self/status, NaN where there is none).
pub fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .unwrap_or_default()
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}
