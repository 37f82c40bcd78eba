//! A new user's third program: a custom area-penalty term written with `ElementKernel` and `PerElement`
//! (one generic function), through the derivative check, a closed form and a static solve. Only `drape`
//! is imported.

use std::sync::Arc;

use drape::prelude::*;

/// Twice the area of a triangle, generic: the rest data and the energy use the same function.
fn double_area<T: Scalar>(x: &[Vector3<T>; 3]) -> T {
    let n = (x[1] - x[0]).cross(&(x[2] - x[0]));
    n.dot(&n).sqrt()
}

/// Area preservation: `E_t = k/2 A_rest (A / A_rest - 1)^2` per triangle, `k` in N/m.
struct AreaPenalty {
    k: f64,
}

impl ElementKernel<3> for AreaPenalty {
    type Rest = f64; // twice the rest area (m^2)
    fn name(&self) -> &'static str {
        "area-penalty"
    }
    fn rest(&self, x: &[Vector3<f64>; 3]) -> Result<f64, String> {
        Ok(double_area(x))
    }
    fn energy<T: Scalar>(&self, a2: &f64, x: &[Vector3<T>; 3]) -> T {
        let j = double_area(x) / *a2;
        (j - 1.0) * (j - 1.0) * (self.k * 0.25 * a2)
    }
}

#[test]
fn the_area_penalty_passes_the_derivative_check() -> Result<(), Box<dyn std::error::Error>> {
    let mesh = Grid::new([5, 4], [1.0, 0.8])
        .diagonal(Diagonal::Alternating)
        .build()?;
    let term = Arc::new(PerElement::triangles(&mesh, AreaPenalty { k: 40.0 })?);
    let check = Checkable::new(term, mesh.positions())?;
    let x = check.perturbed(mesh.positions(), 0.05, 7);
    let report = check.check(&x, &CheckOptions::default())?;
    println!("{report}");
    assert!(report.passed(), "{report}");
    Ok(())
}

#[test]
fn the_area_penalty_has_its_closed_form_and_no_force_at_rest()
-> Result<(), Box<dyn std::error::Error>> {
    let mesh = Grid::new([4, 6], [2.0, 3.0]).build()?;
    let k = 40.0;
    let term = Arc::new(PerElement::triangles(&mesh, AreaPenalty { k })?);
    let mut potential = Potential::new(mesh.num_vertices(), vec![Box::new(Ad::new(term))])?;
    let (e0, g0) = potential.gradient(mesh.positions())?;
    assert_eq!(e0, 0.0);
    assert!(g0.iter().all(|g| g.abs() < 1e-12));
    // A stretch (sx, sy) in the plane multiplies every area by sx sy: E = k/2 A (sx sy - 1)^2, A = 6 m^2.
    for (sx, sy) in [(1.1, 1.0), (0.9, 1.2), (1.0, 1.0)] {
        let x: Vec<_> = mesh
            .positions()
            .iter()
            .map(|p| Vector3::new(p.x * sx, p.y * sy, p.z))
            .collect();
        let want = 0.5 * k * 6.0 * (sx * sy - 1.0_f64).powi(2);
        let got = potential.value(&x)?;
        assert!(
            (got - want).abs() <= 1e-12 * (1.0 + want),
            "{sx} {sy}: {got} vs {want}"
        );
    }
    Ok(())
}

#[test]
fn a_bad_rest_state_is_refused_naming_the_element() {
    #[derive(Debug)]
    struct Refuses;
    impl ElementKernel<2> for Refuses {
        type Rest = ();
        fn name(&self) -> &'static str {
            "refuses"
        }
        fn rest(&self, x: &[Vector3<f64>; 2]) -> Result<(), String> {
            if x[0].x > 0.5 {
                Err("too far right".into())
            } else {
                Ok(())
            }
        }
        fn energy<T: Scalar>(&self, _: &(), x: &[Vector3<T>; 2]) -> T {
            x[0].x
        }
    }
    let mesh = Grid::new([2, 2], [1.0, 1.0]).build().unwrap();
    let err = PerElement::edges(&mesh, Refuses).unwrap_err();
    let first = mesh
        .edges()
        .vertices()
        .iter()
        .position(|e| mesh.positions()[e[0] as usize].x > 0.5);
    match &err {
        EnergyError::InvalidRest { term, element, why } => {
            assert_eq!(
                (*term, Some(*element), why.as_str()),
                ("refuses", first, "too far right")
            );
        }
        other => panic!("{other}"),
    }
    let out_of_range = PerElement::new(Refuses, vec![[0, 99]], mesh.positions()).unwrap_err();
    assert!(
        out_of_range.to_string().contains("vertex 99"),
        "{out_of_range}"
    );
}

/// A sheet hanging in its own plane from its top edge under gravity, with or without the area penalty.
fn hang(area_k: Option<f64>) -> Result<(Model, State, StaticReport), Box<dyn std::error::Error>> {
    let grid = Grid::new([8, 8], [1.0, 1.0]);
    let mesh = grid.build()?;
    let sheet = PlaneStress::new("soft sheet", 2e4, 0.3, 1e-3)?;
    let mut terms: Vec<Box<dyn Energy>> = vec![Box::new(ReducedAd::new(Arc::new(
        StvkMembrane::new(&mesh, sheet, RestFrame::Flattened)?,
    )))];
    if let Some(k) = area_k {
        terms.push(Box::new(Ad::new(Arc::new(PerElement::triangles(
            &mesh,
            AreaPenalty { k },
        )?))));
    }
    let top: Vec<u32> = (0..=8).map(|i| grid.vertex(i, 8)).collect();
    let mut model = Model::new(
        lumped_masses(&mesh, 1.0)?,
        Potential::new(mesh.num_vertices(), terms)?,
    )?
    .with_gravity(Vector3::new(0.0, -STANDARD_GRAVITY, 0.0))
    .with_pins(Pins::fixed(mesh.num_vertices(), &top)?)?;
    let mut state = model.state(mesh.positions().to_vec())?;
    let report = solve_static(&mut model, &mut state, &StaticParams::default())?;
    Ok((model, state, report))
}

#[test]
fn a_static_solve_with_the_area_penalty_balances_the_weight_and_stiffens_the_sheet()
-> Result<(), Box<dyn std::error::Error>> {
    let (mut model, state, report) = hang(Some(2e3))?;
    assert!(report.converged, "{report:?}");
    // Force balance, checked independently of the solver: grad E = M g on every free DOF.
    let masses = model.masses().to_vec();
    let g = model.gravity();
    let free = model.pins().free_dofs().to_vec();
    let (_, gradient) = model.potential_mut().gradient(&state.x)?;
    let weight: f64 = masses.iter().sum::<f64>() * STANDARD_GRAVITY;
    let worst = free
        .iter()
        .map(|&d| {
            let d = d as usize;
            (gradient[d] - masses[d / 3] * g[d % 3]).abs()
        })
        .fold(0.0, f64::max);
    assert!(
        worst <= 1e-6 * weight,
        "imbalance {worst:e} N against a weight of {weight} N"
    );
    // The area penalty resists the stretch: the bottom corner sags less with it than without.
    let (_, without, plain) = hang(None)?;
    assert!(plain.converged, "{plain:?}");
    let sag = |s: &State| 0.0 - s.x[0].y;
    assert!(
        sag(&state) > 0.0 && sag(&state) < sag(&without),
        "{} vs {}",
        sag(&state),
        sag(&without)
    );
    Ok(())
}
