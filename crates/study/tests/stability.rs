//! Stability studies through the library API: a small map's classification and critical time step, its
//! JSON round trip (non-finite floats included), and bad specs.

use std::path::PathBuf;

use drape_study::stability::{self, Scheme, StabilitySpec, StabilityStudy, Status, Sweep};
use drape_study::{SceneSource, StudyError};

fn scene() -> SceneSource {
    SceneSource::from_file(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../validation/scenes/stability_membrane.toml"),
    )
    .expect("the scene loads")
}

fn small() -> StabilitySpec {
    StabilitySpec {
        sweep: Some(Sweep::Young(vec![1e5, 1e3])),
        dt: Some(vec![1e-2, 1e-4]),
        integrators: Some(vec![Scheme::SymplecticEuler, Scheme::BackwardEuler]),
        steps: 40,
        bisect: true,
        ..StabilitySpec::default()
    }
}

#[test]
fn a_small_map_classifies_every_cell_and_bisects_below_the_estimate() {
    let s = stability::run(&small(), &scene(), &()).expect("the study runs");
    // sorted ascending, every combination once
    assert_eq!(s.parameters.stiffness, [1e3, 1e5]);
    assert_eq!(s.parameters.dt, [1e-4, 1e-2]);
    assert_eq!(s.cells.len(), 2 * 2 * 2);
    // backward Euler is stable everywhere; symplectic Euler at the smallest dt
    for c in &s.cells {
        if c.integrator == Scheme::BackwardEuler || c.dt == 1e-4 {
            assert_eq!(c.status, Status::Stable, "{c:?}");
        }
    }
    // one critical row per stiffness for the explicit scheme, its bisection within 10% of 2/omega_max
    assert_eq!(s.critical.len(), 2);
    for c in &s.critical {
        let ratio = c.ratio.expect("bisected");
        assert!((0.9..=1.1).contains(&ratio), "{c:?}");
        let (lo, hi) = (c.measured_stable.unwrap(), c.measured_unstable.unwrap());
        assert!(
            hi / lo <= 1.0 + stability::BISECT_TOLERANCE * 1.0001,
            "{c:?}"
        );
    }
}

#[test]
fn a_study_round_trips_through_its_json_with_non_finite_values_as_nan() {
    let mut s = stability::run(
        &StabilitySpec {
            bisect: false,
            ..small()
        },
        &scene(),
        &(),
    )
    .unwrap();
    let back = StabilityStudy::from_json(&s.to_json().unwrap()).unwrap();
    assert_eq!(back, s);
    // a blown-up cell's energy is infinite: JSON has no infinity, so it is written null, read as NaN
    s.cells[0].energy_drift = f64::INFINITY;
    s.cells[0].max_step_gain = f64::NAN;
    s.cells[1].energy_drift = 0.009235540887075873;
    let text = s.to_json().unwrap();
    assert!(text.contains("\"energy_drift\": null"), "{text}");
    let back = StabilityStudy::from_json(&text).unwrap();
    assert!(back.cells[0].energy_drift.is_nan() && back.cells[0].max_step_gain.is_nan());
    assert_eq!(
        back.cells[1].energy_drift.to_bits(),
        0.009235540887075873f64.to_bits()
    );
}

#[test]
fn bad_specs_are_input_errors() {
    let cases: Vec<(StabilitySpec, &str)> = vec![
        (
            StabilitySpec {
                sweep: Some(Sweep::Young(vec![])),
                ..small()
            },
            "--young is empty",
        ),
        (
            StabilitySpec {
                dt: Some(vec![1e-3, f64::NAN]),
                ..small()
            },
            "every value must be a finite number > 0",
        ),
        (
            StabilitySpec {
                sweep: Some(Sweep::SpringK(vec![1e3])),
                ..small()
            },
            "has no `springs` entry",
        ),
        (
            StabilitySpec {
                integrators: Some(vec![]),
                ..small()
            },
            "--integrators is empty",
        ),
        (
            StabilitySpec {
                integrators: Some(vec![Scheme::Baseline]),
                ..small()
            },
            "is not springs-only",
        ),
        (
            StabilitySpec {
                steps: 0,
                ..small()
            },
            "--steps 1 or more",
        ),
        (
            StabilitySpec {
                perturbation: 0.7,
                ..small()
            },
            "in (0, 0.5)",
        ),
    ];
    assert_eq!("bdf2".parse::<Scheme>(), Ok(Scheme::Bdf2));
    let unknown = "leapfrog".parse::<Scheme>().unwrap_err();
    assert!(
        unknown.message().contains("allowed: forward-euler"),
        "{unknown}"
    );
    for (spec, expected) in cases {
        match stability::run(&spec, &scene(), &()) {
            Err(StudyError::Input(m)) => assert!(m.contains(expected), "{m:?} lacks {expected:?}"),
            Err(e) => panic!("{expected}: not an input error: {e}"),
            Ok(_) => panic!("{expected}: accepted"),
        }
    }
}
