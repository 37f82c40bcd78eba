//! [`ContactBarrier`]: the contact term of a model, the barrier summed over the collisions found at the
//! state, and the state-dependent side Newton asks (step bounds, the obstacles' motion, the stiffness,
//! friction's lagging).

use std::sync::atomic::{AtomicU64, Ordering as AtomicOrdering};
use std::sync::{Arc, Mutex, RwLock};

use drape_forces::{
    ActiveSetStats, Energy, EvalError, HessianSink, Method, Projection, Quantity, StateDependent,
    Stencil, StepStart, SupportedStencil, TermStats,
};
use drape_mesh::TriMesh;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::barrier::{BarrierParams, initial_stiffness, updated_stiffness};
use crate::broad::{Aabb, Bvh};
use crate::ccd;
use crate::cloth::Cloth;
use crate::collision::{
    Collision, EdgeEdgeTypeKey, Kind, Local, ObstaclePoints, classify_edge_edge,
    classify_point_triangle, derivatives, distance_sq,
};
use crate::distance::{
    EdgeEdgeType, PointTriangleType, edge_edge_cross_sq, edge_edge_mollifier_threshold,
};
use crate::error::ContactError;
use crate::friction::{FrictionTerm, Lag, lag_friction};
use crate::obstacle::{Obstacle, Placed, Shape};

/// How the barrier's stiffness kappa is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stiffness {
    /// IPC's: at the first iterate of the first step with collisions, the value that balances the
    /// barrier's gradient against the rest of the step's forces, clamped into `[kappa_min, kappa_max]`
    /// (IPC's mass-based bounds with the masses times the step's [`StepStart::inertia`], drape's potential
    /// being IPC's over `h^2`), then carried from step to step; doubled (up to `kappa_max`) while the
    /// smallest distance is tiny and still falling ([`crate::barrier::initial_stiffness`],
    /// docs/contact.md, "Stiffness").
    Auto,
    /// A fixed kappa (> 0).
    Fixed(f64),
}

/// The contact model's parameters (`[contact]` in a scene).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams {
    /// The activation distance and the thickness.
    pub barrier: BarrierParams,
    /// The barrier's stiffness.
    pub stiffness: Stiffness,
    /// Friction's smoothing speed `eps_v` (m/s, > 0): slips slower than this are smoothed from static to
    /// kinetic friction.
    pub friction_velocity: f64,
    /// Lagged friction solves per step (>= 1; IPC and C-IPC use 1).
    pub friction_iterations: usize,
    /// How each collision's (and lagged contact's) Hessian is made positive semi-definite: a property
    /// of the contact model, whatever Newton does with the elastic terms. [`Projection::Clamp`] by
    /// default, as IPC projects every barrier Hessian (measured on a cloth dropped on a sphere, 32^2
    /// cells: 19.1 Newton iterations a step clamped, 25.6 raw, with 3 and 11 unconverged steps of 60);
    /// [`Projection::None`] gives the exact Hessian, for comparisons.
    pub projection: Projection,
}

impl ContactParams {
    /// Parameters with activation distance `dhat` (m), thickness 0, automatic stiffness, `eps_v = 1e-3`
    /// m/s and one friction solve per step.
    pub fn new(dhat: f64) -> ContactParams {
        ContactParams {
            barrier: BarrierParams {
                dhat,
                thickness: 0.0,
            },
            stiffness: Stiffness::Auto,
            friction_velocity: 1e-3,
            friction_iterations: 1,
            projection: Projection::Clamp,
        }
    }

    fn validate(&self) -> Result<(), ContactError> {
        let bad = |what: &str, reason: String| {
            Err(ContactError::Invalid {
                what: what.into(),
                reason,
            })
        };
        let b = self.barrier;
        if !(b.dhat.is_finite() && b.dhat > 0.0) {
            return bad(
                "contact distance",
                format!("{}: give a distance > 0 (m)", b.dhat),
            );
        }
        if !(b.thickness.is_finite() && b.thickness >= 0.0) {
            return bad(
                "contact thickness",
                format!("{}: give a thickness >= 0 (m)", b.thickness),
            );
        }
        if let Stiffness::Fixed(k) = self.stiffness
            && !(k.is_finite() && k > 0.0)
        {
            return bad(
                "contact stiffness",
                format!("{k}: give a stiffness > 0 or \"auto\""),
            );
        }
        if !(self.friction_velocity.is_finite() && self.friction_velocity > 0.0) {
            return bad(
                "friction velocity",
                format!("{}: give a speed > 0 (m/s)", self.friction_velocity),
            );
        }
        if self.friction_iterations == 0 {
            return bad("friction iterations", "0: give 1 or more".into());
        }
        Ok(())
    }
}

/// The name of the contact term in reports and `term=` selections.
pub const CONTACT: &str = "contact";

/// An obstacle's geometry over the current step: at its start (motion parameter `s = 0`) and end
/// (`s = 1`), with a mesh obstacle's primitives in BVHs whose boxes cover the whole step's motion,
/// inflated by the barrier's reach.
#[derive(Debug)]
struct Placement {
    start: Placed,
    end: Placed,
    bvh: Option<MeshBvh>,
}

#[derive(Debug)]
struct MeshBvh {
    faces: Bvh,
    edges: Bvh,
    vertices: Bvh,
}

/// Candidate pairs between the cloth and the mesh obstacles, valid for every state that keeps each
/// cloth vertex inside its coverage box.
#[derive(Debug, Default)]
struct Candidates {
    coverage: Vec<Aabb>,
    /// (cloth vertex, obstacle, obstacle triangle)
    vf: Vec<[u32; 3]>,
    /// (cloth edge, obstacle, obstacle edge)
    ee: Vec<[u32; 3]>,
    /// (cloth triangle, obstacle, obstacle vertex)
    fv: Vec<[u32; 3]>,
}

impl Candidates {
    /// Whether every one of the `n` cloth vertices of `x` is inside its box (an empty cache covers
    /// nothing).
    fn covers(&self, x: &[Vector3<f64>], n: usize) -> bool {
        self.coverage.len() == n
            && self
                .coverage
                .iter()
                .zip(x)
                .all(|(b, p)| b.contains(&Aabb::point(p)))
    }
}

/// The contact barrier of a model: `kappa sum_k w_k m_k b(d_k^2 - xi^2, x_hat)` over the collisions
/// between the cloth and the obstacles at the state (docs/contact.md has the formulas and ipctk's
/// conventions it follows). A state-dependent term ([`StateDependent`]): its collisions are found
/// afresh at every evaluation, its Hessian pattern is its coupling stencils (the cloth's vertices, or its
/// triangles once a mesh obstacle exists), it bounds every Newton step by continuous collision detection,
/// it moves scripted obstacles within the step, and it lags friction ([`FrictionTerm`]).
///
/// Derivatives are automatic differentiation of one generic per-collision energy
/// ([`crate::collision::unit_energy`]); each collision's Hessian is projected to positive
/// semi-definite as [`ContactParams::projection`] says (clamped by default, as IPC projects every
/// barrier Hessian: its indefinite part is the barrier's slope times the distance's curvature),
/// whatever projection the caller asks of the elastic terms; `element_derivatives` is always exact.
pub struct ContactBarrier {
    cloth: Arc<Cloth>,
    obstacles: Arc<[Obstacle]>,
    params: ContactParams,
    place: Vec<Placement>,
    /// The step's start and end times (s).
    t_start: f64,
    t_end: f64,
    /// The committed motion parameter, the one evaluations use (a line search's trial), and where the
    /// current part of the motion goes (1, or less while the integrator makes the motion in increments).
    s: f64,
    s_trial: f64,
    s_target: f64,
    kappa: f64,
    kappa_max: f64,
    /// The step's mass weight in IPC's scaling ([`StepStart::inertia`], 1 for a static increment): IPC's
    /// kappa bounds, written for a potential whose mass term has weight 1, take the masses times it.
    inertia_scale: f64,
    /// Whether the automatic kappa has been balanced against the other forces (at the first iterate of
    /// the first step with collisions); from then on only IPC's doubling changes it.
    kappa_balanced: bool,
    bbox_diagonal: f64,
    stats: ActiveSetStats,
    previous_min_d2: f64,
    cache: Mutex<Candidates>,
    /// Friction's lagged data, which the friction term reads.
    lag: Arc<RwLock<Lag>>,
    /// The step's start state (for lagging friction once the stiffness is set) and velocity map.
    step_start: Option<StepRecord>,
    relags_left: usize,
}

#[derive(Debug)]
struct StepRecord {
    x: Vec<Vector3<f64>>,
    z: Vec<Vector3<f64>>,
    z_times: Vec<(f64, f64)>,
    tau: f64,
    dynamic: bool,
}

impl std::fmt::Debug for ContactBarrier {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ContactBarrier")
            .field(
                "obstacles",
                &self.obstacles.iter().map(|o| &o.name).collect::<Vec<_>>(),
            )
            .field("params", &self.params)
            .field("kappa", &self.kappa)
            .field("s", &self.s)
            .finish_non_exhaustive()
    }
}

/// Builds the contact terms of a cloth `mesh` (vertex masses `masses`, kg) against `obstacles`: the barrier, and the friction term when an obstacle has `friction >
/// 0`. Both go into the model's potential (the barrier first).
///
/// # Errors
/// [`ContactError::Invalid`] for impossible parameters or no obstacle.
pub fn contact_terms(
    mesh: &TriMesh,
    masses: &[f64],
    obstacles: Vec<Obstacle>,
    params: ContactParams,
) -> Result<(ContactBarrier, Option<FrictionTerm>), ContactError> {
    params.validate()?;
    if obstacles.is_empty() {
        return Err(ContactError::Invalid {
            what: "contact".into(),
            reason: "no obstacle to act on: give at least one obstacle".into(),
        });
    }
    let faces_as_stencils = obstacles.iter().any(|o| matches!(o.shape, Shape::Mesh(_)));
    let cloth = Arc::new(Cloth::new(mesh, masses, faces_as_stencils));
    let obstacles: Arc<[Obstacle]> = obstacles.into();
    let lag = Arc::new(RwLock::new(Lag::default()));
    let friction = obstacles.iter().any(|o| o.friction > 0.0).then(|| {
        FrictionTerm::new(
            cloth.clone(),
            lag.clone(),
            params.friction_velocity,
            params.projection,
        )
    });
    let mut barrier = ContactBarrier {
        cloth,
        obstacles,
        params,
        place: Vec::new(),
        t_start: 0.0,
        t_end: 0.0,
        s: 1.0,
        s_trial: 1.0,
        s_target: 1.0,
        kappa: match params.stiffness {
            Stiffness::Fixed(k) => k,
            Stiffness::Auto => 0.0,
        },
        kappa_max: f64::INFINITY,
        inertia_scale: 1.0,
        kappa_balanced: false,
        bbox_diagonal: 0.0,
        stats: ActiveSetStats {
            active: 0,
            max_active: 0,
            min_distance: f64::INFINITY,
            stiffness: 0.0,
            stiffness_updates: 0,
        },
        previous_min_d2: f64::INFINITY,
        cache: Mutex::new(Candidates::default()),
        lag,
        step_start: None,
        relags_left: 0,
    };
    barrier.place_at(0.0, 0.0);
    barrier.bbox_diagonal = barrier.scene_diagonal(mesh.positions());
    if barrier.params.stiffness == Stiffness::Auto {
        // until a step sets it from the gradients: kappa_min, as IPC starts
        let (kmin, kmax) = initial_stiffness(
            &barrier.params.barrier,
            barrier.bbox_diagonal,
            barrier.cloth.average_mass.max(f64::MIN_POSITIVE),
            0.0,
            0.0,
        );
        barrier.kappa = kmin;
        barrier.kappa_max = kmax;
    }
    barrier.stats.stiffness = barrier.kappa;
    Ok((barrier, friction))
}

impl ContactBarrier {
    /// The obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The parameters.
    pub fn params(&self) -> &ContactParams {
        &self.params
    }

    /// The current barrier stiffness kappa.
    pub fn stiffness(&self) -> f64 {
        self.kappa
    }

    /// Sets a fixed stiffness (for comparisons at a given kappa, as ipctk's `BarrierPotential(dhat,
    /// kappa)`); an automatic stiffness is set again by the next step.
    pub fn set_stiffness(&mut self, kappa: f64) {
        self.kappa = kappa;
    }

    /// The collisions at `x` with the obstacles where they are now, in the term's fixed order, as
    /// `(kind name, obstacle, cloth nodes, squared distance)`: for reports and comparisons.
    ///
    /// # Errors
    /// [`EvalError::Inadmissible`] when a pair is at or inside the thickness.
    #[allow(clippy::type_complexity)] // (kind, first cloth primitive, stencil, distance), documented above
    pub fn collisions_at(
        &self,
        x: &[Vector3<f64>],
    ) -> Result<Vec<(&'static str, u32, Vec<u32>, f64)>, EvalError> {
        let cols = self.collisions(x, self.s_trial)?;
        Ok(cols
            .iter()
            .map(|c| {
                let cloth = c.cloth[..c.kind.cloth_len()].to_vec();
                (
                    c.kind.name(),
                    c.obstacle,
                    cloth,
                    self.distance2(c, x, self.s_trial),
                )
            })
            .collect())
    }

    /// The number of cloth vertices.
    pub fn num_cloth_vertices(&self) -> usize {
        self.cloth.num_vertices
    }

    /// Columns of the unprojected Hessian at `x` for the DOFs of `vertices`: for each `(v, k)`, the
    /// entries `((u, c), d^2 E / dx_{u,c} dx_{v,k})` of every node `u` sharing a collision with `v`
    /// (summed over collisions, ascending). For the derivative check.
    ///
    /// # Errors
    /// As [`Energy::value`].
    #[allow(clippy::type_complexity)]
    pub fn hessian_columns(
        &self,
        x: &[Vector3<f64>],
        vertices: &[u32],
    ) -> Result<std::collections::BTreeMap<(u32, usize), Vec<((u32, u8), f64)>>, EvalError> {
        use std::collections::BTreeMap;
        let cols = self.collisions(x, self.s_trial)?;
        let locals = self.locals(&cols, x, 2);
        let wanted: std::collections::BTreeSet<u32> = vertices.iter().copied().collect();
        let mut acc: BTreeMap<(u32, usize), BTreeMap<(u32, u8), f64>> = BTreeMap::new();
        for &v in vertices {
            for k in 0..3 {
                acc.entry((v, k)).or_default();
            }
        }
        for (c, l) in cols.iter().zip(&locals) {
            let kc = c.kind.cloth_len();
            for b in 0..kc {
                let v = c.cloth[b];
                if !wanted.contains(&v) {
                    continue;
                }
                for k in 0..3 {
                    let col = acc.entry((v, k)).or_default();
                    for a in 0..kc {
                        for i in 0..3 {
                            *col.entry((c.cloth[a], i as u8)).or_insert(0.0) +=
                                l.hessian[3 * a + i][3 * b + k];
                        }
                    }
                }
            }
        }
        Ok(acc
            .into_iter()
            .map(|(key, col)| (key, col.into_iter().collect()))
            .collect())
    }

    /// The largest `|H_c - H_c^T|_F / |H_c|_F` over the collisions' AD Hessians at `x`.
    ///
    /// # Errors
    /// As [`Energy::value`].
    pub fn hessian_asymmetry(&self, x: &[Vector3<f64>]) -> Result<f64, EvalError> {
        let cols = self.collisions(x, self.s_trial)?;
        let locals = self.locals(&cols, x, 2);
        Ok(cols
            .iter()
            .zip(&locals)
            .map(|(c, l)| {
                let m = 3 * c.kind.cloth_len();
                let (mut diff, mut norm) = (0.0, 0.0);
                for i in 0..m {
                    for j in 0..m {
                        diff += (l.hessian[i][j] - l.hessian[j][i]).powi(2);
                        norm += l.hessian[i][j].powi(2);
                    }
                }
                if norm > 0.0 {
                    (diff / norm).sqrt()
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max))
    }

    /// [`StateDependent::carry`] against the moving mesh obstacles: each free vertex met by an obstacle
    /// triangle on its way (at half the activation distance) rides on with the triangle's motion from
    /// there; an earlier meeting found in `carried` (planes, spheres) stands.
    fn carry_by_meshes(
        &self,
        x_n: &[Vector3<f64>],
        guess: &[Vector3<f64>],
        free: &[bool],
        carried: &mut [Option<(f64, Vector3<f64>)>],
    ) {
        let (xi, dhat) = (self.params.barrier.thickness, self.params.barrier.dhat);
        let (s0, s1) = (self.s, self.s_target);
        let cand = self.swept_candidates(x_n, guess);
        let at = |k: u32, v: u32, s: f64| self.mesh_vertex_at(k, v, s);
        let meetings: Vec<Option<(u32, f64, Vector3<f64>)>> = cand
            .vf
            .par_iter()
            .with_min_len(256)
            .map(|&[v, k, f]| {
                if !free[v as usize] || !self.obstacles[k as usize].moves() {
                    return None;
                }
                let Shape::Mesh(m) = &self.obstacles[k as usize].shape else {
                    return None;
                };
                let tri = m.triangles()[f as usize];
                let t0: [Vector3<f64>; 3] = std::array::from_fn(|i| at(k, tri[i], s0));
                let t1: [Vector3<f64>; 3] = std::array::from_fn(|i| at(k, tri[i], s1));
                let (p0, p1) = (x_n[v as usize], guess[v as usize]);
                let (_, d2) = classify_point_triangle(&p0, [&t0[0], &t0[1], &t0[2]]);
                let g0 = d2.sqrt() - xi;
                let tau = if g0 <= 0.5 * dhat {
                    Some(0.0)
                } else {
                    ccd::point_triangle_closing(
                        &p0,
                        [&t0[0], &t0[1], &t0[2]],
                        &p1,
                        [&t1[0], &t1[1], &t1[2]],
                        xi,
                        1.0,
                        1.0 - 0.5 * dhat / g0,
                    )
                }?;
                // the triangle's motion from tau to the end, at the point it meets (barycentric weights
                // of the meeting point's projection, clamped onto the triangle)
                let p = p0 + (p1 - p0) * tau;
                let tt: [Vector3<f64>; 3] =
                    std::array::from_fn(|i| at(k, tri[i], s0 + tau * (s1 - s0)));
                let w = clamped_barycentric(&p, &tt);
                let shift = (0..3).map(|i| (t1[i] - tt[i]) * w[i]).sum::<Vector3<f64>>();
                Some((v, tau, p + shift))
            })
            .collect();
        for (v, tau, q) in meetings.into_iter().flatten() {
            let slot = &mut carried[v as usize];
            if slot.is_none_or(|(b, _)| tau < b) {
                *slot = Some((tau, q));
            }
        }
        // Every node of a pair already in contact with a moving mesh obstacle (an edge against its edge,
        // a triangle against its vertex, not only a vertex against its face) rides with it from the start,
        // so that the pairs in contact keep their distance and the cloth's edges that wrap the obstacle's
        // edges are not pulled through them.
        let Ok(cols) = self.collisions(x_n, s0) else {
            return;
        };
        for c in cols {
            if !self.obstacles[c.obstacle as usize].moves() || c.kind.obstacle_len() == 0 {
                continue;
            }
            let pts = self.obstacle_points(&c);
            // the obstacle's displacement from s0 to s1 at its first point (rigid translation exactly;
            // a rotation to first order)
            let shift = (pts.end[0] - pts.start[0]) * (s1 - s0);
            for &v in &c.cloth[..c.kind.cloth_len()] {
                let v = v as usize;
                if free[v] && carried[v].is_none_or(|(b, _)| b > 0.0) {
                    carried[v] = Some((0.0, x_n[v] + shift));
                }
            }
        }
    }

    /// The CCD step bound of the mesh obstacles' pairs along `x + t dx` (the geometry `moving` or not),
    /// each pair closing at most the share `eta` of its gap ([`ccd::CONSERVATIVE_RESCALING`] for Newton's
    /// steps); the candidates found for the path are kept for the evaluations on it.
    fn mesh_step_bound(
        &self,
        x: &[Vector3<f64>],
        dx: &[Vector3<f64>],
        moving: bool,
        eta: f64,
    ) -> f64 {
        let cloth = &self.cloth;
        let n = cloth.num_vertices;
        let xi = self.params.barrier.thickness;
        let (s0, s1) = (self.s, if moving { self.s_target } else { self.s });
        let end: Vec<Vector3<f64>> = (0..n).map(|v| x[v] + dx[v]).collect();
        let cand = self.swept_candidates(x, &end);
        let at = |k: u32, v: u32, s: f64| self.mesh_vertex_at(k, v, s);
        let mesh_of = |k: u32| self.mesh_of(k);
        // the smallest bound so far, shared by every pair as its t_max: a pair whose own time is later
        // stops as soon as it passes it. The minimum is the same for any order and thread count (a pair's
        // time does not depend on its t_max, only whether it is reported), so results stay bit-identical.
        // Non-negative f64 order as their bits do.
        let best = AtomicU64::new(1.0f64.to_bits());
        let t_max = || f64::from_bits(best.load(AtomicOrdering::Relaxed));
        let report = |t: Option<f64>| {
            if let Some(t) = t {
                best.fetch_min(t.max(0.0).to_bits(), AtomicOrdering::Relaxed);
            }
        };
        cand.vf.par_iter().with_min_len(256).for_each(|&[v, k, f]| {
            let tri = mesh_of(k).triangles()[f as usize];
            let a: [Vector3<f64>; 3] = std::array::from_fn(|i| at(k, tri[i], s0));
            let b: [Vector3<f64>; 3] = std::array::from_fn(|i| at(k, tri[i], s1));
            report(ccd::point_triangle_closing(
                &x[v as usize],
                [&a[0], &a[1], &a[2]],
                &end[v as usize],
                [&b[0], &b[1], &b[2]],
                xi,
                t_max(),
                eta,
            ));
        });
        cand.ee
            .par_iter()
            .with_min_len(256)
            .for_each(|&[e, k, oe]| {
                let ce = cloth.edges[e as usize];
                let oev = mesh_of(k).edges()[oe as usize];
                let (b0a, b0b) = (at(k, oev[0], s0), at(k, oev[1], s0));
                let (b1a, b1b) = (at(k, oev[0], s1), at(k, oev[1], s1));
                report(ccd::edge_edge_closing(
                    [&x[ce[0] as usize], &x[ce[1] as usize]],
                    [&b0a, &b0b],
                    [&end[ce[0] as usize], &end[ce[1] as usize]],
                    [&b1a, &b1b],
                    xi,
                    t_max(),
                    eta,
                ));
            });
        cand.fv
            .par_iter()
            .with_min_len(256)
            .for_each(|&[f, k, ov]| {
                let tri = cloth.faces[f as usize];
                report(ccd::point_triangle_closing(
                    &at(k, ov, s0),
                    [
                        &x[tri[0] as usize],
                        &x[tri[1] as usize],
                        &x[tri[2] as usize],
                    ],
                    &at(k, ov, s1),
                    [
                        &end[tri[0] as usize],
                        &end[tri[1] as usize],
                        &end[tri[2] as usize],
                    ],
                    xi,
                    t_max(),
                    eta,
                ));
            });
        *self.cache.lock().expect("contact cache") = cand;
        t_max()
    }

    /// Places every obstacle for a step from `t0` to `t1` (`s = 1` at once when nothing moves), with a
    /// mesh obstacle's BVHs over its motion in the step. A fixed obstacle keeps its placement, BVHs and
    /// candidates from step to step.
    fn place_at(&mut self, t0: f64, t1: f64) {
        let reach = self.params.barrier.thickness + self.params.barrier.dhat;
        let first = self.place.is_empty();
        let mut changed = false;
        for (k, o) in self.obstacles.iter().enumerate() {
            if !first && !o.moves() {
                continue;
            }
            changed = true;
            let (start, end) = (o.placed(t0), o.placed(t1));
            let bvh = match (&o.shape, &start, &end) {
                (Shape::Mesh(m), Placed::Mesh { vertices: a }, Placed::Mesh { vertices: b }) => {
                    let vbox =
                        |v: u32| Aabb::point(&a[v as usize]).union(&Aabb::point(&b[v as usize]));
                    let faces: Vec<Aabb> = m
                        .triangles()
                        .iter()
                        .map(|t| {
                            vbox(t[0])
                                .union(&vbox(t[1]))
                                .union(&vbox(t[2]))
                                .inflated(reach)
                        })
                        .collect();
                    let edges: Vec<Aabb> = m
                        .edges()
                        .iter()
                        .map(|e| vbox(e[0]).union(&vbox(e[1])).inflated(reach))
                        .collect();
                    let vertices: Vec<Aabb> = (0..a.len() as u32)
                        .map(|v| vbox(v).inflated(reach))
                        .collect();
                    Some(MeshBvh {
                        faces: Bvh::new(&faces),
                        edges: Bvh::new(&edges),
                        vertices: Bvh::new(&vertices),
                    })
                }
                _ => None,
            };
            let placement = Placement { start, end, bvh };
            if first {
                self.place.push(placement);
            } else {
                self.place[k] = placement;
            }
        }
        if changed {
            *self.cache.lock().expect("contact cache") = Candidates::default();
        }
        self.t_start = t0;
        self.t_end = t1;
        // the geometry moves when a placement changes over the step (a sphere turning about its own
        // centre does not: its motion matters to friction only)
        let moving = t1 != t0 && self.place.iter().any(|p| p.start != p.end);
        self.s = if moving { 0.0 } else { 1.0 };
        self.s_trial = self.s;
        self.s_target = 1.0;
    }

    /// A plane's `(point, unit normal)` or a sphere's `(centre, radius)` at the motion parameter `s`.
    fn analytic_at(&self, k: usize, s: f64) -> Option<Analytic> {
        let p = &self.place[k];
        let lerp = |a: &Vector3<f64>, b: &Vector3<f64>| a + (b - a) * s;
        match (&self.obstacles[k].shape, &p.start, &p.end) {
            (
                Shape::Plane { .. },
                Placed::Plane {
                    point: qa,
                    normal: na,
                },
                Placed::Plane {
                    point: qb,
                    normal: nb,
                },
            ) => Some(Analytic::Plane(lerp(qa, qb), lerp(na, nb).normalize())),
            (
                Shape::Sphere { radius, .. },
                Placed::Sphere { centre: ca },
                Placed::Sphere { centre: cb },
            ) => Some(Analytic::Sphere(lerp(ca, cb), *radius)),
            _ => None,
        }
    }

    /// The diagonal of the box of the cloth and the mesh and sphere obstacles (m): IPC's scale `L`.
    fn scene_diagonal(&self, x: &[Vector3<f64>]) -> f64 {
        let mut b = Aabb::from_points(x[..self.cloth.num_vertices].iter());
        for (o, p) in self.obstacles.iter().zip(&self.place) {
            match (&o.shape, &p.start) {
                (Shape::Mesh(_), Placed::Mesh { vertices }) => {
                    b = b.union(&Aabb::from_points(vertices.iter()))
                }
                (Shape::Sphere { radius, .. }, Placed::Sphere { centre }) => {
                    b = b.union(&Aabb::point(centre).inflated(*radius))
                }
                _ => {}
            }
        }
        (b.hi - b.lo).norm()
    }

    /// The obstacle points collision `c` reads, over the step.
    fn obstacle_points(&self, c: &Collision) -> ObstaclePoints {
        let p = &self.place[c.obstacle as usize];
        let mut out = ObstaclePoints {
            start: [Vector3::zeros(); 3],
            end: [Vector3::zeros(); 3],
            radius: 0.0,
        };
        match (&p.start, &p.end) {
            (
                Placed::Plane {
                    point: a,
                    normal: na,
                },
                Placed::Plane {
                    point: b,
                    normal: nb,
                },
            ) => {
                out.start[0] = *a;
                out.start[1] = *na;
                out.end[0] = *b;
                out.end[1] = *nb;
            }
            (Placed::Sphere { centre: a }, Placed::Sphere { centre: b }) => {
                out.start[0] = *a;
                out.end[0] = *b;
                if let Shape::Sphere { radius, .. } = self.obstacles[c.obstacle as usize].shape {
                    out.radius = radius;
                }
            }
            (Placed::Mesh { vertices: a }, Placed::Mesh { vertices: b }) => {
                for j in 0..c.kind.obstacle_len() {
                    out.start[j] = a[c.prim[j] as usize];
                    out.end[j] = b[c.prim[j] as usize];
                }
            }
            _ => unreachable!("an obstacle keeps its kind"),
        }
        out
    }

    fn cloth_points(&self, c: &Collision, x: &[Vector3<f64>]) -> [Vector3<f64>; 3] {
        std::array::from_fn(|a| {
            if a < c.kind.cloth_len() {
                x[c.cloth[a] as usize]
            } else {
                Vector3::zeros()
            }
        })
    }

    fn distance2(&self, c: &Collision, x: &[Vector3<f64>], s: f64) -> f64 {
        let o = self.obstacle_points(c).at(s, c.kind.obstacle_len());
        distance_sq(
            c.kind,
            &self.cloth_points(c, x),
            &o,
            self.obstacle_points(c).radius,
        )
        .0
    }

    /// Vertex `v` of mesh obstacle `k` at the motion parameter `s` (between the step's two placements).
    fn mesh_vertex_at(&self, k: u32, v: u32, s: f64) -> Vector3<f64> {
        match (&self.place[k as usize].start, &self.place[k as usize].end) {
            (Placed::Mesh { vertices: a }, Placed::Mesh { vertices: b }) => {
                let (a, b) = (a[v as usize], b[v as usize]);
                a + (b - a) * s
            }
            _ => unreachable!("mesh candidates name mesh obstacles"),
        }
    }

    /// Mesh obstacle `k`'s triangles, edges and vertices.
    fn mesh_of(&self, k: u32) -> &crate::obstacle::ObstacleMesh {
        match &self.obstacles[k as usize].shape {
            Shape::Mesh(m) => m,
            _ => unreachable!("mesh candidates name mesh obstacles"),
        }
    }

    /// The candidates of the mesh obstacles over the cloth's straight paths `from -> to`: each vertex's
    /// swept box inflated by the activation distance.
    fn swept_candidates(&self, from: &[Vector3<f64>], to: &[Vector3<f64>]) -> Candidates {
        let dhat = self.params.barrier.dhat;
        let coverage = (0..self.cloth.num_vertices)
            .map(|v| {
                Aabb::point(&from[v])
                    .union(&Aabb::point(&to[v]))
                    .inflated(dhat)
            })
            .collect();
        self.build_candidates(coverage)
    }

    /// The candidates of the mesh obstacles for the cloth vertices' coverage boxes `coverage`.
    fn build_candidates(&self, coverage: Vec<Aabb>) -> Candidates {
        let cloth = &self.cloth;
        let mut c = Candidates {
            coverage,
            ..Candidates::default()
        };
        if cloth.stencil_len != 3 {
            return c;
        }
        let edge_boxes: Vec<Aabb> = cloth
            .edges
            .iter()
            .map(|e| c.coverage[e[0] as usize].union(&c.coverage[e[1] as usize]))
            .collect();
        let face_boxes: Vec<Aabb> = cloth
            .faces
            .iter()
            .map(|f| {
                c.coverage[f[0] as usize]
                    .union(&c.coverage[f[1] as usize])
                    .union(&c.coverage[f[2] as usize])
            })
            .collect();
        for (k, p) in self.place.iter().enumerate() {
            let Some(bvh) = &p.bvh else { continue };
            let k = k as u32;
            c.vf.extend(
                bvh.faces
                    .query_all(&c.coverage)
                    .into_iter()
                    .map(|(v, f)| [v, k, f]),
            );
            c.ee.extend(
                bvh.edges
                    .query_all(&edge_boxes)
                    .into_iter()
                    .map(|(e, oe)| [e, k, oe]),
            );
            c.fv.extend(
                bvh.vertices
                    .query_all(&face_boxes)
                    .into_iter()
                    .map(|(f, ov)| [f, k, ov]),
            );
        }
        c
    }

    /// Makes sure the candidate cache covers `x` (every cloth vertex inside its box), rebuilding it about
    /// `x` with a margin of one activation distance otherwise.
    fn ensure_candidates(&self, x: &[Vector3<f64>]) {
        if self.cloth.stencil_len != 3 {
            return;
        }
        let mut cache = self.cache.lock().expect("contact cache");
        if !cache.covers(x, self.cloth.num_vertices) {
            let margin = self.params.barrier.dhat;
            let coverage = x[..self.cloth.num_vertices]
                .iter()
                .map(|p| Aabb::point(p).inflated(margin))
                .collect();
            *cache = self.build_candidates(coverage);
        }
    }

    /// The collisions at `x` with the geometry at `s`, in the fixed order of [`Collision::key`].
    ///
    /// # Errors
    /// [`EvalError::Inadmissible`] for a pair at or inside the thickness (or behind a plane, inside a
    /// sphere): the first in a fixed order (planes and spheres in obstacle then vertex order, then the
    /// mesh obstacles' candidates), whatever the thread count.
    fn collisions(&self, x: &[Vector3<f64>], s: f64) -> Result<Vec<Collision>, EvalError> {
        if x.len() < self.cloth.num_vertices {
            return Err(EvalError::TooFewVertices {
                term: CONTACT,
                needed_max: self.cloth.num_vertices as u32 - 1,
                found: x.len(),
            });
        }
        self.collisions_checked(x, s)
            .map_err(|v| self.inadmissible(&v))
    }

    /// [`ContactBarrier::collisions`], with the first offending pair as a [`Violation`].
    fn collisions_checked(&self, x: &[Vector3<f64>], s: f64) -> Result<Vec<Collision>, Violation> {
        let cloth = &self.cloth;
        let barrier = self.params.barrier;
        let xi2 = barrier.thickness * barrier.thickness;
        let mut out: Vec<Collision> = Vec::new();
        // planes and spheres: every vertex, at its exact distance
        for (k, o) in self.obstacles.iter().enumerate() {
            let kind = match o.shape {
                Shape::Plane { .. } => Kind::PointPlane,
                Shape::Sphere { .. } => Kind::PointSphere,
                Shape::Mesh(_) => continue,
            };
            let probe = Collision {
                kind,
                obstacle: k as u32,
                cloth: [0; 3],
                prim: [0; 3],
                weight: 1.0,
                eps_x: 0.0,
                host: 0,
                slots: [0; 3],
            };
            let pts = self.obstacle_points(&probe);
            let o_at = pts.at(s, kind.obstacle_len());
            let chunks: Vec<Result<Vec<Collision>, Violation>> = (0..cloth.num_vertices)
                .into_par_iter()
                .chunks(1024)
                .map(|vs| {
                    let mut local = Vec::new();
                    for v in vs {
                        let p = [x[v], Vector3::zeros(), Vector3::zeros()];
                        let (d2, side) = distance_sq(kind, &p, &o_at, pts.radius);
                        if !side || d2 <= xi2 {
                            return Err(Violation {
                                obstacle: k,
                                cloth: vec![v as u32],
                                distance: if side { d2.sqrt() } else { -d2.sqrt() },
                            });
                        }
                        if barrier.is_active(d2) {
                            let (host, slots) = cloth.host(&[v as u32, 0, 0], 1, 0);
                            local.push(Collision {
                                cloth: [v as u32, 0, 0],
                                host,
                                slots,
                                ..probe
                            });
                        }
                    }
                    Ok(local)
                })
                .collect();
            for chunk in chunks {
                out.extend(chunk?);
            }
        }
        // mesh obstacles: the candidates, classified, filtered and merged as ipctk does
        if cloth.stencil_len == 3 {
            self.ensure_candidates(x);
            let cache = self.cache.lock().expect("contact cache");
            out.extend(self.mesh_collisions(&cache, x, s)?);
        }
        Ok(out)
    }

    fn inadmissible(&self, v: &Violation) -> EvalError {
        let o = &self.obstacles[v.obstacle];
        let what = primitive_name(&v.cloth);
        let reason = if v.distance < 0.0 {
            format!(
                "{what} of the cloth is {} {}: the cloth must stay on the side the obstacle keeps it on",
                if matches!(o.shape, Shape::Plane { .. }) {
                    "behind"
                } else {
                    "inside"
                },
                o.name
            )
        } else {
            format!(
                "{what} of the cloth is {:e} m from {}, at or below the contact thickness {:e} m",
                v.distance, o.name, self.params.barrier.thickness
            )
        };
        EvalError::Inadmissible {
            term: CONTACT,
            vertices: v.cloth.clone(),
            reason,
        }
    }

    fn mesh_collisions(
        &self,
        cand: &Candidates,
        x: &[Vector3<f64>],
        s: f64,
    ) -> Result<Vec<Collision>, Violation> {
        let cloth = &self.cloth;
        let barrier = self.params.barrier;
        let xi2 = barrier.thickness * barrier.thickness;
        let at = |k: u32, v: u32| self.mesh_vertex_at(k, v, s);
        let mesh_of = |k: u32| self.mesh_of(k);
        let base = |kind, k: u32, cloth_ids: [u32; 3], prim: [u32; 3]| Collision {
            kind,
            obstacle: k,
            cloth: cloth_ids,
            prim,
            weight: 1.0,
            eps_x: 0.0,
            host: 0,
            slots: [0; 3],
        };
        let sorted2 = |a: u32, b: u32| [a.min(b), a.max(b), 0];
        type Found = Result<Vec<Collision>, Violation>;
        let violation = |cloth: &[u32], k: u32, d2: f64| Violation {
            obstacle: k as usize,
            cloth: cloth.to_vec(),
            distance: d2.sqrt(),
        };
        // cloth vertex - obstacle triangle
        let vf: Found = cand
            .vf
            .par_chunks(512)
            .map(|chunk| {
                let mut local = Vec::new();
                for &[v, k, f] in chunk {
                    let tri = mesh_of(k).triangles()[f as usize];
                    let t = [at(k, tri[0]), at(k, tri[1]), at(k, tri[2])];
                    let (ty, d2) = classify_point_triangle(&x[v as usize], [&t[0], &t[1], &t[2]]);
                    if d2 <= xi2 {
                        return Err(violation(&[v], k, d2));
                    }
                    if !barrier.is_active(d2) {
                        continue;
                    }
                    let c = [v, 0, 0];
                    local.push(match ty {
                        PointTriangleType::Interior => base(Kind::VertexFace, k, c, tri),
                        PointTriangleType::Edge(e) => {
                            let (a, b) = (tri[e as usize], tri[(e as usize + 1) % 3]);
                            base(Kind::VertexEdge, k, c, sorted2(a, b))
                        }
                        PointTriangleType::Vertex(i) => {
                            base(Kind::VertexVertex, k, c, [tri[i as usize], 0, 0])
                        }
                    });
                }
                Ok(local)
            })
            .collect::<Vec<Found>>()
            .into_iter()
            .collect::<Result<Vec<_>, _>>()
            .map(|v| v.into_iter().flatten().collect());
        // cloth edge - obstacle edge
        let ee: Found = cand
            .ee
            .par_chunks(512)
            .map(|chunk| {
                let mut local = Vec::new();
                for &[e, k, oe] in chunk {
                    let ce = cloth.edges[e as usize];
                    let m = mesh_of(k);
                    let oev = m.edges()[oe as usize];
                    let a = [x[ce[0] as usize], x[ce[1] as usize]];
                    let b = [at(k, oev[0]), at(k, oev[1])];
                    let (ty, d2) = classify_edge_edge([&a[0], &a[1]], [&b[0], &b[1]]);
                    if d2 <= xi2 {
                        return Err(violation(&ce, k, d2));
                    }
                    if !barrier.is_active(d2) {
                        continue;
                    }
                    let rest = m.positions();
                    let eps_x = edge_edge_mollifier_threshold(
                        &cloth.rest[ce[0] as usize],
                        &cloth.rest[ce[1] as usize],
                        &rest[oev[0] as usize],
                        &rest[oev[1] as usize],
                    );
                    let mollified = edge_edge_cross_sq(&a[0], &a[1], &b[0], &b[1]) < eps_x;
                    let col = if mollified || ty == EdgeEdgeType::Interior {
                        Collision {
                            eps_x,
                            ..base(
                                Kind::EdgeEdge(EdgeEdgeTypeKey::new(ty)),
                                k,
                                [ce[0], ce[1], 0],
                                [oev[0], oev[1], 0],
                            )
                        }
                    } else {
                        match ty {
                            EdgeEdgeType::Vertices(i, j) => base(
                                Kind::VertexVertex,
                                k,
                                [ce[i as usize], 0, 0],
                                [oev[j as usize], 0, 0],
                            ),
                            EdgeEdgeType::VertexOfA(i) => base(
                                Kind::VertexEdge,
                                k,
                                [ce[i as usize], 0, 0],
                                sorted2(oev[0], oev[1]),
                            ),
                            EdgeEdgeType::VertexOfB(j) => base(
                                Kind::EdgeVertex,
                                k,
                                sorted2(ce[0], ce[1]),
                                [oev[j as usize], 0, 0],
                            ),
                            EdgeEdgeType::Interior => unreachable!("handled above"),
                        }
                    };
                    local.push(col);
                }
                Ok(local)
            })
            .collect::<Vec<Found>>()
            .into_iter()
            .collect::<Result<Vec<_>, _>>()
            .map(|v| v.into_iter().flatten().collect());
        // obstacle vertex - cloth triangle
        let fv: Found = cand
            .fv
            .par_chunks(512)
            .map(|chunk| {
                let mut local = Vec::new();
                for &[f, k, ov] in chunk {
                    let tri = cloth.faces[f as usize];
                    let t = [x[tri[0] as usize], x[tri[1] as usize], x[tri[2] as usize]];
                    let p = at(k, ov);
                    let (ty, d2) = classify_point_triangle(&p, [&t[0], &t[1], &t[2]]);
                    if d2 <= xi2 {
                        return Err(violation(&tri, k, d2));
                    }
                    if !barrier.is_active(d2) {
                        continue;
                    }
                    local.push(match ty {
                        PointTriangleType::Interior => {
                            let mut c = base(Kind::FaceVertex, k, tri, [ov, 0, 0]);
                            c.host = f;
                            c.slots = [0, 1, 2];
                            c
                        }
                        PointTriangleType::Edge(e) => {
                            let (a, b) = (tri[e as usize], tri[(e as usize + 1) % 3]);
                            base(Kind::EdgeVertex, k, sorted2(a, b), [ov, 0, 0])
                        }
                        PointTriangleType::Vertex(i) => {
                            base(Kind::VertexVertex, k, [tri[i as usize], 0, 0], [ov, 0, 0])
                        }
                    });
                }
                Ok(local)
            })
            .collect::<Vec<Found>>()
            .into_iter()
            .collect::<Result<Vec<_>, _>>()
            .map(|v| v.into_iter().flatten().collect());
        let mut all: Vec<Collision> = vf?;
        all.extend(ee?);
        all.extend(fv?);
        // one collision per key, weights summed (ipctk merges point-edge and point-point collisions
        // found from several candidates); a stable sort keeps the order fixed
        all.sort_by_key(|c| c.key());
        let mut merged: Vec<Collision> = Vec::with_capacity(all.len());
        for c in all {
            match merged.last_mut() {
                Some(last) if last.key() == c.key() => last.weight += c.weight,
                _ => merged.push(c),
            }
        }
        for c in &mut merged {
            if c.kind != Kind::FaceVertex {
                let (host, slots) = cloth.host(&c.cloth, c.kind.cloth_len(), 0);
                c.host = host;
                c.slots = slots;
            }
        }
        Ok(merged)
    }

    /// The derivatives of every collision at `x` (geometry at `s_trial`), in collision order.
    fn locals(&self, cols: &[Collision], x: &[Vector3<f64>], order: u8) -> Vec<Local> {
        let s = self.s_trial;
        let barrier = self.params.barrier;
        cols.par_iter()
            .with_min_len(64)
            .map(|c| {
                derivatives(
                    c,
                    &self.cloth_points(c, x),
                    &self.obstacle_points(c),
                    s,
                    self.kappa * c.weight,
                    &barrier,
                    order,
                    false,
                )
            })
            .collect()
    }

    fn non_finite(&self, c: &Collision, what: Quantity) -> EvalError {
        EvalError::NonFinite {
            term: CONTACT,
            element: c.host as usize,
            vertices: c.cloth[..c.kind.cloth_len()].to_vec(),
            what,
        }
    }

    /// The smallest squared distance over the collisions at `x` (`inf` with none) and their number.
    fn min_d2(&self, x: &[Vector3<f64>]) -> Result<(f64, usize), EvalError> {
        let cols = self.collisions(x, self.s_trial)?;
        let m = cols
            .iter()
            .map(|c| self.distance2(c, x, self.s_trial))
            .fold(f64::INFINITY, f64::min);
        Ok((m, cols.len()))
    }

    /// The barrier's gradient at `kappa = 1` (N per unit kappa), `3 nodes` entries.
    fn unit_gradient(&self, x: &[Vector3<f64>]) -> Result<Vec<f64>, EvalError> {
        let cols = self.collisions(x, self.s_trial)?;
        let mut g = vec![0.0; 3 * x.len()];
        ContactBarrierView {
            term: self,
            kappa: 1.0,
        }
        .add_gradient_of(&cols, x, &mut g)?;
        Ok(g)
    }

    /// Lags friction at `x` (the geometry at `s`): the collisions there, their normal forces at the
    /// current kappa, tangent planes, closest points and the obstacles' velocities.
    fn lag_at(&self, x: &[Vector3<f64>], s: f64) -> Result<(), EvalError> {
        let Some(rec) = &self.step_start else {
            return Ok(());
        };
        if !rec.dynamic || self.obstacles.iter().all(|o| o.friction == 0.0) {
            return Ok(());
        }
        let cols = self.collisions(x, s)?;
        let lagged = lag_friction(
            &cols,
            x,
            &self.obstacles,
            |c| self.obstacle_points(c),
            s,
            self.kappa,
            &self.params,
            (self.t_start, self.t_end),
            &rec.z_times,
            rec.tau,
        );
        let mut lag = self.lag.write().expect("friction lag");
        lag.entries = lagged;
        lag.z.clone_from(&rec.z);
        lag.tau = rec.tau;
        Ok(())
    }
}

/// A plane (point, unit normal) or a sphere (centre, radius) where it is at one motion parameter.
#[derive(Clone, Copy, Debug)]
enum Analytic {
    Plane(Vector3<f64>, Vector3<f64>),
    Sphere(Vector3<f64>, f64),
}

/// The first pair found at or inside the thickness, or a vertex on the wrong side of a plane or a
/// sphere (negative `distance`, m).
#[derive(Clone, Debug)]
struct Violation {
    obstacle: usize,
    cloth: Vec<u32>,
    distance: f64,
}

/// How errors name a cloth primitive by its vertices.
fn primitive_name(cloth: &[u32]) -> String {
    match cloth {
        [v] => format!("vertex {v}"),
        [a, b] => format!("edge ({a}, {b})"),
        [a, b, c] => format!("triangle ({a}, {b}, {c})"),
        _ => format!("vertices {cloth:?}"),
    }
}

/// The barrier evaluated at another stiffness (kappa = 1 for IPC's balance).
struct ContactBarrierView<'a> {
    term: &'a ContactBarrier,
    kappa: f64,
}

impl ContactBarrierView<'_> {
    fn add_gradient_of(
        &self,
        cols: &[Collision],
        x: &[Vector3<f64>],
        g: &mut [f64],
    ) -> Result<f64, EvalError> {
        let t = self.term;
        let s = t.s_trial;
        let barrier = t.params.barrier;
        let locals: Vec<Local> = cols
            .par_iter()
            .with_min_len(64)
            .map(|c| {
                derivatives(
                    c,
                    &t.cloth_points(c, x),
                    &t.obstacle_points(c),
                    s,
                    self.kappa * c.weight,
                    &barrier,
                    1,
                    false,
                )
            })
            .collect();
        let mut energy = 0.0;
        for (c, l) in cols.iter().zip(&locals) {
            if !l.energy.is_finite() {
                return Err(t.non_finite(c, Quantity::Energy));
            }
            energy += l.energy;
            for a in 0..c.kind.cloth_len() {
                for i in 0..3 {
                    let v = l.gradient[3 * a + i];
                    if !v.is_finite() {
                        return Err(t.non_finite(c, Quantity::Gradient));
                    }
                    g[3 * c.cloth[a] as usize + i] += v;
                }
            }
        }
        Ok(energy)
    }
}

/// Adds a collision's `k x k` node blocks to its host stencil's blocks in `sink`.
fn scatter_into(
    sink: &mut HessianSink<'_>,
    cloth: &Cloth,
    c: &Collision,
    blocks: &[[Matrix3<f64>; 3]; 3],
) {
    let k = c.kind.cloth_len();
    let host = c.host as usize;
    match cloth.stencil_len {
        1 => {
            let h = [[blocks[0][0]]];
            sink.scatter::<1>(host, &[c.cloth[0]], &h);
        }
        _ => {
            let mut h = [[Matrix3::zeros(); 3]; 3];
            for a in 0..k {
                for b in 0..k {
                    h[c.slots[a] as usize][c.slots[b] as usize] = blocks[a][b];
                }
            }
            sink.scatter::<3>(host, &cloth.faces[host], &h);
        }
    }
}

/// Projects the first `k x k` blocks of a collision's Hessian to positive semi-definite.
pub(crate) fn project_blocks(
    blocks: &mut [[Matrix3<f64>; 3]; 3],
    k: usize,
    projection: Projection,
) -> bool {
    macro_rules! project {
        ($n:literal) => {{
            let mut b: [[Matrix3<f64>; $n]; $n] =
                std::array::from_fn(|a| std::array::from_fn(|c| blocks[a][c]));
            let changed = <Stencil<$n> as SupportedStencil<$n>>::project(&mut b, projection);
            for a in 0..$n {
                for c in 0..$n {
                    blocks[a][c] = b[a][c];
                }
            }
            changed
        }};
    }
    match k {
        1 => project!(1),
        2 => project!(2),
        _ => project!(3),
    }
}

/// A collision's Hessian as 3 x 3 blocks over its (up to three) cloth nodes.
type Blocks = [[Matrix3<f64>; 3]; 3];

fn blocks_of(l: &Local, k: usize) -> Blocks {
    std::array::from_fn(|a| {
        std::array::from_fn(|b| {
            if a < k && b < k {
                Matrix3::from_fn(|i, j| l.hessian[3 * a + i][3 * b + j])
            } else {
                Matrix3::zeros()
            }
        })
    })
}

impl Energy for ContactBarrier {
    fn name(&self) -> &'static str {
        CONTACT
    }

    fn method(&self) -> Method {
        Method::Ad
    }

    fn is_internal(&self) -> bool {
        false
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
        let cols = self.collisions(x, self.s_trial)?;
        let locals = self.locals(&cols, x, 0);
        let mut e = 0.0;
        for (c, l) in cols.iter().zip(&locals) {
            if !l.energy.is_finite() {
                return Err(self.non_finite(c, Quantity::Energy));
            }
            e += l.energy;
        }
        Ok(e)
    }

    fn add_gradient(&self, x: &[Vector3<f64>], gradient: &mut [f64]) -> Result<f64, EvalError> {
        if gradient.len() != 3 * x.len() {
            return Err(EvalError::LengthMismatch {
                term: CONTACT,
                what: "gradient",
                expected: 3 * x.len(),
                found: gradient.len(),
            });
        }
        let cols = self.collisions(x, self.s_trial)?;
        ContactBarrierView {
            term: self,
            kappa: self.kappa,
        }
        .add_gradient_of(&cols, x, gradient)
    }

    fn add_hessian(
        &self,
        x: &[Vector3<f64>],
        gradient: &mut [f64],
        mut hessian: HessianSink<'_>,
        projection: Projection,
    ) -> Result<TermStats, EvalError> {
        let cols = self.collisions(x, self.s_trial)?;
        let locals = self.locals(&cols, x, 2);
        // the contact model's own projection, whatever Newton asks of the elastic terms
        let _ = projection;
        let projection = match self.params.projection {
            Projection::OutOfPlane => Projection::Abs,
            p => p,
        };
        // each collision's blocks, checked and projected on rayon's pool (the projection is about 40%
        // of a mesh pair's cost); the errors, sums and scatter below stay in collision order
        let prepared: Vec<(Blocks, bool, bool)> = cols
            .par_iter()
            .zip(locals.par_iter())
            .with_min_len(64)
            .map(|(c, l)| {
                let k = c.kind.cloth_len();
                let mut blocks = blocks_of(l, k);
                let finite = blocks
                    .iter()
                    .flatten()
                    .all(|b| b.iter().all(|v| v.is_finite()));
                let projected = finite && project_blocks(&mut blocks, k, projection);
                (blocks, finite, projected)
            })
            .collect();
        let mut stats = TermStats::default();
        for ((c, l), (blocks, finite, projected)) in cols.iter().zip(&locals).zip(&prepared) {
            if !l.energy.is_finite() {
                return Err(self.non_finite(c, Quantity::Energy));
            }
            let k = c.kind.cloth_len();
            if l.gradient[..3 * k].iter().any(|v| !v.is_finite()) {
                return Err(self.non_finite(c, Quantity::Gradient));
            }
            if !finite {
                return Err(self.non_finite(c, Quantity::Hessian));
            }
            stats.energy += l.energy;
            for a in 0..k {
                for i in 0..3 {
                    gradient[3 * c.cloth[a] as usize + i] += l.gradient[3 * a + i];
                }
            }
            if *projected {
                stats.projected += 1;
            }
            scatter_into(&mut hessian, &self.cloth, c, blocks);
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
        let n = self.cloth.stencil_len;
        if e >= self.cloth.num_stencils() {
            return Err(EvalError::NoSuchElement {
                term: CONTACT,
                element: e,
                count: self.cloth.num_stencils(),
            });
        }
        if gradient.len() != 3 * n || hessian.len() != 9 * n * n {
            return Err(EvalError::LengthMismatch {
                term: CONTACT,
                what: "element derivatives",
                expected: 3 * n,
                found: gradient.len(),
            });
        }
        gradient.fill(0.0);
        hessian.fill(0.0);
        let cols: Vec<Collision> = self
            .collisions(x, self.s_trial)?
            .into_iter()
            .filter(|c| c.host as usize == e)
            .collect();
        let locals = self.locals(&cols, x, 2);
        let mut energy = 0.0;
        for (c, l) in cols.iter().zip(&locals) {
            energy += l.energy;
            let k = c.kind.cloth_len();
            for a in 0..k {
                let sa = c.slots[a] as usize;
                for i in 0..3 {
                    gradient[3 * sa + i] += l.gradient[3 * a + i];
                    for b in 0..k {
                        let sb = c.slots[b] as usize;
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

    fn state_dependent(&self) -> Option<&dyn StateDependent> {
        Some(self)
    }

    fn state_dependent_mut(&mut self) -> Option<&mut dyn StateDependent> {
        Some(self)
    }
}

impl StateDependent for ContactBarrier {
    fn begin_step(&mut self, start: &StepStart<'_>) -> Result<(), EvalError> {
        let t1 = start.t + start.h.unwrap_or(0.0);
        self.place_at(start.t, t1);
        self.check_admissible(start.x)?;
        if let Stiffness::Fixed(k) = self.params.stiffness {
            self.kappa = k;
        }
        self.inertia_scale = if start.inertia > 0.0 {
            start.inertia
        } else {
            1.0
        };
        self.step_start = Some(StepRecord {
            x: start.x.to_vec(),
            z: start.z.to_vec(),
            z_times: start.z_times.to_vec(),
            tau: start.tau,
            dynamic: start.h.is_some(),
        });
        self.relags_left = self.params.friction_iterations - 1;
        let (d2, active) = self.min_d2(start.x)?;
        self.stats = ActiveSetStats {
            active,
            max_active: active,
            min_distance: d2.sqrt(),
            stiffness: self.kappa,
            stiffness_updates: 0,
        };
        self.previous_min_d2 = d2;
        // friction is lagged at the start once the stiffness is known (init_stiffness); until then none
        self.lag.write().expect("friction lag").entries.clear();
        Ok(())
    }

    fn wants_rest_gradient(&self, x: &[Vector3<f64>]) -> bool {
        self.params.stiffness == Stiffness::Auto
            && !self.kappa_balanced
            && self
                .collisions(x, self.s_trial)
                .is_ok_and(|c| !c.is_empty())
    }

    fn init_stiffness(
        &mut self,
        x: &[Vector3<f64>],
        rest: &[f64],
        free: &[u32],
    ) -> Result<(), EvalError> {
        if self.params.stiffness == Stiffness::Auto && !self.kappa_balanced {
            self.bbox_diagonal = self.scene_diagonal(x);
            let (dot, norm2) = if rest.is_empty() {
                (0.0, 0.0)
            } else {
                let gb = self.unit_gradient(x)?;
                free.iter().fold((0.0, 0.0), |(d, n), &k| {
                    let (a, b) = (gb[k as usize], rest[k as usize]);
                    (d + a * b, n + a * a)
                })
            };
            // drape's potential is IPC's divided by h^2: IPC's mass-based bounds take alpha m_avg
            let (kappa, kappa_max) = initial_stiffness(
                &self.params.barrier,
                self.bbox_diagonal,
                (self.inertia_scale * self.cloth.average_mass).max(f64::MIN_POSITIVE),
                dot,
                norm2,
            );
            self.kappa = kappa;
            self.kappa_max = kappa_max;
            self.stats.stiffness = kappa;
            // balanced once, against real forces: re-balancing every step would let the stiffness
            // follow the state (a cloth at rest on the barrier's tail then drifts, each step's kappa
            // holding it wherever it is)
            self.kappa_balanced = norm2 > 0.0 && dot != 0.0;
        }
        let (d2, _) = self.min_d2(x)?;
        self.previous_min_d2 = d2;
        // friction lagged at the step's start, with the stiffness the step uses
        if let Some(rec) = &self.step_start {
            let x0 = rec.x.clone();
            self.lag_at(&x0, 0.0)?;
        }
        Ok(())
    }

    fn motion_remaining(&self) -> f64 {
        self.s_target - self.s
    }

    fn set_motion_target(&mut self, share: f64) {
        self.s_target = self.s + share.clamp(0.0, 1.0) * (1.0 - self.s);
        if share >= 1.0 {
            self.s_target = 1.0;
        }
    }

    fn add_motion_gradient(&self, x: &[Vector3<f64>], g: &mut [f64]) -> Result<(), EvalError> {
        let remaining = self.s_target - self.s;
        if remaining <= 0.0 {
            return Ok(());
        }
        let cols = self.collisions(x, self.s)?;
        let barrier = self.params.barrier;
        let locals: Vec<Option<Local>> = cols
            .par_iter()
            .map(|c| {
                let pts = self.obstacle_points(c);
                pts.moves(c.kind.obstacle_len()).then(|| {
                    derivatives(
                        c,
                        &self.cloth_points(c, x),
                        &pts,
                        self.s,
                        self.kappa * c.weight,
                        &barrier,
                        2,
                        true,
                    )
                })
            })
            .collect();
        for (c, l) in cols.iter().zip(&locals) {
            let Some(l) = l else { continue };
            for a in 0..c.kind.cloth_len() {
                for i in 0..3 {
                    let v = l.motion[3 * a + i] * remaining;
                    if !v.is_finite() {
                        return Err(self.non_finite(c, Quantity::Hessian));
                    }
                    g[3 * c.cloth[a] as usize + i] += v;
                }
            }
        }
        Ok(())
    }

    fn carry(
        &self,
        x_n: &[Vector3<f64>],
        guess: &mut [Vector3<f64>],
        free: &[bool],
    ) -> Result<bool, EvalError> {
        // Each free vertex on its way from x_n to its guess, against each moving obstacle: met where the
        // pair's gap first falls to half the activation distance, then carried by the obstacle to the
        // step's end (a vertex already within reach rides from the start), so that it ends in contact.
        // The path is then checked whole, every kind of pair.
        let n = self.cloth.num_vertices;
        let xi = self.params.barrier.thickness;
        let dhat = self.params.barrier.dhat;
        let (s0, s1) = (self.s, self.s_target);
        let lerp = |a: &Vector3<f64>, b: &Vector3<f64>, t: f64| a + (b - a) * t;
        let carried: Vec<Option<(f64, Vector3<f64>)>> = (0..n)
            .into_par_iter()
            .with_min_len(1024)
            .map(|v| {
                if !free[v] {
                    return None;
                }
                let (p0, p1) = (x_n[v], guess[v]);
                let mut best: Option<(f64, Vector3<f64>)> = None;
                for k in 0..self.obstacles.len() {
                    let hit = match (self.analytic_at(k, s0), self.analytic_at(k, s1)) {
                        (Some(Analytic::Plane(q0, n0)), Some(Analytic::Plane(q1, n1))) => {
                            if q0 == q1 && n0 == n1 {
                                continue;
                            }
                            let g0 = n0.dot(&(p0 - q0)) - xi;
                            let tau = if g0 <= 0.5 * dhat {
                                Some(0.0)
                            } else {
                                ccd::point_plane_closing(
                                    &p0,
                                    &p1,
                                    &q0,
                                    &q1,
                                    &n0,
                                    &n1,
                                    xi,
                                    1.0,
                                    1.0 - 0.5 * dhat / g0,
                                )
                            };
                            tau.map(|tau| {
                                let p = lerp(&p0, &p1, tau);
                                let gap = lerp(&n0, &n1, tau)
                                    .normalize()
                                    .dot(&(p - lerp(&q0, &q1, tau)));
                                // the same distance from the plane where it ends, along its end normal
                                (tau, p + n1 * (gap - n1.dot(&(p - q1))))
                            })
                        }
                        (Some(Analytic::Sphere(c0, radius)), Some(Analytic::Sphere(c1, _))) => {
                            if c0 == c1 {
                                continue;
                            }
                            let g0 = (p0 - c0).norm() - radius - xi;
                            let tau = if g0 <= 0.5 * dhat {
                                Some(0.0)
                            } else {
                                ccd::point_sphere_closing(
                                    &p0,
                                    &p1,
                                    &c0,
                                    &c1,
                                    radius,
                                    xi,
                                    1.0,
                                    1.0 - 0.5 * dhat / g0,
                                )
                            };
                            tau.map(|tau| (tau, c1 + (lerp(&p0, &p1, tau) - lerp(&c0, &c1, tau))))
                        }
                        _ => None,
                    };
                    if let Some((tau, q)) = hit
                        && best.is_none_or(|(b, _)| tau < b)
                    {
                        best = Some((tau, q));
                    }
                }
                best
            })
            .collect();
        let mut carried = carried;
        if self.cloth.stencil_len == 3 {
            self.carry_by_meshes(x_n, guess, free, &mut carried);
        }
        for (v, c) in carried.into_iter().enumerate() {
            if let Some((_, q)) = c {
                guess[v] = q;
            }
        }
        // the whole path, the geometry moving: every vertex against planes and spheres keeps a gap
        // above the thickness (a 0.1% margin), and the mesh obstacles' pairs admit the full step
        let dx: Vec<Vector3<f64>> = (0..x_n.len()).map(|v| guess[v] - x_n[v]).collect();
        for k in 0..self.obstacles.len() {
            let blocked = match (self.analytic_at(k, s0), self.analytic_at(k, s1)) {
                (Some(Analytic::Plane(q0, n0)), Some(Analytic::Plane(q1, n1))) => {
                    (0..n).into_par_iter().with_min_len(1024).any(|v| {
                        ccd::point_plane_closing(
                            &x_n[v], &guess[v], &q0, &q1, &n0, &n1, xi, 1.0, 0.999,
                        )
                        .is_some()
                    })
                }
                (Some(Analytic::Sphere(c0, radius)), Some(Analytic::Sphere(c1, _))) => {
                    (0..n).into_par_iter().with_min_len(1024).any(|v| {
                        ccd::point_sphere_closing(
                            &x_n[v], &guess[v], &c0, &c1, radius, xi, 1.0, 0.999,
                        )
                        .is_some()
                    })
                }
                _ => false,
            };
            if blocked {
                return Ok(false);
            }
        }
        if self.cloth.stencil_len == 3 && self.mesh_step_bound(x_n, &dx, true, 0.999) < 1.0 {
            return Ok(false);
        }
        Ok(true)
    }

    fn max_step(
        &self,
        x: &[Vector3<f64>],
        dx: &[Vector3<f64>],
        moving: bool,
    ) -> Result<f64, EvalError> {
        let eta = ccd::CONSERVATIVE_RESCALING;
        let cloth = &self.cloth;
        let n = cloth.num_vertices;
        let xi = self.params.barrier.thickness;
        let (s0, s1) = (self.s, if moving { self.s_target } else { self.s });
        let end: Vec<Vector3<f64>> = (0..n).map(|v| x[v] + dx[v]).collect();
        let mut t = 1.0f64;
        // planes and spheres: every vertex, in closed form
        for (k, o) in self.obstacles.iter().enumerate() {
            let p = &self.place[k];
            let lerp = |a: &Vector3<f64>, b: &Vector3<f64>, s: f64| a + (b - a) * s;
            let tk = match (&o.shape, &p.start, &p.end) {
                (
                    Shape::Plane { .. },
                    Placed::Plane {
                        point: qa,
                        normal: na,
                    },
                    Placed::Plane {
                        point: qb,
                        normal: nb,
                    },
                ) => {
                    let (q0, q1) = (lerp(qa, qb, s0), lerp(qa, qb, s1));
                    let (n0, n1) = (lerp(na, nb, s0).normalize(), lerp(na, nb, s1).normalize());
                    (0..n)
                        .into_par_iter()
                        .with_min_len(1024)
                        .map(|v| {
                            ccd::point_plane_closing(
                                &x[v], &end[v], &q0, &q1, &n0, &n1, xi, 1.0, eta,
                            )
                            .unwrap_or(1.0)
                        })
                        .reduce(|| 1.0, f64::min)
                }
                (
                    Shape::Sphere { radius, .. },
                    Placed::Sphere { centre: ca },
                    Placed::Sphere { centre: cb },
                ) => {
                    let (c0, c1) = (lerp(ca, cb, s0), lerp(ca, cb, s1));
                    (0..n)
                        .into_par_iter()
                        .with_min_len(1024)
                        .map(|v| {
                            ccd::point_sphere_closing(
                                &x[v], &end[v], &c0, &c1, *radius, xi, 1.0, eta,
                            )
                            .unwrap_or(1.0)
                        })
                        .reduce(|| 1.0, f64::min)
                }
                _ => 1.0,
            };
            t = t.min(tk);
        }
        if cloth.stencil_len == 3 {
            t = t.min(self.mesh_step_bound(x, dx, moving, eta));
        }
        Ok(t.clamp(0.0, 1.0))
    }

    fn set_trial(&mut self, alpha: f64) {
        self.s_trial = if alpha >= 1.0 {
            self.s_target
        } else {
            self.s + alpha * (self.s_target - self.s)
        };
    }

    fn accept(&mut self, alpha: f64, x: &[Vector3<f64>]) -> Result<(), EvalError> {
        self.set_trial(alpha);
        self.s = self.s_trial;
        let (d2, active) = self.min_d2(x)?;
        self.stats.active = active;
        self.stats.max_active = self.stats.max_active.max(active);
        self.stats.min_distance = self.stats.min_distance.min(d2.sqrt());
        if self.params.stiffness == Stiffness::Auto {
            let k = updated_stiffness(
                self.previous_min_d2,
                d2,
                self.kappa_max,
                self.kappa,
                self.bbox_diagonal,
                self.params.barrier.thickness,
            );
            if k != self.kappa {
                self.kappa = k;
                self.stats.stiffness_updates += 1;
            }
        }
        self.stats.stiffness = self.kappa;
        self.previous_min_d2 = d2;
        Ok(())
    }

    fn relag(&mut self, x: &[Vector3<f64>]) -> Result<bool, EvalError> {
        if self.relags_left == 0 || self.obstacles.iter().all(|o| o.friction == 0.0) {
            return Ok(false);
        }
        self.relags_left -= 1;
        self.lag_at(x, self.s)?;
        Ok(true)
    }

    fn stats(&self) -> ActiveSetStats {
        self.stats
    }

    /// `[balanced (0 or 1), kappa, kappa_max, bbox_diagonal]` with the automatic stiffness (what IPC
    /// carries from step to step), empty with a fixed one.
    fn persistent(&self) -> Vec<f64> {
        match self.params.stiffness {
            Stiffness::Fixed(_) => Vec::new(),
            Stiffness::Auto => vec![
                if self.kappa_balanced { 1.0 } else { 0.0 },
                self.kappa,
                self.kappa_max,
                self.bbox_diagonal,
            ],
        }
    }

    fn restore_persistent(&mut self, data: &[f64]) -> Result<(), EvalError> {
        let expected = if self.params.stiffness == Stiffness::Auto {
            4
        } else {
            0
        };
        if data.len() != expected || data.iter().any(|v| !v.is_finite() && *v != f64::INFINITY) {
            return Err(EvalError::LengthMismatch {
                term: CONTACT,
                what: "persistent state (balanced, kappa, kappa_max, bbox_diagonal)",
                found: data.len(),
                expected,
            });
        }
        if let [balanced, kappa, kappa_max, diagonal] = *data {
            self.kappa_balanced = balanced != 0.0;
            self.kappa = kappa;
            self.kappa_max = kappa_max;
            self.bbox_diagonal = diagonal;
            self.stats.stiffness = kappa;
        }
        Ok(())
    }

    fn check_admissible(&self, x: &[Vector3<f64>]) -> Result<(), EvalError> {
        self.collisions(x, self.s_trial).map(|_| ())
    }
}

/// Whether the cloth at `x` may start a run against `obstacles` (where they are at `t = 0`) with
/// contact thickness `thickness`: no vertex behind a plane or inside a sphere, no pair of primitives at
/// or below the thickness, and no cloth edge through an obstacle triangle nor an obstacle edge through a
/// cloth triangle. For refusing a run's start before anything is written.
///
/// # Errors
/// [`ContactError::Touching`] naming the obstacle, the cloth's primitive and its distance (negative on
/// the wrong side, 0 for an intersection); [`ContactError::Invalid`] for an impossible thickness.
pub fn check_start(
    mesh: &TriMesh,
    x: &[Vector3<f64>],
    obstacles: &[Obstacle],
    thickness: f64,
) -> Result<(), ContactError> {
    let params = ContactParams {
        barrier: BarrierParams {
            dhat: f64::MIN_POSITIVE.max(1e-300),
            thickness,
        },
        ..ContactParams::new(1.0)
    };
    let masses = vec![1.0; mesh.num_vertices()];
    let (term, _) = contact_terms(mesh, &masses, obstacles.to_vec(), params)?;
    let touching = |v: Violation| ContactError::Touching {
        obstacle: obstacles[v.obstacle].name.clone(),
        primitive: primitive_name(&v.cloth),
        distance: v.distance,
        thickness,
    };
    term.collisions_checked(x, 0.0).map_err(touching)?;
    // intersections that no distance of the barrier's pairs sees: an edge through a triangle
    for (k, (o, p)) in obstacles.iter().zip(&term.place).enumerate() {
        let (Shape::Mesh(m), Placed::Mesh { vertices }) = (&o.shape, &p.start) else {
            continue;
        };
        let tri_box = |t: [Vector3<f64>; 3]| Aabb::from_points(t.iter());
        let obstacle_faces: Vec<Aabb> = m
            .triangles()
            .iter()
            .map(|t| tri_box(t.map(|v| vertices[v as usize])))
            .collect();
        let cloth_edges: Vec<Aabb> = term
            .cloth
            .edges
            .iter()
            .map(|e| Aabb::from_points([&x[e[0] as usize], &x[e[1] as usize]]))
            .collect();
        for (e, f) in Bvh::new(&obstacle_faces).query_all(&cloth_edges) {
            let ce = term.cloth.edges[e as usize];
            let t = m.triangles()[f as usize].map(|v| vertices[v as usize]);
            if segment_meets_triangle(&x[ce[0] as usize], &x[ce[1] as usize], &t) {
                return Err(touching(Violation {
                    obstacle: k,
                    cloth: ce.to_vec(),
                    distance: 0.0,
                }));
            }
        }
        let cloth_faces: Vec<Aabb> = term
            .cloth
            .faces
            .iter()
            .map(|t| tri_box(t.map(|v| x[v as usize])))
            .collect();
        let obstacle_edges: Vec<Aabb> = m
            .edges()
            .iter()
            .map(|e| Aabb::from_points([&vertices[e[0] as usize], &vertices[e[1] as usize]]))
            .collect();
        for (oe, f) in Bvh::new(&cloth_faces).query_all(&obstacle_edges) {
            let ev = m.edges()[oe as usize];
            let tri = term.cloth.faces[f as usize];
            if segment_meets_triangle(
                &vertices[ev[0] as usize],
                &vertices[ev[1] as usize],
                &tri.map(|v| x[v as usize]),
            ) {
                return Err(touching(Violation {
                    obstacle: k,
                    cloth: tri.to_vec(),
                    distance: 0.0,
                }));
            }
        }
    }
    Ok(())
}

/// The barycentric weights of the projection of `p` on the plane of `t`, clamped to the triangle
/// (negative weights set to zero, renormalised).
fn clamped_barycentric(p: &Vector3<f64>, t: &[Vector3<f64>; 3]) -> [f64; 3] {
    let (e1, e2, q) = (t[1] - t[0], t[2] - t[0], p - t[0]);
    let (a, b, c, d, e) = (
        e1.dot(&e1),
        e1.dot(&e2),
        e2.dot(&e2),
        e1.dot(&q),
        e2.dot(&q),
    );
    let det = a * c - b * b;
    if det.is_nan() || det <= 0.0 {
        return [1.0 / 3.0; 3];
    }
    let (u, v) = ((c * d - b * e) / det, (a * e - b * d) / det);
    let w = [(1.0 - u - v).max(0.0), u.max(0.0), v.max(0.0)];
    let sum = w[0] + w[1] + w[2];
    [w[0] / sum, w[1] / sum, w[2] / sum]
}

/// Whether the closed segment `p q` meets the closed triangle `t` (orientation tests; touching counts).
fn segment_meets_triangle(p: &Vector3<f64>, q: &Vector3<f64>, t: &[Vector3<f64>; 3]) -> bool {
    let orient = |a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>, d: &Vector3<f64>| {
        (b - a).cross(&(c - a)).dot(&(d - a))
    };
    let (sp, sq) = (
        orient(&t[0], &t[1], &t[2], p),
        orient(&t[0], &t[1], &t[2], q),
    );
    if (sp > 0.0 && sq > 0.0) || (sp < 0.0 && sq < 0.0) {
        return false;
    }
    if sp == 0.0 && sq == 0.0 {
        return false; // coplanar: the barrier's own pairs see this case at distance zero
    }
    let s = [
        orient(p, q, &t[0], &t[1]),
        orient(p, q, &t[1], &t[2]),
        orient(p, q, &t[2], &t[0]),
    ];
    s.iter().all(|&v| v >= 0.0) || s.iter().all(|&v| v <= 0.0)
}
