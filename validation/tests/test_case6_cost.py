"""Case 6 at its smallest size: drape and scikit-fem answer the same problems (timings are printed by
validation/bench/cost.py, never asserted)."""

import pytest

from cases import case6


@pytest.fixture(scope="module")
def membrane(drape):
    nx, ny = case6.MEMBRANE_SIZES[0]
    return case6.membrane_row(nx, ny)


@pytest.fixture(scope="module")
def plate(drape):
    return case6.plate_row(case6.PLATE_SIZES[0])


def test_membrane_answers_agree_to_round_off(membrane):
    # same discretisation (P1 on the identical mesh): only round-off and the O(s^2) linearisation term
    assert membrane["difference"] < 1e-8, membrane


def test_membrane_timings_are_recorded(membrane):
    for code in ("skfem", "drape"):
        t = membrane[code]
        assert t["total"] > 0 and all(v >= 0 for v in t.values()), (code, t)
    assert membrane["drape"]["newton"] >= 2  # two static solves, at least one Newton step each


def test_plate_morley_matches_navier(plate):
    assert abs(plate["coef_morley"] / plate["navier"] - 1) < 0.02, plate


def test_plate_drape_best_model_within_its_known_discretisation_error(plate):
    # case 2: drape's hinge on crossed grids lands about 20% above the Kirchhoff plate; a 10% error in
    # the bending stiffness moves the coefficient by 10%, which this band still brackets only with the
    # pattern error, so it checks agreement in magnitude, not accuracy (case 2 does that).
    assert 0.0 < plate["coef_drape"] / plate["coef_morley"] - 1 < 0.35, plate
