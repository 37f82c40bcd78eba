//! The energy pipeline as a [`Stepper`]: a drape-integrate [`Integrator`] stepping a [`Model`].

use drape_integrate::{Integrator, Model, State};
use nalgebra::Vector3;

use crate::contact::StepContact;
use crate::driver::{StepStats, Stepper};

/// A model, its integrator, the state and the time step.
pub struct EnergyStepper<'a> {
    model: &'a mut Model,
    integrator: Option<Box<dyn Integrator>>,
    state: State,
    dt: f64,
    /// Whether the state is a step's (or a static solve's) end, at which the contact terms hold the
    /// stiffness and lagged friction that state was solved with; not so at a run's initial state.
    solved: bool,
}

impl<'a> EnergyStepper<'a> {
    /// Steps `model` from `state` with `integrator` and time step `dt` (s). Without an integrator
    /// (a static solve's result, `state`) the stepper only observes the state, and [`Stepper::step`]
    /// fails.
    pub fn new(
        model: &'a mut Model,
        integrator: Option<Box<dyn Integrator>>,
        state: State,
        dt: f64,
    ) -> EnergyStepper<'a> {
        let solved = integrator.is_none();
        EnergyStepper {
            model,
            integrator,
            state,
            dt,
            solved,
        }
    }
}

impl Stepper for EnergyStepper<'_> {
    fn positions(&self) -> &[Vector3<f64>] {
        &self.state.x[..self.model.num_vertices()]
    }

    fn velocities(&self) -> &[Vector3<f64>] {
        &self.state.v[..self.model.num_vertices()]
    }

    fn state_positions(&self) -> &[Vector3<f64>] {
        &self.state.x
    }

    fn state_velocities(&self) -> &[Vector3<f64>] {
        &self.state.v
    }

    fn time(&self) -> f64 {
        self.state.t
    }

    fn factor_info(&self) -> Option<drape_integrate::FactorInfo> {
        self.model.factor_info()
    }

    fn drop_factor(&mut self) {
        self.model.drop_factor();
    }

    fn step(&mut self) -> Result<StepStats, String> {
        let Some(integrator) = self.integrator.as_mut() else {
            return Err("a static solve's state cannot be stepped".into());
        };
        let r = integrator
            .step(self.model, &mut self.state, self.dt)
            .map_err(|e| e.to_string())?;
        self.solved = true;
        Ok(StepStats {
            newton_iterations: r.newton_iterations as u64,
            line_search_backtracks: r.line_search_backtracks as u64,
            residual: r.residual,
            converged: r.converged,
            factorizations: r.factorizations as u64,
            cg_iterations: r.linear_iterations as u64,
            assembly: r.timings.assembly,
            factorization: r.timings.factorization,
            solve: r.timings.solve,
            contact: StepContact {
                bounded_steps: r.bounded_steps as u64,
                smallest_bound: r.smallest_bound,
                active_set: r.active_set,
            },
        })
    }

    fn energies(&mut self) -> Result<(f64, Vec<(String, f64)>), String> {
        let e = self
            .model
            .energies(&self.state)
            .map_err(|e| e.to_string())?;
        let mut terms: Vec<(String, f64)> = e
            .terms
            .iter()
            .map(|t| (t.name.to_string(), t.energy))
            .collect();
        if self.model.gravity() != Vector3::zeros() {
            terms.push(("gravity".into(), e.gravity));
        }
        Ok((e.kinetic, terms))
    }

    fn forces(&mut self) -> Result<Vec<Vector3<f64>>, String> {
        model_forces(self.model, &self.state)
    }

    fn has_contact(&self) -> bool {
        self.model.potential().has_state_dependent()
    }

    fn contact_forces(&mut self) -> Result<Vec<Vector3<f64>>, String> {
        let n = self.model.num_vertices();
        if !self.solved {
            return Ok(vec![Vector3::zeros(); n]);
        }
        contact_forces(self.model, &self.state)
    }

    fn history(&self) -> Vec<f64> {
        self.integrator
            .as_ref()
            .map_or_else(Vec::new, |i| i.history())
    }

    fn term_state(&self) -> Vec<f64> {
        self.model.potential().persistent_state()
    }
}

/// The total force on every vertex (N): `-grad E(x) + m g - a v + fields(x, v, t)`.
pub fn model_forces(model: &mut Model, state: &State) -> Result<Vec<Vector3<f64>>, String> {
    let n = model.num_vertices();
    let mut f = vec![0.0; 3 * n];
    for field in model.fields() {
        field.add_force(&state.x[..n], &state.v[..n], state.t, &mut f);
    }
    let (g, a) = (model.gravity(), model.drag());
    let masses = model.masses().to_vec();
    let (_, gradient) = model
        .potential_mut()
        .gradient(&state.x)
        .map_err(|e| e.to_string())?;
    Ok((0..n)
        .map(|i| {
            Vector3::new(f[3 * i], f[3 * i + 1], f[3 * i + 2])
                - Vector3::new(gradient[3 * i], gradient[3 * i + 1], gradient[3 * i + 2])
                + g * masses[i]
                - state.v[i] * a
        })
        .collect())
}

/// The contact force on every vertex (N): minus the gradient of the potential's contact terms, those
/// whose elements depend on the state (the barrier) or that are dissipative (lagged friction), at
/// `state` with the terms as the last step left them (the obstacles at their pose at the step's end, its
/// stiffness, friction lagged at its start).
pub fn contact_forces(model: &Model, state: &State) -> Result<Vec<Vector3<f64>>, String> {
    let n = model.num_vertices();
    let mut g = vec![0.0; 3 * model.num_nodes()];
    for term in model.potential().terms() {
        if term.state_dependent().is_some() || term.is_dissipative() {
            term.add_gradient(&state.x, &mut g)
                .map_err(|e| e.to_string())?;
        }
    }
    // `0 - g`, not `-g`: where no contact acts the force is +0, not -0
    Ok((0..n)
        .map(|i| Vector3::zeros() - Vector3::new(g[3 * i], g[3 * i + 1], g[3 * i + 2]))
        .collect())
}
