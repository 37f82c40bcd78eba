//! One linear solve of an implicit step, `A dx = b` on the free DOFs: the solver's choice, the reuse of
//! a held factor, and regularise-and-retry. Newton's iterations and Baraff-Witkin's single solve both
//! come here, so the solvers ([`SolverKind`]) behave the same in every integrator.
//!
//! **Regularise and retry.** A non-positive pivot (or negative curvature met by CG) means `A` is not
//! positive definite: the solve is retried on `A + mu diag(max(|A_jj|, 1e-3 mean|A_jj|))`, `mu` from
//! `mu_start` growing tenfold per retry, at most `max_regularizations` times.
//!
//! **Reusing the factor** ([`SolverKind::ReusedCholesky`], and [`SolverKind::Pcg`]'s preconditioner
//! factor alike). When the system holds a factor `L L^T` of an earlier matrix, the solve first runs CG
//! on the current `A` preconditioned by it, to the relative
//! residual `forcing`, within a fixed number of iterations. CG's iterate `x` then satisfies
//! `b . x > 0` (it minimises `x^T A x / 2 - b . x` over a Krylov space of a positive definite problem),
//! so a Newton direction from it is a descent direction; the routine checks that anyway. If CG does not
//! get there (too many iterations, negative curvature, or no descent), the current matrix is factored
//! and solved directly, which also refreshes the held factor. A preconditioner from a regularised
//! factor is still positive definite, so it serves as well as any.

use std::time::Instant;

use crate::error::IntegrateError;
use crate::linear::{Pcg, ReducedSystem, SolverKind};
use crate::ordering::Ordering;
use crate::report::Timings;

/// What a solve may use and how hard it may try.
pub(crate) struct SolveParams {
    pub solver: SolverKind,
    pub ordering: Ordering,
    pub max_regularizations: usize,
    /// The first relative shift after a failed factorisation.
    pub mu_start: f64,
    /// The relative residual the CG of a reused factor or of PCG must reach (ignored by the others).
    pub forcing: f64,
    /// Who is solving, for errors (`"newton"`, `"baraff-witkin"`).
    pub caller: &'static str,
    pub step: Option<usize>,
    /// The Newton iteration (0-based) within the step, for errors.
    pub iteration: usize,
}

/// What one solve did.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Solved {
    /// Regularised retries.
    pub regularizations: usize,
    /// The relative shift of the successful solve (0 without regularisation).
    pub shift: f64,
    /// CG iterations (Jacobi CG, or CG on a reused factor, failed attempts included).
    pub linear_iterations: usize,
    /// Numeric factorisations attempted.
    pub factorizations: usize,
}

/// Scratch buffers a solver keeps between solves.
#[derive(Default)]
pub(crate) struct SolveBuffers {
    rhs: Vec<f64>,
    scale: Vec<f64>,
}

/// Solves `A x = b` for the matrix `system` holds (filled by `refill(system, shift, scale)` with
/// `shift = 0` before the call, and refilled through it for a regularised retry), `b` in `x`, the
/// solution written over it.
///
/// # Errors
/// [`IntegrateError::Solver`] when `A` stays indefinite after the retries, or Jacobi CG does not
/// converge; errors of the symbolic analysis.
pub(crate) fn solve(
    system: &mut ReducedSystem,
    x: &mut [f64],
    params: &SolveParams,
    buffers: &mut SolveBuffers,
    timings: &mut Timings,
    refill: &mut dyn FnMut(&mut ReducedSystem, f64, &[f64]),
) -> Result<Solved, IntegrateError> {
    let mut out = Solved::default();
    buffers.rhs.clear();
    buffers.rhs.extend_from_slice(x);
    let solver = resolve(params.solver, system, params.ordering, timings)?;
    // a factor held from an earlier matrix first: the system's own (reused-cholesky) or PCG's
    // preconditioner, by CG given up as soon as it would need more than the solver's bound
    let held = match solver {
        SolverKind::ReusedCholesky { max_iterations, .. } if system.has_factor() => {
            Some((false, max_iterations))
        }
        SolverKind::Pcg {
            preconditioner,
            reuse_iterations,
            ..
        } if reuse_iterations > 0 && system.holds_preconditioner(preconditioner) => {
            Some((true, reuse_iterations))
        }
        _ => None,
    };
    if let Some((preconditioner, bound)) = held {
        let t = Instant::now();
        let outcome = if preconditioner {
            system.solve_pcg_held(x, params.forcing, bound)
        } else {
            system.solve_pcg_factor(x, params.forcing, bound)
        };
        timings.solve += t.elapsed();
        match outcome {
            Pcg::Converged(it) => {
                out.linear_iterations += it;
                let descent: f64 = buffers.rhs.iter().zip(x.iter()).map(|(b, x)| b * x).sum();
                if descent > 0.0 || it == 0 {
                    return Ok(out);
                }
            }
            Pcg::NegativeCurvature(it) | Pcg::NotConverged { iterations: it, .. } => {
                out.linear_iterations += it;
            }
        }
        x.copy_from_slice(&buffers.rhs);
    }
    let mut tries = 0;
    loop {
        let ok = match solver {
            SolverKind::Cholesky | SolverKind::ReusedCholesky { .. } | SolverKind::Auto { .. } => {
                let t = Instant::now();
                let ok = system.factor(params.ordering)?;
                out.factorizations += 1;
                timings.factorization += t.elapsed();
                if ok {
                    let t = Instant::now();
                    system.solve(x);
                    timings.solve += t.elapsed();
                }
                ok
            }
            SolverKind::ConjugateGradient {
                tolerance,
                max_iterations,
            } => {
                let t = Instant::now();
                let r = system
                    .solve_cg(x, tolerance, max_iterations)
                    .map_err(|e| match e {
                        IntegrateError::Solver { solver, reason, .. } => IntegrateError::Solver {
                            solver,
                            step: params.step,
                            reason,
                        },
                        e => e,
                    })?;
                timings.solve += t.elapsed();
                out.linear_iterations += r.unwrap_or(0);
                r.is_some()
            }
            SolverKind::Pcg {
                preconditioner,
                max_iterations,
                ..
            } => {
                let t = Instant::now();
                let (outcome, factored, setup) = system.solve_pcg(
                    x,
                    preconditioner,
                    params.ordering,
                    params.forcing,
                    max_iterations,
                )?;
                out.factorizations += usize::from(factored);
                timings.factorization += setup;
                timings.solve += t.elapsed().saturating_sub(setup);
                match outcome {
                    Pcg::Converged(it) => {
                        out.linear_iterations += it;
                        // from x = 0 on a positive definite system CG's iterate descends; on an
                        // indefinite one that CG did not detect it may not: then regularise
                        let descent: f64 =
                            buffers.rhs.iter().zip(x.iter()).map(|(b, x)| b * x).sum();
                        descent > 0.0 || it == 0
                    }
                    Pcg::NegativeCurvature(it) => {
                        out.linear_iterations += it;
                        false
                    }
                    Pcg::NotConverged {
                        iterations,
                        residual,
                    } => {
                        return Err(IntegrateError::Solver {
                            solver: "pcg",
                            step: params.step,
                            reason: format!(
                                "{} iteration {}: CG preconditioned by {} reached the relative residual \
                                 {residual:.3e} after {iterations} iterations, not the {:.3e} asked: raise \
                                 pcg_max_iterations (with solver = \"pcg\"), use preconditioner = \
                                 \"component-factor\" if it is another, a smaller time step, or solver = \
                                 \"cholesky\" if its factor fits",
                                params.caller,
                                params.iteration,
                                preconditioner.name(),
                                params.forcing
                            ),
                        });
                    }
                }
            }
        };
        if ok {
            return Ok(out);
        }
        if tries == params.max_regularizations {
            return Err(IntegrateError::Solver {
                solver: params.caller,
                step: params.step,
                reason: format!(
                    "the system matrix stayed indefinite after {tries} regularised retries (last shift {:e} x \
                     diagonal): use projection = clamp, a smaller time step, or check the material",
                    out.shift
                ),
            });
        }
        let t = Instant::now();
        if tries == 0 {
            system.diagonal(&mut buffers.scale);
            let n = buffers.scale.len().max(1) as f64;
            let mean = buffers.scale.iter().map(|v| v.abs()).sum::<f64>() / n;
            let floor = if mean > 0.0 { 1e-3 * mean } else { 1.0 };
            buffers
                .scale
                .iter_mut()
                .for_each(|v| *v = v.abs().max(floor));
            out.shift = params.mu_start;
        } else {
            out.shift *= 10.0;
        }
        tries += 1;
        out.regularizations += 1;
        refill(system, out.shift, &buffers.scale);
        x.copy_from_slice(&buffers.rhs);
        timings.assembly += t.elapsed();
    }
}

/// `solver` with [`SolverKind::Auto`] resolved to what it picks on `system` (the first call's analysis
/// of the node graph counted with the factorisations, as the Cholesky path's analysis is).
pub(crate) fn resolve(
    solver: SolverKind,
    system: &mut ReducedSystem,
    ordering: Ordering,
    timings: &mut Timings,
) -> Result<SolverKind, IntegrateError> {
    match solver {
        SolverKind::Auto { memory_budget } => {
            let t = Instant::now();
            let kind = system.auto_pick(memory_budget, ordering)?;
            timings.factorization += t.elapsed();
            Ok(kind)
        }
        s => Ok(s),
    }
}

/// The Eisenstat-Walker forcing term (their choice 2, with its safeguard): the relative residual a
/// Newton iteration's inexact solve must reach.
///
/// `eta_k = min(eta_max, max(0.9 (|g_k| / |g_{k-1}|)^2, 0.9 eta_{k-1}^2 [if > 0.1], floor))`, and
/// `eta_max` at a step's first iteration. `floor = 0.5 tol F / |g_k|` keeps the last iterations from
/// solving more accurately than the stopping test can see (S. C. Eisenstat and H. F. Walker, "Choosing
/// the forcing terms in an inexact Newton method", SIAM J. Sci. Comput. 17, 1996).
pub(crate) fn forcing_term(
    eta_max: f64,
    previous: Option<(f64, f64)>,
    g_norm: f64,
    floor: f64,
) -> f64 {
    let eta = match previous {
        None => eta_max,
        Some((g_prev, eta_prev)) => {
            let mut eta = 0.9 * (g_norm / g_prev).powi(2);
            let safeguard = 0.9 * eta_prev * eta_prev;
            if safeguard > 0.1 {
                eta = eta.max(safeguard);
            }
            eta
        }
    };
    // no relative residual below 1e-12 is reachable in double precision on these systems
    eta.max(floor).max(1e-12).min(eta_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_forcing_term_follows_the_residual_and_stays_in_its_bounds() {
        assert_eq!(forcing_term(0.1, None, 1.0, 0.0), 0.1);
        // quadratic convergence asks for a quadratically smaller residual
        let eta = forcing_term(0.1, Some((1.0, 0.1)), 0.01, 0.0);
        assert!((eta - 0.9e-4).abs() < 1e-18, "{eta}");
        // a slow iteration never asks for more than eta_max
        assert_eq!(forcing_term(0.1, Some((1.0, 0.1)), 2.0, 0.0), 0.1);
        // the safeguard keeps eta from dropping fast after a large one
        let eta = forcing_term(0.9, Some((1.0, 0.9)), 1e-3, 0.0);
        assert!((eta - 0.9 * 0.81).abs() < 1e-15, "{eta}");
        // the floor: no more accuracy than the stopping test sees
        assert_eq!(forcing_term(0.1, Some((1.0, 0.1)), 1e-3, 0.05), 0.05);
    }
}
