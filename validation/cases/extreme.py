"""Extreme configurations (issue 5): every scene of `docs/scenes/extreme/` run by the release `drape run`,
each reduced to one measured line and a pass/fail against the property the scene is there to show.

`run_all(drape, workdir)` returns one dict per case with keys `name`, `scene` (path relative to the
repository), `what`, `requirement`, `outcome` (one measured line, from summary.json and the VTU frames
read with meshio) and `passed`. docs/stability.md renders the list; `validation/tests/test_extreme.py`
asserts every `passed`. The Rust tests in `tests/extreme.rs` check the same properties more finely
(derivative checks, the patch test sweep over aspect ratios, the backward-Euler angular-momentum defect
per step) on the same scene files; here the point is that the shipped binary does what the tests say.

Every run goes into a fresh folder under `workdir` (drape refuses to overwrite another run's folder).
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np

import drapeval

SCENES = drapeval.REPO / "docs" / "scenes" / "extreme"


# --------------------------------------------------------------------------------------------------
# Running and reading
# --------------------------------------------------------------------------------------------------


class Run:
    """One `drape run` of a scene: its summary and its frames (positions, displacement, velocity)."""

    def __init__(self, drape: Path, scene: Path, out: Path):
        cmd = [str(drape), "run", str(scene), "--out", str(out), "-q"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise drapeval.DrapeError(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stderr}")
        self.out = out
        self.summary = json.loads((out / "summary.json").read_text())
        self.status = self.summary.get("status")

    def frame(self, file: str):
        mesh = drapeval.read_vtu(self.out / file)
        tri = np.asarray([c.data for c in mesh.cells if c.type == "triangle"][0], dtype=np.int64)
        x = np.asarray(mesh.points, dtype=float)
        u = np.asarray(mesh.point_data["displacement"], dtype=float)
        v = mesh.point_data.get("velocity")
        return x, x - u, tri, (None if v is None else np.asarray(v, dtype=float))

    def frames(self):
        """(step, time, x, rest, triangles, velocity or None) of every frame, in order."""
        for f in self.summary["frames"]:
            yield (f["step"], f["time"], *self.frame(f["file"]))

    def final(self):
        return self.frame(self.summary["final_state"])

    @property
    def newton(self) -> dict:
        return self.summary.get("newton") or {}

    def energies(self):
        """(total, elastic) per recorded frame."""
        rows = self.summary["energies"]
        total = np.array([r["total"] for r in rows])
        elastic = np.array([sum(r["potential"].values()) for r in rows])
        return total, elastic


def areas(x, tri):
    a, b, c = x[tri[:, 0]], x[tri[:, 1]], x[tri[:, 2]]
    n = np.cross(b - a, c - a)
    return 0.5 * np.linalg.norm(n, axis=1), n


def edge_strain(x, rest, tri):
    """RMS of |l / l_rest - 1| over the mesh edges."""
    edges = {tuple(sorted((int(t[i]), int(t[(i + 1) % 3])))) for t in tri for i in range(3)}
    e = np.array(sorted(edges))
    l1 = np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1)
    l0 = np.linalg.norm(rest[e[:, 0]] - rest[e[:, 1]], axis=1)
    return float(np.sqrt(np.mean((l1 / l0 - 1.0) ** 2)))


def dihedral_angles(x, tri):
    """The signed dihedral angle of every interior edge (drape's convention: atan2 of the face normals)."""
    owner = {}
    for t in tri:
        for i in range(3):
            owner[(int(t[i]), int(t[(i + 1) % 3]))] = int(t[(i + 2) % 3])
    out = []
    for (a, b), c in owner.items():
        d = owner.get((b, a))
        if d is None or a > b:
            continue
        e = x[b] - x[a]
        na = np.cross(e, x[c] - x[a])
        nb = np.cross(x[d] - x[a], e)
        out.append(math.atan2(np.dot(e, np.cross(na, nb)), np.linalg.norm(e) * np.dot(na, nb)))
    return np.array(out)


def momenta(m, x, v, about):
    p = (m[:, None] * v).sum(axis=0)
    r = x - about
    lm = (m[:, None] * np.cross(r, v)).sum(axis=0)
    scale = float((m * np.linalg.norm(r, axis=1) * np.linalg.norm(v, axis=1)).sum())
    return p, lm, scale


def lumped_masses(rest, tri, density):
    a, _ = areas(rest, tri)
    m = np.zeros(len(rest))
    for k in range(3):
        np.add.at(m, tri[:, k], a * density / 3.0)
    return m


def newton_line(run: Run) -> str:
    n = run.newton
    return (
        f"Newton: {n.get('unconverged_steps', 0)} of {run.summary['steps_completed']} steps not converged, "
        f"largest residual {n.get('residual_max', float('nan')):.1e}, at most {n.get('iterations_max')} iterations"
    )


# --------------------------------------------------------------------------------------------------
# The cases
# --------------------------------------------------------------------------------------------------


def _compression(run: Run) -> tuple[str, bool]:
    def width(x, rest):
        lo = np.abs(rest[:, 0] - 0.0) < 1e-9
        hi = np.abs(rest[:, 0] - 1.0) < 1e-9
        return x[hi, 0].mean() - x[lo, 0].mean()

    frames = list(run.frames())
    at_release = next(f for f in frames if f[0] == 200)
    squeezed = width(at_release[2], at_release[3])
    buckle = float(np.abs(at_release[2][:, 2]).max())
    x, rest, tri, _ = run.final()
    end = width(x, rest)
    j_min = min(float((areas(f[2], f[4])[0] / areas(f[3], f[4])[0]).min()) for f in frames)
    ok = (
        run.status == "completed"
        and abs(squeezed - 0.1) < 1e-9
        and buckle > 0.1
        and j_min > 0.1
        and end > 0.8
        and run.newton.get("unconverged_steps", 1) == 0
    )
    line = (
        f"width 1 m -> {squeezed:.3f} m at the release (out-of-plane buckle {buckle:.2f} m, smallest area "
        f"ratio {j_min:.2f}) -> {end:.3f} m 2 s after; {newton_line(run)}"
    )
    return line, ok


def _crumpled(run: Run) -> tuple[str, bool]:
    _, elastic = run.energies()
    frames = list(run.frames())
    s0 = edge_strain(frames[0][2], frames[0][3], frames[0][4])
    x, rest, tri, _ = run.final()
    s1 = edge_strain(x, rest, tri)
    ok = (
        run.status == "completed"
        and np.isfinite(elastic).all()
        and elastic[-1] < 1e-3 * elastic[0]
        and s0 > 0.3
        and s1 < 0.02
        and run.newton.get("unconverged_steps", 1) == 0
    )
    line = (
        f"elastic energy {elastic[0]:.3g} -> {elastic[-1]:.3g} J, RMS edge strain {s0:.3f} -> {s1:.1e}; "
        f"{newton_line(run)}"
    )
    return line, ok


def _reflected(run: Run) -> tuple[str, bool]:
    _, elastic = run.energies()
    frames = list(run.frames())
    flipped0 = int((areas(frames[0][2], frames[0][4])[1][:, 2] < 0).sum())
    x, rest, tri, _ = run.final()
    flipped1 = int((areas(x, tri)[1][:, 2] < 0).sum())
    j_min = min(float((areas(f[2], f[4])[0] / areas(f[3], f[4])[0]).min()) for f in frames)
    n = run.newton
    ok = (
        run.status == "completed"
        and flipped0 >= 2
        and flipped1 == 0
        and j_min > 1e-50
        and elastic[-1] < 1e-6 * elastic[0]
        and n.get("unconverged_steps", 1) == 0
    )
    line = (
        f"{flipped0} reflected triangles at the start, {flipped1} at the end; smallest area ratio over the frames "
        f"{j_min:.2f}; elastic energy {elastic[0]:.3g} -> {elastic[-1]:.2g} J; {newton_line(run)}"
    )
    return line, ok


def _hinge(run: Run) -> tuple[str, bool]:
    total, _ = run.energies()
    frames = list(run.frames())
    t0 = float(np.abs(dihedral_angles(frames[0][2], frames[0][4])).max())
    x, rest, tri, _ = run.final()
    t1 = float(np.abs(dihedral_angles(x, tri)).max())
    rise = float(np.max(np.diff(total)))
    ok = (
        run.status == "completed"
        and abs(math.pi - t0 - 1e-3) < 1e-9
        and t1 < 0.1
        and np.isfinite(total).all()
        and rise <= 1e-9 * total[0]
        and run.newton.get("unconverged_steps", 1) == 0
    )
    line = (
        f"fold pi - {math.pi - t0:.1e} rad -> {t1:.1e} rad; total energy {total[0]:.3g} -> {total[-1]:.2g} J, "
        f"never rising between frames (largest change {rise:.1e} J); {newton_line(run)}"
    )
    return line, ok


def _needle(run: Run) -> tuple[str, bool]:
    x, rest, tri, _ = run.final()
    a, _ = areas(rest, tri)
    l2 = np.max(
        [np.sum((rest[tri[:, i]] - rest[tri[:, (i + 1) % 3]]) ** 2, axis=1) for i in range(3)], axis=0
    )
    aspect = float((l2 / (2 * a)).max())
    sag = float(x[:, 2].min())
    j = areas(x, tri)[0] / a
    ok = (
        run.status == "completed"
        and abs(aspect - 1000) < 1e-3
        and sag < -0.2
        and j.min() > 0.1
        and run.newton.get("unconverged_steps", 1) == 0
    )
    line = (
        f"aspect ratio {aspect:.0f} accepted and simulated: lowest point {sag:.3f} m, smallest area ratio "
        f"{j.min():.3f}; {newton_line(run)}"
    )
    return line, ok


def _huge(run: Run) -> tuple[str, bool]:
    total, _ = run.energies()
    rise = float(np.max(np.diff(total) / np.abs(total[:-1])))
    n = run.newton
    ok = (
        run.status == "completed"
        and np.isfinite(total).all()
        and rise <= 1e-9
        and total[-1] < 1e-3 * total[0]
        and n.get("unconverged_steps", 1) == 0
    )
    line = (
        f"total energy {total[0]:.3g} -> {total[1]:.3g} J after one step -> {total[-1]:.2g} J, largest relative "
        f"change per step {rise:+.1e} (never a gain); {newton_line(run)}"
    )
    return line, ok


def _momentum_free(run: Run) -> tuple[str, bool]:
    frames = list(run.frames())
    rest, tri = frames[0][3], frames[0][4]
    m = lumped_masses(rest, tri, 0.2)
    p0, l0, _ = momenta(m, frames[0][2], frames[0][5], np.zeros(3))
    dp = dl = ps = ls = 0.0
    for f in frames:
        p, lm, scale = momenta(m, f[2], f[5], np.zeros(3))
        dp, dl = max(dp, float(np.linalg.norm(p - p0))), max(dl, float(np.linalg.norm(lm - l0)))
        ps = max(ps, float((m * np.linalg.norm(f[5], axis=1)).sum()))
        ls = max(ls, scale)
    ok = run.status == "completed" and dp <= 1e-12 * ps and dl <= 1e-12 * ls and np.linalg.norm(l0) > 0
    line = (
        f"over {run.summary['steps_completed']} symplectic steps: |P - P0| = {dp:.1e} (scale {ps:.2g} kg m/s), "
        f"|L - L0| = {dl:.1e} (scale {ls:.2g} kg m^2/s)"
    )
    return line, ok


def _one_pin(run: Run) -> tuple[str, bool]:
    frames = list(run.frames())
    rest, tri = frames[0][3], frames[0][4]
    m = lumped_masses(rest, tri, 0.2)
    pin = int(np.argmin(np.linalg.norm(rest, axis=1)))  # the corner x0y0 at the origin
    lmax = smax = 0.0
    for f in frames:
        _, lm, scale = momenta(m, f[2], f[5], f[2][pin])
        lmax, smax = max(lmax, float(np.linalg.norm(lm))), max(smax, scale)
    ok = run.status == "completed" and smax > 0 and lmax <= 1e-12 * smax
    line = f"|L about the pin| <= {lmax:.1e} while sum m |x - p| |v| reaches {smax:.2g} kg m^2/s"
    return line, ok


CASES = [
    (
        "heavy compression",
        "compression.toml",
        "a 1 m cloth squeezed to 10% of its width by two moving pinned edges over 2 s, then released "
        "(`release_at`); backward Euler, neo-Hookean + hinge",
        "no NaN, every step converged, it buckles out of plane, and after the release the width recovers "
        "to > 0.8 m",
        _compression,
    ),
    (
        "crumpled random start",
        "crumpled.toml",
        "every vertex of a 0.5 m cloth started at a seeded random point of a 0.1 m cube (`random = box`)",
        "no NaN, every step converged, elastic energy falls by > 1000x, RMS edge strain < 2% at the end",
        _crumpled,
    ),
    (
        "reflected neo-Hookean triangles",
        "neo_hookean_reflected.toml",
        "a neo-Hookean patch started with its centre vertex pushed past its neighbour (reflected, "
        "normal-flipped triangles: J > 0 for a membrane in 3D); collapsed starts (J = 0) are refused, "
        "see tests/extreme.rs",
        "no NaN, no accepted state with a collapsed triangle, every normal back to +z, energy falls > 1e6x; "
        "every step converged, near rest too",
        _reflected,
    ),
    (
        "hinge folded to pi",
        "hinge_folded.toml",
        "a strip folded in half to a dihedral angle of pi - 1e-3, unfolding under bending",
        "finite energy that never rises (backward Euler, no external work), fold opens to < 0.1 rad, every "
        "step converged",
        _hinge,
    ),
    (
        "needle triangle",
        "needle.toml",
        "a hanging cloth with an aspect-ratio-1000 cap triangle (drape-mesh accepts up to 5e9; the patch-test "
        "sweep 1e2..1e12 is in tests/extreme.rs)",
        "loads and runs: every step converged, the cloth hangs (> 0.2 m), no triangle collapses",
        _needle,
    ),
    (
        "huge velocity, huge stiffness",
        "huge_velocity_stiff.toml",
        "E = 1e9 Pa cloth pinned at one corner, every free vertex at 1000 m/s, backward Euler at dt = 1/30 s",
        "no NaN, total energy never grows, falls > 1000x, every step converged",
        _huge,
    ),
    (
        "free cloth momentum",
        "free_momentum.toml",
        "no pins, no gravity, a perturbed drifting cloth, symplectic Euler",
        "linear and angular momentum conserved to 1e-12 of their scale (round-off) over every frame",
        _momentum_free,
    ),
    (
        "one pinned vertex",
        "one_pin_bending.toml",
        "one pinned corner, zero gravity, bent start at rest, membrane + hinge bending, symplectic Euler",
        "angular momentum about the pin stays zero to 1e-12 of its scale (no spurious torque from bending)",
        _one_pin,
    ),
]


def run_all(drape: Path, workdir: Path) -> list[dict]:
    """Runs every extreme scene with `drape` into fresh folders under `workdir`; one dict per case."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    results = []
    for name, file, what, requirement, measure in CASES:
        scene = SCENES / file
        out = workdir / Path(file).stem
        k = 1
        while out.exists():
            out = workdir / f"{Path(file).stem}_{k}"
            k += 1
        try:
            outcome, passed = measure(Run(Path(drape), scene, out))
        except (drapeval.DrapeError, KeyError, StopIteration, ValueError) as e:
            outcome, passed = f"run failed: {e}", False
        results.append(
            {
                "name": name,
                "scene": str(scene.relative_to(drapeval.REPO)),
                "what": what,
                "requirement": requirement,
                "outcome": outcome,
                "passed": bool(passed),
            }
        )
    return results


if __name__ == "__main__":
    import sys
    import tempfile

    for r in run_all(drapeval.drape_binary(), Path(tempfile.mkdtemp(prefix="extreme_"))):
        print(f"[{'pass' if r['passed'] else 'FAIL'}] {r['name']}: {r['outcome']}", file=sys.stdout)
