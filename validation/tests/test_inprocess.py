"""drapeval's two paths give the same bits: a scene run by the `drape` binary (final.vtu read back with
meshio) and the same scene solved in this process by the Python package `drape` (`drapeval.in_process()`,
which the notebooks of cases 1 and 2 use)."""

import numpy as np

import drapeval
from cases import case1, case2


def assert_same_bits(a, b):
    assert a.shape == b.shape
    assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), (
        f"largest difference {np.max(np.abs(a - b)):.3e}"
    )


def test_case1_membrane_in_process_equals_the_binary(drape):
    cli = case1.drape_run(8, 4, "ij", case1.G_FINITE)
    with drapeval.in_process():
        mine = case1.drape_run(8, 4, "ij", case1.G_FINITE)
    assert_same_bits(np.ascontiguousarray(mine.points), np.ascontiguousarray(cli.points))
    assert_same_bits(np.ascontiguousarray(mine.displacement), np.ascontiguousarray(cli.displacement))
    assert np.array_equal(mine.triangles, cli.triangles)
    assert mine.summary["newton"]["iterations_total"] == cli.summary["newton"]["iterations_total"]
    # and it moved: the load is not zero
    assert np.max(np.abs(mine.displacement)) > 1e-3


def test_case2_plate_in_process_equals_the_binary(drape):
    for bending in ("hinge", "quadratic-bending"):
        cli_coef, cli = case2.drape_plate(8, "alternating", bending, "simply_supported")
        with drapeval.in_process():
            coef, mine = case2.drape_plate(8, "alternating", bending, "simply_supported")
        assert coef == cli_coef and coef > 0
        assert_same_bits(np.ascontiguousarray(mine.points), np.ascontiguousarray(cli.points))


def test_in_process_is_only_inside_the_block():
    with drapeval.in_process():
        assert drapeval._in_process()
    assert not drapeval._in_process()
