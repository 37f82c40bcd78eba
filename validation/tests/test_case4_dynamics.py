"""Case 4: observed orders of the time integrators on a hanging cloth (see cases/case4.py)."""

import numpy as np
import pytest

from cases import case4

RANGE = {1.0: (0.8, 1.2), 2.0: (1.7, 2.3)}


@pytest.fixture(scope="module")
def result(drape):
    return case4.study()


@pytest.mark.parametrize("kind", case4.INTEGRATORS)
def test_observed_order(result, kind):
    r = result["runs"][kind]
    lo, hi = RANGE[case4.EXPECTED_ORDER[kind]]
    assert lo <= r["fitted_order"] <= hi, (
        f"{kind}: fitted order {r['fitted_order']:.3f} over the finest {case4.FIT_LEVELS} levels "
        f"not in [{lo}, {hi}]; errors {r['error']}, successive orders {r['orders']}"
    )


@pytest.mark.parametrize("kind", case4.INTEGRATORS)
def test_error_falls_at_every_refinement(result, kind):
    err = result["runs"][kind]["error"]
    assert np.all(err[1:] < err[:-1]), f"{kind}: errors {err} do not fall monotonically"


def test_reference_is_much_finer_than_the_runs(result):
    # The Richardson correction is the error estimate of the finer un-extrapolated BDF2 run; the
    # extrapolated reference is more accurate still. It must be well below the smallest error measured,
    # or the finest orders would measure the reference.
    smallest = min(r["error"].min() for r in result["runs"].values())
    assert result["reference_correction"] < 0.1 * smallest


def test_symplectic_euler_levels_are_below_the_critical_step(result):
    assert case4.T / case4.LEVELS[0] < result["critical_dt"]
