//! [`MassSpring`]: springs, point masses, gravity, air drag, an optional wind and pinned vertices; its
//! total force, force Jacobians, energy diagnostics and stable-step estimate. [`State`] is what moves.

use drape_mesh::TriMesh;
use nalgebra::{Matrix3, Vector3};

use crate::error::SpringError;
use crate::jacobian::BlockTriplets;
use crate::masses::Masses;
use crate::springs::Springs;
use crate::wind::Wind;

/// Positions `x` (m), velocities `v` (m/s) and time `t` (s) of a mass-spring cloth.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub x: Vec<Vector3<f64>>,
    pub v: Vec<Vector3<f64>>,
    pub t: f64,
}

impl State {
    /// The mesh's rest positions, at rest (`v = 0`), at `t = 0`.
    pub fn at_rest(mesh: &TriMesh) -> State {
        State::new(mesh.positions().to_vec())
    }

    /// Positions `x` at rest (`v = 0`), at `t = 0`.
    pub fn new(x: Vec<Vector3<f64>>) -> State {
        let v = vec![Vector3::zeros(); x.len()];
        State { x, v, t: 0.0 }
    }
}

/// The energy diagnostics of a state (J). Damping, drag and wind are not potentials: with them the
/// total is not conserved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Energies {
    /// `sum m_i |v_i|^2 / 2`.
    pub kinetic: f64,
    /// `sum_springs k (l - L)^2 / 2`.
    pub spring: f64,
    /// `-sum m_i g . x_i` (zero at the origin).
    pub gravity: f64,
}

impl Energies {
    /// `kinetic + spring + gravity`.
    pub fn total(&self) -> f64 {
        self.kinetic + self.spring + self.gravity
    }
}

/// The Jacobians of the total force, as block triplets over all vertices (pins included: pins are a
/// constraint of the step, not of the force function).
#[derive(Clone, Debug, PartialEq)]
pub struct Jacobians {
    /// `df/dx` (N/m): springs (elastic and damping parts). Gravity and drag do not depend on `x`; the
    /// wind's dependence is not included.
    pub dfdx: BlockTriplets,
    /// `df/dv` (N s/m): spring damping and air drag `-a I` on each vertex.
    pub dfdv: BlockTriplets,
}

/// A mass-spring cloth: the classic model of Provot (1995), in the form of the reference tutorial:
///
/// `m_i a_i = sum_springs (f_hooke + f_damp) + m_i g - a v_i + f_wind(x_i, t)`
///
/// with the spring forces of [`Spring`](crate::Spring), gravity `g` (m/s^2), air drag `a` (N s/m) and an
/// optional [`Wind`]. Pinned vertices are held by the integrator (velocity zero, position kept); the
/// force functions here still report the force on them.
pub struct MassSpring {
    springs: Springs,
    masses: Masses,
    gravity: Vector3<f64>,
    drag: f64,
    wind: Option<Box<dyn Wind>>,
    pinned: Vec<bool>,
}

impl std::fmt::Debug for MassSpring {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MassSpring")
            .field("springs", &self.springs.len())
            .field("vertices", &self.masses.len())
            .field("gravity", &self.gravity)
            .field("drag", &self.drag)
            .field("wind", &self.wind.is_some())
            .field("pins", &self.pins().len())
            .finish()
    }
}

impl MassSpring {
    /// Springs and masses, with no gravity, no drag, no wind and no pins.
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if the masses are not one per spring vertex.
    pub fn new(springs: Springs, masses: Masses) -> Result<MassSpring, SpringError> {
        if masses.len() != springs.num_vertices() {
            return Err(SpringError::VertexCount {
                what: "the mass table",
                len: masses.len(),
                vertices: springs.num_vertices(),
            });
        }
        let n = masses.len();
        Ok(MassSpring {
            springs,
            masses,
            gravity: Vector3::zeros(),
            drag: 0.0,
            wind: None,
            pinned: vec![false; n],
        })
    }

    /// The same model with gravitational acceleration `g` (m/s^2).
    ///
    /// # Errors
    /// [`SpringError::InvalidGravity`] unless every component is finite.
    pub fn with_gravity(self, g: Vector3<f64>) -> Result<MassSpring, SpringError> {
        if !g.iter().all(|c| c.is_finite()) {
            return Err(SpringError::InvalidGravity {
                value: [g.x, g.y, g.z],
            });
        }
        Ok(MassSpring { gravity: g, ..self })
    }

    /// The same model with air drag `-a v_i` on every vertex (`a` in N s/m).
    ///
    /// # Errors
    /// [`SpringError::InvalidDrag`] unless `a` is finite and >= 0.
    pub fn with_drag(self, a: f64) -> Result<MassSpring, SpringError> {
        if !(a.is_finite() && a >= 0.0) {
            return Err(SpringError::InvalidDrag { value: a });
        }
        Ok(MassSpring { drag: a, ..self })
    }

    /// The same model with a wind field (replacing any earlier one).
    pub fn with_wind(self, wind: impl Wind + 'static) -> MassSpring {
        MassSpring {
            wind: Some(Box::new(wind)),
            ..self
        }
    }

    /// The same model with the vertices `pins` held fixed (added to any earlier pins; repeats are fine).
    ///
    /// # Errors
    /// [`SpringError::PinOutOfRange`] for the first pin that is not a vertex.
    pub fn with_pins(mut self, pins: &[u32]) -> Result<MassSpring, SpringError> {
        let n = self.pinned.len();
        for (pin, &vertex) in pins.iter().enumerate() {
            if vertex as usize >= n {
                return Err(SpringError::PinOutOfRange {
                    pin,
                    vertex,
                    vertices: n,
                });
            }
            self.pinned[vertex as usize] = true;
        }
        Ok(self)
    }

    /// The springs.
    pub fn springs(&self) -> &Springs {
        &self.springs
    }

    /// The vertex masses.
    pub fn masses(&self) -> &Masses {
        &self.masses
    }

    /// Gravitational acceleration (m/s^2).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Air drag coefficient `a` (N s/m).
    pub fn drag(&self) -> f64 {
        self.drag
    }

    /// The number of vertices.
    pub fn num_vertices(&self) -> usize {
        self.pinned.len()
    }

    /// Whether vertex `v` is pinned (`false` for a vertex that does not exist).
    pub fn is_pinned(&self, v: usize) -> bool {
        self.pinned.get(v).copied().unwrap_or(false)
    }

    /// The pinned vertices, ascending.
    pub fn pins(&self) -> Vec<u32> {
        (0..self.pinned.len() as u32)
            .filter(|&v| self.pinned[v as usize])
            .collect()
    }

    pub(crate) fn check_state(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
    ) -> Result<(), SpringError> {
        let n = self.num_vertices();
        for (what, len) in [("the positions", x.len()), ("the velocities", v.len())] {
            if len != n {
                return Err(SpringError::VertexCount {
                    what,
                    len,
                    vertices: n,
                });
            }
        }
        Ok(())
    }

    /// Adds the total force (N) at positions `x`, velocities `v` and time `t` to `out`: springs, gravity
    /// `m_i g`, drag `-a v_i` and wind `f_wind(x_i, t)`, on every vertex (pinned ones included).
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if a slice does not have one entry per vertex.
    pub fn add_forces(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        t: f64,
        out: &mut [Vector3<f64>],
    ) -> Result<(), SpringError> {
        self.springs.add_forces(x, v, out)?;
        for (i, f) in out.iter_mut().enumerate() {
            *f += self.gravity * self.masses.as_slice()[i] - v[i] * self.drag;
            if let Some(wind) = &self.wind {
                *f += wind.force(x[i], t);
            }
        }
        Ok(())
    }

    /// The total force (N) in `state`, one vector per vertex.
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if the state does not have one entry per vertex.
    pub fn forces(&self, state: &State) -> Result<Vec<Vector3<f64>>, SpringError> {
        let mut out = vec![Vector3::zeros(); self.num_vertices()];
        self.add_forces(&state.x, &state.v, state.t, &mut out)?;
        Ok(out)
    }

    /// `df/dx` and `df/dv` of the total force at `x`, `v` (see [`Jacobians`]).
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if a slice does not have one entry per vertex.
    pub fn jacobians(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
    ) -> Result<Jacobians, SpringError> {
        let n = self.num_vertices();
        let blocks = 4 * self.springs.len();
        let mut dfdx = BlockTriplets::with_capacity(n, blocks);
        let mut dfdv = BlockTriplets::with_capacity(n, blocks + n);
        self.springs.add_jacobians(x, v, &mut dfdx, &mut dfdv)?;
        if self.drag > 0.0 {
            for i in 0..n as u32 {
                dfdv.push(i, i, Matrix3::identity() * -self.drag)?;
            }
        }
        Ok(Jacobians { dfdx, dfdv })
    }

    /// Kinetic, spring and gravity energy of `state` (J).
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if the state does not have one entry per vertex.
    pub fn energies(&self, state: &State) -> Result<Energies, SpringError> {
        self.check_state(&state.x, &state.v)?;
        let m = self.masses.as_slice();
        let kinetic = 0.5
            * state
                .v
                .iter()
                .zip(m)
                .map(|(v, m)| m * v.norm_squared())
                .sum::<f64>();
        let gravity = -state
            .x
            .iter()
            .zip(m)
            .map(|(x, m)| m * self.gravity.dot(x))
            .sum::<f64>();
        Ok(Energies {
            kinetic,
            spring: self.springs.potential(&state.x)?,
            gravity,
        })
    }

    /// A step size (s) below which symplectic Euler is stable for the model linearised at `x`.
    ///
    /// For a mode with angular frequency `omega` and damping rate `gamma` (`x'' = -omega^2 x - gamma x'`),
    /// the step `v += h a; x += h v` is stable iff `h gamma < 2` and `h^2 omega^2 + 2 h gamma < 4`
    /// (Jury's criterion on the 2x2 step matrix). Here `omega^2` is bounded by block Gershgorin on
    /// `M^-1/2 K M^-1/2` over the free vertices, with `|K_s| = k max(1, |1 - L/l|)` the spectral norm of
    /// a spring's stiffness block:
    ///
    /// `Omega^2 = max_i sum_{s at i} |K_s| (1/m_i + [j free] / sqrt(m_i m_j))`,
    ///
    /// and `gamma` likewise by `Gamma` from the damping `c` and drag `a / m_i`. The returned step is the
    /// root of `h^2 Omega^2 + 2 h Gamma = 4`. Without damping it is a sufficient condition (`2 / Omega`,
    /// exact for one mass on a spring to a pin); with damping it is an estimate, since the damping and
    /// stiffness modes need not coincide. `f64::INFINITY` if nothing constrains the step.
    ///
    /// # Errors
    /// [`SpringError::VertexCount`] if `x` does not have one entry per vertex.
    pub fn stable_step(&self, x: &[Vector3<f64>]) -> Result<f64, SpringError> {
        let n = self.num_vertices();
        if x.len() != n {
            return Err(SpringError::VertexCount {
                what: "the positions",
                len: x.len(),
                vertices: n,
            });
        }
        let m = self.masses.as_slice();
        let mut omega2 = vec![0.0; n];
        let mut gamma: Vec<f64> = m.iter().map(|m| self.drag / m).collect();
        for s in self.springs.as_slice() {
            let [i, j] = s.vertices.map(|v| v as usize);
            let l = s.length(&[x[i], x[j]]);
            let kappa = s.stiffness * (1.0 - s.rest_length / l).abs().max(1.0);
            for (a, b) in [(i, j), (j, i)] {
                let coupling = if self.pinned[b] {
                    1.0 / m[a]
                } else {
                    1.0 / m[a] + 1.0 / (m[a] * m[b]).sqrt()
                };
                omega2[a] += kappa * coupling;
                gamma[a] += s.damping * coupling;
            }
        }
        let free = (0..n).filter(|&i| !self.pinned[i]);
        let big_omega2 = free.clone().map(|i| omega2[i]).fold(0.0, f64::max);
        let big_gamma = free.map(|i| gamma[i]).fold(0.0, f64::max);
        let denominator = big_gamma + (big_gamma * big_gamma + 4.0 * big_omega2).sqrt();
        Ok(if denominator > 0.0 {
            4.0 / denominator
        } else {
            f64::INFINITY
        })
    }
}
