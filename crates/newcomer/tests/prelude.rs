//! `use drape::prelude::*` covers a whole simulation: every name below comes from the prelude alone
//! (a missing or ambiguous name fails to compile), and the program runs end to end.

use std::ops::ControlFlow;
use std::sync::Arc;

use drape::prelude::*;

/// A kernel that needs the scalar helpers: `+inf` for a collapsed edge, decided on the real part.
struct Spring {
    k: f64,
}

impl ElementKernel<2> for Spring {
    type Rest = f64;
    fn name(&self) -> &'static str {
        "spring"
    }
    fn rest(&self, x: &[Vector3<f64>; 2]) -> Result<f64, String> {
        let l = (x[1] - x[0]).norm();
        if l > 0.0 {
            Ok(l)
        } else {
            Err("zero rest length".into())
        }
    }
    fn energy<T: Scalar>(&self, l0: &f64, x: &[Vector3<T>; 2]) -> T {
        let d = x[1] - x[0];
        let l = d.dot(&d).sqrt();
        if re(l) <= 1e-12 * l0 {
            return constant(f64::INFINITY);
        }
        (l - *l0) * (l - *l0) * (0.5 * self.k / l0)
    }
}

#[test]
fn the_prelude_alone_builds_steps_solves_checks_and_writes()
-> Result<(), Box<dyn std::error::Error>> {
    let mesh: TriMesh = Grid::new([4, 4], [1.0, 1.0]).build()?;
    let cloth: PlaneStress = PlaneStress::new("cotton", 1e5, 0.3, 1e-3)?;
    let springs = Arc::new(PerElement::edges(&mesh, Spring { k: 10.0 })?);
    let terms: Vec<Box<dyn Energy>> = vec![
        Box::new(ReducedAd::new(Arc::new(StvkMembrane::new(
            &mesh,
            cloth,
            RestFrame::Flattened,
        )?))),
        Box::new(Hand::new(Arc::new(QuadraticBending::new(&mesh, cloth)?))),
        Box::new(OneRingFd::new(Arc::clone(&springs), mesh.positions())?),
    ];
    let potential: Potential = Potential::new(mesh.num_vertices(), terms)?;
    // What a user prints: the potential's terms and methods, an adapter's term, an integrator's params.
    let shown = format!("{potential:?}");
    assert!(
        shown.contains("(\"stvk\", ReducedAd)") && shown.contains("(\"spring\", OneRingFd)"),
        "{shown}"
    );
    assert!(format!("{:?}", Ad::new(Arc::clone(&springs))).contains("\"spring\""));
    assert!(format!("{:?}", BackwardEuler::default()).contains("params"));
    let pins: Pins = Pins::new(mesh.num_vertices(), vec![Pin::fixed(0), Pin::fixed(4)])?;
    let mut model: Model = Model::new(lumped_masses(&mesh, 0.1)?, potential)?
        .with_gravity(Vector3::new(0.0, 0.0, -STANDARD_GRAVITY))
        .with_pins(pins)?;
    let mut state: State = model.state(mesh.positions().to_vec())?;

    let integrators: Vec<Box<dyn Integrator>> = vec![
        Box::new(BackwardEuler::new(NewtonParams::default())),
        Box::new(Bdf2::default()),
        Box::new(BaraffWitkin::new(LinearParams::default())),
        Box::new(SymplecticEuler),
        Box::new(ForwardEuler),
    ];
    let dt_explicit = 0.5 * critical_time_step(&mut model, &state.x)?;
    for mut integrator in integrators {
        let dt = if integrator.name().contains("euler") && !integrator.name().contains("backward") {
            dt_explicit
        } else {
            1e-3
        };
        let mut reports: Vec<StepReport> = Vec::new();
        let summary: RunSummary =
            run(&mut model, &mut state, integrator.as_mut(), dt, 2, |step| {
                reports.push(*step.report);
                let e: Energies = step.energies().expect("finite");
                assert!(e.total.is_finite());
                ControlFlow::Continue(())
            })?;
        assert_eq!(
            (summary.steps, reports.len()),
            (2, 2),
            "{}",
            integrator.name()
        );
        model.reset_run();
    }
    let report: StaticReport = solve_static(&mut model, &mut state, &StaticParams::default())?;
    assert!(report.converged, "{report:?}");
    let _: SolverKind = SolverKind::default();
    let _: Components = Components::ALL;

    let check = Checkable::new(springs, mesh.positions())?;
    let r: CheckReport = check.check(
        &check.perturbed(mesh.positions(), 0.05, 1),
        &CheckOptions::default(),
    )?;
    assert!(r.passed(), "{r}");
    let _: Method = Method::Ad;
    let _: Projection = Projection::Clamp;
    let _: Option<&SparseHessian> = None;
    let _: Option<EvalError> = None;
    let _: Option<IntegrateError> = None;
    let _: Option<EnergyError> = None;
    let _: Option<MeshError> = None;
    let _: Option<WriteError> = None;
    let _: Matrix3<f64> = Matrix3::identity();
    let _: SVector<f64, 2> = SVector::zeros();

    let dir = std::env::temp_dir().join(format!("drape-newcomer-prelude-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let frame = dir.join("frame.vtu");
    VtuFrame::from_mesh(&mesh, &state.x[..mesh.num_vertices()])
        .format(VtuFormat::Ascii)
        .point_field(Field::vector("velocity", &state.v[..mesh.num_vertices()]))
        .write(&frame)?;
    let mut pvd = PvdIndex::new(dir.join("run.pvd"));
    pvd.push(0.0, "frame.vtu")?;
    write_obj(
        dir.join("final.obj"),
        &mesh,
        &state.x[..mesh.num_vertices()],
    )?;
    let back = read_obj(dir.join("final.obj"))?;
    assert_eq!(back.mesh.num_vertices(), mesh.num_vertices());
    std::fs::remove_dir_all(&dir)?;
    let _: Option<Cylinder> = None;
    let _ = (
        Sphere::new,
        Plane::XY,
        Diagonal::Crossed,
        FieldValues::Scalar,
    );
    let _ = (
        constant_masses,
        DsMembrane::new,
        NeoHookeanMembrane::new,
        BaraffWitkinMembrane::new,
    );
    let _ = (
        Gravity::new,
        SpringEnergy::new,
        MidedgeBending::new,
        HingeBending::new,
    );
    let _: Option<MidedgeFormulation> = None;
    Ok(())
}
