//! The broad phase on cloths of 10^3 .. 10^6 vertices lying 0.5 mm from an obstacle mesh of about 20,000
//! triangles (a bumpy ground, and a sphere whose cap the cloth covers): every cloth vertex's box,
//! inflated by 1 mm, against the obstacle's triangle boxes with `Bvh::query_all`, on one thread and on
//! all of rayon's. Prints ns per cloth vertex (best of 9 to 300 repetitions in three rounds that
//! alternate the thread counts); the goal is a cost per vertex flat within 25% from 10^3 to 10^6
//! vertices. Run: `cargo bench -p drape-contact --bench broad_phase`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use drape_contact::broad::{Aabb, Bvh};
use nalgebra::Vector3;

/// Cells per side of the ground grid (2 m^2, 2 * 100^2 = 20,000 triangles).
const GROUND_CELLS: usize = 100;
/// Rings and meridians of the UV sphere (radius 0.5 m, 2 * 100 * 99 = 19,800 triangles).
const SPHERE_RINGS: usize = 100;
const SPHERE_MERIDIANS: usize = 100;
const SPHERE_RADIUS: f64 = 0.5;
/// How far the cloth lies from the obstacle (m), and the inflation of its vertex boxes (m).
const CLEARANCE: f64 = 5e-4;
const INFLATION: f64 = 1e-3;

fn ground_height(x: f64, y: f64) -> f64 {
    0.01 * (3.0 * x).sin() * (2.0 * y).cos()
}

/// An obstacle's vertex positions (m) and triangles.
type Mesh = (Vec<Vector3<f64>>, Vec<[u32; 3]>);

/// A bumpy ground over `[-1, 1]^2`: positions and triangles.
fn ground() -> Mesh {
    let n = GROUND_CELLS;
    let mut x = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (
                -1.0 + 2.0 * i as f64 / n as f64,
                -1.0 + 2.0 * j as f64 / n as f64,
            );
            x.push(Vector3::new(u, v, ground_height(u, v)));
        }
    }
    (x, grid_triangles(n, n))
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

/// A UV sphere about the origin: poles and `SPHERE_RINGS - 1` rings of `SPHERE_MERIDIANS` vertices.
fn sphere() -> Mesh {
    let (nr, nm) = (SPHERE_RINGS, SPHERE_MERIDIANS);
    let mut x = vec![Vector3::new(0.0, 0.0, SPHERE_RADIUS)];
    for r in 1..nr {
        let theta = std::f64::consts::PI * r as f64 / nr as f64;
        for m in 0..nm {
            let phi = 2.0 * std::f64::consts::PI * m as f64 / nm as f64;
            x.push(
                SPHERE_RADIUS
                    * Vector3::new(
                        theta.sin() * phi.cos(),
                        theta.sin() * phi.sin(),
                        theta.cos(),
                    ),
            );
        }
    }
    x.push(Vector3::new(0.0, 0.0, -SPHERE_RADIUS));
    let ring = |r: usize, m: usize| (1 + (r - 1) * nm + m % nm) as u32;
    let south = (x.len() - 1) as u32;
    let mut t = Vec::new();
    for m in 0..nm {
        t.push([0, ring(1, m), ring(1, m + 1)]);
        t.push([south, ring(nr - 1, m + 1), ring(nr - 1, m)]);
    }
    for r in 1..nr - 1 {
        for m in 0..nm {
            t.push([ring(r, m), ring(r + 1, m), ring(r + 1, m + 1)]);
            t.push([ring(r, m), ring(r + 1, m + 1), ring(r, m + 1)]);
        }
    }
    (x, t)
}

/// An `n x n` cloth over `[-0.8, 0.8]^2`, `CLEARANCE` above the ground.
fn cloth_over_ground(n: usize) -> Vec<Vector3<f64>> {
    grid_points(n, 0.8)
        .map(|(u, v)| Vector3::new(u, v, ground_height(u, v) + CLEARANCE))
        .collect()
}

/// An `n x n` grid over `[-0.35, 0.35]^2` at height 0.5 projected onto the sphere's upper cap (polar
/// angles up to 45 degrees), `CLEARANCE` outside it.
fn cloth_over_sphere(n: usize) -> Vec<Vector3<f64>> {
    grid_points(n, 0.35)
        .map(|(u, v)| Vector3::new(u, v, SPHERE_RADIUS).normalize() * (SPHERE_RADIUS + CLEARANCE))
        .collect()
}

fn grid_points(n: usize, half: f64) -> impl Iterator<Item = (f64, f64)> {
    (0..n * n).map(move |k| {
        let (i, j) = (k % n, k / n);
        let s = |a: usize| -half + 2.0 * half * a as f64 / (n - 1) as f64;
        (s(i), s(j))
    })
}

fn triangle_boxes(x: &[Vector3<f64>], t: &[[u32; 3]]) -> Vec<Aabb> {
    t.iter()
        .map(|tri| Aabb::from_points(tri.iter().map(|&v| &x[v as usize])))
        .collect()
}

/// The best of `repeats` runs of `f`.
fn best<T>(repeats: usize, mut f: impl FnMut() -> T) -> Duration {
    (0..repeats)
        .map(|_| {
            let t = Instant::now();
            black_box(f());
            t.elapsed()
        })
        .min()
        .unwrap_or_default()
}

fn main() {
    let all_threads = rayon::current_num_threads();
    println!(
        "Broad phase: cloth vertex boxes (inflated by {INFLATION} m) against obstacle triangle boxes, Bvh::query_all"
    );
    println!("best of repetitions; ns per cloth vertex; 1 thread and {all_threads} threads");
    println!();
    println!(
        "| obstacle | triangles | cloth vertices | build | pairs | pairs/vertex | 1 thread ns/vertex | {all_threads} threads ns/vertex |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    type Cloth = fn(usize) -> Vec<Vector3<f64>>;
    let obstacles: [(&str, Mesh, Cloth); 2] = [
        ("ground", ground(), cloth_over_ground),
        ("sphere", sphere(), cloth_over_sphere),
    ];
    let mut summary = Vec::new();
    for (name, (x, t), cloth) in &obstacles {
        let boxes = triangle_boxes(x, t);
        let build = best(5, || Bvh::new(&boxes));
        let bvh = Bvh::new(&boxes);
        let mut per_vertex = Vec::new();
        for n in [32usize, 100, 316, 1000] {
            let queries: Vec<Aabb> = cloth(n)
                .iter()
                .map(|p| Aabb::point(p).inflated(INFLATION))
                .collect();
            let pairs = bvh.query_all(&queries).len();
            // rounds alternate the thread counts, so that a burst of load on the machine spoils a
            // round of each rather than all of one
            let repeats = (1_000_000 / queries.len()).clamp(3, 100);
            let pools = [1, all_threads].map(|threads| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("a rayon pool")
            });
            let mut ns = [f64::INFINITY; 2];
            for _round in 0..3 {
                for (slot, pool) in pools.iter().enumerate() {
                    let d = pool.install(|| best(repeats, || bvh.query_all(&queries)));
                    ns[slot] = ns[slot].min(d.as_secs_f64() * 1e9 / queries.len() as f64);
                }
            }
            per_vertex.push(ns);
            println!(
                "| {name} | {} | {} | {:.2} ms | {pairs} | {:.2} | {:.0} | {:.0} |",
                t.len(),
                queries.len(),
                build.as_secs_f64() * 1e3,
                pairs as f64 / queries.len() as f64,
                ns[0],
                ns[1]
            );
        }
        for (slot, label) in [(0, "1 thread"), (1, "all threads")] {
            let v: Vec<f64> = per_vertex.iter().map(|ns| ns[slot]).collect();
            let (lo, hi) = v
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &c| (a.min(c), b.max(c)));
            summary.push(format!(
                "{name}, {label}: max/min ns per vertex over 1e3..1e6 = {:.2}",
                hi / lo
            ));
        }
    }
    println!();
    for line in summary {
        println!("{line}");
    }
}
