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
matrix), `step`. The fastest of repeated calls (at 256^2, the mean of the same three steps); the machine is
shared, so figures move by 10-30% between runs.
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


def python_side(cells: int) -> dict[str, float]:
    scene = drape.Scene.from_str(scene_text(cells), name="overhead")
    model = scene.model()
    x = scene.rest_positions
    at_most = 2000 if cells <= 32 else 20
    out = {}
    out["gradient"], _ = timed(lambda: model.gradient(x), at_most)
    out["hessian"], _ = timed(lambda: model.hessian(x), at_most)
    out["hessian_values"], _ = timed(lambda: model.hessian_values(x), at_most)
    sim = scene.simulate()
    steps = 200 if cells <= 32 else 3
    samples = []
    for _ in range(steps):
        t = time.perf_counter()
        sim.step()
        samples.append(time.perf_counter() - t)
    # the same steps on both sides: compare their total (at 8^2 the fastest, as for the calls)
    out["step"] = min(samples) if cells <= 32 else sum(samples) / steps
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
    print("cells  call            python        rust (same call)   overhead")
    for cells in sizes:
        py = python_side(cells)
        for call in ("gradient", "hessian", "hessian_values", "step"):
            # hessian_values hands back the data array of `hessian` alone: the same Rust work
            r = rust[(cells, "hessian" if call == "hessian_values" else call)]
            p = py[call]
            print(
                f"{cells:>4}^2  {call:14s} {p * 1e6:12.1f} us {r * 1e6:12.1f} us"
                f"   {(p - r) * 1e6:+9.1f} us ({100 * (p - r) / r:+.1f}%)"
            )
        print(f"{cells:>4}^2  (Rust hessian_upper, drape's own upper triangle: {rust[(cells, 'hessian_upper')] * 1e6:.1f} us)")
    handoff()


if __name__ == "__main__":
    main()
