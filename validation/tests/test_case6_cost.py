"""Case 6 at its smallest size: drape and scikit-fem answer the same problems (timings are printed by
validation/bench/cost.py, never asserted)."""

import pytest

from cases import case6


@pytest.fixture(scope="module")
def membrane(drape):
    nx, ny = case6.MEMBRANE_SIZES[0]
    return case6.membrane_row(nx, ny)


@pytest.fixture(scope="module")
def membrane_stvk(drape):
    nx, ny = case6.MEMBRANE_SIZES[0]
    return case6.membrane_stvk_row(nx, ny)


@pytest.fixture(scope="module")
def plate(drape):
    return case6.plate_row(case6.PLATE_SIZES[0])


def test_linear_membrane_answers_agree_to_round_off(membrane):
    # same discretisation (P1 on the identical mesh) and one linear solve each: only round-off remains
    assert membrane["difference"] < 1e-10, membrane


def test_linear_membrane_is_one_solve_and_its_timings_are_recorded(membrane):
    for code in ("skfem", "drape"):
        t = membrane[code]
        assert t["total"] > 0 and all(v >= 0 for v in t.values()), (code, t)
    assert membrane["drape"]["newton"] == 1  # linear = true: one solve with the tangent at rest


def test_stvk_membrane_answers_agree_to_the_solver_tolerance(membrane_stvk):
    # the same energy on the same mesh; the finite load is far from linear (case 1: about 4%)
    assert membrane_stvk["difference"] < 1e-8, membrane_stvk


def test_stvk_membrane_newton_on_the_exact_tangent_needs_no_more_iterations_than_skfem(membrane_stvk):
    # the plane problem's exact tangent (projection = "none"): Newton converges quadratically, as
    # scikit-fem's does; a projected tangent (case 1's 3D sheet) needed more (docs/performance.md)
    assert membrane_stvk["drape"]["newton"] <= membrane_stvk["skfem"]["newton"], membrane_stvk


def test_plate_morley_matches_navier(plate):
    assert abs(plate["coef_morley"] / plate["navier"] - 1) < 0.02, plate


def test_plate_drape_best_model_within_its_known_discretisation_error(plate):
    # case 2: drape's hinge on crossed grids lands about 20% above the Kirchhoff plate; a 10% error in
    # the bending stiffness moves the coefficient by 10%, which this band still brackets only with the
    # pattern error, so it checks agreement in magnitude, not accuracy (case 2 does that).
    assert 0.0 < plate["coef_drape"] / plate["coef_morley"] - 1 < 0.35, plate


def test_the_3d_sheet_with_the_out_of_plane_projection_converges_like_the_plane_problem(drape):
    # case 1's 3D sheet (StVK + hinge): `out-of-plane` keeps each triangle's in-plane tangent exact, so
    # Newton converges as on the plane problem; `abs` also projects the compressed in-plane blocks
    nx, ny = case6.MEMBRANE_SIZES[0]
    oop = case6.sheet_3d_row(nx, ny, "out-of-plane")
    abs_ = case6.sheet_3d_row(nx, ny, "abs")
    assert oop["difference"] < 1e-8 and abs_["difference"] < 1e-8, (oop, abs_)
    assert oop["out_of_plane"] <= 1e-12, oop
    assert oop["drape"]["newton"] <= 5 < abs_["drape"]["newton"], (oop, abs_)
