//! A swinging cloth with symplectic Euler: without damping the energy does not drift and stays within
//! its stated bound over 10^4 steps; with damping it decreases; pinned vertices never move.

mod common;

use common::grid;
use drape_mesh::{Diagonal, Grid, TriMesh};
use drape_springs::{
    FamilyParams, MassSpring, Masses, SpringParams, Springs, State, SymplecticEuler,
    SymplecticEulerParams,
};
use nalgebra::{Vector3, vector};

/// A horizontal 0.5 m x 0.5 m cloth of 8 x 8 cells, 0.2 kg/m^2, pinned at the two corners of its far
/// edge, released flat at rest under gravity: it falls and swings, a large nonlinear motion.
fn swinging_cloth(damping: [f64; 3], drag: f64) -> (Grid, TriMesh, MassSpring) {
    let (g, mesh, quads) = grid([8, 8], [0.5, 0.5], Diagonal::IJ);
    let params = SpringParams {
        structural: FamilyParams::new(200.0, damping[0]),
        shear: FamilyParams::new(50.0, damping[1]),
        bend: FamilyParams::new(5.0, damping[2]),
    };
    let springs = Springs::from_quads(&mesh, &quads, &params).unwrap();
    let masses = Masses::lumped(&mesh, 0.2).unwrap();
    let system = MassSpring::new(springs, masses)
        .unwrap()
        .with_gravity(vector![0.0, -9.81, 0.0])
        .unwrap()
        .with_drag(drag)
        .unwrap()
        .with_pins(&[g.vertex(0, 8), g.vertex(8, 8)])
        .unwrap();
    (g, mesh, system)
}

fn power(system: &MassSpring, state: &State) -> f64 {
    let f = system.forces(state).unwrap();
    f.iter().zip(&state.v).map(|(f, v)| f.dot(v)).sum()
}

#[test]
fn undamped_cloth_energy_stays_bounded_without_drift_over_ten_thousand_steps() {
    // Symplectic Euler conserves a modified energy E~ = E + (h/2) f . v + O(h^2) (backward error
    // analysis), so |E_n - E_0| <= (h/2) max |f . v| + |E~_n - E~_0|, with E~_0 = E_0 (start at rest).
    // At a quarter of the stable step the O(h^2) remainder stays below 1e-3 of the peak kinetic energy
    // (measured 2.3e-4), and so does the drift between the first and the last 1000 steps.
    let (g, mesh, system) = swinging_cloth([0.0; 3], 0.0);
    let mut state = State::at_rest(&mesh);
    let h = 0.25 * system.stable_step(&state.x).unwrap();
    let mut euler = SymplecticEuler::new(SymplecticEulerParams { h }).unwrap();
    let e0 = system.energies(&state).unwrap().total();
    let steps = 10_000;
    let (mut energy, mut modified, mut kinetic) = (vec![], vec![], 0.0f64);
    let mut max_power = 0.0f64;
    for _ in 0..steps {
        euler.step(&system, &mut state).unwrap();
        let e = system.energies(&state).unwrap();
        let p = power(&system, &state);
        energy.push(e.total());
        modified.push(e.total() + 0.5 * h * p);
        kinetic = kinetic.max(e.kinetic);
        max_power = max_power.max(p.abs());
    }
    // The cloth really swings: it has fallen through a good part of its width.
    let sag = mesh.positions()[g.vertex(4, 0) as usize].y - state.x[g.vertex(4, 0) as usize].y;
    assert!(
        kinetic > 1e-2 && sag.abs() > 0.05,
        "no motion to test: K = {kinetic:e}, sag {sag}"
    );
    let remainder = 1e-3 * kinetic;
    let bound = 0.5 * h * max_power + remainder;
    for (n, (e, m)) in energy.iter().zip(&modified).enumerate() {
        assert!(
            (m - e0).abs() <= remainder,
            "step {n}: modified energy off by {:e}",
            m - e0
        );
        assert!(
            (e - e0).abs() <= bound,
            "step {n}: energy off by {:e} > {bound:e}",
            e - e0
        );
    }
    let mean = |w: &[f64]| w.iter().sum::<f64>() / w.len() as f64;
    let drift = mean(&energy[steps - 1000..]) - mean(&energy[..1000]);
    assert!(drift.abs() <= remainder, "energy drifted by {drift:e}");
}

#[test]
fn damped_cloth_energy_decreases() {
    // dE/dt = -sum c (u . d_hat)^2 - a sum |v|^2 <= 0: the mean energy over successive windows of 1000
    // steps must fall, and the cloth must come nearly to rest (kinetic energy below 5 % of its peak).
    let (_, mesh, system) = swinging_cloth([0.05, 0.02, 0.005], 0.002);
    let mut state = State::at_rest(&mesh);
    let h = 0.25 * system.stable_step(&state.x).unwrap();
    let mut euler = SymplecticEuler::new(SymplecticEulerParams { h }).unwrap();
    let mut means = vec![];
    let (mut peak, mut last_window_peak) = (0.0f64, 0.0f64);
    for _ in 0..10 {
        let (mut sum, mut window_peak) = (0.0, 0.0f64);
        for _ in 0..1000 {
            euler.step(&system, &mut state).unwrap();
            let e = system.energies(&state).unwrap();
            sum += e.total();
            window_peak = window_peak.max(e.kinetic);
        }
        means.push(sum / 1000.0);
        peak = peak.max(window_peak);
        last_window_peak = window_peak;
    }
    assert!(
        means.windows(2).all(|w| w[1] < w[0]),
        "window means {means:?}"
    );
    assert!(
        last_window_peak < 0.05 * peak,
        "still moving: K {last_window_peak:e} vs peak {peak:e}"
    );
}

#[test]
fn pinned_vertices_keep_their_position_exactly() {
    let (g, mesh, system) = swinging_cloth([0.0; 3], 0.0);
    let mut state = State::at_rest(&mesh);
    // A pin given a velocity still does not move: the step zeroes it.
    let pin = g.vertex(0, 8) as usize;
    state.v[pin] = Vector3::new(1.0, 2.0, 3.0);
    let h = 0.25 * system.stable_step(&state.x).unwrap();
    let mut euler = SymplecticEuler::new(SymplecticEulerParams { h }).unwrap();
    euler.run(&system, &mut state, 500).unwrap();
    for p in system.pins() {
        let p = p as usize;
        assert_eq!(state.x[p], mesh.positions()[p], "pin {p} moved");
        assert_eq!(state.v[p], Vector3::zeros(), "pin {p} has velocity");
    }
    // And the others did move.
    assert!(state.x[g.vertex(4, 0) as usize] != mesh.positions()[g.vertex(4, 0) as usize]);
}

#[test]
fn stable_step_is_below_two_over_the_highest_frequency_of_the_cloth() {
    // omega_max^2 = largest eigenvalue of M^-1/2 (-df/dx) M^-1/2 over the free DOFs, at rest and in a
    // stretched state; the Gershgorin estimate must not exceed 2 / omega_max, and should not be far
    // below it either (it is used to pick steps).
    let (_, mesh, system) = swinging_cloth([0.0; 3], 0.0);
    let stretched: Vec<_> = mesh.positions().iter().map(|p| p * 1.1).collect();
    for x in [mesh.positions().to_vec(), stretched] {
        let v = vec![Vector3::zeros(); x.len()];
        let k = -system.jacobians(&x, &v).unwrap().dfdx.to_dense();
        let free: Vec<usize> = (0..x.len())
            .filter(|&i| !system.is_pinned(i))
            .flat_map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
            .collect();
        let m = system.masses().as_slice();
        let a = nalgebra::DMatrix::from_fn(free.len(), free.len(), |r, c| {
            let (i, j) = (free[r], free[c]);
            k[(i, j)] / (m[i / 3] * m[j / 3]).sqrt()
        });
        let lambda = a.symmetric_eigenvalues().max();
        let limit = 2.0 / lambda.sqrt();
        let h = system.stable_step(&x).unwrap();
        assert!(
            h <= limit,
            "stable step {h:e} above the true limit {limit:e}"
        );
        // Measured: 0.72-0.73 of the limit on this cloth.
        assert!(
            h >= 0.5 * limit,
            "stable step {h:e} far below the true limit {limit:e}"
        );
    }
}
