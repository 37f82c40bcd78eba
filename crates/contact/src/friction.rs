//! [`FrictionTerm`]: IPC's lagged, smoothed Coulomb friction as a dissipation potential of the step.
//!
//! Li et al. 2020 (section 5) write friction as a dissipative potential of the step's end positions: for
//! each collision `k`, frozen ("lagged") at the step's start, its normal force `N_k`, its tangent plane
//! (projector `P_k = I - n_k n_k^T`) and where on each primitive the contact sits (the cloth's coefficients
//! `c_a`, the obstacle's point and its velocity `v_o`), and
//!
//! ```text
//! D(x) = tau sum_k w_k mu_k N_k f0(|u_k|),   u_k = P_k (sum_a c_a (x_a - z_a) / tau - v_o,k),
//! f0(y) = y^2 (1 - y / (3 eps_v)) / eps_v + eps_v / 3  for y < eps_v,  y beyond,
//! ```
//!
//! with `v = (x - z) / tau` the scheme's end velocity (backward Euler `z = x_n`, `tau = h`). Its
//! gradient is the friction force, of magnitude `mu N f0'(|u|) <= mu N`: kinetic (`mu N`) above the
//! smoothing speed `eps_v` and smoothly less below it, so a sticking cloth creeps at a speed below `eps_v`.
//! `D / tau` is the IPC Toolkit's `FrictionPotential` (`D = sum w N mu f0(|T^T v|)`, ipctk skips
//! nearly parallel edge-edge pairs, and so does drape), on the same lagged data; the tangent plane is
//! the one ipctk's tangent bases span. Lagging is redone after a converged solve up to
//! `friction_iterations` times per step (IPC's and C-IPC's default: 1 solve, no re-lag).

use std::sync::{Arc, RwLock};

use drape_energy::Scalar;
use drape_forces::{Energy, EvalError, HessianSink, Method, Projection, Quantity, TermStats};
use nalgebra::{Matrix3, SVector, Vector3};
use num_dual::Dual2SVec64;
use rayon::prelude::*;

use crate::cloth::Cloth;
use crate::collision::{Collision, Kind, ObstaclePoints};
use crate::distance::edge_edge_cross_sq;
use crate::obstacle::Obstacle;
use crate::term::ContactParams;

/// The name of the friction term.
pub const FRICTION: &str = "friction";

/// One lagged friction contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tangential {
    /// The cloth nodes (the first `k`) and their coefficients in the contact point.
    pub cloth: [u32; 3],
    pub k: usize,
    pub coefficients: [f64; 3],
    /// The contact normal (unit) whose plane friction acts in.
    pub normal: Vector3<f64>,
    /// The obstacle's velocity at the contact point (m/s).
    pub obstacle_velocity: Vector3<f64>,
    /// `w mu N` (N).
    pub scale: f64,
    /// The host stencil and the nodes' slots.
    pub host: u32,
    pub slots: [u8; 3],
}

/// What friction freezes over a step.
#[derive(Clone, Debug, Default)]
pub struct Lag {
    pub entries: Vec<Tangential>,
    /// The scheme's `z` (one per node) and `tau` (s): `v = (x - z) / tau`.
    pub z: Vec<Vector3<f64>>,
    pub tau: f64,
}

/// `f0` of ipctk's smoothed friction, from the squared slip `y2 = |u|^2`: `y` above `eps_v`, the
/// cubic below. At `y2 = 0` the cubic's `y^3` term (whose value and first two derivatives vanish there)
/// is dropped, so dual numbers never take the square root of zero.
#[inline]
pub fn f0<T: Scalar>(y2: T, eps_v: f64) -> T {
    let r = y2.re();
    if r >= eps_v * eps_v {
        y2.sqrt()
    } else if r == 0.0 {
        y2 / eps_v + eps_v / 3.0
    } else {
        let y = y2.sqrt();
        y2 * (-(y / (3.0 * eps_v)) + 1.0) / eps_v + eps_v / 3.0
    }
}

/// The friction energy of one lagged contact with cloth positions `xs` (the first `t.k`), `z` the
/// scheme's offsets of those nodes.
#[inline]
pub fn contact_energy<T: Scalar>(
    t: &Tangential,
    xs: &[Vector3<T>; 3],
    z: &[Vector3<f64>; 3],
    tau: f64,
    eps_v: f64,
) -> T {
    let mut v = -t.obstacle_velocity.map(T::from);
    for a in 0..t.k {
        v += (xs[a] - z[a].map(T::from)) * T::from(t.coefficients[a] / tau);
    }
    let n = t.normal.map(T::from);
    let u = v - n * n.dot(&v);
    f0(u.norm_squared(), eps_v) * (t.scale * tau)
}

/// Lags friction over the collisions `cols` at `x`: for each collision with an obstacle whose `mu > 0`
/// (nearly parallel edge pairs skipped, as ipctk skips them), its normal force at `kappa`, its tangent
/// plane, contact point and the obstacle's velocity there (from the obstacle's motion: the material
/// point's `(p(t_end) - sum w_j p(t_j)) / tau`, the scheme's own velocity formula).
#[allow(clippy::too_many_arguments)]
pub(crate) fn lag_friction(
    cols: &[Collision],
    x: &[Vector3<f64>],
    obstacles: &[Obstacle],
    points: impl Fn(&Collision) -> ObstaclePoints + Sync,
    s: f64,
    kappa: f64,
    params: &ContactParams,
    t_start_end: (f64, f64),
    z_times: &[(f64, f64)],
    tau: f64,
) -> Vec<Tangential> {
    let (t_start, t_end) = t_start_end;
    let t_s = t_start + s * (t_end - t_start);
    cols.par_iter()
        .filter_map(|c| {
            let o = &obstacles[c.obstacle as usize];
            if o.friction == 0.0 {
                return None;
            }
            let pts = points(c);
            let op = pts.at(s, c.kind.obstacle_len());
            let k = c.kind.cloth_len();
            let xs: [Vector3<f64>; 3] = std::array::from_fn(|a| {
                if a < k {
                    x[c.cloth[a] as usize]
                } else {
                    Vector3::zeros()
                }
            });
            if let Kind::EdgeEdge(_) = c.kind
                && edge_edge_cross_sq(&xs[0], &xs[1], &op[0], &op[1]) < c.eps_x
            {
                return None;
            }
            // the velocity of a material point of the obstacle that is at `p` now
            let velocity = |p: Vector3<f64>| -> Vector3<f64> {
                let m = o.material_point(p, t_s);
                let mut z = Vector3::zeros();
                for &(w, t) in z_times {
                    z += o.motion.position(m, t) * w;
                }
                (o.motion.position(m, t_end) - z) / tau
            };
            let (d2, _) = crate::collision::distance_sq(c.kind, &xs, &op, pts.radius);
            let force = params.barrier.force_magnitude(d2, kappa);
            let (coefficients, normal, contact) = contact_geometry(c.kind, &xs, &op, pts.radius)?;
            Some(Tangential {
                cloth: c.cloth,
                k,
                coefficients,
                normal,
                obstacle_velocity: velocity(contact),
                scale: c.weight * o.friction * force,
                host: c.host,
                slots: c.slots,
            })
        })
        .collect()
}

/// The cloth's coefficients in the contact point, the contact normal (unit) and the obstacle's contact
/// point, of a collision at cloth points `xs` and obstacle points `op`. `None` for a degenerate normal.
fn contact_geometry(
    kind: Kind,
    xs: &[Vector3<f64>; 3],
    op: &[Vector3<f64>; 3],
    radius: f64,
) -> Option<([f64; 3], Vector3<f64>, Vector3<f64>)> {
    let unit = |v: Vector3<f64>| {
        let n = v.norm();
        (n > 0.0 && n.is_finite()).then(|| v / n)
    };
    // the barycentric coordinates of the projection of `p` on the plane of `t`
    let bary = |p: &Vector3<f64>, t: [&Vector3<f64>; 3]| -> [f64; 3] {
        let (e1, e2, q) = (t[1] - t[0], t[2] - t[0], p - t[0]);
        let (a, b, c, d, e) = (
            e1.dot(&e1),
            e1.dot(&e2),
            e2.dot(&e2),
            e1.dot(&q),
            e2.dot(&q),
        );
        let det = a * c - b * b;
        let (u, v) = ((c * d - b * e) / det, (a * e - b * d) / det);
        [1.0 - u - v, u, v]
    };
    let param = |p: &Vector3<f64>, e0: &Vector3<f64>, e1: &Vector3<f64>| {
        let e = e1 - e0;
        e.dot(&(p - e0)) / e.norm_squared()
    };
    Some(match kind {
        Kind::PointPlane => {
            let n = unit(op[1])?;
            let contact = xs[0] - n * (xs[0] - op[0]).dot(&n);
            ([1.0, 0.0, 0.0], n, contact)
        }
        Kind::PointSphere => {
            let n = unit(xs[0] - op[0])?;
            ([1.0, 0.0, 0.0], n, op[0] + n * radius)
        }
        Kind::VertexFace => {
            let n = unit((op[1] - op[0]).cross(&(op[2] - op[0])))?;
            let b = bary(&xs[0], [&op[0], &op[1], &op[2]]);
            let contact = op[0] * b[0] + op[1] * b[1] + op[2] * b[2];
            ([1.0, 0.0, 0.0], n, contact)
        }
        Kind::VertexEdge => {
            let a = param(&xs[0], &op[0], &op[1]);
            let contact = op[0] + (op[1] - op[0]) * a;
            ([1.0, 0.0, 0.0], unit(xs[0] - contact)?, contact)
        }
        Kind::VertexVertex => ([1.0, 0.0, 0.0], unit(xs[0] - op[0])?, op[0]),
        Kind::FaceVertex => {
            let n = unit((xs[1] - xs[0]).cross(&(xs[2] - xs[0])))?;
            (bary(&op[0], [&xs[0], &xs[1], &xs[2]]), n, op[0])
        }
        Kind::EdgeVertex => {
            let a = param(&op[0], &xs[0], &xs[1]);
            let on = xs[0] + (xs[1] - xs[0]) * a;
            ([1.0 - a, a, 0.0], unit(on - op[0])?, op[0])
        }
        Kind::EdgeEdge(_) => {
            // the closest points of the two lines
            let (u, v, w) = (xs[1] - xs[0], op[1] - op[0], xs[0] - op[0]);
            let (a, b, c, d, e) = (u.dot(&u), u.dot(&v), v.dot(&v), u.dot(&w), v.dot(&w));
            let det = a * c - b * b;
            let (sa, sb) = ((b * e - c * d) / det, (a * e - b * d) / det);
            let n = unit(u.cross(&v))?;
            ([1.0 - sa, sa, 0.0], n, op[0] + v * sb)
        }
    })
}

/// The friction term of a model: lagged contacts (set by the contact barrier at each step's start and
/// re-lag) summed as [`contact_energy`]. A dissipation potential ([`Energy::is_dissipative`]): minimised
/// with the step's other terms, not counted as stored energy. Derivatives are AD of the one generic
/// energy; each contact's Hessian is projected to positive semi-definite (its `f1 / y` part is
/// indefinite), as IPC projects it.
pub struct FrictionTerm {
    cloth: Arc<Cloth>,
    lag: Arc<RwLock<Lag>>,
    eps_v: f64,
    projection: Projection,
}

impl std::fmt::Debug for FrictionTerm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrictionTerm")
            .field("eps_v", &self.eps_v)
            .field(
                "lagged",
                &self.lag.read().map(|l| l.entries.len()).unwrap_or(0),
            )
            .finish()
    }
}

/// One lagged contact's derivatives in its local DOFs.
struct Local {
    energy: f64,
    gradient: [f64; 9],
    hessian: [[f64; 9]; 9],
}

impl FrictionTerm {
    pub(crate) fn new(
        cloth: Arc<Cloth>,
        lag: Arc<RwLock<Lag>>,
        eps_v: f64,
        projection: Projection,
    ) -> FrictionTerm {
        FrictionTerm {
            cloth,
            lag,
            eps_v,
            projection,
        }
    }

    /// The lagged contacts of the current step.
    pub fn lagged(&self) -> Vec<Tangential> {
        self.lag.read().expect("friction lag").entries.clone()
    }

    fn local(&self, t: &Tangential, x: &[Vector3<f64>], lag: &Lag, order: u8) -> Local {
        let xs: [Vector3<f64>; 3] = std::array::from_fn(|a| {
            if a < t.k {
                x[t.cloth[a] as usize]
            } else {
                Vector3::zeros()
            }
        });
        let z: [Vector3<f64>; 3] = std::array::from_fn(|a| {
            if a < t.k {
                lag.z.get(t.cloth[a] as usize).copied().unwrap_or_default()
            } else {
                Vector3::zeros()
            }
        });
        let mut out = Local {
            energy: 0.0,
            gradient: [0.0; 9],
            hessian: [[0.0; 9]; 9],
        };
        if order == 0 {
            out.energy = contact_energy(t, &xs, &z, lag.tau, self.eps_v);
            return out;
        }
        macro_rules! ad {
            ($m:literal) => {{
                let flat = SVector::<f64, $m>::from_fn(|i, _| xs[i / 3][i % 3]);
                let (value, g, h) = num_dual::hessian(
                    |y: SVector<Dual2SVec64<$m>, $m>| {
                        let ys: [Vector3<Dual2SVec64<$m>>; 3] = std::array::from_fn(|a| {
                            if 3 * a < $m {
                                Vector3::new(y[3 * a], y[3 * a + 1], y[3 * a + 2])
                            } else {
                                Vector3::zeros()
                            }
                        });
                        contact_energy(t, &ys, &z, lag.tau, self.eps_v)
                    },
                    &flat,
                );
                out.energy = value;
                for i in 0..$m {
                    out.gradient[i] = g[i];
                    for j in 0..$m {
                        out.hessian[i][j] = h[(i, j)];
                    }
                }
            }};
        }
        match t.k {
            1 => ad!(3),
            2 => ad!(6),
            _ => ad!(9),
        }
        out
    }

    fn check(&self, x: &[Vector3<f64>]) -> Result<(), EvalError> {
        if x.len() < self.cloth.num_vertices {
            return Err(EvalError::TooFewVertices {
                term: FRICTION,
                needed_max: self.cloth.num_vertices as u32 - 1,
                found: x.len(),
            });
        }
        Ok(())
    }

    fn non_finite(t: &Tangential, what: Quantity) -> EvalError {
        EvalError::NonFinite {
            term: FRICTION,
            element: t.host as usize,
            vertices: t.cloth[..t.k].to_vec(),
            what,
        }
    }
}

impl Energy for FrictionTerm {
    fn name(&self) -> &'static str {
        FRICTION
    }

    fn method(&self) -> Method {
        Method::Ad
    }

    fn is_internal(&self) -> bool {
        false
    }

    fn is_dissipative(&self) -> bool {
        true
    }

    fn num_elements(&self) -> usize {
        self.cloth.num_stencils()
    }

    fn stencil_len(&self) -> usize {
        self.cloth.stencil_len
    }

    fn element_vertices(&self, e: usize, out: &mut [u32]) {
        assert_eq!(
            out.len(),
            self.cloth.stencil_len,
            "element_vertices: stencil length"
        );
        let s = self.cloth.stencil(e);
        out.copy_from_slice(&s[..self.cloth.stencil_len]);
    }

    fn value(&self, x: &[Vector3<f64>]) -> Result<f64, EvalError> {
        self.check(x)?;
        let lag = self.lag.read().expect("friction lag");
        let values: Vec<f64> = lag
            .entries
            .par_iter()
            .with_min_len(64)
            .map(|t| self.local(t, x, &lag, 0).energy)
            .collect();
        let mut e = 0.0;
        for (t, v) in lag.entries.iter().zip(values) {
            if !v.is_finite() {
                return Err(FrictionTerm::non_finite(t, Quantity::Energy));
            }
            e += v;
        }
        Ok(e)
    }

    fn add_gradient(&self, x: &[Vector3<f64>], gradient: &mut [f64]) -> Result<f64, EvalError> {
        self.check(x)?;
        let lag = self.lag.read().expect("friction lag");
        let locals: Vec<Local> = lag
            .entries
            .par_iter()
            .with_min_len(64)
            .map(|t| self.local(t, x, &lag, 1))
            .collect();
        let mut e = 0.0;
        for (t, l) in lag.entries.iter().zip(&locals) {
            if !l.energy.is_finite() {
                return Err(FrictionTerm::non_finite(t, Quantity::Energy));
            }
            e += l.energy;
            for a in 0..t.k {
                for i in 0..3 {
                    let v = l.gradient[3 * a + i];
                    if !v.is_finite() {
                        return Err(FrictionTerm::non_finite(t, Quantity::Gradient));
                    }
                    gradient[3 * t.cloth[a] as usize + i] += v;
                }
            }
        }
        Ok(e)
    }

    fn add_hessian(
        &self,
        x: &[Vector3<f64>],
        gradient: &mut [f64],
        mut hessian: HessianSink<'_>,
        projection: Projection,
    ) -> Result<TermStats, EvalError> {
        self.check(x)?;
        // the contact model's own projection, whatever Newton asks of the elastic terms
        let _ = projection;
        let projection = match self.projection {
            Projection::OutOfPlane => Projection::Abs,
            p => p,
        };
        let lag = self.lag.read().expect("friction lag");
        let locals: Vec<Local> = lag
            .entries
            .par_iter()
            .with_min_len(64)
            .map(|t| self.local(t, x, &lag, 2))
            .collect();
        let mut stats = TermStats::default();
        for (t, l) in lag.entries.iter().zip(&locals) {
            if !l.energy.is_finite() {
                return Err(FrictionTerm::non_finite(t, Quantity::Energy));
            }
            stats.energy += l.energy;
            let k = t.k;
            for a in 0..k {
                for i in 0..3 {
                    gradient[3 * t.cloth[a] as usize + i] += l.gradient[3 * a + i];
                }
            }
            let mut blocks: [[Matrix3<f64>; 3]; 3] = std::array::from_fn(|a| {
                std::array::from_fn(|b| {
                    if a < k && b < k {
                        Matrix3::from_fn(|i, j| l.hessian[3 * a + i][3 * b + j])
                    } else {
                        Matrix3::zeros()
                    }
                })
            });
            if blocks
                .iter()
                .flatten()
                .any(|b| b.iter().any(|v| !v.is_finite()))
            {
                return Err(FrictionTerm::non_finite(t, Quantity::Hessian));
            }
            if crate::term::project_blocks(&mut blocks, k, projection) {
                stats.projected += 1;
            }
            let host = t.host as usize;
            match self.cloth.stencil_len {
                1 => hessian.scatter::<1>(host, &[t.cloth[0]], &[[blocks[0][0]]]),
                _ => {
                    let mut h = [[Matrix3::zeros(); 3]; 3];
                    for a in 0..k {
                        for b in 0..k {
                            h[t.slots[a] as usize][t.slots[b] as usize] = blocks[a][b];
                        }
                    }
                    hessian.scatter::<3>(host, &self.cloth.faces[host], &h);
                }
            }
        }
        Ok(stats)
    }

    fn element_derivatives(
        &self,
        e: usize,
        x: &[Vector3<f64>],
        gradient: &mut [f64],
        hessian: &mut [f64],
    ) -> Result<f64, EvalError> {
        self.check(x)?;
        let n = self.cloth.stencil_len;
        if gradient.len() != 3 * n || hessian.len() != 9 * n * n {
            return Err(EvalError::LengthMismatch {
                term: FRICTION,
                what: "element derivatives",
                expected: 3 * n,
                found: gradient.len(),
            });
        }
        gradient.fill(0.0);
        hessian.fill(0.0);
        let lag = self.lag.read().expect("friction lag");
        let mut energy = 0.0;
        for t in lag.entries.iter().filter(|t| t.host as usize == e) {
            let l = self.local(t, x, &lag, 2);
            energy += l.energy;
            for a in 0..t.k {
                let sa = t.slots[a] as usize;
                for i in 0..3 {
                    gradient[3 * sa + i] += l.gradient[3 * a + i];
                    for b in 0..t.k {
                        let sb = t.slots[b] as usize;
                        for j in 0..3 {
                            hessian[(3 * sa + i) * 3 * n + 3 * sb + j] +=
                                l.hessian[3 * a + i][3 * b + j];
                        }
                    }
                }
            }
        }
        Ok(energy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f0_is_ipcs_smoothed_speed_and_c1_at_eps() {
        let eps = 1e-3;
        assert_eq!(f0(0.0, eps), eps / 3.0);
        let y: f64 = 0.4e-3;
        let expected = y * y * (1.0 - y / (3.0 * eps)) / eps + eps / 3.0;
        assert!((f0(y * y, eps) - expected).abs() < 1e-18);
        assert!((f0(eps * eps, eps) - eps).abs() < 1e-18);
        assert!((f0((2.0 * eps) * (2.0 * eps), eps) - 2.0 * eps).abs() < 1e-18);
        // value and slope continuous at eps: the slope just below is 1, the kinetic slope above
        let d = 1e-6;
        let (a, b) = (f0((eps * (1.0 - d)).powi(2), eps), f0(eps * eps, eps));
        let slope = (b - a) / (eps * d);
        assert!((slope - 1.0).abs() < 1e-5, "slope below eps: {slope}");
        // and f0 >= y everywhere below (the smoothing adds dissipation, never removes it)
        for k in 0..=100 {
            let y = eps * k as f64 / 100.0;
            assert!(f0(y * y, eps) >= y - 1e-18, "f0({y}) below y");
        }
    }
}
