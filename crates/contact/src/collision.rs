//! Collisions: the pairs of primitives closer than the activation distance at a state, each with its
//! distance type, weight and the one generic energy every derivative is taken from.
//!
//! The set is built as the IPC Toolkit builds its `NormalCollisions` (ipctk 1.6.1, default settings:
//! weight 1 per collision, no area weighting), so that drape's contact energy equals ipctk's on the same
//! configuration:
//!
//! * a plane or a sphere: one collision per cloth vertex within reach, at the exact point-shape distance;
//! * a mesh obstacle: the candidates cloth vertex - obstacle triangle, cloth edge - obstacle edge and
//!   obstacle vertex - cloth triangle. A point-triangle candidate whose closest feature is an edge or a
//!   vertex becomes a point-edge or point-point collision, an edge-edge candidate whose closest features
//!   are an end becomes point-edge or point-point; a point-edge or point-point collision found from several
//!   candidates is kept once with their weights summed. An edge-edge candidate whose edges are nearly
//!   parallel (`|ea x eb|^2 < eps_x`, the mollifier's threshold from the rest lengths) stays an edge-edge
//!   collision with its actual distance type and is multiplied by the mollifier.
//!
//! Every collision's energy is `kappa w m(x) b(d^2(x) - xi^2, x_hat)` ([`unit_energy`] is everything but
//! `kappa w`), written once for `f64` and for dual numbers: its gradient and Hessian with respect to the
//! cloth's nodes, and the mixed derivative with respect to an obstacle's motion parameter, are AD of that
//! one function.

use drape_energy::Scalar;
use nalgebra::{SMatrix, SVector, Vector3};
use num_dual::{Dual2SVec64, DualSVec64};

use crate::barrier::BarrierParams;
use crate::distance::{
    EdgeEdgeType, PointEdgeType, PointTriangleType, edge_edge_cross_sq, edge_edge_mollifier,
    edge_edge_sq, edge_edge_type, point_edge_type, point_line_sq, point_plane_sq, point_point_sq,
    point_triangle_type,
};

/// What a collision is between. "Cloth" primitives are nodes of the potential; "obstacle" primitives
/// are vertices of a mesh obstacle (or the plane's or sphere's own geometry).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    /// A cloth vertex and a plane (signed distance, the cloth's side positive).
    PointPlane,
    /// A cloth vertex and a sphere (`|p - c| - r`).
    PointSphere,
    /// A cloth vertex and an obstacle triangle's interior (the distance to its plane).
    VertexFace,
    /// A cloth vertex and an obstacle edge's interior (the distance to its line).
    VertexEdge,
    /// A cloth vertex and an obstacle vertex.
    VertexVertex,
    /// An obstacle vertex and a cloth triangle's interior.
    FaceVertex,
    /// An obstacle vertex and a cloth edge's interior.
    EdgeVertex,
    /// A cloth edge and an obstacle edge, mollified; the type is the distance's case.
    EdgeEdge(EdgeEdgeTypeKey),
}

/// [`EdgeEdgeType`] as an ordered key (for sorting collisions).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EdgeEdgeTypeKey(u8);

impl EdgeEdgeTypeKey {
    pub fn new(t: EdgeEdgeType) -> EdgeEdgeTypeKey {
        EdgeEdgeTypeKey(match t {
            EdgeEdgeType::Vertices(i, j) => 2 * i + j,
            EdgeEdgeType::VertexOfB(j) => 4 + j,
            EdgeEdgeType::VertexOfA(i) => 6 + i,
            EdgeEdgeType::Interior => 8,
        })
    }

    pub fn get(self) -> EdgeEdgeType {
        match self.0 {
            k @ 0..=3 => EdgeEdgeType::Vertices(k / 2, k % 2),
            k @ 4..=5 => EdgeEdgeType::VertexOfB(k - 4),
            k @ 6..=7 => EdgeEdgeType::VertexOfA(k - 6),
            _ => EdgeEdgeType::Interior,
        }
    }
}

impl Kind {
    /// The number of cloth nodes the collision reads.
    pub fn cloth_len(self) -> usize {
        match self {
            Kind::PointPlane
            | Kind::PointSphere
            | Kind::VertexFace
            | Kind::VertexEdge
            | Kind::VertexVertex => 1,
            Kind::EdgeVertex | Kind::EdgeEdge(_) => 2,
            Kind::FaceVertex => 3,
        }
    }

    /// The number of obstacle points it reads: mesh vertices, or for a plane its point and normal, for
    /// a sphere its centre.
    pub fn obstacle_len(self) -> usize {
        match self {
            Kind::PointPlane => 2,
            Kind::PointSphere | Kind::VertexVertex | Kind::FaceVertex | Kind::EdgeVertex => 1,
            Kind::VertexEdge | Kind::EdgeEdge(_) => 2,
            Kind::VertexFace => 3,
        }
    }

    /// A short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Kind::PointPlane => "point-plane",
            Kind::PointSphere => "point-sphere",
            Kind::VertexFace => "point-triangle",
            Kind::VertexEdge => "point-edge",
            Kind::VertexVertex => "point-point",
            Kind::FaceVertex => "triangle-point",
            Kind::EdgeVertex => "edge-point",
            Kind::EdgeEdge(_) => "edge-edge",
        }
    }
}

/// One collision at a state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Collision {
    pub kind: Kind,
    /// The obstacle's index.
    pub obstacle: u32,
    /// The cloth nodes, in the kernel's order (the first [`Kind::cloth_len`]).
    pub cloth: [u32; 3],
    /// The obstacle's vertices, in the kernel's order (the first [`Kind::obstacle_len`]; unused for a
    /// plane or a sphere).
    pub prim: [u32; 3],
    /// ipctk's weight: 1, or the number of candidates a merged point-edge or point-point collision came
    /// from.
    pub weight: f64,
    /// The mollifier's threshold `eps_x` (m^4) of an edge-edge collision; 0 otherwise.
    pub eps_x: f64,
    /// The coupling stencil whose Hessian blocks it writes, and its cloth nodes' slots there.
    pub host: u32,
    pub slots: [u8; 3],
}

impl Collision {
    /// The sort key: ipctk's merge key (kind, obstacle, cloth primitive, obstacle primitive).
    pub fn key(&self) -> (Kind, u32, [u32; 3], [u32; 3]) {
        (self.kind, self.obstacle, self.cloth, self.prim)
    }
}

/// The obstacle's geometry a collision reads, at the motion parameter `s`: point `j` at
/// `start[j] + s (end[j] - start[j])`. For a plane the points are `[point, normal]` (the normal is
/// normalised by the kernel), for a sphere `[centre]`, for a mesh the collision's vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstaclePoints {
    pub start: [Vector3<f64>; 3],
    pub end: [Vector3<f64>; 3],
    /// A sphere's radius (m); unused otherwise.
    pub radius: f64,
}

impl ObstaclePoints {
    /// The points at `s`, in `T`.
    #[inline]
    pub fn at<T: Scalar>(&self, s: T, n: usize) -> [Vector3<T>; 3] {
        std::array::from_fn(|j| {
            if j < n {
                let a = self.start[j].map(T::from);
                let d = (self.end[j] - self.start[j]).map(T::from);
                a + d * s
            } else {
                Vector3::zeros()
            }
        })
    }

    /// Whether the points move within the step.
    pub fn moves(&self, n: usize) -> bool {
        (0..n).any(|j| self.start[j] != self.end[j])
    }
}

/// The squared distance of a collision of kind `kind`, and for a plane or a sphere whether the point is
/// on the admissible side (`false`: at or behind the plane, at or inside the sphere).
#[inline]
pub fn distance_sq<T: Scalar>(
    kind: Kind,
    cloth: &[Vector3<T>; 3],
    obs: &[Vector3<T>; 3],
    radius: f64,
) -> (T, bool) {
    match kind {
        Kind::PointPlane => {
            let n = obs[1] / obs[1].norm();
            let s = (cloth[0] - obs[0]).dot(&n);
            (s * s, s.re() > 0.0)
        }
        Kind::PointSphere => {
            let r = (cloth[0] - obs[0]).norm() - radius;
            (r * r, r.re() > 0.0)
        }
        Kind::VertexFace => (point_plane_sq(&cloth[0], &obs[0], &obs[1], &obs[2]), true),
        Kind::VertexEdge => (point_line_sq(&cloth[0], &obs[0], &obs[1]), true),
        Kind::VertexVertex => (point_point_sq(&cloth[0], &obs[0]), true),
        Kind::FaceVertex => (
            point_plane_sq(&obs[0], &cloth[0], &cloth[1], &cloth[2]),
            true,
        ),
        Kind::EdgeVertex => (point_line_sq(&obs[0], &cloth[0], &cloth[1]), true),
        Kind::EdgeEdge(t) => (
            edge_edge_sq([&cloth[0], &cloth[1]], [&obs[0], &obs[1]], t.get()),
            true,
        ),
    }
}

/// The energy of one collision without `kappa w`: `m(x) b(d^2 - xi^2, x_hat)`, `m` the edge-edge
/// mollifier (1 for every other kind), `+inf` on the wrong side of a plane or a sphere.
#[inline]
pub fn unit_energy<T: Scalar>(
    kind: Kind,
    cloth: &[Vector3<T>; 3],
    obs: &[Vector3<T>; 3],
    radius: f64,
    eps_x: f64,
    barrier: &BarrierParams,
) -> T {
    let (d2, admissible) = distance_sq(kind, cloth, obs, radius);
    if !admissible {
        return T::from(f64::INFINITY);
    }
    let b = barrier.value(d2);
    match kind {
        Kind::EdgeEdge(_) => {
            edge_edge_mollifier(
                edge_edge_cross_sq(&cloth[0], &cloth[1], &obs[0], &obs[1]),
                eps_x,
            ) * b
        }
        _ => b,
    }
}

/// One collision's derivatives with respect to its cloth nodes (local DOF `3a + i`, coordinate `i` of
/// cloth node `a`), and the mixed derivative with respect to the obstacle's motion parameter.
#[derive(Clone, Copy, Debug)]
pub struct Local {
    pub energy: f64,
    pub gradient: [f64; 9],
    pub hessian: [[f64; 9]; 9],
    /// `d gradient / d s` (zero unless asked for).
    pub motion: [f64; 9],
}

impl Local {
    fn zero() -> Local {
        Local {
            energy: 0.0,
            gradient: [0.0; 9],
            hessian: [[0.0; 9]; 9],
            motion: [0.0; 9],
        }
    }
}

/// The derivatives of `scale * unit_energy` for collision `c` with cloth positions `cloth` (the first
/// `c.kind.cloth_len()`), obstacle points `obs` at `s`; with `motion`, the derivative in `s` too.
/// `order` 0: the value only, 1: and the gradient, 2: and the Hessian.
#[allow(clippy::too_many_arguments)] // the collision, both sides' points and the motion, as the callers hold them
pub fn derivatives(
    c: &Collision,
    cloth: &[Vector3<f64>; 3],
    obs: &ObstaclePoints,
    s: f64,
    scale: f64,
    barrier: &BarrierParams,
    order: u8,
    motion: bool,
) -> Local {
    let k = c.kind.cloth_len();
    let n = c.kind.obstacle_len();
    if order == 0 {
        let o = obs.at(s, n);
        let mut out = Local::zero();
        out.energy = scale * unit_energy(c.kind, cloth, &o, obs.radius, c.eps_x, barrier);
        return out;
    }
    macro_rules! ad {
        ($m:literal, $with_s:expr) => {{
            let mut flat = SVector::<f64, $m>::zeros();
            for a in 0..k {
                for i in 0..3 {
                    flat[3 * a + i] = cloth[a][i];
                }
            }
            if $with_s {
                flat[3 * k] = s;
            }
            if order == 1 {
                // the gradient alone by first-order duals: second-order ones cost it about four times
                // as much
                let (value, g) = num_dual::gradient(
                    |y: SVector<DualSVec64<$m>, $m>| {
                        flat_energy(&y, c, obs, s, $with_s, scale, barrier)
                    },
                    &flat,
                );
                collect::<$m>(value, &g, &SMatrix::zeros(), 3 * k, $with_s)
            } else {
                let (value, g, h) = num_dual::hessian(
                    |y: SVector<Dual2SVec64<$m>, $m>| {
                        flat_energy(&y, c, obs, s, $with_s, scale, barrier)
                    },
                    &flat,
                );
                collect::<$m>(value, &g, &h, 3 * k, $with_s)
            }
        }};
    }
    match (k, motion) {
        (1, false) => ad!(3, false),
        (1, true) => ad!(4, true),
        (2, false) => ad!(6, false),
        (2, true) => ad!(7, true),
        (3, false) => ad!(9, false),
        _ => ad!(10, true),
    }
}

/// `scale * unit_energy` as a function of a collision's flat local unknowns `y`: the cloth nodes'
/// coordinates (node-major, `x y z` each), then, `with_s`, the obstacle's motion parameter (else `s`).
#[allow(clippy::too_many_arguments)] // the collision, its obstacle side and the motion, as `derivatives` holds them
fn flat_energy<T: Scalar, const M: usize>(
    y: &SVector<T, M>,
    c: &Collision,
    obs: &ObstaclePoints,
    s: f64,
    with_s: bool,
    scale: f64,
    barrier: &BarrierParams,
) -> T {
    let k = c.kind.cloth_len();
    let xs: [Vector3<T>; 3] = std::array::from_fn(|a| {
        if a < k {
            Vector3::new(y[3 * a], y[3 * a + 1], y[3 * a + 2])
        } else {
            Vector3::zeros()
        }
    });
    let sv = if with_s { y[3 * k] } else { T::from(s) };
    let o = obs.at(sv, c.kind.obstacle_len());
    unit_energy(c.kind, &xs, &o, obs.radius, c.eps_x, barrier) * scale
}

fn collect<const M: usize>(
    value: f64,
    g: &SVector<f64, M>,
    h: &SMatrix<f64, M, M>,
    dofs: usize,
    with_s: bool,
) -> Local {
    let mut out = Local::zero();
    out.energy = value;
    for i in 0..dofs {
        out.gradient[i] = g[i];
        for j in 0..dofs {
            out.hessian[i][j] = h[(i, j)];
        }
        if with_s {
            out.motion[i] = h[(i, dofs)];
        }
    }
    out
}

/// A point-triangle candidate (a point against a triangle's closed set) at its closest feature: the
/// collision's kind and which of the triangle's corners it reads (`[k]` for a vertex, `[k, k + 1]` for
/// an edge, `[0, 1, 2]` for the interior), with its squared distance.
pub fn classify_point_triangle(
    p: &Vector3<f64>,
    t: [&Vector3<f64>; 3],
) -> (PointTriangleType, f64) {
    let ty = point_triangle_type(p, t[0], t[1], t[2]);
    (ty, crate::distance::point_triangle_sq(p, t, ty))
}

/// A point-edge case's squared distance.
pub fn classify_point_edge(
    p: &Vector3<f64>,
    e0: &Vector3<f64>,
    e1: &Vector3<f64>,
) -> (PointEdgeType, f64) {
    let ty = point_edge_type(p, e0, e1);
    (ty, crate::distance::point_edge_sq(p, e0, e1, ty))
}

/// An edge-edge candidate's case and squared distance.
pub fn classify_edge_edge(a: [&Vector3<f64>; 2], b: [&Vector3<f64>; 2]) -> (EdgeEdgeType, f64) {
    let ty = edge_edge_type(a[0], a[1], b[0], b[1]);
    (ty, edge_edge_sq(a, b, ty))
}
