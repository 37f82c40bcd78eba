//! [`Obstacle`]: a plane, a sphere or a fixed triangle surface the cloth cannot pass, with a Coulomb
//! coefficient and an optional scripted rigid motion.

use drape_mesh::{Motion, TriMesh};
use nalgebra::{Rotation3, Unit, Vector3};

use crate::error::ContactError;

/// The shape of an obstacle, placed where it is at `t = 0`.
// a scene has a handful of obstacles: the mesh variant's size costs nothing worth a box
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Shape {
    /// The half-space `n . (p - point) > 0` the cloth stays in (`normal` is normalised on
    /// construction): the exact point-plane distance of every cloth vertex.
    Plane {
        /// A point of the plane (m).
        point: Vector3<f64>,
        /// The side the cloth stays on (unit).
        normal: Vector3<f64>,
    },
    /// A ball the cloth stays outside: the exact point-sphere distance `|p - centre| - radius` of every
    /// cloth vertex.
    Sphere {
        /// Its centre (m).
        centre: Vector3<f64>,
        /// Its radius (m, > 0).
        radius: f64,
    },
    /// A fixed triangle surface, open or closed, repelling from both sides: the pairs IPC uses between
    /// two surfaces (cloth vertex - obstacle triangle, cloth edge - obstacle edge, obstacle vertex - cloth
    /// triangle).
    Mesh(ObstacleMesh),
}

/// The triangles of a mesh obstacle, with the edge table its edge-edge pairs and merged point-edge
/// collisions are keyed by (drape-mesh's: each edge once, `a < b`; edge `k` of a triangle joins its
/// corners `k` and `k + 1`).
#[derive(Clone, Debug)]
pub struct ObstacleMesh {
    mesh: TriMesh,
}

impl ObstacleMesh {
    /// A mesh obstacle from a validated triangle mesh (its positions are the obstacle's at `t = 0`).
    pub fn new(mesh: TriMesh) -> ObstacleMesh {
        ObstacleMesh { mesh }
    }

    /// The triangle mesh.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// The vertex positions at `t = 0` (m).
    pub fn positions(&self) -> &[Vector3<f64>] {
        self.mesh.positions()
    }

    /// The triangles.
    pub fn triangles(&self) -> &[[u32; 3]] {
        self.mesh.triangles()
    }

    /// The edges, `[a, b]` with `a < b`.
    pub fn edges(&self) -> &[[u32; 2]] {
        self.mesh.edges().vertices()
    }

    /// The edge `k` of triangle `t` (from its corner `k` to corner `k + 1`).
    pub fn triangle_edge(&self, t: usize, k: usize) -> u32 {
        self.mesh.edges().triangle_edges()[t][k]
    }
}

/// One obstacle of a scene.
#[derive(Clone, Debug)]
pub struct Obstacle {
    /// Its shape at `t = 0`.
    pub shape: Shape,
    /// The Coulomb coefficient `mu` between it and the cloth (>= 0; 0 is frictionless).
    pub friction: f64,
    /// Its scripted rigid motion: every point `p0` of the shape is at `motion.position(p0, t)` at time `t`
    /// ([`Motion`], the same as a pin's).
    pub motion: Motion,
    /// How errors and reports name it (`"obstacle[0] (sphere)"`).
    pub name: String,
}

impl Obstacle {
    /// A plane through `point` whose `normal` (any length but zero) points to the cloth's side.
    ///
    /// # Errors
    /// [`ContactError::Invalid`] for a zero or non-finite normal or a non-finite point.
    pub fn plane(point: Vector3<f64>, normal: Vector3<f64>) -> Result<Obstacle, ContactError> {
        let n = normal.norm();
        if !n.is_finite() || n <= 0.0 || !point.iter().all(|c| c.is_finite()) {
            return Err(ContactError::Invalid {
                what: "plane".into(),
                reason: format!(
                    "point {:?} and normal {:?}: give a finite point and a non-zero normal",
                    point.as_slice(),
                    normal.as_slice()
                ),
            });
        }
        Ok(Obstacle::with_shape(
            Shape::Plane {
                point,
                normal: normal / n,
            },
            "plane",
        ))
    }

    /// A sphere of `radius` (m, > 0) about `centre`.
    ///
    /// # Errors
    /// [`ContactError::Invalid`] for a radius that is not finite and positive, or a non-finite centre.
    pub fn sphere(centre: Vector3<f64>, radius: f64) -> Result<Obstacle, ContactError> {
        if !radius.is_finite() || radius <= 0.0 || !centre.iter().all(|c| c.is_finite()) {
            return Err(ContactError::Invalid {
                what: "sphere".into(),
                reason: format!(
                    "centre {:?}, radius {radius}: give a finite centre and a radius > 0",
                    centre.as_slice()
                ),
            });
        }
        Ok(Obstacle::with_shape(
            Shape::Sphere { centre, radius },
            "sphere",
        ))
    }

    /// A fixed triangle surface (open or closed; both sides repel).
    pub fn mesh(mesh: TriMesh) -> Obstacle {
        Obstacle::with_shape(Shape::Mesh(ObstacleMesh::new(mesh)), "mesh")
    }

    fn with_shape(shape: Shape, kind: &str) -> Obstacle {
        Obstacle {
            shape,
            friction: 0.0,
            motion: Motion::Fixed,
            name: kind.to_string(),
        }
    }

    /// The same obstacle with Coulomb coefficient `mu`.
    ///
    /// # Errors
    /// [`ContactError::Invalid`] unless `mu` is finite and `>= 0`.
    pub fn with_friction(mut self, mu: f64) -> Result<Obstacle, ContactError> {
        if !(mu.is_finite() && mu >= 0.0) {
            return Err(ContactError::Invalid {
                what: format!("{} friction", self.name),
                reason: format!("mu = {mu}: give a finite coefficient >= 0"),
            });
        }
        self.friction = mu;
        Ok(self)
    }

    /// The same obstacle moving by `motion`.
    pub fn with_motion(mut self, motion: Motion) -> Obstacle {
        self.motion = motion;
        self
    }

    /// The same obstacle, named `name` in errors and reports.
    pub fn named(mut self, name: impl Into<String>) -> Obstacle {
        self.name = name.into();
        self
    }

    /// Its kind: `"plane"`, `"sphere"` or `"mesh"`.
    pub fn kind(&self) -> &'static str {
        match self.shape {
            Shape::Plane { .. } => "plane",
            Shape::Sphere { .. } => "sphere",
            Shape::Mesh(_) => "mesh",
        }
    }

    /// Whether it moves.
    pub fn moves(&self) -> bool {
        self.motion != Motion::Fixed
    }

    /// Where it is at time `t`.
    pub(crate) fn placed(&self, t: f64) -> Placed {
        match &self.shape {
            Shape::Plane { point, normal } => Placed::Plane {
                point: self.motion.position(*point, t),
                normal: self.rotate(*normal, t),
            },
            Shape::Sphere { centre, .. } => Placed::Sphere {
                centre: self.motion.position(*centre, t),
            },
            Shape::Mesh(m) => Placed::Mesh {
                vertices: m
                    .positions()
                    .iter()
                    .map(|p| self.motion.position(*p, t))
                    .collect(),
            },
        }
    }

    /// The direction `d` (not a point) turned by the motion's rotation at `t`.
    pub(crate) fn rotate(&self, d: Vector3<f64>, t: f64) -> Vector3<f64> {
        match self.motion {
            Motion::Rotate {
                axis,
                angular_velocity,
                ..
            } => Rotation3::from_axis_angle(&Unit::new_normalize(axis), angular_velocity * t) * d,
            _ => d,
        }
    }

    /// The point of the shape (at `t = 0`) that is at `p` at time `t`.
    pub(crate) fn material_point(&self, p: Vector3<f64>, t: f64) -> Vector3<f64> {
        self.motion.anchor(p, t)
    }
}

/// An obstacle's geometry at one time.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Placed {
    Plane {
        point: Vector3<f64>,
        normal: Vector3<f64>,
    },
    Sphere {
        centre: Vector3<f64>,
    },
    Mesh {
        vertices: Vec<Vector3<f64>>,
    },
}
