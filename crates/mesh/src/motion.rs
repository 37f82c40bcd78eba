//! [`Motion`]: a rigid scripted motion, `p(t)` from an anchor `p0`: held fixed, translated at a constant
//! velocity, or rotated about an axis at a constant angular velocity.
//!
//! Kinematics, not physics: drape-integrate's pins and drape-contact's obstacles move by it, so that a
//! `[[pin]]` and an `[[obstacle]]` with the same `velocity` or `rotate` keys move alike.

use nalgebra::{Rotation3, Unit, Vector3};

/// How a pinned vertex or an obstacle moves: its prescribed position `p(t)` as a function of its anchor `p0`, the
/// position it has at `t = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// `p(t) = p0`.
    Fixed,
    /// A scripted pull: `p(t) = p0 + velocity t` (velocity in m/s).
    Translate {
        /// Velocity (m/s).
        velocity: Vector3<f64>,
    },
    /// Rotation about the line through `centre` along `axis` (any length but not zero), right-handed, at
    /// `angular_velocity` (rad/s): `p(t) = centre + R(axis, angular_velocity t) (p0 - centre)`.
    Rotate {
        /// A point of the axis (m).
        centre: Vector3<f64>,
        /// The axis' direction (normalised internally).
        axis: Vector3<f64>,
        /// Angular velocity (rad/s).
        angular_velocity: f64,
    },
}

impl Motion {
    /// The prescribed position at `t` of a vertex anchored at `p0`.
    pub fn position(&self, p0: Vector3<f64>, t: f64) -> Vector3<f64> {
        match *self {
            Motion::Fixed => p0,
            Motion::Translate { velocity } => p0 + velocity * t,
            Motion::Rotate {
                centre,
                axis,
                angular_velocity,
            } => {
                let r =
                    Rotation3::from_axis_angle(&Unit::new_normalize(axis), angular_velocity * t);
                centre + r * (p0 - centre)
            }
        }
    }

    /// The prescribed velocity at `t` of a vertex anchored at `p0` (the time derivative of
    /// [`Motion::position`]).
    pub fn velocity(&self, p0: Vector3<f64>, t: f64) -> Vector3<f64> {
        match *self {
            Motion::Fixed => Vector3::zeros(),
            Motion::Translate { velocity } => velocity,
            Motion::Rotate {
                centre,
                axis,
                angular_velocity,
            } => {
                let w = axis.normalize() * angular_velocity;
                w.cross(&(self.position(p0, t) - centre))
            }
        }
    }

    /// The anchor `p0` of a vertex that is at `p` at time `t` (the inverse of [`Motion::position`]).
    pub fn anchor(&self, p: Vector3<f64>, t: f64) -> Vector3<f64> {
        match *self {
            Motion::Fixed => p,
            Motion::Translate { velocity } => p - velocity * t,
            Motion::Rotate {
                centre,
                axis,
                angular_velocity,
            } => {
                let r =
                    Rotation3::from_axis_angle(&Unit::new_normalize(axis), -angular_velocity * t);
                centre + r * (p - centre)
            }
        }
    }
}
