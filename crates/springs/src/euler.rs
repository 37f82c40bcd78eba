//! [`SymplecticEuler`]: the semi-implicit (symplectic) Euler step of the classic mass-spring cloth.

use nalgebra::Vector3;

use crate::error::SpringError;
use crate::mass_spring::{MassSpring, State};

/// Parameters of [`SymplecticEuler`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SymplecticEulerParams {
    /// Time step `h` (s), finite and > 0. Stability needs `h` below
    /// [`MassSpring::stable_step`].
    pub h: f64,
}

impl Default for SymplecticEulerParams {
    /// `h = 1 ms`.
    fn default() -> Self {
        SymplecticEulerParams { h: 1e-3 }
    }
}

/// Semi-implicit Euler (kick, then drift):
///
/// `v_{n+1} = v_n + h M^-1 f(x_n, v_n, t_n)`,  `x_{n+1} = x_n + h v_{n+1}`,  `t_{n+1} = t_n + h`,
///
/// with pinned vertices held (`v = 0`, `x` unchanged). Without damping, drag and wind it is symplectic:
/// the energy does not drift but oscillates about a conserved modified energy, which for this scheme
/// is `E + (h/2) f(x_n) . v_n + O(h^2)` (exact for a linear spring: `m (v^2 + omega^2 x^2 - h omega^2 x v) / 2`).
/// Its frequency error is second order: a harmonic oscillator turns at `(2/h) asin(h omega / 2)`
/// (Hairer, Lubich & Wanner 2006, ch. I and IX).
///
/// Explicit, one force evaluation per step, sequential (results do not depend on the thread count).
#[derive(Clone, Debug)]
pub struct SymplecticEuler {
    params: SymplecticEulerParams,
    forces: Vec<Vector3<f64>>,
}

impl SymplecticEuler {
    /// An integrator with these parameters.
    ///
    /// # Errors
    /// [`SpringError::InvalidStep`] unless `params.h` is finite and > 0.
    pub fn new(params: SymplecticEulerParams) -> Result<SymplecticEuler, SpringError> {
        if !(params.h.is_finite() && params.h > 0.0) {
            return Err(SpringError::InvalidStep { h: params.h });
        }
        Ok(SymplecticEuler {
            params,
            forces: Vec::new(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &SymplecticEulerParams {
        &self.params
    }

    /// Advances `state` by one step `h`.
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if the state does not have one entry per vertex (state unchanged);
    /// [`SpringError::NonFiniteState`] if a position or velocity became NaN or infinite (the state is
    /// left as computed, for inspection).
    pub fn step(&mut self, system: &MassSpring, state: &mut State) -> Result<(), SpringError> {
        system.check_state(&state.x, &state.v)?;
        let h = self.params.h;
        self.forces.clear();
        self.forces.resize(system.num_vertices(), Vector3::zeros());
        system.add_forces(&state.x, &state.v, state.t, &mut self.forces)?;
        let m = system.masses().as_slice();
        let mut bad = None;
        let moving = state.x.iter_mut().zip(state.v.iter_mut());
        for (i, ((x, v), f)) in moving.zip(&self.forces).enumerate() {
            if system.is_pinned(i) {
                *v = Vector3::zeros();
                continue;
            }
            *v += f * (h / m[i]);
            *x += *v * h;
            if bad.is_none() && !x.iter().chain(v.iter()).all(|c| c.is_finite()) {
                bad = Some(i);
            }
        }
        state.t += h;
        match bad {
            Some(vertex) => Err(SpringError::NonFiniteState {
                vertex,
                time: state.t,
            }),
            None => Ok(()),
        }
    }

    /// Advances `state` by `steps` steps, stopping at the first error.
    ///
    /// # Errors
    /// As [`SymplecticEuler::step`].
    pub fn run(
        &mut self,
        system: &MassSpring,
        state: &mut State,
        steps: usize,
    ) -> Result<(), SpringError> {
        (0..steps).try_for_each(|_| self.step(system, state))
    }
}
