//! One spring: its data, its forces and their 3x3 Jacobian blocks, written from the formulas directly.

use std::fmt;

use nalgebra::{Matrix3, Vector3};

/// The three classic spring families (Provot 1995; Choi & Ko 2002), each with its own stiffness and
/// damping. Which pairs of vertices each family joins is defined in [`Springs`](crate::Springs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// One spring per mesh edge: resists stretch.
    Structural,
    /// One spring per quad cell, on the diagonal the triangulation lacks: resists the collapse of a cell.
    Shear,
    /// One spring per hinge, between its two wing vertices: resists folding.
    Bend,
}

impl Family {
    /// All families, in the order the builders emit them.
    pub const ALL: [Family; 3] = [Family::Structural, Family::Shear, Family::Bend];

    /// The family's name, as messages and scene files spell it.
    pub fn name(self) -> &'static str {
        match self {
            Family::Structural => "structural",
            Family::Shear => "shear",
            Family::Bend => "bend",
        }
    }
}

impl fmt::Display for Family {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A linear spring with a dashpot along it, between `vertices[0]` (local vertex 0, called `i` below)
/// and `vertices[1]` (local vertex 1, `j`).
///
/// Every per-spring function takes `x: &[Vector3; 2]` (and `v`) in that local order: `x[a]` is the
/// position of `vertices[a]`. With `d = x_i - x_j`, `l = |d|`, `d_hat = d / l`, `u = v_i - v_j`:
///
/// * elastic (Hooke) force on `i`: `f_i = -k (l - L) d_hat`, potential `k (l - L)^2 / 2`;
/// * damping force on `i`, along the spring only: `f_i = -c (u . d_hat) d_hat`;
/// * `f_j = -f_i` for both, so the pair exerts no net force, and no net torque since `f_i` is parallel
///   to `x_i - x_j`.
///
/// Units: `k` in N/m, `c` in N s/m, `L` in m, forces in N. A spring of zero current length has no
/// direction; it then exerts no force and has zero Jacobian (the one guarded singular point).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spring {
    /// The two end vertices, in the local order every per-spring function reads.
    pub vertices: [u32; 2],
    /// Rest length `L` (m), > 0.
    pub rest_length: f64,
    /// Stiffness `k` (N/m), >= 0.
    pub stiffness: f64,
    /// Damping coefficient `c` (N s/m), >= 0.
    pub damping: f64,
    /// The family the spring belongs to.
    pub family: Family,
}

/// The Jacobian of a spring's force on its local vertex 0 with respect to that vertex's position and
/// velocity; the blocks for the other vertex follow from `f_j = -f_i` and from the force depending on
/// `x_i - x_j` and `v_i - v_j` only (see [`SpringJacobian::blocks`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpringJacobian {
    /// `df_i/dx_i` (N/m): elastic part `-k [d_hat d_hat^T + (1 - L/l)(I - d_hat d_hat^T)]` plus the
    /// damping part `-(c/l) [d_hat u^T + (u . d_hat)(I - 2 d_hat d_hat^T)]` (not symmetric).
    pub dx: Matrix3<f64>,
    /// `df_i/dv_i = -c d_hat d_hat^T` (N s/m).
    pub dv: Matrix3<f64>,
}

/// Sign of block `[a][b]` relative to `df_0/d(x_0)`: `df_a/dx_b = SIGNS[a][b] * df_0/dx_0`.
///
/// The force on 0 is a function of `x_0 - x_1` (and `v_0 - v_1`), so `df_0/dx_1 = -df_0/dx_0`, and the
/// force on 1 is its negative.
pub const SIGNS: [[f64; 2]; 2] = [[1.0, -1.0], [-1.0, 1.0]];

impl SpringJacobian {
    /// The four blocks `[a][b] = df_a / dy_b` of the 6x6 local Jacobian of a block `m = df_0/dy_0`
    /// (`y` the positions or the velocities): `[[m, -m], [-m, m]]`.
    pub fn blocks(m: &Matrix3<f64>) -> [[Matrix3<f64>; 2]; 2] {
        SIGNS.map(|row| row.map(|s| m * s))
    }
}

/// The spring axis in the current state: `d = x_i - x_j`, `l = |d|`, `d_hat = d / l`; `None` when `l = 0`.
struct Axis {
    length: f64,
    unit: Vector3<f64>,
}

impl Axis {
    fn new(x: &[Vector3<f64>; 2]) -> Option<Axis> {
        let d = x[0] - x[1];
        let length = d.norm();
        (length > 0.0).then(|| Axis {
            length,
            unit: d / length,
        })
    }
}

impl Spring {
    /// Current length `l = |x_i - x_j|` (m).
    pub fn length(&self, x: &[Vector3<f64>; 2]) -> f64 {
        (x[0] - x[1]).norm()
    }

    /// Elastic potential `k (l - L)^2 / 2` (J).
    pub fn potential(&self, x: &[Vector3<f64>; 2]) -> f64 {
        let stretch = self.length(x) - self.rest_length;
        0.5 * self.stiffness * stretch * stretch
    }

    /// Hooke force on local vertex 0, `f_i = -k (l - L) d_hat` (N); the force on vertex 1 is `-f_i`.
    pub fn elastic_force(&self, x: &[Vector3<f64>; 2]) -> Vector3<f64> {
        match Axis::new(x) {
            Some(a) => a.unit * (-self.stiffness * (a.length - self.rest_length)),
            None => Vector3::zeros(),
        }
    }

    /// Damping force on local vertex 0, `f_i = -c ((v_i - v_j) . d_hat) d_hat` (N); on vertex 1, `-f_i`.
    pub fn damping_force(&self, x: &[Vector3<f64>; 2], v: &[Vector3<f64>; 2]) -> Vector3<f64> {
        match Axis::new(x) {
            Some(a) => a.unit * (-self.damping * (v[0] - v[1]).dot(&a.unit)),
            None => Vector3::zeros(),
        }
    }

    /// Elastic plus damping force on local vertex 0 (N).
    pub fn force(&self, x: &[Vector3<f64>; 2], v: &[Vector3<f64>; 2]) -> Vector3<f64> {
        match Axis::new(x) {
            Some(a) => {
                let rate = (v[0] - v[1]).dot(&a.unit);
                a.unit * (-self.stiffness * (a.length - self.rest_length) - self.damping * rate)
            }
            None => Vector3::zeros(),
        }
    }

    /// `df_i/dx_i` of the Hooke force alone (N/m), the classic stiffness block (Baraff & Witkin 1998,
    /// section 5; Choi & Ko 2002):
    ///
    /// `K = -k [ d_hat d_hat^T + (1 - L/l) (I - d_hat d_hat^T) ]`
    ///
    /// Symmetric; it equals minus the Hessian block `d^2 E / dx_i^2` of the potential `k (l - L)^2 / 2`.
    /// Compressed springs (`l < L`) make the transverse part negative: `-K` is then indefinite.
    pub fn elastic_jacobian(&self, x: &[Vector3<f64>; 2]) -> Matrix3<f64> {
        match Axis::new(x) {
            Some(a) => self.elastic_block(&a),
            None => Matrix3::zeros(),
        }
    }

    fn elastic_block(&self, a: &Axis) -> Matrix3<f64> {
        let ddt = a.unit * a.unit.transpose();
        let transverse = Matrix3::identity() - ddt;
        (ddt + transverse * (1.0 - self.rest_length / a.length)) * -self.stiffness
    }

    /// Both Jacobian blocks of the full (elastic plus damping) force on local vertex 0.
    ///
    /// The damping force `-c (u . d) d / l^2` depends on the positions too; differentiating in `d`:
    ///
    /// `d f_i^damp / d x_i = -(c / l) [ d_hat u^T + (u . d_hat) (I - 2 d_hat d_hat^T) ]`
    ///
    /// (Baraff & Witkin 1998 drop this non-symmetric term in their implicit solve; it is kept here because
    /// this is the exact Jacobian of [`Spring::force`]), and `d f_i / d v_i = -c d_hat d_hat^T`.
    pub fn jacobian(&self, x: &[Vector3<f64>; 2], v: &[Vector3<f64>; 2]) -> SpringJacobian {
        let Some(a) = Axis::new(x) else {
            return SpringJacobian {
                dx: Matrix3::zeros(),
                dv: Matrix3::zeros(),
            };
        };
        let u = v[0] - v[1];
        let rate = u.dot(&a.unit);
        let ddt = a.unit * a.unit.transpose();
        let damping_dx = (a.unit * u.transpose() + (Matrix3::identity() - ddt * 2.0) * rate)
            * (-self.damping / a.length);
        SpringJacobian {
            dx: self.elastic_block(&a) + damping_dx,
            dv: ddt * -self.damping,
        }
    }
}
