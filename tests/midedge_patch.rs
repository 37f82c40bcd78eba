//! Midedge-director bending (`MidedgeBending`): the pure-bending patch test and the derivative checks.
//!
//! * **Patch test.** A flat grid rolled isometrically onto a cylinder of curvature `k`, the directors
//!   minimised with the positions held (Newton on the director DOFs only), must store the Kirchhoff plate's
//!   `D/2 k^2` per unit rest area over the interior faces (those with no vertex on the boundary), within
//!   1 %, on every grid pattern, for bending axes at 0, 45, 90 and 135 degrees to the grid, in the tan, sin
//!   and plain-angle variants. A wrong entry of `b` or a factor of 2 shows here as a ratio of 1.5, 2 or 4.
//! * **Derivatives.** Plain AD (27 variables), reduced AD (both reduced forms, R = 3 and 7, and the sparse
//!   map) and one-ring finite
//!   differences agree, gradient and Hessian, over positions *and* directors, on flat, curved, clamped
//!   and symmetric-edge meshes, through drape-forces' `Checkable`.
//! * **Symmetry plane.** The half of a mirror-symmetric sheet with its `x = 0` edges on the plane stores
//!   half the energy of the explicitly mirrored whole, directors at 0 and minimised.

use std::f64::consts::PI;
use std::sync::Arc;

use drape::energy::{ElementEnergy, MidedgeBending, MidedgeFormulation, PlaneStress};
use drape::forces::{
    Ad, CheckOptions, Checkable, CheckableTerm, Energy, OneRingFd, ReducedAd, SparseReducedAd,
};
use drape::mesh::{Cylinder, Diagonal, Grid, TriMesh};
use drape::nalgebra::Vector3;

const FORMULATIONS: [MidedgeFormulation; 3] = [
    MidedgeFormulation::Tan,
    MidedgeFormulation::Sin,
    MidedgeFormulation::Angle,
];

const PATTERNS: [(&str, Diagonal); 4] = [
    ("ij", Diagonal::IJ),
    ("ji", Diagonal::JI),
    ("alternating", Diagonal::Alternating),
    ("crossed", Diagonal::Crossed),
];

fn material() -> PlaneStress {
    PlaneStress::new("midedge-test", 1.0e6, 0.3, 1.0e-2).unwrap()
}

// ---------------------------------------------------------------------------------------------------
// The pure-bending patch test
// ---------------------------------------------------------------------------------------------------

/// The unit square centred at the origin, `n x n` cells.
fn square(n: usize, diagonal: Diagonal) -> TriMesh {
    Grid::new([n, n], [1.0, 1.0])
        .origin(Vector3::new(-0.5, -0.5, 0.0))
        .diagonal(diagonal)
        .build()
        .unwrap()
}

/// `p` rolled isometrically onto the cylinder of curvature `k` whose axis lies at `axis` radians to the
/// grid's x axis: arc length along the bending direction is kept, the axial coordinate is unchanged.
fn rolled(p: &Vector3<f64>, k: f64, axis: f64) -> Vector3<f64> {
    let a = Vector3::new(axis.cos(), axis.sin(), 0.0);
    let d = Vector3::new(-axis.sin(), axis.cos(), 0.0);
    let (w, u) = (p.dot(&a), p.dot(&d));
    a * w + d * ((k * u).sin() / k) + Vector3::z() * ((1.0 - (k * u).cos()) / k)
}

/// Minimises the energy over the directors with the positions in `nodes` held: Newton, with each linear
/// system solved by conjugate gradients on the assembled director Hessian (face blocks of 3 x 3).
/// Returns the number of Newton iterations.
fn minimise_directors(term: &Arc<MidedgeBending>, nodes: &mut [Vector3<f64>]) -> usize {
    minimise_directors_holding(term, nodes, &[])
}

/// [`minimise_directors`] with the directors of the mesh edges `held` kept at their values in `nodes`.
fn minimise_directors_holding(
    term: &Arc<MidedgeBending>,
    nodes: &mut [Vector3<f64>],
    held: &[u32],
) -> usize {
    let n = term.num_vertices();
    let m = term.num_nodes() - n;
    let mut free = vec![true; m];
    for &e in held {
        free[e as usize] = false;
    }
    let reduced = SparseReducedAd::<_, 9, 3>::new(Arc::clone(term));
    for iteration in 1..=30 {
        let mut g = vec![0.0; m];
        let mut blocks = Vec::with_capacity(term.num_elements());
        for f in 0..term.num_elements() {
            let v = term.element_vertices(f);
            let d = reduced.element(f, &v.map(|v| nodes[v as usize]));
            assert!(d.value.is_finite(), "face {f}: energy {}", d.value);
            let edges = [6, 7, 8].map(|a| v[a] as usize - n);
            for a in 0..3 {
                g[edges[a]] += d.gradient[6 + a].x;
            }
            let h = [0, 1, 2].map(|a| [0, 1, 2].map(|b| d.hessian[6 + a][6 + b][(0, 0)]));
            blocks.push((edges, h));
        }
        for (e, g) in g.iter_mut().enumerate() {
            if !free[e] {
                *g = 0.0;
            }
        }
        // The Hessian restricted to the free directors (zero rows and columns on the held ones).
        let apply = |x: &[f64], y: &mut [f64]| {
            y.iter_mut().for_each(|c| *c = 0.0);
            let z = |e: usize| if free[e] { x[e] } else { 0.0 };
            for (e, h) in &blocks {
                for a in 0..3 {
                    if free[e[a]] {
                        y[e[a]] += h[a][0] * z(e[0]) + h[a][1] * z(e[1]) + h[a][2] * z(e[2]);
                    }
                }
            }
        };
        let g_norm = g.iter().map(|c| c * c).sum::<f64>().sqrt();
        let step = conjugate_gradients(apply, &g, 1e-13);
        for (e, s) in step.iter().enumerate() {
            nodes[n + e].x -= s;
        }
        let s_norm = step.iter().fold(0.0f64, |a, s| a.max(s.abs()));
        if s_norm < 1e-12 || g_norm == 0.0 {
            return iteration;
        }
    }
    panic!("director Newton did not converge in 30 iterations");
}

/// Solves `A x = b` for a symmetric positive definite `A` given as a product, to `|r| <= tol |b|`.
fn conjugate_gradients(apply: impl Fn(&[f64], &mut [f64]), b: &[f64], tol: f64) -> Vec<f64> {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut x = vec![0.0; b.len()];
    let mut r = b.to_vec();
    let mut p = r.clone();
    let mut ap = vec![0.0; b.len()];
    let (mut rr, bb) = (dot(&r, &r), dot(b, b));
    for _ in 0..10 * b.len() {
        if rr <= tol * tol * bb {
            break;
        }
        apply(&p, &mut ap);
        let alpha = rr / dot(&p, &ap);
        assert!(alpha > 0.0, "the director Hessian is not positive definite");
        for i in 0..b.len() {
            x[i] += alpha * p[i];
            r[i] -= alpha * ap[i];
        }
        let rr_new = dot(&r, &r);
        for i in 0..b.len() {
            p[i] = r[i] + rr_new / rr * p[i];
        }
        rr = rr_new;
    }
    x
}

/// Which faces a density is measured over.
#[derive(Clone, Copy, Debug)]
enum Region {
    /// Faces with no vertex on the boundary (the brief's "interior faces").
    Interior,
    /// Faces whose centroid lies in the central half of the square (`|x|, |y| <= 1/4`): away from the
    /// boundary layer of the free directors.
    Central,
}

/// The energy per unit rest area over `region`, divided by `D/2 k^2`, with the directors minimised on an
/// `n x n` grid; and the Newton iterations it took.
fn patch_density(
    n: usize,
    diagonal: Diagonal,
    formulation: MidedgeFormulation,
    k: f64,
    axis: f64,
    region: Region,
) -> (f64, usize) {
    density(&square(n, diagonal), formulation, k, axis, region, true)
}

/// [`patch_density`] on any flat `mesh` of the centred unit square, the directors minimised or left at 0.
fn density(
    mesh: &TriMesh,
    formulation: MidedgeFormulation,
    k: f64,
    axis: f64,
    region: Region,
    minimise: bool,
) -> (f64, usize) {
    let term = Arc::new(MidedgeBending::new(mesh, material(), formulation).unwrap());
    let mut nodes = term.rest_nodes(mesh.positions());
    for p in nodes.iter_mut().take(mesh.num_vertices()) {
        *p = rolled(p, k, axis);
    }
    let iterations = if minimise {
        minimise_directors(&term, &mut nodes)
    } else {
        0
    };
    let boundary = mesh.boundary();
    let x = mesh.positions();
    let (mut energy, mut area) = (0.0, 0.0);
    for (f, tri) in mesh.triangles().iter().enumerate() {
        let centroid = tri.iter().map(|&v| x[v as usize]).sum::<Vector3<f64>>() / 3.0;
        let inside = match region {
            Region::Interior => tri.iter().all(|&v| !boundary.contains(v as usize)),
            Region::Central => centroid.x.abs() <= 0.25 && centroid.y.abs() <= 0.25,
        };
        if inside {
            let xf = term.element_vertices(f).map(|v| nodes[v as usize]);
            energy += term.element_energy::<f64>(f, &xf);
            area += mesh.triangle_area(f);
        }
    }
    let plate = material().bending_modulus() / 2.0 * k * k;
    (energy / area / plate, iterations)
}

/// Runs the patch test on every pattern, formulation and axis (0, 45, 90, 135 degrees), prints the table
/// and returns the cases off by more than `tolerance`.
fn patch_table(n: usize, region: Region, tolerance: f64) -> Vec<String> {
    let k = 1.0;
    let mut failures = Vec::new();
    println!(
        "energy density over {region:?} faces / (D/2 k^2), {n} x {n} cells, k = {k}, nu = {}, \
         directors minimised",
        material().poisson
    );
    println!("| pattern | formulation | axis 0 | 45 | 90 | 135 | Newton iterations |");
    println!("|---|---|---:|---:|---:|---:|---|");
    for (name, diagonal) in PATTERNS {
        for formulation in FORMULATIONS {
            let mut row = Vec::new();
            let mut its = Vec::new();
            for degrees in [0.0, 45.0, 90.0, 135.0] {
                let (ratio, iterations) =
                    patch_density(n, diagonal, formulation, k, degrees * PI / 180.0, region);
                // A NaN ratio fails too.
                if (ratio - 1.0).abs() > tolerance || ratio.is_nan() {
                    failures.push(format!(
                        "{name} {formulation:?} at {degrees} degrees: {ratio:.5}"
                    ));
                }
                row.push(format!("{ratio:.5}"));
                its.push(iterations.to_string());
            }
            println!(
                "| {name} | {} | {} | {} |",
                formulation.as_str(),
                row.join(" | "),
                its.join(", ")
            );
        }
    }
    failures
}

/// The brief's criterion: every face not touching the boundary, within 1 %. The free boundary directors
/// relax a layer a few cells wide (its deficit falls like `1/n`: 2.8 % on IJ at 16 cells, 1.3 % at 32,
/// 0.65 % at 64, with nu = 0.3), so this needs 64 cells.
#[test]
fn pure_bending_stores_the_plate_energy_over_the_interior_faces() {
    let failures = patch_table(64, Region::Interior, 0.01);
    assert!(
        failures.is_empty(),
        "off the plate by more than 1 %: {failures:#?}"
    );
}

/// Away from the boundary layer the density is the plate's to 0.2 % already at 16 cells (0.11 % worst, sin
/// on IJ at 135 degrees; the variants differ at order `(k h)^2`): a wrong entry of
/// `b` or a factor of 2 would give 1.5, 2 or 4.
#[test]
fn pure_bending_stores_the_plate_energy_away_from_the_boundary_layer() {
    let failures = patch_table(16, Region::Central, 2e-3);
    assert!(
        failures.is_empty(),
        "off the plate by more than 0.2 %: {failures:#?}"
    );
}

/// On a grid whose vertices are jittered in the plane (up to 20 % of a cell, seeded), the directors are
/// what makes the model consistent: minimised, the central density is the plate's within 1 %; left at 0,
/// it is not (so the patch test can fail, and the director DOFs do work).
#[test]
fn on_a_jittered_grid_the_directors_restore_the_plate_energy() {
    let n = 16;
    let grid = square(n, Diagonal::IJ);
    let boundary = grid.boundary();
    let mut rng = drape::forces::SplitMix64::new(41);
    let jittered: Vec<Vector3<f64>> = grid
        .positions()
        .iter()
        .enumerate()
        .map(|(v, p)| {
            if boundary.contains(v) {
                *p
            } else {
                p + Vector3::new(rng.symmetric(), rng.symmetric(), 0.0) * (0.2 / n as f64)
            }
        })
        .collect();
    let mesh = grid.with_positions(jittered).unwrap();
    for formulation in FORMULATIONS {
        for degrees in [0.0, 45.0] {
            let axis = degrees * PI / 180.0;
            let (free, _) = density(&mesh, formulation, 1.0, axis, Region::Central, true);
            let (fixed, _) = density(&mesh, formulation, 1.0, axis, Region::Central, false);
            println!(
                "jittered IJ, {formulation:?}, axis {degrees}: directors minimised {free:.5}, at 0 \
                 {fixed:.5}"
            );
            assert!(
                (free - 1.0).abs() <= 0.01,
                "{formulation:?} {degrees}: {free}"
            );
            assert!(
                (fixed - 1.0).abs() > 0.02,
                "{formulation:?} {degrees}: {fixed}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// Derivatives: plain AD vs reduced AD vs one-ring FD, positions and directors
// ---------------------------------------------------------------------------------------------------

/// The check of `term` at `nodes`, printed; asserts it passed and that reduced AD matches plain AD.
fn check(label: &str, term: MidedgeBending, reference: &[Vector3<f64>], nodes: &[Vector3<f64>]) {
    let term = Arc::new(term);
    let checkable = Checkable::new(Arc::clone(&term), reference)
        .unwrap()
        .with_reduced::<3>()
        .with_reduced::<7>()
        .with_energy(Box::new(SparseReducedAd::<_, 9, 3>::new(Arc::clone(&term))));
    let report = checkable.check(nodes, &CheckOptions::default()).unwrap();
    println!("{label}\n{report}");
    assert!(report.passed(), "{label}\n{report}");
    assert_eq!(
        report.agreements.len(),
        3,
        "reduced AD in II (R = 3) and in (alpha, 2A, |e|) (R = 7), and sparse reduced AD"
    );
    for a in &report.agreements {
        assert!(a.worst() <= 1e-12, "{label}\n{report}");
    }
    // Directors are among the checked nodes.
    assert!(report.vertices_checked > term.num_vertices().min(200) / 2);
}

/// Rest nodes with every vertex moved by up to `amplitude` (m) and every director set to up to
/// `amplitude` (rad), seeded; the `.y`, `.z` of the director nodes are set too (they must not matter).
fn perturbed(
    term: &MidedgeBending,
    rest: &[Vector3<f64>],
    amplitude: f64,
    seed: u64,
) -> Vec<Vector3<f64>> {
    let mut rng = drape::forces::SplitMix64::new(seed);
    let mut nodes = term.rest_nodes(rest);
    for p in nodes.iter_mut() {
        *p += Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()) * amplitude;
    }
    nodes
}

#[test]
fn ad_reduced_ad_and_finite_differences_agree_on_a_bent_grid() {
    for (name, diagonal) in [("ij", Diagonal::IJ), ("crossed", Diagonal::Crossed)] {
        for formulation in FORMULATIONS {
            let mesh = Grid::new([4, 3], [1.0, 0.75])
                .diagonal(diagonal)
                .build()
                .unwrap();
            let term = MidedgeBending::new(&mesh, material(), formulation).unwrap();
            let reference = term.rest_nodes(mesh.positions());
            let mut nodes = perturbed(&term, mesh.positions(), 0.03, 17);
            for p in nodes.iter_mut().take(mesh.num_vertices()) {
                *p = rolled(p, 1.5, 0.3);
            }
            check(
                &format!("{name} {formulation:?}, rolled and jittered"),
                term,
                &reference,
                &nodes,
            );
        }
    }
}

#[test]
fn ad_reduced_ad_and_finite_differences_agree_on_a_curved_rest_mesh_with_clamped_edges() {
    let mesh = Cylinder::panel(0.6, 1.0, 2.0, 5, 3).build().unwrap();
    let clamped: Vec<u32> = (0..mesh.edges().len() as u32)
        .filter(|&e| !mesh.edges().is_interior(e as usize))
        .step_by(2)
        .collect();
    for formulation in FORMULATIONS {
        let term =
            MidedgeBending::with_clamped_edges(&mesh, material(), formulation, &clamped).unwrap();
        let reference = term.rest_nodes(mesh.positions());
        let nodes = perturbed(&term, mesh.positions(), 0.04, 23);
        check(
            &format!("cylinder panel {formulation:?}, clamped"),
            term,
            &reference,
            &nodes,
        );
    }
}

/// The boundary edges of `mesh` whose two vertices satisfy `on`.
fn edges_where(mesh: &TriMesh, on: impl Fn(&Vector3<f64>) -> bool) -> Vec<u32> {
    (0..mesh.edges().len() as u32)
        .filter(|&e| {
            let [a, b] = mesh.edges().vertices()[e as usize];
            !mesh.edges().is_interior(e as usize)
                && on(&mesh.positions()[a as usize])
                && on(&mesh.positions()[b as usize])
        })
        .collect()
}

#[test]
fn ad_reduced_ad_and_finite_differences_agree_with_symmetric_edges() {
    // A flat grid on [0, 1] x [0, 0.75]: x = 0 on the plane x = 0, y = 0 on a plane through it tilted
    // out of perpendicular, x = 1 on a tilted plane too (rest angles nonzero); rolled and jittered.
    let mesh = Grid::new([4, 3], [1.0, 0.75])
        .diagonal(Diagonal::Crossed)
        .build()
        .unwrap();
    let mut symmetric: Vec<(u32, Vector3<f64>)> = Vec::new();
    for (on, normal) in [
        (0.0, Vector3::new(1.0, 0.0, 0.0)),
        (1.0, Vector3::new(-1.0, 0.0, 0.2)),
    ] {
        let edges = edges_where(&mesh, |p| p.x == on);
        symmetric.extend(edges.iter().map(|&e| (e, normal)));
    }
    let bottom = edges_where(&mesh, |p| p.y == 0.0);
    symmetric.extend(bottom.iter().map(|&e| (e, Vector3::new(0.0, 1.0, 0.4))));
    assert_eq!(symmetric.len(), 3 + 3 + 4);
    for formulation in FORMULATIONS {
        let term =
            MidedgeBending::with_boundary_edges(&mesh, material(), formulation, &[], &symmetric)
                .unwrap();
        assert!(!term.is_internal());
        assert_eq!(term.symmetric_edges().len(), 10);
        let reference = term.rest_nodes(mesh.positions());
        let mut nodes = perturbed(&term, mesh.positions(), 0.03, 29);
        for p in nodes.iter_mut().take(mesh.num_vertices()) {
            *p = rolled(p, 1.5, 0.3);
        }
        check(
            &format!("flat grid {formulation:?}, symmetric edges, rolled and jittered"),
            term,
            &reference,
            &nodes,
        );
    }
    // A curved rest mesh (the grid rolled about the x axis): x = 0 in the plane x = 0, y = 0 on a plane
    // through the x axis tilted from the true symmetry plane y = 0, x = 1 clamped; jittered.
    let flat = Grid::new([4, 3], [1.0, 0.75]).build().unwrap();
    let left = edges_where(&flat, |p| p.x == 0.0);
    let bottom = edges_where(&flat, |p| p.y == 0.0);
    let right = edges_where(&flat, |p| p.x == 1.0);
    let curved = TriMesh::new(
        flat.positions()
            .iter()
            .map(|p| rolled(p, 1.2, 0.0))
            .collect(),
        flat.triangles().to_vec(),
    )
    .unwrap();
    let symmetric: Vec<(u32, Vector3<f64>)> = left
        .iter()
        .map(|&e| (e, Vector3::x()))
        .chain(bottom.iter().map(|&e| (e, Vector3::new(0.0, 1.0, 0.5))))
        .collect();
    for formulation in FORMULATIONS {
        let term = MidedgeBending::with_boundary_edges(
            &curved,
            material(),
            formulation,
            &right,
            &symmetric,
        )
        .unwrap();
        let reference = term.rest_nodes(curved.positions());
        let nodes = perturbed(&term, curved.positions(), 0.04, 31);
        check(
            &format!("rolled rest grid {formulation:?}, symmetric and clamped edges, jittered"),
            term,
            &reference,
            &nodes,
        );
    }
}

/// The half `x >= 0` of a mirror-symmetric sheet, its `x = 0` edges on the symmetry plane, and the whole
/// sheet built explicitly (the half plus its mirror image, triangles reversed to keep the orientation),
/// under a mirror-symmetric deformation (`z = f(x^2, y)`, `x -> x g(x^2, y)`, plus a jitter mirrored onto
/// the other half). Every face of the whole is a face of the half or its mirror image with the same
/// angles once the directors are mirror symmetric, so `E(half) = E(whole) / 2`:
///
/// * with every director at 0, to round-off (a symmetry edge treated as free, or its angle's sign flipped,
///   shows here);
/// * with the directors minimised (the half's symmetry-edge directors held at 0, the whole's all free),
///   to the Newton tolerance, and the whole's directors on the symmetry edges come out 0.
#[test]
fn a_mirror_symmetric_half_stores_half_the_energy_of_the_whole() {
    for (name, diagonal) in PATTERNS {
        let half = Grid::new([4, 3], [1.0, 0.75])
            .diagonal(diagonal)
            .build()
            .unwrap();
        let n = half.num_vertices();
        let on_plane: Vec<bool> = half.positions().iter().map(|p| p.x == 0.0).collect();
        let mut image = vec![0u32; n];
        let mut count = n as u32;
        for v in 0..n {
            image[v] = if on_plane[v] {
                v as u32
            } else {
                count += 1;
                count - 1
            };
        }
        let mirror = |p: &Vector3<f64>| Vector3::new(-p.x, p.y, p.z);
        let whole_of = |x: &[Vector3<f64>]| -> Vec<Vector3<f64>> {
            let mut out = x.to_vec();
            out.extend((0..n).filter(|&v| !on_plane[v]).map(|v| mirror(&x[v])));
            out
        };
        let mut triangles = half.triangles().to_vec();
        triangles.extend(half.triangles().iter().map(|t| {
            [
                image[t[0] as usize],
                image[t[2] as usize],
                image[t[1] as usize],
            ]
        }));
        let whole = TriMesh::new(whole_of(half.positions()), triangles).unwrap();
        let plane_edges = edges_where(&half, |p| p.x == 0.0);
        assert_eq!(plane_edges.len(), 3);
        let symmetric: Vec<(u32, Vector3<f64>)> =
            plane_edges.iter().map(|&e| (e, Vector3::x())).collect();
        // The deformation, on the half.
        let mut rng = drape::forces::SplitMix64::new(41);
        let deformed: Vec<Vector3<f64>> = half
            .positions()
            .iter()
            .enumerate()
            .map(|(v, p)| {
                let (x, y) = (p.x, p.y);
                let jitter = Vector3::new(
                    if on_plane[v] { 0.0 } else { rng.symmetric() },
                    rng.symmetric(),
                    rng.symmetric(),
                ) * 0.02;
                Vector3::new(
                    x * (1.0 + 0.1 * y + 0.05 * x * x),
                    y + 0.05 * x * x,
                    0.4 * x * x + 0.3 * x * x * y - 0.2 * y * y + 0.1 * y * y * y,
                ) + jitter
            })
            .collect();
        let whole_deformed = whole_of(&deformed);
        for formulation in FORMULATIONS {
            let sym = Arc::new(
                MidedgeBending::with_boundary_edges(
                    &half,
                    material(),
                    formulation,
                    &[],
                    &symmetric,
                )
                .unwrap(),
            );
            let free = MidedgeBending::new(&half, material(), formulation).unwrap();
            let full = Arc::new(MidedgeBending::new(&whole, material(), formulation).unwrap());
            let total = |term: &MidedgeBending, nodes: &[Vector3<f64>]| -> f64 {
                (0..term.num_elements())
                    .map(|f| {
                        let x = term.element_vertices(f).map(|v| nodes[v as usize]);
                        term.element_energy::<f64>(f, &x)
                    })
                    .sum()
            };
            let mut half_nodes = sym.rest_nodes(&deformed);
            let mut whole_nodes = full.rest_nodes(&whole_deformed);
            let (e_half, e_whole) = (total(&sym, &half_nodes), total(&full, &whole_nodes));
            let e_free = total(&free, &half_nodes);
            let zero_error = (e_half - e_whole / 2.0).abs() / e_half;
            // The whole mesh's edges on the plane.
            let whole_plane: Vec<u32> = (0..whole.edges().len() as u32)
                .filter(|&e| {
                    let [a, b] = whole.edges().vertices()[e as usize];
                    whole.positions()[a as usize].x == 0.0 && whole.positions()[b as usize].x == 0.0
                })
                .collect();
            assert_eq!(whole_plane.len(), 3);
            minimise_directors_holding(&sym, &mut half_nodes, &plane_edges);
            minimise_directors(&full, &mut whole_nodes);
            let (m_half, m_whole) = (total(&sym, &half_nodes), total(&full, &whole_nodes));
            let min_error = (m_half - m_whole / 2.0).abs() / m_half;
            let plane_director = whole_plane
                .iter()
                .map(|&e| whole_nodes[full.director_node(e as usize) as usize].x.abs())
                .fold(0.0f64, f64::max);
            println!(
                "{name} {formulation:?}: directors 0: E(half) = {e_half:.6e} J, E(whole)/2 = {:.6e} J, \
                 rel. diff {zero_error:.1e} (free x = 0 edge: {e_free:.6e} J); directors minimised: \
                 {m_half:.6e} vs {:.6e} J, rel. diff {min_error:.1e}, whole's plane directors <= \
                 {plane_director:.1e} rad",
                e_whole / 2.0,
                m_whole / 2.0
            );
            assert!(
                zero_error <= 1e-13,
                "{name} {formulation:?}: {zero_error:e}"
            );
            assert!(
                (e_free - e_half).abs() > 1e-2 * e_half,
                "{name} {formulation:?}: the test must see the symmetry edge"
            );
            assert!(min_error <= 1e-10, "{name} {formulation:?}: {min_error:e}");
            assert!(plane_director <= 1e-10, "{name} {formulation:?}");
            assert!(m_half < e_half);
        }
    }
}

/// The director nodes' `.y` and `.z` are never read, and a boundary edge's far-vertex slot (the face's
/// own vertex repeated) gets nothing: their derivatives are exactly zero, by AD and reduced AD alike.
#[test]
fn unused_slots_have_exactly_zero_derivatives() {
    let mesh = Grid::new([3, 2], [1.0, 0.7]).build().unwrap();
    let term = Arc::new(MidedgeBending::new(&mesh, material(), MidedgeFormulation::Tan).unwrap());
    let nodes = perturbed(&term, mesh.positions(), 0.05, 3);
    let ad = Ad::new(Arc::clone(&term));
    let reduced = ReducedAd::<_, 9, 3>::new(Arc::clone(&term));
    let sparse = SparseReducedAd::<_, 9, 3>::new(Arc::clone(&term));
    for f in 0..term.num_elements() {
        let v = term.element_vertices(f);
        let x = v.map(|v| nodes[v as usize]);
        for d in [
            ad.element(f, &x),
            reduced.element(f, &x),
            sparse.element(f, &x),
        ] {
            for a in 6..9 {
                assert_eq!((d.gradient[a].y, d.gradient[a].z), (0.0, 0.0));
                for b in 0..9 {
                    for c in 1..3 {
                        assert_eq!(d.hessian[a][b].row(c).norm(), 0.0);
                        assert_eq!(d.hessian[b][a].column(c).norm(), 0.0);
                    }
                }
            }
            for i in 0..3 {
                if v[3 + i] == v[i] {
                    assert_eq!(d.gradient[3 + i].norm(), 0.0, "face {f} boundary slot {i}");
                    assert!((0..9).all(|b| d.hessian[3 + i][b].norm() == 0.0));
                }
            }
        }
    }
    // And the one-ring FD adapter runs on the node vector (director nodes included).
    let fd = OneRingFd::new(Arc::clone(&term), &term.rest_nodes(mesh.positions())).unwrap();
    let mut g = vec![0.0; 3 * nodes.len()];
    fd.add_gradient(&nodes, &mut g).unwrap();
    let mut g_ad = vec![0.0; 3 * nodes.len()];
    ad.add_gradient(&nodes, &mut g_ad).unwrap();
    let err = g
        .iter()
        .zip(&g_ad)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt()
        / g_ad.iter().map(|b| b * b).sum::<f64>().sqrt();
    println!("one-ring FD gradient vs AD over all nodes: {err:.2e}");
    assert!(err < 1e-6, "{err}");
}
