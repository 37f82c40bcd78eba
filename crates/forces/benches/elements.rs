//! Per-element cost of value, gradient and Hessian, for every term of drape-energy and every method that
//! applies to it (plain AD, reduced AD, hand-derived). One thread; median of repeats over all elements
//! of a 64 x 64 grid. Run: `cargo bench -p drape-forces --bench elements`.

mod common;

use std::sync::Arc;

use common::*;
use drape_energy::{
    BaraffWitkinMembrane, DsMembrane, ElementEnergy, Gravity, HandDerived, HingeBending,
    NeoHookeanMembrane, PlaneStress, QuadraticBending, ReducedEnergy, RestFrame, STANDARD_GRAVITY,
    SpringEnergy, StvkMembrane, lumped_masses,
};
use drape_forces::{Ad, ReducedAd, Stencil, SupportedStencil};
use nalgebra::Vector3;

const REPEATS: usize = 7;

struct Row {
    term: &'static str,
    method: &'static str,
    value: String,
    gradient: String,
    hessian: String,
}

fn locals<E: ElementEnergy<N>, const N: usize>(
    term: &E,
    x: &[Vector3<f64>],
) -> Vec<[Vector3<f64>; N]> {
    (0..term.num_elements())
        .map(|e| term.element_vertices(e).map(|v| x[v as usize]))
        .collect()
}

fn value_time<E: ElementEnergy<N>, const N: usize>(term: &E, xs: &[[Vector3<f64>; N]]) -> String {
    let t = median(REPEATS, || {
        for (e, x) in xs.iter().enumerate() {
            std::hint::black_box(term.element_energy::<f64>(e, std::hint::black_box(x)));
        }
    });
    per_item(t, xs.len())
}

fn ad_row<E: ElementEnergy<N>, const N: usize>(term: Arc<E>, xs: &[[Vector3<f64>; N]]) -> Row
where
    Stencil<N>: SupportedStencil<N>,
{
    let ad = Ad::new(Arc::clone(&term));
    let g = median(REPEATS, || {
        for (e, x) in xs.iter().enumerate() {
            std::hint::black_box(ad.element_gradient(e, std::hint::black_box(x)));
        }
    });
    let h = median(REPEATS, || {
        for (e, x) in xs.iter().enumerate() {
            std::hint::black_box(ad.element(e, std::hint::black_box(x)));
        }
    });
    Row {
        term: term.name(),
        method: "ad",
        value: value_time(&*term, xs),
        gradient: per_item(g, xs.len()),
        hessian: per_item(h, xs.len()),
    }
}

fn reduced_row<E: ReducedEnergy<N, R>, const N: usize, const R: usize>(
    term: Arc<E>,
    xs: &[[Vector3<f64>; N]],
) -> Row
where
    Stencil<N>: SupportedStencil<N>,
{
    let red = ReducedAd::<E, N, R>::new(Arc::clone(&term));
    let g = median(REPEATS, || {
        for (e, x) in xs.iter().enumerate() {
            std::hint::black_box(red.element_gradient(e, std::hint::black_box(x)));
        }
    });
    let h = median(REPEATS, || {
        for (e, x) in xs.iter().enumerate() {
            std::hint::black_box(red.element(e, std::hint::black_box(x)));
        }
    });
    Row {
        term: term.name(),
        method: "reduced-ad",
        value: "".into(),
        gradient: per_item(g, xs.len()),
        hessian: per_item(h, xs.len()),
    }
}

fn hand_row<E: HandDerived<N>, const N: usize>(term: Arc<E>, xs: &[[Vector3<f64>; N]]) -> Row {
    let g = median(REPEATS, || {
        for (e, x) in xs.iter().enumerate() {
            std::hint::black_box(term.hand_gradient(e, std::hint::black_box(x)));
        }
    });
    let h = median(REPEATS, || {
        for (e, x) in xs.iter().enumerate() {
            std::hint::black_box(term.hand_hessian(e, std::hint::black_box(x)));
        }
    });
    Row {
        term: term.name(),
        method: "hand",
        value: "".into(),
        gradient: per_item(g, xs.len()),
        hessian: per_item(h, xs.len()),
    }
}

fn main() {
    let mesh = grid(64);
    let x = deformed(&mesh);
    let m = PlaneStress::new("bench", 2.0e5, 0.3, 1.0e-3).unwrap();
    let m_ds = PlaneStress::new("bench", 2.0e5, 0.4, 1.0e-3).unwrap();
    let mut rows = Vec::new();

    macro_rules! membrane {
        ($term:expr) => {{
            let t = Arc::new($term);
            let xs = locals(&*t, &x);
            rows.push(ad_row(Arc::clone(&t), &xs));
            rows.push(reduced_row::<_, 3, 6>(t, &xs));
        }};
    }
    membrane!(StvkMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
    membrane!(NeoHookeanMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
    membrane!(DsMembrane::new(&mesh, m_ds, RestFrame::Flattened).unwrap());
    membrane!(BaraffWitkinMembrane::new(&mesh, m).unwrap());

    let hinge = Arc::new(HingeBending::new(&mesh, m).unwrap());
    let xs = locals(&*hinge, &x);
    rows.push(ad_row(Arc::clone(&hinge), &xs));
    rows.push(reduced_row::<_, 4, 1>(Arc::clone(&hinge), &xs));
    rows.push(hand_row(hinge, &xs));

    let quad = Arc::new(QuadraticBending::new(&mesh, m).unwrap());
    let xs = locals(&*quad, &x);
    rows.push(ad_row(Arc::clone(&quad), &xs));
    rows.push(reduced_row::<_, 4, 3>(Arc::clone(&quad), &xs));
    rows.push(hand_row(quad, &xs));

    let springs = Arc::new(SpringEnergy::from_edges(&mesh, 10.0).unwrap());
    let xs = locals(&*springs, &x);
    rows.push(ad_row(Arc::clone(&springs), &xs));
    rows.push(hand_row(springs, &xs));

    let gravity = Arc::new(
        Gravity::new(
            lumped_masses(&mesh, 0.1).unwrap(),
            Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
        )
        .unwrap(),
    );
    let xs = locals(&*gravity, &x);
    rows.push(ad_row(Arc::clone(&gravity), &xs));
    rows.push(hand_row(gravity, &xs));

    println!("per-element cost, 1 thread, median of {REPEATS} passes over a 64x64 grid");
    println!("(gradient and Hessian columns include the value; Hessian includes the gradient)");
    println!("| term | method | value | value+gradient | value+gradient+Hessian |");
    println!("|---|---|---:|---:|---:|");
    for r in rows {
        println!(
            "| {} | {} | {} | {} | {} |",
            r.term,
            r.method,
            r.value.trim(),
            r.gradient.trim(),
            r.hessian.trim()
        );
    }
}
