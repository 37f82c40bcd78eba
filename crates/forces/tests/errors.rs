//! Bad input gives a typed error naming the element or parameter, never a panic and never a silent sum.

mod common;

use std::sync::Arc;

use common::*;
use drape_energy::{NeoHookeanMembrane, PlaneStress, RestFrame, Spring, SpringEnergy};
use drape_forces::{
    Ad, BuildError, Energy, EvalError, Hand, OneRingFd, Potential, Projection, Quantity, ReducedAd,
};
use nalgebra::Vector3;

fn non_finite(
    r: Result<impl std::fmt::Debug, EvalError>,
) -> (&'static str, usize, Vec<u32>, Quantity) {
    match r {
        Err(EvalError::NonFinite {
            term,
            element,
            vertices,
            what,
        }) => (term, element, vertices, what),
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

#[test]
fn an_infinite_element_energy_is_reported_by_every_method_with_its_element() {
    let mesh = grid(70);
    let x = deformed(&mesh, 61);
    // Element 9000 lies in the third pipeline wave: errors must survive the pipelining.
    for poisoned_element in [7, 9000] {
        let poisoned = Arc::new(Poisoned {
            inner: Arc::new(TriangleStvk::new(&mesh, 1.0, 1.0)),
            element: poisoned_element,
        });
        let expected_vertices = mesh.triangles()[poisoned_element].to_vec();
        let adapters: Vec<Box<dyn Energy>> = vec![
            Box::new(Ad::new(Arc::clone(&poisoned))),
            Box::new(OneRingFd::new(Arc::clone(&poisoned), mesh.positions()).unwrap()),
        ];
        for a in adapters {
            let mut g = vec![0.0; 3 * x.len()];
            let (term, e, v, what) = non_finite(a.value(&x));
            assert_eq!(
                (term, e, &v, what),
                (
                    "poisoned",
                    poisoned_element,
                    &expected_vertices,
                    Quantity::Energy
                )
            );
            let (_, e, _, what) = non_finite(a.add_gradient(&x, &mut g));
            assert_eq!(e, poisoned_element, "{}", a.method());
            assert_eq!(what, Quantity::Energy);
            let mut p = Potential::new(x.len(), vec![a]).unwrap();
            let (_, e, _, _) = non_finite(
                p.gradient_hessian(&x, Projection::Clamp)
                    .map(|ev| ev.energy),
            );
            assert_eq!(e, poisoned_element);
            let message = p.value(&x).unwrap_err().to_string();
            assert!(
                message.contains(&format!("element {poisoned_element}")),
                "{message}"
            );
            assert!(message.contains("poisoned"), "{message}");
        }
    }
}

#[test]
fn a_collapsed_neo_hookean_triangle_is_reported_not_summed() {
    let mesh = grid(4);
    let mut x = mesh.positions().to_vec();
    let m = PlaneStress::new("test", 1e5, 0.3, 1e-3).unwrap();
    let neo = Arc::new(NeoHookeanMembrane::new(&mesh, m, RestFrame::Flattened).unwrap());
    // Collapse triangle 5 onto a line: move its third vertex onto the first two's line.
    let t = mesh.triangles()[5];
    x[t[2] as usize] = (x[t[0] as usize] + x[t[1] as usize]) * 0.5;
    let ad = ReducedAd::<_, 3, 6>::new(neo);
    let (term, e, _, what) = non_finite(ad.value(&x));
    assert_eq!(term, "neo_hookean");
    assert_eq!(what, Quantity::Energy);
    // The first triangle in element order that the move collapsed or inverted.
    assert!(
        mesh.triangles()[e].contains(&t[2]),
        "element {e} does not contain the moved vertex"
    );
    assert!(e <= 5);
}

#[test]
fn a_nan_gradient_is_reported_as_a_gradient_error() {
    // Two springs of zero current length: the AD derivative of |d| at d = 0 is 0/0.
    let mesh = grid(2);
    let mut x = mesh.positions().to_vec();
    x[1] = x[0];
    let term = Arc::new(EdgeSpring::new(&mesh, 1.0));
    let e01 = mesh
        .edges()
        .vertices()
        .iter()
        .position(|&e| e == [0, 1])
        .unwrap();
    let mut g = vec![0.0; 3 * x.len()];
    let (_, e, v, what) = non_finite(Ad::new(Arc::clone(&term)).add_gradient(&x, &mut g));
    assert_eq!((e, v, what), (e01, vec![0, 1], Quantity::Gradient));
    // drape-energy's own springs define the zero-length point as a constant instead: no error.
    let springs = Arc::new(
        SpringEnergy::new(
            x.len(),
            vec![Spring {
                vertices: [0, 1],
                rest_length: 1.0,
                stiffness: 1.0,
            }],
        )
        .unwrap(),
    );
    g.fill(0.0);
    assert!(Hand::new(springs).add_gradient(&x, &mut g).is_ok());
}

#[test]
fn mismatched_sizes_are_typed_errors() {
    let mesh = grid(3);
    let x = mesh.positions().to_vec();
    let term = Arc::new(TriangleStvk::new(&mesh, 1.0, 1.0));
    let ad = Ad::new(Arc::clone(&term));
    match ad.value(&x[..5]) {
        Err(EvalError::TooFewVertices {
            needed_max, found, ..
        }) => {
            assert_eq!((needed_max as usize, found), (x.len() - 1, 5))
        }
        other => panic!("{other:?}"),
    }
    let mut short = vec![0.0; 3 * x.len() - 1];
    assert!(matches!(
        ad.add_gradient(&x, &mut short),
        Err(EvalError::LengthMismatch {
            what: "gradient",
            ..
        })
    ));
    let (mut g, mut h) = (vec![0.0; 9], vec![0.0; 80]);
    assert!(matches!(
        ad.element_derivatives(0, &x, &mut g, &mut h),
        Err(EvalError::LengthMismatch {
            what: "element Hessian",
            ..
        })
    ));
    assert!(matches!(
        ad.element_derivatives(99, &x, &mut g, &mut vec![0.0; 81]),
        Err(EvalError::NoSuchElement { element: 99, .. })
    ));
    let mut p = Potential::new(x.len(), vec![Box::new(ad)]).unwrap();
    assert!(matches!(
        p.value(&x[..3]),
        Err(EvalError::LengthMismatch {
            what: "positions",
            ..
        })
    ));
    assert!(p.gradient(&[Vector3::zeros(); 2]).is_err());
}

#[test]
fn construction_errors_name_the_element_and_option() {
    let mesh = grid(3);
    let term = Arc::new(TriangleStvk::new(&mesh, 1.0, 1.0));
    match Potential::new(10, vec![Box::new(Ad::new(Arc::clone(&term)))]) {
        Err(BuildError::VertexOutOfRange {
            term,
            element,
            vertex,
            num_vertices,
        }) => {
            assert_eq!(term, "test-stvk");
            assert!(vertex >= 10 && num_vertices == 10);
            assert!(mesh.triangles()[element].contains(&vertex));
        }
        other => panic!("{:?}", other.err()),
    }
    assert!(matches!(
        OneRingFd::new(Arc::clone(&term), &mesh.positions()[..4]),
        Err(BuildError::VertexOutOfRange { .. })
    ));
    let fd = OneRingFd::new(Arc::clone(&term), mesh.positions()).unwrap();
    match fd.with_steps(0.0, 1e-4) {
        Err(e @ BuildError::InvalidOption { .. }) => {
            assert!(e.to_string().contains("gradient step"))
        }
        other => panic!("{:?}", other.err()),
    }
}

#[test]
fn a_sink_from_another_pattern_is_refused() {
    let mesh = grid(3);
    let x = mesh.positions().to_vec();
    let term = Arc::new(TriangleStvk::new(&mesh, 1.0, 1.0));
    let a: Box<dyn Energy> = Box::new(Ad::new(Arc::clone(&term)));
    let b: Box<dyn Energy> = Box::new(Ad::new(Arc::clone(&term)));
    let (pa, _) = drape_forces::HessianPattern::build(x.len(), &[a.as_ref()]).unwrap();
    let (_, blocks_b) = drape_forces::HessianPattern::build(x.len(), &[b.as_ref()]).unwrap();
    let mut h = drape_forces::SparseHessian::zeros(Arc::new(pa));
    assert!(matches!(
        h.sink("test-stvk", &blocks_b[0]),
        Err(BuildError::PatternMismatch { .. })
    ));
    // And offsets of another term on the right pattern are refused by the term.
    let spring: Box<dyn Energy> = Box::new(Hand::new(Arc::new(EdgeSpring::new(&mesh, 1.0))));
    let (pc, blocks_c) =
        drape_forces::HessianPattern::build(x.len(), &[a.as_ref(), spring.as_ref()]).unwrap();
    let mut hc = drape_forces::SparseHessian::zeros(Arc::new(pc));
    let mut g = vec![0.0; 3 * x.len()];
    let sink = hc.sink("test-spring", &blocks_c[1]).unwrap();
    assert!(matches!(
        a.add_hessian(&x, &mut g, sink, Projection::None),
        Err(EvalError::LengthMismatch { .. })
    ));
}
