"""Case 3: cantilever strip (validation/cases/case3.py) against Euler-Bernoulli, Morley and the elastica.

Asserted: the references agree with each other (elastica -> Euler-Bernoulli at small load, Morley with the
Kirchhoff density -> Euler-Bernoulli); drape's `ij` strip converges (error decreasing, first order) to the
Morley solution of the `ij` hinge density of docs/bending.md, 23% more flexible than Euler-Bernoulli (a
10% error in the bending constant fails); the `crossed` strip is within 5% of Euler-Bernoulli; at large
deflection (q L^3 / D = 3, tip 1/3 of L) drape matches the elastica with the strip's effective EI to 1.5%,
the error decreasing under refinement on `crossed`.
"""

import numpy as np
import pytest

from cases import case3


@pytest.fixture(scope="module")
def res(drape):
    return case3.study()


def drape_rows(res, pattern):
    return [d for d in res["drape"] if d["pattern"] == pattern]


def morley(res, density):
    return [m["ratio"] for m in res["morley"] if m["density"] == density]


def test_elastica_reduces_to_euler_bernoulli():
    lam = 1e-4
    assert abs(case3.elastica(lam) / (-lam / 8) - 1) < 1e-6
    # large deflection: stiffer than linear theory, and the classic value 0.3396 L at lambda = 3
    assert 0.33 < -case3.elastica(3.0) < 0.35


def test_morley_kirchhoff_is_euler_bernoulli_for_nu_zero(res):
    r = np.array(morley(res, "kirchhoff"))
    assert np.all(np.diff(np.abs(r - 1)) < 0)
    assert abs(r[-1] - 1) < 1e-3


def test_ij_strip_converges_to_the_ij_hinge_plate(res):
    target = morley(res, "hinge-ij")[-1]
    rows = drape_rows(res, "ij")
    err = np.array([abs(d["ratio_eb"] / target - 1) for d in rows])
    assert np.all(np.diff(err) < 0), err
    order = np.log2(err[:-1] / err[1:])
    assert np.all((order > 0.7) & (order < 1.4)), order
    c = np.array([d["ratio_eb"] for d in rows])
    d1, d2 = c[-2] - c[-3], c[-1] - c[-2]
    limit = c[-1] - d2**2 / (d2 - d1)  # Aitken extrapolation from the last three levels
    assert abs(limit / target - 1) < 1e-2, (limit, target)
    # and that is far from Euler-Bernoulli: the ij hinge strip is too flexible
    assert target > 1.15


def test_crossed_strip_is_close_to_euler_bernoulli(res):
    for d in drape_rows(res, "crossed"):
        assert abs(d["ratio_eb"] - 1) < 5e-2, d


@pytest.mark.parametrize("pattern", case3.PATTERNS)
def test_large_deflection_matches_the_elastica(res, pattern):
    rows = drape_rows(res, pattern)
    for d in rows:
        assert abs(d["err_elastica_eff"]) < 1.5e-2, d
        assert d["large"] < 0.95 * case3.euler_bernoulli(case3.Q_LARGE) * d["ratio_eb"], "geometrically nonlinear"
    if pattern == "crossed":
        err = np.abs([d["err_elastica_eff"] for d in rows])
        assert np.all(np.diff(err) < 0), err
