"""Case 4: time-step refinement of a hanging cloth for each integrator, observed orders of accuracy.

Scene `validation/scenes/dynamics_cloth.toml`: an 8x8 StVK + hinge cloth pinned at its two top corners,
released with a uniform out-of-plane velocity, simulated to T = 0.5 s. Each integrator runs at
dt = T/n for n in `LEVELS`; the error of a run is the largest vertex-position difference at T,

    e(dt) = max_i |x_i(T; dt) - x_i^ref(T)|   (m),

against a reference from BDF2 at two much finer steps, Richardson-extrapolated with BDF2's order 2:
x_ref = x_{h} + (x_{h} - x_{2h}) / 3 (h = T/`REF_STEPS`). The observed order between successive levels
is log2(e(dt) / e(dt/2)); the asserted figure is the least-squares slope of log e against log dt over the
finest `FIT_LEVELS` levels (the asymptotic range), expected 1 for symplectic Euler, backward Euler and
Baraff-Witkin (one Newton step of backward Euler), 2 for BDF2. Backward Euler's pre-asymptotic orders are
below 1 (its numerical damping of the stiff in-plane modes is an O(1) error on those modes until
omega dt << 1), so the coarse levels are shown but not asserted.
"""

from __future__ import annotations

import functools
import re
import subprocess
import time

import numpy as np

import drapeval

T = 0.5
"""Simulated time (s)."""
LEVELS = (100, 200, 400, 800, 1600)
"""Step counts n, dt = T / n."""
REF_STEPS = 6400
"""The reference: BDF2 at T/REF_STEPS and T/(REF_STEPS/2), Richardson-extrapolated."""
FIT_LEVELS = 3
"""The observed order is fitted over this many finest levels."""
INTEGRATORS = ("symplectic-euler", "backward-euler", "baraff-witkin", "bdf2")
EXPECTED_ORDER = {"symplectic-euler": 1.0, "backward-euler": 1.0, "baraff-witkin": 1.0, "bdf2": 2.0}
SCENE = "dynamics_cloth.toml"


def scene(kind: str, steps: int) -> str:
    """The scene text for one integrator and step count."""
    return drapeval.scene_text(SCENE, kind=kind, dt=T / steps, steps=steps)


def run(kind: str, steps: int):
    """(final positions, wall seconds of `drape run`, summary) for one run."""
    t0 = time.perf_counter()
    r = drapeval.run_scene(scene(kind, steps))
    wall = time.perf_counter() - t0
    if abs(r.summary["time"] - T) > 1e-9 * T:
        raise drapeval.DrapeError(f"{kind} n={steps}: reached t = {r.summary['time']}, not {T}")
    return r.points, wall, r.summary


def critical_dt() -> float:
    """The explicit critical time step printed by `drape info` for the scene (s)."""
    path = drapeval.VALIDATION / "figures" / "case4_info.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(scene("symplectic-euler", 100))
    out = subprocess.run(
        [str(drapeval.drape_binary()), "info", str(path)], capture_output=True, text=True, check=True
    ).stdout
    m = re.search(r"critical time step: ([0-9.eE+-]+) s", out)
    if not m:
        raise drapeval.DrapeError(f"`drape info` printed no critical time step:\n{out}")
    return float(m.group(1))


@functools.cache
def reference() -> np.ndarray:
    """Richardson-extrapolated BDF2 reference positions at T, and the size of the correction (m)."""
    coarse, _, _ = run("bdf2", REF_STEPS // 2)
    fine, _, _ = run("bdf2", REF_STEPS)
    return fine + (fine - coarse) / 3.0, float(np.abs(fine - coarse).max() / 3.0)


def fitted_order(dt, err) -> float:
    """Least-squares slope of log(err) against log(dt)."""
    return float(np.polyfit(np.log(dt), np.log(err), 1)[0])


@functools.cache
def study(integrators: tuple = INTEGRATORS, levels: tuple = LEVELS) -> dict:
    """Per integrator: dt, error (m), wall time (s), Newton iterations, successive orders, fitted order."""
    ref, correction = reference()
    out = {"reference_correction": correction, "critical_dt": critical_dt(), "runs": {}}
    for kind in integrators:
        dt = np.array([T / n for n in levels])
        err, wall, newton = [], [], []
        for n in levels:
            x, w, s = run(kind, n)
            err.append(float(np.abs(x - ref).max()))
            wall.append(w)
            newton.append(s["newton"]["iterations_total"])
        err = np.array(err)
        out["runs"][kind] = {
            "steps": list(levels),
            "dt": dt,
            "error": err,
            "wall": np.array(wall),
            "newton": newton,
            "orders": drapeval.observed_orders(dt, err),
            "fitted_order": fitted_order(dt[-FIT_LEVELS:], err[-FIT_LEVELS:]),
        }
    return out


def table(res: dict) -> str:
    rows = []
    for kind, r in res["runs"].items():
        for k, n in enumerate(r["steps"]):
            order = r["orders"][k - 1] if k > 0 else None
            rows.append([kind, n, r["dt"][k], r["error"][k], order, r["wall"][k], r["newton"][k]])
    return drapeval.markdown_table(
        ["integrator", "steps", "dt (s)", "max error at T (m)", "order", "wall (s)", "Newton its"],
        rows,
        fmt={3: "{:.3e}", 4: "{:.2f}", 5: "{:.2f}"},
    )


def summary_table(res: dict) -> str:
    rows = [
        [kind, EXPECTED_ORDER[kind], r["fitted_order"]] for kind, r in res["runs"].items()
    ]
    return drapeval.markdown_table(
        ["integrator", "expected order", f"fitted order (finest {FIT_LEVELS} levels)"],
        rows,
        fmt={1: "{:.0f}", 2: "{:.3f}"},
    )


def plot(res: dict, path=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for kind, r in res["runs"].items():
        a.loglog(r["dt"], r["error"], "o-", label=f"{kind} (p = {r['fitted_order']:.2f})")
        b.loglog(r["wall"], r["error"], "o-", label=kind)
    for kind, p in (("backward-euler", 1), ("bdf2", 2)):
        r = res["runs"].get(kind)
        if r is not None:
            a.loglog(r["dt"], 1.5 * r["error"][-1] * (r["dt"] / r["dt"][-1]) ** p, "k:", lw=0.8)
    a.set_xlabel("dt (s)")
    a.set_ylabel("max |x(T) - x_ref(T)| (m)")
    a.set_title("error against time step (dotted: slopes 1, 2)")
    a.legend(fontsize=8)
    b.set_xlabel("wall time of drape run (s)")
    b.set_ylabel("error (m)")
    b.set_title("error against run time")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
    return fig


def section(figdir=None) -> str:
    """Markdown for docs/validation.md; with `figdir`, the plot is saved there as case4_dynamics.png and linked."""
    res = study()
    figure = ""
    if figdir is not None:
        import matplotlib.pyplot as plt

        plt.close(plot(res, figdir / "case4_dynamics.png"))
        figure = "![case4](validation/case4_dynamics.png)"
    return f"""## Case 4: dynamics, observed orders under time-step refinement

Scene `validation/scenes/dynamics_cloth.toml` (8x8 StVK + hinge cloth pinned at two corners, released
with 1 m/s out of plane, T = {T} s). Error: the largest vertex-position difference at T against a BDF2
reference at T/{REF_STEPS} Richardson-extrapolated with T/{REF_STEPS // 2} (correction
{res['reference_correction']:.2e} m, the reference's own error is far below it). Explicit critical step
(`drape info`): {res['critical_dt']:.3e} s, so symplectic Euler runs from n = {LEVELS[0]} steps.

{summary_table(res)}

{table(res)}

Backward Euler and Baraff-Witkin (its one-Newton-step linearisation, which here is indistinguishable) are
pre-asymptotic at the coarse steps (successive orders 0.8-0.94): their numerical damping removes the stiff in-plane
oscillation, an O(1) error on those modes until omega dt << 1. BDF2's successive orders overshoot 2 before
settling. The check (`validation/tests/test_case4_dynamics.py`) asserts the fitted order over the finest
{FIT_LEVELS} levels: 0.8-1.2 for the first-order schemes, 1.7-2.3 for BDF2.

{figure}

Reproduce: `validation/.venv/bin/python -c "import sys; sys.path.insert(0, 'validation'); from cases import case4; print(case4.section())"`
or run the notebook `validation/notebooks/04_dynamics.py`.
"""
