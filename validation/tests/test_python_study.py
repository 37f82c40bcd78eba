"""`drape.converge` and `drape.stability` are the CLI's studies: the same study.json / stability.json for the
same scene and options (every field but wall times and run counts, floats bit for bit), tables pandas can
take (equal-length 1-D numpy columns that stack into a structured array), and the CLI's messages for bad
options, raised as `drape.DrapeError`s.

The CLI is run as test_python_parity.py runs it (validation/drapeval.py's binary, `DRAPE_PROFILE`); the
scenes are the CLI tests' small ones, so the file runs in seconds.
"""

from __future__ import annotations

import re

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from drapeval import REPO, SCENES, drape_binary
from python_package import drape

FREE_FALL = SCENES / "converge_free_fall.toml"
MEMBRANE_STATIC = REPO / "docs" / "scenes" / "membrane_static.toml"

# A 4 x 4 StVK + hinge cloth pinned at two corners (crates/cli/tests/stability.rs's MEMBRANE).
STABILITY_MEMBRANE = """
[mesh]
grid = { size = [1.0, 1.0], cells = [4, 4], diagonal = "alternating", plane = "xz" }
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 1.0e5
poisson = 0.3
thickness = 1.0e-3
[[energy]]
kind = "hinge"
young = 1.0e5
poisson = 0.3
thickness = 1.0e-3
[[pin]]
corners = ["x0z1", "x1z1"]
[solve]
kind = "backward-euler"
dt = 1.0e-3
steps = 1
"""

# Fields that measure the machine, not the study.
TIMING = {"wall_time", "wall_time_s", "runs", "concurrent"}


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(drape_binary()), *map(str, args)], capture_output=True, text=True)


def cli_json(tmp_path: Path, command: str, scene: Path, *options: str, name: str) -> dict:
    out = tmp_path / f"cli-{command}"
    done = cli(command, scene, "--out", out, "-q", *options)
    assert done.returncode == 0, done.stderr
    return json.loads((out / name).read_text())


def same(a, b, path="$"):
    """Asserts two JSON values equal, floats bit for bit (as their IEEE bits, so -0.0 != 0.0), ignoring
    the timing fields; names the first differing path."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{path}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            if k not in TIMING:
                same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{path}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert isinstance(a, float) and isinstance(b, float), f"{path}: {a!r} != {b!r}"
        assert np.float64(a).view(np.uint64) == np.float64(b).view(np.uint64), f"{path}: {a!r} != {b!r}"
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def assert_table(table: dict, n: int):
    """A pandas-ready table: 1-D numpy columns of `n` rows each, which stack into a structured array."""
    assert table, "empty table"
    for name, col in table.items():
        assert isinstance(col, np.ndarray) and col.ndim == 1 and len(col) == n, name
    records = np.rec.fromarrays(list(table.values()), names=list(table))
    assert records.shape == (n,) and records.dtype.names == tuple(table)
    return records


# ---- convergence ---------------------------------------------------------------------------------------


def test_converge_in_time_equals_the_cli_study(tmp_path):
    options = ["--dt", "0.1,0.05,0.025", "--reference", "analytic"]
    want = cli_json(tmp_path, "converge", FREE_FALL, *options, name="study.json")
    study = drape.converge(str(FREE_FALL), dt=[0.1, 0.05, 0.025], reference="analytic", max_runs=1)
    got = json.loads(study.to_json())
    same(want, got)
    # two variants x three dt; backward and symplectic Euler are first order here (the scene's claim)
    rows = study.rows
    records = assert_table(rows, 6)
    assert list(rows)[:3] == ["variant", "level", "cells_x"]
    assert set(records.variant) == {"backward-euler", "symplectic-euler"}
    for variant, orders in study.orders.items():
        assert np.allclose(orders[1:], 1.0, atol=1e-6), (variant, orders)
        assert math.isnan(orders[0])
    assert study.reference == {v: [0.0, 0.0, -4.905] for v in study.orders}
    assert rows["value_2"].dtype == np.float64 and rows["dofs"].dtype == np.int64
    # the CLI's table and CSV come from the same study
    assert study.table().startswith("probe ")
    assert study.csv().splitlines()[0].startswith("variant,level,cells_x,cells_y,dofs,h,dt,error")
    assert len(study.csv().splitlines()) == 7


def test_converge_in_space_from_a_scene_object_equals_the_cli_study(tmp_path):
    options = ["--refine", "4,8", "--probe", "max-displacement"]
    want = cli_json(tmp_path, "converge", MEMBRANE_STATIC, *options, name="study.json")
    scene = drape.Scene.from_toml(str(MEMBRANE_STATIC))
    study = drape.converge(scene, refine=[4, 8], probe="max-displacement", max_runs=1, time_budget=0.0)
    same(want, json.loads(study.to_json()))
    rows = study.rows
    assert_table(rows, 2)
    assert list(rows["cells_x"]) == [4, 8]
    assert rows["h"][0] == 2 * rows["h"][1]
    # the finest run is its own reference: no error there, NaN in the float column
    assert math.isnan(rows["error"][1]) and rows["error"][0] > 0
    assert study.analysis[0]["reference_kind"] == want["analysis"][0]["reference_kind"]
    assert study.header == want["header"]
    assert all(p["runs"] == 1 for p in study.points)


def test_a_json_study_reads_back_to_the_same_text():
    study = drape.converge(str(FREE_FALL), dt=[0.1, 0.05], reference="analytic", max_runs=1)
    text = study.to_json()
    assert drape.ConvergeStudy.from_json(text).to_json() == text
    with pytest.raises(drape.DrapeError, match="not a drape converge study"):
        drape.ConvergeStudy.from_json('{"header": 1}')


def test_a_shard_has_points_but_no_analysis():
    part = drape.converge(str(FREE_FALL), dt=[0.1, 0.05], reference="analytic", shard="0/2", max_runs=1)
    assert part.shard == "0/2" and part.analysis is None
    assert [p["index"] for p in part.points] == [0, 2]
    assert part.orders == {} and len(part.rows["variant"]) == 0


@pytest.mark.parametrize(
    "options, kwargs",
    [
        (["--refine", "4", "--probe", "nowhere"], dict(refine=[4], probe="nowhere")),
        (["--refine", "4,8", "--probe", "max-displacement", "--reference", "analytic"],
         dict(refine=[4, 8], probe="max-displacement", reference="analytic")),
        (["--refine", "4,8", "--probe", "max-displacement", "--shard", "3/2"],
         dict(refine=[4, 8], probe="max-displacement", shard="3/2")),
        (["--probe", "max-displacement"], dict(probe="max-displacement")),
        (["--refine", "4", "--jobs", "0"], dict(refine=[4], jobs=0)),
    ],
)
def test_bad_converge_options_raise_the_clis_message(tmp_path, options, kwargs):
    done = cli("converge", MEMBRANE_STATIC, "--out", tmp_path / "out", "-q", *options)
    assert done.returncode == 2, done.stderr
    message = done.stderr.strip().removeprefix("drape: ").removeprefix("error: ")
    with pytest.raises(drape.DrapeError) as caught:
        drape.converge(str(MEMBRANE_STATIC), max_runs=1, **kwargs)
    assert isinstance(caught.value, ValueError)
    assert str(caught.value) in done.stderr, (str(caught.value), done.stderr)
    assert message, done.stderr


def test_bad_python_only_options_and_scenes_are_refused(tmp_path):
    with pytest.raises(drape.InputError, match="max_runs"):
        drape.converge(str(FREE_FALL), dt=[0.1], max_runs=0)
    for kwargs, name in [
        (dict(max_runs=-1), "max_runs = -1"),
        (dict(jobs=-2), "jobs = -2"),
        (dict(refine=[4, -8]), "refine[1] = -8"),
    ]:
        with pytest.raises(drape.InputError, match=re.escape(name)):
            drape.converge(str(FREE_FALL), dt=[0.1], **kwargs)
    with pytest.raises(drape.InputError, match=re.escape("steps = -5")):
        drape.stability(str(FREE_FALL), dt=[0.1], steps=-5)
    with pytest.raises(drape.InputError, match="time_budget"):
        drape.converge(str(FREE_FALL), dt=[0.1], time_budget=float("nan"))
    with pytest.raises(drape.InputError, match="drape.Scene or a path"):
        drape.converge(42, dt=[0.1])
    bad = tmp_path / "bad.toml"
    bad.write_text("[mesh]\ngrid = 3\n")
    with pytest.raises(drape.SceneError, match="bad.toml:"):
        drape.converge(str(bad), dt=[0.1])
    with pytest.raises(drape.DrapeError, match="cannot|No such|not found|read"):
        drape.converge(str(tmp_path / "missing.toml"), dt=[0.1])


# ---- stability -----------------------------------------------------------------------------------------


def test_stability_map_equals_the_cli_map(tmp_path):
    scene = tmp_path / "membrane.toml"
    scene.write_text(STABILITY_MEMBRANE)
    options = ["--young", "1e3,1e5", "--dt", "1e-4,1e-2", "--integrators", "symplectic-euler,backward-euler",
               "--steps", "40", "--bisect"]
    want = cli_json(tmp_path, "stability", scene, *options, name="stability.json")
    smap = drape.stability(str(scene), young=[1e3, 1e5], dt=[1e-4, 1e-2],
                           integrators=["symplectic-euler", "backward-euler"], steps=40, bisect=True)
    same(want, json.loads(smap.to_json()))
    cells = smap.cells
    records = assert_table(cells, 2 * 2 * 2)
    assert list(cells) == smap.cells_csv().splitlines()[0].split(",")
    assert set(records.status) <= {"stable", "unstable", "failed"}
    # the explicit scheme blows up at the large step on the stiff membrane, the implicit one never does
    assert "unstable" in set(records.status[records.integrator == "symplectic-euler"])
    assert set(records.status[records.integrator == "backward-euler"]) == {"stable"}
    critical = smap.critical
    assert_table(critical, 2)  # one explicit integrator x two stiffnesses
    assert np.all(critical["measured_stable"] < critical["measured_unstable"])
    assert smap.parameters == want["parameters"]
    assert drape.StabilityStudy.from_json(smap.to_json()).to_json() == smap.to_json()


@pytest.mark.parametrize(
    "options, kwargs",
    [
        (["--integrators", "leapfrog"], dict(integrators=["leapfrog"])),
        (["--integrators", "baseline"], dict(integrators=["baseline"])),
        (["--dt", "0"], dict(dt=[0.0])),
        (["--dt", "1e-3,NaN"], dict(dt=[1e-3, float("nan")])),
        (["--young=-5"], dict(young=[-5.0])),
        (["--spring-k", "10"], dict(spring_k=[10.0])),
    ],
)
def test_bad_stability_options_raise_the_clis_message(tmp_path, options, kwargs):
    scene = tmp_path / "membrane.toml"
    scene.write_text(STABILITY_MEMBRANE)
    done = cli("stability", scene, "--out", tmp_path / "out", "-q", *options)
    assert done.returncode == 2, done.stderr
    with pytest.raises(drape.DrapeError) as caught:
        drape.stability(str(scene), **kwargs)
    assert isinstance(caught.value, ValueError)
    assert str(caught.value) in done.stderr, (str(caught.value), done.stderr)


def test_one_stiffness_axis_at_a_time():
    with pytest.raises(drape.InputError, match="not both"):
        drape.stability(drape.Scene.from_str(STABILITY_MEMBRANE), young=[1e3], spring_k=[1e3])


# ---- Ctrl-C and the GIL --------------------------------------------------------------------------------


def test_ctrl_c_stops_a_study_after_its_running_point():
    """Four points that each repeat until 1 s of runs: at least 4 s uninterrupted. SIGINT after 0.3 s lets
    the running run of the first point finish (milliseconds), repeats it no more, starts no other point,
    and raises KeyboardInterrupt; meanwhile the GIL is free (a ticking thread runs)."""
    import os
    import signal
    import threading
    import time

    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.01)

    ticker = threading.Thread(target=tick)
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    ticker.start()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            drape.converge(str(FREE_FALL), dt=[0.1, 0.05], reference="analytic", time_budget=1.0,
                           max_runs=10**9)
    finally:
        stop.set()
        timer.cancel()
        ticker.join()
    elapsed = time.perf_counter() - start
    assert elapsed < 2.0, f"the study ran on for {elapsed:.2f} s after Ctrl-C"
    # Python threads ran while the study did: ~100 ticks a second with the GIL released
    assert len(ticks) > 30 * elapsed, (len(ticks), elapsed)
