//! IPC's barrier on squared distances, and its stiffness: the initial value from the gradients and the
//! update when a distance becomes tiny (Li et al. 2020, "Incremental Potential Contact", section 4 and
//! appendix; the IPC Toolkit's `barrier/barrier.cpp` and `barrier/adaptive_stiffness.cpp`, whose
//! conventions these follow exactly so that drape's contact energy is ipctk's).

use drape_energy::Scalar;

/// IPC's clamped log barrier `b(x, x_hat) = -(x - x_hat)^2 ln(x / x_hat)` for `0 < x < x_hat`, 0 from
/// `x_hat` on, `+inf` at and below 0. It is C2 at `x_hat` (`b = b' = b'' = 0` there) and grows without
/// bound as `x -> 0+`.
///
/// drape evaluates it at `x = d^2 - xi^2` with `x_hat = 2 xi d_hat + d_hat^2` (`d` a distance, `xi` the
/// thickness kept, `d_hat` the activation distance beyond it), so it is active while `d < xi + d_hat` and
/// infinite at `d = xi`: ipctk's `BarrierPotential` with `dmin = xi`.
#[inline]
pub fn barrier<T: Scalar>(x: T, x_hat: f64) -> T {
    let xr = x.re();
    if xr <= 0.0 {
        return T::from(f64::INFINITY);
    }
    if xr >= x_hat {
        return T::zero();
    }
    let dx = x - x_hat;
    -(dx * dx) * (x / x_hat).ln()
}

/// `b'(x) = (x_hat - x) (2 ln(x / x_hat) - x_hat / x + 1)` inside `(0, x_hat)`, else 0.
#[inline]
pub fn barrier_first_derivative(x: f64, x_hat: f64) -> f64 {
    if x <= 0.0 || x >= x_hat {
        return 0.0;
    }
    (x_hat - x) * (2.0 * (x / x_hat).ln() - x_hat / x + 1.0)
}

/// `b''(x) = (x_hat / x + 2) x_hat / x - 2 ln(x / x_hat) - 3` inside `(0, x_hat)`, else 0.
#[inline]
pub fn barrier_second_derivative(x: f64, x_hat: f64) -> f64 {
    if x <= 0.0 || x >= x_hat {
        return 0.0;
    }
    let r = x_hat / x;
    (r + 2.0) * r - 2.0 * (x / x_hat).ln() - 3.0
}

/// The barrier's parameters: the activation distance `d_hat` and the thickness `xi` (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BarrierParams {
    /// The activation distance beyond the thickness (m, > 0): a pair farther apart than `xi + d_hat`
    /// feels nothing.
    pub dhat: f64,
    /// The separation kept (m, >= 0): the barrier is infinite at distance `xi` (C-IPC's offset, ipctk's
    /// `dmin`).
    pub thickness: f64,
}

impl BarrierParams {
    /// `x_hat = 2 xi d_hat + d_hat^2` (m^2): the barrier's support in `x = d^2 - xi^2`.
    #[inline]
    pub fn x_hat(&self) -> f64 {
        (2.0 * self.thickness + self.dhat) * self.dhat
    }

    /// `x = d^2 - xi^2` of a squared distance `d2` (m^2).
    #[inline]
    pub fn x_of<T: Scalar>(&self, d2: T) -> T {
        d2 - self.thickness * self.thickness
    }

    /// Whether a pair at squared distance `d2` is active: `d2 < (xi + d_hat)^2`.
    #[inline]
    pub fn is_active(&self, d2: f64) -> bool {
        d2 < (self.thickness + self.dhat).powi(2)
    }

    /// The barrier `b(d^2 - xi^2, x_hat)` of a squared distance.
    #[inline]
    pub fn value<T: Scalar>(&self, d2: T) -> T {
        barrier(self.x_of(d2), self.x_hat())
    }

    /// The magnitude of the normal force of a pair at squared distance `d2` with weight `kappa w` (N):
    /// `-kappa w db/dd = -kappa w b'(d^2 - xi^2) 2 d`, as ipctk's `barrier_force_magnitude`. It is what
    /// lagged friction multiplies by `mu`.
    #[inline]
    pub fn force_magnitude(&self, d2: f64, kappa_w: f64) -> f64 {
        -kappa_w * barrier_first_derivative(self.x_of(d2), self.x_hat()) * 2.0 * d2.sqrt()
    }
}

/// IPC's bounds and initial value of the barrier stiffness kappa (ipctk `initial_barrier_stiffness`):
///
/// * `kappa_min = 1e11 m_avg / (4 d0 b''(d0 - xi^2, x_hat))` with `d0 = (1e-8 L + xi)^2` (`L` the
///   diagonal of the scene's bounding box, `m_avg` the average vertex mass): the stiffness at which a
///   pair `1e-8 L` apart resists like a spring that holds `1e11` average masses;
/// * `kappa_max = 100 kappa_min`;
/// * `kappa = -g_b . g_e / |g_b|^2` clamped into `[kappa_min, kappa_max]`, `g_b` the barrier's gradient at
///   `kappa = 1` and `g_e` that of everything else the step minimises: the stiffness that balances the other
///   forces along the barrier's direction (1 before clamping when `g_b = 0`).
///
/// `average_mass` is in the scaling of the potential the caller minimises: IPC's potential weighs the mass
/// term 1, drape's `alpha = 1/h^2` (it is IPC's over `h^2`), so drape passes `alpha m_avg`
/// ([`drape_forces::StepStart::inertia`]).
///
/// Returns `(kappa, kappa_max)`.
pub fn initial_stiffness(
    params: &BarrierParams,
    bbox_diagonal: f64,
    average_mass: f64,
    grad_energy_dot_grad_barrier: f64,
    grad_barrier_norm2: f64,
) -> (f64, f64) {
    let (dhat2, xi) = (params.dhat * params.dhat, params.thickness);
    let mut d0 = 1e-8 * bbox_diagonal + xi;
    d0 *= d0;
    if d0 - xi * xi >= 2.0 * xi * params.dhat + dhat2 {
        d0 = xi * params.dhat + 0.5 * dhat2;
    }
    let kappa_min =
        1e11 * average_mass / (4.0 * d0 * barrier_second_derivative(d0 - xi * xi, params.x_hat()));
    let kappa_max = 100.0 * kappa_min;
    let kappa = if grad_barrier_norm2 > 0.0 {
        -grad_energy_dot_grad_barrier / grad_barrier_norm2
    } else {
        1.0
    };
    (kappa.clamp(kappa_min, kappa_max), kappa_max)
}

/// IPC's stiffness update (ipctk `update_barrier_stiffness`): double kappa, up to `kappa_max`, when the
/// smallest squared distance was already below `(1e-9 (L + xi))^2` and fell further (the barrier is
/// struggling to push the surfaces apart). Distances are squared (m^2), as ipctk's
/// `compute_minimum_distance` returns them.
pub fn updated_stiffness(
    previous_min_d2: f64,
    min_d2: f64,
    kappa_max: f64,
    kappa: f64,
    bbox_diagonal: f64,
    thickness: f64,
) -> f64 {
    let eps = (1e-9 * (bbox_diagonal + thickness)).powi(2);
    if previous_min_d2 < eps && min_d2 < eps && min_d2 < previous_min_d2 {
        kappa_max.min(2.0 * kappa)
    } else {
        kappa
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn barrier_derivatives_are_those_of_the_barrier() {
        let xh = 2.5e-3;
        for &x in &[1e-9, 1e-6, 1e-4, 1e-3, 2.4e-3] {
            let h = 1e-7 * x;
            let fd1 = (barrier(x + h, xh) - barrier(x - h, xh)) / (2.0 * h);
            let d1 = barrier_first_derivative(x, xh);
            assert!(
                (fd1 - d1).abs() <= 1e-6 * d1.abs(),
                "b'({x}): {fd1} vs {d1}"
            );
            let fd2 = (barrier_first_derivative(x + h, xh) - barrier_first_derivative(x - h, xh))
                / (2.0 * h);
            let d2 = barrier_second_derivative(x, xh);
            assert!(
                (fd2 - d2).abs() <= 1e-6 * d2.abs(),
                "b''({x}): {fd2} vs {d2}"
            );
        }
        // C2 at x_hat, infinite at 0
        assert_eq!(barrier(xh, xh), 0.0);
        assert!(barrier_first_derivative(xh * (1.0 - 1e-9), xh).abs() < 1e-15);
        assert!(barrier_second_derivative(xh * (1.0 - 1e-6), xh).abs() < 1e-5);
        assert_eq!(barrier(0.0, xh), f64::INFINITY);
        assert!(barrier(-1.0f64, xh).is_infinite());
    }

    #[test]
    fn stiffness_update_doubles_only_while_a_tiny_distance_falls() {
        let (l, kmax) = (1.0, 1e6);
        let tiny = (0.5e-9f64).powi(2);
        assert_eq!(
            updated_stiffness(tiny, 0.5 * tiny, kmax, 10.0, l, 0.0),
            20.0
        );
        assert_eq!(
            updated_stiffness(tiny, 2.0 * tiny, kmax, 10.0, l, 0.0),
            10.0
        );
        assert_eq!(updated_stiffness(1e-6, 1e-7, kmax, 10.0, l, 0.0), 10.0);
        assert_eq!(
            updated_stiffness(tiny, 0.5 * tiny, kmax, 0.9e6, l, 0.0),
            kmax
        );
    }

    #[test]
    fn initial_stiffness_balances_the_gradients_inside_its_bounds() {
        let p = BarrierParams {
            dhat: 1e-3,
            thickness: 0.0,
        };
        let (k_none, kmax) = initial_stiffness(&p, 1.0, 1e-3, 0.0, 0.0);
        let kmin = kmax / 100.0;
        assert_eq!(k_none, kmin, "no barrier gradient: kappa_min");
        let (k, _) = initial_stiffness(&p, 1.0, 1e-3, -3.0 * kmin * 1.0, 1.0);
        assert!((k - 3.0 * kmin).abs() <= 1e-12 * k, "balanced: {k}");
        let (k, _) = initial_stiffness(&p, 1.0, 1e-3, -1e3 * kmax, 1.0);
        assert_eq!(k, kmax);
    }
}
