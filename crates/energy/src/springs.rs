//! Linear springs between vertex pairs, as an energy term.
//!
//! This is the spring of the energy pipeline (differentiated like every other term); the mass-spring
//! baseline in drape-springs has its own code path on purpose, so that the two can check each other.

use drape_mesh::TriMesh;
use nalgebra::{Matrix3, Vector3};

use crate::element::{ElementDerivatives, ElementEnergy, HandDerived};
use crate::error::EnergyError;
use crate::scalar::{Scalar, constant, re};

/// One spring: between `vertices = [i, j]`, of rest length `L` (m) and stiffness `k` (N/m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spring {
    pub vertices: [u32; 2],
    pub rest_length: f64,
    pub stiffness: f64,
}

/// Springs with energy `E_s = 1/2 k (l - L)^2` (J), `l = |x_i - x_j|`.
///
/// Stencil: element `s` is spring `s`, local order `[x_i, x_j]`. With `d = x_i - x_j`, `u = d / l`:
///
/// * gradient `dE/dx_i = k (l - L) u = -dE/dx_j` (minus the force on `x_i`: a stretched spring pulls
///   `x_i` towards `x_j`);
/// * Hessian `d^2E/dx_i^2 = K = k [u u^T + (1 - L/l)(I - u u^T)]`, blocks `[[K, -K], [-K, K]]`. The
///   transverse part `k (1 - L/l)` is negative for a compressed spring (`l < L`): the Hessian is then
///   indefinite, as it should be (a compressed spring buckles sideways).
///
/// At `l = 0` the direction `u` is undefined and `E` has a cone point: the kernel returns the finite value
/// `1/2 k L^2` as a constant, so the gradient and Hessian it yields there are zero (the hand-derived ones
/// too). Any configuration with `l > 0` is differentiated exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct SpringEnergy {
    springs: Vec<Spring>,
}

impl SpringEnergy {
    /// Springs on a mesh of `num_vertices` vertices.
    ///
    /// # Errors
    /// [`EnergyError::InvalidRest`] naming the first spring with a vertex out of range, two equal vertices,
    /// a rest length that is not finite and `> 0`, or a stiffness that is not finite and `>= 0`.
    pub fn new(num_vertices: usize, springs: Vec<Spring>) -> Result<SpringEnergy, EnergyError> {
        for (s, sp) in springs.iter().enumerate() {
            let bad = |why: String| {
                Err(EnergyError::InvalidRest {
                    term: "springs",
                    element: s,
                    why,
                })
            };
            let [i, j] = sp.vertices;
            if i as usize >= num_vertices || j as usize >= num_vertices {
                return bad(format!(
                    "vertices [{i}, {j}] but the mesh has {num_vertices} vertices (ids 0..{num_vertices})"
                ));
            }
            if i == j {
                return bad(format!(
                    "both ends are vertex {i}; a spring joins two different vertices"
                ));
            }
            if !(sp.rest_length.is_finite() && sp.rest_length > 0.0) {
                return bad(format!(
                    "rest length {} m; it must be finite and > 0",
                    sp.rest_length
                ));
            }
            if !(sp.stiffness.is_finite() && sp.stiffness >= 0.0) {
                return bad(format!(
                    "stiffness {} N/m; it must be finite and >= 0",
                    sp.stiffness
                ));
            }
        }
        Ok(SpringEnergy { springs })
    }

    /// One spring of stiffness `k` (N/m) per mesh edge, rest length from the rest positions, in the edge
    /// order of [`TriMesh::edges`] (local order `[a, b]` with `a < b`).
    ///
    /// # Errors
    /// [`EnergyError::InvalidParameter`] unless `k` is finite and `>= 0`.
    pub fn from_edges(mesh: &TriMesh, k: f64) -> Result<SpringEnergy, EnergyError> {
        if !(k.is_finite() && k >= 0.0) {
            return Err(EnergyError::InvalidParameter {
                term: "springs",
                parameter: "stiffness",
                value: k,
                allowed: "a finite stiffness >= 0 (N/m)",
            });
        }
        let x = mesh.positions();
        let springs = mesh
            .edges()
            .vertices()
            .iter()
            .map(|&[a, b]| Spring {
                vertices: [a, b],
                rest_length: (x[a as usize] - x[b as usize]).norm(),
                stiffness: k,
            })
            .collect();
        SpringEnergy::new(mesh.num_vertices(), springs)
    }

    /// The springs.
    pub fn springs(&self) -> &[Spring] {
        &self.springs
    }
}

impl ElementEnergy<2> for SpringEnergy {
    fn name(&self) -> &'static str {
        "springs"
    }

    fn num_elements(&self) -> usize {
        self.springs.len()
    }

    fn element_vertices(&self, e: usize) -> [u32; 2] {
        self.springs[e].vertices
    }

    #[inline]
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 2]) -> T {
        let s = &self.springs[e];
        let d = x[0] - x[1];
        let l2 = d.dot(&d);
        let r = if re(l2) > 0.0 {
            l2.sqrt() - s.rest_length
        } else {
            constant(-s.rest_length)
        };
        r * r * (0.5 * s.stiffness)
    }
}

impl HandDerived<2> for SpringEnergy {
    fn hand_gradient(&self, e: usize, x: &[Vector3<f64>; 2]) -> (f64, [Vector3<f64>; 2]) {
        let s = &self.springs[e];
        let d = x[0] - x[1];
        let l = d.norm();
        let value = 0.5 * s.stiffness * (l - s.rest_length).powi(2);
        if l == 0.0 {
            return (value, [Vector3::zeros(); 2]);
        }
        let g = d * (s.stiffness * (l - s.rest_length) / l);
        (value, [g, -g])
    }

    fn hand_hessian(&self, e: usize, x: &[Vector3<f64>; 2]) -> ElementDerivatives<2> {
        let (value, gradient) = self.hand_gradient(e, x);
        let s = &self.springs[e];
        let d = x[0] - x[1];
        let l = d.norm();
        if l == 0.0 {
            return ElementDerivatives {
                value,
                gradient,
                hessian: [[Matrix3::zeros(); 2]; 2],
            };
        }
        let u = d / l;
        let uut = u * u.transpose();
        let k = (uut + (Matrix3::identity() - uut) * (1.0 - s.rest_length / l)) * s.stiffness;
        ElementDerivatives {
            value,
            gradient,
            hessian: [[k, -k], [-k, k]],
        }
    }
}
