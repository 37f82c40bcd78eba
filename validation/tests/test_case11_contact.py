"""Case 11: contact with obstacles (validation/cases/case11_contact.py; docs/contact.md has the figures of
the finer runs and validation/notebooks/11_contact.py draws them).

What is claimed, on scenes small enough for a test:
* drape's barrier energy, gradient and exact Hessian equal ipctk 1.6.1's `BarrierPotential` to 1e-10
  relative on random configurations that hold every distance type (measured: 1e-13 at worst), with and
  without thickness; lagged friction equals `FrictionPotential` on the same lagged data (measured 2.4e-11);
* the CCD step bound is never later than ipctk's Tight-Inclusion time of impact without thickness, and the
  Euclidean distance sampled up to it keeps a tenth of the starting gap with or without thickness;
* a free cloth dropped on a plane rests on contact forces that carry its weight to 1e-6, never closer to
  the plane than the thickness;
* on an incline with tan(theta) > mu it slides at g (sin(theta) - mu cos(theta)) within 1%; with
  tan(theta) < mu it creeps below the smoothed friction's bound;
* a cloth dropped on a sphere, laid on a table (a mesh obstacle) or swept by a plate at 10 m/s never gets
  inside, and every accepted Newton iterate keeps a positive distance; a cloth on a spinning sphere with
  mu = 0.4 turns with it.

Measured figures are quoted in each test; tolerances leave room for round-off, not for a different answer.
"""

import math

import numpy as np
import pytest

from cases import case11_contact as c11

pytest.importorskip("ipctk")


# --- against ipctk -------------------------------------------------------------------------------------


@pytest.mark.parametrize("thickness", [0.0, 0.02])
def test_barrier_equals_ipctk_on_every_distance_type(thickness):
    r = c11.barrier_vs_ipctk(30, thickness=thickness)
    assert r["checked"] >= 20, r
    # measured: energy 9e-16, gradient 2.5e-14, Hessian 9.6e-14 (thickness 0)
    for what, err in r["worst"].items():
        assert err < 1e-10, (what, err, r)
    # every type ipctk distinguishes occurred, the mollified edge-edge pairs included
    for kind, count in r["kinds"].items():
        assert count > 0, (kind, r["kinds"])


@pytest.mark.parametrize("thickness", [0.0, 0.02])
def test_step_bound_keeps_a_tenth_of_the_gap_and_is_never_later_than_tight_inclusion(thickness):
    r = c11.step_bound_vs_ipctk(30, thickness=thickness)
    assert r["trajectories"] >= 15, r
    # measured: 0.1 - 3e-15 (the bound closes exactly 90% of the smallest gap)
    assert r["smallest_margin"] > 0.1 - 1e-9, r
    if thickness == 0.0:
        # measured: never above, at most 0.97 of Tight Inclusion's time
        assert r["above_tight_inclusion"] == 0, r
    else:
        # Tight Inclusion's infinity-norm separation stops early: where drape goes further, the Euclidean
        # gap at Tight Inclusion's time is still positive (measured 5.6 mm and 2.1 mm of a 20 mm thickness)
        assert np.all(r["ti_early_gap"] > 0.0), r
    # never behind additive CCD (the same rescaling; measured 1.0 .. 1.08, exact where a triangle is rigid)
    assert r["ratio_to_additive"][0] > 1.0 - 1e-9, r
    assert r["largest_ratio_to_tight_inclusion"] > 0.5, r  # the bound is a useful step, not a crawl


def test_lagged_friction_equals_ipctk():
    r = c11.friction_vs_ipctk(20)
    assert r["checked"] >= 15, r
    # measured: energy 3e-13, gradient 2.4e-11, Hessian 5e-13
    for what, err in r["worst"].items():
        assert err < 1e-9, (what, err, r)


# --- mechanics -----------------------------------------------------------------------------------------


def test_a_cloth_at_rest_on_a_plane_is_carried_by_the_contact_forces():
    r = c11.resting_contact(6, 1.5)
    # measured: lift = weight to 5.6e-13, every iterate >= 3.03e-4 m from the plane (thickness 1e-4),
    # at rest to 3.4e-10 m/s (a stiffness re-balanced every step let it drift up at 2e-5 m/s)
    assert r["relative_error"] < 1e-6, r
    assert r["sideways"] < 1e-6 * r["weight"], r
    assert r["min_distance"] > r["thickness"], r
    assert r["speed"] < 1e-6, r


def test_a_cloth_on_a_steep_incline_slides_at_the_coulomb_acceleration():
    r = c11.incline(math.radians(30), 0.3)
    # measured: 2.3562875 against 2.3562872 m/s^2 (1e-7)
    assert abs(r["acceleration"] - r["expected_acceleration"]) < 0.01 * r["expected_acceleration"], r
    assert r["min_distance"] > 0.0, r


def test_a_cloth_on_a_gentle_incline_creeps_below_the_smoothed_bound():
    r = c11.incline(math.radians(10), 0.3)
    # measured: 3.5793816e-4 m/s against the bound 3.5793817e-4 m/s
    assert 0.0 < r["final_speed"] <= r["creep_bound"] * (1 + 1e-3), r
    # and it does creep: static friction is smoothed, not exact
    assert r["final_speed"] > 0.5 * r["creep_bound"], r


def test_a_cloth_dropped_on_a_sphere_never_enters_it_and_settles():
    r = c11.sphere_drop(12, 1.0)
    assert r["summary"]["newton"]["unconverged_steps"] == 0, r["summary"]["newton"]
    assert r["frame_min_gap"] > 0.0, r["frame_gaps"]
    assert r["min_distance"] > 0.0, r["min_distance"]
    # settled over it: the top rests on the sphere, the corners hang below its equator
    top = np.linalg.norm(r["points"], axis=1).min()
    assert top < 0.25 + 2e-3, top
    assert r["points"][:, 2].min() < 0.0, r["points"][:, 2].min()


def test_a_cloth_on_a_spinning_sphere_turns_with_it():
    r = c11.rotating_sphere(10, duration=2.0)
    # the last second: the cloth's rate against the sphere's pi rad/s (measured 3.135)
    late = r["times"] >= 1.0
    rate = np.polyfit(r["times"][late], r["cloth_angle"][late], 1)[0]
    assert abs(rate - math.pi) < 0.03 * math.pi, rate
    assert r["summary"]["newton"]["unconverged_steps"] == 0, r["summary"]["newton"]
    assert r["min_distance"] > 0.0, r["min_distance"]


# --- mesh obstacles ------------------------------------------------------------------------------------


def test_a_tablecloth_rests_on_the_table_and_hangs_over_its_edges():
    r = c11.table(12, 1.0)
    assert r["summary"]["newton"]["unconverged_steps"] == 0, r["summary"]["newton"]
    assert r["inside"] == 0, r
    assert r["min_distance"] > 0.0, r
    assert r["hanging"] > 0.3, r


def test_a_plate_at_ten_metres_a_second_sweeps_the_cloth_along_without_tunnelling():
    r = c11.fast_obstacle(cells=8)
    # measured: 8.1 Newton iterations a step, none unconverged, 3.3e-5 m the smallest distance
    assert r["summary"]["newton"]["unconverged_steps"] == 0, r["summary"]["newton"]
    assert r["crossings"] == 0, r["per_frame"]
    assert r["behind"] == 0, r["per_frame"]
    assert r["min_distance"] > 0.0, r
