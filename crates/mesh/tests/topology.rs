//! Edges, hinges, boundary and one-ring tables against brute-force definitions, and built only when asked.

use drape_mesh::{Cylinder, Diagonal, Grid, NO_FACE, Sphere, TriMesh};

fn meshes() -> Vec<(String, TriMesh)> {
    let mut v = Vec::new();
    for d in [
        Diagonal::IJ,
        Diagonal::JI,
        Diagonal::Alternating,
        Diagonal::Crossed,
    ] {
        v.push((
            format!("grid {d:?}"),
            Grid::new([5, 3], [1.0, 0.7]).diagonal(d).build().unwrap(),
        ));
    }
    v.push(("sphere".into(), Sphere::new(1.0, 2).build().unwrap()));
    v.push((
        "closed cylinder".into(),
        Cylinder::closed(1.0, 2.0, 9, 4).build().unwrap(),
    ));
    v
}

fn contains(tri: &[u32; 3], v: u32) -> bool {
    tri.contains(&v)
}

#[test]
fn topology_is_built_only_when_asked() {
    let m = Grid::new([4, 4], [1.0, 1.0]).build().unwrap();
    let b = m.built_topology();
    assert!(!b.hinges && !b.boundary && !b.one_ring);
    let _ = m.vertex_faces(0);
    assert!(m.built_topology().one_ring && !m.built_topology().hinges);
    let _ = m.boundary();
    assert!(m.built_topology().boundary && !m.built_topology().hinges);
    let _ = m.vertex_hinges(0);
    assert!(m.built_topology().hinges);
}

#[test]
fn edges_are_unique_sorted_and_know_their_faces_and_directions() {
    for (name, m) in meshes() {
        let e = m.edges();
        let t = m.triangles();
        // Euler: V - E + F = chi, with chi from the surface kind.
        let chi = m.num_vertices() as i64 - e.len() as i64 + m.num_triangles() as i64;
        let expected = if name == "sphere" {
            2
        } else if name == "closed cylinder" {
            0
        } else {
            1
        };
        assert_eq!(chi, expected, "{name}");
        for w in e.vertices().windows(2) {
            assert!(w[0] < w[1], "{name}: edges not sorted and unique");
        }
        for (k, (&[a, b], &[f0, f1])) in e.vertices().iter().zip(e.faces()).enumerate() {
            assert!(a < b);
            let traverses = |f: u32, from: u32, to: u32| {
                let tri = t[f as usize];
                (0..3).any(|i| tri[i] == from && tri[(i + 1) % 3] == to)
            };
            if f0 != NO_FACE {
                assert!(traverses(f0, a, b), "{name}: edge {k} face 0");
            }
            if f1 != NO_FACE {
                assert!(traverses(f1, b, a), "{name}: edge {k} face 1");
            }
            assert!(f0 != NO_FACE || f1 != NO_FACE);
            assert_eq!(e.is_interior(k), f0 != NO_FACE && f1 != NO_FACE);
        }
        for (ti, tri) in t.iter().enumerate() {
            for k in 0..3 {
                let [a, b] = e.vertices()[e.triangle_edges()[ti][k] as usize];
                let (p, q) = (tri[k], tri[(k + 1) % 3]);
                assert_eq!(
                    [a, b],
                    [p.min(q), p.max(q)],
                    "{name}: triangle {ti} side {k}"
                );
            }
        }
    }
}

#[test]
fn hinges_follow_the_documented_vertex_order() {
    for (name, m) in meshes() {
        let t = m.triangles();
        let interior = (0..m.edges().len())
            .filter(|&k| m.edges().is_interior(k))
            .count();
        assert_eq!(m.hinges().len(), interior, "{name}");
        let is_ccw_face = |f: u32, a: u32, b: u32, c: u32| {
            let tri = t[f as usize];
            (0..3).any(|i| tri[i] == a && tri[(i + 1) % 3] == b && tri[(i + 2) % 3] == c)
        };
        for h in m.hinges().as_slice() {
            let [x0, x1, x2, x3] = h.vertices;
            assert!(x0 < x1);
            assert_eq!(m.edges().vertices()[h.edge as usize], [x0, x1]);
            assert!(
                is_ccw_face(h.faces[0], x0, x1, x2),
                "{name}: face A = (x0, x1, x2)"
            );
            assert!(
                is_ccw_face(h.faces[1], x1, x0, x3),
                "{name}: face B = (x1, x0, x3)"
            );
            assert_ne!(x2, x3);
        }
    }
}

#[test]
fn boundary_of_a_grid_is_its_rim_and_closed_surfaces_have_none() {
    let (nx, ny) = (5, 3);
    for d in [Diagonal::IJ, Diagonal::Crossed] {
        let g = Grid::new([nx, ny], [1.0, 1.0]).diagonal(d);
        let m = g.build().unwrap();
        let b = m.boundary();
        assert_eq!(b.edges().len(), 2 * (nx + ny));
        assert_eq!(b.vertices().len(), 2 * (nx + ny));
        for i in 0..=nx {
            for j in 0..=ny {
                let rim = i == 0 || j == 0 || i == nx || j == ny;
                assert_eq!(b.contains(g.vertex(i, j) as usize), rim);
            }
        }
    }
    let s = Sphere::new(1.0, 1).build().unwrap();
    assert!(s.boundary().edges().is_empty() && s.boundary().vertices().is_empty());
}

#[test]
fn one_ring_rows_equal_brute_force_incidence_in_ascending_order() {
    for (name, m) in meshes() {
        let t = m.triangles();
        let ev = m.edges().vertices();
        let hinges = m.hinges().as_slice();
        for v in 0..m.num_vertices() as u32 {
            let faces: Vec<u32> = (0..t.len() as u32)
                .filter(|&f| contains(&t[f as usize], v))
                .collect();
            assert_eq!(
                m.vertex_faces(v as usize),
                faces.as_slice(),
                "{name} faces of {v}"
            );
            let edges: Vec<u32> = (0..ev.len() as u32)
                .filter(|&e| ev[e as usize].contains(&v))
                .collect();
            assert_eq!(
                m.vertex_edges(v as usize),
                edges.as_slice(),
                "{name} edges of {v}"
            );
            let mut nbrs: Vec<u32> = edges
                .iter()
                .map(|&e| ev[e as usize])
                .map(|[a, b]| if a == v { b } else { a })
                .collect();
            nbrs.sort_unstable();
            assert_eq!(
                m.vertex_neighbours(v as usize),
                nbrs.as_slice(),
                "{name} neighbours of {v}"
            );
            let hs: Vec<u32> = (0..hinges.len() as u32)
                .filter(|&h| hinges[h as usize].vertices.contains(&v))
                .collect();
            assert_eq!(
                m.vertex_hinges(v as usize),
                hs.as_slice(),
                "{name} hinges of {v}"
            );
        }
    }
}

#[test]
fn one_ring_storage_is_compressed_rows() {
    let m = Grid::new([10, 10], [1.0, 1.0]).build().unwrap();
    let faces = &m.one_ring().faces;
    assert_eq!(faces.rows(), m.num_vertices());
    assert_eq!(faces.offsets().len(), m.num_vertices() + 1);
    assert_eq!(faces.items().len(), 3 * m.num_triangles());
    assert_eq!(faces.max_row_len(), 6);
}
