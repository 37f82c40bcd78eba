"""Case 1: drape's StVK membrane against scikit-fem P1 on the identical mesh (validation/cases/case1.py).

Linearised (central difference in the load scale) drape must equal P1 linear elasticity to 1e-8 relative,
and at a finite load (strain of a few percent) drape must equal a StVK Newton solve in scikit-fem to 1e-6.
Both would fail for a wrong Lame constant (plane strain instead of plane stress changes lambda by 7%), a
consistent instead of lumped load, or any drape force error above round-off.
"""

import pytest

from cases import case1


@pytest.mark.parametrize("diagonal", ["ij", "alternating"])
@pytest.mark.parametrize("cells", [(6, 3), (16, 8)])
def test_membrane_matches_skfem(drape, cells, diagonal):
    r = case1.compare(*cells, diagonal)
    assert r["err_linear"] < 1e-8, f"linearised drape vs P1: {r['err_linear']:.3e}"
    assert r["err_finite"] < 1e-6, f"StVK drape vs skfem Newton: {r['err_finite']:.3e}"
    # the finite case is truly nonlinear (else the finite comparison would repeat the linear one)
    assert r["nonlinear_effect"] > 1e-2
    assert r["strain"] > 5e-3
    # the sheet stayed in its plane
    assert r["out_of_plane"] < 1e-12


def test_reference_is_sensitive_to_the_constants(drape):
    """The 1e-8 tolerance separates the right model from a 1% wrong one: scaling mu by 1.01 in the
    reference moves it far beyond the tolerance."""
    import numpy as np

    r = case1.compare(6, 3, "ij")
    fem = case1.Skfem(r["points"], r["triangles"])
    from skfem import asm
    from skfem.models.elasticity import linear_elasticity

    fem.K = asm(linear_elasticity(case1.LAM, 1.01 * case1.MU), fem.basis)
    wrong = fem.linear(1.0)
    rel = np.max(np.abs(r["u_lin"] - wrong)) / np.max(np.abs(wrong))
    assert rel > 1e-3
