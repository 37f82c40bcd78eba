//! Static equilibrium: Newton with load stepping.

use drape_forces::{Projection, StepStart};
use nalgebra::Vector3;

use crate::error::IntegrateError;
use crate::model::{Model, eval_error};
use crate::newton::{Buffers, NewtonParams, Outcome, Problem, bounding_diagonal, minimise};
use crate::report::Timings;
use crate::state::State;

/// The parameters of a static solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticParams {
    /// The load increments: the largest increment is `1/load_steps` of the full load. With `adaptive`
    /// (the default) that is the first increment tried and the largest ever taken; without, the load is
    /// applied as exactly `1/K, 2/K, .., 1` of its value, `K = load_steps`.
    pub load_steps: usize,
    /// Adaptive load stepping: an increment whose Newton solve fails (an error of the line search or the
    /// linear solver, a non-finite energy, or the iteration limit with the relative residual above
    /// `max(1e3 gradient_tolerance, 1e-8)`) is undone and halved; after an easy
    /// increment (converged in at most [`StaticParams::EASY_ITERATIONS`] Newton iterations) the next
    /// one doubles, up to `1/load_steps`. The default tries the full load first (`load_steps = 1`), so
    /// a problem Newton solves in one go is solved in one go, and a hard one pays cuts only where it is
    /// hard.
    pub adaptive: bool,
    /// The smallest increment adaptive stepping tries, as a fraction of the load: a failure there ends
    /// the solve (an error, or `converged: false` if Newton only ran out of iterations).
    pub min_increment: f64,
    /// Newton's parameters for each load step. Without inertia the Hessian of a slack or compressed cloth
    /// is singular or indefinite: the default projects each element Hessian to PSD
    /// (`Projection::Clamp`), and regularise-and-retry handles the remaining singular directions (rigid
    /// motions about the pins). With `Projection::None` a buckling cloth needs large shifts and Newton
    /// degrades to slow, gradient-like steps.
    pub newton: NewtonParams,
    /// A linear static analysis instead of the nonlinear equilibrium: one solve
    /// `K(x_0) u = s f_ext - grad E(x_0)` with the exact tangent stiffness `K = Hess E` at the starting
    /// state (normally the rest state, where `grad E = 0`), `x = x_0 + u`: small-displacement
    /// elasticity (for a membrane, exactly P1 linear elasticity on the same mesh). No load stepping, no
    /// projection (`newton.projection` is ignored: a projected tangent would change the answer), no
    /// regularisation: a tangent that is not positive definite on the free DOFs (a mechanism, such as
    /// the out-of-plane directions of a flat membrane without bending) is an error. The report's
    /// `residual` is the nonlinear equations' relative residual at `x`, a measure of how far the load
    /// is from the linear regime; `converged` means the linear solve succeeded.
    pub linear: bool,
    /// An increment that fails with a projected tangent (`newton.projection` other than `None`) is
    /// retried once from the same start with the exact tangent (`Projection::None`, regularise-and-retry
    /// guarding its indefinite directions) before it is cut. A projected Newton converges only linearly
    /// near a bent answer: on a midedge cantilever bent to 73% of its length (20 x 4 cells) `abs` needed 117
    /// iterations and `clamp` 81 where the exact tangent needs 46, so within the scene default of 100
    /// iterations `abs` failed, and cutting the load did not help (8281 iterations in all, then failure).
    /// The projection still serves the increments it can do: a flat sheet under in-plane load, where the
    /// exact tangent is indefinite from the start. The report counts the retries (`exact_retries`).
    pub exact_retry: bool,
}

impl StaticParams {
    /// An increment converged in at most this many Newton iterations is easy: the next one doubles.
    pub const EASY_ITERATIONS: usize = 6;

    /// The relative residual below which an increment that ran out of Newton iterations is kept rather
    /// than cut: `max(1e3 tol, 1e-8)`, within three digits of the tolerance or at the round-off floor
    /// of the relative residual (measured on drape's membranes: 1.4e-9 to 1e-8).
    pub fn near_answer(newton: &NewtonParams) -> f64 {
        (1e3 * newton.gradient_tolerance).max(1e-8)
    }
}

impl Default for StaticParams {
    fn default() -> Self {
        StaticParams {
            load_steps: 1,
            adaptive: true,
            min_increment: 1e-4,
            linear: false,
            exact_retry: true,
            newton: NewtonParams {
                max_iterations: 100,
                gradient_tolerance: 1e-10,
                projection: Projection::Clamp,
                ..NewtonParams::default()
            },
        }
    }
}

/// What a static solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StaticReport {
    /// Load increments accepted.
    pub load_steps: usize,
    /// Increments undone and retried at half the size (adaptive stepping only).
    pub load_cuts: usize,
    /// The fraction of `load_scale` the returned state is the equilibrium of: 1 unless adaptive
    /// stepping stopped at `min_increment` with `converged: false`.
    pub load_fraction: f64,
    /// Newton iterations over all load steps (undone increments included).
    pub newton_iterations: usize,
    /// The relative residual `|grad Phi| / F` ([`NewtonParams`]) at the returned state (evaluated there
    /// also when Newton stopped on its step criterion).
    pub residual: f64,
    /// Whether every load step met the stopping criterion.
    pub converged: bool,
    /// Regularised retries over all iterations.
    pub regularizations: usize,
    /// Line-search halvings over all iterations.
    pub line_search_backtracks: usize,
    /// Increments that failed with the projected tangent and were retried with the exact one
    /// ([`StaticParams::exact_retry`]), successful or not.
    pub exact_retries: usize,
    /// Numeric factorisations over all iterations ([`crate::StepReport::factorizations`]).
    pub factorizations: usize,
    /// CG iterations over all iterations ([`crate::StepReport::linear_iterations`]).
    pub linear_iterations: usize,
    /// Line searches a state-dependent term's step bound cut, and the smallest cut
    /// ([`crate::StepReport::bounded_steps`]).
    pub bounded_steps: usize,
    pub smallest_bound: Option<f64>,
    /// The state-dependent terms' element set at the end ([`crate::StepReport::active_set`]).
    pub active_set: Option<drape_forces::ActiveSetStats>,
    /// Where the time went.
    pub timings: Timings,
}

/// The static equilibrium `grad E(x) = M g + f_fields` of the free vertices under the full load, from
/// `state.x` (pinned vertices at their prescribed positions at `state.t`). See
/// [`solve_static_with_load_scale`].
///
/// # Errors
/// As [`solve_static_with_load_scale`].
pub fn solve_static(
    model: &mut Model,
    state: &mut State,
    params: &StaticParams,
) -> Result<StaticReport, IntegrateError> {
    solve_static_with_load_scale(model, state, params, 1.0)
}

/// The static equilibrium under `load_scale` times the external load: minimises
/// `E(x) - s f_ext . x` over the free vertices, `f_ext = M g + f_fields(x_0, v_0, t)` evaluated once at the
/// starting state, ramping `s` from 0 to `load_scale`: adaptively (increments of at most `1/K` of it,
/// halved where Newton fails and doubled after easy ones; [`StaticParams::adaptive`]) or through
/// `load_scale k / K`, `k = 1..K`. A negative `load_scale` reverses
/// the load (used by the linear-elasticity check, a central difference in `s`). On success `state.x`
/// holds the equilibrium and `state.v` is zero (pinned vertices keep their prescribed velocity); `state.t`
/// is unchanged.
///
/// # Errors
/// [`IntegrateError::InvalidParameter`] for `load_steps == 0`, a non-finite `load_scale` or
/// `min_increment` outside `(0, 1]`; [`IntegrateError::NonFinite`] (with `step: None`) and
/// [`IntegrateError::Solver`] as for a time step (with adaptive stepping: at the smallest increment).
/// On error `state` is unchanged.
pub fn solve_static_with_load_scale(
    model: &mut Model,
    state: &mut State,
    params: &StaticParams,
    load_scale: f64,
) -> Result<StaticReport, IntegrateError> {
    if params.load_steps == 0 {
        return Err(IntegrateError::InvalidParameter {
            parameter: "load_steps",
            value: 0.0,
            allowed: ">= 1",
        });
    }
    if !load_scale.is_finite() {
        return Err(IntegrateError::InvalidParameter {
            parameter: "load_scale",
            value: load_scale,
            allowed: "finite",
        });
    }
    model.check_state(state)?;
    model.check_loads()?;
    state.check_finite(None)?;
    model.pins_mut().ensure_anchors(&state.x, state.t)?;
    let n = model.num_nodes();
    let mut f_unit = vec![0.0; 3 * n];
    model.external_force(&state.x, &state.v, state.t, 1.0, &mut f_unit);
    model.check_external(&f_unit, None)?;
    let c = vec![0.0; n];
    let y = vec![Vector3::zeros(); n];
    let mut x = state.x.clone();
    let mut v = vec![Vector3::zeros(); n];
    model.pins().apply(&mut x, &mut v, state.t);
    let step_scale = 1e-12 * bounding_diagonal(&x[..model.num_vertices()]);
    let mut buffers = Buffers::default();
    let mut report = StaticReport {
        converged: true,
        ..StaticReport::default()
    };
    if params.adaptive && !(params.min_increment > 0.0 && params.min_increment <= 1.0) {
        return Err(IntegrateError::InvalidParameter {
            parameter: "min_increment",
            value: params.min_increment,
            allowed: "0 < min_increment <= 1",
        });
    }
    let state_dependent = model.potential().has_state_dependent();
    if params.linear && state_dependent {
        return Err(IntegrateError::Unsupported {
            what: "a linear static analysis with contact (an [[obstacle]] or another state-dependent term)",
            fix: "contact is nonlinear (its barrier's elements appear and vanish with the state), so one solve with the tangent at rest cannot take it; drop `linear = true` for the nonlinear static solve",
        });
    }
    if params.linear {
        let f: Vec<f64> = f_unit.iter().map(|u| load_scale * u).collect();
        let problem = Problem {
            c: &c,
            y: &y,
            f_ext: &f,
            step_scale,
            linear: true,
            final_residual: false,
            init_stiffness: false,
        };
        return linear_static(model, state, &params.newton, &problem, x, v);
    }
    let largest = 1.0 / params.load_steps as f64;
    let mut f = vec![0.0; 3 * n];
    // the accepted load fraction, the next increment, and the increments taken so far (fixed stepping
    // computes the fraction as k / K, so that it lands on 1 exactly)
    let (mut done, mut increment, mut k) = (0.0f64, largest, 0usize);
    while done < 1.0 {
        let target = if params.adaptive {
            (done + increment).min(1.0)
        } else {
            (k + 1) as f64 / params.load_steps as f64
        };
        let s = load_scale * target;
        for (fi, ui) in f.iter_mut().zip(&f_unit) {
            *fi = s * ui;
        }
        let problem = Problem {
            c: &c,
            y: &y,
            f_ext: &f,
            step_scale,
            linear: false,
            final_residual: true,
            init_stiffness: true,
        };
        let mut trial = x.clone();
        if state_dependent {
            // each increment starts at the last accepted (admissible) state; a static solve has no time,
            // so a term's geometry stays at its pose at the state's time
            let start = StepStart {
                x: &x,
                t: state.t,
                h: None,
                z: &x,
                z_times: &[(1.0, state.t)],
                tau: 1.0,
                inertia: 0.0,
            };
            model
                .potential_mut()
                .begin_step(&start)
                .map_err(|e| eval_error(e, None))?;
        }
        let mut attempt = minimise(
            model,
            &mut trial,
            &problem,
            &params.newton,
            &mut buffers,
            None,
        );
        let mut failed = increment_failed(&attempt, &params.newton, &mut report);
        if failed && params.exact_retry && params.newton.projection != Projection::None {
            // the same increment from the same start on the exact tangent (StaticParams::exact_retry)
            report.exact_retries += 1;
            let exact = NewtonParams {
                projection: Projection::None,
                ..params.newton
            };
            trial.clone_from(&x);
            attempt = minimise(model, &mut trial, &problem, &exact, &mut buffers, None);
            failed = increment_failed(&attempt, &exact, &mut report);
        }
        if params.adaptive && failed {
            let cut = 0.5 * (target - done);
            if cut >= params.min_increment * (1.0 - 1e-12) {
                report.load_cuts += 1;
                increment = cut;
                continue;
            }
            // the smallest increment failed too
            match attempt {
                Err(e) => return Err(e),
                Ok(o) => {
                    report.residual = o.residual;
                    report.converged = false;
                    break;
                }
            }
        }
        let o = attempt?;
        let taken = target - done;
        x = trial;
        k += 1;
        done = target;
        report.load_steps += 1;
        report.load_fraction = done;
        report.residual = o.residual;
        report.converged &= o.converged;
        increment = if o.iterations <= StaticParams::EASY_ITERATIONS {
            (2.0 * taken).min(largest)
        } else {
            taken
        };
    }
    report.active_set = model.potential().active_stats();
    let next = State { x, v, t: state.t };
    next.check_finite(None)?;
    *state = next;
    Ok(report)
}

/// Adds an increment's work to `report`; whether it failed: an error of the solver or a non-finite
/// value, or the iteration limit away from the answer. An increment that stops near the answer
/// ([`StaticParams::near_answer`]: a tolerance under the round-off floor, which a smaller increment cannot
/// help) is kept and reported unconverged.
fn increment_failed(
    attempt: &Result<Outcome, IntegrateError>,
    newton: &NewtonParams,
    report: &mut StaticReport,
) -> bool {
    match attempt {
        Ok(o) => {
            report.newton_iterations += o.iterations;
            report.regularizations += o.regularizations;
            report.line_search_backtracks += o.backtracks;
            report.factorizations += o.factorizations;
            report.linear_iterations += o.linear_iterations;
            report.bounded_steps += o.bounded;
            if o.bounded > 0 {
                report.smallest_bound =
                    Some(report.smallest_bound.unwrap_or(1.0).min(o.smallest_bound));
            }
            report.timings += o.timings;
            !o.converged && (o.residual.is_nan() || o.residual > StaticParams::near_answer(newton))
        }
        Err(IntegrateError::Solver { .. } | IntegrateError::NonFinite { .. }) => true,
        Err(_) => false,
    }
}

/// [`StaticParams::linear`]: one solve with the exact tangent at `x` (pins applied) for `problem`
/// (built with `linear: true`).
fn linear_static(
    model: &mut Model,
    state: &mut State,
    newton: &NewtonParams,
    problem: &Problem,
    mut x: Vec<Vector3<f64>>,
    v: Vec<Vector3<f64>>,
) -> Result<StaticReport, IntegrateError> {
    let newton = NewtonParams {
        max_iterations: 1,
        projection: Projection::None,
        max_regularizations: 0,
        ..*newton
    };
    let o = minimise(model, &mut x, problem, &newton, &mut Buffers::default(), None).map_err(|e| {
        match e {
            IntegrateError::Solver { solver, step, reason } if reason.contains("indefinite") => {
                IntegrateError::Solver {
                    solver,
                    step,
                    reason: "linear static analysis: the tangent stiffness at the starting state is not \
                             positive definite on the free DOFs, so the structure is a mechanism there (a flat \
                             membrane without bending has no out-of-plane stiffness; a body not held moves \
                             rigidly): pin those DOFs (a plane problem pins z: components = [\"z\"]), add a \
                             bending term, or drop linear = true"
                        .into(),
                }
            }
            e => e,
        }
    })?;
    let next = State { x, v, t: state.t };
    next.check_finite(None)?;
    *state = next;
    Ok(StaticReport {
        load_steps: 1,
        load_fraction: 1.0,
        newton_iterations: o.iterations,
        residual: o.residual,
        converged: true,
        regularizations: o.regularizations,
        factorizations: o.factorizations,
        linear_iterations: o.linear_iterations,
        timings: o.timings,
        ..StaticReport::default()
    })
}
