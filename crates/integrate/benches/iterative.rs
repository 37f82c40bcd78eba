//! The iterative path (`SolverKind::Pcg`) against Cholesky, on the default scene's constants (StVK +
//! hinge, alternating grid, backward Euler at 60 Hz, falling from rest, `projection = "none"`). For
//! each size and solver: wall time per step, Newton and CG iterations per step, the time building
//! preconditioners (or factoring) and in solves, the largest position difference from the Cholesky
//! answer after the same steps, and what `auto` predicts for the Cholesky factor.
//! `DRAPE_BENCH_CELLS=64,128` picks the sizes (default 64,128,256); `DRAPE_BENCH_STEPS` the steps timed
//! (default 6); `DRAPE_BENCH_SOLVERS=cholesky,component-factor,...` the rows (default all: cholesky,
//! reused-cholesky, component-factor, scalar-factor, block-jacobi, jacobi); one solver per process
//! gives its peak RSS. `DRAPE_BENCH_STIFF=1` runs the stiff cloth of issue 10's comparison with NVIDIA
//! Warp instead (E = 2.6e7 Pa, h = 1 mm, 0.1 kg/m^2, no drag; the first step timed too, since Warp's
//! figure is per step from rest); `DRAPE_BENCH_TOL` sets Newton's relative force tolerance. Plain harness: `cargo bench -p drape-integrate --bench iterative`.

mod common;

use std::time::Instant;

use common::{DT, after_first_step, peak_rss_mb, stiff_cloth_model};
use drape_forces::Projection;
use drape_integrate::{
    BackwardEuler, Integrator, NewtonParams, Preconditioner, SolverKind, StepReport,
};
use drape_mesh::Diagonal;
use nalgebra::Vector3;

/// The solver of a row; `reuse` is the `component-factor-reuse` row's bound.
fn solver(name: &str, reuse: usize) -> Option<SolverKind> {
    match name {
        "cholesky" => Some(SolverKind::Cholesky),
        "reused-cholesky" => Some(SolverKind::REUSED_CHOLESKY),
        "auto" => Some(SolverKind::Auto {
            memory_budget: None,
        }),
        "component-factor-reuse" => Some(SolverKind::Pcg {
            preconditioner: Preconditioner::ComponentFactor,
            max_iterations: 20_000,
            forcing_max: 0.1,
            reuse_iterations: reuse,
        }),
        p => Preconditioner::from_name(p).map(|preconditioner| SolverKind::Pcg {
            preconditioner,
            max_iterations: 20_000,
            forcing_max: 0.1,
            reuse_iterations: 0,
        }),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sizes: Vec<usize> = std::env::var("DRAPE_BENCH_CELLS")
        .ok()
        .map(|s| s.split(',').filter_map(|c| c.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![64, 128, 256]);
    let steps: usize = std::env::var("DRAPE_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(6);
    // DRAPE_BENCH_TOL: Newton's relative force tolerance (default NewtonParams's, 1e-8)
    let tolerance: Option<f64> = std::env::var("DRAPE_BENCH_TOL")
        .ok()
        .and_then(|s| s.parse().ok());
    // DRAPE_BENCH_REUSE: the component-factor-reuse row's CG bound on a held factor (default 12)
    let reuse: usize = std::env::var("DRAPE_BENCH_REUSE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(12);
    let names: Vec<String> = std::env::var("DRAPE_BENCH_SOLVERS")
        .map(|s| s.split(',').map(|n| n.trim().to_string()).collect())
        .unwrap_or_else(|_| {
            [
                "cholesky",
                "reused-cholesky",
                "component-factor",
                "scalar-factor",
                "block-jacobi",
                "jacobi",
            ]
            .map(String::from)
            .to_vec()
        });
    println!(
        "cells  solver            per-step  newton/step  cg/step  setup-s/step  solve-s/step  factor MB  \
         predicted MB  peak RSS MB  max|x - x_first|  state bits"
    );
    for &cells in &sizes {
        let mut reference: Option<Vec<Vector3<f64>>> = None;
        for name in &names {
            let kind = solver(name, reuse).ok_or_else(|| format!("unknown solver {name}"))?;
            let defaults = NewtonParams::default();
            let newton = NewtonParams {
                projection: Projection::None,
                solver: kind,
                gradient_tolerance: tolerance.unwrap_or(defaults.gradient_tolerance),
                ..defaults
            };
            let stiff = std::env::var("DRAPE_BENCH_STIFF").is_ok_and(|v| v == "1");
            let (mut model, mut state, mut be) = if stiff {
                let (model, state) = stiff_cloth_model(cells)?;
                (model, state, BackwardEuler::new(newton))
            } else {
                after_first_step("hinge", Diagonal::Alternating, cells, newton)?
            };
            let mut total = StepReport::default();
            let start = Instant::now();
            for k in 0..steps {
                let r = be.step(&mut model, &mut state, DT)?;
                if !r.converged {
                    return Err(format!("{name}: step {k} did not converge").into());
                }
                total.newton_iterations += r.newton_iterations;
                total.linear_iterations += r.linear_iterations;
                total.timings += r.timings;
            }
            let per_step = start.elapsed().as_secs_f64() / steps as f64;
            // a fingerprint of the final state's bits, to compare runs (thread counts) bit for bit
            let bits = state.x.iter().fold(0u64, |h, p| {
                p.iter()
                    .fold(h, |h, v| (h ^ v.to_bits()).wrapping_mul(0x100_0000_01b3))
            });
            let diff = reference.as_ref().map_or(0.0, |a| {
                a.iter()
                    .zip(&state.x)
                    .map(|(p, q)| (p - q).norm())
                    .fold(0.0, f64::max)
            });
            let info = model.factor_info();
            let mb = |entries: f64| entries * 8.0 / 1e6;
            let factor = info.map_or(0.0, |i| {
                // a component factor holds one factor per component
                let copies = if i.preconditioner == Some("component-factor") {
                    3.0
                } else {
                    1.0
                };
                copies * mb(i.factor_entries as f64)
            });
            let predicted = info
                .and_then(|i| i.auto)
                .map_or(f64::NAN, |a| mb(a.predicted_factor_entries));
            let s = steps as f64;
            println!(
                "{cells:>5}  {name:<16}  {per_step:>7.3}s  {:>11.2}  {:>7.1}  {:>11.3}s  {:>11.3}s  {factor:>9.0}  \
                 {predicted:>12.0}  {:>11.0}  {diff:>10.1e}  {bits:016x}",
                total.newton_iterations as f64 / s,
                total.linear_iterations as f64 / s,
                total.timings.factorization.as_secs_f64() / s,
                total.timings.solve.as_secs_f64() / s,
                peak_rss_mb(),
            );
            if reference.is_none() {
                reference = Some(state.x);
            }
        }
    }
    Ok(())
}
