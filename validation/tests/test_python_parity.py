"""The Python package and the `drape` command line give bit-identical final positions on the same scene.

`drape run` writes final.vtu (binary, every f64 exact) after its time loop, which drops a held Cholesky
factor at every frame; `drape.Scene.simulate()` must step the same model on the same schedule. Each case
writes one scene file, runs it through both and compares the positions bit for bit (as uint64 views, so
that -0.0 against 0.0 or two NaNs could not pass either). The cases cover backward Euler with a fresh and
with a reused factor (where the frame schedule matters), BDF2 (history), an explicit scheme, a midedge
shell (director unknowns, clamps), and static solves with and without directors.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from drapeval import REPO, SCENES, run_scene, scene_text
from python_package import drape

DOCS = REPO / "docs" / "scenes"


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def assert_bit_identical(cli_points: np.ndarray, py_points: np.ndarray):
    assert cli_points.shape == py_points.shape
    same = bits(cli_points) == bits(py_points)
    if not same.all():
        rows = np.flatnonzero(~same.all(axis=1))
        worst = np.max(np.abs(cli_points - py_points))
        pytest.fail(
            f"{rows.size} of {len(same)} vertices differ (first {rows[:5].tolist()}), "
            f"largest difference {worst:.3e} m"
        )


def dynamic_case(tmp_path: Path, text: str, steps: int):
    """Runs `text` for `steps` steps through the CLI (`--steps`) and through drape.Simulation."""
    path = tmp_path / "scene.toml"
    path.write_text(text)
    cli = run_scene(path, out=tmp_path / "cli", extra_args=["--steps", steps])
    scene = drape.Scene.from_toml(path)
    sim = scene.simulate()
    table = sim.run(steps=steps)
    assert sim.step_count == steps and len(table["step"]) == steps
    assert cli.summary["steps_completed"] == steps
    assert sim.time == cli.summary["time"]
    # the same linear-algebra work, step by step summed
    newton = cli.summary["newton"]
    assert int(table["newton_iterations"].sum()) == newton["iterations_total"]
    assert int(table["factorizations"].sum()) == newton["factorizations"]
    assert int(table["linear_iterations"].sum()) == newton["cg_iterations"]
    # the run moved: a comparison of two unmoved meshes would prove nothing
    assert np.max(np.abs(sim.positions - scene.rest_positions)) > 1e-6
    assert_bit_identical(cli.points, sim.positions)
    return cli, sim


def test_default_scene_shortened_is_bit_identical(tmp_path):
    text = (DOCS / "default.toml").read_text()
    cli, sim = dynamic_case(tmp_path, text, steps=12)
    assert cli.summary["newton"]["iterations_total"] > 12


def test_reused_factor_follows_the_cli_frame_schedule(tmp_path):
    # With a reused factor a step depends on the factor it inherits; drape run drops it at every frame
    # (every 3 steps here), and so must the Python simulation.
    text = (DOCS / "default.toml").read_text()
    text = text.replace('projection = "none"', 'projection = "none"\nsolver = "reused-cholesky"')
    text = text.replace("every = 2", "every = 3")
    assert 'solver = "reused-cholesky"' in text and "every = 3" in text
    cli, _ = dynamic_case(tmp_path, text, steps=10)
    assert cli.summary["newton"]["cg_iterations"] > 0


def test_bdf2_hanging_cloth_is_bit_identical(tmp_path):
    dynamic_case(tmp_path, (DOCS / "hanging_cloth.toml").read_text(), steps=8)


def test_symplectic_euler_mass_spring_is_bit_identical(tmp_path):
    dynamic_case(tmp_path, (DOCS / "mass_spring.toml").read_text(), steps=50)


def test_midedge_shell_with_directors_is_bit_identical(tmp_path):
    _, sim = dynamic_case(tmp_path, (DOCS / "cylinder_shell.toml").read_text(), steps=6)
    assert sim.directors.shape == (drape.Scene.from_toml(tmp_path / "scene.toml").mesh.edges.shape[0],)
    assert np.any(sim.directors != 0.0)


@pytest.mark.parametrize(
    "name, text",
    [
        ("membrane_static", (DOCS / "membrane_static.toml").read_text()),
        (
            "cantilever_midedge",
            scene_text(
                "cantilever_midedge.toml",
                nx=8,
                ny=2,
                diagonal="alternating",
                bending="midedge-bending",
                formulation="",
                gravity=-20.0,
                load_steps=2,
            ),
        ),
    ],
)
def test_static_solve_is_bit_identical(tmp_path, name, text):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    cli = run_scene(path, out=tmp_path / "cli")
    scene = drape.Scene.from_toml(path)
    solution = scene.solve_static()
    assert solution.converged
    assert solution.report["newton_iterations"] == cli.summary["static_report"]["newton_iterations"]
    assert np.max(np.abs(solution.positions - scene.rest_positions)) > 1e-6
    assert_bit_identical(cli.points, solution.positions)


def test_scene_from_str_matches_from_toml(tmp_path):
    # from_str with a base folder builds the same scene as from_toml of the same text
    text = (DOCS / "default.toml").read_text()
    a = drape.Scene.from_str(text, base_dir=str(DOCS)).simulate()
    b = drape.Scene.from_toml(DOCS / "default.toml").simulate()
    a.run(steps=3)
    b.run(steps=3)
    assert np.array_equal(bits(a.positions), bits(b.positions))
    assert SCENES.is_dir()
