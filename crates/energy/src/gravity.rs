//! Uniform gravity: the potential energy of lumped vertex masses in a constant field.

use nalgebra::{Matrix3, Vector3};

use crate::element::{ElementDerivatives, ElementEnergy, HandDerived};
use crate::error::EnergyError;
use crate::scalar::Scalar;

/// Gravity on lumped masses: one element per vertex, `E_v(x) = -m_v g . x_v` (J), with `m_v` in kg and the
/// acceleration `g` in m/s^2 (for example `(0, 0, -STANDARD_GRAVITY)`).
///
/// Stencil: element `v` is vertex `v`. Gradient `-m_v g` (minus the weight), Hessian zero. External: a
/// translation changes the energy, so [`ElementEnergy::is_internal`] is `false`.
#[derive(Clone, Debug, PartialEq)]
pub struct Gravity {
    masses: Vec<f64>,
    g: Vector3<f64>,
}

/// Standard gravity, m/s^2 (the conventional value, CGPM 1901).
pub const STANDARD_GRAVITY: f64 = 9.80665;

impl Gravity {
    /// Gravity `g` (m/s^2) acting on vertex masses `masses` (kg), for instance from
    /// [`crate::lumped_masses`].
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] for a non-finite `g`; [`EnergyError::InvalidRest`] naming the first
    /// vertex whose mass is negative or not finite (zero is allowed: a massless, typically pinned vertex).
    pub fn new(masses: Vec<f64>, g: Vector3<f64>) -> Result<Gravity, EnergyError> {
        if let Some(c) = g.iter().find(|c| !c.is_finite()) {
            return Err(EnergyError::InvalidParameter {
                term: "gravity",
                parameter: "g",
                value: *c,
                allowed: "finite components (m/s^2)",
            });
        }
        if let Some(v) = masses.iter().position(|m| !(m.is_finite() && *m >= 0.0)) {
            return Err(EnergyError::InvalidRest {
                term: "gravity",
                element: v,
                why: format!(
                    "vertex mass {} kg; masses must be finite and >= 0",
                    masses[v]
                ),
            });
        }
        Ok(Gravity { masses, g })
    }

    /// The vertex masses, kg.
    pub fn masses(&self) -> &[f64] {
        &self.masses
    }

    /// The gravitational acceleration, m/s^2.
    pub fn g(&self) -> Vector3<f64> {
        self.g
    }
}

impl ElementEnergy<1> for Gravity {
    fn name(&self) -> &'static str {
        "gravity"
    }

    fn num_elements(&self) -> usize {
        self.masses.len()
    }

    fn element_vertices(&self, e: usize) -> [u32; 1] {
        [e as u32]
    }

    #[inline]
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 1]) -> T {
        let w = self.g * self.masses[e];
        -(x[0].x * w.x + x[0].y * w.y + x[0].z * w.z)
    }

    fn is_internal(&self) -> bool {
        false
    }
}

impl HandDerived<1> for Gravity {
    fn hand_gradient(&self, e: usize, x: &[Vector3<f64>; 1]) -> (f64, [Vector3<f64>; 1]) {
        let w = self.g * self.masses[e];
        (-w.dot(&x[0]), [-w])
    }

    fn hand_hessian(&self, e: usize, x: &[Vector3<f64>; 1]) -> ElementDerivatives<1> {
        let (value, gradient) = self.hand_gradient(e, x);
        ElementDerivatives {
            value,
            gradient,
            hessian: [[Matrix3::zeros()]],
        }
    }
}
