//! Results do not depend on the number of threads: bit for bit on 1, 2 and 3 threads, for value,
//! gradient, Hessian (with projection) and the one-ring FD gradient.

mod common;

use std::sync::Arc;

use common::*;
use drape_energy::{HingeBending, PlaneStress, RestFrame, SpringEnergy, StvkMembrane};
use drape_forces::{Ad, Energy, Hand, OneRingFd, Potential, Projection, ReducedAd, WAVE};

/// Everything one evaluation produces, as bits.
fn evaluate(p: &mut Potential, x: &[nalgebra::Vector3<f64>]) -> Vec<u64> {
    let mut bits = vec![p.value(x).unwrap().to_bits()];
    let (e, g) = p.gradient(x).unwrap();
    bits.push(e.to_bits());
    bits.extend(g.iter().map(|v| v.to_bits()));
    let ev = p.gradient_hessian(x, Projection::Clamp).unwrap();
    bits.push(ev.energy.to_bits());
    bits.push(ev.projected as u64);
    bits.extend(ev.gradient.iter().map(|v| v.to_bits()));
    bits.extend(ev.hessian.values().iter().map(|v| v.to_bits()));
    bits
}

#[test]
fn results_are_bit_identical_on_one_two_and_three_threads() {
    // Enough elements for several pipeline waves per term.
    let mesh = grid(70);
    let x = deformed(&mesh, 51);
    let m = PlaneStress::new("test", 2.0e5, 0.3, 1.0e-3).unwrap();
    let stvk = Arc::new(StvkMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
    let hinge = Arc::new(HingeBending::new(&mesh, m).unwrap());
    let springs = Arc::new(SpringEnergy::from_edges(&mesh, 5.0).unwrap());
    assert!(stvk.triangles().len() > 2 * WAVE && mesh.hinges().len() > 3 * WAVE);
    let terms = || -> Vec<Box<dyn Energy>> {
        vec![
            Box::new(ReducedAd::<_, 3, 6>::new(Arc::clone(&stvk))),
            Box::new(ReducedAd::<_, 4, 1>::new(Arc::clone(&hinge))),
            Box::new(Ad::new(Arc::clone(&stvk))),
            Box::new(Hand::new(Arc::clone(&springs))),
            Box::new(OneRingFd::new(Arc::clone(&hinge), mesh.positions()).unwrap()),
        ]
    };
    let mut results = Vec::new();
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let bits = pool.install(|| {
            let mut p = Potential::new(x.len(), terms()).unwrap();
            evaluate(&mut p, &x)
        });
        results.push(bits);
    }
    assert!(results[0] == results[1], "1 vs 2 threads differ");
    assert!(results[0] == results[2], "1 vs 3 threads differ");
}
