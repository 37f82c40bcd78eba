//! A term defined outside the workspace's crates, as docs/adding-a-term.md shows: it plugs into every
//! differentiation adapter and into the derivative check with no change to drape.

use std::sync::Arc;

use drape::prelude::*; // SVector, ReducedMap and EnergyError included

/// Area preservation: `E_t = k/2 A_t (A_t / A_t,rest - 1)^2` per triangle, `k` in N/m.
///
/// Stencil: triangle `t` reads `x = [x0, x1, x2]`, the mesh's vertex order. Reduced coordinate: the area
/// ratio `J = |(x1 - x0) x (x2 - x0)| / (2 A_rest)` (R = 1).
struct AreaPenalty {
    k: f64,
    triangles: Vec<[u32; 3]>,
    rest_area: Vec<f64>,
}

impl AreaPenalty {
    fn new(mesh: &TriMesh, k: f64) -> Result<AreaPenalty, EnergyError> {
        if !(k.is_finite() && k > 0.0) {
            return Err(EnergyError::InvalidParameter {
                term: "area-penalty",
                parameter: "k",
                value: k,
                allowed: "k > 0",
            });
        }
        Ok(AreaPenalty {
            k,
            triangles: mesh.triangles().to_vec(),
            rest_area: (0..mesh.num_triangles())
                .map(|t| mesh.triangle_area(t))
                .collect(),
        })
    }
}

impl ElementEnergy<3> for AreaPenalty {
    fn name(&self) -> &'static str {
        "area-penalty"
    }
    fn num_elements(&self) -> usize {
        self.triangles.len()
    }
    fn element_vertices(&self, e: usize) -> [u32; 3] {
        self.triangles[e]
    }
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> T {
        self.reduced_energy(e, &self.reduced_coordinates(e, x))
    }
}

impl ReducedEnergy<3, 1> for AreaPenalty {
    fn reduced_coordinates<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> SVector<T, 1> {
        let n = (x[1] - x[0]).cross(&(x[2] - x[0]));
        SVector::from([n.dot(&n).sqrt() / (self.rest_area[e] * 2.0)])
    }
    fn reduced_energy<T: Scalar>(&self, e: usize, q: &SVector<T, 1>) -> T {
        let d = q[0] - 1.0;
        d * d * (self.k * 0.5 * self.rest_area[e])
    }
    fn reduced_map(&self, e: usize, x: &[Vector3<f64>; 3]) -> ReducedMap<3, 1> {
        // J = |n| / (2 A0), n = (x1 - x0) x (x2 - x0); dJ/dx_a = (n_hat x e_a) / (2 A0) with e_a the edge
        // opposite vertex a, oriented counter-clockwise. The map is not affine: give its Hessian by AD.
        let n = (x[1] - x[0]).cross(&(x[2] - x[0]));
        let nn = n.norm();
        let nh = n / nn;
        let s = 1.0 / (2.0 * self.rest_area[e]);
        let opp = [x[2] - x[1], x[0] - x[2], x[1] - x[0]];
        let jac = [opp.map(|ea| nh.cross(&ea) * s)];
        // Second derivatives through num-dual on the generic map (a user may hand-derive them instead).
        let flat = SVector::<f64, 9>::from_fn(|i, _| x[i / 3][i % 3]);
        let (_, _, h) = drape::num_dual::hessian(
            |y: SVector<drape::num_dual::Dual2SVec64<9>, 9>| {
                let p = [0, 1, 2].map(|a| Vector3::new(y[3 * a], y[3 * a + 1], y[3 * a + 2]));
                self.reduced_coordinates(e, &p)[0]
            },
            &flat,
        );
        let hess = std::array::from_fn(|a| {
            std::array::from_fn(|b| h.fixed_view::<3, 3>(3 * a, 3 * b).into_owned())
        });
        ReducedMap {
            q: SVector::from([nn * s]),
            jacobian: jac,
            hessian: Some(Box::new([hess])),
        }
    }
}

#[test]
fn a_user_defined_term_passes_the_derivative_check_through_every_adapter() {
    let mesh = Grid::new([5, 4], [1.0, 0.8])
        .diagonal(Diagonal::Alternating)
        .build()
        .unwrap();
    let term = Arc::new(AreaPenalty::new(&mesh, 40.0).unwrap());
    let check = Checkable::new(Arc::clone(&term), mesh.positions())
        .unwrap()
        .with_reduced::<1>();
    let x = check.perturbed(mesh.positions(), 0.05, 7);
    let report = check.check(&x, &CheckOptions::default()).unwrap();
    println!("{report}");
    assert!(report.passed(), "{report}");
    assert_eq!(report.agreements.len(), 1);
    assert!(report.agreements[0].worst() <= 1e-12);
}

#[test]
fn a_wrong_reduced_map_fails_the_check() {
    /// The same term with its Jacobian off by 1%: the check must say so.
    struct Wrong(AreaPenalty);
    impl ElementEnergy<3> for Wrong {
        fn name(&self) -> &'static str {
            "wrong"
        }
        fn num_elements(&self) -> usize {
            self.0.num_elements()
        }
        fn element_vertices(&self, e: usize) -> [u32; 3] {
            self.0.element_vertices(e)
        }
        fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> T {
            self.0.element_energy(e, x)
        }
    }
    impl ReducedEnergy<3, 1> for Wrong {
        fn reduced_coordinates<T: Scalar>(&self, e: usize, x: &[Vector3<T>; 3]) -> SVector<T, 1> {
            self.0.reduced_coordinates(e, x)
        }
        fn reduced_energy<T: Scalar>(&self, e: usize, q: &SVector<T, 1>) -> T {
            self.0.reduced_energy(e, q)
        }
        fn reduced_map(&self, e: usize, x: &[Vector3<f64>; 3]) -> ReducedMap<3, 1> {
            let mut m = self.0.reduced_map(e, x);
            m.jacobian[0][1] *= 1.01;
            m
        }
    }
    let mesh = Grid::new([4, 4], [1.0, 1.0]).build().unwrap();
    let term = Arc::new(Wrong(AreaPenalty::new(&mesh, 40.0).unwrap()));
    let check = Checkable::new(Arc::clone(&term), mesh.positions())
        .unwrap()
        .with_reduced::<1>();
    let x = check.perturbed(mesh.positions(), 0.05, 3);
    let report = check.check(&x, &CheckOptions::default()).unwrap();
    assert!(!report.passed(), "{report}");
}
