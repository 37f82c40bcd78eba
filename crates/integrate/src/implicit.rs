//! The implicit schemes: [`BackwardEuler`], [`Bdf2`] (Newton on an incremental potential) and
//! [`BaraffWitkin`] (one linear solve per step).

use std::time::Instant;

use drape_forces::{Projection, StepStart};
use nalgebra::Vector3;

use crate::error::IntegrateError;
use crate::linear::SolverKind;
use crate::model::{Model, eval_error};
use crate::newton::{
    Buffers, NewtonParams, Outcome, Problem, bounding_diagonal, minimise, rms_velocity,
};
use crate::ordering::Ordering;
use crate::report::{Integrator, StepReport, Timings};
use crate::solve::{SolveBuffers, SolveParams};
use crate::state::State;

/// Backward (implicit) Euler as the minimisation of the incremental potential
///
/// ```text
/// x_{n+1} = argmin_x  1/(2h^2) |x - x_pred|_M^2 + a/(2h) |x - x_n|^2 + E(x) - f_ext . x,
/// x_pred = x_n + h v_n,     v_{n+1} = (x_{n+1} - x_n) / h,
/// ```
///
/// whose stationarity condition is `M (v_{n+1} - v_n) / h = -grad E(x_{n+1}) - a v_{n+1} + f_ext`: elastic
/// forces and drag implicit, gravity and fields (`f_ext = M g + f_fields(x_n, v_n, t_n)`) explicit. Solved
/// by Newton with an Armijo line search ([`NewtonParams`]), from the initial guess `x_pred`. First order,
/// unconditionally stable, and dissipative: it damps high frequencies (and, at large `h`, everything),
/// so a cloth hanging under it comes to rest at the static equilibrium. See Martin et al., "Example-based
/// elastic materials" (2011) and Gast et al., "Optimization integrator for large time steps" (2015)
/// for the variational form.
#[derive(Default)]
pub struct BackwardEuler {
    /// Newton's parameters.
    pub params: NewtonParams,
    buffers: Buffers,
}

impl BackwardEuler {
    /// Backward Euler with these parameters.
    pub fn new(params: NewtonParams) -> BackwardEuler {
        BackwardEuler {
            params,
            buffers: Buffers::default(),
        }
    }
}

/// Second-order backward differentiation (BDF2), as the minimisation of
///
/// ```text
/// Phi(x) = 9/(8h^2) |x - x_pred|_M^2 + 3a/(4h) |x - z|^2 + E(x) - f_ext . x,
/// z = (4 x_n - x_{n-1}) / 3,   w = (4 v_n - v_{n-1}) / 3,   x_pred = z + 2h/3 w,
/// v_{n+1} = (3 x_{n+1} - 4 x_n + x_{n-1}) / (2h),
/// ```
///
/// whose stationarity condition is BDF2's `M (3 v_{n+1} - 4 v_n + v_{n-1}) / (2h) = f(x_{n+1}, v_{n+1})`.
/// Second order, A-stable, much less numerical damping than backward Euler. It needs the previous step:
/// the first step (and any step whose `dt` differs from the previous one, or whose state is not the one
/// the integrator left) is a backward-Euler step.
///
/// Its [`Integrator::history`] (for checkpoints) is empty before the first step, else
/// `[t, dt, n, x_{n-1} (3n), v_{n-1} (3n), x_n (3n)]`: the time and step of the state it left, the
/// vertex count, the previous positions and velocities and the positions it left, flattened `x, y, z`
/// per vertex.
#[derive(Default)]
pub struct Bdf2 {
    /// Newton's parameters.
    pub params: NewtonParams,
    buffers: Buffers,
    history: Option<History>,
}

struct History {
    x: Vec<Vector3<f64>>,
    v: Vec<Vector3<f64>>,
    /// The time and step of the state the integrator left.
    t: f64,
    dt: f64,
    x_now: Vec<Vector3<f64>>,
}

impl Bdf2 {
    /// BDF2 with these parameters.
    pub fn new(params: NewtonParams) -> Bdf2 {
        Bdf2 {
            params,
            buffers: Buffers::default(),
            history: None,
        }
    }
}

/// The parameters of [`BaraffWitkin`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearParams {
    /// Per-element PSD projection of the elastic Hessian. Default [`Projection::Clamp`]: with one linear
    /// solve and no line search, an indefinite matrix (a compressed spring or membrane element has
    /// negative transverse stiffness) gives a step with no descent guarantee, and the step blows up; the
    /// stability study measured it (docs/stability.md: springs, k = 1e5 N/m, dt = 1e-2 s, energy x 1.9e3 in
    /// 3 steps with `None`, stable in every cell with `Clamp`). Choi and Ko ("Stable but responsive cloth",
    /// SIGGRAPH 2002) describe the same buckling instability of this scheme.
    pub projection: Projection,
    /// The linear solver.
    pub solver: SolverKind,
    /// The Cholesky factor's fill-reducing ordering.
    pub ordering: Ordering,
    /// Regularised retries before the step fails.
    pub max_regularizations: usize,
    /// The first relative diagonal shift after a non-positive pivot.
    pub regularization_start: f64,
}

impl Default for LinearParams {
    fn default() -> Self {
        LinearParams {
            projection: Projection::Clamp,
            solver: SolverKind::Cholesky,
            ordering: Ordering::Auto,
            max_regularizations: 20,
            regularization_start: 1e-6,
        }
    }
}

/// Baraff and Witkin's linearised backward Euler ("Large steps in cloth simulation", SIGGRAPH 1998):
/// one linear solve per step,
///
/// ```text
/// (M - h df/dv - h^2 df/dx) dv = h (f_n + h df/dx v_n),   v_{n+1} = v_n + dv,  x_{n+1} = x_n + h v_{n+1},
/// ```
///
/// with `f = -grad E + f_ext - a v`, `df/dx = -Hess E` at `x_n` and `df/dv = -a I`. It is one Newton
/// iteration of backward Euler linearised at `x_n` (not at `x_pred`) with no line search, so its cost is
/// one assembly and one factorisation per step; it is stable for large steps as long as the
/// linearisation holds and the matrix is positive definite (hence the per-element projection by default,
/// [`LinearParams::projection`]), and has no convergence test (`converged` is always `true`). Pinned DOFs are
/// eliminated: their `dv` is prescribed and moved to the right-hand side.
#[derive(Default)]
pub struct BaraffWitkin {
    /// The linear solve's parameters.
    pub params: LinearParams,
    rhs: Vec<f64>,
    solve: SolveBuffers,
    d: Vec<f64>,
}

impl BaraffWitkin {
    /// Baraff-Witkin with these parameters.
    pub fn new(params: LinearParams) -> BaraffWitkin {
        BaraffWitkin {
            params,
            ..BaraffWitkin::default()
        }
    }
}

/// The Newton weights of an incremental potential `alpha |x - x_pred|_M^2 / 2 + beta a |x - z|^2 / 2`
/// combined per vertex: `c_i = alpha m_i + beta a`, `y_i = (alpha m_i x_pred + beta a z) / c_i`.
fn weights(
    model: &Model,
    alpha: f64,
    beta: f64,
    x_pred: &[Vector3<f64>],
    z: &[Vector3<f64>],
) -> (Vec<f64>, Vec<Vector3<f64>>) {
    let mut c = Vec::with_capacity(x_pred.len());
    let mut y = Vec::with_capacity(x_pred.len());
    for i in 0..x_pred.len() {
        let (ci, di) = (alpha * model.node_mass(i), beta * model.node_drag(i));
        c.push(ci + di);
        // a director node has no inertia: its target is irrelevant (c = 0)
        y.push(if ci + di > 0.0 {
            (x_pred[i] * ci + z[i] * di) / (ci + di)
        } else {
            x_pred[i]
        });
    }
    (c, y)
}

fn report(t: f64, o: &Outcome, model: &Model) -> StepReport {
    StepReport {
        t,
        bounded_steps: o.bounded,
        smallest_bound: (o.bounded > 0).then_some(o.smallest_bound),
        active_set: model.potential().active_stats(),
        newton_iterations: o.iterations,
        line_search_backtracks: o.backtracks,
        residual: o.residual,
        converged: o.converged,
        regularizations: o.regularizations,
        projected: o.projected,
        linear_iterations: o.linear_iterations,
        factorizations: o.factorizations,
        timings: o.timings,
    }
}

/// The velocity scale `V h` of the step criterion (see [`NewtonParams`]).
fn step_scale(model: &Model, state: &State, h: f64) -> f64 {
    let v = rms_velocity(model, &state.v)
        + model.gravity().norm() * h
        + 1e-6 * bounding_diagonal(&state.x[..model.num_vertices()]) / h;
    v * h
}

/// The scheme-specific parts of one implicit step: Newton minimises
/// `Phi(x) = inertia/2 |x - x_pred|_M^2 + damping a/2 |x - z|^2 + E(x) - f_ext . x`,
/// then `velocity(x_new, x_old)` gives the new velocities.
/// New velocities from the new and the old positions.
type VelocityUpdate<'a> = &'a dyn Fn(&[Vector3<f64>], &[Vector3<f64>]) -> Vec<Vector3<f64>>;

struct ImplicitScheme<'a> {
    x_pred: Vec<Vector3<f64>>,
    z: &'a [Vector3<f64>],
    inertia: f64,
    damping: f64,
    velocity: VelocityUpdate<'a>,
    /// The end velocity as state-dependent terms see it: `v = (x - z) / tau`, with `z` as weights on
    /// earlier times ([`StepStart`]).
    tau: f64,
    z_times: &'a [(f64, f64)],
}

/// One implicit step (backward Euler or BDF2): external forces at the start of the step, pins applied at
/// the end time, Newton on the scheme's incremental potential, velocities, finiteness check.
fn implicit_step(
    model: &mut Model,
    state: &mut State,
    h: f64,
    params: &NewtonParams,
    buffers: &mut Buffers,
    step: usize,
    scheme: ImplicitScheme<'_>,
) -> Result<StepReport, IntegrateError> {
    let t0 = Instant::now();
    let n = model.num_nodes();
    let mut f_ext = vec![0.0; 3 * n];
    model.external_force(&state.x, &state.v, state.t, 1.0, &mut f_ext);
    model.check_external(&f_ext, Some(step))?;
    let (c, y) = weights(
        model,
        scheme.inertia,
        scheme.damping,
        &scheme.x_pred,
        scheme.z,
    );
    let t = state.t + h;
    let mut x = scheme.x_pred;
    model.pins().apply_positions(&mut x, t);
    let state_dependent = model.potential().has_state_dependent();
    if state_dependent {
        let start = StepStart {
            x: &state.x,
            t: state.t,
            h: Some(h),
            z: scheme.z,
            z_times: scheme.z_times,
            tau: scheme.tau,
            inertia: scheme.inertia,
        };
        model
            .potential_mut()
            .begin_step(&start)
            .map_err(|e| eval_error(e, Some(step)))?;
        admissible_guess(model, &state.x, &mut x, Some(step))?;
    }
    let mut problem = Problem {
        c: &c,
        y: &y,
        f_ext: &f_ext,
        step_scale: step_scale(model, state, h),
        linear: false,
        final_residual: false,
        init_stiffness: true,
    };
    let setup = t0.elapsed();
    let mut outcome = Outcome::new();
    if state_dependent && model.potential().motion_remaining() > 0.0 {
        make_motion(
            model,
            &state.x,
            &mut x,
            &mut problem,
            params,
            buffers,
            step,
            &mut outcome,
        )?;
    }
    outcome.absorb(minimise(
        model,
        &mut x,
        &problem,
        params,
        buffers,
        Some(step),
    )?);
    outcome.timings.assembly += setup;
    if state_dependent {
        finish_state_dependent(
            model,
            &mut x,
            &mut problem,
            params,
            buffers,
            step,
            &mut outcome,
        )?;
    }
    let mut v = (scheme.velocity)(&x, &state.x);
    model.pins().apply(&mut x, &mut v, t);
    let next = State { x, v, t };
    next.check_finite(Some(step))?;
    *state = next;
    Ok(report(t, &outcome, model))
}

/// Makes the scripted motion of the state-dependent terms' geometry (moving obstacles) before the
/// step's solve, from the admissible `x_n` and initial guess `x`: in increments, each the largest share of
/// what is left (halving from all of it, doubling again after a success) for which the vertices the
/// geometry sweeps into can be carried along on an admissible path ([`Potential::carry`]), with a solve at
/// a loose tolerance after each increment but the last (the cloth settles against the obstacle where it
/// stopped, so the next increment starts from a state in contact). Increments below 1/1024 of what is
/// left are not tried: the rest of the motion is then left to Newton's homotopy.
#[allow(clippy::too_many_arguments)]
fn make_motion(
    model: &mut Model,
    x_n: &[Vector3<f64>],
    x: &mut Vec<Vector3<f64>>,
    problem: &mut Problem<'_>,
    params: &NewtonParams,
    buffers: &mut Buffers,
    step: usize,
    outcome: &mut Outcome,
) -> Result<(), IntegrateError> {
    let n = x.len();
    let free: Vec<bool> = (0..n)
        .map(|i| (0..3).all(|k| !model.pins().is_held(3 * i + k)))
        .collect();
    let loose = NewtonParams {
        gradient_tolerance: 1e-4,
        step_tolerance: 1e-3,
        ..*params
    };
    let mut from = x_n.to_vec();
    let mut share = 1.0f64;
    while share >= 1.0 / 1024.0 {
        let potential = model.potential_mut();
        potential.set_motion_target(share);
        if potential.motion_remaining() <= 0.0 {
            break; // the geometry has arrived
        }
        let mut carried = x.clone();
        let admitted = potential
            .carry(&from, &mut carried, &free)
            .map_err(|e| eval_error(e, Some(step)))?;
        if !admitted {
            share *= 0.5;
            continue;
        }
        *x = carried;
        potential.set_trial(1.0);
        potential
            .accept(1.0, x)
            .map_err(|e| eval_error(e, Some(step)))?;
        if share >= 1.0 {
            break; // the motion is made; the step's own solve follows
        }
        // the solve at the geometry's pose now: no motion left toward the current target
        potential.set_motion_target(0.0);
        outcome.absorb(minimise(model, x, problem, &loose, buffers, Some(step))?);
        problem.init_stiffness = false;
        from.clone_from(x);
        share = (2.0 * share).min(1.0);
    }
    model.potential_mut().set_motion_target(1.0);
    Ok(())
}

/// After a solve of a model with state-dependent terms: re-lagged solves while a term asks for them
/// (friction's `friction_iterations`), then the check that every term's scripted motion was made.
fn finish_state_dependent(
    model: &mut Model,
    x: &mut Vec<Vector3<f64>>,
    problem: &mut Problem<'_>,
    params: &NewtonParams,
    buffers: &mut Buffers,
    step: usize,
    outcome: &mut Outcome,
) -> Result<(), IntegrateError> {
    problem.init_stiffness = false;
    while outcome.converged
        && model
            .potential_mut()
            .relag(x)
            .map_err(|e| eval_error(e, Some(step)))?
    {
        let more = minimise(model, x, problem, params, buffers, Some(step))?;
        outcome.absorb(more);
    }
    let remaining = model.potential().motion_remaining();
    if remaining > 0.0 {
        return Err(IntegrateError::Solver {
            solver: "newton",
            step: Some(step),
            reason: format!(
                "a scripted obstacle made only {:.3} of its motion in the step's {} Newton iterations (the step bound kept cutting the line search, {} times, down to {:e} of a step): the cloth is squeezed against something it cannot pass (a pin, another obstacle) or the obstacle moves too far per step; take a smaller time step or slow the obstacle down",
                1.0 - remaining,
                outcome.iterations,
                outcome.bounded,
                outcome.smallest_bound
            ),
        });
    }
    Ok(())
}

/// Makes the step's initial guess `guess` admissible for the state-dependent terms, from the
/// admissible start `x_n`: first the pins' prescribed move alone (refused if it would drive a vertex into
/// an obstacle), then the free DOFs from there toward the predictor, as far as the step bound allows
/// (IPC's CCD-filtered initial guess). The terms' own geometry stays at the step's start: Newton makes its
/// motion.
pub(crate) fn admissible_guess(
    model: &mut Model,
    x_n: &[Vector3<f64>],
    guess: &mut [Vector3<f64>],
    step: Option<usize>,
) -> Result<(), IntegrateError> {
    let n = x_n.len();
    let held: Vec<bool> = (0..3 * n).map(|d| model.pins().is_held(d)).collect();
    let mut dx = vec![Vector3::zeros(); n];
    let mut base = x_n.to_vec();
    let mut moved = false;
    for i in 0..n {
        for k in 0..3 {
            if held[3 * i + k] && guess[i][k] != x_n[i][k] {
                dx[i][k] = guess[i][k] - x_n[i][k];
                base[i][k] = guess[i][k];
                moved = true;
            }
        }
    }
    let potential = model.potential();
    if moved {
        let t = potential
            .max_step(x_n, &dx, false)
            .map_err(|e| eval_error(e, step))?;
        if t < 1.0 {
            let names = potential.state_dependent_names().join(", ");
            return Err(IntegrateError::Inadmissible {
                step,
                reason: format!(
                    "a pin's prescribed motion drives a vertex into contact within the step ({names} admits {t:.3} of the pins' move): a pinned vertex cannot be pushed back; move the pin away from the obstacle, slow it down, or take a smaller time step"
                ),
            });
        }
    }
    for i in 0..n {
        for k in 0..3 {
            dx[i][k] = if held[3 * i + k] {
                0.0
            } else {
                guess[i][k] - x_n[i][k]
            };
        }
    }
    let t = potential
        .max_step(&base, &dx, false)
        .map_err(|e| eval_error(e, step))?;
    for i in 0..n {
        guess[i] = base[i] + dx[i] * t;
    }
    Ok(())
}

fn backward_euler_step(
    model: &mut Model,
    state: &mut State,
    h: f64,
    params: &NewtonParams,
    buffers: &mut Buffers,
    step: usize,
) -> Result<StepReport, IntegrateError> {
    let x_pred: Vec<Vector3<f64>> = state
        .x
        .iter()
        .zip(&state.v)
        .map(|(x, v)| x + v * h)
        .collect();
    let z = state.x.clone();
    let velocity = |x1: &[Vector3<f64>], x0: &[Vector3<f64>]| -> Vec<Vector3<f64>> {
        x1.iter().zip(x0).map(|(a, b)| (a - b) / h).collect()
    };
    let scheme = ImplicitScheme {
        x_pred,
        z: &z,
        inertia: 1.0 / (h * h),
        damping: 1.0 / h,
        velocity: &velocity,
        tau: h,
        z_times: &[(1.0, state.t)],
    };
    implicit_step(model, state, h, params, buffers, step, scheme)
}

impl Integrator for BackwardEuler {
    fn name(&self) -> &'static str {
        "backward-euler"
    }

    fn step(
        &mut self,
        model: &mut Model,
        state: &mut State,
        dt: f64,
    ) -> Result<StepReport, IntegrateError> {
        let step = model.begin_step(state, dt)?;
        let r = backward_euler_step(model, state, dt, &self.params, &mut self.buffers, step)?;
        model.end_step();
        Ok(r)
    }
}

impl Integrator for Bdf2 {
    fn name(&self) -> &'static str {
        "bdf2"
    }

    fn step(
        &mut self,
        model: &mut Model,
        state: &mut State,
        dt: f64,
    ) -> Result<StepReport, IntegrateError> {
        let step = model.begin_step(state, dt)?;
        let h = dt;
        let usable = self.history.as_ref().is_some_and(|hist| {
            hist.dt == dt
                && hist.t == state.t
                && hist.x_now == state.x
                && hist.x.len() == state.x.len()
        });
        let (x_prev, v_prev) = (state.x.clone(), state.v.clone());
        let r = if !usable {
            backward_euler_step(model, state, h, &self.params, &mut self.buffers, step)?
        } else {
            let hist = self.history.as_ref().expect("usable");
            let z: Vec<Vector3<f64>> = state
                .x
                .iter()
                .zip(&hist.x)
                .map(|(xn, xp)| (xn * 4.0 - xp) / 3.0)
                .collect();
            let x_pred: Vec<Vector3<f64>> = state
                .v
                .iter()
                .zip(&hist.v)
                .zip(&z)
                .map(|((vn, vp), z)| z + (vn * 4.0 - vp) / 3.0 * (2.0 * h / 3.0))
                .collect();
            let velocity = |x1: &[Vector3<f64>], x0: &[Vector3<f64>]| -> Vec<Vector3<f64>> {
                x1.iter()
                    .zip(x0)
                    .zip(&hist.x)
                    .map(|((x1, x0), xm)| (x1 * 3.0 - x0 * 4.0 + xm) / (2.0 * h))
                    .collect()
            };
            let scheme = ImplicitScheme {
                x_pred,
                z: &z,
                inertia: 9.0 / (4.0 * h * h),
                damping: 3.0 / (2.0 * h),
                velocity: &velocity,
                tau: 2.0 * h / 3.0,
                z_times: &[(4.0 / 3.0, state.t), (-1.0 / 3.0, state.t - h)],
            };
            implicit_step(
                model,
                state,
                h,
                &self.params,
                &mut self.buffers,
                step,
                scheme,
            )?
        };
        self.history = Some(History {
            x: x_prev,
            v: v_prev,
            t: state.t,
            dt,
            x_now: state.x.clone(),
        });
        model.end_step();
        Ok(r)
    }

    fn history(&self) -> Vec<f64> {
        let Some(h) = &self.history else {
            return Vec::new();
        };
        let n = h.x.len();
        let mut out = Vec::with_capacity(3 + 9 * n);
        out.extend([h.t, h.dt, n as f64]);
        for block in [&h.x, &h.v, &h.x_now] {
            out.extend(block.iter().flat_map(|p| [p.x, p.y, p.z]));
        }
        out
    }

    fn set_history(&mut self, history: &[f64]) -> Result<(), IntegrateError> {
        if history.is_empty() {
            self.history = None;
            return Ok(());
        }
        let n = history
            .get(2)
            .filter(|n| n.fract() == 0.0 && **n >= 0.0 && **n < 1e15)
            .map_or(usize::MAX, |&n| n as usize);
        let expected = n.saturating_mul(9).saturating_add(3);
        if history.len() < 3 || history.len() != expected {
            return Err(IntegrateError::SizeMismatch {
                what: "BDF2 history",
                found: history.len(),
                expected: if expected == usize::MAX { 3 } else { expected },
                fix: "give the numbers Bdf2::history returned: [t, dt, n, 9n coordinates]",
            });
        }
        let block = |k: usize| -> Vec<Vector3<f64>> {
            history[3 + 3 * n * k..3 + 3 * n * (k + 1)]
                .chunks_exact(3)
                .map(|c| Vector3::new(c[0], c[1], c[2]))
                .collect()
        };
        self.history = Some(History {
            t: history[0],
            dt: history[1],
            x: block(0),
            v: block(1),
            x_now: block(2),
        });
        Ok(())
    }
}

impl Integrator for BaraffWitkin {
    fn name(&self) -> &'static str {
        "baraff-witkin"
    }

    fn step(
        &mut self,
        model: &mut Model,
        state: &mut State,
        dt: f64,
    ) -> Result<StepReport, IntegrateError> {
        if model.potential().has_state_dependent() {
            return Err(crate::explicit::state_dependent_unsupported(
                "baraff-witkin",
            ));
        }
        let step = model.begin_step(state, dt)?;
        let h = dt;
        let p = self.params;
        let mut timings = Timings::default();
        let t0 = Instant::now();
        let n = model.num_nodes();
        let t = state.t + h;
        let mut f = vec![0.0; 3 * n];
        model.external_force(&state.x, &state.v, state.t, 1.0, &mut f);
        model.check_external(&f, Some(step))?;
        // prescribed dv of the pinned vertices (zero elsewhere)
        let mut x_pinned = state.x.clone();
        let mut v_pinned = state.v.clone();
        model.pins().apply(&mut x_pinned, &mut v_pinned, t);
        let mut dv_p = vec![0.0; 3 * n];
        for pin in model.pins().pins() {
            let i = pin.vertex as usize;
            let dvi = (x_pinned[i] - state.x[i]) / h - state.v[i];
            for k in (0..3).filter(|&k| pin.holds(k)) {
                dv_p[3 * i + k] = dvi[k];
            }
        }
        // per node: a director node has neither mass nor drag
        let (masses, drags): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|i| (model.node_mass(i), model.node_drag(i)))
            .unzip();
        let (system, potential, pins, _) = model.system_and_potential();
        let eval = potential
            .gradient_hessian(&state.x, p.projection)
            .map_err(|e| eval_error(e, Some(step)))?;
        let projected = eval.projected;
        // (M/h^2 + a/h + H) dv = (f - a v_n - grad E - h H v_n) / h - H dv_p   on the free DOFs
        let flat_v: Vec<f64> = state.v.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
        let mut hv = vec![0.0; 3 * n];
        eval.hessian.mul_vec(&flat_v, &mut hv);
        let mut hp = vec![0.0; 3 * n];
        if !pins.is_empty() {
            eval.hessian.mul_vec(&dv_p, &mut hp);
        }
        let free = pins.free_dofs();
        let dim = system.dim();
        self.rhs.resize(dim, 0.0);
        self.d.resize(dim, 0.0);
        for (k, &d) in free.iter().enumerate() {
            let (j, i) = (d as usize, d as usize / 3);
            let (m, a) = (masses[i], drags[i]);
            let force = f[j] - a * flat_v[j] - eval.gradient[j];
            self.rhs[k] = (force - h * hv[j]) / h - hp[j];
            self.d[k] = m / (h * h) + a / h;
        }
        if let Some(k) = self.rhs.iter().position(|v| !v.is_finite()) {
            return Err(IntegrateError::NonFinite {
                step: Some(step),
                vertex: free[k] as usize / 3,
                term: "Baraff-Witkin right-hand side".into(),
            });
        }
        system.fill(eval.hessian.values(), &self.d, 0.0, &[]);
        timings.assembly += t0.elapsed();
        p.solver.validate()?;
        let d = &self.d;
        let solved = crate::solve::solve(
            system,
            &mut self.rhs,
            &SolveParams {
                solver: p.solver,
                ordering: p.ordering,
                max_regularizations: p.max_regularizations,
                mu_start: p.regularization_start,
                // one solve per step: it is the scheme's answer, not a Newton iterate
                forcing: 1e-10,
                caller: "baraff-witkin",
                step: Some(step),
                iteration: 0,
            },
            &mut self.solve,
            &mut timings,
            &mut |system, shift, scale| system.fill(eval.hessian.values(), d, shift, scale),
        )?;
        let free = free.to_vec();
        let mut x = state.x.clone();
        let mut v = state.v.clone();
        for (k, &d) in free.iter().enumerate() {
            let (i, c) = (d as usize / 3, d as usize % 3);
            v[i][c] += self.rhs[k];
        }
        for (xi, vi) in x.iter_mut().zip(&v) {
            *xi += vi * h;
        }
        model.pins().apply(&mut x, &mut v, t);
        let next = State { x, v, t };
        next.check_finite(Some(step))?;
        *state = next;
        model.end_step();
        Ok(StepReport {
            t,
            newton_iterations: 1,
            converged: true,
            regularizations: solved.regularizations,
            projected,
            linear_iterations: solved.linear_iterations,
            factorizations: solved.factorizations,
            timings,
            ..StepReport::default()
        })
    }
}

impl std::fmt::Debug for BackwardEuler {
    /// The parameters (not the work buffers).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BackwardEuler")
            .field("params", &self.params)
            .finish_non_exhaustive()
    }
}

impl std::fmt::Debug for Bdf2 {
    /// The parameters (not the work buffers).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bdf2")
            .field("params", &self.params)
            .field("has_history", &self.history.is_some())
            .finish_non_exhaustive()
    }
}

impl std::fmt::Debug for BaraffWitkin {
    /// The parameters (not the work buffers).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BaraffWitkin")
            .field("params", &self.params)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bdf2_history_round_trips_and_a_wrong_one_is_refused_leaving_it_unchanged() {
        let mut bdf2 = Bdf2::default();
        assert!(
            bdf2.history().is_empty(),
            "no history before the first step"
        );
        // t, dt, n = 1, then x_{n-1}, v_{n-1}, x_n
        let h = [
            0.3,
            1.0 / 30.0,
            1.0,
            0.1,
            -0.2,
            1e-300,
            4.0,
            5.0,
            -6.0,
            7.0,
            8.0,
            9.5,
        ];
        bdf2.set_history(&h).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&bdf2.history()), bits(&h));
        for bad in [
            &h[..11],
            &[0.3, 0.1][..],
            &[0.3, 0.1, 1.5, 0.0, 0.0, 0.0][..],
        ] {
            assert!(bdf2.set_history(bad).is_err(), "{bad:?}");
            assert_eq!(bits(&bdf2.history()), bits(&h), "unchanged after {bad:?}");
        }
        bdf2.set_history(&[]).unwrap();
        assert!(bdf2.history().is_empty());
        // A one-step scheme keeps nothing and accepts only nothing.
        let mut be = BackwardEuler::default();
        assert!(be.history().is_empty());
        assert!(be.set_history(&[]).is_ok());
        assert!(be.set_history(&h).is_err());
    }
}
