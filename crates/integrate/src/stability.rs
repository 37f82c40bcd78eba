//! The explicit stability limit `2 / omega_max`, by power iteration.

use drape_forces::Projection;
use nalgebra::Vector3;

use crate::error::IntegrateError;
use crate::model::{Model, eval_error};

/// Power iterations run at most.
pub const POWER_ITERATIONS: usize = 300;

/// The critical time step `2 / omega_max` (s) of an explicit scheme at positions `x` (m):
/// `omega_max^2` is the largest eigenvalue (in magnitude) of `M^{-1} K` on the free DOFs, `K` the elastic
/// Hessian at `x` (not projected), pinned DOFs removed.
///
/// Computed by power iteration on the symmetric `M^{-1/2} K M^{-1/2}` from a fixed pseudo-random start
/// (so the result is reproducible), stopped when the Rayleigh quotient changes by less than `1e-6`
/// relative or after [`POWER_ITERATIONS`]. The Rayleigh quotient approaches `omega_max^2` from below, so
/// the estimate errs on the optimistic side by about the relative change at the last iteration (grids
/// have clustered top frequencies: expect a percent or so); keep a safety factor (0.5-0.9). Returns
/// `f64::INFINITY` for a model with no stiffness. Symplectic Euler is stable below it; forward Euler is
/// not stable without damping at any step (see [`crate::ForwardEuler`]).
///
/// # Errors
/// [`IntegrateError::SizeMismatch`] for positions of another size; evaluation errors as
/// [`IntegrateError::NonFinite`].
pub fn critical_time_step(model: &mut Model, x: &[Vector3<f64>]) -> Result<f64, IntegrateError> {
    let n = model.num_vertices();
    if x.len() != n {
        return Err(IntegrateError::SizeMismatch {
            what: "positions",
            found: x.len(),
            expected: n,
            fix: "use positions of the mesh the model was built on",
        });
    }
    if model.has_directors() {
        return Err(crate::explicit::directors_unsupported());
    }
    let free: Vec<u32> = model.pins().free_dofs().to_vec();
    if free.is_empty() {
        return Ok(f64::INFINITY);
    }
    let inv_sqrt_m: Vec<f64> = model.masses().iter().map(|m| 1.0 / m.sqrt()).collect();
    let eval = model
        .potential_mut()
        .gradient_hessian(x, Projection::None)
        .map_err(|e| eval_error(e, None))?;
    let h = eval.hessian;
    let mut z = vec![0.0; 3 * n];
    // a fixed, well-spread start vector
    let mut rng = drape_forces::SplitMix64::new(0x9E37_79B9_7F4A_7C15);
    for &d in &free {
        z[d as usize] = rng.uniform() - 0.5;
    }
    let normalise = |z: &mut [f64]| {
        let norm = z.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm > 0.0 {
            z.iter_mut().for_each(|v| *v /= norm);
        }
        norm
    };
    normalise(&mut z);
    let mut y = vec![0.0; 3 * n];
    let mut w = vec![0.0; 3 * n];
    let mut lambda = 0.0f64;
    let mut pinned_mask = vec![true; 3 * n];
    for &d in &free {
        pinned_mask[d as usize] = false;
    }
    for it in 0..POWER_ITERATIONS {
        for i in 0..3 * n {
            w[i] = z[i] * inv_sqrt_m[i / 3];
        }
        h.mul_vec(&w, &mut y);
        for i in 0..3 * n {
            y[i] = if pinned_mask[i] {
                0.0
            } else {
                y[i] * inv_sqrt_m[i / 3]
            };
        }
        let rayleigh: f64 = z.iter().zip(&y).map(|(a, b)| a * b).sum();
        std::mem::swap(&mut z, &mut y);
        let norm = normalise(&mut z);
        if norm == 0.0 {
            return Ok(f64::INFINITY);
        }
        let new = rayleigh.abs();
        if it > 5 && (new - lambda).abs() <= 1e-6 * new {
            lambda = new;
            break;
        }
        lambda = new;
    }
    if lambda.is_nan() || lambda <= 0.0 {
        return Ok(f64::INFINITY);
    }
    Ok(2.0 / lambda.sqrt())
}
