//! The explicit schemes: [`ForwardEuler`] and [`SymplecticEuler`], with the energy-growth detector.

use std::time::Instant;

use crate::error::IntegrateError;
use crate::model::{Model, Monitor, eval_error};
use crate::newton::bounding_diagonal;
use crate::report::{Integrator, StepReport, Timings};
use crate::stability::critical_time_step;
use crate::state::State;

/// The energy growth, in units of the run's energy scale, at which an explicit run is declared
/// unstable.
///
/// The monitored energy is `K + E + G_rel`, kinetic plus elastic plus gravity's potential relative to the
/// run's first state `-sum m g . (x - x_0)`: conserved by an exact integration of an undamped model
/// without fields, and decreasing with drag. The scale is `max(K_0 + E_0, sum m |g| L, 1e-300)` with `L`
/// the cloth's size (the energy released by a fall of one cloth size). A stable explicit run stays within a
/// few percent of it; an unstable one grows geometrically (by `(1 + h^2 omega^2)` or more per step in its
/// fastest mode) and crosses `GROWTH_LIMIT` times the scale within tens of steps, long before it
/// overflows.
pub const GROWTH_LIMIT: f64 = 1.0e3;

/// Forward (explicit) Euler: `x_{n+1} = x_n + h v_n`, `v_{n+1} = v_n + h M^{-1} f(x_n, v_n, t_n)`.
///
/// Kept to show how a stiff cloth explodes: applied to an undamped oscillator of frequency `omega` it
/// multiplies the amplitude by `sqrt(1 + h^2 omega^2) > 1` every step, so **it is unstable at every time
/// step without damping**; with drag `a` per vertex it is stable for `h < a / (m omega^2)` (and `h < 2 m / a`)
/// in every mode. Its energy growth is caught by the detector ([`GROWTH_LIMIT`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForwardEuler;

/// Symplectic (semi-implicit) Euler: `v_{n+1} = v_n + h M^{-1} f(x_n, v_n, t_n)`,
/// `x_{n+1} = x_n + h v_{n+1}`.
///
/// Symplectic: on an undamped model its energy error stays bounded (it exactly conserves a modified
/// energy `O(h)` away), with no drift. Stable for `h < 2 / omega_max`, `omega_max^2` the largest
/// eigenvalue of `M^{-1} K` ([`critical_time_step`]). The same scheme as drape-springs' own
/// `SymplecticEuler`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SymplecticEuler;

impl Integrator for ForwardEuler {
    fn name(&self) -> &'static str {
        "forward-euler"
    }

    fn step(
        &mut self,
        model: &mut Model,
        state: &mut State,
        dt: f64,
    ) -> Result<StepReport, IntegrateError> {
        explicit_step(model, state, dt, false)
    }
}

impl Integrator for SymplecticEuler {
    fn name(&self) -> &'static str {
        "symplectic-euler"
    }

    fn step(
        &mut self,
        model: &mut Model,
        state: &mut State,
        dt: f64,
    ) -> Result<StepReport, IntegrateError> {
        explicit_step(model, state, dt, true)
    }
}

fn explicit_step(
    model: &mut Model,
    state: &mut State,
    dt: f64,
    symplectic: bool,
) -> Result<StepReport, IntegrateError> {
    if model.has_directors() {
        return Err(directors_unsupported());
    }
    if model.potential().has_state_dependent() {
        return Err(state_dependent_unsupported(if symplectic {
            "symplectic-euler"
        } else {
            "forward-euler"
        }));
    }
    let step = model.begin_step(state, dt)?;
    let t0 = Instant::now();
    let n = model.num_vertices();
    let mut f = vec![0.0; 3 * n];
    model.external_force(&state.x, &state.v, state.t, 1.0, &mut f);
    model.check_external(&f, Some(step))?;
    let (elastic, gradient) = model
        .potential_mut()
        .gradient(&state.x)
        .map_err(|e| eval_error(e, Some(step)))?;
    for (fi, gi) in f.iter_mut().zip(gradient) {
        *fi -= gi;
    }
    monitor(model, state, elastic, step, dt)?;
    let a = model.drag();
    let h = dt;
    let mut x = state.x.clone();
    let mut v = state.v.clone();
    for &d in model.pins().free_dofs() {
        let (i, c) = (d as usize / 3, d as usize % 3);
        let force = f[d as usize] - state.v[i][c] * a;
        let accel = force / model.masses()[i];
        if symplectic {
            v[i][c] = state.v[i][c] + accel * h;
            x[i][c] = state.x[i][c] + v[i][c] * h;
        } else {
            x[i][c] = state.x[i][c] + state.v[i][c] * h;
            v[i][c] = state.v[i][c] + accel * h;
        }
    }
    let t = state.t + h;
    model.pins().apply(&mut x, &mut v, t);
    let next = State { x, v, t };
    next.check_finite(Some(step))?;
    *state = next;
    model.end_step();
    Ok(StepReport {
        t,
        converged: true,
        timings: Timings {
            assembly: t0.elapsed(),
            ..Timings::default()
        },
        ..StepReport::default()
    })
}

/// The error an explicit integrator (or the explicit critical time step) gives for a model with director
/// unknowns.
pub(crate) fn directors_unsupported() -> IntegrateError {
    IntegrateError::Unsupported {
        what: "an explicit integrator (forward-euler, symplectic-euler) on a model with director unknowns \
               (midedge-bending)",
        fix: "directors carry no mass, so an explicit step has no acceleration for them; use backward-euler, \
              bdf2 or baraff-witkin, which solve for the directors in the same Newton system as the positions",
    }
}

/// The error an integrator without a line search (the explicit schemes, Baraff-Witkin) gives for a model
/// with a state-dependent term (contact).
pub(crate) fn state_dependent_unsupported(integrator: &'static str) -> IntegrateError {
    IntegrateError::Unsupported {
        what: match integrator {
            "forward-euler" => {
                "forward-euler with contact (an [[obstacle]] or another state-dependent term)"
            }
            "symplectic-euler" => {
                "symplectic-euler with contact (an [[obstacle]] or another state-dependent term)"
            }
            _ => "baraff-witkin with contact (an [[obstacle]] or another state-dependent term)",
        },
        fix: "contact is a barrier energy kept finite by a line search that stops every iterate short of the obstacles, and this integrator takes its step without one, so nothing would keep the cloth out; use backward-euler or bdf2 (or a static solve), whose Newton iterations take contact",
    }
}

/// Checks the energy of the state at the start of an explicit step against the run's reference.
fn monitor(
    model: &mut Model,
    state: &State,
    elastic: f64,
    step: usize,
    dt: f64,
) -> Result<(), IntegrateError> {
    let kinetic = model.kinetic_energy(&state.v);
    if model.monitor.is_none() {
        let size = bounding_diagonal(&state.x);
        let fall: f64 = model.masses().iter().sum::<f64>() * model.gravity().norm() * size;
        let e0 = kinetic + elastic;
        model.monitor = Some(Monitor {
            x0: state.x.clone(),
            energy0: e0,
            scale: e0.abs().max(fall).max(1e-300),
            critical_dt: None,
        });
        return Ok(());
    }
    let m = model.monitor.as_ref().expect("set above");
    let g = model.gravity();
    let gravity_rel: f64 = -state
        .x
        .iter()
        .zip(&m.x0)
        .zip(model.masses())
        .map(|((x, x0), mass)| mass * g.dot(&(x - x0)))
        .sum::<f64>();
    let energy = kinetic + elastic + gravity_rel;
    if energy - m.energy0 > GROWTH_LIMIT * m.scale || !energy.is_finite() {
        let (energy0, x0, cached) = (m.energy0, m.x0.clone(), m.critical_dt);
        let critical_dt = match cached {
            Some(c) => c,
            None => critical_time_step(model, &x0)?,
        };
        if let Some(m) = model.monitor.as_mut() {
            m.critical_dt = Some(critical_dt);
        }
        return Err(IntegrateError::Unstable {
            step,
            dt,
            critical_dt,
            initial_energy: energy0,
            energy,
        });
    }
    Ok(())
}
