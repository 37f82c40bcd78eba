//! A new user's second program: plain AD, reduced AD and one-ring finite differences agree on the
//! neo-Hookean membrane, through the facade only.

use std::sync::Arc;

use drape::prelude::*;

fn neo_hookean() -> Result<(TriMesh, Arc<NeoHookeanMembrane>), Box<dyn std::error::Error>> {
    let mesh = Grid::new([6, 5], [1.0, 0.8])
        .diagonal(Diagonal::Alternating)
        .build()?;
    let material = PlaneStress::new("rubber", 2e5, 0.4, 1e-3)?;
    let term = Arc::new(NeoHookeanMembrane::new(
        &mesh,
        material,
        RestFrame::Flattened,
    )?);
    Ok((mesh, term))
}

#[test]
fn neo_hookean_ad_matches_one_ring_fd_and_reduced_ad() -> Result<(), Box<dyn std::error::Error>> {
    let (mesh, term) = neo_hookean()?;
    let check = Checkable::new(Arc::clone(&term), mesh.positions())?.with_reduced::<6>();
    let x = check.perturbed(mesh.positions(), 0.05, 11);
    let report = check.check(&x, &CheckOptions::default())?;
    println!("{report}");
    assert!(report.passed(), "{report}");
    assert_eq!(report.agreements.len(), 1);
    Ok(())
}

#[test]
fn ad_and_one_ring_fd_gradients_agree_entry_by_entry() -> Result<(), Box<dyn std::error::Error>> {
    let (mesh, term) = neo_hookean()?;
    let x: Vec<Vector3<f64>> = mesh
        .positions()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let s = i as f64;
            Vector3::new(
                p.x * 1.1 + 0.01 * (s * 0.7).sin(),
                p.y * 0.95,
                0.02 * (s * 1.3).cos(),
            )
        })
        .collect();
    let n = mesh.num_vertices();
    let mut ad = Potential::new(n, vec![Box::new(Ad::new(Arc::clone(&term)))])?;
    let mut fd = Potential::new(n, vec![Box::new(OneRingFd::new(term, mesh.positions())?)])?;
    let (e_ad, g_ad) = ad.gradient(&x)?;
    let g_ad = g_ad.to_vec();
    let (e_fd, g_fd) = fd.gradient(&x)?;
    assert_eq!(e_ad, e_fd, "both evaluate the same kernel in f64");
    let scale = g_ad.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
    assert!(scale > 0.0);
    let worst = g_ad
        .iter()
        .zip(g_fd)
        .fold(0.0_f64, |m, (a, f)| m.max((a - f).abs()));
    assert!(worst <= 1e-6 * scale, "worst {worst:e} of {scale:e}");
    Ok(())
}
