//! Figures for docs/springs.md: the cost of a force evaluation, a Jacobian assembly and a step, and how
//! the equilibrium sag of a mass-spring cloth changes with the resolution at fixed spring constants.
//!
//! Run with `cargo run --release -p drape-springs --example springs_report`.

use std::time::Instant;

use drape_mesh::{Grid, Plane};
use drape_springs::{
    FamilyParams, MassSpring, Masses, SpringParams, Springs, State, SymplecticEuler,
    SymplecticEulerParams,
};
use nalgebra::{Vector3, vector};

fn params(k: f64, k_bend: f64) -> SpringParams {
    SpringParams {
        structural: FamilyParams::new(k, 0.0),
        shear: FamilyParams::new(k, 0.0),
        bend: FamilyParams::new(k_bend, 0.0),
    }
}

fn timing() {
    println!("## Cost (one thread, release)\n");
    println!("| cells | vertices | springs | forces | Jacobian blocks | step |");
    println!("|---|---|---|---|---|---|");
    for n in [64, 128, 256] {
        let g = Grid::new([n, n], [1.0, 1.0]).plane(Plane::XZ);
        let mesh = g.build().unwrap();
        let springs = Springs::from_quads(&mesh, &g.quads(), &params(100.0, 1.0)).unwrap();
        let count = springs.len();
        let system = MassSpring::new(springs, Masses::lumped(&mesh, 0.2).unwrap())
            .unwrap()
            .with_gravity(vector![0.0, -9.81, 0.0])
            .unwrap()
            .with_drag(1e-4)
            .unwrap();
        let mut state = State::at_rest(&mesh);
        // A non-trivial state: a few steps of fall with the edge pinned.
        let h = 0.5 * system.stable_step(&state.x).unwrap();
        let mut euler = SymplecticEuler::new(SymplecticEulerParams { h }).unwrap();
        euler.run(&system, &mut state, 10).unwrap();
        let reps = (2_000_000 / count).max(3);
        // The machine may be shared: report the best of five rounds of each measurement.
        let best = |mut run: Box<dyn FnMut() + '_>| {
            (0..5)
                .map(|_| {
                    let t = Instant::now();
                    run();
                    t.elapsed().as_secs_f64() / reps as f64
                })
                .fold(f64::INFINITY, f64::min)
        };
        let mut f = vec![Vector3::zeros(); mesh.num_vertices()];
        let forces = best(Box::new(|| {
            for _ in 0..reps {
                f.iter_mut().for_each(|f| *f = Vector3::zeros());
                system
                    .add_forces(&state.x, &state.v, state.t, &mut f)
                    .unwrap();
            }
        }));
        let jac = best(Box::new(|| {
            for _ in 0..reps {
                std::hint::black_box(system.jacobians(&state.x, &state.v).unwrap());
            }
        }));
        let step = best(Box::new(|| euler.run(&system, &mut state, reps).unwrap()));
        println!(
            "| {n}x{n} | {} | {count} | {:.2} ms ({:.1} ns/spring) | {:.2} ms | {:.2} ms |",
            mesh.num_vertices(),
            forces * 1e3,
            forces * 1e9 / count as f64,
            jac * 1e3,
            step * 1e3
        );
    }
}

/// Equilibrium of a 1 m x 1 m cloth hanging in the XY plane from its pinned top edge (gravity -y),
/// reached by damped dynamics (drag proportional to the vertex mass); returns the drop of the bottom
/// edge's middle vertex (m).
fn hanging_drop(n: usize, k: f64, mass: Option<f64>) -> f64 {
    let g = Grid::new([n, n], [1.0, 1.0])
        .plane(Plane::XY)
        .origin(vector![0.0, -1.0, 0.0]);
    let mesh = g.build().unwrap();
    let springs = Springs::from_quads(&mesh, &g.quads(), &params(k, 0.1 * k)).unwrap();
    let masses = match mass {
        Some(m) => Masses::uniform(mesh.num_vertices(), m).unwrap(),
        None => Masses::lumped(&mesh, 0.2).unwrap(),
    };
    let pins: Vec<u32> = (0..=n).map(|i| g.vertex(i, n)).collect();
    settle(&mesh, springs, masses, &pins, g.vertex(n / 2, 0) as usize)
}

/// A 1 m x 0.25 m strip lying flat in the XZ plane, clamped over its first 0.125 m (every vertex with
/// x <= 0.125 m pinned, the same length at every resolution), drooping under gravity; returns the drop
/// of the middle of the free end (m).
fn cantilever_drop(n: usize, k: f64, k_bend: f64) -> f64 {
    let g = Grid::new([n, n / 4], [1.0, 0.25]).plane(Plane::XZ);
    let mesh = g.build().unwrap();
    let springs = Springs::from_quads(&mesh, &g.quads(), &params(k, k_bend)).unwrap();
    let masses = Masses::lumped(&mesh, 0.2).unwrap();
    let pins: Vec<u32> = (0..=n / 4)
        .flat_map(|j| (0..=n / 8).map(move |i| g.vertex(i, j)))
        .collect();
    settle(&mesh, springs, masses, &pins, g.vertex(n, n / 8) as usize)
}

fn settle(
    mesh: &drape_mesh::TriMesh,
    springs: Springs,
    masses: Masses,
    pins: &[u32],
    probe: usize,
) -> f64 {
    // Drag a = 20 s^-1 times the mean vertex mass: strongly damped low modes.
    let drag = 20.0 * masses.total() / masses.len() as f64;
    let system = MassSpring::new(springs, masses)
        .unwrap()
        .with_gravity(vector![0.0, -9.81, 0.0])
        .unwrap()
        .with_drag(drag)
        .unwrap()
        .with_pins(pins)
        .unwrap();
    let mut state = State::at_rest(mesh);
    let mut euler = SymplecticEuler::new(SymplecticEulerParams {
        h: 0.5 * system.stable_step(&state.x).unwrap(),
    })
    .unwrap();
    let rest = mesh.positions()[probe].y;
    let mut previous = f64::INFINITY;
    for _ in 0..2000 {
        euler.run(&system, &mut state, 200).unwrap();
        let drop = rest - state.x[probe].y;
        let vmax = state.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
        if (drop - previous).abs() < 1e-7 && vmax < 1e-5 {
            return drop;
        }
        previous = drop;
    }
    panic!("did not settle within 400000 steps");
}

fn main() {
    timing();
    println!("\n## Equilibrium sag at fixed spring constants\n");
    println!(
        "Hanging 1 m x 1 m cloth, top edge pinned, k = 20 N/m (structural and shear), bend 2 N/m.\n"
    );
    println!("| cells | drop, lumped masses (0.2 kg/m^2) | drop, constant vertex mass 1 g |");
    println!("|---|---|---|");
    for n in [8, 16, 32] {
        println!(
            "| {n}x{n} | {:.4} m | {:.4} m |",
            hanging_drop(n, 20.0, None),
            hanging_drop(n, 20.0, Some(1e-3))
        );
    }
    println!(
        "\nCantilever strip 1 m x 0.25 m clamped over 0.125 m, k = 200 N/m (structural and shear), \
         lumped masses 0.2 kg/m^2.\n"
    );
    println!("| cells along | tip drop, bend 20 N/m | tip drop, bend 200 N/m |");
    println!("|---|---|---|");
    for n in [8, 16, 32] {
        println!(
            "| {n} | {:.4} m | {:.4} m |",
            cantilever_drop(n, 200.0, 20.0),
            cantilever_drop(n, 200.0, 200.0)
        );
    }
}
