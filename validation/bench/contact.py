"""Contact benchmark (issue 21): drape's contact barrier and CCD step bound against the IPC Toolkit on the
same configurations, in the same run; with flags, a cloth dropped on a sphere and the cost of a scene
without obstacles against the commit before contact.

    validation/.venv/bin/python validation/bench/contact.py [--rounds 3] [--no-default] [--sphere]
        [--repeats 1] [--pre-contact 7e80e82] [--pre-contact-runs 5] [--verbose]

**Default (about two minutes).** The configurations of `crates/contact/benches/contact.rs`, built here
by the same formulas (the functions below have the bench's names; both are analytic and deterministic, so
no file is exchanged): a 101^2 cloth 0.2-0.8 mm above the plane z = 0; a 34^2 cloth 0.2-0.8 mm above a
bumpy ground mesh (20,000 triangles), about 10.6k collisions; a 101^2 cloth moving from 5 mm above the
ground to 5 mm below it. d-hat 1 mm, kappa 1, thickness 0. For each, ipctk 1.6.1's

* `NormalCollisions.build` (broad and narrow phase), `BarrierPotential` value, gradient and Hessian with
  `PSDProjectionMethod.CLAMP`;
* `compute_collision_free_stepsize` with `AdditiveCCD()` (its default conservative rescaling 0.9, which
  drape's bound uses too) and ipctk's default broad phase;

are timed with `ipctk.set_num_threads(1)` and `(2)`, best of `--rounds` rounds of repeats, in rounds before
and after drape's: the cargo bench (`cargo bench -p drape-contact --bench contact -- barrier ccd`, the
release profile, run as a subprocess; its `RESULT` lines are parsed). The collision counts and energies of
the two codes are printed side by side (they must agree: that the configurations are the same is checked,
not assumed). ipctk's collision mesh is the cloth and the ground together with
`make_connected_components_filter`, so that it sees the cloth-ground pairs only, as drape does; ipctk's
plane is a `Hyperplane` in `CollisionMesh.planes` (its collisions built from `Candidates`: ipctk 1.6.1's
`NormalCollisions.build(mesh, ...)` skips the mesh's planes). ipctk has no analytic sphere, so the sphere
figures are drape's alone (in the cargo bench).

**`--sphere` (about 6 minutes a repeat).** `drape run` (release) on a 1 m cloth of 128 x 128
cells (129^2 = 16,641 vertices; StVK + hinge, E = 1e5 Pa, h = 1 mm, 0.2 kg/m^2, drag 0.002) dropped from
5 cm above a sphere of radius 0.25 m (frictionless, d-hat 1 mm, automatic kappa), 2 s at dt = 1/60 with
backward Euler, and the same scene without the sphere, alternately: time per step, Newton iterations per
step, from summary.json. summary.json's timing has no split by term, so contact's share is measured two
ways: (a) by difference, the assembly time per Newton iteration with the sphere minus without; (b) the
cargo bench's `settled` section on the final state (written as an OBJ), which times each contact call a
Newton step makes (begin_step and init_stiffness once, then per iteration gradient_hessian, max_step,
accept, one value per line-search trial), combined with the run's counts of iterations and trials.

**`--pre-contact COMMIT`.** "A scene without obstacles costs what it costs today": the embedded default
scene (`drape run` without a scene file) with today's release binary and with COMMIT's, built in a
worktree at /tmp/pre-contact (CARGO_TARGET_DIR=/tmp/pre-contact-target), `--pre-contact-runs` (5) runs
each, alternately; the medians (and the fastest). The worktree is removed afterwards.

Prints figures only; nothing is asserted about time. The machine is shared: best-of figures are the
reproducible ones.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import drapeval  # noqa: E402

REPO = drapeval.REPO
DHAT = 1e-3
KAPPA = 1.0
GROUND_CELLS = 100
ANGLE = 0.3


# --- the configurations (crates/contact/benches/contact.rs has the same functions) -------------------


def ground_height(x, y):
    """The ground's height at (x, y) (m)."""
    return 0.01 * np.sin(3.0 * x) * np.cos(2.0 * y)


def clearance(x, y):
    """A cloth vertex's gap above the obstacle at (x, y): 0.2-0.8 d-hat (m)."""
    return DHAT * (0.5 + 0.3 * np.sin(17.0 * x + 11.0 * y))


def grid_triangles(nx: int, ny: int) -> np.ndarray:
    """The triangles of a grid of (nx + 1) x (ny + 1) vertices numbered row by row."""
    t = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            t += [[a, a + 1, a + nx + 2], [a, a + nx + 2, a + nx + 1]]
    return np.array(t, dtype=np.int32)


def ground() -> tuple[np.ndarray, np.ndarray]:
    """The bumpy ground: GROUND_CELLS^2 cells over [-1, 1]^2."""
    n = GROUND_CELLS
    k = np.arange((n + 1) ** 2)
    u, v = -1.0 + 2.0 * (k % (n + 1)) / n, -1.0 + 2.0 * (k // (n + 1)) / n
    return np.stack([u, v, ground_height(u, v)], axis=1), grid_triangles(n, n)


def cloth(cells: int, side: float) -> tuple[np.ndarray, np.ndarray]:
    """A square cloth of cells^2 cells and side `side` (m), centred at the origin, turned by ANGLE, at z = 0."""
    n = cells + 1
    k = np.arange(n * n)
    u, v = -0.5 * side + side * (k % n) / cells, -0.5 * side + side * (k // n) / cells
    c, s = math.cos(ANGLE), math.sin(ANGLE)
    return np.stack([c * u - s * v, s * u + c * v, np.zeros(n * n)], axis=1), grid_triangles(cells, cells)


def plane_cloth():
    """The plane configuration: a 1 m cloth of 101^2 vertices `clearance` above z = 0."""
    x, t = cloth(100, 1.0)
    x[:, 2] = clearance(x[:, 0], x[:, 1])
    return x, t


def ground_cloth():
    """The mesh configuration: a 0.66 m cloth of 34^2 vertices `clearance` above the ground's height."""
    x, t = cloth(33, 0.66)
    x[:, 2] = ground_height(x[:, 0], x[:, 1]) + clearance(x[:, 0], x[:, 1])
    return x, t


def ccd_trajectory():
    """The CCD configuration: a 1 m cloth of 101^2 vertices from 5 mm above the ground to 5 mm below it,
    sheared by up to 2 mm: start positions, step, triangles."""
    flat, t = cloth(100, 1.0)
    x0 = flat.copy()
    x0[:, 2] = ground_height(flat[:, 0], flat[:, 1]) + 5e-3
    x, y = flat[:, 0], flat[:, 1]
    dx = np.stack([2e-3 * np.sin(5.0 * y), 2e-3 * np.cos(4.0 * x), np.full(len(flat), -1e-2)], axis=1)
    return x0, dx, t


# --- ipctk -------------------------------------------------------------------------------------------


def _ipctk():
    import ipctk

    ipctk.set_logger_level(ipctk.LoggerLevel.error)
    return ipctk


def _cloth_and_ground(ipctk, xc, fc):
    """ipctk's collision mesh of the cloth and the ground, cloth-ground pairs only; stacked positions."""
    vg, fg = ground()
    v = np.vstack([xc, vg])
    f = np.vstack([fc, fg + len(xc)]).astype(np.int32)
    mesh = ipctk.CollisionMesh(v, ipctk.edges(f), f)
    mesh.can_collide = ipctk.make_connected_components_filter(f)
    return mesh, np.asfortranarray(v)


def _best(fn, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


class IpctkCase:
    """One configuration as ipctk sees it, and the best times seen so far per thread count."""

    def __init__(self, ipctk, name: str):
        self.ipctk, self.name = ipctk, name
        self.best: dict[tuple[str, int], float] = {}
        if name == "plane":
            x, f = plane_cloth()
            self.mesh = ipctk.CollisionMesh(x, ipctk.edges(f), f.astype(np.int32))
            self.mesh.planes = [ipctk.Hyperplane(np.array([0.0, 0.0, 1.0]), np.zeros(3))]
            self.v = np.asfortranarray(x)
        elif name == "mesh":
            x, f = ground_cloth()
            self.mesh, self.v = _cloth_and_ground(ipctk, x, f)
        else:
            x0, dx, f = ccd_trajectory()
            self.mesh, self.v = _cloth_and_ground(ipctk, x0, f)
            self.v1 = self.v.copy(order="F")
            self.v1[: len(x0)] += dx
        self.potential = ipctk.BarrierPotential(DHAT, KAPPA)
        if name != "ccd":
            self.collisions = self.build()
            self.energy = self.potential(self.collisions, self.mesh, self.v)
            self.count = len(self.collisions)
            self.kinds = {
                "vertex-vertex": len(self.collisions.vv_collisions),
                "edge-vertex": len(self.collisions.ev_collisions),
                "edge-edge": len(self.collisions.ee_collisions),
                "face-vertex": len(self.collisions.fv_collisions),
                "plane-vertex": len(self.collisions.pv_collisions),
            }
        else:
            self.bound = self.step()

    def build(self):
        ipctk = self.ipctk
        c = ipctk.NormalCollisions()
        if self.name == "plane":
            cand = ipctk.Candidates()
            cand.build(self.mesh, self.v, DHAT)
            c.build(cand, self.mesh, self.v, DHAT)
        else:
            c.build(self.mesh, self.v, DHAT)
        return c

    def step(self):
        ipctk = self.ipctk
        return ipctk.compute_collision_free_stepsize(self.mesh, self.v, self.v1, 0.0, None, ipctk.AdditiveCCD())

    def round(self, repeats: int):
        ipctk = self.ipctk
        for threads in (1, 2):
            ipctk.set_num_threads(threads)
            if self.name == "ccd":
                calls = {"step": self.step}
            else:
                c, m, v, b = self.collisions, self.mesh, self.v, self.potential
                calls = {
                    "build": self.build,
                    "value": lambda: b(c, m, v),
                    "gradient": lambda: b.gradient(c, m, v),
                    "hessian": lambda: b.hessian(c, m, v, ipctk.PSDProjectionMethod.CLAMP),
                }
            for what, fn in calls.items():
                key = (what, threads)
                self.best[key] = min(self.best.get(key, math.inf), _best(fn, repeats))
        ipctk.set_num_threads(os.cpu_count() or 1)

    def total(self, threads: int) -> float:
        """value + gradient + projected Hessian (without building the collisions)."""
        return sum(self.best[(w, threads)] for w in ("value", "gradient", "hessian"))


# --- drape's cargo bench --------------------------------------------------------------------------------


def cargo_bench(sections: list[str], env: dict | None = None, verbose: bool = False) -> list[dict]:
    """Runs the cargo bench's `sections` (release profile) and returns its RESULT records."""
    cmd = ["cargo", "bench", "--quiet", "-p", "drape-contact", "--bench", "contact", "--", *sections]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, env={**os.environ, **(env or {})})
    if done.returncode != 0:
        raise drapeval.DrapeError(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stderr}")
    if verbose:
        print("\n".join(line for line in done.stdout.splitlines() if not line.startswith("RESULT")))
    return [json.loads(line[len("RESULT "):]) for line in done.stdout.splitlines() if line.startswith("RESULT ")]


def us(seconds: float, pairs: int) -> float:
    return seconds * 1e6 / pairs


def default_benchmark(rounds: int, verbose: bool):
    ipctk = _ipctk()
    cases = {name: IpctkCase(ipctk, name) for name in ("plane", "mesh", "ccd")}
    repeats = {"plane": 5, "mesh": 3, "ccd": 3}
    first = rounds - rounds // 2
    for _ in range(first):
        for name, case in cases.items():
            case.round(repeats[name])
    records = cargo_bench(["barrier", "ccd"], verbose=verbose)
    for _ in range(rounds - first):
        for name, case in cases.items():
            case.round(repeats[name])
    drape = {(r["section"], r.get("obstacle")): r for r in records}

    print("## Barrier value + gradient + projected Hessian, per collision")
    print()
    print(f"d-hat {DHAT} m, kappa {KAPPA}, clamp projection; best of rounds; us per collision")
    print()
    rows = []
    for name in ("plane", "sphere", "mesh"):
        d = drape[("barrier", name)]
        n = d["collisions"]
        case = cases.get(name)
        if case is None:
            rows.append([name, n, "-", "-", "-", us(d["term_1"], n), us(d["term_2"], n), "-", "-", "-", "-",
                         us(d["kernel_1"], n), "-"])
            continue
        rel = abs(d["energy"] - case.energy) / case.energy
        rows.append([
            name, n, case.count, f"{rel:.1e}",
            us(case.best[("build", 1)], n),
            us(d["term_1"], n), us(d["term_2"], n),
            us(case.total(1), n), us(case.total(2), n),
            us(case.best[("hessian", 1)], n),
            f"{case.total(1) / d['term_1']:.2f}",
            us(d["kernel_1"], n),
            us(d["cold_1"], n) if "cold_1" in d else "-",
        ])
        if name == "mesh":
            cold_ipctk = case.total(1) + case.best[("build", 1)]
            rows[-1][-1] = f"{us(d['cold_1'], n):.2f} (ipctk with build: {us(cold_ipctk, n):.2f})"
    print(drapeval.markdown_table(
        ["obstacle", "drape collisions", "ipctk collisions", "energy rel. diff", "ipctk build",
         "drape 1 thread", "drape 2 threads", "ipctk v+g+H 1 thread", "ipctk 2 threads", "ipctk H alone",
         "ipctk / drape (1 thread)", "drape kernel", "drape cold (broad phase)"],
        rows, fmt={k: "{:.2f}" for k in range(4, 13)}))
    print()
    for name in ("plane", "mesh"):
        print(f"{name}: drape kinds {drape[('barrier', name)]['kinds']}; ipctk kinds {cases[name].kinds}")
    kernels = [r for r in records if r["section"] == "kernel"]
    print("drape kernel per pair by cloth nodes (mesh; collisions, and the AD derivatives alone): " + ", ".join(
        f"{r['cloth_nodes']} nodes {r['per_pair'] * 1e6:.2f} us ({r['collisions']}; {r['derivatives'] * 1e6:.2f} us)"
        for r in kernels))
    print()

    c = cases["ccd"]
    d = drape[("ccd", None)]
    print("## Collision-free step size of a whole step (101^2 cloth onto the ground)")
    print()
    print(drapeval.markdown_table(
        ["code", "bound", "1 thread", "2 threads"],
        [["drape max_step", repr(d["bound"]), f"{d['time_1'] * 1e3:.1f} ms", f"{d['time_2'] * 1e3:.1f} ms"],
         ["ipctk AdditiveCCD", repr(c.bound), f"{c.best[('step', 1)] * 1e3:.1f} ms",
          f"{c.best[('step', 2)] * 1e3:.1f} ms"],
         ["ipctk / drape", "", f"{c.best[('step', 1)] / d['time_1']:.2f}",
          f"{c.best[('step', 2)] / d['time_2']:.2f}"]]))
    print(f"\nthe same bound: {d['bound'] == c.bound} (relative difference {abs(d['bound'] - c.bound) / c.bound:.1e})")
    print()


# --- the cloth on a sphere -----------------------------------------------------------------------------


def sphere_scene(with_sphere: bool, cells: int = 128, duration: float = 2.0, every: int = 120) -> str:
    obstacle = (
        '[[obstacle]]\nkind = "sphere"\ncentre = [0, 0, 0]\nradius = 0.25\n[contact]\ndistance = 1e-3\n'
        if with_sphere else ""
    )
    material = "young = 1e5\npoisson = 0.3\nthickness = 1e-3\n"
    return f"""
[mesh]
grid = {{ size = [1.0, 1.0], cells = [{cells}, {cells}], origin = [-0.5, -0.5, 0.3] }}
[mass]
density = 0.2
[[energy]]
kind = "stvk"
{material}
[[energy]]
kind = "hinge"
{material}
{obstacle}
[load]
gravity = [0.0, 0.0, -9.81]
drag = 0.002
[solve]
kind = "backward-euler"
dt = 0.016666666666666666
duration = {duration}
[output]
every = {every}
fields = ["displacement"]
"""


def write_obj(path: Path, v: np.ndarray, f: np.ndarray) -> Path:
    lines = [f"v {float(a)!r} {float(b)!r} {float(c)!r}" for a, b, c in v]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    path.write_text("\n".join(lines) + "\n")
    return path


def sphere_benchmark(repeats: int, verbose: bool):
    runs = {True: [], False: []}
    for _ in range(repeats):
        for with_sphere in (True, False):
            t = time.perf_counter()
            r = drapeval.run_scene(sphere_scene(with_sphere))
            runs[with_sphere].append((time.perf_counter() - t, r))
    rows = []
    per_iteration = {}
    for with_sphere, rs in runs.items():
        _, r = min(rs, key=lambda p: p[1].summary["timing"]["total"])
        s = r.summary
        steps = s["steps_completed"]
        its = s["newton"]["iterations_total"]
        tm = s["timing"]
        # assembly per Newton iteration: each iteration assembles once, and each step once more to confirm
        per_iteration[with_sphere] = tm["assembly"] / (its + steps)
        rows.append([
            "sphere" if with_sphere else "no obstacle", steps,
            f"{tm['total'] / steps:.3f} s", f"{its / steps:.2f}",
            f"{s['newton']['line_search_backtracks'] / steps:.2f}",
            f"{tm['assembly'] / steps:.3f} s", f"{tm['factorization'] / steps:.3f} s", f"{tm['solve'] / steps:.3f} s",
            f"{per_iteration[with_sphere] * 1e3:.1f} ms",
            (f"{s['contact']['active_mean']:.0f} / {s['contact']['active_max']}" if s["contact"] else "-"),
            f"{s['newton']['unconverged_steps']}",
        ])
    print("## 128 x 128 cells (129^2 vertices) dropped on a sphere, 2 s at dt = 1/60, backward Euler")
    print()
    print(drapeval.markdown_table(
        ["scene", "steps", "time per step", "Newton its per step", "backtracks per step", "assembly per step",
         "factorisation per step", "solve per step", "assembly per iteration", "collisions mean / max",
         "unconverged"], rows))
    print()
    diff = per_iteration[True] - per_iteration[False]
    # (b): the cargo bench's settled section on the final state of the sphere run
    _, r = min(runs[True], key=lambda p: p[1].summary["timing"]["total"])
    s = r.summary
    folder = Path(tempfile.mkdtemp(prefix="contact_bench_"))
    obj = write_obj(folder / "settled.obj", r.points, r.triangles)
    rec = next(x for x in cargo_bench(["settled"], env={"DRAPE_BENCH_STATE": str(obj)}, verbose=verbose)
               if x["section"] == "settled")
    steps = s["steps_completed"]
    its = s["newton"]["iterations_total"] / steps
    trials = its + s["newton"]["line_search_backtracks"] / steps
    step_time = s["timing"]["total"] / steps
    for threads in (1, 2):
        k = f"_{threads}"
        per_step = (rec["start" + k] + rec["max_step" + k] + (its + 1) * rec["hessian" + k]
                    + its * (rec["max_step" + k] + rec["accept" + k]) + trials * rec["value" + k])
        print(f"(b) contact work per step from the settled state ({rec['collisions']} collisions), "
              f"{threads} thread(s): "
              f"{per_step * 1e3:.2f} ms = {100 * per_step / step_time:.2f}% of {step_time:.3f} s "
              f"(start {rec['start' + k] * 1e3:.3f} ms, gradient_hessian {rec['hessian' + k] * 1e3:.3f} ms, "
              f"max_step {rec['max_step' + k] * 1e3:.3f} ms, value {rec['value' + k] * 1e3:.3f} ms, "
              f"accept {rec['accept' + k] * 1e3:.3f} ms)")
    print(f"(a) by difference: assembly per iteration {per_iteration[True] * 1e3:.1f} ms with the sphere, "
          f"{per_iteration[False] * 1e3:.1f} ms without: {diff * 1e3:+.1f} ms per iteration, "
          f"{100 * diff * (its + 1) / step_time:+.2f}% of a step")
    print(f"drape run used rayon's default pool ({os.cpu_count()} cores): (b)'s 2-thread line is the comparable one")
    print()


# --- a scene without obstacles, against the commit before contact ----------------------------------------


def pre_contact_benchmark(commit: str, runs: int = 5):
    worktree, target = Path("/tmp/pre-contact"), Path("/tmp/pre-contact-target")
    if not worktree.exists():
        subprocess.run(["git", "worktree", "add", str(worktree), commit], cwd=REPO, check=True)
    def rev(ref, where):
        return subprocess.run(["git", "rev-parse", ref], cwd=where, capture_output=True, text=True).stdout.strip()

    head = rev("HEAD", worktree)
    if head != rev(f"{commit}^{{commit}}", REPO):
        raise SystemExit(f"{worktree} holds {head}, not {commit}: remove it (git worktree remove {worktree})")
    try:
        env = {**os.environ, "CARGO_TARGET_DIR": str(target)}
        subprocess.run(["cargo", "build", "--quiet", "--release", "-p", "drape-cli"], cwd=worktree, env=env, check=True)
        binaries = {"today": drapeval.drape_binary(), commit: target / "release" / "drape"}
        times = {k: [] for k in binaries}
        totals = {k: [] for k in binaries}
        cpu = {k: [] for k in binaries}
        for _ in range(runs):
            for name, exe in binaries.items():
                out = Path(tempfile.mkdtemp(prefix="contact_pre_"))
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                t = time.perf_counter()
                subprocess.run([str(exe), "run", "--out", str(out / "run"), "-q"], check=True, capture_output=True)
                times[name].append(time.perf_counter() - t)
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu[name].append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
                totals[name].append(json.loads((out / "run" / "summary.json").read_text())["timing"]["total"])
                shutil.rmtree(out)
        print(f"## The default scene (no obstacle): today against {commit}, {runs} runs each, alternately")
        print()
        rows = [[name, f"{statistics.median(times[name]):.3f} s", f"{min(times[name]):.3f} s",
                 f"{statistics.median(totals[name]):.3f} s", f"{statistics.median(cpu[name]):.3f} s",
                 " ".join(f"{t:.3f}" for t in times[name])]
                for name in binaries]
        print(drapeval.markdown_table(
            ["binary", "median wall", "fastest wall", "median summary total", "median CPU (user + sys)",
             "wall times (s)"], rows))
        a, b = (statistics.median(times[k]) for k in binaries)
        print(f"\ntoday / {commit}: {a / b:.3f}")
        print()
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=REPO, check=False)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3, help="rounds of ipctk's timings (split around drape's)")
    ap.add_argument("--sphere", action="store_true", help="also the 128^2 cloth dropped on a sphere (~15 min)")
    ap.add_argument("--repeats", type=int, default=1, help="runs of each sphere scene, alternately")
    ap.add_argument("--pre-contact", metavar="COMMIT", default="", help="also the default scene against COMMIT")
    ap.add_argument("--pre-contact-runs", type=int, default=5, help="runs of each binary, alternately")
    ap.add_argument("--no-default", action="store_true", help="skip the barrier and CCD comparison")
    ap.add_argument("--verbose", action="store_true", help="echo the cargo bench's own tables")
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.repeats < 1:
        ap.error("--rounds and --repeats: give 1 or more")
    if not args.no_default:
        default_benchmark(args.rounds, args.verbose)
    if args.sphere:
        sphere_benchmark(args.repeats, args.verbose)
    if args.pre_contact:
        pre_contact_benchmark(args.pre_contact, args.pre_contact_runs)


if __name__ == "__main__":
    main()
