//! [`ForceField`]: external, non-conservative forces (wind, aerodynamics), and three fields.
//!
//! Fields are evaluated **explicitly**, at the state at the start of a step (`x_n`, `v_n`, `t_n`), by every
//! integrator: they enter the step as a constant external force `f_ext`, with no Jacobian. A field that is
//! stiff in `x` or `v` (strong aerodynamic damping) therefore limits the time step even under an implicit
//! integrator. Fields are not potentials: they do work on the cloth, and the energy diagnostics do not
//! include them.

use drape_mesh::TriMesh;
use nalgebra::Vector3;

use crate::error::{IntegrateError, non_negative};

/// An external force field: given positions `x` (m), velocities `v` (m/s) and time `t` (s), it **adds**
/// forces (N) into `f`, a DOF vector of `3n` entries (vertex `i` owns `3i..3i+3`).
pub trait ForceField: Send + Sync {
    /// A short name, used in diagnostics and errors.
    fn name(&self) -> &'static str;
    /// Adds this field's forces (N) into `f` (`3n` entries).
    fn add_force(&self, x: &[Vector3<f64>], v: &[Vector3<f64>], t: f64, f: &mut [f64]);
}

/// The "globally varying" wind of the classic mass-spring tutorials (the same formula as
/// `drape_springs::ClassicWind`): on every vertex the force
/// `scale * (sin(x y t), cos(z t), sin(cos(5 x y z)))` N, with the position components read as numbers
/// of metres and `t` as seconds.
///
/// It is a test field, not a model of air: the formula is not dimensionally consistent and the force is
/// **per vertex** (`scale` in N), so the total force grows with the number of vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClassicWind {
    /// Force scale per vertex (N).
    pub scale: f64,
}

impl ForceField for ClassicWind {
    fn name(&self) -> &'static str {
        "classic-wind"
    }

    fn add_force(&self, x: &[Vector3<f64>], _v: &[Vector3<f64>], t: f64, f: &mut [f64]) {
        for (i, p) in x.iter().enumerate() {
            let (a, b, c) = (p.x, p.y, p.z);
            f[3 * i] += self.scale * (a * b * t).sin();
            f[3 * i + 1] += self.scale * (c * t).cos();
            f[3 * i + 2] += self.scale * (5.0 * a * b * c).cos().sin();
        }
    }
}

/// A uniform traction on the cloth: each triangle receives `force_per_area * A_t(x)` (N), `A_t` its
/// current area, shared equally by its three vertices. `force_per_area` is in Pa (N/m^2) and fixed in
/// direction (a dead load, not a follower pressure): the total force is `force_per_area` times the
/// current area of the cloth, independent of the resolution.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstantWind {
    /// Traction (Pa = N/m^2).
    pub force_per_area: Vector3<f64>,
    triangles: Vec<[u32; 3]>,
}

impl ConstantWind {
    /// The traction `force_per_area` (Pa) on the triangles of `mesh`.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidParameter`] for a non-finite traction.
    pub fn new(
        mesh: &TriMesh,
        force_per_area: Vector3<f64>,
    ) -> Result<ConstantWind, IntegrateError> {
        for c in force_per_area.iter() {
            if !c.is_finite() {
                return Err(IntegrateError::InvalidParameter {
                    parameter: "constant wind force_per_area",
                    value: *c,
                    allowed: "finite (Pa)",
                });
            }
        }
        Ok(ConstantWind {
            force_per_area,
            triangles: mesh.triangles().to_vec(),
        })
    }
}

impl ForceField for ConstantWind {
    fn name(&self) -> &'static str {
        "constant-wind"
    }

    fn add_force(&self, x: &[Vector3<f64>], _v: &[Vector3<f64>], _t: f64, f: &mut [f64]) {
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| x[i as usize]);
            let area = 0.5 * (b - a).cross(&(c - a)).norm();
            let share = self.force_per_area * (area / 3.0);
            for &i in t {
                for k in 0..3 {
                    f[3 * i as usize + k] += share[k];
                }
            }
        }
    }
}

/// The parameters of [`Aerodynamic`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AerodynamicParams {
    /// Air density `rho` (kg/m^3); 1.2 for air at 20 C.
    pub density: f64,
    /// Drag coefficient `C_d` (dimensionless).
    pub drag_coefficient: f64,
    /// Lift coefficient `C_l` (dimensionless).
    pub lift_coefficient: f64,
    /// The air velocity `v_air` (m/s), uniform and steady.
    pub air_velocity: Vector3<f64>,
}

impl Default for AerodynamicParams {
    fn default() -> Self {
        AerodynamicParams {
            density: 1.2,
            drag_coefficient: 1.0,
            lift_coefficient: 0.3,
            air_velocity: Vector3::zeros(),
        }
    }
}

/// Per-triangle aerodynamic drag and lift against the relative air velocity.
///
/// For triangle `t` with current area `A`, unit normal `n` and velocity `v_t` (the mean of its vertices'),
/// let `u = v_air - v_t` be the air velocity relative to the triangle and `cos = |u . n| / |u|`. Then
///
/// ```text
/// f_drag = 1/2 rho C_d A |u| (u . n) n            (along the normal, magnitude ~ |u|^2 cos)
/// f_lift = 1/2 rho C_l A |u|^2 cos sin l          (perpendicular to u)
/// ```
///
/// with `sin = sqrt(1 - cos^2)` and `l` the unit vector perpendicular to `u` in the plane of `u` and `n`,
/// on the side of `n` the air pushes: `l = sign(u . n) normalize((u x n) x u)`.
/// Both vanish for air flowing along the cloth (`u . n = 0`) and lift vanishes for air hitting it
/// head-on. Each triangle's force is shared equally by its three vertices. The model follows the
/// per-face drag and lift of Keckeisen et al., "Interactive cloth simulation in virtual environments"
/// (2003) and Wilson et al., "Simulating wind effects on cloth and hair in Disney's Frozen" (2014).
/// Evaluated explicitly (at the start of each step): strong drag on a light cloth limits the time step.
#[derive(Clone, Debug, PartialEq)]
pub struct Aerodynamic {
    params: AerodynamicParams,
    triangles: Vec<[u32; 3]>,
}

impl Aerodynamic {
    /// The field on the triangles of `mesh`.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidParameter`] for a negative or non-finite density or coefficient, or a
    /// non-finite air velocity.
    pub fn new(mesh: &TriMesh, params: AerodynamicParams) -> Result<Aerodynamic, IntegrateError> {
        non_negative("aerodynamic density", params.density)?;
        non_negative("aerodynamic drag_coefficient", params.drag_coefficient)?;
        non_negative("aerodynamic lift_coefficient", params.lift_coefficient)?;
        for c in params.air_velocity.iter() {
            if !c.is_finite() {
                return Err(IntegrateError::InvalidParameter {
                    parameter: "aerodynamic air_velocity",
                    value: *c,
                    allowed: "finite (m/s)",
                });
            }
        }
        Ok(Aerodynamic {
            params,
            triangles: mesh.triangles().to_vec(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &AerodynamicParams {
        &self.params
    }

    /// The force (N) on one triangle with corners `p` and velocities `w`.
    pub fn triangle_force(&self, p: [Vector3<f64>; 3], w: [Vector3<f64>; 3]) -> Vector3<f64> {
        let cross = (p[1] - p[0]).cross(&(p[2] - p[0]));
        let twice_area = cross.norm();
        let u = self.params.air_velocity - (w[0] + w[1] + w[2]) / 3.0;
        let speed2 = u.norm_squared();
        if twice_area == 0.0 || speed2 == 0.0 {
            return Vector3::zeros();
        }
        let area = 0.5 * twice_area;
        let n = cross / twice_area;
        let speed = speed2.sqrt();
        let un = u.dot(&n);
        let q = 0.5 * self.params.density * area;
        let drag = n * (q * self.params.drag_coefficient * speed * un);
        let cos = (un.abs() / speed).min(1.0);
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let l = u.cross(&n).cross(&u);
        let ln = l.norm();
        let lift = if ln > 0.0 {
            l * (un.signum() * q * self.params.lift_coefficient * speed2 * cos * sin / ln)
        } else {
            Vector3::zeros()
        };
        drag + lift
    }
}

impl ForceField for Aerodynamic {
    fn name(&self) -> &'static str {
        "aerodynamic"
    }

    fn add_force(&self, x: &[Vector3<f64>], v: &[Vector3<f64>], _t: f64, f: &mut [f64]) {
        for t in &self.triangles {
            let force =
                self.triangle_force(t.map(|i| x[i as usize]), t.map(|i| v[i as usize])) / 3.0;
            for &i in t {
                for k in 0..3 {
                    f[3 * i as usize + k] += force[k];
                }
            }
        }
    }
}

/// Dead point loads: a constant force `f_k` (N) on vertex `v_k`, the `[[force]]` of a scene.
///
/// Conservative (potential `-sum f_k . x_{v_k}`) but kept with the fields, so that it is part of the
/// external load `f_ext` that a static solve scales with gravity ([`crate::solve_static_with_load_scale`]):
/// load stepping ramps it. A vertex may appear more than once; its forces add.
#[derive(Clone, Debug, PartialEq)]
pub struct PointLoads {
    loads: Vec<(u32, Vector3<f64>)>,
}

impl PointLoads {
    /// The loads `(vertex, force)` on a mesh of `num_vertices` vertices.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidParameter`] for a non-finite force, [`IntegrateError::SizeMismatch`] for a
    /// vertex out of range.
    pub fn new(
        num_vertices: usize,
        loads: Vec<(u32, Vector3<f64>)>,
    ) -> Result<PointLoads, crate::IntegrateError> {
        for &(v, f) in &loads {
            if v as usize >= num_vertices {
                return Err(crate::IntegrateError::SizeMismatch {
                    what: "point-load vertex",
                    found: v as usize,
                    expected: num_vertices,
                    fix: "load a vertex of the mesh",
                });
            }
            if let Some(&c) = f.iter().find(|c| !c.is_finite()) {
                return Err(crate::IntegrateError::InvalidParameter {
                    parameter: "point load",
                    value: c,
                    allowed: "finite (N)",
                });
            }
        }
        Ok(PointLoads { loads })
    }

    /// The loads.
    pub fn loads(&self) -> &[(u32, Vector3<f64>)] {
        &self.loads
    }
}

impl ForceField for PointLoads {
    fn name(&self) -> &'static str {
        "point-loads"
    }

    fn add_force(&self, _x: &[Vector3<f64>], _v: &[Vector3<f64>], _t: f64, f: &mut [f64]) {
        for &(v, load) in &self.loads {
            for k in 0..3 {
                f[3 * v as usize + k] += load[k];
            }
        }
    }
}
