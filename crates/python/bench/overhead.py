"""Per-call overhead of the Python package against the same calls in Rust, and the cost of handing a
1M-vertex position array in and out.

    python crates/python/bench/overhead.py            # 8^2 and 256^2 cells (about a minute)
    python crates/python/bench/overhead.py 8 64       # other sizes

The Rust side is `cargo run -p drape-python --example overhead` (built with the same dev profile as the
package, opt-level 2); both sides evaluate the default scene (docs/scenes/default.toml) at N x N cells at
its rest positions, and step it by backward Euler from its initial state (the same steps on both sides,
the first few). Calls: `gradient` (energy + gradient into a new array), `hessian` (energy,
gradient and the full symmetric Hessian as scipy.sparse; Rust: drape's upper triangle plus the same
gather, `hessian_upper` without it), `hessian_values` (the data array of `hessian` without a scipy
matrix), `step`.

The overhead is measured on each call itself: the package records how long drape's own evaluation took
inside the call (`Model._core_seconds`; a step's `wall_seconds`), and the call's time seen from Python
minus that is the boundary's cost (reading the arrays, building numpy and scipy objects, the GIL). Two
separate timings (Python, then a Rust process) differ by the machine's drift, 10-30% on a shared machine,
which swamps a boundary of microseconds; the separate Rust process is still printed as a cross-check.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import drape

REPO = Path(__file__).resolve().parents[3]


def scene_text(cells: int) -> str:
    text = (REPO / "docs" / "scenes" / "default.toml").read_text()
    return text.replace("cells = [24, 24]", f"cells = [{cells}, {cells}]")


def timed(f, at_most: int) -> tuple[float, int]:
    """The fastest of repeated calls (the least disturbed by the other processes of a shared machine)."""
    t = time.perf_counter()
    f()
    cost = time.perf_counter() - t
    n = int(min(max(3.0 / max(cost, 1e-9), 3), at_most))
    samples = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        samples.append(time.perf_counter() - t)
    return min(samples), n


def paired(f, core, at_most: int) -> dict[str, float]:
    """Times `f` from Python and reads, after each call, the seconds `core()` says drape's own evaluation
    took inside that very call: their difference is the boundary's cost on that call, free of the
    machine's drift between two separate measurements. Returns the fastest call, the fastest core and
    the median and smallest per-call difference."""
    t = time.perf_counter()
    f()
    cost = time.perf_counter() - t
    n = int(min(max(3.0 / max(cost, 1e-9), 3), at_most))
    outer, inner = [], []
    for _ in range(n):
        t = time.perf_counter()
        out = f()
        outer.append(time.perf_counter() - t)
        inner.append(core(out))
    diff = [o - i for o, i in zip(outer, inner)]
    return {
        "python": min(outer),
        "core": min(inner),
        "overhead": statistics.median(diff),
        "overhead_min": min(diff),
        "calls": n,
    }


def python_side(cells: int) -> dict[str, dict[str, float]]:
    scene = drape.Scene.from_str(scene_text(cells), name="overhead")
    model = scene.model()
    x = scene.rest_positions
    at_most = 2000 if cells <= 32 else 20

    def core(_):
        return model._core_seconds

    out = {}
    out["gradient"] = paired(lambda: model.gradient(x), core, at_most)
    out["hessian"] = paired(lambda: model.hessian(x), core, at_most)
    out["hessian_values"] = paired(lambda: model.hessian_values(x), core, at_most)
    sim = scene.simulate()
    # the same steps on both sides (the first ones from the initial state); a step's core is the
    # integrator's own step, which the report times in Rust
    out["step"] = paired(sim.step, lambda report: report.wall_seconds, 200 if cells <= 32 else 3)
    return out


def rust_side(sizes: list[int]) -> dict[tuple[int, str], float]:
    cmd = ["cargo", "run", "--quiet", "-p", "drape-python", "--example", "overhead", "--", *map(str, sizes)]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{done.stderr}")
    out = {}
    for line in done.stdout.splitlines():
        _, cells, call, seconds, _ = line.split()
        out[(int(cells), call)] = float(seconds)
    return out


def handoff(n: int = 1_000_000) -> None:
    x = np.random.default_rng(0).standard_normal((n, 3))
    cases = {
        "in, C-contiguous float64 (read in place)": (drape._drape._read_positions, x),
        "in, float32 (converted)": (drape._drape._read_positions, x.astype(np.float32)),
        "in, strided view (converted)": (drape._drape._read_positions, np.repeat(x, 2, axis=0)[::2]),
        "in + out (a new (n, 3) array back)": (drape._drape._copy_positions, x),
    }
    print(f"\nhanding {n} vertices ({x.nbytes / 1e6:.0f} MB) across the boundary, fastest of 20:")
    for label, (f, arg) in cases.items():
        t, _ = timed(lambda: f(arg), 20)
        print(f"  {label:45s} {t * 1e3:8.2f} ms")
    t, _ = timed(lambda: x.copy(), 20)
    print(f"  {'(numpy x.copy(), for scale)':45s} {t * 1e3:8.2f} ms")


def main() -> None:
    sizes = [int(a) for a in sys.argv[1:]] or [8, 256]
    rust = rust_side(sizes)
    print(
        "overhead = the call timed from Python minus drape's own evaluation inside that same call\n"
        "(median over the calls, smallest in brackets); 'rust' = the same call in a separate Rust\n"
        "process (crates/python/examples/overhead.rs), a cross-check that moves with the machine's load\n"
    )
    print(
        "cells  call             python    drape's own    overhead (median, min)          rust"
    )
    for cells in sizes:
        py = python_side(cells)
        for call in ("gradient", "hessian", "hessian_values", "step"):
            p = py[call]
            # hessian_values hands back the data array of `hessian` alone: the same Rust work
            r = rust[(cells, "hessian" if call == "hessian_values" else call)]
            print(
                f"{cells:>4}^2  {call:14s} {fmt(p['python'])} {fmt(p['core'])}"
                f"   {fmt(p['overhead'])} ({100 * p['overhead'] / p['core']:+5.1f}%) [{fmt(p['overhead_min'])}]"
                f" {fmt(r)}"
            )
        print(f"{cells:>4}^2  (Rust hessian_upper, drape's own upper triangle: {fmt(rust[(cells, 'hessian_upper')])})")
    handoff()


def fmt(seconds: float) -> str:
    """Microseconds below 10 ms, milliseconds above, in a fixed width."""
    if abs(seconds) < 1e-2:
        return f"{seconds * 1e6:9.1f} us"
    return f"{seconds * 1e3:9.1f} ms"


if __name__ == "__main__":
    main()
