//! The derivative-check utility: passes correct terms with a V-shaped error table, and fails each kind of
//! wrong derivative it exists to find.

mod common;

use std::sync::Arc;

use common::*;
use drape_energy::{
    Gravity, HingeBending, PlaneStress, QuadraticBending, RestFrame, STANDARD_GRAVITY,
    SpringEnergy, StvkMembrane, lumped_masses,
};
use drape_forces::{CheckOptions, CheckReport, Checkable, CheckableTerm, Method};
use drape_mesh::TriMesh;
use nalgebra::Vector3;

fn cloth() -> PlaneStress {
    PlaneStress::new("test", 2.0e5, 0.3, 1.0e-3).unwrap()
}

/// What a command line would hold: a scene's terms, checkable without knowing their types.
fn scene_terms(mesh: &TriMesh) -> Vec<Box<dyn CheckableTerm>> {
    let rest = mesh.positions();
    let stvk = Arc::new(StvkMembrane::new(mesh, cloth(), RestFrame::Flattened).unwrap());
    let hinge = Arc::new(HingeBending::new(mesh, cloth()).unwrap());
    let quad = Arc::new(QuadraticBending::new(mesh, cloth()).unwrap());
    let springs = Arc::new(SpringEnergy::from_edges(mesh, 20.0).unwrap());
    let gravity = Arc::new(
        Gravity::new(
            lumped_masses(mesh, 0.1).unwrap(),
            Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
        )
        .unwrap(),
    );
    vec![
        Box::new(Checkable::new(stvk, rest).unwrap().with_reduced()),
        Box::new(
            Checkable::new(hinge, rest)
                .unwrap()
                .with_reduced()
                .with_hand(),
        ),
        Box::new(
            Checkable::new(quad, rest)
                .unwrap()
                .with_reduced()
                .with_hand(),
        ),
        Box::new(Checkable::new(springs, rest).unwrap().with_hand()),
        Box::new(Checkable::new(gravity, rest).unwrap().with_hand()),
    ]
}

#[test]
fn correct_terms_pass_with_a_v_shaped_error_curve() {
    let mesh = grid(6);
    let x = deformed(&mesh, 71);
    let options = CheckOptions::default();
    for term in scene_terms(&mesh) {
        let report = term.check(&x, &options).unwrap();
        println!("{report}");
        assert!(report.passed(), "{report}");
        let expected_methods: &[Method] = match term.name() {
            "stvk" => &[Method::ReducedAd],
            "springs" | "gravity" => &[Method::Hand],
            _ => &[Method::ReducedAd, Method::Hand],
        };
        let got: Vec<Method> = report.agreements.iter().map(|a| a.method).collect();
        assert_eq!(got, expected_methods, "{}", term.name());
        // The V: truncation on the left, round-off on the right, for the non-polynomial terms.
        if matches!(term.name(), "stvk" | "hinge" | "springs") {
            let (_, best) = report.best_gradient().unwrap();
            let first = report.steps.first().unwrap().gradient;
            let last = report.steps.last().unwrap().gradient;
            assert!(first > 100.0 * best && last > 10.0 * best, "{report}");
        }
    }
}

fn failures_mention(report: &CheckReport, what: &str) -> bool {
    !report.passed() && report.failures.iter().any(|f| f.contains(what))
}

#[test]
fn a_wrong_hand_hessian_fails_the_check() {
    let mesh = grid(4);
    let x = deformed(&mesh, 72);
    let mut spring = EdgeSpring::new(&mesh, 3.0);
    spring.broken_hand_hessian = true;
    let report = Checkable::new(Arc::new(spring), mesh.positions())
        .unwrap()
        .with_hand()
        .check(&x, &CheckOptions::default())
        .unwrap();
    println!("{report}");
    assert!(failures_mention(&report, "hand"), "{report}");
    let hand = report.agreements[0];
    assert!(
        hand.value <= 1e-14 && hand.gradient <= 1e-14,
        "only the Hessian is wrong"
    );
    assert!(hand.hessian > 1e-3);
}

#[test]
fn a_wrong_reduced_map_fails_the_check() {
    let mesh = grid(4);
    let x = deformed(&mesh, 73);
    let mut stvk = TriangleStvk::new(&mesh, 2.0, 1.0);
    stvk.jacobian_scale = 1.0 + 1e-6;
    let report = Checkable::new(Arc::new(stvk), mesh.positions())
        .unwrap()
        .with_reduced()
        .check(&x, &CheckOptions::default())
        .unwrap();
    println!("{report}");
    assert!(failures_mention(&report, "reduced-ad"), "{report}");
}

#[test]
fn an_energy_that_detaches_a_value_from_its_derivative_fails_the_fd_check() {
    let mesh = grid(4);
    let x = deformed(&mesh, 74);
    let report = Checkable::new(
        Arc::new(DetachedSpring(EdgeSpring::new(&mesh, 3.0))),
        mesh.positions(),
    )
    .unwrap()
    .check(&x, &CheckOptions::default())
    .unwrap();
    println!("{report}");
    assert!(
        failures_mention(&report, "one-ring FD gradient"),
        "{report}"
    );
    // A floor, not a V: the error stops falling far above round-off.
    let (_, best) = report.best_gradient().unwrap();
    assert!(best > 1e-3);
}

#[test]
fn sampling_caps_the_checked_vertices_and_perturbation_is_seeded_and_bounded() {
    let mesh = grid(10);
    let term = Checkable::new(
        Arc::new(HingeBending::new(&mesh, cloth()).unwrap()),
        mesh.positions(),
    )
    .unwrap()
    .with_hand();
    let x = term.perturbed(mesh.positions(), 0.1, 7);
    assert_eq!(x, term.perturbed(mesh.positions(), 0.1, 7));
    assert_ne!(x, term.perturbed(mesh.positions(), 0.1, 8));
    let h = 1.0 / 10.0;
    for (p, q) in x.iter().zip(mesh.positions()) {
        // L_v is the mean vertex distance of incident hinges, at most the hinge diagonal sqrt(5) h.
        assert!((p - q).amax() <= 0.1 * 5f64.sqrt() * h);
    }
    let options = CheckOptions {
        max_vertices: Some(10),
        ..CheckOptions::default()
    };
    let report = term.check(&x, &options).unwrap();
    assert_eq!(report.vertices_checked, 10);
    assert_eq!(report.vertices_total, mesh.num_vertices());
    assert!(report.passed(), "{report}");
}

/// A valid mesh with a sliver triangle (area / l^2 = 2.5e-7, far above drape's degeneracy bound): the
/// FD Hessian's V is shifted past the default sweep's smallest step, since the sliver's derivatives change
/// over its height. The check follows the V down (it still falls like truncation at 1e-8) and passes at
/// a smaller step, while the default sweep alone would have failed a correct term.
#[test]
fn a_sliver_triangle_shifts_the_v_and_the_sweep_follows_it() {
    let d = 1e-6;
    let positions = vec![
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(1.0, 1.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(0.5, 0.5 - d, 0.0),
    ];
    let mesh = TriMesh::new(positions, vec![[0, 1, 4], [1, 2, 4], [0, 4, 2], [0, 2, 3]]).unwrap();
    let stvk = Arc::new(StvkMembrane::new(&mesh, cloth(), RestFrame::Flattened).unwrap());
    let term = Checkable::new(stvk, mesh.positions())
        .unwrap()
        .with_reduced();
    let options = CheckOptions::default();
    let report = term.check(mesh.positions(), &options).unwrap();
    let default_steps = options.steps.len();
    assert!(report.steps.len() > default_steps, "{report}");
    let at_default_end = report.steps[default_steps - 1].hessian;
    assert!(
        at_default_end > options.tolerances.fd_hessian,
        "the default sweep alone would pass: {report}"
    );
    let (step, best) = report.best_hessian().unwrap();
    assert!(
        step < options.steps[default_steps - 1] && best <= options.tolerances.fd_hessian,
        "{report}"
    );
    assert!(report.steps.last().unwrap().step >= 1e-12, "{report}");
}
