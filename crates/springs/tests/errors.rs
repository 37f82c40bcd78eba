//! Bad input gives a typed error that names the spring, family, vertex or parameter, never a panic.

mod common;

use common::{grid, params};
use drape_mesh::Diagonal;
use drape_springs::{
    BlockTriplets, Family, FamilyParams, MassSpring, Masses, Spring, SpringError, SpringParams,
    Springs, State, SymplecticEuler, SymplecticEulerParams,
};
use nalgebra::{Vector3, vector};

fn spring(vertices: [u32; 2]) -> Spring {
    Spring {
        vertices,
        rest_length: 1.0,
        stiffness: 10.0,
        damping: 0.1,
        family: Family::Shear,
    }
}

#[test]
fn negative_or_non_finite_family_parameters_name_the_family() {
    let (_, mesh, quads) = grid([2, 2], [1.0, 1.0], Diagonal::IJ);
    for (bad, parameter) in [
        (FamilyParams::new(-1.0, 0.0), "stiffness"),
        (FamilyParams::new(f64::NAN, 0.0), "stiffness"),
        (FamilyParams::new(1.0, -0.5), "damping"),
        (FamilyParams::new(1.0, f64::INFINITY), "damping"),
    ] {
        let p = SpringParams {
            shear: bad,
            ..params()
        };
        let err = Springs::from_quads(&mesh, &quads, &p).unwrap_err();
        match &err {
            SpringError::InvalidFamilyParameter {
                family,
                parameter: got,
                ..
            } => {
                assert_eq!((*family, *got), (Family::Shear, parameter));
            }
            other => panic!("{other:?}"),
        }
        let message = err.to_string();
        assert!(
            message.contains("shear") && message.contains(parameter),
            "{message}"
        );
        // The same check applies without quads (shear springs are then not built, but the parameters
        // are still the caller's mistake).
        assert!(Springs::from_mesh(&mesh, &p).is_err());
    }
}

#[test]
fn explicit_springs_are_checked_one_by_one() {
    let n = 4;
    let err = Springs::new(n, vec![spring([0, 1]), spring([2, 9])]).unwrap_err();
    assert_eq!(
        err,
        SpringError::SpringVertexOutOfRange {
            spring: 1,
            family: Family::Shear,
            vertex: 9,
            vertices: 4
        }
    );
    let err = Springs::new(n, vec![spring([3, 3])]).unwrap_err();
    assert_eq!(
        err,
        SpringError::SpringSameVertex {
            spring: 0,
            family: Family::Shear,
            vertex: 3
        }
    );
    for rest_length in [0.0, -1.0, f64::NAN] {
        let s = Spring {
            rest_length,
            ..spring([0, 2])
        };
        let err = Springs::new(n, vec![spring([0, 1]), s]).unwrap_err();
        assert!(
            matches!(
                err,
                SpringError::NonPositiveRestLength {
                    spring: 1,
                    vertices: [0, 2],
                    ..
                }
            ),
            "{err:?}"
        );
        assert!(err.to_string().contains("shear spring 1"), "{err}");
    }
    let s = Spring {
        stiffness: -3.0,
        ..spring([0, 2])
    };
    let err = Springs::new(n, vec![s]).unwrap_err();
    assert!(
        matches!(
            err,
            SpringError::InvalidSpringParameter {
                spring: 0,
                parameter: "stiffness",
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn bend_springs_between_coincident_wings_are_rejected() {
    // Two triangles folded flat onto each other: the wings 2 and 3 of hinge 0-1 coincide at rest.
    let x = vec![
        vector![0.0, 0.0, 0.0],
        vector![1.0, 0.0, 0.0],
        vector![0.5, 1.0, 0.0],
        vector![0.5, 1.0, 0.0],
    ];
    let mesh = drape_mesh::TriMesh::new(x, vec![[0, 1, 2], [1, 0, 3]]).unwrap();
    let err = Springs::from_mesh(&mesh, &params()).unwrap_err();
    assert!(
        matches!(
            err,
            SpringError::NonPositiveRestLength {
                family: Family::Bend,
                rest_length: 0.0,
                ..
            }
        ),
        "{err:?}"
    );
}

fn small_system() -> MassSpring {
    let springs = Springs::new(3, vec![spring([0, 1]), spring([1, 2])]).unwrap();
    MassSpring::new(springs, Masses::uniform(3, 1.0).unwrap()).unwrap()
}

#[test]
fn model_parameters_are_checked() {
    let springs = Springs::new(3, vec![spring([0, 1])]).unwrap();
    let err = MassSpring::new(springs, Masses::uniform(2, 1.0).unwrap()).unwrap_err();
    assert!(
        matches!(
            err,
            SpringError::VertexCount {
                len: 2,
                vertices: 3,
                ..
            }
        ),
        "{err:?}"
    );
    let err = small_system()
        .with_gravity(vector![0.0, f64::NAN, 0.0])
        .unwrap_err();
    assert!(matches!(err, SpringError::InvalidGravity { .. }), "{err:?}");
    let err = small_system().with_drag(-0.1).unwrap_err();
    assert_eq!(err, SpringError::InvalidDrag { value: -0.1 });
    let err = small_system().with_pins(&[0, 5]).unwrap_err();
    assert_eq!(
        err,
        SpringError::PinOutOfRange {
            pin: 1,
            vertex: 5,
            vertices: 3
        }
    );
    for h in [0.0, -1e-3, f64::NAN] {
        let err = SymplecticEuler::new(SymplecticEulerParams { h }).unwrap_err();
        assert!(matches!(err, SpringError::InvalidStep { .. }), "{err:?}");
    }
}

#[test]
fn states_and_buffers_of_the_wrong_size_are_rejected() {
    let system = small_system();
    let mut euler = SymplecticEuler::new(SymplecticEulerParams::default()).unwrap();
    let mut short = State::new(vec![Vector3::zeros(); 2]);
    let err = euler.step(&system, &mut short).unwrap_err();
    assert!(
        matches!(
            err,
            SpringError::VertexCount {
                len: 2,
                vertices: 3,
                ..
            }
        ),
        "{err:?}"
    );
    assert_eq!(
        short.t, 0.0,
        "a rejected step must leave the state unchanged"
    );
    let mut state = State::new(vec![Vector3::zeros(), Vector3::x(), Vector3::x() * 2.0]);
    state.v.pop();
    assert!(matches!(
        system.forces(&state),
        Err(SpringError::VertexCount { .. })
    ));
    assert!(matches!(
        system.energies(&state),
        Err(SpringError::VertexCount { .. })
    ));
    let x = vec![Vector3::zeros(); 3];
    let mut f = vec![Vector3::zeros(); 4];
    assert!(system.springs().add_forces(&x, &x, &mut f).is_err());
    let mut small = BlockTriplets::new(2);
    let mut ok = BlockTriplets::new(3);
    assert!(
        system
            .springs()
            .add_jacobians(&x, &x, &mut small, &mut ok)
            .is_err()
    );
    assert!(ok.mul(&[Vector3::zeros(); 2]).is_err());
}
