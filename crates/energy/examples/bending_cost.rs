//! Cost per hinge of the hand-derived bending derivatives, in release:
//! `cargo run --release -p drape-energy --example bending_cost`.
//!
//! Prints nanoseconds per hinge for the angle alone, the angle with its closed-form gradient, the angle
//! with gradient and Hessian, and `HingeBending::hand_hessian` (energy, gradient and Hessian of the
//! element), and for comparison plain num-dual AD of the same element in its 12 coordinates. Random hinges
//! from a seeded generator; the best of several passes is reported. The full benchmark (assembly
//! included) lives in drape-forces.

use std::hint::black_box;
use std::time::Instant;

use drape_energy::{
    ElementEnergy, HandDerived, HingeBending, dihedral_angle, dihedral_angle_derivatives,
    dihedral_angle_gradient,
};
use drape_mesh::Grid;
use nalgebra::{SVector, Vector3};
use num_dual::{Dual2SVec64, hessian};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const HINGES: usize = 100_000;
const PASSES: usize = 7;

fn best_ns_per_hinge(mut pass: impl FnMut() -> f64) -> f64 {
    best_ns(HINGES, &mut pass)
}

fn best_ns(count: usize, pass: &mut impl FnMut() -> f64) -> f64 {
    (0..PASSES)
        .map(|_| {
            let start = Instant::now();
            black_box(pass());
            start.elapsed().as_secs_f64() * 1e9 / count as f64
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let hinges: Vec<[Vector3<f64>; 4]> = (0..HINGES)
        .map(|_| {
            let mut x = [
                Vector3::new(0.0, 0.0, 0.0),
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(0.5, 1.0, 0.0),
                Vector3::new(0.5, -1.0, 0.0),
            ];
            for p in &mut x {
                *p += Vector3::from_fn(|_, _| rng.random_range(-0.3..0.3));
            }
            x
        })
        .collect();
    // A term whose element 0 is a flat hinge; every sample is evaluated as that element.
    let mesh = Grid::new([1, 1], [1.0, 1.0]).build().unwrap();
    let term = HingeBending::with_stiffness(&mesh, 1.0).unwrap();

    let value = best_ns_per_hinge(|| hinges.iter().map(|x| dihedral_angle(black_box(x))).sum());
    let gradient = best_ns_per_hinge(|| {
        hinges
            .iter()
            .map(|x| {
                let (t, g) = dihedral_angle_gradient(black_box(x));
                t + g[0].x
            })
            .sum()
    });
    let full = best_ns_per_hinge(|| {
        hinges
            .iter()
            .map(|x| {
                let (t, g, h) = dihedral_angle_derivatives(black_box(x));
                t + g[0].x + h[1][2][(0, 1)]
            })
            .sum()
    });
    let element = best_ns_per_hinge(|| {
        hinges
            .iter()
            .map(|x| {
                let d = term.hand_hessian(0, black_box(x));
                d.value + d.hessian[3][0][(2, 2)]
            })
            .sum()
    });
    let ad_count = HINGES / 50;
    let ad = best_ns(ad_count, &mut || {
        hinges[..ad_count]
            .iter()
            .map(|x| {
                let flat = SVector::<f64, 12>::from_fn(|i, _| x[i / 3][i % 3]);
                let (v, _, h) = hessian(
                    |y: SVector<Dual2SVec64<12>, 12>| {
                        let p = std::array::from_fn(|k| {
                            Vector3::new(y[3 * k], y[3 * k + 1], y[3 * k + 2])
                        });
                        term.element_energy(0, &p)
                    },
                    black_box(&flat),
                );
                v + h[(0, 11)]
            })
            .sum()
    });
    println!("per hinge, one thread, best of {PASSES} passes over {HINGES} random hinges:");
    println!("  theta                          {value:7.1} ns");
    println!("  theta + gradient               {gradient:7.1} ns");
    println!("  theta + gradient + Hessian     {full:7.1} ns");
    println!("  HingeBending::hand_hessian     {element:7.1} ns");
    println!(
        "  the same by 12-variable AD     {ad:7.1} ns ({:.0}x)",
        ad / element
    );
}
