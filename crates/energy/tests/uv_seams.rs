//! Membranes on a mesh with UV seams: each triangle's rest shape comes from its own corners' UVs.
//!
//! The fixture `validation/scenes/seamed_skirt.obj` was written by libigl 2.6.3 (`igl.writeOBJ`, per-corner
//! `f v/vt`) by `validation/scenes/make_seamed_obj.py`: a tube of radius R = 0.2 m and length L = 0.3 m,
//! made of a front and a back panel (8 x 6 cells each) stitched along two seams, each panel's UV its flat
//! pattern in metres (arc length, z), the back pattern laid GAP = 0.05 m beside the front one.

use std::f64::consts::PI;
use std::path::PathBuf;

use drape_energy::{
    BaraffWitkinMembrane, DsMembrane, ElementEnergy, EnergyError, NeoHookeanMembrane, PlaneStress,
    RestFrame, Scalar, StvkMembrane, triangle_rest,
};
use drape_mesh::TriMesh;
use drape_mesh::io::read_obj;
use nalgebra::{Matrix2, Rotation3, SVector, Vector2, Vector3};
use num_dual::{DualSVec64, gradient};

const R: f64 = 0.2;
const L: f64 = 0.3;
const AROUND: usize = 8;

fn skirt() -> TriMesh {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../validation/scenes/seamed_skirt.obj");
    read_obj(&path).unwrap_or_else(|e| panic!("{e}")).mesh
}

fn sheet() -> PlaneStress {
    PlaneStress::new("test", 1e6, 0.4, 1e-3).unwrap()
}

fn uv_area(uv: &[Vector2<f64>; 3]) -> f64 {
    let (a, b) = (uv[1] - uv[0], uv[2] - uv[0]);
    (a.x * b.y - a.y * b.x).abs() / 2.0
}

fn unpack<T: Scalar>(v: &SVector<T, 9>) -> [Vector3<T>; 3] {
    [0, 1, 2].map(|a| Vector3::new(v[3 * a], v[3 * a + 1], v[3 * a + 2]))
}

fn assert_rel(actual: f64, expected: f64, tol: f64, what: &str) {
    let scale = actual.abs().max(expected.abs());
    assert!(
        (actual - expected).abs() <= tol * scale,
        "{what}: {actual:e} vs {expected:e} (relative {:e} > {tol:e})",
        (actual - expected).abs() / scale
    );
}

#[test]
fn the_seamed_skirt_is_one_connected_mesh_whose_seam_vertices_carry_two_uvs() {
    let mesh = skirt();
    assert_eq!((mesh.num_vertices(), mesh.num_triangles()), (112, 192));
    assert!(mesh.has_uv_seams() && mesh.uv().is_none());
    // A closed tube: only the two end rings are boundary (2 x 16 edges); the seams are interior edges.
    assert_eq!(mesh.boundary().edges().len(), 32);
    // The distinct UVs each vertex has, over its triangles: two on the 14 seam vertices, one elsewhere.
    let mut uvs: Vec<Vec<[u64; 2]>> = vec![Vec::new(); mesh.num_vertices()];
    for (t, tri) in mesh.triangles().iter().enumerate() {
        for (&v, p) in tri.iter().zip(mesh.triangle_uv(t).unwrap()) {
            let key = [p.x.to_bits(), p.y.to_bits()];
            if !uvs[v as usize].contains(&key) {
                uvs[v as usize].push(key);
            }
        }
    }
    let seam: Vec<usize> = (0..mesh.num_vertices())
        .filter(|&v| uvs[v].len() == 2)
        .collect();
    assert_eq!(seam.len(), 14);
    assert!(uvs.iter().all(|u| (1..=2).contains(&u.len())));
    // They are the vertices on the stitched generators phi = 0 and phi = pi (columns 0 and AROUND).
    assert!(
        seam.iter().all(|v| (v % (2 * AROUND)) % AROUND == 0),
        "{seam:?}"
    );
}

#[test]
fn uv_rest_areas_and_edge_matrices_come_from_each_triangles_own_corners() {
    let mesh = skirt();
    let rest = triangle_rest(&mesh, RestFrame::Uv, "stvk").unwrap();
    let mut total = 0.0;
    for (t, r) in rest.iter().enumerate() {
        let uv = mesh.triangle_uv(t).unwrap();
        assert_rel(
            r.area,
            uv_area(&uv),
            1e-14,
            &format!("rest area of triangle {t}"),
        );
        let dm = Matrix2::from_columns(&[uv[1] - uv[0], uv[2] - uv[0]]);
        let defect = (r.dm_inv * dm - Matrix2::identity()).abs().max();
        assert!(defect < 1e-13, "triangle {t}: Dm^-1 Dm - I = {defect:e}");
        total += r.area;
    }
    // Two flat patterns of pi R x L each: the UV areas sum to the garment's pattern area.
    assert_rel(total, 2.0 * PI * R * L, 1e-12, "total UV rest area");
    // A per-vertex UV would have given some triangle at a seam the other panel's UV, spanning the gap.
    let widest = (0..mesh.num_triangles())
        .map(|t| {
            let uv = mesh.triangle_uv(t).unwrap();
            [uv[1] - uv[0], uv[2] - uv[1], uv[0] - uv[2]]
                .iter()
                .fold(0.0f64, |m, e| m.max(e.norm()))
        })
        .fold(0.0f64, f64::max);
    assert!(
        widest < 0.1,
        "a UV edge of {widest} m crosses between panels"
    );
}

/// Every membrane, on `mesh` in the UV frame (Baraff-Witkin always is).
fn each_uv_membrane(
    mesh: &TriMesh,
    mut f: impl FnMut(&dyn Fn(usize, &[Vector3<f64>; 3]) -> (f64, SVector<f64, 9>), &str),
) {
    fn run<E: ElementEnergy<3>>(
        term: &E,
        f: &mut impl FnMut(&dyn Fn(usize, &[Vector3<f64>; 3]) -> (f64, SVector<f64, 9>), &str),
    ) {
        let eval = |e: usize, x: &[Vector3<f64>; 3]| {
            let packed = SVector::<f64, 9>::from_iterator(x.iter().flat_map(|p| p.iter().copied()));
            gradient(
                |v: SVector<DualSVec64<9>, 9>| term.element_energy(e, &unpack(&v)),
                &packed,
            )
        };
        f(&eval, term.name());
    }
    run(
        &StvkMembrane::new(mesh, sheet(), RestFrame::Uv).unwrap(),
        &mut f,
    );
    run(
        &NeoHookeanMembrane::new(mesh, sheet(), RestFrame::Uv).unwrap(),
        &mut f,
    );
    run(
        &DsMembrane::new(mesh, sheet(), RestFrame::Uv).unwrap(),
        &mut f,
    );
    run(&BaraffWitkinMembrane::new(mesh, sheet()).unwrap(), &mut f);
}

#[test]
fn every_membrane_is_force_free_on_each_triangle_at_its_own_uv_rest_shape() {
    // Triangle t placed at its own corners' UVs (lifted to 3D, rotated and moved) is its rest state:
    // zero energy and zero force, on both sides of every seam.
    let mesh = skirt();
    let q = Rotation3::new(Vector3::new(0.3, -1.1, 0.7));
    let shift = Vector3::new(0.4, -2.0, 1.5);
    let (_, mu_h) = sheet().membrane_lame();
    each_uv_membrane(&mesh, |eval, name| {
        for t in 0..mesh.num_triangles() {
            let uv = mesh.triangle_uv(t).unwrap();
            let x = uv.map(|p| q * Vector3::new(p.x, p.y, 0.0) + shift);
            let (e, g) = eval(t, &x);
            let scale = mu_h * uv_area(&uv);
            assert!(
                e.abs() <= 1e-12 * scale,
                "{name}, triangle {t}: rest energy {e:e} (scale {scale:e})"
            );
            let edge = (uv[1] - uv[0]).norm();
            assert!(
                g.norm() <= 1e-10 * mu_h * edge,
                "{name}, triangle {t}: rest force {:e}",
                g.norm()
            );
            // and it is not force free when stretched: the check can fail
            let stretched = uv.map(|p| q * Vector3::new(1.01 * p.x, p.y, 0.0) + shift);
            assert!(
                eval(t, &stretched).0 > 1e-8 * scale,
                "{name}, triangle {t}: no energy when stretched"
            );
        }
    });
}

#[test]
fn the_stitched_tube_is_prestrained_by_its_chord_defect_in_the_uv_frame() {
    // The 3D triangles are flat chords of the tube, the UV arc length: F = diag(s, 1) with
    // s = chord / arc = sin(d/2) / (d/2), d = pi / AROUND, on every triangle of both panels.
    let mesh = skirt();
    let stvk = StvkMembrane::new(&mesh, sheet(), RestFrame::Uv).unwrap();
    let x = mesh.positions();
    let energy: f64 = (0..stvk.num_elements())
        .map(|e| stvk.element_energy(e, &stvk.element_vertices(e).map(|v| x[v as usize])))
        .sum();
    let d = PI / AROUND as f64;
    let s = (d / 2.0).sin() / (d / 2.0);
    let g = (s * s - 1.0) / 2.0;
    let (lambda_h, mu_h) = sheet().membrane_lame();
    // libigl wrote 17 significant digits: positions and UVs carry ~1e-17 relative round-off
    assert_rel(
        energy,
        (mu_h + lambda_h / 2.0) * g * g * 2.0 * PI * R * L,
        1e-9,
        "UV pre-strain energy",
    );
}

/// Two triangles; triangle 1's UV corners are collinear.
fn collapsed_uv() -> TriMesh {
    let p = vec![
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(1.0, 1.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
    ];
    let uv = vec![
        Vector2::new(0.0, 0.0),
        Vector2::new(1.0, 0.0),
        Vector2::new(1.0, 1.0),
        Vector2::new(0.0, 1.0),
        Vector2::new(2.0, 2.0),
    ];
    TriMesh::with_corner_uv(
        p,
        vec![[0, 1, 2], [0, 2, 3]],
        uv,
        vec![[0, 1, 2], [0, 2, 4]],
    )
    .unwrap()
}

#[test]
fn a_degenerate_uv_triangle_is_refused_by_the_uv_frame_naming_it_and_not_by_the_flattened_one() {
    let mesh = collapsed_uv();
    assert!(StvkMembrane::new(&mesh, sheet(), RestFrame::Flattened).is_ok());
    let errors = [
        StvkMembrane::new(&mesh, sheet(), RestFrame::Uv)
            .map(|_| ())
            .unwrap_err(),
        DsMembrane::new(&mesh, sheet(), RestFrame::Uv)
            .map(|_| ())
            .unwrap_err(),
        BaraffWitkinMembrane::new(&mesh, sheet())
            .map(|_| ())
            .unwrap_err(),
    ];
    for e in errors {
        match &e {
            EnergyError::InvalidRest { element, why, .. } => {
                assert_eq!(*element, 1, "{e}");
                assert!(why.contains("degenerate UV triangle"), "{e}");
                assert!(why.contains("rest = \"flattened\""), "{e}");
            }
            other => panic!("expected InvalidRest, got {other:?}"),
        }
    }
}
