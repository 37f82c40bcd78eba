"""Case 7: the issue's three stability claims on the `drape stability` tables (see cases/case7_stability.py)."""

import math

import pytest

from cases import case7_stability as case7


@pytest.fixture(scope="module", params=list(case7.STUDIES))
def study(request, drape):
    return case7.study(request.param)


def test_the_sweep_covers_six_decades_of_stiffness_and_four_of_dt(study):
    p = study["parameters"]
    assert math.log10(max(p["stiffness"]) / min(p["stiffness"])) >= 6
    assert math.log10(max(p["dt"]) / min(p["dt"])) >= 4
    names = set(p["integrators"])
    assert set(case7.IMPLICIT) <= names
    if p["bisect"]:
        assert {"forward-euler", "symplectic-euler"} <= names
    if p["axis"] == "spring-k" and p["bisect"]:
        assert "baseline" in names
    assert len(study["cells"]) == len(p["stiffness"]) * len(p["dt"]) * len(names)


def test_symplectic_critical_dt_is_two_over_omega_max(study):
    """Claim 1: drape's symplectic Euler and the baseline's, at every stiffness, within 10%."""
    if not study["parameters"]["bisect"]:
        pytest.skip("an implicit-only study")
    rows = [r for r in case7.critical_rows(study) if r["integrator"] in ("symplectic-euler", "baseline")]
    assert rows
    for r in rows:
        assert r["measured"] is not None, f"no bracket found: {r}"
        assert abs(r["ratio"] - 1.0) <= case7.TOLERANCE, (
            f"{r['integrator']} at {r['stiffness']:.0e}: measured {r['measured']:.4e} s vs 2/omega_max "
            f"{r['estimate']:.4e} s (ratio {r['ratio']:.4f})"
        )


@pytest.mark.parametrize("integrator", ["symplectic-euler", "baseline"])
def test_critical_dt_scales_as_inverse_sqrt_stiffness(study, integrator):
    if integrator not in study["parameters"]["integrators"]:
        pytest.skip(f"no {integrator} in this study")
    assert abs(case7.slope(study, integrator) + 0.5) <= 0.02


def test_the_map_agrees_with_the_measured_critical_dt(study):
    """Every explicit cell below the measured critical dt is stable and every cell above it unstable."""
    for r in case7.critical_rows(study):
        for c in case7.cells(study, r["integrator"]):
            if c["stiffness"] != r["stiffness"]:
                continue
            if c["dt"] <= r["measured"]:
                assert c["status"] == "stable", c
            elif c["dt"] >= r["unstable_at"]:
                assert c["status"] == "unstable", c


def test_implicit_integrators_never_blow_up(study):
    """Claim 2: no backward Euler or BDF2 cell is unstable (nor Baraff-Witkin with its default, clamped
    Hessian), and every failure is reported with its residual or message."""
    raw = "projection = \"none\"" in study["scene_echo"]
    guaranteed = ("backward-euler", "bdf2") if raw else ("backward-euler", "bdf2", "baraff-witkin")
    for c in study["cells"]:
        if c["integrator"] in guaranteed:
            assert c["status"] != "unstable", c
        if c["status"] == "failed":
            assert (c["nonconverged_steps"] > 0 and c["max_residual"] > 0) or "failed" in c["reason"], c
        else:
            assert c["nonconverged_steps"] == 0, c


def test_backward_euler_never_gains_energy_without_external_work():
    """Claim 3, on the membrane (no gravity, no drag, no wind): every converged step lowers the energy, up
    to Newton's force-balance tolerance times the energy scale."""
    s = case7.study("membrane")
    assert s["parameters"]["integrators"].count("backward-euler") == 1
    checked = 0
    for c in case7.cells(s, "backward-euler"):
        if c["status"] != "stable":
            continue
        assert c["max_step_gain_rel"] <= case7.ENERGY_GAIN, c
        assert c["energy_drift"] <= case7.ENERGY_GAIN, c
        checked += 1
    assert checked >= len(s["cells"]) // 5 * 0.8
