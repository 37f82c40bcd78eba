"""Case 2: Kirchhoff plate (validation/cases/case2.py): references, and what drape's bending models converge to.

What holds, and is asserted:
* the Navier series gives the classical 0.00406235 q a^4 / D; scikit-fem's Morley element converges to it
  (and to the clamped 0.00126532) at order 2;
* drape's hinge and quadratic bending on `ij` grids converge to the anisotropic plate whose energy density
  docs/bending.md derives for the hinge on `ij`, `3 k [(C12 + C22)^2 + (C11 + C12)^2 + 4 C12^2]`,
  solved independently here with Morley: the extrapolated limits agree to 1% (a 10% error in k fails);
* no grid pattern converges to the Kirchhoff plate: the simply supported limits are 10-45% off (the
  Gaussian-curvature term of the hinge energy is wrong, docs/bending.md), the clamped limits 5-26% off. The
  best clamped pattern (`alternating`) is within 3% at n = 64.
"""

import numpy as np
import pytest

from cases import case2


@pytest.fixture(scope="module")
def rows(drape):
    return case2.study()


def find(rows, support, model, pattern="ij"):
    (r,) = [r for r in rows if (r["support"], r["model"], r["pattern"]) == (support, model, pattern)]
    return r


def test_navier_series_is_the_classical_value():
    c = case2.navier_centre()
    assert abs(c - 0.00406235) / c < 2e-6
    assert abs(case2.navier_centre(terms=50) - c) / c < 1e-7, "the series has converged"


@pytest.mark.parametrize("support", ["simply_supported", "clamped"])
def test_morley_converges_at_order_two(rows, support):
    r = find(rows, support, "Morley (skfem)")
    assert 1.8 < r["order"][-1] < 2.2, r["order"]
    assert r["err"][-1] < 1e-2
    assert abs(r["limit"] / case2.exact(support) - 1) < 1e-3


@pytest.mark.parametrize(
    "support,model",
    [("simply_supported", "hinge"), ("simply_supported", "quadratic-bending"), ("clamped", "hinge")],
)
def test_ij_limit_is_the_anisotropic_plate_of_the_analysis(rows, support, model):
    drape = find(rows, support, model)
    theory = find(rows, support, "Morley, hinge-ij limit density")
    assert np.isfinite(drape["limit"]) and np.isfinite(theory["limit"])
    assert abs(drape["limit"] / theory["limit"] - 1) < 1e-2, (drape["limit"], theory["limit"])
    # and that plate is not the Kirchhoff plate
    assert abs(theory["limit"] / case2.exact(support) - 1) > 0.2


@pytest.mark.parametrize("pattern", case2.PATTERNS)
@pytest.mark.parametrize("model", ["hinge", "quadratic-bending"])
def test_simply_supported_converges_to_a_wrong_limit(rows, model, pattern):
    r = find(rows, "simply_supported", model, pattern)
    assert r["self_order"][-1] > 1.4, "converges (towards its own limit)"
    assert abs(r["limit"] / case2.exact("simply_supported") - 1) > 0.1, "but not to the Kirchhoff plate"


def test_clamped_best_pattern(rows):
    r = find(rows, "clamped", "hinge", "alternating")
    assert r["err"][-1] < 3e-2, r["err"]
    assert np.all(np.diff(r["err"]) < 0), "error decreases over n = 8..64"
    assert 0.8 < r["self_order"][-1] < 1.3, "first order towards its limit (the ghost-hinge clamp)"
    for pattern in case2.PATTERNS:
        limit = find(rows, "clamped", "hinge", pattern)["limit"]
        assert abs(limit / case2.exact("clamped") - 1) > 0.03, f"{pattern}: does not converge to the plate"


def test_a_ten_percent_stiffness_error_is_caught(rows):
    """The same `ij` study with k = 1.1 D/6 (explicit `stiffness`) misses the predicted limit by ~9%,
    far outside the 1% of test_ij_limit_is_the_anisotropic_plate_of_the_analysis."""
    import drapeval

    coef = []
    for n in (16, 32, 64):
        text = drapeval.scene_text("plate_simply_supported.toml", nx=n, diagonal="ij", bending="hinge", gravity=-case2.Q)
        nominal = 'kind = "hinge"\nyoung = 1.0e6\npoisson = 0.3\nthickness = 0.01'
        assert text.count(nominal) == 1
        text = text.replace(nominal, f'kind = "hinge"\nstiffness = {1.1 * case2.D / 6!r}')
        r = drapeval.run_scene(text)
        (i,) = np.flatnonzero(np.all(np.abs(r.rest[:, :2] - 0.5) < 1e-12, axis=1))
        coef.append(-r.displacement[i, 2] * case2.D / case2.Q)
    theory = find(rows, "simply_supported", "Morley, hinge-ij limit density")["limit"]
    assert abs(case2._richardson(np.array(coef)) / theory - 1) > 5e-2
