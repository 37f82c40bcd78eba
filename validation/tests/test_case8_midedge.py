"""Case 8: drape's `midedge-bending` (validation/cases/case8_midedge.py) against the Kirchhoff plate, the
Morley element and the elastica.

What holds, and is asserted:
* the references: the jittered mesh is seeded, valid and keeps the boundary and the centre; with zero
  jitter it is drape's `ij` grid vertex for vertex; Morley with drape's lumped load converges to the plate;
* the Morley identity: on drape's own mesh with drape's lumped load, drape's vertex deflections equal
  scikit-fem's Morley vertex values to 1e-6 of the largest deflection, simply supported, clamped and
  supported on two edges (two free), on every pattern at n = 8 and 16, and for the sin and angle
  formulations too (they share the flat Hessian);
  the check is sharp enough to see a 1e-5 change of D or the consistent instead of the lumped load, and
  its load is in the linear regime;
* convergence: observed order >= 1.8 between n = 8, 16, 32 on every pattern and support, and the centre
  deflection within 1% of the plate at n = 64;
* the cantilever at 80 x 8 (`ij`, `crossed`): Euler-Bernoulli and the elastica at K = 1 and 10 within 1%.
"""

import functools

import numpy as np
import pytest

from cases import case3
from cases import case8_midedge as c8


@functools.cache
def coef(n, pattern, support):
    return c8.centre_coef(c8.run_plate(n, pattern, support), support)


def rel_error(n, pattern, support):
    return abs(coef(n, pattern, support) / c8.exact(support) - 1)


# --- the references -----------------------------------------------------------------------------------------

def test_jittered_mesh_is_seeded_valid_and_keeps_the_boundary_and_centre():
    n = 16
    p, t = c8.jittered_mesh(n)
    q, _ = c8.jittered_mesh(n)
    assert np.array_equal(p, q), "seeded"
    grid, t0 = c8.jittered_mesh(n, amplitude=0.0)
    assert np.array_equal(t, t0)
    moved = np.abs(p - grid).max(axis=1)
    boundary = np.any((grid == 0) | (grid == 1), axis=1)
    centre = np.all(grid == 0.5, axis=1)
    assert np.all(moved[boundary | centre] == 0)
    assert moved.max() <= c8.JITTER / n and moved[~boundary & ~centre].min() > 0
    assert moved.max() > 0.9 * c8.JITTER / n, "the jitter uses its full range"
    assert np.all(c8.signed_areas(p, t) > 0)
    assert abs(c8.signed_areas(p, t).sum() - 1) < 1e-12


@pytest.mark.parametrize("support", c8.SUPPORTS)
def test_morley_with_drape_lumping_converges_to_the_plate(support):
    coefs = []
    for n in (16, 32):
        p, t = c8.jittered_mesh(n, amplitude=0.0)
        (centre,) = np.flatnonzero(np.all(p == 0.5, axis=1))
        coefs.append(c8.morley_vertices(p, t, support)[centre] * c8.rigidity(support))
    err = np.abs(np.array(coefs) / c8.exact(support) - 1)
    assert 1.9 < np.log2(err[0] / err[1]) < 2.1, err
    assert err[1] < 0.025


def test_zero_jitter_is_drapes_ij_grid(drape):
    r = c8.identity_run(8, "ij", "simply_supported")
    p, t = c8.jittered_mesh(8, amplitude=0.0)
    assert np.abs(r.rest[:, :2] - p).max() < 1e-15 and np.array_equal(r.triangles, t)
    j = c8.identity_run(8, "jittered", "simply_supported")
    p, t = c8.jittered_mesh(8)
    assert np.abs(j.rest[:, :2] - p).max() < 1e-15 and np.array_equal(j.triangles, t), "the OBJ, exactly"


# --- the Morley identity ------------------------------------------------------------------------------------

@pytest.mark.parametrize("n", c8.IDENTITY_LEVELS)
@pytest.mark.parametrize("pattern", c8.PATTERNS)
@pytest.mark.parametrize("support", c8.IDENTITY_SUPPORTS)
def test_vertex_deflections_are_morleys(drape, support, pattern, n):
    d = c8.identity(n, pattern, support)
    assert d["rel"] <= c8.IDENTITY_TOLERANCE, (
        f"max |w_drape - w_Morley| / max |w| = {d['rel']:.3e} at vertex {d['worst_vertex']} {d['worst_at']}; "
        f"centre: drape {d['coef_drape']:.8f}, Morley {d['w_morley'].max() * c8.rigidity(support):.8f}")


@pytest.mark.parametrize("pattern", ["ij", "jittered"])
@pytest.mark.parametrize("formulation", c8.FORMULATIONS[1:])
@pytest.mark.parametrize("support", c8.IDENTITY_SUPPORTS)
def test_every_formulation_linearises_to_morley(drape, support, formulation, pattern):
    d = c8.identity(8, pattern, support, formulation)
    assert d["rel"] <= c8.IDENTITY_TOLERANCE, d["rel"]


def test_the_identity_sees_a_small_stiffness_change_and_the_load_vector(drape):
    r = c8.identity_run(8, "jittered", "clamped")
    assert c8.compare_with_morley(r, "clamped")["rel"] <= c8.IDENTITY_TOLERANCE
    stiffer = c8.compare_with_morley(r, "clamped", stiffness_scale=1 + 1e-5)["rel"]
    assert 5e-6 < stiffer < 2e-5, stiffer
    consistent = c8.compare_with_morley(r, "clamped", load="consistent")["rel"]
    assert consistent > 1e-3, consistent


def test_the_identity_load_is_linear(drape):
    """w / q at Q / 100 (the identity's load) and at Q / 10 differ by the geometric nonlinearity at Q / 10; it
    scales as q^2, so at Q / 100 it is 100x smaller: below 1e-8 of w if the difference is below 1e-6.
    `crossed`, simply supported: the largest nonlinearity of the identity's cases (with the hinge)."""
    w = []
    for q in (c8.Q_IDENTITY, 10 * c8.Q_IDENTITY):
        r = c8.identity_run(8, "crossed", "simply_supported", q=q)
        w.append(-r.displacement[:, 2] / q)
    assert np.max(np.abs(w[0] - w[1])) / np.max(np.abs(w[0])) < 1e-6


# --- convergence to the plate -------------------------------------------------------------------------------

@pytest.mark.parametrize("pattern", c8.PATTERNS)
@pytest.mark.parametrize("support", c8.SUPPORTS)
def test_observed_order_is_at_least_1_8(drape, support, pattern):
    levels = (8, 16, 32)
    err = [rel_error(n, pattern, support) for n in levels]
    order = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    assert np.all(order >= c8.GOAL_ORDER), f"observed orders {order} (errors {err})"


@pytest.mark.parametrize("pattern", c8.PATTERNS)
@pytest.mark.parametrize("support", c8.SUPPORTS)
def test_centre_deflection_within_one_percent_at_64(drape, support, pattern):
    e = rel_error(64, pattern, support)
    assert e <= c8.GOAL_ERROR, f"n = 64: centre deflection off by {e:.3%}"


# --- the cantilever -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("pattern", c8.STRIP_PATTERNS)
def test_cantilever_small_load_is_euler_bernoulli(drape, pattern):
    w, _ = c8.strip_tip(*c8.STRIP_CELLS, pattern, case3.Q_SMALL, 1)
    assert abs(w / case3.euler_bernoulli(case3.Q_SMALL) - 1) <= 1e-2, w / case3.euler_bernoulli(case3.Q_SMALL)


@pytest.mark.parametrize("K", c8.STRIP_LOADS)
@pytest.mark.parametrize("pattern", c8.STRIP_PATTERNS)
def test_cantilever_large_deflection_is_the_elastica(drape, pattern, K):
    w, r = c8.strip_tip(*c8.STRIP_CELLS, pattern, K * case3.D / case3.L**3, c8.STRIP_LOAD_STEPS[K])
    ref = -case3.elastica(K) * case3.L
    assert abs(w / ref - 1) <= 1e-2, f"tip {w:.6f} m, elastica {ref:.6f} m"
