//! Reusing the Cholesky factor (inexact Newton, `SolverKind::ReusedCholesky`) against refactoring every
//! Newton iteration, on the default scene's constants (StVK + hinge, alternating grid, backward Euler at
//! 60 Hz, falling from rest). For each size and solver: wall time per step, Newton iterations,
//! factorisations and CG iterations per step, the time in factorisations and in solves (triangular
//! solves or CG), and the largest position difference from the always-refactor answer after the same
//! steps. Variants of the CG bound `K` and of `eta_max` show the sensitivity; `drop every 2` drops the
//! factor every second step, as `drape run` does at each frame of the default scene (`every = 2`).
//! `DRAPE_BENCH_CELLS=32,64` picks the sizes (default 64,128,256); `DRAPE_BENCH_STEPS` the steps timed
//! (default 12; 6 from 256 cells); `DRAPE_BENCH_QUICK=1` runs only the first three rows (refactor,
//! reused, reused with drops) and prints the peak RSS.
//! Plain harness: `cargo bench -p drape-integrate --bench factor_reuse`.

mod common;

use std::time::Instant;

use common::{DT, after_first_step, peak_rss_mb};
use drape_forces::Projection;
use drape_integrate::{Integrator, NewtonParams, SolverKind, StepReport};
use drape_mesh::Diagonal;
use nalgebra::Vector3;

struct Run {
    per_step: f64,
    total: StepReport,
    x: Vec<Vector3<f64>>,
}

fn run(
    cells: usize,
    solver: SolverKind,
    drop_every: Option<usize>,
    steps: usize,
) -> Result<Run, Box<dyn std::error::Error>> {
    let newton = NewtonParams {
        projection: Projection::None,
        solver,
        ..NewtonParams::default()
    };
    // the first step pays the analysis (and the first factorisation) for every solver alike
    let (mut model, mut state, mut be) =
        after_first_step("hinge", Diagonal::Alternating, cells, newton)?;
    let dt = DT;
    let mut total = StepReport::default();
    let start = Instant::now();
    for k in 0..steps {
        if drop_every.is_some_and(|e| k % e == 0) {
            model.drop_factor();
        }
        let r = be.step(&mut model, &mut state, dt)?;
        if !r.converged {
            return Err(format!("step {k} did not converge").into());
        }
        total.newton_iterations += r.newton_iterations;
        total.factorizations += r.factorizations;
        total.linear_iterations += r.linear_iterations;
        total.timings += r.timings;
    }
    Ok(Run {
        per_step: start.elapsed().as_secs_f64() / steps as f64,
        total,
        x: state.x,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sizes: Vec<usize> = std::env::var("DRAPE_BENCH_CELLS")
        .ok()
        .map(|s| s.split(',').filter_map(|c| c.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![64, 128, 256]);
    let steps_env: Option<usize> = std::env::var("DRAPE_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok());
    println!(
        "cells  solver                      per-step  newton/step  llt/step  cg/step  factor-s/step  solve-s/step  \
         speedup  max|x - x_refactor|"
    );
    for &cells in &sizes {
        let steps = steps_env.unwrap_or(if cells >= 256 { 6 } else { 12 });
        let reused = |max_iterations, forcing_max| SolverKind::ReusedCholesky {
            max_iterations,
            forcing_max,
        };
        let variants = [
            ("cholesky (refactor)", SolverKind::Cholesky, None),
            ("reused K=12 eta=0.1", SolverKind::REUSED_CHOLESKY, None),
            (
                "reused K=12 eta=0.1 drop/2",
                SolverKind::REUSED_CHOLESKY,
                Some(2),
            ),
            ("reused K=6 eta=0.1", reused(6, 0.1), None),
            ("reused K=25 eta=0.1", reused(25, 0.1), None),
            ("reused K=12 eta=0.5", reused(12, 0.5), None),
            ("reused K=12 eta=0.01", reused(12, 0.01), None),
        ];
        let quick = std::env::var("DRAPE_BENCH_QUICK").is_ok_and(|v| v == "1");
        let mut reference: Option<Run> = None;
        for (label, solver, drop_every) in variants.into_iter().take(if quick { 3 } else { 7 }) {
            let r = run(cells, solver, drop_every, steps)?;
            let s = steps as f64;
            let (speedup, diff) = match &reference {
                None => (1.0, 0.0),
                Some(a) => (
                    a.per_step / r.per_step,
                    a.x.iter()
                        .zip(&r.x)
                        .map(|(p, q)| (p - q).norm())
                        .fold(0.0, f64::max),
                ),
            };
            println!(
                "{cells:>5}  {label:<26}  {:>7.3}s  {:>11.2}  {:>8.2}  {:>7.1}  {:>12.3}s  {:>11.3}s  {:>7.2}  {:>10.1e}",
                r.per_step,
                r.total.newton_iterations as f64 / s,
                r.total.factorizations as f64 / s,
                r.total.linear_iterations as f64 / s,
                r.total.timings.factorization.as_secs_f64() / s,
                r.total.timings.solve.as_secs_f64() / s,
                speedup,
                diff
            );
            if reference.is_none() {
                reference = Some(r);
            }
            if quick {
                println!("       peak RSS so far {:.0} MB", peak_rss_mb());
            }
        }
    }
    Ok(())
}
