"""Shared helpers for drape's validation: find the repository, build the `drape` binary once, run scenes.

Every drape number in `validation/` comes from the real `drape` binary (`drape run SCENE --out DIR -q`) on
a scene file, read back with meshio and json; nothing of drape is re-implemented in Python. A scene is
either a file under `validation/scenes/` or TOML text (optionally with `{placeholders}` filled by
`str.format`) written to a temporary folder.

    from drapeval import run_scene, scene_text
    result = run_scene(scene_text("membrane_linear.toml", nx=12, ny=6, gy=-1e-4))
    result.points, result.displacement, result.summary

Inside `with drapeval.in_process():` the same `run_scene` calls go through the Python package `drape`
(crates/python) in this process instead: no process start and no VTU to parse, the same bits
(validation/tests/test_inprocess.py). The notebooks of cases 1 and 2 use it; the pytest checks keep the
binary, so the CLI path stays tested.

The binary is built with `cargo build --release -p drape-cli` the first time `drape_binary()` is called in
a process (cached), unless the environment variable `DRAPE_BIN` names an existing binary. `DRAPE_PROFILE`
picks another cargo profile: README's test command sets `DRAPE_PROFILE=test`, whose `drape` (optimised,
opt-level 2, no LTO, in `target/debug`) `cargo test --workspace` has just built, so pytest reuses it
(`cargo_selection` says how) instead of spending minutes on a fat-LTO release build. The answers are the same (no fast-math: every
profile rounds alike); the release profile is for the benchmarks (`validation/bench/`) and the notebooks.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
"""The repository root (the folder holding the workspace Cargo.toml)."""

VALIDATION = REPO / "validation"
SCENES = VALIDATION / "scenes"
FIGURES = VALIDATION / "figures"


class DrapeError(RuntimeError):
    """The drape binary could not be built, or a run failed (its stderr is in the message)."""


def cargo_profile() -> str:
    """The cargo profile validation builds drape with: `$DRAPE_PROFILE`, default `release`."""
    return os.environ.get("DRAPE_PROFILE", "release")


def cargo_selection(package: str, target: list[str]) -> list[str]:
    """The `cargo build` arguments that build `target` (e.g. `["--bin", "drape"]`) of `package` with
    drapeval's profile.

    With the `test` profile the selection is the whole workspace's binaries and examples, not the one
    package: cargo unifies features over the packages (and, with examples, the dev-dependencies) a build
    selects, so `-p drape-cli` alone sees other features of num-complex, once_cell, syn, ... than
    `cargo test --workspace` did and recompiles faer, nalgebra and every drape crate (about 3.5 of CI's 30
    minutes). The workspace selection is exactly the set `cargo test --workspace` resolved, so right after
    it this only checks that everything is fresh. Other profiles (release: fat LTO) build just `target`."""
    if cargo_profile() == "test":
        return ["--profile", "test", "--workspace", "--bins", "--examples"]
    return ["--profile", cargo_profile(), "-p", package, *target]


def cargo_output(kind: str, name: str) -> Path:
    """Where cargo puts binary (`kind = ""`) or example (`kind = "examples"`) `name` for drapeval's
    profile; built first if it is stale (`cargo_selection`)."""
    target = ["--bin", name] if not kind else ["--example", name]
    package = {"drape": "drape-cli", "write_samples": "drape-mesh"}[name]
    cmd = ["cargo", "build", "--quiet", *cargo_selection(package, target)]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if done.returncode != 0:
        raise DrapeError(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr}")
    # cargo's built-in profiles dev and test write to target/debug, every other profile to target/NAME
    profile = cargo_profile()
    path = REPO / "target" / ("debug" if profile in ("dev", "test") else profile) / kind / name
    if not path.is_file():
        raise DrapeError(f"{' '.join(cmd)} succeeded but {path} does not exist")
    return path


@functools.cache
def drape_binary() -> Path:
    """The `drape` binary, built once per process with drapeval's cargo profile (`$DRAPE_PROFILE`, default
    `release`; `cargo_selection` says what is built), unless `$DRAPE_BIN` names one."""
    env = os.environ.get("DRAPE_BIN")
    if env:
        path = Path(env)
        if not path.is_file():
            raise DrapeError(f"DRAPE_BIN={env} is not a file; unset it to build target/release/drape")
        return path
    return cargo_output("", "drape")


@functools.cache
def example_binary(name: str) -> Path:
    """The example `name` (one of the workspace's `examples/`), built once per process like `drape_binary`."""
    return cargo_output("examples", name)


def scene_text(name: str, **values) -> str:
    """The text of `validation/scenes/NAME`, with `{key}` placeholders filled from `values` (str.format;
    literal braces in the TOML are written `{{ }}`). Without values the file is returned as is."""
    text = (SCENES / name).read_text()
    return text.format(**values) if values else text


@dataclass
class Result:
    """What one drape run produced."""

    points: np.ndarray
    """Final positions, (n, 3)."""
    displacement: np.ndarray
    """Final displacement x - X, (n, 3)."""
    triangles: np.ndarray
    """Triangles, (m, 3), drape's vertex order."""
    summary: dict
    """summary.json."""
    out: Path
    """The output folder."""

    @property
    def rest(self) -> np.ndarray:
        """Rest positions X = x - u."""
        return self.points - self.displacement


def read_vtu(path: Path):
    """meshio.read, with meshio's sys.exit on an unreadable file turned into a DrapeError."""
    import meshio

    try:
        return meshio.read(path)
    except SystemExit as e:  # meshio calls sys.exit(1) on some read failures
        raise DrapeError(f"meshio could not read {path} (SystemExit {e.code})") from None


def _in_process() -> bool:
    return os.environ.get("DRAPE_BACKEND", "cli") == "python"


@contextlib.contextmanager
def in_process():
    """Within this block `run_scene` runs scenes through the Python package `drape` in this process
    instead of the `drape` binary (the notebooks use it: no process start, no VTU to parse). The answers
    are bit for bit the binary's (validation/tests/test_python_parity.py); `Result.summary` then holds
    only `status`, `newton` (`iterations_total`, `residual_max`) and `timing` (`total`, s)."""
    old = os.environ.get("DRAPE_BACKEND")
    os.environ["DRAPE_BACKEND"] = "python"
    try:
        yield
    finally:
        if old is None:
            del os.environ["DRAPE_BACKEND"]
        else:
            os.environ["DRAPE_BACKEND"] = old


def _run_in_process(text: str, base_dir: Path, out: Path) -> Result:
    import time

    import drape

    start = time.perf_counter()
    scene = drape.Scene.from_str(text, base_dir=str(base_dir))
    rest = np.asarray(scene.rest_positions, dtype=float)
    if scene.is_static:
        sol = scene.solve_static()
        x = np.asarray(sol.positions, dtype=float)
        report = sol.report
        newton = {"iterations_total": int(report["newton_iterations"]), "residual_max": float(report["residual"])}
    else:
        sim = scene.simulate()
        table = sim.run()
        x = np.asarray(sim.positions, dtype=float)
        newton = {
            "iterations_total": int(np.sum(table["newton_iterations"])),
            "residual_max": float(np.max(table["residual"], initial=0.0)),
        }
    summary = {"status": "completed", "newton": newton, "timing": {"total": time.perf_counter() - start}}
    return Result(
        points=x, displacement=x - rest, triangles=np.asarray(scene.triangles, dtype=np.int64),
        summary=summary, out=out,
    )


def run_scene(scene: str | Path, out: Path | None = None, extra_args=(), force: bool = False) -> Result:
    """Runs `drape run SCENE --out OUT/run -q`. `scene` is a path to a scene file or the TOML text itself
    (written to `OUT/scene.toml`). `out` defaults to a fresh temporary folder. drape refuses an `OUT/run`
    that already holds another run (a DrapeError) unless `force` (drape's `--force`: its own files are
    replaced). Raises DrapeError when drape exits non-zero or the run did not complete."""
    if out is None:
        out = Path(tempfile.mkdtemp(prefix="drapeval_"))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if _in_process() and not extra_args:
        if isinstance(scene, Path):
            return _run_in_process(scene.read_text(), scene.parent, out)
        return _run_in_process(scene, out, out)
    if isinstance(scene, Path):
        path = scene
    else:
        path = out / "scene.toml"
        path.write_text(scene)
    cmd = [str(drape_binary()), "run", str(path), "--out", str(out / "run"), "-q", *map(str, extra_args)]
    if force:
        cmd.append("--force")
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise DrapeError(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stderr}")
    summary = json.loads((out / "run" / "summary.json").read_text())
    if summary.get("status") != "completed":
        raise DrapeError(f"{path}: status {summary.get('status')!r}")
    mesh = read_vtu(out / "run" / "final.vtu")
    tri = [c.data for c in mesh.cells if c.type == "triangle"]
    if len(tri) != 1:
        raise DrapeError(f"{out}/run/final.vtu: expected one block of triangles")
    return Result(
        points=np.asarray(mesh.points, dtype=float),
        displacement=np.asarray(mesh.point_data["displacement"], dtype=float),
        triangles=np.asarray(tri[0], dtype=np.int64),
        summary=summary,
        out=out,
    )


def observed_orders(h, err):
    """Observed orders log(e_k / e_{k+1}) / log(h_k / h_{k+1}) between successive levels (len - 1 values)."""
    h = np.asarray(h, dtype=float)
    err = np.asarray(err, dtype=float)
    return np.log(err[:-1] / err[1:]) / np.log(h[:-1] / h[1:])


def markdown_table(header, rows, fmt=None) -> str:
    """A markdown table; `fmt` maps a column index to a format string (default `{:.4g}` for floats)."""
    fmt = fmt or {}
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = []
        for k, v in enumerate(row):
            if isinstance(v, str):
                cells.append(v)
            elif v is None or (isinstance(v, float) and np.isnan(v)):
                cells.append("-")
            elif isinstance(v, (int, np.integer)):
                cells.append(str(v))
            else:
                cells.append(fmt.get(k, "{:.4g}").format(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
