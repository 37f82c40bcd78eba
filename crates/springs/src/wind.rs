//! [`Wind`]: a force field applied at every vertex, and the classic example field [`ClassicWind`].

use nalgebra::Vector3;

/// A force (N) on a vertex at position `x` (m) and time `t` (s), the same function for every vertex.
///
/// Any `Fn(Vector3<f64>, f64) -> Vector3<f64>` closure is a wind. The field enters the forces but not
/// the Jacobians (an arbitrary closure has no derivative) nor the energy diagnostics (it is not a
/// potential: it does work on the cloth).
pub trait Wind: Send + Sync {
    /// The force on a vertex at `x` at time `t`.
    fn force(&self, x: Vector3<f64>, t: f64) -> Vector3<f64>;
}

impl<F> Wind for F
where
    F: Fn(Vector3<f64>, f64) -> Vector3<f64> + Send + Sync,
{
    fn force(&self, x: Vector3<f64>, t: f64) -> Vector3<f64> {
        self(x, t)
    }
}

/// The "globally varying" wind of the classic mass-spring tutorial:
/// `f(x, t) = amplitude * (sin(x y t), cos(z t), sin(cos(5 x y z)))`, with `x, y, z` the position
/// components read as numbers of metres and `t` as seconds (the formula is not dimensionally
/// consistent; it is a test field, not a model of air).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClassicWind {
    /// Force scale (N).
    pub amplitude: f64,
}

impl Wind for ClassicWind {
    fn force(&self, p: Vector3<f64>, t: f64) -> Vector3<f64> {
        let (x, y, z) = (p.x, p.y, p.z);
        Vector3::new(
            (x * y * t).sin(),
            (z * t).cos(),
            (5.0 * x * y * z).cos().sin(),
        ) * self.amplitude
    }
}
