//! One mass on one spring to a pin: symplectic Euler's frequency against the analytic
//! `omega = sqrt(k/m)` (second-order phase error), its exactly conserved modified energy, the bound on
//! the energy error, and the stability limit `h = 2 / omega` that `MassSpring::stable_step` reports.

use drape_springs::{
    Family, MassSpring, Masses, Spring, SpringError, Springs, State, SymplecticEuler,
    SymplecticEulerParams,
};
use nalgebra::{Vector3, vector};

const K: f64 = 100.0; // N/m
const M: f64 = 0.25; // kg
const L: f64 = 0.5; // m
const A: f64 = 0.05; // initial stretch, m

fn omega() -> f64 {
    (K / M).sqrt()
}

/// Vertex 0 pinned at the origin, vertex 1 (mass M) on the x axis, stretched by A, at rest. The motion
/// stays on the axis, where the spring force `-k u` is exactly linear in the stretch `u`.
fn oscillator() -> (MassSpring, State) {
    let spring = Spring {
        vertices: [0, 1],
        rest_length: L,
        stiffness: K,
        damping: 0.0,
        family: Family::Structural,
    };
    let springs = Springs::new(2, vec![spring]).unwrap();
    let masses = Masses::new(vec![1.0, M]).unwrap();
    let system = MassSpring::new(springs, masses)
        .unwrap()
        .with_pins(&[0])
        .unwrap();
    let state = State::new(vec![Vector3::zeros(), vector![L + A, 0.0, 0.0]]);
    (system, state)
}

fn integrator(h: f64) -> SymplecticEuler {
    SymplecticEuler::new(SymplecticEulerParams { h }).unwrap()
}

/// The angular frequency measured from the upward zero crossings of the stretch over `periods` periods
/// (crossing times by linear interpolation between steps).
fn measured_frequency(h: f64, periods: usize) -> f64 {
    let (system, mut state) = oscillator();
    let mut euler = integrator(h);
    let steps = (periods as f64 * std::f64::consts::TAU / omega() / h) as usize;
    let mut crossings = Vec::new();
    let mut previous = state.x[1].x - L;
    for _ in 0..steps {
        euler.step(&system, &mut state).unwrap();
        let u = state.x[1].x - L;
        if previous < 0.0 && u >= 0.0 {
            crossings.push(state.t - h * u / (u - previous));
        }
        previous = u;
    }
    assert!(
        crossings.len() + 2 >= periods,
        "{} crossings",
        crossings.len()
    );
    let span = crossings.last().unwrap() - crossings[0];
    std::f64::consts::TAU * (crossings.len() - 1) as f64 / span
}

#[test]
fn frequency_is_the_exact_discrete_frequency_of_symplectic_euler() {
    // The step matrix has trace 2 - (h omega)^2 and determinant 1, so the discrete solution is an
    // exactly sampled sinusoid of angular frequency (2/h) asin(h omega / 2).
    for h in [1e-3, 2e-3] {
        let discrete = 2.0 / h * (h * omega() / 2.0).asin();
        let measured = measured_frequency(h, 200);
        let err = (measured - discrete).abs() / discrete;
        assert!(
            err <= 1e-7,
            "h = {h}: measured {measured}, discrete {discrete}, rel. error {err:e}"
        );
    }
}

#[test]
fn frequency_error_against_sqrt_k_over_m_is_second_order() {
    // (2/h) asin(h omega / 2) / omega - 1 = (h omega)^2 / 24 + O(h^4): check the constant and the rate.
    let hs = [1e-3, 2e-3];
    let errors = hs.map(|h| measured_frequency(h, 200) / omega() - 1.0);
    for (h, e) in hs.iter().zip(&errors) {
        let leading = (h * omega()).powi(2) / 24.0;
        assert!(
            (e / leading - 1.0).abs() <= 0.02,
            "h = {h}: error {e:e}, expected about {leading:e}"
        );
    }
    let rate = (errors[1] / errors[0]).log2();
    assert!(
        (rate - 2.0).abs() <= 0.02,
        "observed order {rate}, expected 2 (errors {errors:?})"
    );
}

#[test]
fn energy_stays_within_the_modified_energy_bound_over_many_periods() {
    // For v' = v - h omega^2 u, u' = u + h v', I = m (v^2 + omega^2 u^2 - h omega^2 u v) / 2
    // = E + (h/2) f . v is conserved exactly. Since k |u v| <= omega E, E stays in
    // [I / (1 + h omega / 2), I / (1 - h omega / 2)], and I = E_0 when starting at rest.
    let h = 1e-3;
    let (system, mut state) = oscillator();
    let mut euler = integrator(h);
    let e0 = system.energies(&state).unwrap().total();
    // The stretch (L + A) - L carries a round-off of about eps L, i.e. 10 eps relative to A.
    assert!(
        (e0 - 0.5 * K * A * A).abs() <= 1e-14 * e0,
        "initial energy {e0}"
    );
    let hw = h * omega();
    let bound = (hw / 2.0) / (1.0 - hw / 2.0);
    let steps = (500.0 * std::f64::consts::TAU / omega() / h) as usize; // 500 periods
    let (mut worst, mut worst_modified) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        euler.step(&system, &mut state).unwrap();
        let e = system.energies(&state).unwrap().total();
        let f = system.forces(&state).unwrap();
        let modified = e + 0.5 * h * f[1].dot(&state.v[1]);
        worst = worst.max((e - e0).abs() / e0);
        worst_modified = worst_modified.max((modified - e0).abs() / e0);
    }
    // The bound is attained to round-off, so allow the round-off the modified energy shows (1e-11).
    assert!(
        worst <= bound + 1e-11,
        "energy error {worst:e} above the bound {bound:e}"
    );
    // The bound is attained (the energy does oscillate at O(h)), so the step is the kick-drift scheme.
    assert!(
        worst >= 0.9 * (hw / 2.0) / (1.0 + hw / 2.0),
        "energy error {worst:e} far below the bound"
    );
    // Round-off only: about 3e4 steps of relative error 1e-16.
    assert!(
        worst_modified <= 1e-11,
        "modified energy drifted by {worst_modified:e}"
    );
}

#[test]
fn stable_step_is_two_over_omega_for_one_mass_on_a_pinned_spring() {
    let (system, state) = oscillator();
    let h = system.stable_step(&state.x).unwrap();
    let expected = 2.0 / omega();
    assert!(
        (h - expected).abs() <= 1e-14 * expected,
        "stable step {h}, expected {expected}"
    );
}

#[test]
fn below_the_stable_step_the_amplitude_stays_on_its_ellipse() {
    // At h omega < 2 the orbit v^2 + omega^2 u^2 - h omega^2 u v = omega^2 A^2 is an ellipse with
    // max |u| = A / sqrt(1 - (h omega)^2 / 4).
    let (system, mut state) = oscillator();
    let h = 0.99 * system.stable_step(&state.x).unwrap();
    let mut euler = integrator(h);
    let bound = A / (1.0 - (h * omega()).powi(2) / 4.0).sqrt();
    let mut worst = 0.0f64;
    for _ in 0..10_000 {
        euler.step(&system, &mut state).unwrap();
        worst = worst.max((state.x[1].x - L).abs());
    }
    assert!(
        worst <= bound * (1.0 + 1e-9),
        "amplitude {worst} above {bound}"
    );
    assert!(
        worst >= 0.99 * bound,
        "amplitude {worst} never approached {bound}: wrong ellipse"
    );
}

#[test]
fn above_the_stable_step_the_oscillator_blows_up_and_the_step_says_so() {
    let (system, mut state) = oscillator();
    let h = 1.01 * system.stable_step(&state.x).unwrap();
    let mut euler = integrator(h);
    let result = euler.run(&system, &mut state, 10_000);
    match result {
        Err(SpringError::NonFiniteState { vertex, time }) => {
            assert_eq!(vertex, 1);
            assert!(time > 0.0 && time < 10_000.0 * h);
        }
        other => panic!(
            "expected a reported blow-up, got {other:?} with x = {:?}",
            state.x[1]
        ),
    }
}
