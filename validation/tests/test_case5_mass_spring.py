"""Case 5: FEM vs the mass-spring baseline under mesh refinement (see cases/case5.py)."""

import numpy as np
import pytest

from cases import case5


@pytest.fixture(scope="module")
def res(drape):
    return case5.study()


def test_fem_stretch_sag_converges(res):
    v = res["stretch"]["FEM StVK (lumped)"]
    ratios = case5.difference_ratios(v)
    assert np.all(ratios >= 2.0), f"FEM sags {v}: changes shrink by {ratios}, expected >= 2x per refinement"


def test_constant_vertex_mass_springs_sag_grows_with_resolution(res):
    v = res["stretch"]["springs (1 g per vertex)"]
    growth = v[1:] / v[:-1]
    assert np.all(growth > 2.5), f"constant-mass spring sags {v}: growth per refinement {growth}"


def test_lumped_springs_stretch_sag_barely_moves(res):
    # docs/springs.md's finding, re-measured here: a uniformly refined lattice keeps its in-plane stiffness.
    v = res["stretch"]["springs (lumped)"]
    assert abs(v[-1] / v[1] - 1.0) < 0.05, f"lumped spring sags {v}"


def test_fem_cantilever_converges(res):
    v = res["bend"]["FEM StVK + hinge"]
    ratios = case5.difference_ratios(v)
    assert np.all(ratios >= 1.6), f"FEM tip drops {v}: changes shrink by {ratios}"
    # the order of magnitude of Euler-Bernoulli, with the `ij` pattern's limit above it
    eb = case5.euler_bernoulli_tip()
    assert 0.9 * eb < v[-1] < 1.5 * eb, f"FEM tip {v[-1]} vs Euler-Bernoulli {eb}"


def test_bend_springs_lose_their_effect_under_refinement(res):
    with_bend = res["bend"]["springs, k_bend = 200 N/m"]
    free = res["bend"]["springs, no bend springs"]
    gap = free - with_bend
    assert np.all(gap > 0), f"bend springs should stiffen: {with_bend} vs {free}"
    assert np.all(gap[1:] < 0.75 * gap[:-1]), f"the bend springs' effect {gap} does not fade"
    # at the finest level the spring strip is within 2% of the bending-free lattice, 15x the FEM's drop
    assert gap[-1] < 0.02 * free[-1]
    assert with_bend[-1] > 10 * res["bend"]["FEM StVK + hinge"][-1]
