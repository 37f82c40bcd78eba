//! Timing helpers shared by the plain-harness benchmarks: warm up, repeat, report the median.
#![allow(dead_code)]

use std::time::{Duration, Instant};

use drape_mesh::{Grid, TriMesh};
use nalgebra::Vector3;

/// Runs `f` once to warm up, then `repeats` times, and returns the median wall time.
pub fn median<R>(repeats: usize, mut f: impl FnMut() -> R) -> Duration {
    std::hint::black_box(f());
    let mut times: Vec<Duration> = (0..repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed()
        })
        .collect();
    times.sort();
    times[times.len() / 2]
}

/// A unit-square grid of `n x n` cells.
pub fn grid(n: usize) -> TriMesh {
    Grid::new([n, n], [1.0, 1.0]).build().expect("valid grid")
}

/// The grid stretched, bent and jittered (deterministic, no RNG): every term has non-trivial derivatives
/// and the bending Hessians are indefinite, as in a real Newton step.
pub fn deformed(mesh: &TriMesh) -> Vec<Vector3<f64>> {
    mesh.positions()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let s = (i as f64 * 0.618_033_988_7).fract() - 0.5;
            Vector3::new(
                1.05 * p.x + 1e-3 * s,
                0.97 * p.y - 1e-3 * s,
                0.1 * (4.0 * p.x).sin() * (3.0 * p.y).cos() + 2e-3 * s,
            )
        })
        .collect()
}

/// Formats a duration per item in the most readable unit.
pub fn per_item(d: Duration, items: usize) -> String {
    let ns = d.as_secs_f64() * 1e9 / items as f64;
    if ns < 1e3 {
        format!("{ns:8.1} ns")
    } else if ns < 1e6 {
        format!("{:8.2} us", ns / 1e3)
    } else {
        format!("{:8.2} ms", ns / 1e6)
    }
}
