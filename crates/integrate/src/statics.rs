//! Static equilibrium: Newton with load stepping.

use drape_forces::Projection;
use nalgebra::Vector3;

use crate::error::IntegrateError;
use crate::model::Model;
use crate::newton::{Buffers, NewtonParams, Problem, bounding_diagonal, minimise};
use crate::report::Timings;
use crate::state::State;

/// The parameters of a static solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticParams {
    /// The number of load steps `K`: the load is applied as `1/K, 2/K, .., 1` of its full value, each
    /// solve starting from the previous equilibrium.
    pub load_steps: usize,
    /// Newton's parameters for each load step. Without inertia the Hessian of a slack or compressed cloth
    /// is singular or indefinite: the default projects each element Hessian to PSD
    /// (`Projection::Clamp`), and regularise-and-retry handles the remaining singular directions (rigid
    /// motions about the pins). With `Projection::None` a buckling cloth needs large shifts and Newton
    /// degrades to slow, gradient-like steps.
    pub newton: NewtonParams,
}

impl Default for StaticParams {
    fn default() -> Self {
        StaticParams {
            load_steps: 4,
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
    /// Load steps taken.
    pub load_steps: usize,
    /// Newton iterations over all load steps.
    pub newton_iterations: usize,
    /// The final relative residual `|grad Phi| / F` ([`NewtonParams`]).
    pub residual: f64,
    /// Whether every load step met the stopping criterion.
    pub converged: bool,
    /// Regularised retries over all iterations.
    pub regularizations: usize,
    /// Line-search halvings over all iterations.
    pub line_search_backtracks: usize,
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
/// starting state, ramping `s` through `load_scale k / K`, `k = 1..K`. A negative `load_scale` reverses
/// the load (used by the linear-elasticity check, a central difference in `s`). On success `state.x`
/// holds the equilibrium and `state.v` is zero (pinned vertices keep their prescribed velocity); `state.t`
/// is unchanged.
///
/// # Errors
/// [`IntegrateError::InvalidParameter`] for `load_steps == 0` or a non-finite `load_scale`;
/// [`IntegrateError::NonFinite`] (with `step: None`) and [`IntegrateError::Solver`] as for a time step.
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
    let k_max = params.load_steps;
    let mut f = vec![0.0; 3 * n];
    for k in 1..=k_max {
        let s = load_scale * k as f64 / k_max as f64;
        for (fi, ui) in f.iter_mut().zip(&f_unit) {
            *fi = s * ui;
        }
        let problem = Problem {
            c: &c,
            y: &y,
            f_ext: &f,
            step_scale,
        };
        let o = minimise(model, &mut x, &problem, &params.newton, &mut buffers, None)?;
        report.load_steps += 1;
        report.newton_iterations += o.iterations;
        report.residual = o.residual;
        report.converged &= o.converged;
        report.regularizations += o.regularizations;
        report.line_search_backtracks += o.backtracks;
        report.timings += o.timings;
    }
    let next = State { x, v, t: state.t };
    next.check_finite(None)?;
    *state = next;
    Ok(report)
}
