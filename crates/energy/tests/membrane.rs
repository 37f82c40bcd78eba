//! Membranes: rest state, invariances, scaling, the reduced form, the shared Hessian at rest, the
//! neo-Hookean collapse, the matched discrete-shells and Baraff-Witkin constants, and hand-computed values.
//!
//! Derivatives are taken with num-dual directly on the element kernels; the global versions live in
//! drape-forces. Randomness is seeded.

use std::f64::consts::PI;

use drape_energy::{
    BaraffWitkin, BaraffWitkinMembrane, DsMaterial, DsMembrane, ElementEnergy, EnergyError,
    Membrane, MembraneMaterial, NeoHookean, NeoHookeanMembrane, PlaneStress, ReducedEnergy,
    RestFrame, Scalar, Stvk, StvkMembrane, TriangleRest, deformation_gradient,
};
use drape_mesh::{Cylinder, Diagonal, Grid, Sphere, TriMesh};
use nalgebra::{DMatrix, Matrix3x2, Rotation3, SMatrix, SVector, Vector2, Vector3};
use num_dual::{Dual2SVec64, DualSVec64, gradient, hessian, jacobian};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

// ---------------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------------

type V9 = SVector<f64, 9>;
type M9 = SMatrix<f64, 9, 9>;

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A sheet with E = 1 MPa, nu = 0.4 (>= 1/3, so the discrete-shells match exists), h = 1 mm.
fn sheet() -> PlaneStress {
    PlaneStress::new("test", 1e6, 0.4, 1e-3).unwrap()
}

fn pack(x: &[Vector3<f64>; 3]) -> V9 {
    V9::from_iterator(x.iter().flat_map(|p| p.iter().copied()))
}

fn unpack<T: Scalar>(v: &SVector<T, 9>) -> [Vector3<T>; 3] {
    [0, 1, 2].map(|a| Vector3::new(v[3 * a], v[3 * a + 1], v[3 * a + 2]))
}

fn gather<E: ElementEnergy<3>>(term: &E, e: usize, x: &[Vector3<f64>]) -> [Vector3<f64>; 3] {
    term.element_vertices(e).map(|v| x[v as usize])
}

fn ad_gradient<E: ElementEnergy<3>>(term: &E, e: usize, x: &[Vector3<f64>; 3]) -> (f64, V9) {
    gradient(
        |v: SVector<DualSVec64<9>, 9>| term.element_energy(e, &unpack(&v)),
        &pack(x),
    )
}

fn ad_hessian<E: ElementEnergy<3>>(term: &E, e: usize, x: &[Vector3<f64>; 3]) -> (f64, V9, M9) {
    hessian(
        |v: SVector<Dual2SVec64<9>, 9>| term.element_energy(e, &unpack(&v)),
        &pack(x),
    )
}

fn total_energy<E: ElementEnergy<3>>(term: &E, x: &[Vector3<f64>]) -> f64 {
    (0..term.num_elements())
        .map(|e| term.element_energy(e, &gather(term, e, x)))
        .sum()
}

fn global_gradient<E: ElementEnergy<3>>(term: &E, x: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let mut g = vec![Vector3::zeros(); x.len()];
    for e in 0..term.num_elements() {
        let (_, ge) = ad_gradient(term, e, &gather(term, e, x));
        for (a, v) in term.element_vertices(e).iter().enumerate() {
            g[*v as usize] += ge.fixed_rows::<3>(3 * a);
        }
    }
    g
}

fn global_hessian<E: ElementEnergy<3>>(term: &E, x: &[Vector3<f64>]) -> DMatrix<f64> {
    let n = 3 * x.len();
    let mut h = DMatrix::zeros(n, n);
    for e in 0..term.num_elements() {
        let (_, _, he) = ad_hessian(term, e, &gather(term, e, x));
        let vs = term.element_vertices(e);
        for (a, va) in vs.iter().enumerate() {
            for (b, vb) in vs.iter().enumerate() {
                let mut block = h.view_mut((3 * *va as usize, 3 * *vb as usize), (3, 3));
                block += he.fixed_view::<3, 3>(3 * a, 3 * b);
            }
        }
    }
    h
}

/// `max |a - b| / max |b|`, the relative difference of two matrices (or vectors) in the max norm.
fn rel_diff<R: nalgebra::Dim, C: nalgebra::Dim, S1, S2>(
    a: &nalgebra::Matrix<f64, R, C, S1>,
    b: &nalgebra::Matrix<f64, R, C, S2>,
) -> f64
where
    S1: nalgebra::RawStorage<f64, R, C>,
    S2: nalgebra::RawStorage<f64, R, C>,
{
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = a
        .iter()
        .zip(b.iter())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    diff / scale
}

fn assert_rel(actual: f64, expected: f64, tol: f64, what: &str) {
    let scale = actual.abs().max(expected.abs());
    assert!(
        (actual - expected).abs() <= tol * scale,
        "{what}: {actual:e} vs {expected:e} (relative {:e} > {tol:e})",
        (actual - expected).abs() / scale
    );
}

fn random_rotation(r: &mut ChaCha8Rng) -> Rotation3<f64> {
    let axis = Vector3::new(
        r.random_range(-1.0..1.0),
        r.random_range(-1.0..1.0),
        r.random_range(-1.0..1.0),
    );
    Rotation3::new(axis.normalize() * r.random_range(0.1..PI))
}

fn mean_edge_length(mesh: &TriMesh) -> f64 {
    let x = mesh.positions();
    let e = mesh.edges().vertices();
    e.iter()
        .map(|&[a, b]| (x[a as usize] - x[b as usize]).norm())
        .sum::<f64>()
        / e.len() as f64
}

/// Rest positions moved by a uniform random displacement of up to `amplitude` edge lengths per coordinate.
fn perturbed(mesh: &TriMesh, amplitude: f64, r: &mut ChaCha8Rng) -> Vec<Vector3<f64>> {
    let a = amplitude * mean_edge_length(mesh);
    mesh.positions()
        .iter()
        .map(|p| {
            p + Vector3::new(
                r.random_range(-a..a),
                r.random_range(-a..a),
                r.random_range(-a..a),
            )
        })
        .collect()
}

/// A grid with UV, rotated and moved in 3D: its UV is still an isometric chart of its 3D rest shape.
fn tilted_grid(diagonal: Diagonal, r: &mut ChaCha8Rng) -> TriMesh {
    let grid = Grid::new([4, 3], [1.0, 0.75])
        .diagonal(diagonal)
        .build()
        .unwrap();
    let q = random_rotation(r);
    let t = Vector3::new(0.3, -0.2, 0.5);
    grid.with_positions(grid.positions().iter().map(|p| q * p + t).collect())
        .unwrap()
}

/// An `n x n` parallelogram patch of equilateral triangles of side `a`, with UV, rotated into 3D.
fn equilateral_patch(n: usize, a: f64, r: &mut ChaCha8Rng) -> TriMesh {
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut uv = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            uv.push(Vector2::new(
                a * (i as f64 + 0.5 * j as f64),
                a * j as f64 * 3f64.sqrt() / 2.0,
            ));
        }
    }
    let mut tris = Vec::new();
    for j in 0..n {
        for i in 0..n {
            tris.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
            tris.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let q = random_rotation(r);
    let positions = uv.iter().map(|u| q * Vector3::new(u.x, u.y, 0.0)).collect();
    TriMesh::with_uv(positions, tris, uv).unwrap()
}

/// Runs `$body` with `$t` bound to each membrane on `$mesh` in `$frame` (Baraff-Witkin only on UV).
macro_rules! each_membrane {
    ($mesh:expr, $frame:expr, |$t:ident| $body:block) => {{
        let (mesh, frame, sheet) = ($mesh, $frame, sheet());
        {
            let $t = StvkMembrane::new(mesh, sheet, frame).unwrap();
            $body
        }
        {
            let $t = NeoHookeanMembrane::new(mesh, sheet, frame).unwrap();
            $body
        }
        {
            let $t = DsMembrane::new(mesh, sheet, frame).unwrap();
            $body
        }
        if frame == RestFrame::Uv {
            let $t = BaraffWitkinMembrane::new(mesh, sheet).unwrap();
            $body
        }
    }};
}

// ---------------------------------------------------------------------------------------------------
// Rest state
// ---------------------------------------------------------------------------------------------------

/// Energy and gradient vanish at the rest positions, to round-off relative to `h mu` and the mesh size.
fn assert_rest_free<E: ElementEnergy<3>>(term: &E, mesh: &TriMesh, what: &str) {
    let (_, mu_h) = sheet().membrane_lame();
    let x = mesh.positions();
    let area: f64 = (0..mesh.num_triangles())
        .map(|t| mesh.triangle_area(t))
        .sum();
    let energy = total_energy(term, x);
    assert!(
        energy.abs() <= 1e-13 * mu_h * area,
        "{what} ({}): rest energy {energy:e} J, scale {:e} J",
        term.name(),
        mu_h * area
    );
    let force_scale = mu_h * mean_edge_length(mesh);
    let worst = global_gradient(term, x)
        .iter()
        .fold(0.0f64, |m, g| m.max(g.norm()));
    assert!(
        worst <= 1e-12 * force_scale,
        "{what} ({}): rest gradient {worst:e} N, scale {force_scale:e} N",
        term.name()
    );
}

#[test]
fn membranes_are_stress_free_at_rest_on_flat_grids_in_both_frames() {
    let mut r = rng(1);
    for diagonal in [
        Diagonal::IJ,
        Diagonal::JI,
        Diagonal::Alternating,
        Diagonal::Crossed,
    ] {
        let mesh = tilted_grid(diagonal, &mut r);
        for frame in [RestFrame::Flattened, RestFrame::Uv] {
            each_membrane!(&mesh, frame, |t| {
                assert_rest_free(&t, &mesh, &format!("{diagonal:?} grid, {frame:?}"));
            });
        }
    }
}

#[test]
fn flattened_frame_is_stress_free_on_curved_rest_shapes() {
    let tube = Cylinder::closed(0.3, 1.0, 12, 6).build().unwrap();
    let panel = Cylinder::panel(0.5, 1.0, 2.0, 8, 5).build().unwrap();
    let ball = Sphere::new(0.7, 2).build().unwrap();
    for (mesh, what) in [(&tube, "tube"), (&panel, "panel"), (&ball, "sphere")] {
        each_membrane!(mesh, RestFrame::Flattened, |t| {
            assert_rest_free(&t, mesh, what);
        });
    }
}

#[test]
fn uv_frame_prestrains_a_curved_panel_whose_chords_are_shorter_than_its_arcs() {
    // The panel's UV is arc length, its triangles are flat chords: in the UV frame its 3D rest shape is
    // compressed around the axis by chord/arc = sin(d/2)/(d/2), d the angle per segment.
    let (radius, angle, n) = (0.5, 2.0, 8);
    let panel = Cylinder::panel(radius, 1.0, angle, n, 5).build().unwrap();
    let stvk = StvkMembrane::new(&panel, sheet(), RestFrame::Uv).unwrap();
    let energy = total_energy(&stvk, panel.positions());
    // Uniaxial Green strain along the arc, e = (s^2 - 1)/2, s = chord / arc; psi = (mu_h + lambda_h/2) e^2
    // on every triangle, whose UV areas sum to the panel's UV area R angle x L.
    let d = angle / n as f64;
    let s = (d / 2.0).sin() / (d / 2.0);
    let e = (s * s - 1.0) / 2.0;
    let (lambda_h, mu_h) = sheet().membrane_lame();
    let expected = (mu_h + lambda_h / 2.0) * e * e * radius * angle * 1.0;
    assert_rel(energy, expected, 1e-9, "UV pre-strain energy of a panel");
    assert!(
        total_energy(
            &StvkMembrane::new(&panel, sheet(), RestFrame::Flattened).unwrap(),
            panel.positions()
        ) < 1e-12 * expected
    );
}

#[test]
fn uv_frame_needs_material_coordinates() {
    let tube = Cylinder::closed(0.3, 1.0, 12, 6).build().unwrap();
    assert!(tube.uv().is_none());
    let err = StvkMembrane::new(&tube, sheet(), RestFrame::Uv).unwrap_err();
    assert!(
        matches!(err, EnergyError::MissingData { term: "stvk", .. }),
        "{err}"
    );
    assert!(err.to_string().contains("rest = \"flattened\""), "{err}");
    let err = BaraffWitkinMembrane::new(&tube, sheet()).unwrap_err();
    // Baraff-Witkin's warp and weft are the UV axes: the flattened frame it refuses is not offered
    assert!(!err.to_string().contains("lattened"), "{err}");
    assert!(err.to_string().contains("give the mesh UV"), "{err}");
    assert!(
        matches!(
            err,
            EnergyError::MissingData {
                term: "baraff_witkin",
                ..
            }
        ),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------------
// Invariances
// ---------------------------------------------------------------------------------------------------

#[test]
fn rigid_motions_leave_membrane_energies_unchanged() {
    let mut r = rng(2);
    let mesh = tilted_grid(Diagonal::Alternating, &mut r);
    let x = perturbed(&mesh, 0.2, &mut r);
    for frame in [RestFrame::Flattened, RestFrame::Uv] {
        each_membrane!(&mesh, frame, |t| {
            let before = total_energy(&t, &x);
            assert!(before > 0.0);
            for _ in 0..3 {
                let q = random_rotation(&mut r);
                let shift = Vector3::new(
                    r.random_range(-2.0..2.0),
                    r.random_range(-2.0..2.0),
                    r.random_range(-2.0..2.0),
                );
                let moved: Vec<_> = x.iter().map(|p| q * p + shift).collect();
                assert_rel(
                    total_energy(&t, &moved),
                    before,
                    1e-12,
                    &format!("{} {frame:?} after a rigid motion", t.name()),
                );
            }
        });
    }
}

#[test]
fn membrane_forces_and_torques_sum_to_zero_on_every_element() {
    let mut r = rng(3);
    let mesh = Sphere::new(0.6, 1).build().unwrap();
    let x = perturbed(&mesh, 0.2, &mut r);
    let grid = tilted_grid(Diagonal::Crossed, &mut r);
    let y = perturbed(&grid, 0.2, &mut r);
    let check = |t: &dyn Fn(usize) -> ([Vector3<f64>; 3], V9), n: usize, what: &str| {
        for e in 0..n {
            let (xe, g) = t(e);
            let ga = [0, 1, 2].map(|a| Vector3::new(g[3 * a], g[3 * a + 1], g[3 * a + 2]));
            let gmax = ga.iter().fold(0.0f64, |m, v| m.max(v.norm()));
            let xmax = xe.iter().fold(0.0f64, |m, v| m.max(v.norm()));
            let force: Vector3<f64> = ga.iter().sum();
            let torque: Vector3<f64> = (0..3).map(|a| xe[a].cross(&ga[a])).sum();
            assert!(gmax > 0.0, "{what}: element {e} has no force to test");
            assert!(
                force.norm() <= 1e-13 * gmax,
                "{what}: element {e} net force {force:?}"
            );
            assert!(
                torque.norm() <= 1e-13 * gmax * xmax,
                "{what}: element {e} net torque {torque:?}"
            );
        }
    };
    each_membrane!(&mesh, RestFrame::Flattened, |t| {
        check(
            &|e| {
                let xe = gather(&t, e, &x);
                (xe, ad_gradient(&t, e, &xe).1)
            },
            t.num_elements(),
            t.name(),
        );
    });
    each_membrane!(&grid, RestFrame::Uv, |t| {
        check(
            &|e| {
                let xe = gather(&t, e, &y);
                (xe, ad_gradient(&t, e, &xe).1)
            },
            t.num_elements(),
            t.name(),
        );
    });
}

/// The same mesh and deformation with every length multiplied by `s` (UV too).
fn scaled(mesh: &TriMesh, x: &[Vector3<f64>], s: f64) -> (TriMesh, Vec<Vector3<f64>>) {
    let positions = mesh.positions().iter().map(|p| p * s).collect();
    let uv = mesh.uv().map(|uv| uv.iter().map(|u| u * s).collect());
    let mesh = match uv {
        Some(uv) => TriMesh::with_uv(positions, mesh.triangles().to_vec(), uv).unwrap(),
        None => TriMesh::new(positions, mesh.triangles().to_vec()).unwrap(),
    };
    (mesh, x.iter().map(|p| p * s).collect())
}

#[test]
fn membrane_energy_scales_as_length_squared_at_fixed_material_constants() {
    // F is scale free; the rest area scales as s^2, so E scales as s^2 and the gradient as s.
    let mut r = rng(4);
    let mesh = tilted_grid(Diagonal::IJ, &mut r);
    let x = perturbed(&mesh, 0.2, &mut r);
    for s in [1e6, 1e-6] {
        let (big, y) = scaled(&mesh, &x, s);
        for frame in [RestFrame::Flattened, RestFrame::Uv] {
            let mut reference = Vec::new();
            each_membrane!(&mesh, frame, |t| {
                let g0 = ad_gradient(&t, 0, &gather(&t, 0, &x)).1;
                reference.push((total_energy(&t, &x), g0));
            });
            let mut expected = reference.iter();
            each_membrane!(&big, frame, |t| {
                let (e0, g0) = *expected.next().unwrap();
                let what = format!("{} {frame:?} scaled by {s:e}", t.name());
                assert_rel(total_energy(&t, &y), e0 * s * s, 1e-12, &what);
                let g = ad_gradient(&t, 0, &gather(&t, 0, &y)).1;
                assert!(rel_diff(&g, &(g0 * s)) <= 1e-11, "{what}: gradient");
            });
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// The reduced form
// ---------------------------------------------------------------------------------------------------

fn check_reduced_form<M: MembraneMaterial>(t: &Membrane<M>, x: &[Vector3<f64>]) {
    for e in 0..t.num_elements() {
        let xe = gather(t, e, x);
        let direct = t.element_energy(e, &xe);
        let reduced = t.reduced_energy(e, &t.reduced_coordinates(e, &xe));
        assert_eq!(direct, reduced, "{} element {e}", t.name());

        let map = t.reduced_map(e, &xe);
        assert!(map.hessian.is_none(), "vec(F) is affine in x");
        let (q, jac): (SVector<f64, 6>, SMatrix<f64, 6, 9>) = jacobian(
            |v: SVector<DualSVec64<9>, 9>| t.reduced_coordinates(e, &unpack(&v)),
            &pack(&xe),
        );
        assert!(rel_diff(&map.q, &q) <= 1e-14, "{} element {e}: q", t.name());
        let closed_form = SMatrix::<f64, 6, 9>::from_fn(|k, c| map.jacobian[k][c / 3][c % 3]);
        assert!(
            rel_diff(&closed_form, &jac) <= 1e-14,
            "{} element {e}: dq/dx\n{closed_form}\nvs AD\n{jac}",
            t.name()
        );

        // The chain rule the forces crate uses, H_x = J^T H_q J, gives the 9-variable AD Hessian.
        let (_, gq, hq) = hessian(
            |v: SVector<Dual2SVec64<6>, 6>| t.reduced_energy(e, &v),
            &map.q,
        );
        let (_, gx, hx) = ad_hessian(t, e, &xe);
        assert!(rel_diff(&(jac.transpose() * gq), &gx) <= 1e-12);
        assert!(
            rel_diff(&(jac.transpose() * hq * jac), &hx) <= 1e-11,
            "{} element {e}: chain-rule Hessian",
            t.name()
        );
    }
}

#[test]
fn reduced_form_is_the_element_energy_and_its_map_is_exact() {
    let mut r = rng(5);
    let mesh = tilted_grid(Diagonal::Alternating, &mut r);
    let x = perturbed(&mesh, 0.3, &mut r);
    for frame in [RestFrame::Flattened, RestFrame::Uv] {
        each_membrane!(&mesh, frame, |t| {
            check_reduced_form(&t, &x);
        });
    }
}

#[test]
fn deformation_gradient_maps_rest_edges_to_current_edges() {
    let mut r = rng(6);
    for _ in 0..20 {
        let u: [Vector2<f64>; 3] =
            [0; 3].map(|_| Vector2::new(r.random_range(-1.0..1.0), r.random_range(-1.0..1.0)));
        let x: [Vector3<f64>; 3] = [0; 3].map(|_| {
            Vector3::new(
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
            )
        });
        let dm = nalgebra::Matrix2::from_columns(&[u[1] - u[0], u[2] - u[0]]);
        let rest = TriangleRest::from_edge_matrix(&dm).unwrap();
        assert_rel(rest.area, dm.determinant().abs() / 2.0, 1e-15, "area");
        let f = deformation_gradient(&x, &rest.dm_inv);
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            let image = f * (u[b] - u[a]);
            assert!(rel_diff(&image, &(x[b] - x[a])) <= 1e-12);
        }
        // F = sum_a x_a b_a^T with the documented weights.
        let b = rest.gradient_weights();
        let sum: Matrix3x2<f64> = (0..3).map(|a| x[a] * b[a].transpose()).sum();
        assert!(rel_diff(&sum, &f) <= 1e-12);
    }
}

// ---------------------------------------------------------------------------------------------------
// Hand-computed values under homogeneous deformations
// ---------------------------------------------------------------------------------------------------

/// Places every vertex at `f0 uv`: a homogeneous deformation, the same `F` on every triangle.
fn homogeneous(mesh: &TriMesh, f0: &Matrix3x2<f64>) -> Vec<Vector3<f64>> {
    mesh.uv().unwrap().iter().map(|u| f0 * u).collect()
}

#[test]
fn homogeneous_deformations_give_area_times_the_hand_computed_density() {
    let mut r = rng(7);
    let (lambda_h, mu_h) = sheet().membrane_lame();
    let (a, b, g) = (1.3, 0.8, 0.25);
    // F = Q [[a, g], [0, b], [0, 0]]: C = [[a^2, a g], [a g, g^2 + b^2]], J = a b.
    let f0 = random_rotation(&mut r).matrix() * Matrix3x2::new(a, g, 0.0, b, 0.0, 0.0);
    let (c00, c01, c11) = (a * a, a * g, g * g + b * b);
    let (e00, e01, e11) = ((c00 - 1.0) / 2.0, c01 / 2.0, (c11 - 1.0) / 2.0);
    let stvk =
        mu_h * (e00 * e00 + 2.0 * e01 * e01 + e11 * e11) + lambda_h / 2.0 * (e00 + e11).powi(2);
    let lnj = (a * b).ln();
    let nh = mu_h / 2.0 * (c00 + c11 - 2.0) - mu_h * lnj + lambda_h / 2.0 * lnj * lnj;
    let bw = BaraffWitkin::from_stiffness(3.0, 5.0, 7.0)
        .unwrap()
        .with_rest_stretch(0.9, 1.1)
        .unwrap();
    let bw_density = bw.k_u / 2.0 * (c00.sqrt() - 0.9).powi(2)
        + bw.k_v / 2.0 * (c11.sqrt() - 1.1).powi(2)
        + bw.k_s / 2.0 * c01 * c01;
    for diagonal in [Diagonal::IJ, Diagonal::Alternating, Diagonal::Crossed] {
        let mesh = tilted_grid(diagonal, &mut r);
        let area = 1.0 * 0.75;
        let x = homogeneous(&mesh, &f0);
        let what = |name: &str| format!("{name} on a {diagonal:?} grid");
        let t = StvkMembrane::new(&mesh, sheet(), RestFrame::Uv).unwrap();
        assert_rel(total_energy(&t, &x), area * stvk, 1e-12, &what("stvk"));
        let t = NeoHookeanMembrane::new(&mesh, sheet(), RestFrame::Uv).unwrap();
        assert_rel(total_energy(&t, &x), area * nh, 1e-12, &what("neo_hookean"));
        let t = BaraffWitkinMembrane::from_constants(&mesh, bw).unwrap();
        assert_rel(
            total_energy(&t, &x),
            area * bw_density,
            1e-12,
            &what("baraff_witkin"),
        );
    }
}

#[test]
fn baraff_witkin_stretch_is_anisotropic_and_shear_is_separate() {
    let mut r = rng(8);
    let mesh = tilted_grid(Diagonal::IJ, &mut r);
    let area = 0.75;
    let law = BaraffWitkin::from_stiffness(10.0, 2.0, 0.5).unwrap();
    let t = BaraffWitkinMembrane::from_constants(&mesh, law).unwrap();
    let s = 0.1;
    let warp = homogeneous(&mesh, &Matrix3x2::new(1.0 + s, 0.0, 0.0, 1.0, 0.0, 0.0));
    let weft = homogeneous(&mesh, &Matrix3x2::new(1.0, 0.0, 0.0, 1.0 + s, 0.0, 0.0));
    assert_rel(
        total_energy(&t, &warp),
        area * 10.0 / 2.0 * s * s,
        1e-12,
        "warp",
    );
    assert_rel(
        total_energy(&t, &weft),
        area * 2.0 / 2.0 * s * s,
        1e-12,
        "weft",
    );
    // A shear that keeps both columns unit length: w_u = (1, 0, 0), w_v = (sin g, cos g, 0).
    let g: f64 = 0.2;
    let shear = homogeneous(&mesh, &Matrix3x2::new(1.0, g.sin(), 0.0, g.cos(), 0.0, 0.0));
    assert_rel(
        total_energy(&t, &shear),
        area * 0.5 / 2.0 * g.sin().powi(2),
        1e-12,
        "shear",
    );
}

// ---------------------------------------------------------------------------------------------------
// Shared Hessian at rest
// ---------------------------------------------------------------------------------------------------

/// The largest relative difference between the element Hessians of two terms at the rest positions.
fn rest_hessian_difference<A: ElementEnergy<3>, B: ElementEnergy<3>>(
    a: &A,
    b: &B,
    mesh: &TriMesh,
) -> f64 {
    (0..mesh.num_triangles())
        .map(|e| {
            let x = gather(a, e, mesh.positions());
            rel_diff(&ad_hessian(a, e, &x).2, &ad_hessian(b, e, &x).2)
        })
        .fold(0.0, f64::max)
}

#[test]
fn stvk_and_neo_hookean_share_the_hessian_at_rest() {
    let mut r = rng(9);
    let ball = Sphere::new(0.5, 2).build().unwrap();
    let grid = tilted_grid(Diagonal::Crossed, &mut r);
    for nu in [0.0, 0.3, 0.49] {
        let m = PlaneStress::new("test", 2e5, nu, 5e-4).unwrap();
        for (mesh, frame) in [
            (&ball, RestFrame::Flattened),
            (&grid, RestFrame::Flattened),
            (&grid, RestFrame::Uv),
        ] {
            let s = StvkMembrane::new(mesh, m, frame).unwrap();
            let n = NeoHookeanMembrane::new(mesh, m, frame).unwrap();
            let d = rest_hessian_difference(&n, &s, mesh);
            assert!(
                d <= 1e-12,
                "nu = {nu}, {frame:?}: relative difference {d:e}"
            );
        }
    }
    // Away from rest they differ: the check above is not comparing a law with itself.
    let x = perturbed(&grid, 0.3, &mut r);
    let s = StvkMembrane::new(&grid, sheet(), RestFrame::Uv).unwrap();
    let n = NeoHookeanMembrane::new(&grid, sheet(), RestFrame::Uv).unwrap();
    let e = gather(&s, 0, &x);
    assert!(rel_diff(&ad_hessian(&n, 0, &e).2, &ad_hessian(&s, 0, &e).2) > 1e-3);
}

#[test]
fn baraff_witkin_matches_stvk_at_rest_only_without_poisson_coupling() {
    let mut r = rng(10);
    let grid = tilted_grid(Diagonal::Alternating, &mut r);
    let m0 = PlaneStress::new("test", 3e5, 0.0, 1e-3).unwrap();
    let d = rest_hessian_difference(
        &BaraffWitkinMembrane::new(&grid, m0).unwrap(),
        &StvkMembrane::new(&grid, m0, RestFrame::Uv).unwrap(),
        &grid,
    );
    assert!(d <= 1e-12, "nu = 0: relative difference {d:e}");
    let m3 = PlaneStress::new("test", 3e5, 0.3, 1e-3).unwrap();
    let d = rest_hessian_difference(
        &BaraffWitkinMembrane::new(&grid, m3).unwrap(),
        &StvkMembrane::new(&grid, m3, RestFrame::Uv).unwrap(),
        &grid,
    );
    println!("Baraff-Witkin vs StVK at rest, nu = 0.3: relative element Hessian difference {d:.3}");
    assert!(
        d > 0.05,
        "nu = 0.3 should differ (no Poisson coupling): {d:e}"
    );
}

// ---------------------------------------------------------------------------------------------------
// Discrete-shells membrane
// ---------------------------------------------------------------------------------------------------

/// The small-strain load cases the discrete-shells membrane is compared under: `(name, eps)`.
const LOAD_CASES: [(&str, [f64; 3]); 5] = [
    ("uniaxial x", [1.0, 0.0, 0.0]),
    ("uniaxial y", [0.0, 0.0, 1.0]),
    ("uniaxial 45 deg", [0.5, 0.5, 0.5]),
    ("shear xy", [0.0, 1.0, 0.0]),
    ("equibiaxial", [1.0, 0.0, 1.0]),
];

/// `E_a / E_b` under each homogeneous strain `F = I + 1e-4 eps` of [`LOAD_CASES`] (in the UV axes).
fn small_strain_ratios<A: ElementEnergy<3>, B: ElementEnergy<3>>(
    a: &A,
    b: &B,
    mesh: &TriMesh,
) -> [f64; 5] {
    LOAD_CASES.map(|(_, [e00, e01, e11])| {
        let d = 1e-4;
        let f0 = Matrix3x2::new(1.0 + d * e00, d * e01, d * e01, 1.0 + d * e11, 0.0, 0.0);
        let x = homogeneous(mesh, &f0);
        total_energy(a, &x) / total_energy(b, &x)
    })
}

#[test]
fn ds_membrane_matches_stvk_at_rest_on_equilateral_triangles() {
    let mut r = rng(11);
    let patch = equilateral_patch(3, 0.2, &mut r);
    for nu in [1.0 / 3.0, 0.45] {
        let m = PlaneStress::new("test", 1e6, nu, 1e-3).unwrap();
        let (k_l, k_a) = DsMaterial::matched_constants(m).unwrap();
        let (lambda_h, mu_h) = m.membrane_lame();
        assert_rel(k_l, 4.0 * mu_h, 1e-15, "k_L = 4 h mu");
        if nu > 0.34 {
            assert_rel(
                k_a,
                (lambda_h - mu_h) / 2.0,
                1e-12,
                "k_A = h (lambda* - mu)/2",
            );
        } else {
            assert!(k_a.abs() <= 1e-15 * mu_h, "k_A at nu = 1/3: {k_a:e}");
        }
        for frame in [RestFrame::Flattened, RestFrame::Uv] {
            let ds = DsMembrane::new(&patch, m, frame).unwrap();
            let stvk = StvkMembrane::new(&patch, m, frame).unwrap();
            let d = rest_hessian_difference(&ds, &stvk, &patch);
            assert!(
                d <= 1e-12,
                "nu = {nu}, {frame:?}: element Hessians differ by {d:e}"
            );
            let x = patch.positions();
            let dg = rel_diff(&global_hessian(&ds, x), &global_hessian(&stvk, x));
            assert!(dg <= 1e-12, "nu = {nu}: global Hessians differ by {dg:e}");
            for (ratio, (case, _)) in small_strain_ratios(&ds, &stvk, &patch)
                .iter()
                .zip(LOAD_CASES)
            {
                assert!(
                    (ratio - 1.0).abs() < 1e-3,
                    "nu = {nu}, {case}: DS/StVK = {ratio}"
                );
            }
        }
    }
}

#[test]
fn ds_membrane_differs_from_stvk_at_rest_on_right_triangles() {
    let mut r = rng(12);
    let m = PlaneStress::new("test", 1e6, 0.4, 1e-3).unwrap();
    for diagonal in [Diagonal::IJ, Diagonal::Alternating, Diagonal::Crossed] {
        let grid = tilted_grid(diagonal, &mut r);
        let ds = DsMembrane::new(&grid, m, RestFrame::Flattened).unwrap();
        let stvk = StvkMembrane::new(&grid, m, RestFrame::Flattened).unwrap();
        let element = rest_hessian_difference(&ds, &stvk, &grid);
        let x = grid.positions();
        let (hd, hs) = (global_hessian(&ds, x), global_hessian(&stvk, x));
        let global = (&hd - &hs).norm() / hs.norm();
        println!(
            "DS vs StVK at rest, nu = 0.4, {diagonal:?} grid: element Hessians differ by {element:.3} \
             (max norm), global Hessian by {global:.3} (Frobenius)"
        );
        assert!(
            element > 0.05 && global > 0.05,
            "{diagonal:?}: {element} {global}"
        );
        let ratios = small_strain_ratios(&ds, &stvk, &grid);
        let cases: Vec<String> = ratios
            .iter()
            .zip(LOAD_CASES)
            .map(|(r, (case, _))| format!("{case} {r:.3}"))
            .collect();
        println!(
            "  energy DS/StVK under small homogeneous strain: {}",
            cases.join(", ")
        );
        assert!(ratios.iter().any(|r| (r - 1.0).abs() > 0.05), "{cases:?}");
    }
}

#[test]
fn ds_membrane_is_the_per_edge_sum_with_area_share_weights() {
    // Independent evaluation of the documented per-edge form on a perturbed mesh.
    let mut r = rng(13);
    let (k_l, k_a) = (7.0, 3.0);
    for mesh in [
        Sphere::new(0.5, 1).build().unwrap(),
        tilted_grid(Diagonal::Alternating, &mut r),
    ] {
        let x = perturbed(&mesh, 0.25, &mut r);
        let rest = mesh.positions();
        let edges = mesh.edges();
        let mut expected = 0.0;
        for (e, &[a, b]) in edges.vertices().iter().enumerate() {
            let w: f64 = edges.faces()[e]
                .iter()
                .filter(|&&f| f != drape_mesh::NO_FACE)
                .map(|&f| mesh.triangle_area(f as usize) / 3.0)
                .sum();
            let (a, b) = (a as usize, b as usize);
            let ratio = (x[a] - x[b]).norm() / (rest[a] - rest[b]).norm();
            expected += k_l * (1.0 - ratio).powi(2) * w;
        }
        for (t, tri) in mesh.triangles().iter().enumerate() {
            let [p, q, s] = tri.map(|v| x[v as usize]);
            let area = (q - p).cross(&(s - p)).norm() / 2.0;
            let rest_area = mesh.triangle_area(t);
            expected += k_a * (1.0 - area / rest_area).powi(2) * rest_area;
        }
        let ds = DsMembrane::from_constants(&mesh, k_l, k_a, RestFrame::Flattened).unwrap();
        assert_rel(total_energy(&ds, &x), expected, 1e-12, "per-edge form");
    }
}

#[test]
fn ds_membrane_rejects_poisson_ratios_below_one_third() {
    let grid = Grid::new([2, 2], [1.0, 1.0]).build().unwrap();
    let m = PlaneStress::new("test", 1e6, 0.3, 1e-3).unwrap();
    let err = DsMembrane::new(&grid, m, RestFrame::Flattened).unwrap_err();
    match &err {
        EnergyError::InvalidParameter {
            term, parameter, ..
        } => assert_eq!((*term, *parameter), ("ds_membrane", "poisson")),
        other => panic!("wrong error {other:?}"),
    }
    let message = err.to_string();
    for hint in ["1/3", "stvk", "neo_hookean", "k_a"] {
        assert!(message.contains(hint), "message lacks {hint:?}: {message}");
    }
    assert!(DsMembrane::from_constants(&grid, 1.0, -0.1, RestFrame::Flattened).is_err());
    assert!(DsMembrane::from_constants(&grid, f64::NAN, 0.1, RestFrame::Flattened).is_err());
}

// ---------------------------------------------------------------------------------------------------
// Neo-Hookean collapse
// ---------------------------------------------------------------------------------------------------

#[test]
fn neo_hookean_energy_grows_to_infinity_as_a_triangle_collapses_and_is_never_nan() {
    let mesh = TriMesh::new(
        vec![
            Vector3::zeros(),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let nh = NeoHookeanMembrane::new(&mesh, sheet(), RestFrame::Flattened).unwrap();
    // x2 = (0.5, j, 0): J = j exactly (rest area 1/2, current area j/2).
    let at = |j: f64| {
        [
            Vector3::zeros(),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.5, j, 0.0),
        ]
    };
    let mut previous = nh.element_energy(0, &at(0.5));
    for k in 1..=49 {
        let j = 10f64.powi(-k);
        let x = at(j);
        let (value, g, h) = ad_hessian(&nh, 0, &x);
        assert!(
            value.is_finite() && value > previous,
            "J = {j:e}: {value:e}"
        );
        assert!(
            g.iter().chain(h.iter()).all(|v| v.is_finite()),
            "J = {j:e}: AD derivatives not finite"
        );
        // A reflected triangle is the same triangle rotated: same energy.
        assert_rel(nh.element_energy(0, &at(-j)), value, 1e-12, "mirror image");
        previous = value;
    }
    for j in [0.0, 1e-60, -1e-60] {
        let (value, g, h) = ad_hessian(&nh, 0, &at(j));
        assert_eq!(value, f64::INFINITY, "J = {j:e}");
        assert!(
            g.iter().chain(h.iter()).all(|v| !v.is_nan()),
            "J = {j:e}: NaN derivative"
        );
    }
    // Fully collapsed to a point: still +inf.
    assert_eq!(
        nh.element_energy(0, &[Vector3::<f64>::zeros(); 3]),
        f64::INFINITY
    );
}

// ---------------------------------------------------------------------------------------------------
// Parameters and construction
// ---------------------------------------------------------------------------------------------------

#[test]
fn explicit_constants_are_validated_with_the_parameter_named() {
    let named = |r: Result<_, EnergyError>| match r {
        Err(EnergyError::InvalidParameter { parameter, .. }) => parameter,
        other => panic!("expected InvalidParameter, got {other:?}"),
    };
    assert_eq!(named(Stvk::from_lame(-1.0, 1.0).map(|_| ())), "lambda_h");
    assert_eq!(named(Stvk::from_lame(1.0, 0.0).map(|_| ())), "mu_h");
    assert_eq!(
        named(NeoHookean::from_lame(1.0, f64::INFINITY).map(|_| ())),
        "mu_h"
    );
    assert_eq!(
        named(BaraffWitkin::from_stiffness(1.0, -2.0, 1.0).map(|_| ())),
        "k_v"
    );
    assert_eq!(
        named(
            BaraffWitkin::from_stiffness(1.0, 1.0, 1.0)
                .unwrap()
                .with_rest_stretch(1.0, 0.0)
                .map(|_| ())
        ),
        "b_v"
    );
    let grid = Grid::new([1, 1], [1.0, 1.0]).build().unwrap();
    let rest = drape_energy::triangle_rest(&grid, RestFrame::Uv, "stvk").unwrap();
    let law = Stvk::from_lame(1.0, 1.0).unwrap();
    assert!(matches!(
        Membrane::from_parts(vec![[0, 1, 3]], rest.clone(), law),
        Err(EnergyError::MissingData { .. })
    ));
    let mut broken = rest.clone();
    broken[1].area = 0.0;
    assert!(matches!(
        Membrane::from_parts(grid.triangles().to_vec(), broken, law),
        Err(EnergyError::InvalidRest { element: 1, .. })
    ));
    // A law with per-element data built for another mesh is caught, not indexed out of bounds later.
    let other = Grid::new([2, 1], [1.0, 1.0]).build().unwrap();
    let dms =
        drape_energy::rest_edge_matrices(&other, RestFrame::Flattened, "ds_membrane").unwrap();
    let ds = DsMaterial::new(1.0, 1.0, &dms).unwrap();
    assert!(matches!(
        Membrane::from_material(&grid, RestFrame::Flattened, ds),
        Err(EnergyError::MissingData { .. })
    ));
    let m = StvkMembrane::from_lame(&grid, 2.0, 3.0, RestFrame::Uv).unwrap();
    assert_eq!((m.material().lambda_h, m.material().mu_h), (2.0, 3.0));
    assert_eq!(m.rest(), &rest[..]);
}

#[test]
fn flattened_rest_data_matches_the_3d_triangle() {
    let ball = Sphere::new(1.3, 1).build().unwrap();
    let rest = drape_energy::triangle_rest(&ball, RestFrame::Flattened, "stvk").unwrap();
    for (t, r) in rest.iter().enumerate() {
        assert_rel(r.area, ball.triangle_area(t), 1e-13, "flattened area");
        let dm = r.dm_inv.try_inverse().unwrap();
        let x = ball.triangle_positions(t);
        // Edge lengths and the angle at vertex 0 are preserved.
        assert_rel(dm.column(0).norm(), (x[1] - x[0]).norm(), 1e-13, "edge 01");
        assert_rel(dm.column(1).norm(), (x[2] - x[0]).norm(), 1e-13, "edge 02");
        assert_rel(
            dm.column(0).dot(&dm.column(1)),
            (x[1] - x[0]).dot(&(x[2] - x[0])),
            1e-12,
            "angle at 0",
        );
        assert!(dm.determinant() > 0.0, "counter-clockwise in its own plane");
    }
}
