//! Every class of invalid mesh is rejected by `TriMesh::new` with its own error, naming the element.

use drape_mesh::{AREA_TOLERANCE, MeshError, TriMesh};
use nalgebra::{Vector2, Vector3};

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

/// Two triangles forming a unit square, consistently oriented: the valid mesh every case starts from.
fn square() -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
    (
        vec![v(0., 0., 0.), v(1., 0., 0.), v(1., 1., 0.), v(0., 1., 0.)],
        vec![[0, 1, 2], [0, 2, 3]],
    )
}

#[test]
fn the_valid_square_is_accepted() {
    let (p, t) = square();
    let m = TriMesh::new(p, t).unwrap();
    assert_eq!(
        (m.num_vertices(), m.num_triangles(), m.edges().len()),
        (4, 2, 5)
    );
}

#[test]
fn an_empty_mesh_is_rejected() {
    assert_eq!(
        TriMesh::new(vec![], vec![]).unwrap_err(),
        MeshError::Empty {
            vertices: 0,
            triangles: 0
        }
    );
    let (p, _) = square();
    assert_eq!(
        TriMesh::new(p, vec![]).unwrap_err(),
        MeshError::Empty {
            vertices: 4,
            triangles: 0
        }
    );
}

#[test]
fn non_finite_coordinates_name_the_vertex() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let (mut p, t) = square();
        p[2].y = bad;
        match TriMesh::new(p, t).unwrap_err() {
            MeshError::NonFiniteCoordinate { vertex: 2, value } => {
                assert!(value[1].is_nan() || value[1] == bad)
            }
            e => panic!("wrong error {e:?}"),
        }
    }
}

#[test]
fn material_coordinates_are_checked_for_count_and_finiteness() {
    let (p, t) = square();
    let uv = vec![
        Vector2::new(0., 0.),
        Vector2::new(1., 0.),
        Vector2::new(1., 1.),
    ];
    assert_eq!(
        TriMesh::with_uv(p.clone(), t.clone(), uv).unwrap_err(),
        MeshError::MaterialCoordinateCount { uv: 3, vertices: 4 }
    );
    let uv = vec![
        Vector2::new(0., 0.),
        Vector2::new(1., 0.),
        Vector2::new(1., 1.),
        Vector2::new(f64::NAN, 1.),
    ];
    assert!(matches!(
        TriMesh::with_uv(p, t, uv).unwrap_err(),
        MeshError::NonFiniteMaterialCoordinate { vertex: 3, .. }
    ));
}

#[test]
fn an_index_out_of_range_names_triangle_and_index() {
    let (p, mut t) = square();
    t[1] = [0, 2, 7];
    let e = TriMesh::new(p, t).unwrap_err();
    assert_eq!(
        e,
        MeshError::IndexOutOfRange {
            triangle: 1,
            index: 7,
            vertices: 4
        }
    );
    assert!(
        e.to_string().contains("triangle 1") && e.to_string().contains("vertex 7"),
        "{e}"
    );
}

#[test]
fn a_repeated_vertex_names_the_triangle() {
    for (tri, vertex) in [([0, 0, 2], 0), ([0, 2, 0], 0), ([1, 2, 2], 2)] {
        let (p, mut t) = square();
        t[0] = tri;
        t.push([0, 1, 2]);
        t.push([1, 2, 3]);
        let e = TriMesh::new(p, t).unwrap_err();
        assert_eq!(
            e,
            MeshError::RepeatedVertex {
                triangle: 0,
                vertices: tri,
                vertex
            }
        );
    }
}

#[test]
fn a_duplicate_triangle_is_its_own_error_in_either_orientation() {
    for dup in [[2, 0, 1], [0, 2, 1]] {
        let (p, mut t) = square();
        t.push(dup);
        assert_eq!(
            TriMesh::new(p, t).unwrap_err(),
            MeshError::DuplicateTriangle {
                first: 0,
                second: 2,
                vertices: [0, 1, 2]
            }
        );
    }
}

#[test]
fn a_degenerate_triangle_is_rejected_by_a_scale_free_tolerance() {
    // Collinear.
    let p = vec![v(0., 0., 0.), v(1., 0., 0.), v(2., 0., 0.)];
    assert!(matches!(
        TriMesh::new(p, vec![[0, 1, 2]]).unwrap_err(),
        MeshError::DegenerateTriangle {
            triangle: 0,
            space: "rest",
            ..
        }
    ));
    // Height 1e-11 of the longest edge: below the tolerance (area 5e-12 < 1e-10 x 1).
    let p = vec![v(0., 0., 0.), v(1., 0., 0.), v(0.5, 1e-11, 0.)];
    let e = TriMesh::new(p, vec![[0, 1, 2]]).unwrap_err();
    match e {
        MeshError::DegenerateTriangle {
            area, tolerance, ..
        } => {
            assert_eq!(tolerance, AREA_TOLERANCE);
            assert!((area - 5e-12).abs() < 1e-24);
        }
        e => panic!("wrong error {e:?}"),
    }
    // Height 1e-9: a needle, but above the tolerance, accepted; and the same shape at any scale alike.
    for scale in [1e-9, 1.0, 1e9] {
        let p = vec![
            v(0., 0., 0.),
            v(scale, 0., 0.),
            v(0.5 * scale, 1e-9 * scale, 0.),
        ];
        assert!(TriMesh::new(p, vec![[0, 1, 2]]).is_ok(), "scale {scale}");
        let p = vec![
            v(0., 0., 0.),
            v(scale, 0., 0.),
            v(0.5 * scale, 1e-11 * scale, 0.),
        ];
        assert!(TriMesh::new(p, vec![[0, 1, 2]]).is_err(), "scale {scale}");
    }
}

#[test]
fn a_degenerate_uv_triangle_is_accepted_by_the_mesh_and_flagged_by_the_uv_test() {
    // The energies that read UV refuse it (drape-energy's RestFrame::Uv); the mesh does not, so a
    // scene that does not use UV never refuses a mesh for its UVs.
    let (p, t) = square();
    let uv = vec![
        Vector2::new(0., 0.),
        Vector2::new(1., 0.),
        Vector2::new(2., 0.),
        Vector2::new(0., 1.),
    ];
    let mesh = TriMesh::with_uv(p, t, uv).unwrap();
    let (area, bound) = drape_mesh::uv_triangle_degeneracy(&mesh.triangle_uv(0).unwrap()).unwrap();
    assert_eq!(area, 0.0);
    assert!(bound > 0.0);
    assert!(drape_mesh::uv_triangle_degeneracy(&mesh.triangle_uv(1).unwrap()).is_none());
}

#[test]
fn the_uv_degeneracy_test_is_scale_free() {
    let tri = |s: f64, h: f64| {
        [
            Vector2::new(0.0, 0.0),
            Vector2::new(s, 0.0),
            Vector2::new(0.5 * s, h * s),
        ]
    };
    for s in [1e-6, 1.0, 1e6] {
        assert!(
            drape_mesh::uv_triangle_degeneracy(&tri(s, 1e-11)).is_some(),
            "scale {s}"
        );
        assert!(
            drape_mesh::uv_triangle_degeneracy(&tri(s, 1e-9)).is_none(),
            "scale {s}"
        );
    }
    let nan = [
        Vector2::new(f64::NAN, 0.0),
        Vector2::new(1.0, 0.0),
        Vector2::new(0.0, 1.0),
    ];
    assert!(drape_mesh::uv_triangle_degeneracy(&nan).is_some());
}

#[test]
fn per_corner_uv_is_validated_against_the_triangles() {
    let (p, t) = square();
    let coords = vec![
        Vector2::new(0., 0.),
        Vector2::new(1., 0.),
        Vector2::new(1., 1.),
        Vector2::new(0., 1.),
    ];
    assert_eq!(
        TriMesh::with_corner_uv(p.clone(), t.clone(), coords.clone(), vec![[0, 1, 2]]).unwrap_err(),
        MeshError::UvCornerCount {
            corners: 1,
            triangles: 2
        }
    );
    let e = TriMesh::with_corner_uv(
        p.clone(),
        t.clone(),
        coords.clone(),
        vec![[0, 1, 2], [0, 2, 7]],
    )
    .unwrap_err();
    assert_eq!(
        e,
        MeshError::UvIndexOutOfRange {
            triangle: 1,
            corner: 2,
            index: 7,
            coords: 4
        }
    );
    assert!(
        e.to_string()
            .contains("refers to UV 7, but only 4 UVs are given"),
        "{e}"
    );
    let mut bad = coords.clone();
    bad[3].y = f64::INFINITY;
    assert!(matches!(
        TriMesh::with_corner_uv(p.clone(), t.clone(), bad, vec![[0, 1, 2], [0, 2, 3]]).unwrap_err(),
        MeshError::NonFiniteUv {
            triangle: 1,
            corner: 2,
            index: 3,
            ..
        }
    ));
}

#[test]
fn a_seamless_per_corner_map_is_stored_per_vertex_and_a_seamed_one_per_corner() {
    let (p, t) = square();
    // the same values through different indices: no seam
    let coords = vec![
        Vector2::new(0., 0.),
        Vector2::new(1., 0.),
        Vector2::new(1., 1.),
        Vector2::new(0., 1.),
        Vector2::new(0., 0.),
    ];
    let m = TriMesh::with_corner_uv(
        p.clone(),
        t.clone(),
        coords.clone(),
        vec![[0, 1, 2], [4, 2, 3]],
    )
    .unwrap();
    assert!(m.has_uv() && !m.has_uv_seams());
    assert_eq!(m.uv().unwrap(), &coords[..4]);
    assert!(m.uv_map().unwrap().is_per_vertex());
    // a different value at vertex 0 in the second triangle: a seam
    let mut seamed = coords;
    seamed[4] = Vector2::new(-1.0, 0.0);
    let m = TriMesh::with_corner_uv(p, t, seamed, vec![[0, 1, 2], [4, 2, 3]]).unwrap();
    assert!(m.has_uv_seams() && m.uv().is_none());
    assert_eq!(m.triangle_uv(1).unwrap()[0], Vector2::new(-1.0, 0.0));
    assert_eq!(m.triangle_uv(0).unwrap()[0], Vector2::new(0.0, 0.0));
    assert_eq!(
        m.uv_map().unwrap().corners().unwrap(),
        &[[0, 1, 2], [4, 2, 3]]
    );
}

#[test]
fn an_edge_shared_by_three_triangles_is_non_manifold() {
    // A fin: three triangles on the edge 0-1.
    let p = vec![
        v(0., 0., 0.),
        v(1., 0., 0.),
        v(0.5, 1., 0.),
        v(0.5, -1., 0.),
        v(0.5, 0., 1.),
    ];
    let t = vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]];
    match TriMesh::new(p, t).unwrap_err() {
        MeshError::NonManifoldEdge { edge, triangles } => {
            assert_eq!(edge, [0, 1]);
            assert_eq!(triangles.len(), 3);
            assert!(triangles.contains(&0) && triangles.contains(&1) && triangles.contains(&2));
        }
        e => panic!("wrong error {e:?}"),
    }
}

#[test]
fn two_triangles_traversing_an_edge_alike_are_inconsistently_oriented() {
    let (p, mut t) = square();
    // The shared edge 0-2 runs 2 -> 0 in both: [2, 0, 1] has 2 -> 0, [0, 3, 2] has 2 -> 0 (closing side).
    t[0] = [2, 0, 1];
    t[1] = [0, 3, 2];
    let e = TriMesh::new(p, t).unwrap_err();
    assert_eq!(
        e,
        MeshError::InconsistentOrientation {
            edge: [2, 0],
            triangles: [0, 1]
        }
    );
    assert!(e.to_string().contains("reverse"), "{e}");
}

#[test]
fn unreferenced_vertices_are_reported_not_kept() {
    let (mut p, t) = square();
    p.push(v(5., 5., 5.));
    p.push(v(6., 5., 5.));
    assert_eq!(
        TriMesh::new(p, t).unwrap_err(),
        MeshError::UnreferencedVertices { first: 4, count: 2 }
    );
}
