"""drape.Simulation from Python: steps, tables, callbacks, energies, Ctrl-C, the GIL, static solves."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from drapeval import REPO
from python_package import drape

DEFAULT = REPO / "docs" / "scenes" / "default.toml"


def small_default(cells=8):
    text = DEFAULT.read_text().replace("cells = [24, 24]", f"cells = [{cells}, {cells}]")
    assert f"cells = [{cells}, {cells}]" in text
    return drape.Scene.from_str(text, name="small_default")


def test_step_and_run_agree_and_report_newton_figures():
    scene = small_default()
    a, b = scene.simulate(), scene.simulate()
    reports = [a.step() for _ in range(5)]
    table = b.run(steps=5)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.velocities, b.velocities)
    assert a.time == b.time == pytest.approx(5 * scene.dt, rel=1e-15)
    assert [r.step for r in reports] == list(table["step"]) == [1, 2, 3, 4, 5]
    assert [r.newton_iterations for r in reports] == list(table["newton_iterations"])
    assert all(r.converged for r in reports) and table["converged"].all()
    assert all(r.newton_iterations >= 1 and r.factorizations >= 1 for r in reports)
    assert all(0 <= r.residual < 1e-4 for r in reports)
    assert reports[0].as_dict()["newton_iterations"] == reports[0].newton_iterations
    # the cloth falls (gravity is -y in this scene)
    assert a.positions[:, 1].mean() < scene.rest_positions[:, 1].mean()
    assert a.positions.shape == a.velocities.shape == (81, 3)


def test_run_without_steps_goes_to_the_scenes_end():
    text = DEFAULT.read_text().replace("cells = [24, 24]", "cells = [4, 4]").replace("duration = 3.0", "steps = 7")
    sim = drape.Scene.from_str(text).simulate()
    assert sim.steps == 7
    table = sim.run()
    assert len(table["step"]) == 7 and sim.step_count == 7
    assert len(sim.run()["step"]) == 0
    with pytest.raises(drape.InputError, match="steps = -1"):
        sim.run(steps=-1)


def test_energies_table_has_every_term_and_sums():
    scene = small_default()
    sim = scene.simulate()
    table = sim.run(steps=4, energies=True)
    for column in ("kinetic", "elastic", "gravity", "total", "energy_stvk", "energy_hinge"):
        assert table[column].shape == (4,)
    np.testing.assert_allclose(table["elastic"], table["energy_stvk"] + table["energy_hinge"], rtol=1e-14)
    np.testing.assert_allclose(table["total"], table["kinetic"] + table["elastic"] + table["gravity"], rtol=1e-14)
    assert (table["kinetic"] > 0).all()
    now = sim.energies()
    assert now["kinetic"] == table["kinetic"][-1] and set(now["terms"]) == {"stvk", "hinge"}
    # the energies match the model's at the simulation's positions
    assert scene.model().energy(sim.positions, term="stvk") == now["terms"]["stvk"]
    assert drape.table([{"a": 1, "b": 2.0}, {"a": 3, "b": 4.0}])["a"].tolist() == [1, 3]


def test_callback_sees_each_step_and_can_stop_the_run():
    sim = small_default().simulate()
    seen = []

    def callback(s, report):
        seen.append((report.step, s.time, s.positions[0, 1]))
        return False if report.step == 3 else None

    table = sim.run(steps=10, callback=callback)
    assert [s[0] for s in seen] == [1, 2, 3] and len(table["step"]) == 3 and sim.step_count == 3


def test_callback_exception_propagates_with_the_state_of_the_last_step():
    sim = small_default().simulate()

    def callback(s, report):
        if report.step == 2:
            raise ValueError("stop here")

    with pytest.raises(ValueError, match="stop here"):
        sim.run(steps=5, callback=callback)
    assert sim.step_count == 2
    ref = small_default().simulate()
    ref.run(steps=2)
    assert np.array_equal(sim.positions, ref.positions)


def test_ctrl_c_interrupts_between_steps_with_the_state_intact():
    scene = small_default(16)
    sim = scene.simulate()
    sim.step()  # the first step builds the symbolic factorisation: time the rest
    start = time.perf_counter()
    sim.step()
    per_step = time.perf_counter() - start
    timer = threading.Timer(max(0.2, 5 * per_step), lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.run(steps=100_000)
    finally:
        timer.cancel()
    k = sim.step_count
    assert 2 < k < 100_002
    ref = scene.simulate()
    ref.run(steps=k)
    assert np.array_equal(sim.positions, ref.positions)
    assert np.array_equal(sim.velocities, ref.velocities)
    sim.step()  # and it carries on
    assert sim.step_count == k + 1


def test_steps_release_the_gil():
    # While a simulation steps in another thread, this thread keeps running Python code. With the GIL
    # held during a step, it would get the interpreter only between steps.
    sim = small_default(24).simulate()
    sim.step()
    worker = threading.Thread(target=lambda: sim.run(steps=6))
    ticks = 0
    worker.start()
    start = time.perf_counter()
    while worker.is_alive():
        ticks += 1
    elapsed = time.perf_counter() - start
    worker.join()
    assert sim.step_count == 7
    assert elapsed > 0.05, "the steps were too quick to tell"
    # a free interpreter loop makes millions of iterations a second; with the GIL held for each step
    # this thread would get it only at step boundaries (a handful of switches)
    assert ticks / elapsed > 1e5, (ticks, elapsed)


def test_failed_step_raises_solve_error_and_keeps_the_state():
    # an explicit scheme at a huge time step blows up: drape stops it with an error naming the cause
    text = (REPO / "docs" / "scenes" / "mass_spring.toml").read_text()
    lines = [l for l in text.splitlines() if not l.strip().startswith("dt")]
    text = "\n".join(lines).replace("[solve]", "[solve]\ndt = 0.5")
    sim = drape.Scene.from_str(text).simulate()
    with pytest.raises(drape.SolveError) as e:
        sim.run(steps=200)
    assert "complete steps" in str(e.value)
    k = sim.step_count
    assert np.isfinite(sim.positions).all()
    ref = drape.Scene.from_str(text).simulate()
    ref.run(steps=k)
    assert np.array_equal(sim.positions, ref.positions)


def test_static_solution_and_unconverged_check():
    scene = drape.Scene.from_toml(REPO / "docs" / "scenes" / "membrane_static.toml")
    assert scene.is_static and scene.steps == 0 and scene.dt is None
    sol = scene.solve_static()
    assert sol.converged and sol.report["residual"] < 1e-5
    assert sol.positions.shape == scene.rest_positions.shape and sol.directors.shape == (0,)
    # the equilibrium: the model's internal force balances gravity on the free vertices
    g = scene.model().gradient(sol.positions).reshape(-1, 3)
    free = scene.rest_positions[:, 0] > 0
    # grad E = m g there: g = (0, -1, 0) m/s^2, so the free vertices' y-gradients are minus their masses
    weight = -g[free, 1].sum()
    assert 0.5 * scene.info()["total_mass"] < weight < scene.info()["total_mass"]
    assert np.abs(g[free][:, [0, 2]]).max() < 1e-6 * np.abs(g[free, 1]).max()
    text = scene.text.replace('kind = "static"', 'kind = "static"\nmax_iterations = 1\nload_stepping = "fixed"')
    hard = drape.Scene.from_str(text)
    with pytest.raises(drape.SolveError, match="did not converge"):
        hard.solve_static()
    unconverged = hard.solve_static(check=False)
    assert not unconverged.converged


def test_scene_properties():
    scene = drape.Scene.from_toml(DEFAULT)
    info = scene.info()
    assert info["vertices"] == 625 and info["triangles"] == 1152
    assert [t["name"] for t in info["terms"]] == ["stvk", "hinge"]
    assert info["gravity"] == [0.0, -9.81, 0.0] and info["solve"] == "backward-euler"
    assert scene.solve_kind == "backward-euler" and scene.steps == 180
    assert np.array_equal(scene.initial_positions, scene.rest_positions)
    assert np.array_equal(scene.mesh.vertices, scene.rest_positions)
    assert scene.simulate().integrator == "backward-euler"
