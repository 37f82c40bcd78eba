//! The generators against their documentation: counts, numbering, orientation, material coordinates.

use std::f64::consts::{PI, TAU};

use drape_mesh::{Cylinder, Diagonal, GeneratorError, Grid, Plane, Sphere, TriMesh};
use nalgebra::{Vector2, Vector3};

/// `|a - b| <= rtol * scale`, with a message naming what was compared.
fn assert_close(what: &str, a: f64, b: f64, rtol: f64, scale: f64) {
    assert!(
        (a - b).abs() <= rtol * scale,
        "{what}: {a:e} vs {b:e} (difference {:e}, allowed {:e})",
        (a - b).abs(),
        rtol * scale
    );
}

fn normal(mesh: &TriMesh, t: usize) -> Vector3<f64> {
    let [a, b, c] = mesh.triangle_positions(t);
    (b - a).cross(&(c - a))
}

fn centroid(mesh: &TriMesh, t: usize) -> Vector3<f64> {
    let [a, b, c] = mesh.triangle_positions(t);
    (a + b + c) / 3.0
}

fn euler_characteristic(mesh: &TriMesh) -> i64 {
    mesh.num_vertices() as i64 - mesh.edges().len() as i64 + mesh.num_triangles() as i64
}

/// The least-squares slope of `log(err)` against `log(h)`.
fn log_log_slope(h: &[f64], err: &[f64]) -> f64 {
    let x: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = err.iter().map(|v| v.ln()).collect();
    let (mx, my) = (
        x.iter().sum::<f64>() / x.len() as f64,
        y.iter().sum::<f64>() / y.len() as f64,
    );
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

// ---------------------------------------------------------------------------------------------------
// Grid: numbering exactly as documented in generators/grid.rs.

/// The triangles of cell `(i, j)` as the documentation of [`Diagonal`] states them.
fn documented_cell(grid: &Grid, i: usize, j: usize) -> Vec<[u32; 3]> {
    let [nx, ny] = grid.cells;
    let v = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let ij = vec![
        [v(i, j), v(i + 1, j), v(i + 1, j + 1)],
        [v(i, j), v(i + 1, j + 1), v(i, j + 1)],
    ];
    let ji = vec![
        [v(i, j), v(i + 1, j), v(i, j + 1)],
        [v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)],
    ];
    match grid.diagonal {
        Diagonal::IJ => ij,
        Diagonal::JI => ji,
        Diagonal::Alternating if (i + j) % 2 == 0 => ij,
        Diagonal::Alternating => ji,
        Diagonal::Crossed => {
            let m = ((nx + 1) * (ny + 1) + j * nx + i) as u32;
            vec![
                [v(i, j), v(i + 1, j), m],
                [v(i + 1, j), v(i + 1, j + 1), m],
                [v(i + 1, j + 1), v(i, j + 1), m],
                [v(i, j + 1), v(i, j), m],
            ]
        }
    }
}

#[test]
fn grid_numbering_matches_documentation_for_all_four_patterns() {
    let (nx, ny, lx, ly) = (3, 2, 1.5, 0.7);
    let origin = Vector3::new(0.25, -1.0, 2.0);
    for diagonal in [
        Diagonal::IJ,
        Diagonal::JI,
        Diagonal::Alternating,
        Diagonal::Crossed,
    ] {
        for plane in [Plane::XY, Plane::XZ, Plane::YZ] {
            let grid = Grid::new([nx, ny], [lx, ly])
                .diagonal(diagonal)
                .plane(plane)
                .origin(origin);
            let mesh = grid.build().unwrap();
            let per_cell = if diagonal == Diagonal::Crossed { 4 } else { 2 };
            let centres = if diagonal == Diagonal::Crossed {
                nx * ny
            } else {
                0
            };
            assert_eq!(mesh.num_vertices(), (nx + 1) * (ny + 1) + centres);
            assert_eq!(mesh.num_triangles(), per_cell * nx * ny);
            let mut expected = Vec::new();
            for j in 0..ny {
                for i in 0..nx {
                    expected.extend(documented_cell(&grid, i, j));
                }
            }
            assert_eq!(mesh.triangles(), &expected[..], "{diagonal:?} {plane:?}");

            let (e1, e2) = plane.axes();
            let uv = mesh.uv().expect("grids carry UV");
            let expect_vertex = |id: usize, u: f64, w: f64| {
                assert_close("grid u", uv[id].x, u, 1e-15, lx);
                assert_close("grid v", uv[id].y, w, 1e-15, ly);
                let x = origin + e1 * u + e2 * w;
                assert!(
                    (mesh.positions()[id] - x).norm() <= 1e-15 * 3.0,
                    "{diagonal:?} {plane:?}: vertex {id} at {:?}, expected {:?}",
                    mesh.positions()[id],
                    x
                );
            };
            for j in 0..=ny {
                for i in 0..=nx {
                    let (u, w) = (lx * i as f64 / nx as f64, ly * j as f64 / ny as f64);
                    expect_vertex(grid.vertex(i, j) as usize, u, w);
                    assert_eq!(grid.vertex(i, j) as usize, j * (nx + 1) + i);
                }
            }
            if diagonal == Diagonal::Crossed {
                for j in 0..ny {
                    for i in 0..nx {
                        let (u, w) = (
                            lx * (i as f64 + 0.5) / nx as f64,
                            ly * (j as f64 + 0.5) / ny as f64,
                        );
                        expect_vertex((nx + 1) * (ny + 1) + j * nx + i, u, w);
                    }
                }
            }
            // Counter-clockwise seen from e1 x e2, as Plane documents (XZ: -y).
            let n = e1.cross(&e2);
            let expected_normal = match plane {
                Plane::XY => Vector3::z(),
                Plane::XZ => -Vector3::y(),
                Plane::YZ => Vector3::x(),
            };
            assert_eq!(n, expected_normal);
            for t in 0..mesh.num_triangles() {
                let nt = normal(&mesh, t);
                assert_close(
                    "normal along e1 x e2",
                    nt.normalize().dot(&n),
                    1.0,
                    1e-14,
                    1.0,
                );
            }
        }
    }
}

#[test]
fn grid_quads_list_cell_corners_in_cell_order() {
    let grid = Grid::new([2, 3], [1.0, 1.0]);
    let q = grid.quads();
    assert_eq!(q.len(), 6);
    // Cell c = j nx + i: cell 3 is (i, j) = (1, 1), corners v(1,1)=4, v(2,1)=5, v(2,2)=8, v(1,2)=7.
    assert_eq!(q[3], [4, 5, 8, 7]);
}

#[test]
fn grid_rejects_absurd_cell_counts_without_overflow() {
    for cells in [[0, 3], [3, 0], [usize::MAX, 2], [1 << 20, 1 << 20]] {
        let err = Grid::new(cells, [1.0, 1.0]).build().unwrap_err();
        assert_eq!(err.parameter, "cells", "{cells:?}");
    }
    let err = Grid::new([2, 2], [1.0, f64::NAN]).build().unwrap_err();
    assert_eq!(err.parameter, "size");
}

// ---------------------------------------------------------------------------------------------------
// Cylinder.

#[test]
fn closed_cylinder_counts_and_euler_characteristic_zero() {
    for (n, m) in [(3, 1), (5, 2), (16, 7)] {
        let mesh = Cylinder::closed(0.5, 2.0, n, m).build().unwrap();
        assert_eq!(mesh.num_vertices(), n * (m + 1));
        assert_eq!(mesh.num_triangles(), 2 * n * m);
        assert_eq!(mesh.edges().len(), n * (3 * m + 1));
        assert_eq!(euler_characteristic(&mesh), 0);
        assert_eq!(mesh.boundary().edges().len(), 2 * n, "two rims of n edges");
        assert_eq!(mesh.boundary().vertices().len(), 2 * n);
        assert_eq!(mesh.hinges().len(), mesh.edges().len() - 2 * n);
        assert!(mesh.uv().is_none(), "a closed tube has no UV");
    }
}

#[test]
fn open_cylinder_counts_and_euler_characteristic_one() {
    for (n, m) in [(1, 1), (4, 3), (12, 5)] {
        let mesh = Cylinder::panel(1.0, 1.0, 2.0, n, m).build().unwrap();
        assert_eq!(mesh.num_vertices(), (n + 1) * (m + 1));
        assert_eq!(mesh.num_triangles(), 2 * n * m);
        assert_eq!(mesh.edges().len(), n * (m + 1) + (n + 1) * m + n * m);
        assert_eq!(euler_characteristic(&mesh), 1);
        assert_eq!(mesh.boundary().edges().len(), 2 * (n + m));
        assert!(mesh.uv().is_some());
    }
}

#[test]
fn cylinder_numbering_and_positions_match_documentation() {
    let origin = Vector3::new(1.0, 2.0, -3.0);
    for cyl in [
        Cylinder::closed(0.75, 2.5, 6, 3).origin(origin),
        Cylinder::panel(0.75, 2.5, 1.25 * PI, 6, 3).origin(origin),
    ] {
        let mesh = cyl.build().unwrap();
        let (n, m) = (cyl.segments_around, cyl.segments_along);
        let columns = if cyl.is_closed() { n } else { n + 1 };
        assert_eq!(cyl.columns(), columns);
        for j in 0..=m {
            for i in 0..columns {
                let id = j * columns + i;
                assert_eq!(cyl.vertex(i, j) as usize, id);
                let phi = cyl.angle * i as f64 / n as f64;
                let z = cyl.length * j as f64 / m as f64;
                let x = origin + Vector3::new(0.75 * phi.cos(), 0.75 * phi.sin(), z);
                assert!((mesh.positions()[id] - x).norm() <= 1e-15 * 4.0);
                if let Some(uv) = mesh.uv() {
                    assert_eq!(uv[id], Vector2::new(0.75 * phi, z));
                }
            }
        }
        for j in 0..m {
            for i in 0..n {
                let i1 = if cyl.is_closed() { (i + 1) % n } else { i + 1 };
                let v = |i: usize, j: usize| (j * columns + i) as u32;
                let c = j * n + i;
                assert_eq!(mesh.triangles()[2 * c], [v(i, j), v(i1, j), v(i1, j + 1)]);
                assert_eq!(
                    mesh.triangles()[2 * c + 1],
                    [v(i, j), v(i1, j + 1), v(i, j + 1)]
                );
            }
        }
        assert_eq!(
            cyl.vertex(n, 1) as usize,
            if cyl.is_closed() {
                columns
            } else {
                columns + n
            }
        );
    }
}

#[test]
fn closed_cylinder_has_no_duplicated_seam_vertices() {
    let mesh = Cylinder::closed(1.0, 1.0, 24, 4).build().unwrap();
    let p = mesh.positions();
    let min_edge = 2.0 * (PI / 24.0).sin();
    for a in 0..p.len() {
        for b in a + 1..p.len() {
            assert!(
                (p[a] - p[b]).norm() > 0.5 * min_edge,
                "vertices {a} and {b} coincide"
            );
        }
    }
}

#[test]
fn cylinder_normals_point_away_from_the_axis() {
    let origin = Vector3::new(-2.0, 0.5, 1.0);
    for cyl in [
        Cylinder::closed(0.3, 1.0, 9, 4).origin(origin),
        Cylinder::panel(0.3, 1.0, 0.5, 3, 2).origin(origin),
        Cylinder::panel(0.3, 1.0, 6.0, 20, 2).origin(origin),
    ] {
        let mesh = cyl.build().unwrap();
        for t in 0..mesh.num_triangles() {
            let c = centroid(&mesh, t) - origin;
            let radial = Vector3::new(c.x, c.y, 0.0).normalize();
            let cos = normal(&mesh, t).normalize().dot(&radial);
            // The facet normal is radial at the facet's mid-angle and has no axial component.
            assert!(cos > 0.99, "{cyl:?}: triangle {t} normal . radial = {cos}");
        }
    }
}

/// Largest relative difference between UV edge length and 3D chord length, over all edges.
fn uv_isometry_defect(mesh: &TriMesh) -> f64 {
    let uv = mesh.uv().unwrap();
    let p = mesh.positions();
    mesh.edges()
        .vertices()
        .iter()
        .map(|&[a, b]| {
            let (a, b) = (a as usize, b as usize);
            let chord = (p[a] - p[b]).norm();
            ((uv[a] - uv[b]).norm() - chord).abs() / chord
        })
        .fold(0.0, f64::max)
}

#[test]
fn open_cylinder_uv_is_isometric_to_second_order() {
    // UV length R dphi against chord 2 R sin(dphi / 2): relative defect dphi^2 / 24 + O(dphi^4).
    let (r, angle) = (0.4, 1.5 * PI);
    let sizes = [8, 16, 32, 64];
    let mut h = Vec::new();
    let mut err = Vec::new();
    for n in sizes {
        let mesh = Cylinder::panel(r, 1.0, angle, n, n / 4).build().unwrap();
        let dphi = angle / n as f64;
        h.push(dphi);
        err.push(uv_isometry_defect(&mesh));
        // Circumferential edges have the largest defect, exactly dphi / (2 sin(dphi / 2)) - 1;
        // diagonal edges share the exact axial part and so have less.
        let circumferential = dphi / (2.0 * (dphi / 2.0).sin()) - 1.0;
        assert_close(
            &format!("n = {n}: largest UV defect"),
            *err.last().unwrap(),
            circumferential,
            1e-9,
            circumferential,
        );
    }
    let slope = log_log_slope(&h, &err);
    assert!(
        (1.9..2.1).contains(&slope),
        "UV isometry defect converges at rate {slope:.3} (expected 2); defects {err:?}"
    );
}

#[test]
fn open_cylinder_axial_edges_are_exactly_isometric() {
    let mesh = Cylinder::panel(2.0, 3.0, 1.0, 5, 6).build().unwrap();
    let cyl = Cylinder::panel(2.0, 3.0, 1.0, 5, 6);
    let (uv, p) = (mesh.uv().unwrap(), mesh.positions());
    for j in 0..6 {
        for i in 0..=5 {
            let (a, b) = (cyl.vertex(i, j) as usize, cyl.vertex(i, j + 1) as usize);
            let (l3, l2) = ((p[a] - p[b]).norm(), (uv[a] - uv[b]).norm());
            assert_close("axial edge", l2, l3, 4.0 * f64::EPSILON, l3);
        }
    }
}

#[test]
fn cylinder_rejects_bad_parameters_by_name() {
    let cases: [(Cylinder, &str); 9] = [
        (Cylinder::closed(0.0, 1.0, 8, 2), "radius"),
        (Cylinder::closed(f64::NAN, 1.0, 8, 2), "radius"),
        (Cylinder::closed(1.0, -1.0, 8, 2), "length"),
        (Cylinder::panel(1.0, 1.0, 0.0, 8, 2), "angle"),
        (Cylinder::panel(1.0, 1.0, TAU + 1e-9, 8, 2), "angle"),
        (Cylinder::closed(1.0, 1.0, 2, 2), "segments_around"),
        (Cylinder::panel(1.0, 1.0, 1.0, 0, 2), "segments_around"),
        (Cylinder::closed(1.0, 1.0, 8, 0), "segments_along"),
        (
            Cylinder::closed(1.0, 1.0, 8, 2).origin(Vector3::new(0.0, f64::INFINITY, 0.0)),
            "origin",
        ),
    ];
    for (cyl, parameter) in cases {
        let err: GeneratorError = cyl.build().unwrap_err();
        assert_eq!(err.generator, "cylinder");
        assert_eq!(err.parameter, parameter, "{cyl:?}: {err}");
        assert!(err.to_string().contains(parameter));
    }
    for (n, m) in [(1 << 20, 1 << 20), (usize::MAX, 2), (8, usize::MAX)] {
        for cyl in [
            Cylinder::closed(1.0, 1.0, n, m),
            Cylinder::panel(1.0, 1.0, 1.0, n, m),
        ] {
            let huge = cyl.build().unwrap_err();
            assert!(huge.parameter.contains("segments"), "{huge}");
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// Sphere.

#[test]
fn sphere_counts_and_euler_characteristic_two() {
    for k in 0..=4 {
        let sphere = Sphere::new(1.0, k);
        let mesh = sphere.build().unwrap();
        let f = 4usize.pow(k);
        assert_eq!(mesh.num_vertices(), 10 * f + 2);
        assert_eq!(mesh.num_vertices(), sphere.num_vertices());
        assert_eq!(mesh.num_triangles(), 20 * f);
        assert_eq!(mesh.num_triangles(), sphere.num_triangles());
        assert_eq!(mesh.edges().len(), 30 * f);
        assert_eq!(euler_characteristic(&mesh), 2);
        assert!(mesh.boundary().edges().is_empty(), "a sphere is closed");
        assert_eq!(mesh.hinges().len(), mesh.edges().len());
        assert!(mesh.uv().is_none());
    }
}

#[test]
fn sphere_vertices_lie_on_the_sphere_and_normals_point_outward() {
    let centre = Vector3::new(3.0, -1.0, 0.5);
    let r = 2.5;
    let mesh = Sphere::new(r, 3).centre(centre).build().unwrap();
    for (v, p) in mesh.positions().iter().enumerate() {
        assert_close(
            &format!("|x_{v} - c|"),
            (p - centre).norm(),
            r,
            4e-16 * 4.0,
            r,
        );
    }
    for t in 0..mesh.num_triangles() {
        let cos = normal(&mesh, t)
            .normalize()
            .dot(&(centroid(&mesh, t) - centre).normalize());
        assert!(cos > 0.95, "triangle {t}: normal . radial = {cos}");
    }
}

#[test]
fn icosahedron_is_regular_and_numbered_as_documented() {
    let mesh = Sphere::new(1.0, 0).build().unwrap();
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let norm = (1.0 + phi * phi).sqrt();
    for g in 0..3 {
        for s in 0..2 {
            for t in 0..2 {
                let p = [0.0, 2.0 * s as f64 - 1.0, (2.0 * t as f64 - 1.0) * phi];
                let expected = Vector3::new(p[g % 3], p[(g + 1) % 3], p[(g + 2) % 3]) / norm;
                let id = 4 * g + 2 * s + t;
                assert!(
                    (mesh.positions()[id] - expected).norm() < 1e-15,
                    "vertex {id}: {:?} vs {expected:?}",
                    mesh.positions()[id]
                );
            }
        }
    }
    let edge = 2.0 / norm;
    for &[a, b] in mesh.edges().vertices() {
        let l = (mesh.positions()[a as usize] - mesh.positions()[b as usize]).norm();
        assert_close("icosahedron edge", l, edge, 1e-15, edge);
    }
    let mut sorted: Vec<[u32; 3]> = mesh
        .triangles()
        .iter()
        .map(|t| {
            let mut s = *t;
            s.sort();
            s
        })
        .collect();
    let before = sorted.clone();
    sorted.sort();
    assert_eq!(before, sorted, "triangles in ascending order of sorted ids");
}

#[test]
fn sphere_subdivision_keeps_coarse_vertices_and_numbers_children_as_documented() {
    let r = 1.5;
    for k in 0..3 {
        let coarse = Sphere::new(r, k).build().unwrap();
        let fine = Sphere::new(r, k + 1).build().unwrap();
        let nc = coarse.num_vertices();
        assert_eq!(
            &fine.positions()[..nc],
            coarse.positions(),
            "level {k} is a prefix"
        );
        let mut next_new = nc as u32;
        let mut seen = std::collections::HashMap::new();
        for (t, &[a, b, c]) in coarse.triangles().iter().enumerate() {
            let mut mid = |x: u32, y: u32| {
                *seen.entry((x.min(y), x.max(y))).or_insert_with(|| {
                    next_new += 1;
                    next_new - 1
                })
            };
            let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
            let kids = &fine.triangles()[4 * t..4 * t + 4];
            assert_eq!(
                kids,
                &[[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]],
                "level {k} triangle {t}"
            );
            for (m, (x, y)) in [(ab, (a, b)), (bc, (b, c)), (ca, (c, a))] {
                let p = |v: u32| fine.positions()[v as usize];
                let expected = (p(x) + p(y)).normalize() * r;
                assert!((p(m) - expected).norm() <= 4.0 * f64::EPSILON * r);
            }
        }
        assert_eq!(next_new as usize, fine.num_vertices());
    }
}

#[test]
fn sphere_volume_and_area_converge_at_second_order() {
    let r = 0.8;
    let exact_volume = 4.0 / 3.0 * PI * r * r * r;
    let exact_area = 4.0 * PI * r * r;
    let (mut h, mut ev, mut ea) = (Vec::new(), Vec::new(), Vec::new());
    for k in 1..=5 {
        let mesh = Sphere::new(r, k).build().unwrap();
        // Divergence theorem: V = (1/6) sum x0 . (x1 x x2); positive only if normals point outward.
        let volume: f64 = (0..mesh.num_triangles())
            .map(|t| {
                let [a, b, c] = mesh.triangle_positions(t);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum();
        let area: f64 = (0..mesh.num_triangles())
            .map(|t| mesh.triangle_area(t))
            .sum();
        assert!(
            volume > 0.0 && volume < exact_volume,
            "inscribed polyhedron"
        );
        h.push(0.5f64.powi(k as i32));
        ev.push((exact_volume - volume) / exact_volume);
        ea.push((exact_area - area) / exact_area);
    }
    let (sv, sa) = (log_log_slope(&h, &ev), log_log_slope(&h, &ea));
    assert!(
        (1.9..2.1).contains(&sv),
        "volume rate {sv:.3}, errors {ev:?}"
    );
    assert!((1.9..2.1).contains(&sa), "area rate {sa:.3}, errors {ea:?}");
    assert!(ev[4] < 2e-3, "volume error at level 5: {:e}", ev[4]);
}

#[test]
fn sphere_rejects_bad_parameters_by_name() {
    for (sphere, parameter) in [
        (Sphere::new(-1.0, 2), "radius"),
        (Sphere::new(f64::INFINITY, 2), "radius"),
        (Sphere::new(1.0, 11), "subdivisions"),
        (Sphere::new(1.0, u32::MAX), "subdivisions"),
        (
            Sphere::new(1.0, 1).centre(Vector3::new(f64::NAN, 0.0, 0.0)),
            "centre",
        ),
    ] {
        let err = sphere.build().unwrap_err();
        assert_eq!(
            (err.generator, err.parameter),
            ("sphere", parameter),
            "{err}"
        );
    }
}
