//! Midedge-director bending (`MidedgeBending`, 9-node stencil): per-face value + gradient + Hessian by
//! reduced AD in `q = II` (R = 3) with the sparse map (`SparseReducedAd`, in place as assembly calls it,
//! and returned by value) and with the dense map
//! (`ReducedAd`), reduced AD in `q = (alpha, 2A, |e|)` (R = 7, dense map: 36 KB of Hessian blocks per
//! face), and plain AD (27 variables), one thread; a breakdown of the sparse path; and the global
//! `Potential::gradient_hessian` of StVK (reduced AD) + midedge bending (sparse reduced AD) on 1 and 2
//! threads. 256^2 cells (131 072 faces, 197 120 edges, 263 169 nodes). Run:
//! `cargo bench -p drape-forces --bench midedge`.

mod common;

use std::sync::Arc;
use std::time::Instant;

use common::*;
use drape_energy::{
    ElementDerivatives, ElementEnergy, MidedgeBending, MidedgeFormulation, PlaneStress,
    ReducedEnergy, RestFrame, SparseReducedEnergy, StvkMembrane,
};
use drape_forces::{Ad, Energy, Potential, Projection, ReducedAd, SparseReducedAd, SplitMix64};
use nalgebra::{SVector, Vector3};
use num_dual::Dual2SVec64;

const REPEATS: usize = 5;

/// Plain AD costs ~0.1 ms per face: time this many faces and report the cost per face.
const AD_FACES: usize = 2048;

fn main() {
    let n = 256;
    let mesh = grid(n);
    let m = PlaneStress::new("bench", 2.0e5, 0.3, 1.0e-3).unwrap();
    let x = deformed(&mesh);
    println!(
        "midedge bending, {n}^2 cells: {} vertices, {} faces, {} edges; positions as the other \
         benches (stretched, bent, jittered), directors seeded in [-0.05, 0.05] rad",
        mesh.num_vertices(),
        mesh.num_triangles(),
        mesh.edges().len()
    );
    println!("per face, 1 thread, median of {REPEATS} passes (value + gradient + Hessian)");
    println!(
        "| formulation | sparse reduced AD, q = II (R = 3), fused, in place | the same by the stored map, in place | fused, returned by value | reduced AD, dense map, R = 3 | reduced AD, dense map, q = (alpha, 2A, abs e) (R = 7) | plain AD ({AD_FACES} faces) | plain / sparse |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    let mut rng = SplitMix64::new(5);
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut nodes_of = |term: &MidedgeBending| {
        let mut nodes = term.rest_nodes(&x);
        for p in nodes.iter_mut().skip(term.num_vertices()) {
            p.x = 0.05 * rng.symmetric();
        }
        nodes
    };
    for formulation in [
        MidedgeFormulation::Tan,
        MidedgeFormulation::Sin,
        MidedgeFormulation::Angle,
    ] {
        let term = Arc::new(MidedgeBending::new(&mesh, m, formulation).unwrap());
        let nodes = nodes_of(&term);
        let xs: Vec<[Vector3<f64>; 9]> = (0..term.num_elements())
            .map(|f| term.element_vertices(f).map(|v| nodes[v as usize]))
            .collect();
        let reduced = ReducedAd::<_, 9, 3>::new(Arc::clone(&term));
        let reduced7 = ReducedAd::<_, 9, 7>::new(Arc::clone(&term));
        let sparse = SparseReducedAd::<_, 9, 3>::new(Arc::clone(&term));
        let ad = Ad::new(Arc::clone(&term));
        let (t_sparse, t_map, t_sparse_value, t_red, t_red7, t_ad) = single.install(|| {
            // In place, as assembly calls it (`element_into` on the slot it scatters from).
            let mut d = ElementDerivatives::zero();
            let t_sparse = median(REPEATS, || {
                for (f, x) in xs.iter().enumerate() {
                    sparse.element_into(f, std::hint::black_box(x), &mut d);
                    std::hint::black_box(&d);
                }
            });
            // The map path the fused one replaced: the 3.5 KB map stored, then the generic chain rule.
            let t_map = median(REPEATS, || {
                for (f, x) in xs.iter().enumerate() {
                    sparse.map_element_into(f, std::hint::black_box(x), &mut d);
                    std::hint::black_box(&d);
                }
            });
            let t_sparse_value = median(REPEATS, || {
                for (f, x) in xs.iter().enumerate() {
                    std::hint::black_box(sparse.element(f, std::hint::black_box(x)));
                }
            });
            let t_red = median(REPEATS, || {
                for (f, x) in xs.iter().enumerate() {
                    std::hint::black_box(reduced.element(f, std::hint::black_box(x)));
                }
            });
            let t_ad = median(3, || {
                for (f, x) in xs.iter().enumerate().take(AD_FACES) {
                    std::hint::black_box(ad.element(f, std::hint::black_box(x)));
                }
            });
            let t_red7 = median(REPEATS, || {
                for (f, x) in xs.iter().enumerate() {
                    std::hint::black_box(reduced7.element(f, std::hint::black_box(x)));
                }
            });
            (t_sparse, t_map, t_sparse_value, t_red, t_red7, t_ad)
        });
        let (sparse_ns, ad_ns) = (
            t_sparse.as_secs_f64() * 1e9 / xs.len() as f64,
            t_ad.as_secs_f64() * 1e9 / AD_FACES as f64,
        );
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {:.0}x |",
            formulation.as_str(),
            per_item(t_sparse, xs.len()).trim(),
            per_item(t_map, xs.len()).trim(),
            per_item(t_sparse_value, xs.len()).trim(),
            per_item(t_red, xs.len()).trim(),
            per_item(t_red7, xs.len()).trim(),
            per_item(t_ad, AD_FACES).trim(),
            ad_ns / sparse_ns
        );
    }

    // Where the time of one face goes (tan): the map, AD of psi in 7 variables, and the chain rule.
    {
        let term = Arc::new(MidedgeBending::new(&mesh, m, MidedgeFormulation::Tan).unwrap());
        let nodes = nodes_of(&term);
        let xs: Vec<[Vector3<f64>; 9]> = (0..term.num_elements())
            .map(|f| term.element_vertices(f).map(|v| nodes[v as usize]))
            .collect();
        let maps: Vec<_> = xs
            .iter()
            .enumerate()
            .map(|(f, x)| {
                <MidedgeBending as SparseReducedEnergy<9, 3>>::sparse_reduced_map(&term, f, x)
            })
            .collect();
        let (t_map, t_psi, t_value) = single.install(|| {
            let t_map = median(REPEATS, || {
                for (f, x) in xs.iter().enumerate() {
                    std::hint::black_box(
                        <MidedgeBending as SparseReducedEnergy<9, 3>>::sparse_reduced_map(
                            &term,
                            f,
                            std::hint::black_box(x),
                        ),
                    );
                }
            });
            let t_psi = median(REPEATS, || {
                for (f, map) in maps.iter().enumerate() {
                    std::hint::black_box(num_dual::hessian(
                        |q: SVector<Dual2SVec64<3>, 3>| {
                            <MidedgeBending as ReducedEnergy<9, 3>>::reduced_energy(&term, f, &q)
                        },
                        std::hint::black_box(&map.q),
                    ));
                }
            });
            let t_value = median(REPEATS, || {
                for (f, x) in xs.iter().enumerate() {
                    std::hint::black_box(term.element_energy::<f64>(f, std::hint::black_box(x)));
                }
            });
            (t_map, t_psi, t_value)
        });
        println!();
        println!("breakdown of one face (tan), 1 thread");
        println!("| value only (f64) | sparse map (q, J, Hess q) | AD of psi (Dual2SVec64<3>) |");
        println!("|---:|---:|---:|");
        println!(
            "| {} | {} | {} |",
            per_item(t_value, xs.len()).trim(),
            per_item(t_map, xs.len()).trim(),
            per_item(t_psi, xs.len()).trim()
        );
    }

    println!();
    println!(
        "global assembly, StVK (reduced AD) + midedge tan (sparse reduced AD), pattern built once, median of {REPEATS}"
    );
    println!(
        "| threads | nodes | nnz (upper) | pattern build | gradient | gradient+Hessian | +Hessian, clamp projection | projected |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|");
    let stvk = Arc::new(StvkMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
    let midedge = Arc::new(MidedgeBending::new(&mesh, m, MidedgeFormulation::Tan).unwrap());
    let nodes = nodes_of(&midedge);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let t = Instant::now();
            let terms: Vec<Box<dyn Energy>> = vec![
                Box::new(ReducedAd::<_, 3, 6>::new(Arc::clone(&stvk))),
                Box::new(SparseReducedAd::<_, 9, 3>::new(Arc::clone(&midedge))),
            ];
            let mut p = Potential::new(nodes.len(), terms).unwrap();
            let build = t.elapsed();
            let grad = median(REPEATS, || p.gradient(&nodes).unwrap().0);
            let hess = median(REPEATS, || {
                p.gradient_hessian(&nodes, Projection::None).unwrap().energy
            });
            let clamp = median(REPEATS, || {
                p.gradient_hessian(&nodes, Projection::Clamp)
                    .unwrap()
                    .energy
            });
            let projected = p
                .gradient_hessian(&nodes, Projection::Clamp)
                .unwrap()
                .projected;
            println!(
                "| {threads} | {} | {} | {:.0} ms | {:.1} ms | {:.1} ms | {:.1} ms | {projected} |",
                nodes.len(),
                p.pattern().nnz(),
                build.as_secs_f64() * 1e3,
                grad.as_secs_f64() * 1e3,
                hess.as_secs_f64() * 1e3,
                clamp.as_secs_f64() * 1e3,
            );
        });
    }
}
