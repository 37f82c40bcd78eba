//! The CLI's default scene (`docs/scenes/default.toml`: a 1 m square cloth held flat by two adjacent
//! corners and released, StVK membrane + hinge bending, gravity, drag, backward Euler at dt = 1/60 s with
//! no projection (regularise-and-retry); the same constants) at 64^2, 128^2 and 256^2 cells: Newton iterations per
//! step, the time split per step, the symbolic analysis (once), the ratio of the time per Newton iteration
//! to one numeric Cholesky factorisation, and the peak RSS (the process's high-water mark so far). The same
//! cloth is then run with `midedge-bending` in place of the hinge: the larger system (one director unknown
//! per edge, about 2.8 per vertex), differentiated as the scene does (`SparseReducedAd`, `q = II`).
//! Plain harness: `cargo bench -p drape-integrate`.

mod common;

use std::time::Instant;

use common::{DT, after_first_step, peak_rss_mb};
use drape_forces::Projection;
use drape_integrate::{Integrator, NewtonParams, StepReport};
use drape_mesh::Diagonal;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!(
        "bending  cells  dofs    symbolic  steps  newton/step  assembly/step  factor/step  solve/step  step      \
         per-newton  numeric-llt  ratio  regul.  peak-RSS"
    );
    for (bending, cells, steps) in [
        ("hinge", 64usize, 8usize),
        ("midedge", 64, 8),
        ("hinge", 128, 4),
        ("midedge", 128, 4),
        ("hinge", 256, 2),
        ("midedge", 256, 2),
    ] {
        let newton = NewtonParams {
            projection: Projection::None,
            ..NewtonParams::default()
        };
        let (mut model, mut state, mut be) =
            after_first_step(bending, Diagonal::Alternating, cells, newton)?;
        let dt = DT;
        let symbolic = model.symbolic_time().unwrap_or_default();
        let mut total = StepReport::default();
        let start = Instant::now();
        for _ in 0..steps {
            let r = be.step(&mut model, &mut state, dt)?;
            total.newton_iterations += r.newton_iterations;
            total.regularizations += r.regularizations;
            total.timings.assembly += r.timings.assembly;
            total.timings.factorization += r.timings.factorization;
            total.timings.solve += r.timings.solve;
        }
        let wall = start.elapsed().as_secs_f64();
        let s = steps as f64;
        let iterations = total.newton_iterations.max(1) as f64;
        let factorizations = (total.newton_iterations + total.regularizations).max(1) as f64;
        let llt = total.timings.factorization.as_secs_f64() / factorizations;
        let per_newton = wall / iterations;
        println!(
            "{bending:>7}  {cells:>5}  {:>6}  {:>7.3}s  {steps:>5}  {:>11.2}  {:>12.3}s  {:>10.3}s  {:>9.3}s  {:>7.3}s  {:>9.3}s  \
             {:>10.3}s  {:>5.2}  {:>6}  {:>6.0} MB",
            model.free_dofs(),
            symbolic.as_secs_f64(),
            iterations / s,
            total.timings.assembly.as_secs_f64() / s,
            total.timings.factorization.as_secs_f64() / s,
            total.timings.solve.as_secs_f64() / s,
            wall / s,
            per_newton,
            llt,
            per_newton / llt,
            total.regularizations,
            peak_rss_mb(),
        );
    }
    Ok(())
}
