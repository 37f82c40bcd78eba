"""Case 9: the midedge-director shell (`midedge-bending` + `stvk`) on the pinched cylinder and the pinched
hemisphere (validation/cases/case9_shells.py; the finest levels are in docs/shells.md).

What is claimed, on meshes small enough for a test (whole structures of 512 .. 16,384 faces):
* the meshes are the mirrored octant (quarter) grids, outward, with the three (two) mirror symmetries;
* the cylinder converges from above towards the published value; the hemisphere is within 2% at n = 32;
* the geometric nonlinearity at the published loads is what it is (cylinder: none; hemisphere: < 1%);
* symmetry planes held by `[[pin]] components` act as hinges (why case 9 solves whole structures);
* the constant-strain membrane does not lock on the hemisphere over a decade of t/R.

Measured figures are quoted in each test; tolerances leave room for round-off, not for a different answer.
"""

import numpy as np
import pytest

from cases import case9_shells as c9


def ratio(model, n, **kw):
    problem = c9.HEMISPHERE if model.startswith("hemisphere") else c9.CYLINDER
    return c9.linear(model, n, **kw)["u_per_load"] * problem.load / problem.reference


def orders_against(values, levels, limit=1.0):
    err = np.abs(np.asarray(values) - limit)
    return np.log(err[:-1] / err[1:]) / np.log(np.asarray(levels[1:]) / np.asarray(levels[:-1]))


# --- meshes --------------------------------------------------------------------------------------------------


def normals(p, t):
    n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def triangle_set(p, t, key=lambda q: q):
    lookup = {tuple(np.round(q, 9)): k for k, q in enumerate(p)}
    return {frozenset(lookup[tuple(np.round(key(p[v]), 9) + 0.0)] for v in tri) for tri in t.tolist()}


@pytest.mark.parametrize("mesh,mirrors", [
    (c9.cylinder_mesh, ((-1, 1, 1), (1, -1, 1), (1, 1, -1))),
    (c9.hemisphere_mesh, ((-1, 1, 1), (1, -1, 1))),
])
def test_whole_meshes_have_the_mirror_symmetries_and_outward_normals(mesh, mirrors):
    p, t = mesh(6)
    assert len(np.unique(np.round(p, 9), axis=0)) == len(p)
    centre = np.zeros(3) if mesh is c9.hemisphere_mesh else None
    radial = p - (centre if centre is not None else np.column_stack([0 * p[:, 0], 0 * p[:, 1], p[:, 2]]))
    mid = (radial[t[:, 0]] + radial[t[:, 1]] + radial[t[:, 2]]) / 3
    assert np.all(np.sum(normals(p, t) * mid, axis=1) > 0), "every triangle faces outward"
    original = triangle_set(p, t)
    for m in mirrors:
        assert triangle_set(p, t, key=lambda q, m=m: q * np.array(m)) == original, f"mirror {m}"


@pytest.mark.parametrize("whole,part", [
    (c9.cylinder_mesh, c9.cylinder_octant_mesh), (c9.hemisphere_mesh, c9.hemisphere_quarter_mesh),
])
def test_the_symmetry_model_is_the_restriction_of_the_whole_mesh(whole, part):
    (P, T), (p, t) = whole(6), part(6)
    lookup = {tuple(np.round(q, 9)): k for k, q in enumerate(P)}
    image = np.array([lookup[tuple(np.round(q, 9))] for q in p])
    index = {frozenset(tri): k for k, tri in enumerate(T.tolist())}
    faces = [index.get(frozenset(image[tri].tolist())) for tri in t]
    assert None not in faces, "every triangle of the symmetry model is a triangle of the whole mesh"
    assert np.allclose(normals(p, t), normals(P, T)[faces]), "and faces the same way"


def test_series_reproduces_the_published_cylinder_value_to_the_shell_theory_difference():
    # Sanders-Koiter 1.80493e-5 against Lindberg et al.'s 1.8248e-5: -1.1%, the order of t/R = 1%.
    u = c9.cylinder_series(c9.CYLINDER.thickness)
    assert abs(u / c9.CYLINDER.reference - 1) < 0.015, u


# --- convergence ---------------------------------------------------------------------------------------------


def test_cylinder_converges_from_above_towards_the_published_value(drape):
    # Measured: 1.2606 (n = 16), 1.1131 (n = 32); order 1.20 against 1.8248e-5 (docs/shells.md: 1.0621 at
    # n = 48, 1.0213 at n = 96; Richardson limit of n = 24, 48, 96: 0.995).
    levels = (16, 32)
    r = [ratio("cylinder", n) for n in levels]
    assert all(x > 1 for x in r), f"from above: {r}"
    assert r[1] < r[0] and r[1] < 1.12, f"error decreasing and below 12% at n = 32: {r}"
    order = orders_against(r, levels)[0]
    assert order > 1.1, f"observed order {order:.2f} between n = 16 and 32 ({r})"


def test_hemisphere_is_within_two_percent_at_n32_and_converges(drape):
    # Measured: 1.0642, 1.0249, 1.0123 (n = 8, 16, 32); successive-difference order 1.64; against 0.0924
    # the orders are 1.37 and 1.02 (the discrete limit is about 0.0935, not 0.0924).
    levels = (8, 16, 32)
    r = [ratio("hemisphere", n) for n in levels]
    assert abs(r[-1] - 1) < 0.02, f"n = 32: {r[-1]:.4f} x 0.0924"
    assert r[0] > r[1] > r[2] > 1, f"monotone from above: {r}"
    d = np.abs(np.diff(r))
    order = np.log(d[0] / d[1]) / np.log(2)
    assert order > 1.4, f"successive-difference order {order:.2f} ({r})"


# --- nonlinear -----------------------------------------------------------------------------------------------


def test_hemisphere_nonlinear_answer_at_the_full_load_is_within_one_percent_of_the_linear_one(drape):
    # Measured at n = 16: linear 0.094699, nonlinear 0.094137 (-0.59%); the inward load's point moves
    # 0.095172 (+0.50%).
    n = 16
    lin = c9.linear("hemisphere", n)["u_per_load"] * c9.HEMISPHERE.load
    nl = c9.nonlinear("hemisphere", n)
    effect = nl.u / lin - 1
    assert -0.01 < effect < -0.002, f"nonlinear / linear - 1 = {effect:+.4f}"
    inward = -nl.result.displacement[n, 1]
    assert inward > nl.u, "the inward-loaded point moves more than the outward one"


def test_cylinder_at_the_unit_load_is_linear_to_drapes_round_off_floor(drape):
    # Measured at n = 8: nonlinear / linear - 1 = -2.5e-5 (Newton stops after its first iteration).
    n = 8
    lin = c9.linear("cylinder", n)["u_per_load"]
    nl = c9.nonlinear("cylinder", n)
    assert abs(nl.u / lin - 1) < 1e-4, (nl.u, lin)


# --- what drape cannot do, and locking -----------------------------------------------------------------------


def test_symmetry_planes_as_component_pins_are_hinges(drape):
    # Measured at n = 8: octant 2.2491 vs whole tube 1.2902; quarter hemisphere 1.2879 vs whole 1.0642.
    n = 8
    octant, tube = ratio("cylinder_octant", n), ratio("cylinder", n)
    quarter, hemisphere = ratio("hemisphere_quarter", n), ratio("hemisphere", n)
    assert octant > 1.5 * tube, (octant, tube)
    assert quarter > 1.1 * hemisphere, (quarter, hemisphere)


def test_symmetry_planes_as_symmetry_equal_the_whole(drape):
    # [[symmetry]] holds the rotation about the mirror planes' edges as well: the octant and the quarter are
    # then the whole structures' discrete problems. Measured at n = 8: 3e-9 (cylinder), 1e-13 (hemisphere).
    n = 8
    for part, whole in (("cylinder_octant_symmetry", "cylinder"), ("hemisphere_quarter_symmetry", "hemisphere")):
        a, b = ratio(part, n), ratio(whole, n)
        assert abs(a / b - 1) < 1e-6, (part, a, b)


def test_hemisphere_membrane_does_not_lock_over_a_decade_of_thickness(drape):
    # Measured at n = 8, load scaled by t^3: u (t/t0)^3 / 0.0924 = 1.0642 (t = 0.04) and 1.0639 (t = 0.004).
    rows = c9.thickness_sweep("hemisphere", (8,), thicknesses=(0.04, 0.004))
    thick, thin = (r["ratio"] for r in rows)
    assert abs(thin / thick - 1) < 0.01, (thick, thin)
