//! The Rust side of `crates/python/bench/overhead.py`: the same calls the Python package makes, timed in
//! Rust, on the default cloth at `N x N` cells for each `N` given (default 8 and 256).
//!
//! ```text
//! cargo run --profile test -p drape-python --example overhead -- 8 256
//! ```
//!
//! For each size it prints one line per call, `rust CELLS CALL SECONDS REPEATS` (the fastest call):
//! `gradient` (energy + gradient into a fresh zeroed vector, as `Model.gradient`), `hessian_upper`
//! (`Potential::gradient_hessian`, drape's own upper triangle), `hessian` (that plus the full symmetric
//! CSC gather `Model.hessian` does) and `step` (one backward-Euler step of the scene: the first `REPEATS` steps from the initial state, the same
//! steps Python takes; the fastest at 8^2, their mean at 256^2).

use std::path::Path;
use std::time::Instant;

use _drape::hessian::FullCsc;
use drape_forces::Projection;
use drape_scene::Scene;

/// The default scene (docs/scenes/default.toml) at `cells x cells`.
pub fn scene_text(cells: usize) -> String {
    let text = include_str!("../../../docs/scenes/default.toml");
    text.replace("cells = [24, 24]", &format!("cells = [{cells}, {cells}]"))
}

/// The fastest sample: the least disturbed by the other processes of a shared machine.
fn fastest(v: Vec<f64>) -> f64 {
    v.into_iter().fold(f64::INFINITY, f64::min)
}

/// Repeats for a call of about `cost` seconds, within a budget of about 3 s.
fn repeats(cost: f64, at_most: usize) -> usize {
    ((3.0 / cost.max(1e-9)) as usize).clamp(3, at_most)
}

fn time(mut f: impl FnMut(), at_most: usize) -> (f64, usize) {
    let t = Instant::now();
    f();
    let n = repeats(t.elapsed().as_secs_f64(), at_most);
    let samples: Vec<f64> = (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect();
    (fastest(samples), n)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let sizes = if sizes.is_empty() {
        vec![8, 256]
    } else {
        sizes
    };
    for cells in sizes {
        let mut scene = Scene::from_str(&scene_text(cells), "overhead", Path::new("."))?;
        let x = scene.mesh().positions().to_vec();
        let at_most = if cells <= 32 { 2000 } else { 20 };
        let potential = scene.model_mut().potential_mut();
        let (g, n) = time(
            || {
                let mut out = vec![0.0; 3 * x.len()];
                potential.add_gradient(&x, &mut out).unwrap();
                std::hint::black_box(&out);
            },
            at_most,
        );
        println!("rust {cells} gradient {g:.6e} {n}");
        let (h, n) = time(
            || {
                let e = potential.gradient_hessian(&x, Projection::None).unwrap();
                std::hint::black_box(e.energy);
            },
            at_most,
        );
        println!("rust {cells} hessian_upper {h:.6e} {n}");
        let full = FullCsc::new(potential.pattern_arc(), x.len());
        let (h, n) = time(
            || {
                let e = potential.gradient_hessian(&x, Projection::None).unwrap();
                let mut values = vec![0.0; full.src.len()];
                full.gather(e.hessian.values(), &mut values);
                std::hint::black_box(&values);
            },
            at_most,
        );
        println!("rust {cells} hessian {h:.6e} {n}");
        let mut integrator = scene.integrator().ok_or("a dynamic scene")?;
        let mut state = scene.initial_state();
        let dt = scene.solve().dt.ok_or("dt")?;
        let steps = if cells <= 32 { 200 } else { 3 };
        let every = scene.output().every.max(1) as u64;
        let model = scene.model_mut();
        model.drop_factor();
        let samples: Vec<f64> = (1..=steps as u64)
            .map(|k| {
                let t = Instant::now();
                integrator.step(model, &mut state, dt).unwrap();
                let s = t.elapsed().as_secs_f64();
                if k % every == 0 {
                    model.drop_factor();
                }
                s
            })
            .collect();
        // the same steps as Python: the fastest at small sizes, their mean at 256^2 (three steps)
        let step = if cells <= 32 {
            fastest(samples)
        } else {
            samples.iter().sum::<f64>() / steps as f64
        };
        println!("rust {cells} step {step:.6e} {steps}");
    }
    Ok(())
}
