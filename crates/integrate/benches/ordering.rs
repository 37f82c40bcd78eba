//! The Cholesky factor under each fill-reducing ordering, on the default scene's systems: AMD against
//! METIS nested dissection, side by side. For each mesh (the default scene's constants: StVK membrane +
//! hinge bending on alternating and ij grids, and the midedge shell on the alternating grid) and each
//! ordering: the analysis time (ordering + symbolic, once), the factor's stored entries, the numeric
//! factorisation per Newton iteration, the time per Newton iteration against it, and the largest
//! position difference between the two orderings' answers after the same steps (round-off only).
//! `DRAPE_BENCH_CELLS=16,32,64` picks the sizes (default 32,64,128,256).
//! Plain harness: `cargo bench -p drape-integrate --bench ordering`.

mod common;

use std::time::Instant;

use common::{DT, after_first_step};
use drape_forces::Projection;
use drape_integrate::{Integrator, NewtonParams, Ordering, StepReport};
use drape_mesh::Diagonal;
use nalgebra::Vector3;

struct Run {
    analysis: f64,
    factor_entries: usize,
    flops: f64,
    llt: f64,
    per_newton: f64,
    newton_per_step: f64,
    x: Vec<Vector3<f64>>,
}

fn run(
    bending: &str,
    diagonal: Diagonal,
    cells: usize,
    ordering: Ordering,
    steps: usize,
) -> Result<(usize, Run), Box<dyn std::error::Error>> {
    let newton = NewtonParams {
        projection: Projection::None,
        ordering,
        ..NewtonParams::default()
    };
    let (mut model, mut state, mut be) = after_first_step(bending, diagonal, cells, newton)?;
    let dt = DT;
    let info = model.factor_info().ok_or("no factor was analysed")?;
    let mut total = StepReport::default();
    let start = Instant::now();
    for _ in 0..steps {
        let r = be.step(&mut model, &mut state, dt)?;
        total.newton_iterations += r.newton_iterations;
        total.regularizations += r.regularizations;
        total.timings.factorization += r.timings.factorization;
    }
    let wall = start.elapsed().as_secs_f64();
    let iterations = total.newton_iterations.max(1) as f64;
    let factorizations = (total.newton_iterations + total.regularizations).max(1) as f64;
    Ok((
        model.free_dofs(),
        Run {
            analysis: info.analysis_time.as_secs_f64(),
            factor_entries: info.factor_entries,
            flops: info.factor_flops,
            llt: total.timings.factorization.as_secs_f64() / factorizations,
            per_newton: wall / iterations,
            newton_per_step: iterations / steps as f64,
            x: state.x.clone(),
        },
    ))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sizes: Vec<usize> = std::env::var("DRAPE_BENCH_CELLS")
        .ok()
        .map(|s| s.split(',').filter_map(|c| c.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![32, 64, 128, 256]);
    println!(
        "bending  grid         cells  dofs     ordering  analysis  L-entries  flops     numeric-llt  per-newton  ratio  \
         newton/step  fill-AMD/METIS  llt-AMD/METIS  max|x_amd - x_metis|"
    );
    for &cells in &sizes {
        for (bending, diagonal, name) in [
            ("hinge", Diagonal::Alternating, "alternating"),
            ("hinge", Diagonal::IJ, "ij"),
            ("midedge", Diagonal::Alternating, "alternating"),
        ] {
            let steps = if cells >= 256 { 1 } else { 2 };
            let (dofs, amd) = run(bending, diagonal, cells, Ordering::Amd, steps)?;
            let (_, metis) = run(bending, diagonal, cells, Ordering::Metis, steps)?;
            let diff = amd
                .x
                .iter()
                .zip(&metis.x)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            for (label, r) in [("amd", &amd), ("metis", &metis)] {
                println!(
                    "{bending:>7}  {name:<11}  {cells:>5}  {dofs:>7}  {label:>8}  {:>7.3}s  {:>8.2}M  {:>7.2}G  {:>10.4}s  \
                     {:>9.4}s  {:>5.2}  {:>11.2}  {:>14.2}  {:>13.2}  {:>10.1e}",
                    r.analysis,
                    r.factor_entries as f64 / 1e6,
                    r.flops / 1e9,
                    r.llt,
                    r.per_newton,
                    r.per_newton / r.llt,
                    r.newton_per_step,
                    amd.factor_entries as f64 / metis.factor_entries as f64,
                    amd.llt / metis.llt,
                    diff,
                );
            }
        }
    }
    Ok(())
}
