//! Global gradient and gradient+Hessian assembly of StVK membrane + discrete-shells hinge bending on grids
//! of 64^2, 128^2 and 256^2 cells, on 1 and 2 threads (one rayon pool per count), with the pattern built
//! once. Run: `cargo bench -p drape-forces --bench assembly`.

mod common;

use std::sync::Arc;
use std::time::Instant;

use common::*;
use drape_energy::{HingeBending, PlaneStress, RestFrame, StvkMembrane};
use drape_forces::{Energy, Hand, Potential, Projection, ReducedAd};

fn main() {
    let m = PlaneStress::new("bench", 2.0e5, 0.3, 1.0e-3).unwrap();
    println!("StVK (reduced AD) + hinge bending, median of repeats, warm-up first");
    println!(
        "| cells | vertices | triangles | hinges | hinge method | threads | pattern build | nnz (upper) | gradient | gradient+Hessian | +Hessian, clamp projection | projected |"
    );
    println!("|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|");
    for n in [64, 128, 256] {
        let mesh = grid(n);
        let x = deformed(&mesh);
        let stvk = Arc::new(StvkMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
        let hinge = Arc::new(HingeBending::new(&mesh, m).unwrap());
        let repeats = if n == 256 { 5 } else { 9 };
        for hinge_method in ["reduced-ad", "hand"] {
            let terms = || -> Vec<Box<dyn Energy>> {
                let bending: Box<dyn Energy> = if hinge_method == "hand" {
                    Box::new(Hand::new(Arc::clone(&hinge)))
                } else {
                    Box::new(ReducedAd::<_, 4, 1>::new(Arc::clone(&hinge)))
                };
                vec![
                    Box::new(ReducedAd::<_, 3, 6>::new(Arc::clone(&stvk))),
                    bending,
                ]
            };
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let t = Instant::now();
                    let mut p = Potential::new(x.len(), terms()).unwrap();
                    let build = t.elapsed();
                    let grad = median(repeats, || p.gradient(&x).unwrap().0);
                    let hess = median(repeats, || {
                        p.gradient_hessian(&x, Projection::None).unwrap().energy
                    });
                    let clamp = median(repeats, || {
                        p.gradient_hessian(&x, Projection::Clamp).unwrap().energy
                    });
                    let projected = p.gradient_hessian(&x, Projection::Clamp).unwrap().projected;
                    println!(
                        "| {n}^2 | {} | {} | {} | {hinge_method} | {threads} | {:.1} ms | {} | {:.1} ms | {:.1} ms | {:.1} ms | {projected} |",
                        x.len(),
                        mesh.num_triangles(),
                        mesh.hinges().len(),
                        build.as_secs_f64() * 1e3,
                        p.pattern().nnz(),
                        grad.as_secs_f64() * 1e3,
                        hess.as_secs_f64() * 1e3,
                        clamp.as_secs_f64() * 1e3,
                    );
                });
            }
        }
    }
}
