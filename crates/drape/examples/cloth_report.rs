//! The main job until the `drape` CLI lands: build a hanging cloth, evaluate its energies, forces and
//! sparse Hessian by every differentiation method, check the methods against each other, write the state
//! as VTU, and print a short report.
//!
//! `cargo run --release --example cloth_report [-- OUT_DIR]` (default `target/cloth_report`). Exits
//! non-zero when the methods disagree beyond tolerance.

use std::error::Error;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use drape::mesh::io::{Field, VtuFrame};
use drape::prelude::*;

/// Cells per side, size (m), density (kg/m^2), Young's modulus (Pa), Poisson ratio, thickness (m).
const CELLS: usize = 48;
const SIZE: f64 = 1.0;
const DENSITY: f64 = 0.2;
const YOUNG: f64 = 2.0e5;
const POISSON: f64 = 0.3;
const THICKNESS: f64 = 5.0e-4;

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!(
                "cloth_report: the differentiation methods disagree beyond tolerance (see above)"
            );
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("cloth_report: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<bool, Box<dyn Error>> {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target/cloth_report"));

    // A square cloth hanging in the XY plane, gravity along -y.
    let mesh = Grid::new([CELLS, CELLS], [SIZE, SIZE])
        .plane(Plane::XY)
        .build()?;
    let cloth = PlaneStress::new("stvk", YOUNG, POISSON, THICKNESS)?;
    let masses = lumped_masses(&mesh, DENSITY)?;
    let total_mass: f64 = masses.iter().sum();
    let membrane = Arc::new(StvkMembrane::new(&mesh, cloth, RestFrame::Flattened)?);
    let bending = Arc::new(HingeBending::new(&mesh, cloth)?);
    let gravity = Arc::new(Gravity::new(masses, Vector3::new(0.0, -9.81, 0.0))?);

    println!("drape cloth report");
    println!(
        "  mesh: {} x {} cells, {} vertices, {} triangles, {} edges, {} hinges, {} boundary vertices, {} DOFs",
        CELLS,
        CELLS,
        mesh.num_vertices(),
        mesh.num_triangles(),
        mesh.edges().len(),
        mesh.hinges().len(),
        mesh.boundary().vertices().len(),
        3 * mesh.num_vertices()
    );
    println!(
        "  material: E = {YOUNG:e} Pa, nu = {POISSON}, h = {THICKNESS:e} m; D = {:.3e} N m, hinge k = D/6 = {:.3e} N m",
        cloth.bending_modulus(),
        bending.stiffness()
    );
    println!("  mass: {total_mass:.4} kg (lumped, {DENSITY} kg/m^2)");

    // A deformed state: a sag plus a ripple, so that every term is away from rest.
    let x: Vec<Vector3<f64>> = mesh
        .positions()
        .iter()
        .map(|p| {
            let (u, v) = (p.x / SIZE, p.y / SIZE);
            p + Vector3::new(
                0.01 * (3.0 * v).sin(),
                -0.02 * u * (1.0 - u),
                0.05 * (std::f64::consts::PI * u).sin() * (2.0 * std::f64::consts::PI * v).sin(),
            )
        })
        .collect();

    // The same model, differentiated three ways.
    let models: Vec<(&str, Vec<Box<dyn Energy>>)> = vec![
        (
            "reduced AD (F for the membrane, theta for the hinge)",
            vec![
                Box::new(ReducedAd::<_, 3, 6>::new(Arc::clone(&membrane))),
                Box::new(ReducedAd::<_, 4, 1>::new(Arc::clone(&bending))),
                Box::new(Hand::new(Arc::clone(&gravity))),
            ],
        ),
        (
            "plain AD (9 and 12 variables)",
            vec![
                Box::new(Ad::new(Arc::clone(&membrane))),
                Box::new(Ad::new(Arc::clone(&bending))),
                Box::new(Ad::new(Arc::clone(&gravity))),
            ],
        ),
        (
            "one-ring finite differences",
            vec![
                Box::new(OneRingFd::new(Arc::clone(&membrane), mesh.positions())?),
                Box::new(OneRingFd::new(Arc::clone(&bending), mesh.positions())?),
                Box::new(OneRingFd::new(Arc::clone(&gravity), mesh.positions())?),
            ],
        ),
    ];
    let mut results = Vec::new();
    println!(
        "\n  {:<54} {:>12} {:>12} {:>10} {:>10}",
        "method", "energy (J)", "|grad| (N)", "grad (ms)", "hess (ms)"
    );
    for (name, terms) in models {
        let mut potential = Potential::new(mesh.num_vertices(), terms)?;
        let start = Instant::now();
        let (_, g) = potential.gradient(&x)?;
        let g = g.to_vec();
        let t_grad = start.elapsed().as_secs_f64() * 1e3;
        let start = Instant::now();
        let eval = potential.gradient_hessian(&x, Projection::None)?;
        let t_hess = start.elapsed().as_secs_f64() * 1e3;
        let (energy, hessian) = (eval.energy, eval.hessian.values().to_vec());
        let nnz = eval.hessian.pattern().nnz();
        let gnorm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        println!("  {name:<54} {energy:>12.6e} {gnorm:>12.6e} {t_grad:>10.2} {t_hess:>10.2}");
        let terms: Vec<String> = potential
            .term_values(&x)?
            .iter()
            .map(|t| format!("{} {:.6e} J", t.name, t.energy))
            .collect();
        results.push((name, energy, g, hessian, nnz, terms));
    }
    println!("  per term: {}", results[0].5.join(", "));
    println!(
        "  Hessian: {} stored nonzeros (upper triangle, pattern built once)",
        results[0].4
    );

    let rel = |a: &[f64], b: &[f64]| {
        let d: f64 = a
            .iter()
            .zip(b)
            .map(|(p, q)| (p - q) * (p - q))
            .sum::<f64>()
            .sqrt();
        d / b.iter().map(|q| q * q).sum::<f64>().sqrt()
    };
    let (_, _, g_ref, h_ref, _, _) = &results[0];
    let mut agree = true;
    println!("\n  against reduced AD:            gradient     Hessian");
    for (name, _, g, h, _, _) in &results[1..] {
        let (eg, eh) = (rel(g, g_ref), rel(h, h_ref));
        // Plain AD is the same function with other round-off; FD carries its truncation error.
        let tol = if name.starts_with("plain") {
            1e-10
        } else {
            1e-5
        };
        agree &= eg <= tol && eh <= tol;
        println!(
            "  {:<30} {eg:>10.2e}  {eh:>10.2e}   (tolerance {tol:.0e})",
            name
        );
    }

    // The derivative check of every term over a step sweep.
    println!("\n  derivative checks (AD vs one-ring FD vs reduced AD vs hand-derived):");
    let checks: Vec<Box<dyn CheckableTerm>> = vec![
        Box::new(Checkable::new(Arc::clone(&membrane), mesh.positions())?.with_reduced::<6>()),
        Box::new(
            Checkable::new(Arc::clone(&bending), mesh.positions())?
                .with_reduced::<1>()
                .with_hand(),
        ),
        Box::new(Checkable::new(Arc::clone(&gravity), mesh.positions())?.with_hand()),
    ];
    for check in &checks {
        let report = check.check(&x, &CheckOptions::default())?;
        agree &= report.passed();
        for line in report.to_string().lines() {
            println!("    {line}");
        }
    }

    // The state, with its displacement and force fields, as VTU (written atomically).
    std::fs::create_dir_all(&out)?;
    let displacement: Vec<Vector3<f64>> =
        x.iter().zip(mesh.positions()).map(|(a, b)| a - b).collect();
    let force: Vec<Vector3<f64>> = g_ref
        .chunks(3)
        .map(|g| -Vector3::new(g[0], g[1], g[2]))
        .collect();
    let areas: Vec<f64> = (0..mesh.num_triangles())
        .map(|t| mesh.triangle_area(t))
        .collect();
    let path = out.join("cloth.vtu");
    VtuFrame::from_mesh(&mesh, &x)
        .point_field(Field::vector("displacement", &displacement))
        .point_field(Field::vector("force", &force))
        .cell_field(Field::scalar("rest_area", &areas))
        .write(&path)?;
    println!("\n  wrote {}", path.display());
    println!(
        "  {}",
        if agree {
            "all methods agree"
        } else {
            "METHODS DISAGREE"
        }
    );
    Ok(agree)
}
