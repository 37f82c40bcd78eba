//! The mass-spring baseline as a [`Stepper`]: drape-springs' own model and symplectic Euler step, none
//! of the energy pipeline.

use drape_springs::{MassSpring, State, SymplecticEuler};
use nalgebra::Vector3;

use crate::driver::{StepStats, Stepper};

/// A mass-spring cloth advanced by [`SymplecticEuler`].
pub struct SpringsStepper {
    system: MassSpring,
    euler: SymplecticEuler,
    state: State,
}

impl SpringsStepper {
    /// `system` from `state`, stepped by `euler`.
    pub fn new(system: MassSpring, euler: SymplecticEuler, state: State) -> SpringsStepper {
        SpringsStepper {
            system,
            euler,
            state,
        }
    }
}

impl Stepper for SpringsStepper {
    fn positions(&self) -> &[Vector3<f64>] {
        &self.state.x
    }

    fn velocities(&self) -> &[Vector3<f64>] {
        &self.state.v
    }

    fn time(&self) -> f64 {
        self.state.t
    }

    fn step(&mut self) -> Result<StepStats, String> {
        self.euler
            .step(&self.system, &mut self.state)
            .map_err(|e| e.to_string())?;
        Ok(StepStats {
            converged: true,
            ..StepStats::default()
        })
    }

    fn energies(&mut self) -> Result<(f64, Vec<(String, f64)>), String> {
        let e = self
            .system
            .energies(&self.state)
            .map_err(|e| e.to_string())?;
        Ok((
            e.kinetic,
            vec![("springs".into(), e.spring), ("gravity".into(), e.gravity)],
        ))
    }

    fn forces(&mut self) -> Result<Vec<Vector3<f64>>, String> {
        self.system.forces(&self.state).map_err(|e| e.to_string())
    }

    /// The mass-spring baseline has no contact (a scene with obstacles is refused with `--baseline`).
    fn contact_forces(&mut self) -> Result<Vec<Vector3<f64>>, String> {
        Ok(vec![Vector3::zeros(); self.state.x.len()])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use drape_mesh::Grid;
    use drape_springs::{FamilyParams, Masses, SpringParams, Springs, SymplecticEulerParams};

    /// A free-falling cloth (no pins) keeps its shape and falls by g t^2 / 2 up to the scheme's O(h)
    /// error, so the stepper really advances the baseline's state with its time.
    #[test]
    fn free_fall_through_the_stepper_matches_the_scheme() {
        let mesh = Grid::new([2, 2], [1.0, 1.0]).build().unwrap();
        let springs =
            Springs::from_mesh(&mesh, &SpringParams::uniform(FamilyParams::new(10.0, 0.0)))
                .unwrap();
        let system = MassSpring::new(springs, Masses::uniform(mesh.num_vertices(), 0.1).unwrap())
            .unwrap()
            .with_gravity(Vector3::new(0.0, -9.81, 0.0))
            .unwrap();
        let h = 1e-3;
        let euler = SymplecticEuler::new(SymplecticEulerParams { h }).unwrap();
        let mut s = SpringsStepper::new(system, euler, State::at_rest(&mesh));
        let n = 100;
        for _ in 0..n {
            s.step().unwrap();
        }
        let t = s.time();
        assert!((t - n as f64 * h).abs() <= 1e-12);
        // Symplectic Euler: x_n = -g h^2 n (n + 1) / 2 exactly for a uniform fall.
        let expected = -9.81 * h * h * (n * (n + 1)) as f64 / 2.0;
        for (p, p0) in s.positions().iter().zip(mesh.positions()) {
            assert!(((p.y - p0.y) - expected).abs() <= 1e-12 * expected.abs().max(1.0));
        }
        let (kinetic, terms) = s.energies().unwrap();
        assert!(kinetic > 0.0);
        assert_eq!(terms.len(), 2);
    }
}
