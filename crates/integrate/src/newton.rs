//! Newton's method with a backtracking (Armijo) line search on an incremental potential, pinned DOFs
//! eliminated, with regularise-and-retry on a non-positive pivot.
//!
//! Every implicit scheme here minimises an objective of the same shape over the free positions:
//!
//! ```text
//! Phi(x) = sum_i c_i / 2 |x_i - y_i|^2 + E(x) - f_ext . x
//! ```
//!
//! with per-vertex weights `c_i >= 0` (kg/s^2) and targets `y_i` (m) that carry inertia and drag
//! (backward Euler: `c_i = m_i / h^2 + a / h`), `E` the elastic potential and `f_ext` a constant external
//! force (gravity and the fields, evaluated at the start of the step). Its gradient is
//! `c (x - y) + grad E - f_ext` and its Hessian `diag(c) + Hess E`.

use std::time::Instant;

use drape_forces::{EvalError, Projection};
use nalgebra::Vector3;

use crate::error::IntegrateError;
use crate::linear::SolverKind;
use crate::model::{Model, eval_error};
use crate::ordering::Ordering;
use crate::report::Timings;
use crate::solve::{SolveBuffers, SolveParams, forcing_term};

/// The parameters of Newton's method.
///
/// **Stopping.** With `g` the gradient of `Phi` on the free DOFs and
/// `F = |f_ext| + |grad E| + |c (x - y)|` (norms over the free DOFs: the scale of the forces in
/// balance, so `|g| <= F` always), the iteration stops when either
///
/// * `|g| <= gradient_tolerance F` (force balance, relative), or
/// * the full Newton step `dx` is small: `rms(dx) <= step_tolerance * (V h + rms(x - x_0))`, where `rms`
///   is the root mean square of the per-vertex displacement, `x_0` the initial guess and `V h` the
///   distance the cloth moves in a step at the velocity scale `V = rms(v_n) + |g| h + 1e-6 L / h` (m/s;
///   `L` the diagonal of the cloth's bounding box, a floor so that a cloth at rest converges too). In
///   words: the step's RMS displacement divided by `h` is below `step_tolerance` times the velocity
///   scale. A static solve has no `h` and uses `1e-12 L + rms(x - x_0)`.
///
/// Both are scale-free: the same tolerances serve a handkerchief and a sail, in any units. A predicted
/// decrease `-g . dx` below the round-off of `Phi` also ends the iteration as converged (stagnation at
/// the answer): at once if the line search finds no decrease, and after the step if it accepts it while
/// `F` itself is round-off (`F <= 64 eps (|x|_max + L) |diag H|`). The latter is what ends a static solve
/// that starts at its load-free equilibrium, where `|g|` and `F` are both round-off. That round-off is estimated as
/// `eps (8 (|E| + |quad| + F max(rms moved, 1)) + l^2 sum_j |H_jj|)` (`l^2` the area per vertex): the
/// last term is the size of the elastic energy's terms, which near rest is far above their cancelled sum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonParams {
    /// Iteration limit per step (per load step in a static solve). Reaching it is not an error; the
    /// report says `converged: false`.
    pub max_iterations: usize,
    /// Relative step tolerance (see above).
    pub step_tolerance: f64,
    /// Relative force-balance tolerance (see above).
    pub gradient_tolerance: f64,
    /// Per-element PSD projection of the elastic Hessian.
    pub projection: Projection,
    /// Armijo's sufficient-decrease constant `c_1` in `Phi(x + t dx) <= Phi(x) + c_1 t g . dx`.
    pub armijo: f64,
    /// Line-search halvings before giving up on an iteration.
    pub max_backtracks: usize,
    /// The linear solver.
    pub solver: SolverKind,
    /// The Cholesky factor's fill-reducing ordering (read by the Cholesky solver only).
    pub ordering: Ordering,
    /// Regularised retries per factorisation before the step fails.
    pub max_regularizations: usize,
    /// The first relative diagonal shift `mu` tried after a non-positive pivot (`mu |A_jj|` is added to
    /// every diagonal entry; `mu` grows tenfold per retry).
    pub regularization_start: f64,
}

impl Default for NewtonParams {
    fn default() -> Self {
        NewtonParams {
            max_iterations: 50,
            step_tolerance: 1e-6,
            gradient_tolerance: 1e-8,
            projection: Projection::None,
            armijo: 1e-4,
            max_backtracks: 40,
            solver: SolverKind::Cholesky,
            ordering: Ordering::Auto,
            max_regularizations: 20,
            regularization_start: 1e-6,
        }
    }
}

impl NewtonParams {
    pub(crate) fn validate(&self) -> Result<(), IntegrateError> {
        let bad = |parameter, value: f64, allowed| {
            Err(IntegrateError::InvalidParameter {
                parameter,
                value,
                allowed,
            })
        };
        if self.max_iterations == 0 {
            return bad("newton max_iterations", 0.0, ">= 1");
        }
        if !(self.step_tolerance >= 0.0 && self.step_tolerance.is_finite()) {
            return bad(
                "newton step_tolerance",
                self.step_tolerance,
                "finite and >= 0",
            );
        }
        if !(self.gradient_tolerance >= 0.0 && self.gradient_tolerance < 1.0) {
            return bad(
                "newton gradient_tolerance",
                self.gradient_tolerance,
                "0 <= tolerance < 1",
            );
        }
        if !(self.armijo > 0.0 && self.armijo < 0.5) {
            return bad("newton armijo", self.armijo, "0 < c1 < 0.5");
        }
        if !(self.regularization_start > 0.0 && self.regularization_start.is_finite()) {
            return bad(
                "newton regularization_start",
                self.regularization_start,
                "finite and > 0",
            );
        }
        self.solver.validate()?;
        Ok(())
    }
}

/// One minimisation problem: `Phi(x) = sum c_i/2 |x_i - y_i|^2 + E(x) - f_ext . x`.
pub(crate) struct Problem<'a> {
    pub c: &'a [f64],
    pub y: &'a [Vector3<f64>],
    pub f_ext: &'a [f64],
    /// The absolute part of the step threshold (m): `V h` for a time step, `1e-12 L` for statics.
    pub step_scale: f64,
    /// Take the full Newton step without a line search or step criterion (a linear analysis: one
    /// solve with the tangent at the start; [`crate::StaticParams::linear`]). The iteration after it
    /// only evaluates the residual, which `max_iterations = 1` makes the last.
    pub linear: bool,
    /// When the iteration stops on its step criterion or at round-off, evaluate the residual at the
    /// returned state (one gradient evaluation) instead of reporting the one before the last step: a
    /// static solve, whose report is read for it. A time step skips that cost and reports the residual
    /// before its last Newton step.
    pub final_residual: bool,
    /// Set the state-dependent terms' automatic stiffness at the first iterate (the first solve of a
    /// step or increment; a re-lagged solve keeps the stiffness it has).
    pub init_stiffness: bool,
}

/// What a minimisation did.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Outcome {
    pub iterations: usize,
    pub backtracks: usize,
    pub residual: f64,
    pub converged: bool,
    pub regularizations: usize,
    pub projected: usize,
    pub linear_iterations: usize,
    pub factorizations: usize,
    /// Line searches whose start a state-dependent term's step bound cut below the full step, and the
    /// smallest such bound (1 when none did).
    pub bounded: usize,
    pub smallest_bound: f64,
    pub timings: Timings,
}

impl Outcome {
    pub(crate) fn new() -> Outcome {
        Outcome {
            smallest_bound: 1.0,
            ..Outcome::default()
        }
    }

    /// Adds the work of another solve of the same step (an increment of an obstacle's motion, a
    /// re-lagged friction solve), whose residual and convergence become the step's: the last solve of a
    /// step decides them.
    pub(crate) fn absorb(&mut self, o: Outcome) {
        self.iterations += o.iterations;
        self.backtracks += o.backtracks;
        self.residual = o.residual;
        self.converged = o.converged;
        self.regularizations += o.regularizations;
        self.projected += o.projected;
        self.linear_iterations += o.linear_iterations;
        self.factorizations += o.factorizations;
        self.bounded += o.bounded;
        self.smallest_bound = self.smallest_bound.min(o.smallest_bound);
        self.timings += o.timings;
    }
}

/// Work buffers kept by an integrator between steps.
#[derive(Default)]
pub(crate) struct Buffers {
    g: Vec<f64>,
    rhs: Vec<f64>,
    d: Vec<f64>,
    solve: SolveBuffers,
    trial: Vec<Vector3<f64>>,
    /// State-dependent terms only: the full-length motion gradient and the step as one vector per node.
    motion: Vec<f64>,
    step: Vec<Vector3<f64>>,
}

/// The part of `Phi` that is not the elastic energy, over the free DOFs.
fn quadratic_part(model: &Model, x: &[Vector3<f64>], p: &Problem) -> f64 {
    let mut q = 0.0;
    for &d in model.pins().free_dofs() {
        let (i, k) = (d as usize / 3, d as usize % 3);
        q += 0.5 * p.c[i] * (x[i][k] - p.y[i][k]).powi(2);
        q -= p.f_ext[d as usize] * x[i][k];
    }
    q
}

/// The weight of each free DOF in Newton's norms: 1 for a vertex coordinate (m, N); for a director
/// angle (rad, J/rad) the length `l`, so that `w dphi` is a displacement (the director tip over an element)
/// and `g / w` a force. `l^2` is the area per vertex.
fn dof_weights(model: &Model, l: f64, out: &mut Vec<f64>) {
    let n = model.num_vertices();
    out.clear();
    out.extend(
        model
            .pins()
            .free_dofs()
            .iter()
            .map(|&d| if (d as usize) < 3 * n { 1.0 } else { l }),
    );
}

/// Minimises `Phi` from `x` (pinned vertices already at their prescribed positions), in place.
pub(crate) fn minimise(
    model: &mut Model,
    x: &mut Vec<Vector3<f64>>,
    problem: &Problem,
    params: &NewtonParams,
    buffers: &mut Buffers,
    step: Option<usize>,
) -> Result<Outcome, IntegrateError> {
    params.validate()?;
    let mut out = Outcome::new();
    let x_start = x.clone();
    // a term whose elements depend on the state (contact): step bounds, motion, stiffness
    let state_dependent = model.potential().has_state_dependent();
    let num_free = model.pins().free_dofs().len();
    if num_free == 0 {
        out.converged = true;
        return Ok(out);
    }
    let mut mu_hint = params.regularization_start;
    // the last iteration's |g| and forcing term, for Eisenstat-Walker
    let mut previous: Option<(f64, f64)> = None;
    let nv = model.num_vertices();
    let length = bounding_diagonal(&x_start[..nv]);
    let area_per_vertex = length.powi(2) / nv as f64;
    let mut weights = Vec::new();
    dof_weights(model, area_per_vertex.sqrt(), &mut weights);
    for iteration in 0..=params.max_iterations {
        // --- assembly
        let t0 = Instant::now();
        if state_dependent && iteration == 0 && problem.init_stiffness {
            init_stiffness(model, x, problem).map_err(|e| eval_error(e, step))?;
        }
        let (system, potential, pins, _) = model.system_and_potential();
        let free = pins.free_dofs();
        // the share of a state-dependent term's scripted motion still to make: no convergence before
        // it is made
        let motion = if state_dependent {
            potential.motion_remaining()
        } else {
            0.0
        };
        // While a term's geometry still moves, the direction carries its first-order effect on the
        // gradient (a Dirichlet increment of the homotopy parameter): H dx = -(g + dg/ds (1 - s)).
        if motion > 0.0 {
            buffers.motion.clear();
            buffers.motion.resize(3 * x.len(), 0.0);
            potential
                .add_motion_gradient(x, &mut buffers.motion)
                .map_err(|e| eval_error(e, step))?;
        }
        let eval = potential
            .gradient_hessian(x, params.projection)
            .map_err(|e| eval_error(e, step))?;
        let energy = eval.energy;
        out.projected += eval.projected;
        // Two sizes read off the Hessian's diagonal (the last entry of each upper-triangular column):
        // * the size of the elastic energy's terms, not of their sum: l^2 sum_j |H_jj| with l^2 = L^2 / n
        //   (the area per vertex of a sheet). Near rest an energy such as neo-Hookean's
        //   `tr C - 2 - 2 ln J` cancels to ~0 while its round-off stays ~eps mu h A per element; the
        //   line search's allowance must see that size, or it cannot tell noise from an increase;
        // * the round-off of the elastic forces themselves: eps (|x|_max + L) |diag H|. A force scale F
        //   of that size means there is nothing in balance but round-off (a static solve at its
        //   load-free equilibrium), where |g| / F is of order 1 whatever Newton does.
        let (stiffness_energy, force_roundoff) = {
            let h = eval.hessian;
            let col_ptr = h.pattern().col_ptr();
            let values = h.values();
            let (sum, squares) = (0..col_ptr.len() - 1)
                .filter(|&j| col_ptr[j + 1] > col_ptr[j])
                .map(|j| values[col_ptr[j + 1] as usize - 1])
                .fold((0.0, 0.0), |(a, q), v: f64| (a + v.abs(), q + v * v));
            let reach = x.iter().map(|p| p.amax()).fold(0.0, f64::max) + length;
            (sum * area_per_vertex, f64::EPSILON * reach * squares.sqrt())
        };
        let dim = system.dim();
        buffers.g.resize(dim, 0.0);
        buffers.d.resize(dim, 0.0);
        let (force_scale, g_norm) = balance(
            pins,
            eval.gradient,
            x,
            problem,
            &weights,
            nv,
            &mut buffers.g,
            &mut buffers.d,
        );
        if !g_norm.is_finite() {
            let k = buffers.g.iter().position(|v| !v.is_finite()).unwrap_or(0);
            return Err(IntegrateError::NonFinite {
                step,
                vertex: free[k] as usize / 3,
                term: "Newton gradient".into(),
            });
        }
        out.residual = if force_scale > 0.0 {
            g_norm / force_scale
        } else {
            0.0
        };
        if motion == 0.0 && g_norm <= params.gradient_tolerance * force_scale {
            out.converged = true;
            out.timings.assembly += t0.elapsed();
            break;
        }
        if iteration == params.max_iterations {
            out.timings.assembly += t0.elapsed();
            break;
        }
        system.fill(eval.hessian.values(), &buffers.d, 0.0, &[]);
        out.timings.assembly += t0.elapsed();

        // --- factorise (with regularise-and-retry) and solve, or reuse a held factor
        let solver =
            crate::solve::resolve(params.solver, system, params.ordering, &mut out.timings)?;
        let forcing = match solver {
            // a linear analysis's one solve is its answer, not a Newton iterate
            SolverKind::ReusedCholesky { .. } | SolverKind::Pcg { .. } if problem.linear => 1e-10,
            SolverKind::ReusedCholesky { forcing_max, .. }
            | SolverKind::Pcg { forcing_max, .. } => {
                let floor = 0.5 * params.gradient_tolerance * force_scale / g_norm;
                let eta = forcing_term(forcing_max, previous, g_norm, floor);
                previous = Some((g_norm, eta));
                eta
            }
            _ => 0.0,
        };
        let Buffers {
            g, rhs, d, solve, ..
        } = buffers;
        rhs.clear();
        rhs.extend(g.iter().map(|v| -v));
        if motion > 0.0 {
            for (r, &dof) in rhs.iter_mut().zip(free) {
                *r -= buffers.motion[dof as usize];
            }
        }
        let solved = crate::solve::solve(
            system,
            rhs,
            &SolveParams {
                solver,
                ordering: params.ordering,
                max_regularizations: params.max_regularizations,
                mu_start: mu_hint,
                forcing,
                caller: "newton",
                step,
                iteration,
            },
            solve,
            &mut out.timings,
            &mut |system, shift, scale| system.fill(eval.hessian.values(), d, shift, scale),
        )?;
        out.regularizations += solved.regularizations;
        out.linear_iterations += solved.linear_iterations;
        out.factorizations += solved.factorizations;
        if solved.regularizations > 0 {
            mu_hint = (solved.shift / 10.0).max(params.regularization_start);
        }
        out.iterations += 1;
        if problem.linear {
            let dx = &buffers.rhs;
            for (k, &d) in model.pins().free_dofs().iter().enumerate() {
                x[d as usize / 3][d as usize % 3] += dx[k];
            }
            continue;
        }

        // --- step criterion on the full Newton step
        let t0 = Instant::now();
        let dx = &buffers.rhs;
        // per-DOF mean squares times 3: the same per-vertex RMS as before when every vertex is free
        let rms_dx = (3.0
            * dx.iter()
                .zip(&weights)
                .map(|(v, w)| (v * w).powi(2))
                .sum::<f64>()
            / num_free as f64)
            .sqrt();
        let rms_moved = (3.0
            * model
                .pins()
                .free_dofs()
                .iter()
                .zip(&weights)
                .map(|(&d, w)| {
                    let (i, c) = (d as usize / 3, d as usize % 3);
                    ((x[i][c] - x_start[i][c]) * w).powi(2)
                })
                .sum::<f64>()
            / num_free as f64)
            .sqrt();
        let small_step = rms_dx <= params.step_tolerance * (problem.step_scale + rms_moved);
        let slope: f64 = buffers.g.iter().zip(dx).map(|(a, b)| a * b).sum();

        // --- the step bound of the state-dependent terms (continuous collision detection): the line
        // search starts at the largest admissible fraction of the step, never past it
        let free = model.pins().free_dofs().to_vec();
        let mut alpha = 1.0;
        if state_dependent {
            let n = x.len();
            buffers.step.clear();
            buffers.step.resize(n, Vector3::zeros());
            for (k, &d) in free.iter().enumerate() {
                buffers.step[d as usize / 3][d as usize % 3] = dx[k];
            }
            let bound = model
                .potential()
                .max_step(x, &buffers.step, true)
                .map_err(|e| eval_error(e, step))?;
            if bound < 1.0 {
                out.bounded += 1;
                out.smallest_bound = out.smallest_bound.min(bound);
                alpha = bound;
            }
        }

        // --- line search (Armijo, halving). While a term's geometry still moves, Phi itself changes
        // along the path, so the first admissible trial with a finite value is taken (the lift of a
        // Dirichlet increment); Armijo's test applies once the geometry has arrived.
        let quad0 = quadratic_part(model, x, problem);
        let phi0 = energy + quad0;
        let roundoff = f64::EPSILON
            * (8.0 * (energy.abs() + quad0.abs() + force_scale * rms_moved.max(1.0))
                + stiffness_energy);
        buffers.trial.clear();
        buffers.trial.extend_from_slice(x);
        let mut accepted = false;
        let mut last_error: Option<EvalError> = None;
        for _ in 0..=params.max_backtracks {
            for (k, &d) in free.iter().enumerate() {
                let (i, c) = (d as usize / 3, d as usize % 3);
                buffers.trial[i][c] = x[i][c] + dx[k] * alpha;
            }
            if state_dependent {
                model.potential_mut().set_trial(alpha);
            }
            match model.potential().value(&buffers.trial) {
                Ok(e) => {
                    let phi = e + quadratic_part(model, &buffers.trial, problem);
                    if phi.is_finite()
                        && (motion > 0.0 || phi <= phi0 + params.armijo * alpha * slope + roundoff)
                    {
                        accepted = true;
                        break;
                    }
                }
                Err(e @ (EvalError::NonFinite { .. } | EvalError::Inadmissible { .. })) => {
                    last_error = Some(e)
                }
                Err(e) => return Err(IntegrateError::Eval(e)),
            }
            alpha *= 0.5;
            out.backtracks += 1;
        }
        if state_dependent {
            if accepted {
                model
                    .potential_mut()
                    .accept(alpha, &buffers.trial)
                    .map_err(|e| eval_error(e, step))?;
            } else {
                model.potential_mut().set_trial(0.0);
            }
        }
        out.timings.assembly += t0.elapsed();
        if !accepted && motion == 0.0 && last_error.is_none() && -slope <= roundoff {
            // the predicted decrease is below the round-off of Phi: Newton has stagnated at the answer
            out.converged = true;
            break;
        }
        if !accepted {
            if let Some(e) = last_error {
                return Err(eval_error(e, step));
            }
            return Err(IntegrateError::Solver {
                solver: "newton",
                step,
                reason: format!(
                    "the line search found no decrease of the incremental potential in {} halvings (relative \
                     residual {:e}): the Newton direction is not a descent direction; use projection = clamp \
                     or a smaller time step",
                    params.max_backtracks, out.residual
                ),
            });
        }
        std::mem::swap(x, &mut buffers.trial);
        let at_roundoff = -slope <= roundoff && force_scale <= 64.0 * force_roundoff;
        if motion == 0.0 && ((small_step && alpha == 1.0) || at_roundoff) {
            // A small full step; or, when the forces in balance are themselves round-off (a static solve
            // that starts at its load-free equilibrium), a step whose predicted decrease was below the
            // round-off of Phi. There |g| / F is round-off over round-off, and a round-off gradient moves
            // the sheet by more than the static step scale 1e-12 L, so neither criterion above can end
            // the solve. (Under any real load, however small, F is far above that round-off.)
            out.converged = true;
            if problem.final_residual {
                // the residual at the returned state (one gradient evaluation)
                let t0 = Instant::now();
                let (_, potential, pins, _) = model.system_and_potential();
                let (_, gradient) = potential.gradient(x).map_err(|e| eval_error(e, step))?;
                let (force_scale, g_norm) = balance(
                    pins,
                    gradient,
                    x,
                    problem,
                    &weights,
                    nv,
                    &mut buffers.g,
                    &mut buffers.d,
                );
                out.residual = if force_scale > 0.0 {
                    g_norm / force_scale
                } else {
                    0.0
                };
                out.timings.assembly += t0.elapsed();
            }
            // otherwise the residual after the step is not evaluated; the one before it is reported
            break;
        }
    }
    Ok(out)
}

/// Sets the state-dependent terms' automatic stiffness at the solve's first iterate `x`, against the
/// gradient of the rest of `Phi`: inertia `c (x - y)` and the external load `-f_ext` here, the
/// potential's other terms added by the potential.
fn init_stiffness(
    model: &mut Model,
    x: &[Vector3<f64>],
    problem: &Problem,
) -> Result<(), EvalError> {
    let mut extra = vec![0.0; 3 * x.len()];
    for (i, (xi, yi)) in x.iter().zip(problem.y).enumerate() {
        for k in 0..3 {
            extra[3 * i + k] = problem.c[i] * (xi[k] - yi[k]) - problem.f_ext[3 * i + k];
        }
    }
    let free = model.pins().free_dofs().to_vec();
    model.potential_mut().init_stiffness(x, &extra, &free)
}

/// The free-DOF gradient of `Phi` into `g` (and the inertial weights `c` into `d`), and the force balance
/// Newton's criterion reads: `(F, |g|)`, `F` the scale of the forces in balance (see [`NewtonParams`]),
/// both in the DOF weights' norm.
#[allow(clippy::too_many_arguments)]
fn balance(
    pins: &crate::pins::Pins,
    gradient: &[f64],
    x: &[Vector3<f64>],
    problem: &Problem,
    weights: &[f64],
    nv: usize,
    g: &mut [f64],
    d: &mut [f64],
) -> (f64, f64) {
    let free = pins.free_dofs();
    let (mut n_ext, mut n_int, mut n_in) = (0.0, 0.0, 0.0);
    for (k, &dof) in free.iter().enumerate() {
        let (j, i, c) = (dof as usize, dof as usize / 3, dof as usize % 3);
        let w = weights[k];
        let (gi, fe, ii) = (
            gradient[j],
            problem.f_ext[j],
            (x[i][c] - problem.y[i][c]) * problem.c[i],
        );
        g[k] = ii + gi - fe;
        d[k] = problem.c[i];
        n_ext += (fe / w).powi(2);
        n_int += (gi / w).powi(2);
        n_in += (ii / w).powi(2);
    }
    // the elastic forces of the pinned DOFs are the reactions: part of the forces in balance
    for pin in pins.pins() {
        let i = pin.vertex as usize;
        if i >= nv {
            continue; // a director's unused slots carry no force; a clamped director's reaction is a moment
        }
        for c in (0..3).filter(|&c| pin.holds(c)) {
            n_int += gradient[3 * i + c] * gradient[3 * i + c];
        }
    }
    // floor: the inertial force that moves each vertex by the absolute step scale (zero in statics)
    let floor = problem.step_scale
        * free
            .iter()
            .map(|&dof| problem.c[dof as usize / 3].powi(2))
            .sum::<f64>()
            .sqrt();
    let force_scale = n_ext.sqrt() + n_int.sqrt() + n_in.sqrt() + floor;
    let g_norm = g
        .iter()
        .zip(weights)
        .map(|(v, w)| (v / w).powi(2))
        .sum::<f64>()
        .sqrt();
    (force_scale, g_norm)
}

/// The root mean square of the vertex velocities over the free vertex DOFs (m/s; per vertex, so 3x the
/// mean square per DOF).
pub(crate) fn rms_velocity(model: &Model, v: &[Vector3<f64>]) -> f64 {
    let n = model.num_vertices();
    let (mut sum, mut count) = (0.0, 0usize);
    for &d in model
        .pins()
        .free_dofs()
        .iter()
        .filter(|&&d| (d as usize) < 3 * n)
    {
        sum += v[d as usize / 3][d as usize % 3].powi(2);
        count += 1;
    }
    if count == 0 {
        return 0.0;
    }
    (3.0 * sum / count as f64).sqrt()
}

/// The diagonal of the bounding box of `x` (m): the length scale drape's scale-free tolerances and
/// energy bounds use. `0` for no points.
pub fn bounding_diagonal(x: &[Vector3<f64>]) -> f64 {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in x {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    if x.is_empty() { 0.0 } else { (hi - lo).norm() }
}
