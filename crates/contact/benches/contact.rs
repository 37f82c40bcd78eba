//! What contact costs: the barrier per collision, the CCD step bound of a whole step, and one Newton
//! iteration's contact work on a cloth settled on a sphere (issue 21; the figures are in
//! docs/performance.md, "Contact").
//!
//! * **`barrier`**: the contact term's energy + gradient + projected Hessian (`Projection::Clamp`, the
//!   contact model's default), assembled by `Potential::gradient_hessian` on a potential holding the
//!   barrier alone, per collision, on 1 and 2 threads; and the per-collision kernel alone
//!   (`drape_contact::collision::derivatives` at order 2 plus the clamp projection of the cloth's block,
//!   one thread, no assembly; for the mesh also by the number of cloth nodes, with and without the
//!   projection). The kernel's collisions are found here by the term's own rules (candidates from BVHs,
//!   classified and merged as ipctk merges them) and asserted to be as many as the term's. Three
//!   obstacles, kappa fixed at 1, d-hat 1 mm, thickness 0:
//!   - *plane*: `z = 0` under a 1 m cloth of 101^2 vertices, every vertex 0.2-0.8 mm above it
//!     (10,201 collisions);
//!   - *sphere*: radius 0.5 m, a 101^2 grid over 0.7 m projected onto its cap, 0.2-0.8 mm outside it;
//!   - *mesh*: a bumpy ground `z = 0.01 sin 3x cos 2y` (100^2 cells over `[-1, 1]^2`, 20,000 triangles)
//!     under a 0.66 m cloth of 34^2 vertices (33^2 cells, the ground's 2 cm spacing) turned by 0.3 rad,
//!     every vertex 0.2-0.8 mm above the ground's surface: about 10.6k collisions, most of them edge-edge.
//!     For the mesh the whole-term figure is given twice: with the term's candidate cache warm (as every
//!     evaluation along a Newton step's line finds it) and cold (the first evaluation of a new term,
//!     which queries the obstacle's BVHs).
//! * **`ccd`**: `StateDependent::max_step` of a 1 m cloth of 101^2 vertices (turned by 0.3 rad) moving
//!   from 5 mm above the same ground to 5 mm below it, with a lateral shear of up to 2 mm: candidates
//!   (the swept boxes against the obstacle's BVHs) and CCD of every candidate, on 1 and 2 threads.
//! * **`settled`** (only when `DRAPE_BENCH_STATE` names an OBJ of a cloth's vertex positions and
//!   triangles, as `validation/bench/contact.py --sphere` writes from `drape run`'s final state): the
//!   contact work of a backward-Euler step on that cloth against the sphere of radius 0.25 m at the
//!   origin (d-hat 1 mm, automatic kappa, density 0.2 kg/m^2 for the masses kappa reads): `begin_step`,
//!   `init_stiffness`, and per Newton iteration the term's `gradient_hessian`, `max_step` (every vertex
//!   moved 1 mm down), a line-search `value` and `accept`. One thread and two.
//!
//! The geometry is analytic and deterministic; `validation/bench/contact.py` builds the same
//! configurations for ipctk with the same formulas (the functions below and there have the same names),
//! runs this binary and prints both side by side. Each line `RESULT {json}` is for that script.
//!
//! Timing: every figure is the best (minimum) over rounds of repeats; the rounds alternate the thread
//! counts so that a burst of load on a shared machine spoils a round of each rather than all of one.
//! Nothing is asserted about time; the values are checked finite and the collision counts against what
//! was built. About half a minute in all. Run:
//!
//! ```sh
//! cargo bench -p drape-contact --bench contact                 # barrier and ccd
//! cargo bench -p drape-contact --bench contact -- barrier      # one section (barrier, ccd, settled)
//! DRAPE_BENCH_STATE=settled.obj cargo bench -p drape-contact --bench contact -- settled
//! ```

use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::Instant;

use drape_contact::barrier::BarrierParams;
use drape_contact::broad::{Aabb, Bvh};
use drape_contact::collision::{
    Collision, EdgeEdgeTypeKey, Kind, ObstaclePoints, classify_edge_edge, classify_point_triangle,
    derivatives,
};
use drape_contact::distance::{
    EdgeEdgeType, PointTriangleType, edge_edge_cross_sq, edge_edge_mollifier_threshold,
};
use drape_contact::{ContactBarrier, ContactParams, Obstacle, Stiffness, contact_terms};
use drape_energy::lumped_masses;
use drape_forces::{
    Energy, Potential, Projection, StateDependent, Stencil, StepStart, SupportedStencil,
};
use drape_mesh::TriMesh;
use nalgebra::{Matrix3, Vector3};

/// The barrier's activation distance d-hat (m).
const DHAT: f64 = 1e-3;
/// The fixed barrier stiffness of the `barrier` and `ccd` sections (ipctk's `BarrierPotential(dhat,
/// kappa)`).
const KAPPA: f64 = 1.0;
/// Cells per side of the ground over `[-1, 1]^2`.
const GROUND_CELLS: usize = 100;
/// How far every cloth is turned about z (rad), so that no cloth edge is parallel to a ground edge.
const ANGLE: f64 = 0.3;

type V3 = Vector3<f64>;

// --- the configurations (validation/bench/contact.py has the same functions) --------------------------

/// The ground's height at `(x, y)` (m).
fn ground_height(x: f64, y: f64) -> f64 {
    0.01 * (3.0 * x).sin() * (2.0 * y).cos()
}

/// A cloth vertex's gap above the obstacle at `(x, y)`: 0.2-0.8 d-hat (m).
fn clearance(x: f64, y: f64) -> f64 {
    DHAT * (0.5 + 0.3 * (17.0 * x + 11.0 * y).sin())
}

/// The triangles of a grid of `(nx + 1) x (ny + 1)` vertices numbered row by row.
fn grid_triangles(nx: usize, ny: usize) -> Vec<[u32; 3]> {
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut t = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    t
}

/// The bumpy ground: `GROUND_CELLS^2` cells over `[-1, 1]^2`.
fn ground() -> TriMesh {
    let n = GROUND_CELLS;
    let s = |a: usize| -1.0 + 2.0 * a as f64 / n as f64;
    let x = (0..(n + 1) * (n + 1))
        .map(|k| {
            let (u, v) = (s(k % (n + 1)), s(k / (n + 1)));
            V3::new(u, v, ground_height(u, v))
        })
        .collect();
    TriMesh::new(x, grid_triangles(n, n)).expect("the ground is a valid mesh")
}

/// A square cloth of `cells^2` cells and side `side` (m), centred at the origin, turned by `ANGLE`
/// about z, at z = 0: vertex positions and triangles.
fn cloth(cells: usize, side: f64) -> (Vec<V3>, Vec<[u32; 3]>) {
    let n = cells + 1;
    let s = |a: usize| -0.5 * side + side * a as f64 / cells as f64;
    let (c, sn) = (ANGLE.cos(), ANGLE.sin());
    let x = (0..n * n)
        .map(|k| {
            let (u, v) = (s(k % n), s(k / n));
            V3::new(c * u - sn * v, sn * u + c * v, 0.0)
        })
        .collect();
    (x, grid_triangles(cells, cells))
}

/// The plane configuration: a 1 m cloth of 101^2 vertices `clearance` above `z = 0`.
fn plane_cloth() -> (Vec<V3>, Vec<[u32; 3]>) {
    let (mut x, t) = cloth(100, 1.0);
    for p in &mut x {
        p.z = clearance(p.x, p.y);
    }
    (x, t)
}

/// The sphere of the sphere configuration (m).
const SPHERE_RADIUS: f64 = 0.5;

/// The sphere configuration: a 101^2 grid over 0.7 m at height `SPHERE_RADIUS`, projected onto the
/// sphere about the origin and lifted `clearance` outside it.
fn sphere_cloth() -> (Vec<V3>, Vec<[u32; 3]>) {
    let (mut x, t) = cloth(100, 0.7);
    for p in &mut x {
        let gap = clearance(p.x, p.y);
        *p = V3::new(p.x, p.y, SPHERE_RADIUS).normalize() * (SPHERE_RADIUS + gap);
    }
    (x, t)
}

/// The mesh configuration: a 0.66 m cloth of 34^2 vertices `clearance` above the ground's height.
fn ground_cloth() -> (Vec<V3>, Vec<[u32; 3]>) {
    let (mut x, t) = cloth(33, 0.66);
    for p in &mut x {
        p.z = ground_height(p.x, p.y) + clearance(p.x, p.y);
    }
    (x, t)
}

/// The CCD configuration: a 1 m cloth of 101^2 vertices from 5 mm above the ground to 5 mm below it,
/// sheared by up to 2 mm: the start positions and the step.
fn ccd_trajectory() -> (Vec<V3>, Vec<V3>, Vec<[u32; 3]>) {
    let (flat, t) = cloth(100, 1.0);
    let x0: Vec<V3> = flat
        .iter()
        .map(|p| V3::new(p.x, p.y, ground_height(p.x, p.y) + 5e-3))
        .collect();
    let dx: Vec<V3> = flat
        .iter()
        .map(|p| V3::new(2e-3 * (5.0 * p.y).sin(), 2e-3 * (4.0 * p.x).cos(), -1e-2))
        .collect();
    (x0, dx, t)
}

// --- timing ------------------------------------------------------------------------------------------

/// One pool per thread count (1, 2).
fn pools() -> [rayon::ThreadPool; 2] {
    [1, 2].map(|threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a rayon pool")
    })
}

/// The best time (s) of one call of `f`, over `rounds` rounds of `repeats` calls, on 1 and on 2 threads
/// (rounds alternate the pools).
fn best_per_pool(
    pools: &[rayon::ThreadPool; 2],
    rounds: usize,
    repeats: usize,
    mut f: impl FnMut() + Send,
) -> [f64; 2] {
    let mut best = [f64::INFINITY; 2];
    for _ in 0..rounds {
        for (slot, pool) in pools.iter().enumerate() {
            pool.install(|| {
                for _ in 0..repeats {
                    let t = Instant::now();
                    f();
                    best[slot] = best[slot].min(t.elapsed().as_secs_f64());
                }
            });
        }
    }
    best
}

/// The best time (s) of `f` on the calling thread, over `rounds` x `repeats` calls.
fn best_here(rounds: usize, repeats: usize, mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..rounds * repeats {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    best
}

/// Prints one `RESULT {json}` line for `validation/bench/contact.py` (values already JSON).
fn result(fields: &[(&str, String)]) {
    let body: Vec<String> = fields
        .iter()
        .map(|(k, v)| format!("\"{k}\": {v}"))
        .collect();
    println!("RESULT {{{}}}", body.join(", "));
}

/// A JSON string.
fn quoted(s: &str) -> String {
    format!("\"{s}\"")
}

// --- the barrier ---------------------------------------------------------------------------------------

/// The contact barrier of `x`'s cloth (triangles `t`) against `obstacle`, kappa fixed at `KAPPA`.
fn fixed_barrier(x: &[V3], t: &[[u32; 3]], obstacle: &Obstacle) -> ContactBarrier {
    let mesh = TriMesh::new(x.to_vec(), t.to_vec()).expect("a valid cloth");
    let params = ContactParams {
        stiffness: Stiffness::Fixed(KAPPA),
        ..ContactParams::new(DHAT)
    };
    let (barrier, _) = contact_terms(&mesh, &vec![1.0; x.len()], vec![obstacle.clone()], params)
        .expect("the contact term");
    barrier
}

/// The term's collisions at `x` by kind name, their number and the energy.
fn census(term: &ContactBarrier, x: &[V3]) -> (BTreeMap<&'static str, usize>, usize, f64) {
    let cols = term.collisions_at(x).expect("an admissible configuration");
    let mut kinds = BTreeMap::new();
    for c in &cols {
        *kinds.entry(c.0).or_insert(0) += 1;
    }
    let energy = term.value(x).expect("a finite energy");
    assert!(energy.is_finite() && energy > 0.0, "energy {energy}");
    (kinds, cols.len(), energy)
}

/// What one collision's kernel reads: the collision, its cloth points and the obstacle's points.
struct KernelInput {
    c: Collision,
    cloth: [V3; 3],
    obs: ObstaclePoints,
}

fn collision(kind: Kind, cloth: [u32; 3], prim: [u32; 3]) -> Collision {
    Collision {
        kind,
        obstacle: 0,
        cloth,
        prim,
        weight: 1.0,
        eps_x: 0.0,
        host: 0,
        slots: [0; 3],
    }
}

/// Every cloth vertex against an analytic obstacle (a plane: points `[point, normal]`; a sphere:
/// `[centre]` and its radius).
fn analytic_inputs(x: &[V3], kind: Kind, points: [V3; 3], radius: f64) -> Vec<KernelInput> {
    let obs = ObstaclePoints {
        start: points,
        end: points,
        radius,
    };
    (0..x.len())
        .map(|v| KernelInput {
            c: collision(kind, [v as u32, 0, 0], [0; 3]),
            cloth: [x[v], V3::zeros(), V3::zeros()],
            obs,
        })
        .collect()
}

/// The collisions of the cloth `x` (triangles `t`) with the mesh obstacle `g`, found, classified and
/// merged as the contact term finds them (cloth vertex - obstacle triangle, cloth edge - obstacle edge,
/// obstacle vertex - cloth triangle; `drape_contact`'s term.rs), with the points each kernel reads.
fn mesh_inputs(x: &[V3], t: &[[u32; 3]], g: &TriMesh) -> Vec<KernelInput> {
    let barrier = BarrierParams {
        dhat: DHAT,
        thickness: 0.0,
    };
    let cloth = TriMesh::new(x.to_vec(), t.to_vec()).expect("a valid cloth");
    let (gx, ce, ge) = (
        g.positions(),
        cloth.edges().vertices(),
        g.edges().vertices(),
    );
    let boxes = |prims: &mut dyn Iterator<Item = Vec<V3>>| -> Vec<Aabb> {
        prims
            .map(|p| Aabb::from_points(p.iter()).inflated(DHAT))
            .collect()
    };
    let at = |p: &[V3], ids: &[u32]| ids.iter().map(|&v| p[v as usize]).collect::<Vec<V3>>();
    let sorted2 = |a: u32, b: u32| [a.min(b), a.max(b), 0];
    let mut out: Vec<Collision> = Vec::new();
    // cloth vertex - obstacle triangle
    let faces = Bvh::new(&boxes(&mut g.triangles().iter().map(|f| at(gx, f))));
    let points: Vec<Aabb> = x.iter().map(Aabb::point).collect();
    for (v, f) in faces.query_all(&points) {
        let tri = g.triangles()[f as usize];
        let tp = tri.map(|k| gx[k as usize]);
        let (ty, d2) = classify_point_triangle(&x[v as usize], [&tp[0], &tp[1], &tp[2]]);
        if !barrier.is_active(d2) {
            continue;
        }
        let c = [v, 0, 0];
        out.push(match ty {
            PointTriangleType::Interior => collision(Kind::VertexFace, c, tri),
            PointTriangleType::Edge(e) => collision(
                Kind::VertexEdge,
                c,
                sorted2(tri[e as usize], tri[(e as usize + 1) % 3]),
            ),
            PointTriangleType::Vertex(i) => {
                collision(Kind::VertexVertex, c, [tri[i as usize], 0, 0])
            }
        });
    }
    // cloth edge - obstacle edge
    let edges = Bvh::new(&boxes(&mut ge.iter().map(|e| at(gx, e))));
    let cloth_edges: Vec<Aabb> = ce
        .iter()
        .map(|e| Aabb::from_points(at(x, e).iter()))
        .collect();
    for (e, oe) in edges.query_all(&cloth_edges) {
        let (a, b) = (ce[e as usize], ge[oe as usize]);
        let (pa, pb) = (a.map(|k| x[k as usize]), b.map(|k| gx[k as usize]));
        let (ty, d2) = classify_edge_edge([&pa[0], &pa[1]], [&pb[0], &pb[1]]);
        if !barrier.is_active(d2) {
            continue;
        }
        let eps_x = edge_edge_mollifier_threshold(&pa[0], &pa[1], &pb[0], &pb[1]);
        let mollified = edge_edge_cross_sq(&pa[0], &pa[1], &pb[0], &pb[1]) < eps_x;
        out.push(if mollified || ty == EdgeEdgeType::Interior {
            Collision {
                eps_x,
                ..collision(
                    Kind::EdgeEdge(EdgeEdgeTypeKey::new(ty)),
                    [a[0], a[1], 0],
                    [b[0], b[1], 0],
                )
            }
        } else {
            match ty {
                EdgeEdgeType::Vertices(i, j) => collision(
                    Kind::VertexVertex,
                    [a[i as usize], 0, 0],
                    [b[j as usize], 0, 0],
                ),
                EdgeEdgeType::VertexOfA(i) => {
                    collision(Kind::VertexEdge, [a[i as usize], 0, 0], sorted2(b[0], b[1]))
                }
                EdgeEdgeType::VertexOfB(j) => {
                    collision(Kind::EdgeVertex, sorted2(a[0], a[1]), [b[j as usize], 0, 0])
                }
                EdgeEdgeType::Interior => unreachable!("handled above"),
            }
        });
    }
    // obstacle vertex - cloth triangle
    let vertices = Bvh::new(&boxes(&mut gx.iter().map(|p| vec![*p])));
    let cloth_faces: Vec<Aabb> = t
        .iter()
        .map(|f| Aabb::from_points(at(x, f).iter()))
        .collect();
    for (f, ov) in vertices.query_all(&cloth_faces) {
        let tri = t[f as usize];
        let tp = tri.map(|k| x[k as usize]);
        let (ty, d2) = classify_point_triangle(&gx[ov as usize], [&tp[0], &tp[1], &tp[2]]);
        if !barrier.is_active(d2) {
            continue;
        }
        let o = [ov, 0, 0];
        out.push(match ty {
            PointTriangleType::Interior => collision(Kind::FaceVertex, tri, o),
            PointTriangleType::Edge(e) => collision(
                Kind::EdgeVertex,
                sorted2(tri[e as usize], tri[(e as usize + 1) % 3]),
                o,
            ),
            PointTriangleType::Vertex(i) => {
                collision(Kind::VertexVertex, [tri[i as usize], 0, 0], o)
            }
        });
    }
    // one collision per key, weights summed (ipctk's merge)
    out.sort_by_key(|c| c.key());
    let mut merged: Vec<Collision> = Vec::with_capacity(out.len());
    for c in out {
        match merged.last_mut() {
            Some(last) if last.key() == c.key() => last.weight += c.weight,
            _ => merged.push(c),
        }
    }
    merged
        .into_iter()
        .map(|c| {
            let (k, n) = (c.kind.cloth_len(), c.kind.obstacle_len());
            let cloth = std::array::from_fn(|a| {
                if a < k {
                    x[c.cloth[a] as usize]
                } else {
                    V3::zeros()
                }
            });
            let pts = std::array::from_fn(|j| {
                if j < n {
                    gx[c.prim[j] as usize]
                } else {
                    V3::zeros()
                }
            });
            KernelInput {
                c,
                cloth,
                obs: ObstaclePoints {
                    start: pts,
                    end: pts,
                    radius: 0.0,
                },
            }
        })
        .collect()
}

/// The clamp projection of the first `N x N` node blocks of a collision's Hessian, as the term
/// projects the cloth's block; returns an entry so that nothing is optimised away.
fn project<const N: usize>(h: &[[f64; 9]; 9]) -> f64
where
    Stencil<N>: SupportedStencil<N>,
{
    let mut b: [[Matrix3<f64>; N]; N] = std::array::from_fn(|a| {
        std::array::from_fn(|c| Matrix3::from_fn(|i, j| h[3 * a + i][3 * c + j]))
    });
    <Stencil<N> as SupportedStencil<N>>::project(&mut b, Projection::Clamp);
    b[0][0][(0, 0)]
}

/// One collision's value + gradient + Hessian, projected (`project`, or not): the kernel the term runs
/// per collision.
fn kernel(input: &KernelInput, barrier: &BarrierParams, project_it: bool) -> f64 {
    let l = derivatives(
        &input.c,
        &input.cloth,
        &input.obs,
        1.0,
        KAPPA * input.c.weight,
        barrier,
        2,
        false,
    );
    let p = match input.c.kind.cloth_len() {
        _ if !project_it => l.hessian[0][0],
        1 => project::<1>(&l.hessian),
        2 => project::<2>(&l.hessian),
        _ => project::<3>(&l.hessian),
    };
    l.energy + l.gradient[0] + p
}

fn barrier_section(pools: &[rayon::ThreadPool; 2]) {
    println!("## barrier: energy + gradient + projected Hessian per collision");
    println!(
        "d-hat {DHAT} m, kappa {KAPPA}, clamp projection; best of rounds; whole term = Potential::gradient_hessian of the barrier alone"
    );
    println!();
    println!(
        "| obstacle | cloth vertices | collisions | kinds | whole term 1 thread | per pair | 2 threads | per pair | kernel per pair (1 thread) |"
    );
    println!("|---|---:|---:|---|---:|---:|---:|---:|---:|");
    let g = ground();
    let barrier = BarrierParams {
        dhat: DHAT,
        thickness: 0.0,
    };
    let plane = Obstacle::plane(V3::zeros(), V3::z()).expect("a plane");
    let sphere = Obstacle::sphere(V3::zeros(), SPHERE_RADIUS).expect("a sphere");
    let mesh = Obstacle::mesh(g.clone());
    type Config = (Vec<V3>, Vec<[u32; 3]>);
    let cases: [(&str, Config, &Obstacle); 3] = [
        ("plane", plane_cloth(), &plane),
        ("sphere", sphere_cloth(), &sphere),
        ("mesh", ground_cloth(), &mesh),
    ];
    let mut kernel_rows = Vec::new();
    for (name, (x, t), obstacle) in &cases {
        let term = fixed_barrier(x, t, obstacle);
        let (kinds, count, energy) = census(&term, x);
        if *name != "mesh" {
            assert_eq!(count, x.len(), "{name}: every cloth vertex is a collision");
        }
        let mut potential = Potential::new(x.len(), vec![Box::new(term)]).expect("a potential");
        let mut check = potential
            .gradient_hessian(x, Projection::Clamp)
            .expect("an evaluation")
            .energy;
        assert!(
            (check - energy).abs() <= 1e-12 * energy,
            "{name}: {check} vs {energy}"
        );
        let [h1, h2] = best_per_pool(pools, 5, 4, || {
            check = potential
                .gradient_hessian(x, Projection::Clamp)
                .expect("an evaluation")
                .energy;
            black_box(check);
        });
        // the split: finding the collisions and their energies (a value), and the gradient
        let [v1, _] = best_per_pool(pools, 3, 4, || {
            black_box(potential.value(x).expect("a value"));
        });
        let mut g_buf = vec![0.0; 3 * x.len()];
        let [gr1, _] = best_per_pool(pools, 3, 4, || {
            g_buf.fill(0.0);
            black_box(potential.add_gradient(x, &mut g_buf).expect("a gradient"));
        });
        // cold: a new term's first evaluation (the mesh obstacle's candidates queried from its BVHs)
        let cold = if *name == "mesh" {
            let mut best = [f64::INFINITY; 2];
            for _ in 0..3 {
                for (slot, pool) in pools.iter().enumerate() {
                    let term = fixed_barrier(x, t, obstacle);
                    let mut p = Potential::new(x.len(), vec![Box::new(term)]).expect("a potential");
                    pool.install(|| {
                        let t0 = Instant::now();
                        black_box(
                            p.gradient_hessian(x, Projection::Clamp)
                                .expect("an evaluation")
                                .energy,
                        );
                        best[slot] = best[slot].min(t0.elapsed().as_secs_f64());
                    });
                }
            }
            Some(best)
        } else {
            None
        };
        // the kernel alone, by number of cloth nodes
        let inputs = match *name {
            "plane" => analytic_inputs(
                x,
                Kind::PointPlane,
                [V3::zeros(), V3::z(), V3::zeros()],
                0.0,
            ),
            "sphere" => analytic_inputs(x, Kind::PointSphere, [V3::zeros(); 3], SPHERE_RADIUS),
            _ => mesh_inputs(x, t, &g),
        };
        assert_eq!(
            inputs.len(),
            count,
            "{name}: the kernel's collisions are the term's"
        );
        let all = best_here(5, 3, || {
            let s: f64 = inputs.iter().map(|i| kernel(i, &barrier, true)).sum();
            assert!(s.is_finite());
            black_box(s);
        });
        for k in 1..=3 {
            let group: Vec<&KernelInput> = inputs
                .iter()
                .filter(|i| i.c.kind.cloth_len() == k)
                .collect();
            if group.is_empty() || *name != "mesh" {
                continue;
            }
            let d = best_here(5, 3, || {
                black_box(group.iter().map(|i| kernel(i, &barrier, true)).sum::<f64>());
            });
            let raw = best_here(5, 3, || {
                black_box(
                    group
                        .iter()
                        .map(|i| kernel(i, &barrier, false))
                        .sum::<f64>(),
                );
            });
            let m = group.len() as f64;
            kernel_rows.push((name.to_string(), k, group.len(), d / m, raw / m));
        }
        let us = |s: f64| s * 1e6 / count as f64;
        let kinds_text = kinds
            .iter()
            .map(|(k, n)| format!("{k} {n}"))
            .collect::<Vec<_>>()
            .join(", ");
        println!(
            "| {name} | {} | {count} | {kinds_text} | {:.2} ms | {:.2} us | {:.2} ms | {:.2} us | {:.3} us |",
            x.len(),
            h1 * 1e3,
            us(h1),
            h2 * 1e3,
            us(h2),
            us(all)
        );
        if let Some([c1, c2]) = cold {
            println!(
                "| {name}, cold (first evaluation of a new term) | {} | {count} | | {:.2} ms | {:.2} us | {:.2} ms | {:.2} us | |",
                x.len(),
                c1 * 1e3,
                us(c1),
                c2 * 1e3,
                us(c2)
            );
        }
        println!(
            "|   split, 1 thread: value (collisions + energies) {:.2} ms, value + gradient {:.2} ms | | | | | | | | |",
            v1 * 1e3,
            gr1 * 1e3
        );
        let kinds_json = kinds
            .iter()
            .map(|(k, n)| format!("\"{k}\": {n}"))
            .collect::<Vec<_>>()
            .join(", ");
        let mut fields = vec![
            ("section", quoted("barrier")),
            ("obstacle", quoted(name)),
            ("vertices", x.len().to_string()),
            ("collisions", count.to_string()),
            ("kinds", format!("{{{kinds_json}}}")),
            ("energy", format!("{energy:e}")),
            ("term_1", format!("{h1:e}")),
            ("term_2", format!("{h2:e}")),
            ("value_1", format!("{v1:e}")),
            ("gradient_1", format!("{gr1:e}")),
            ("kernel_1", format!("{all:e}")),
        ];
        if let Some([c1, c2]) = cold {
            fields.push(("cold_1", format!("{c1:e}")));
            fields.push(("cold_2", format!("{c2:e}")));
        }
        result(&fields);
    }
    println!();
    println!(
        "Kernel per collision by the number of cloth nodes it reads (mesh obstacle, one thread):"
    );
    println!();
    println!(
        "| obstacle | cloth nodes | local DOFs | collisions | per pair | of which AD derivatives (unprojected) |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    for (name, k, n, d, raw) in kernel_rows {
        println!(
            "| {name} | {k} | {} | {n} | {:.3} us | {:.3} us |",
            3 * k,
            d * 1e6,
            raw * 1e6
        );
        result(&[
            ("section", quoted("kernel")),
            ("obstacle", quoted(&name)),
            ("cloth_nodes", k.to_string()),
            ("collisions", n.to_string()),
            ("per_pair", format!("{d:e}")),
            ("derivatives", format!("{raw:e}")),
        ]);
    }
    println!();
}

// --- the CCD step bound ------------------------------------------------------------------------------

fn ccd_section(pools: &[rayon::ThreadPool; 2]) {
    println!("## ccd: collision-free step bound of a whole step (StateDependent::max_step)");
    let g = ground();
    let (x0, dx, t) = ccd_trajectory();
    let term = fixed_barrier(&x0, &t, &Obstacle::mesh(g.clone()));
    let bound = term.max_step(&x0, &dx, false).expect("a bound");
    assert!(
        bound.is_finite() && bound > 0.0 && bound < 1.0,
        "the step passes through the ground: bound {bound}"
    );
    let [b1, b2] = best_per_pool(pools, 5, 3, || {
        black_box(term.max_step(&x0, &dx, false).expect("a bound"));
    });
    println!();
    println!("| cloth vertices | obstacle triangles | bound | 1 thread | 2 threads |");
    println!("|---:|---:|---:|---:|---:|");
    println!(
        "| {} | {} | {bound:.6} | {:.2} ms | {:.2} ms |",
        x0.len(),
        g.triangles().len(),
        b1 * 1e3,
        b2 * 1e3
    );
    println!();
    result(&[
        ("section", quoted("ccd")),
        ("vertices", x0.len().to_string()),
        ("triangles", g.triangles().len().to_string()),
        ("bound", format!("{bound:e}")),
        ("time_1", format!("{b1:e}")),
        ("time_2", format!("{b2:e}")),
    ]);
}

// --- one step's contact work on a settled cloth ---------------------------------------------------------

fn settled_section(pools: &[rayon::ThreadPool; 2], path: &str) {
    println!("## settled: one backward-Euler step's contact work on {path}");
    let obj = drape_mesh::io::read_obj(path).expect("the settled cloth's OBJ");
    let mesh = obj.mesh;
    let x = mesh.positions().to_vec();
    let n = x.len();
    let masses = lumped_masses(&mesh, 0.2).expect("masses");
    let sphere = Obstacle::sphere(V3::zeros(), 0.25).expect("a sphere");
    let (term, _) = contact_terms(&mesh, &masses, vec![sphere], ContactParams::new(DHAT))
        .expect("the contact term");
    let count = term.collisions_at(&x).expect("an admissible state").len();
    let mut potential = Potential::new(n, vec![Box::new(term)]).expect("a potential");
    let dt = 1.0 / 60.0;
    // the rest of the step's gradient the automatic stiffness is balanced against: the weight
    let mut extra = vec![0.0; 3 * n];
    for (v, m) in masses.iter().enumerate() {
        extra[3 * v + 2] = m * 9.81;
    }
    let free: Vec<u32> = (0..3 * n as u32).collect();
    let down = vec![V3::new(0.0, 0.0, -1e-3); n];
    let start = |p: &mut Potential| {
        let s = StepStart {
            x: &x,
            t: 0.0,
            h: Some(dt),
            z: &x,
            z_times: &[(1.0, 0.0)],
            tau: dt,
            inertia: 1.0 / (dt * dt),
        };
        p.begin_step(&s).expect("begin_step");
        p.init_stiffness(&x, &extra, &free).expect("init_stiffness");
    };
    start(&mut potential);
    let bound = potential.max_step(&x, &down, true).expect("a bound");
    let [s1, s2] = best_per_pool(pools, 5, 3, || start(&mut potential));
    // the contact term projects its collisions as its own parameters say, whatever is asked here
    let [h1, h2] = best_per_pool(pools, 5, 3, || {
        black_box(
            potential
                .gradient_hessian(&x, Projection::None)
                .expect("an evaluation")
                .energy,
        );
    });
    let [m1, m2] = best_per_pool(pools, 5, 3, || {
        black_box(potential.max_step(&x, &down, true).expect("a bound"));
    });
    let [v1, v2] = best_per_pool(pools, 5, 3, || {
        potential.set_trial(1.0);
        black_box(potential.value(&x).expect("a value"));
    });
    let [a1, a2] = best_per_pool(pools, 5, 3, || {
        potential.accept(1.0, &x).expect("accept");
    });
    println!();
    println!("{n} cloth vertices, {count} collisions; bound of a 1 mm step down: {bound:.4}");
    println!();
    println!("| call | 1 thread | 2 threads |");
    println!("|---|---:|---:|");
    for (what, a, b) in [
        ("begin_step + init_stiffness (once a step)", s1, s2),
        ("gradient_hessian (every evaluation)", h1, h2),
        ("max_step (every iteration)", m1, m2),
        ("value (every line-search trial)", v1, v2),
        ("accept (every iteration)", a1, a2),
    ] {
        println!("| {what} | {:.3} ms | {:.3} ms |", a * 1e3, b * 1e3);
    }
    println!();
    result(&[
        ("section", quoted("settled")),
        ("vertices", n.to_string()),
        ("collisions", count.to_string()),
        ("bound", format!("{bound:e}")),
        ("start_1", format!("{s1:e}")),
        ("start_2", format!("{s2:e}")),
        ("hessian_1", format!("{h1:e}")),
        ("hessian_2", format!("{h2:e}")),
        ("max_step_1", format!("{m1:e}")),
        ("max_step_2", format!("{m2:e}")),
        ("value_1", format!("{v1:e}")),
        ("value_2", format!("{v2:e}")),
        ("accept_1", format!("{a1:e}")),
        ("accept_2", format!("{a2:e}")),
    ]);
}

fn main() {
    // cargo bench passes `--bench`; other arguments name sections
    let wanted: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let state = std::env::var("DRAPE_BENCH_STATE").ok();
    let run = |s: &str| {
        if wanted.is_empty() {
            s != "settled" || state.is_some()
        } else {
            wanted.iter().any(|w| w == s)
        }
    };
    let pools = pools();
    println!(
        "drape-contact bench (rayon pools of 1 and 2 threads; {} available)",
        rayon::current_num_threads()
    );
    println!();
    if run("barrier") {
        barrier_section(&pools);
    }
    if run("ccd") {
        ccd_section(&pools);
    }
    if run("settled") {
        match &state {
            Some(path) => settled_section(&pools, path),
            None => println!("settled: set DRAPE_BENCH_STATE to a settled cloth's OBJ"),
        }
    }
}
