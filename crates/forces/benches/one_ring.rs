//! One-ring finite-difference gradient time per vertex from 10^3 to 10^6 vertices: the cost per vertex
//! must stay flat (the gradient is O(n), not the O(n^2) of a global difference).
//! Run: `cargo bench -p drape-forces --bench one_ring`.

mod common;

use std::sync::Arc;

use common::*;
use drape_energy::{HingeBending, PlaneStress, RestFrame, StvkMembrane};
use drape_forces::{Energy, OneRingFd};

/// Builds a fresh adapter.
type Make<'a> = Box<dyn Fn() -> Box<dyn Energy> + 'a>;

fn main() {
    let m = PlaneStress::new("bench", 2.0e5, 0.3, 1.0e-3).unwrap();
    println!("one-ring FD gradient (value included), median of repeats, warm-up first");
    println!(
        "| cells | vertices | term | threads | gradient | per vertex | evaluations per vertex |"
    );
    println!("|---|---:|---|---:|---:|---:|---:|");
    // (n + 1)^2 vertices: 1024, 10000, 99856, 1000000.
    for n in [31, 99, 315, 999] {
        let mesh = grid(n);
        let x = deformed(&mesh);
        let stvk = Arc::new(StvkMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
        let hinge = Arc::new(HingeBending::new(&mesh, m).unwrap());
        let terms: Vec<(&str, Make)> = vec![
            (
                "stvk",
                Box::new(|| Box::new(OneRingFd::new(Arc::clone(&stvk), mesh.positions()).unwrap())),
            ),
            (
                "hinge",
                Box::new(|| {
                    Box::new(OneRingFd::new(Arc::clone(&hinge), mesh.positions()).unwrap())
                }),
            ),
        ];
        // About the same total time per size: many repeats where one gradient takes a millisecond.
        let repeats = match n {
            31 => 201,
            99 => 41,
            315 => 7,
            _ => 3,
        };
        for (name, make) in &terms {
            let fd = make();
            // Evaluations per vertex, counted once (the counter lives on the concrete type).
            let per_vertex_evals = {
                let elements = fd.num_elements() as f64;
                (6.0 * fd.stencil_len() as f64 + 1.0) * elements / x.len() as f64
            };
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let mut g = vec![0.0; 3 * x.len()];
                let t = pool.install(|| median(repeats, || fd.add_gradient(&x, &mut g).unwrap()));
                println!(
                    "| {n}^2 | {} | {name} | {threads} | {:.2} ms | {} | {per_vertex_evals:.1} |",
                    x.len(),
                    t.as_secs_f64() * 1e3,
                    per_item(t, x.len()).trim(),
                );
            }
        }
    }
}
