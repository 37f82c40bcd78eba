"""Case 7: the stability study. Stiffness swept over six decades against the time step over four, for every
integrator, with `drape stability` (docs/stability.md explains the cell, the status and the bisection).

Scenes:

* `validation/scenes/stability_membrane.toml`: a 6x6 StVK + hinge cloth pinned at two corners, no gravity,
  no drag, no wind (nothing does work on it). Young's modulus 1e2 .. 1e8 Pa (one per decade), density
  fixed, dt 1e-5 .. 1e-1 s, the five integrators, each cell `STEPS` steps from the rest state plus a seeded
  perturbation of 1e-3 of the mean edge length.
* `validation/scenes/stability_springs.toml`: a 6x6 springs-only cloth (structural, shear, bend), a little
  drag, structural k 1e2 .. 1e8 N/m (shear and bend scaled alike), the five integrators and the
  mass-spring baseline (drape-springs' own symplectic Euler).
* `validation/scenes/stability_springs_raw.toml`: the same cloth, implicit integrators only, on the raw
  elastic Hessian (`projection = "none"`, which Baraff-Witkin does not use by default: its default is the
  per-element clamp, and this study is the evidence for that default).

The first two run with `--bisect`: every explicit integrator's largest stable dt is bracketed to 0.5% on log(dt).
The issue's three claims, asserted by `validation/tests/test_case7_stability.py` on these tables:

1. the explicit critical time step (symplectic Euler, drape's and the baseline's) agrees with
   2/omega_max (omega_max^2 the top eigenvalue of M^-1 K at rest) within 10%; it scales as
   stiffness^(-1/2) (omega ~ sqrt(E / rho));
2. the implicit integrators never blow up: no backward Euler or BDF2 cell is `unstable` (both minimise
   an incremental potential, so every step is a descent), nor any Baraff-Witkin cell with its default,
   clamped Hessian; every `failed` cell carries its residual (non-converged Newton steps) or its solver
   message. Baraff-Witkin on the raw, indefinite spring Hessian (`springs-raw`) is *not* covered: it is one
   linear solve with no descent guarantee, and that study records where it blows up (`unusual_cells`);
3. backward Euler with no external work never gains energy: its largest per-step energy change is
   <= 1e-8 of the energy scale (Newton's force-balance tolerance) in every cell.

Forward Euler has no 2/omega_max limit (undamped it is unstable at every dt); its measured value is
compared with the finite-horizon estimate and, with drag, with gamma/omega^2 (see `critical_rows`).

`drape stability` writes stability.json; the studies are cached in `validation/figures/case7/` and rerun
only when the scene, the arguments or the binary change (so the notebook reuses the test's runs).
"""

from __future__ import annotations

import functools
import json
import subprocess
from pathlib import Path

import numpy as np

import drapeval

STEPS = 200
"""Steps per cell."""
STIFFNESS = tuple(10.0**e for e in range(2, 9))
"""Young's modulus (Pa) or structural spring stiffness (N/m)."""
DT = tuple(10.0**e for e in range(-5, 0))
"""Time steps (s)."""
EXPLICIT = ("forward-euler", "symplectic-euler", "baseline")
IMPLICIT = ("backward-euler", "baraff-witkin", "bdf2")
TOLERANCE = 0.10
"""Claim 1: |measured / (2 / omega_max) - 1| <= TOLERANCE."""
ENERGY_GAIN = 1e-8
"""Claim 3: backward Euler's max per-step energy gain, relative to the energy scale."""

_YOUNG = ["--young", ",".join(f"{k:g}" for k in STIFFNESS)]
_SPRING_K = ["--spring-k", ",".join(f"{k:g}" for k in STIFFNESS)]
STUDIES = {
    "membrane": ("stability_membrane.toml", [*_YOUNG, "--bisect"]),
    "springs": ("stability_springs.toml", [*_SPRING_K, "--bisect"]),
    "springs-raw": ("stability_springs_raw.toml", [*_SPRING_K, "--integrators", ",".join(IMPLICIT)]),
}
"""name: (scene in validation/scenes, arguments). springs-raw: the implicit integrators only, on the raw
elastic Hessian (the scene's `projection = "none"`, Baraff-Witkin included)."""
CACHE = drapeval.FIGURES / "case7"


def _args(name: str) -> list[str]:
    scene, sweep = STUDIES[name]
    return [
        "stability",
        str(drapeval.SCENES / scene),
        *sweep,
        "--dt",
        ",".join(f"{d:g}" for d in DT),
        "--steps",
        str(STEPS),
        "-q",
        "--force",
    ]


def _key(name: str) -> dict:
    """What a cached study must match: the arguments, the binary's modification time, the scene text."""
    return {
        "args": _args(name),
        "binary_mtime": drapeval.drape_binary().stat().st_mtime,
        "scene": (drapeval.SCENES / STUDIES[name][0]).read_text(),
    }


def _cached(name: str) -> bool:
    out = CACHE / name
    stamp = out / "case7_key.json"
    return stamp.is_file() and (out / "stability.json").is_file() and json.loads(stamp.read_text()) == _key(name)


def run_studies(names=tuple(STUDIES)) -> None:
    """Runs the studies in `names` that are not cached, all at once (one process each: the machine's cores
    share them), and records their keys."""
    drape = drapeval.drape_binary()
    todo = [n for n in names if not _cached(n)]
    procs = []
    for name in todo:
        out = CACHE / name
        out.mkdir(parents=True, exist_ok=True)
        (out / "case7_key.json").unlink(missing_ok=True)
        cmd = [str(drape), *_args(name), "--out", str(out)]
        procs.append((name, cmd, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)))
    errors = []
    for name, cmd, proc in procs:
        _, err = proc.communicate()
        if proc.returncode != 0:
            errors.append(f"{' '.join(cmd)} exited {proc.returncode}:\n{err}")
        else:
            (CACHE / name / "case7_key.json").write_text(json.dumps(_key(name)))
    if errors:
        raise drapeval.DrapeError("\n".join(errors))


@functools.cache
def study(name: str) -> dict:
    """stability.json of study `name` (a key of STUDIES), run by the release binary (or cached); the first
    call runs every uncached study concurrently."""
    if not _cached(name):
        run_studies()
    return json.loads((CACHE / name / "stability.json").read_text())


def cells(s: dict, integrator: str | None = None) -> list[dict]:
    """The cells of a study, optionally of one integrator."""
    return [c for c in s["cells"] if integrator is None or c["integrator"] == integrator]


def critical_rows(s: dict) -> list[dict]:
    """One row per explicit integrator and stiffness: the estimate 2/omega_max, the bisected critical dt
    (largest stable), their ratio; for forward Euler the finite-horizon estimate h_N, with
    (1 - h gamma + h^2 omega^2)^N = GROWTH_LIMIT, and (with drag) gamma/omega^2."""
    rows = []
    for c in s["critical"]:
        rows.append(
            {
                "integrator": c["integrator"],
                "stiffness": c["stiffness"],
                "estimate": c["symplectic_estimate"],
                "measured": c["measured_stable"],
                "unstable_at": c["measured_unstable"],
                "ratio": (c["measured_stable"] / c["symplectic_estimate"]) if c["measured_stable"] else None,
                "horizon": c["horizon_estimate"],
                "horizon_ratio": c["horizon_ratio"],
                "drag_estimate": c["drag_estimate"],
                "baseline_bound": c["baseline_bound"],
            }
        )
    return rows


def slope(s: dict, integrator: str) -> float:
    """Least-squares slope of log(measured critical dt) against log(stiffness): -1/2 expected."""
    r = [(c["stiffness"], c["measured"]) for c in critical_rows(s) if c["integrator"] == integrator and c["measured"]]
    k, dt = np.array(r).T
    return float(np.polyfit(np.log(k), np.log(dt), 1)[0])


def status_counts(s: dict) -> dict[str, dict[str, int]]:
    """Per integrator, the number of stable / unstable / failed cells."""
    out = {}
    for name in s["parameters"]["integrators"]:
        cs = cells(s, name)
        out[name] = {st: sum(c["status"] == st for c in cs) for st in ("stable", "unstable", "failed")}
    return out


def summary_rows(s: dict) -> list[list]:
    """Per integrator: cell counts by status, the largest per-step energy gain and the final drift
    (relative to the energy scale, over the stable cells), Newton iterations (mean of means, max), and
    the largest residual of a failed cell."""
    rows = []
    for name, n in status_counts(s).items():
        cs = cells(s, name)
        ok = [c for c in cs if c["status"] == "stable"]
        failed = [c for c in cs if c["status"] == "failed"]
        rows.append(
            [
                name,
                n["stable"],
                n["unstable"],
                n["failed"],
                max((c["max_step_gain_rel"] for c in ok), default=None),
                min((c["energy_drift"] for c in ok), default=None),
                max((c["energy_drift"] for c in ok), default=None),
                float(np.mean([c["newton_mean"] for c in cs])),
                max(c["newton_max"] for c in cs),
                max((c["max_residual"] for c in failed), default=None),
                float(sum(c["wall_time"] for c in cs)),
            ]
        )
    return rows


def summary_table(s: dict) -> str:
    return drapeval.markdown_table(
        [
            "integrator",
            "stable",
            "unstable",
            "failed",
            "max step gain / scale (stable)",
            "min drift",
            "max drift",
            "Newton its (mean)",
            "Newton its (max)",
            "max residual (failed)",
            "wall (s)",
        ],
        summary_rows(s),
        fmt={4: "{:.2e}", 5: "{:.3f}", 6: "{:.2e}", 7: "{:.2f}", 9: "{:.2e}", 10: "{:.2f}"},
    )


def critical_table(s: dict) -> str:
    rows = [
        [
            r["integrator"],
            r["stiffness"],
            r["estimate"],
            r["measured"],
            r["ratio"],
            r["horizon"],
            r["horizon_ratio"],
            r["drag_estimate"] if r["integrator"] == "forward-euler" else None,
            r["baseline_bound"],
        ]
        for r in critical_rows(s)
    ]
    rows.sort(key=lambda r: (EXPLICIT.index(r[0]), r[1]))
    return drapeval.markdown_table(
        [
            "integrator",
            "stiffness",
            "2/omega_max (s)",
            "measured (s)",
            "measured / estimate",
            "FE horizon h_N (s)",
            "measured / h_N",
            "FE drag gamma/omega^2 (s)",
            "baseline Gershgorin bound (s)",
        ],
        rows,
        fmt={1: "{:.0e}", 2: "{:.4e}", 3: "{:.4e}", 4: "{:.4f}", 5: "{:.4e}", 6: "{:.4f}", 7: "{:.3e}", 8: "{:.3e}"},
    )


def unusual_cells(s: dict) -> list[dict]:
    """Cells worth a sentence: failed cells, implicit cells that gained energy in some step (by more
    than ENERGY_GAIN of the scale), unstable implicit cells."""
    out = []
    for c in s["cells"]:
        if c["status"] == "failed" or (
            c["integrator"] in IMPLICIT and (c["status"] == "unstable" or c["max_step_gain_rel"] > ENERGY_GAIN)
        ):
            out.append(c)
    return out


COLORS = {"stable": (0.35, 0.7, 0.35), "unstable": (0.82, 0.24, 0.24), "failed": (0.94, 0.63, 0.16)}


def plot_map(s: dict, path=None, title: str = ""):
    """The stability map: one panel per integrator, log dt on x, log stiffness on y, a coloured cell per
    status; the estimate 2/omega_max (dashed) and the measured critical dt (dots) on the explicit panels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = s["parameters"]
    names = p["integrators"]
    dt, k = np.array(p["dt"]), np.array(p["stiffness"])

    def edges(v):
        lv = np.log10(v)
        step = np.diff(lv).mean() if len(lv) > 1 else 1.0
        return 10 ** np.concatenate([[lv[0] - step / 2], (lv[1:] + lv[:-1]) / 2, [lv[-1] + step / 2]])

    xe, ye = edges(dt), edges(k)
    ncol = min(3, len(names))
    nrow = -(-len(names) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.1 * nrow), squeeze=False, sharex=True, sharey=True)
    crit = critical_rows(s)
    for ax, name in zip(axes.flat, names):
        img = np.ones((len(k), len(dt), 3))
        for c in cells(s, name):
            img[list(k).index(c["stiffness"]), list(dt).index(c["dt"])] = COLORS[c["status"]]
        ax.pcolormesh(xe, ye, img, shading="flat")
        rows = [r for r in crit if r["integrator"] == name]
        if rows:
            ax.plot([r["estimate"] for r in rows], [r["stiffness"] for r in rows], "k--", lw=1.2, label="2/omega_max")
            m = [(r["measured"], r["stiffness"]) for r in rows if r["measured"]]
            if m:
                ax.plot(*zip(*m), "o", color="navy", ms=4, label="measured")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(xe[0], xe[-1])
        ax.set_ylim(ye[0], ye[-1])
        ax.set_title(name, fontsize=10)
    for ax in axes.flat[len(names):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("dt (s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("E (Pa)" if p["axis"] == "young" else "k (N/m)")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in COLORS.values()]
    fig.legend(handles, list(COLORS), loc="lower right", fontsize=8, ncol=3)
    fig.suptitle(title or f"stability map ({STEPS} steps per cell; dashed 2/omega_max, dots measured)", fontsize=10)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=80)
    return fig


def plot_critical(studies: dict, path=None):
    """Critical dt against stiffness, measured (markers) against the estimate 2/omega_max (lines), per
    study and explicit integrator, with the slope -1/2 (omega ~ sqrt(stiffness))."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(studies), figsize=(5.2 * len(studies), 4), squeeze=False)
    marks = {"symplectic-euler": "o", "baseline": "x", "forward-euler": "s"}
    for ax, (label, s) in zip(axes[0], studies.items()):
        rows = critical_rows(s)
        k = np.array(sorted({r["stiffness"] for r in rows}))
        est = [next(r["estimate"] for r in rows if r["stiffness"] == kk) for kk in k]
        ax.loglog(k, est, "k-", lw=1, label="2/omega_max (estimate)")
        for name in EXPLICIT:
            m = [(r["stiffness"], r["measured"]) for r in rows if r["integrator"] == name and r["measured"]]
            if m:
                ax.loglog(*zip(*m), marks[name], ms=6, mfc="none", label=f"{name} measured (slope {slope(s, name):.3f})")
            h = [(r["stiffness"], r["horizon"]) for r in rows if r["integrator"] == name and r["horizon"]]
            if h:
                ax.loglog(*zip(*h), ":", color="gray", label="forward Euler horizon h_N")
        ax.set_xlabel("E (Pa)" if s["parameters"]["axis"] == "young" else "structural k (N/m)")
        ax.set_ylabel("critical dt (s)")
        ax.set_title(label, fontsize=10)
        ax.legend(fontsize=7)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=80)
    return fig
