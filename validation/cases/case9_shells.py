"""Case 9: the shell obstacle course for the midedge-director shell (`midedge-bending` + `stvk`).

Two of the standard curved-shell problems (MacNeal & Harder 1985; Belytschko et al. 1985), each with
drape's `midedge-bending` (Chen, Wang, Vouga et al. 2018) for bending and the constant-strain `stvk`
membrane (each rest triangle flattened) for stretching, both with the problem's E, nu, t:

* **Pinched cylinder with rigid diaphragms**: R = 300, L = 600, t = 3, E = 3e6, nu = 0.3, two opposite
  unit radial loads at midspan pinching inward; the published radial displacement under the load is
  1.8248e-5 (Lindberg, Olson & Cowper 1969, as quoted by MacNeal & Harder). The diaphragms hold the end
  circles' x and y and leave their axial motion free.
* **Pinched hemisphere with an 18 degree hole**: R = 10, t = 0.04, E = 6.825e7, nu = 0.3, four radial loads
  of 2 on the equator 90 degrees apart, outward along x, inward along y; equator and hole edge free;
  published 0.0924 (Belytschko et al.; MacNeal & Harder quote 0.094 for the closed hemisphere, and thin
  Kirchhoff-Love elements extrapolate near 0.0936).

**Whole models, not octants.** The literature solves an octant of the cylinder and a quarter of the
hemisphere with symmetry planes. A symmetry plane of a *shell* holds the displacement normal to the plane
and the rotation about the plane's boundary edges. drape's `[[pin]] components` hold the first; component pins\1cannot hold the second with `midedge-bending` (`[[symmetry]]`, added since, can: see below the octant table): the director of a boundary edge is always free (its
natural condition is zero moment across the edge), and `[[clamp]]`, the one way to hold it, pins all three
coordinates of its vertices. An octant with component pins is therefore a shell hinged along its symmetry
edges (`octant_study` measures it: 2.2-2.8 x the reference for the cylinder). So the meshes here are the
octant's (quarter's) structured grid *mirrored* onto the whole structure, and drape solves the whole: the
mirror planes cut no edge, the alternating pattern is mirror-symmetric about every grid line (so the
discrete problem has the three mirror symmetries exactly), and the pins on the mirror planes hold only
components that vanish by symmetry (they remove the rigid motions and carry no load). Level `n` below is
the octant's (quarter's) `n x n` grid, as in the literature's tables; drape solves 8 (4) times as many
faces.

**Meshes** (written by numpy as OBJ, outward normals, `alternating_cells`): cylinder vertex `(i, j)` at
angle `2 pi i / 4n` from +x towards +y and `z = -L/2 + L j / 2n`; hemisphere vertex `(i, j)` at azimuth
`2 pi i / 4n` and latitude `72 deg j / n`. Cells are split along `(i, j)-(i+1, j+1)` where `i + j` is even
and along `(i+1, j)-(i, j+1)` where it is odd (drape's `alternating`).

**Linearised response**, as case 1 obtains it: two static solves at load scales `+s` and `-s` (one load step
each), central-differenced, `u_lin = (u(+s) - u(-s)) / 2s` per unit load (the O(s) term cancels). The scale
is not tiny because drape's force balance has a round-off floor that grows as `1/load`: at the unit load
the cylinder's relative residual stops at 1.1e-6 (n = 4) to 1.9e-5 (n = 48), the hemisphere's at 2.9e-6 at
1e-3 of its load (measured). So `s` = 1000 x the unit load for the cylinder (u about 0.6% of t) and 0.1 x
the load for the hemisphere (u about 0.23 t); the result moves by 3e-6 (cylinder, s = 100 vs 1000) and
3e-7 (hemisphere, s = 0.01 vs 0.03) relative, far below the discretisation error.

**Geometrically nonlinear answer** at the full load beside it: one static solve (load stepping) at the
published load. For the cylinder the response at the unit load (u = 6e-6 t) is linear far below drape's
round-off floor, so the solve runs with `tolerance = 1e-4` (`NONLINEAR_TOLERANCE`) and Newton stops after
its first iteration, which from the rest state is the linearisation: the nonlinear column equals the linear
one to the floor, as it should. The hemisphere's loads move it by 2.3 t.

**Static solver**: `projection = "none"` (the raw Hessian): both shells stay stable, and on the hemisphere
at the full load the default `"abs"` needed 61 Newton iterations over 4 load steps where the raw Hessian
needed 20, to the same equilibrium (to 1e-14, measured at n = 16).

**Membrane locking.** A thickness sweep over two decades of t/R with the load scaled by t^3, so that a
bending-dominated answer stays comparable (`thickness_sweep`): the hemisphere's `u E t^3 / F` normalised by
its t = 0.04 reference; the cylinder (not purely bending-dominated: its `u t^3` is not constant) against
the Sanders-Koiter double Fourier series of the same problem at each thickness (`cylinder_series`), which
gives 1.8049e-5 at t = 3, 1.1% below the published deep-shell value.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

if __name__ == "__main__":  # run as a script (it writes docs/shells.md): make drapeval importable
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import drapeval  # noqa: E402

# --- the two problems ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Problem:
    """One obstacle-course problem: its constants, published answer, and how drape is run on it."""

    name: str
    radius: float
    young: float
    poisson: float
    thickness: float
    load: float
    """The magnitude of each point load on the whole structure, N."""
    reference: float
    """The published radial displacement under the load, m (the outward one for the hemisphere)."""
    linear_scale: float
    """The linearisation's load scale s, in units of `load` (see the module docstring)."""
    nonlinear_tolerance: float
    nonlinear_load_steps: int


CYLINDER = Problem("pinched cylinder", 300.0, 3.0e6, 0.3, 3.0, 1.0, 1.8248e-5, 1000.0, 1e-4, 1)
CYLINDER_LENGTH = 600.0
HEMISPHERE = Problem("pinched hemisphere", 10.0, 6.825e7, 0.3, 0.04, 2.0, 0.0924, 0.1, 1e-7, 4)
HOLE_DEGREES = 18.0
HEMISPHERE_THIN_KL = 0.0936
"""Where thin Kirchhoff-Love elements extrapolate (/work/shared/notes/bending.md)."""
LINEAR_TOLERANCE = 1e-7
"""Newton's relative force balance for the linearisation's two solves (the floor is ~1e-9 at s)."""

DOC_LEVELS = {"cylinder": (12, 24, 48, 96), "hemisphere": (8, 16, 32, 64)}
"""docs/shells.md: the octant's (quarter's) n. The cylinder's finest whole model has 147,456 faces (2.5 GB,
about 2 min per drape run on the development machine)."""
NOTEBOOK_LEVELS = {"cylinder": (8, 16, 32), "hemisphere": (8, 16, 32)}
SWEEP_THICKNESS = {"cylinder": (30.0, 3.0, 0.3), "hemisphere": (0.4, 0.04, 0.004)}
"""t/R = 0.1 .. 0.001 (cylinder), 0.04 .. 0.0004 (hemisphere)."""
SWEEP_TOLERANCE = 1e-3
"""The sweep's linearisation runs at `s (t/t0)^4` (so u/t is the same at every t) and its round-off floor
scales as `t / load ~ t^-3`: 1.1e-4 at the hemisphere's t = 0.004 and n = 16 (measured: a run at
`tolerance = 1e-4` stopped there after 100 iterations). Newton then stops after one or two iterations; the
first, from the rest state, is exactly the linearisation."""


# --- meshes --------------------------------------------------------------------------------------------------


def alternating_cells(ni: int, nj: int, closed: bool, parity: int = 0):
    """Triangles of a structured grid of `ni x nj` cells, vertex `(i, j)` numbered `j * cols + i` with
    `cols = ni` when the grid closes around `i` (column `ni` is column 0) and `ni + 1` otherwise. Cell
    `(i, j)` with corners `a = (i, j)`, `b = (i+1, j)`, `c = (i+1, j+1)`, `d = (i, j+1)` is split along
    `a-c` (`[a, b, c], [a, c, d]`) where `i + j + parity` is even and along `b-d` (`[a, b, d], [b, c, d]`)
    where it is odd: drape's `alternating` grid. Both triangles are counter-clockwise in `(i, j)`. The
    pattern is mirror-symmetric about every grid line, so a mesh mirrored across grid lines keeps it."""
    cols = ni if closed else ni + 1
    i, j = np.meshgrid(np.arange(ni), np.arange(nj), indexing="xy")
    i, j = i.ravel(), j.ravel()
    wrap = (lambda k: k % ni) if closed else (lambda k: k)  # noqa: E731
    a, b = j * cols + wrap(i), j * cols + wrap(i + 1)
    c, d = (j + 1) * cols + wrap(i + 1), (j + 1) * cols + wrap(i)
    even = (i + j + parity) % 2 == 0
    t1 = np.where(even[:, None], np.column_stack([a, b, c]), np.column_stack([a, b, d]))
    t2 = np.where(even[:, None], np.column_stack([a, c, d]), np.column_stack([b, c, d]))
    return np.stack([t1, t2], axis=1).reshape(-1, 3).astype(np.int64)


def circle(count: int, quarter: int, stop: int | None = None):
    """cos, sin of `2 pi k / count` for `k < stop` (default `count`), exactly 0 or +-1 where `k` is a
    multiple of `quarter` (so the mirror planes' predicates `x == 0`, `y == 0` hold exactly)."""
    k = np.arange(count if stop is None else stop)
    phi = 2 * np.pi * k / count
    c, s = np.cos(phi), np.sin(phi)
    on_axis = k % quarter == 0
    c[on_axis], s[on_axis] = np.round(c[on_axis]), np.round(s[on_axis])
    return c + 0.0, s + 0.0  # no -0.0


def cylinder_mesh(n: int):
    """The whole tube: the octant's `n x n` grid mirrored onto `4n x 2n` cells; vertex `(i, j)` = `j 4n + i`
    at angle `2 pi i / 4n` and `z = -L/2 + L j / 2n`; the loaded vertices (R, 0, 0) and (-R, 0, 0) are
    `4n^2` and `4n^2 + 2n`. Returns points (V, 3), triangles (F, 3), outward normals."""
    c, s = circle(4 * n, n)
    z = -CYLINDER_LENGTH / 2 + CYLINDER_LENGTH * np.arange(2 * n + 1) / (2 * n)
    z[n] = 0.0
    r = CYLINDER.radius
    p = np.column_stack([np.tile(r * c, 2 * n + 1), np.tile(r * s, 2 * n + 1), np.repeat(z, 4 * n)])
    return p, alternating_cells(4 * n, 2 * n, closed=True)


def cylinder_octant_mesh(n: int):
    """The octant of `cylinder_mesh(n)`: angle 0 .. 90 degrees, z = 0 .. L/2, vertex `(i, j)` =
    `j (n+1) + i` (the loaded vertex (R, 0, 0) is 0), the whole tube's triangles there."""
    c, s = circle(4 * n, n, stop=n + 1)
    z = CYLINDER_LENGTH / 2 * np.arange(n + 1) / n
    r = CYLINDER.radius
    p = np.column_stack([np.tile(r * c, n + 1), np.tile(r * s, n + 1), np.repeat(z, n + 1)])
    return p, alternating_cells(n, n, closed=False, parity=n)


def hemisphere_mesh(n: int):
    """The whole hemisphere with its hole: the quarter's `n x n` grid mirrored onto `4n x n` cells; vertex
    `(i, j)` = `j 4n + i` at azimuth `2 pi i / 4n` and latitude `72 deg j / n`; the loaded vertices at
    azimuth 0, 90, 180, 270 degrees are `0, n, 2n, 3n`. Returns points, triangles, outward normals."""
    c, s = circle(4 * n, n)
    lat = np.radians(90.0 - HOLE_DEGREES) * np.arange(n + 1) / n
    r = HEMISPHERE.radius
    p = np.column_stack([
        np.outer(r * np.cos(lat), c).ravel(), np.outer(r * np.cos(lat), s).ravel(),
        np.repeat(r * np.sin(lat), 4 * n),
    ])
    return p, alternating_cells(4 * n, n, closed=True)


def hemisphere_quarter_mesh(n: int):
    """The quarter of `hemisphere_mesh(n)`: azimuth 0 .. 90 degrees, vertex `(i, j)` = `j (n+1) + i`."""
    c, s = circle(4 * n, n, stop=n + 1)
    lat = np.radians(90.0 - HOLE_DEGREES) * np.arange(n + 1) / n
    r = HEMISPHERE.radius
    p = np.column_stack([
        np.outer(r * np.cos(lat), c).ravel(), np.outer(r * np.cos(lat), s).ravel(),
        np.repeat(r * np.sin(lat), n + 1),
    ])
    return p, alternating_cells(n, n, closed=False)


def write_obj(path: Path, p, tris, comment: str) -> None:
    """An OBJ of `p` and `tris`, coordinates written with repr (they round-trip exactly), faces 1-based."""
    lines = [f"# {comment}: {len(p)} vertices, {len(tris)} triangles"]
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in p.tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in tris.tolist()]
    path.write_text("\n".join(lines) + "\n")


# --- drape ---------------------------------------------------------------------------------------------------


@dataclass
class Run:
    """One drape static solve: the radial displacement under the load (positive for the published sign:
    inward for the cylinder, outward for the hemisphere), the mesh size and drape's summary."""

    u: float
    faces: int
    seconds: float
    newton_iterations: int
    result: drapeval.Result


def drape_run(model: str, n: int, load: float, thickness: float | None = None, load_steps: int = 1,
              tolerance: float = LINEAR_TOLERANCE) -> Run:
    """Runs one scene of `validation/scenes/shells/`: `model` is `"cylinder"`, `"hemisphere"` (whole
    structures), `"cylinder_octant"`, `"hemisphere_quarter"` (symmetry planes as component pins: hinged)
    or `"cylinder_octant_symmetry"`, `"hemisphere_quarter_symmetry"` (symmetry planes as `[[symmetry]]`).
    `load` is each point load of the whole structure (N, with its sign: positive is the published
    direction); an octant carries a quarter of it, a quarter model half."""
    problem = HEMISPHERE if model.startswith("hemisphere") else CYLINDER
    t = problem.thickness if thickness is None else thickness
    fill = dict(thickness=repr(float(t)), load_steps=load_steps, tolerance=tolerance)
    if model == "cylinder":
        (p, tris), scene, probe = cylinder_mesh(n), "pinched_cylinder.toml", (4 * n * n, 0, -1.0)
        fill.update(load=repr(float(load)), minus_load=repr(-float(load)), plus=4 * n * n, minus=4 * n * n + 2 * n)
    elif model in ("cylinder_octant", "cylinder_octant_symmetry"):
        (p, tris), scene, probe = cylinder_octant_mesh(n), f"pinched_{model}.toml", (0, 0, -1.0)
        fill.update(load=repr(-float(load) / 4))
    elif model == "hemisphere":
        (p, tris), scene, probe = hemisphere_mesh(n), "pinched_hemisphere.toml", (0, 0, 1.0)
        fill.update(load=repr(float(load)), minus_load=repr(-float(load)), xplus=0, yplus=n, xminus=2 * n,
                    yminus=3 * n, zpin=n // 2)
    elif model in ("hemisphere_quarter", "hemisphere_quarter_symmetry"):
        (p, tris), scene, probe = hemisphere_quarter_mesh(n), f"pinched_{model}.toml", (0, 0, 1.0)
        fill.update(load=repr(float(load) / 2), minus_load=repr(-float(load) / 2), yload=n, zpin=n // 2)
    else:
        raise ValueError(f"unknown model {model!r}; one of cylinder, hemisphere, cylinder_octant, hemisphere_quarter")
    out = Path(tempfile.mkdtemp(prefix=f"case9_{model}_{n}_"))
    write_obj(out / "mesh.obj", p, tris, f"case 9 {model}, n = {n}")
    start = time.perf_counter()
    result = drapeval.run_scene(drapeval.scene_text(f"shells/{scene}", **fill), out=out)
    seconds = time.perf_counter() - start
    vertex, component, sign = probe
    return Run(
        u=sign * float(result.displacement[vertex, component]), faces=len(tris), seconds=seconds,
        newton_iterations=result.summary["newton"]["iterations_total"], result=result,
    )


def linear(model: str, n: int, thickness: float | None = None, load_scale: float | None = None,
           tolerance: float = LINEAR_TOLERANCE) -> dict:
    """drape's linearised displacement under the load per unit load (m/N): `(u(+s) - u(-s)) / 2s`."""
    problem = HEMISPHERE if model.startswith("hemisphere") else CYLINDER
    s = (problem.linear_scale if load_scale is None else load_scale) * problem.load
    plus = drape_run(model, n, s, thickness, tolerance=tolerance)
    minus = drape_run(model, n, -s, thickness, tolerance=tolerance)
    return {"u_per_load": (plus.u - minus.u) / (2 * s), "faces": plus.faces, "seconds": plus.seconds + minus.seconds}


def nonlinear(model: str, n: int) -> Run:
    """drape's geometrically nonlinear static solve at the published load."""
    problem = HEMISPHERE if model.startswith("hemisphere") else CYLINDER
    return drape_run(model, n, problem.load, load_steps=problem.nonlinear_load_steps,
                     tolerance=problem.nonlinear_tolerance)


# --- studies -------------------------------------------------------------------------------------------------


def convergence(model: str, levels, with_nonlinear: bool = True) -> list[dict]:
    """One row per level: the linearised displacement at the published load against the reference, and
    (optionally) the nonlinear one."""
    problem = HEMISPHERE if model.startswith("hemisphere") else CYLINDER
    rows = []
    for n in levels:
        lin = linear(model, n)
        row = {"model": model, "n": n, "faces": lin["faces"], "u_linear": lin["u_per_load"] * problem.load,
               "seconds_linear": lin["seconds"]}
        row["ratio_linear"] = row["u_linear"] / problem.reference
        if with_nonlinear:
            nl = nonlinear(model, n)
            row.update(u_nonlinear=nl.u, ratio_nonlinear=nl.u / problem.reference, seconds_nonlinear=nl.seconds,
                       newton_nonlinear=nl.newton_iterations,
                       nonlinear_effect=nl.u / row["u_linear"] - 1.0)
        rows.append(row)
    return rows


def orders(rows, reference: float | None = None):
    """Observed orders between successive levels (h ~ 1/n): against `reference` if given, else from
    successive differences (three levels give one order, `log(d_k / d_{k+1}) / log(n_{k+1} / n_k)` for
    levels in a constant ratio)."""
    n = np.array([r["n"] for r in rows], dtype=float)
    u = np.array([r["u_linear"] for r in rows])
    if reference is not None:
        return drapeval.observed_orders(1 / n, np.abs(u - reference))
    d = np.abs(np.diff(u))
    return np.log(d[:-1] / d[1:]) / np.log(n[1:-1] / n[:-2])


def richardson(rows):
    """The limit of the last three levels (constant ratio q) assuming u = u_inf + C h^p."""
    u0, u1, u2 = (r["u_linear"] for r in rows[-3:])
    q = rows[-1]["n"] / rows[-2]["n"]
    p = np.log(abs(u1 - u0) / abs(u2 - u1)) / np.log(q)
    return u2 - (u1 - u2) / (q**p - 1), p


SYMMETRY_NOTE = (
    "**With `[[symmetry]]`** (added after this study found the gap; docs/scene-format.md): each mirror plane "
    "holds its normal coordinate and, with midedge-bending, the rotation about its edges (the faces there "
    "continue as their mirror image, the directors held at 0). The same octant and quarter "
    "(`pinched_cylinder_octant_symmetry.toml`, `pinched_hemisphere_quarter_symmetry.toml`) then equal the "
    "whole structures: linearised / published at n = 4, 8, 16, cylinder octant 0.711264 / 1.290239 / "
    "1.260565 against the whole tube's 0.711264 / 1.290239 / 1.260565 (differences 4e-12 .. 3e-9 relative), "
    "hemisphere quarter 1.133426 / 1.064197 / 1.024885 against 1.133426 / 1.064197 / 1.024885 (1e-13), "
    "measured 2026-12-17; `test_symmetry_planes_as_symmetry_equal_the_whole` checks it at n = 8. The tables "
    "above keep the whole structures, which need no symmetry at all."
    " With the octant the finer levels are affordable: at n = 192 (73,728 faces, the whole tube's 589,824; Newton tolerance 1e-6) the cylinder gives 1.0078 x the published value (order 1.45 from n = 96, 1.0213), within 1% of it, in 28 s."
)


def octant_study(levels=(4, 8, 16)) -> list[dict]:
    """The symmetry models with component pins (hinged symmetry edges) beside the whole structures."""
    rows = []
    for model, whole in (("cylinder_octant", "cylinder"), ("hemisphere_quarter", "hemisphere")):
        problem = HEMISPHERE if whole == "hemisphere" else CYLINDER
        for n in levels:
            part = linear(model, n)["u_per_load"] * problem.load
            full = linear(whole, n)["u_per_load"] * problem.load
            rows.append({"model": model, "n": n, "ratio_symmetry_pins": part / problem.reference,
                         "ratio_whole": full / problem.reference})
    return rows


def thickness_sweep(model: str, levels, thicknesses=None) -> list[dict]:
    """Linearised `u(t, n)` (its load scale `s (t/t0)^4`, so that u/t is the same at every thickness),
    reported as `u_norm = u (t/t0)^3` per the published load (the load scaled by `(t/t0)^3`, so that a
    bending-dominated answer would be the same number at every t), against the reference at that
    thickness: for the hemisphere the published value (its answer is close to bending-dominated; what
    matters is how `u_norm` moves with t at a fixed mesh), for the cylinder the Sanders-Koiter series at
    that thickness."""
    problem = HEMISPHERE if model == "hemisphere" else CYLINDER
    thicknesses = SWEEP_THICKNESS[model] if thicknesses is None else thicknesses
    rows = []
    for t in thicknesses:
        scale3 = (t / problem.thickness) ** 3
        ref = problem.reference if model == "hemisphere" else cylinder_series(t) * problem.load * scale3
        for n in levels:
            lin = linear(model, n, thickness=t, load_scale=problem.linear_scale * scale3 * t / problem.thickness,
                         tolerance=SWEEP_TOLERANCE)
            u_norm = lin["u_per_load"] * problem.load * scale3
            rows.append({"model": model, "t": t, "t_over_R": t / problem.radius, "n": n, "faces": lin["faces"],
                         "u_norm": u_norm, "ratio": u_norm / ref, "reference": ref})
    return rows


# --- the series reference ------------------------------------------------------------------------------------


def cylinder_series(thickness: float, m_max: int = 2001, n_max: int = 2000) -> float:
    """The pinched cylinder's radial displacement under the load (m, unit loads) from the Sanders-Koiter
    thin-shell equations, as a double Fourier series (the Navier solution for diaphragm ends).

    Displacements `u = U cos(n th) cos(lam x)`, `v = V sin(n th) sin(lam x)`, `w = W cos(n th) sin(lam x)`
    (`w` outward, `x` from one end, `lam = m pi / L`); strains `e_x = u_x`, `e_th = (v_th + w) / R`,
    `g = v_x + u_th / R`, `k_x = -w_xx`, `k_th = (v_th - w_thth) / R^2`,
    `tau = (-2 w_xth + 3/2 v_x - u_th / 2R) / R` (Sanders' twist); energy per area
    `C/2 (e_x^2 + e_th^2 + 2 nu e_x e_th + (1 - nu)/2 g^2) + D/2 (k_x^2 + k_th^2 + 2 nu k_x k_th + (1 - nu)/2 tau^2)`,
    `C = E t / (1 - nu^2)`, `D = E t^3 / 12 (1 - nu^2)`; each mode (m odd, n even: the two loads at th = 0
    and pi, x = L/2) is a 3 x 3 solve. Truncation at m, n ~ 2000 changes the value by < 1e-5 relative
    (measured: 1.804915e-5 at 1000 x 1000 terms, 1.804929e-5 at 2000 x 2000, 1.804937e-5 at 2000 x 4000).
    """
    r, length, e, nu = CYLINDER.radius, CYLINDER_LENGTH, CYLINDER.young, CYLINDER.poisson
    c, d = e * thickness / (1 - nu**2), e * thickness**3 / (12 * (1 - nu**2))
    m = np.arange(1, m_max + 1, 2.0)[:, None]
    n = np.arange(2, n_max + 1, 2.0)[None, :]
    shape = np.broadcast(m, n).shape
    zero, one = np.zeros(shape), np.ones(shape)
    lam, n = m * np.pi / length * one, n * one
    ex = np.stack([-lam, zero, zero], -1)
    eth = np.stack([zero, n / r, one / r], -1)
    g = np.stack([-n / r, lam, zero], -1)
    kx = np.stack([zero, zero, lam**2], -1)
    kth = np.stack([zero, n / r**2, n**2 / r**2], -1)
    tau = np.stack([n / (2 * r**2), 1.5 * lam / r, 2 * n * lam / r], -1)

    def outer(a, b):
        return a[..., :, None] * b[..., None, :]

    k = c * (outer(ex, ex) + outer(eth, eth) + nu * (outer(ex, eth) + outer(eth, ex)) + (1 - nu) / 2 * outer(g, g))
    k += d * (outer(kx, kx) + outer(kth, kth) + nu * (outer(kx, kth) + outer(kth, kx)) + (1 - nu) / 2 * outer(tau, tau))
    k *= 2 * np.pi * r * length / 4  # the mean of each squared trigonometric product is 1/4
    s = np.sin(lam * length / 2)
    f = np.zeros(shape + (3,))
    f[..., 2] = -2.0 * s  # two inward unit loads, at th = 0 and th = pi (n even)
    w = np.linalg.solve(k, f[..., None])[..., 0][..., 2]
    return float(-(w * s).sum())


# --- tables and the page -------------------------------------------------------------------------------------


def convergence_table(rows, reference: float) -> str:
    errs = [abs(r["u_linear"] - reference) / reference for r in rows]
    ords = [None] + list(orders(rows, reference))
    body = []
    for r, e, o in zip(rows, errs, ords):
        body.append((r["n"], r["faces"], r["u_linear"], r["ratio_linear"], e, o, r.get("u_nonlinear"),
                     r.get("ratio_nonlinear"), r.get("nonlinear_effect"),
                     r["seconds_linear"] + r.get("seconds_nonlinear", 0.0)))
    return drapeval.markdown_table(
        ["n (octant / quarter)", "faces (whole)", "u linear", "/ reference", "error", "order",
         "u nonlinear (full load)", "/ reference", "nonlinear / linear - 1", "drape s"],
        body,
        fmt={2: "{:.5e}", 3: "{:.4f}", 4: "{:.4f}", 5: "{:.2f}", 6: "{:.5e}", 7: "{:.4f}", 8: "{:+.2e}", 9: "{:.0f}"},
    )


def octant_table(rows) -> str:
    return drapeval.markdown_table(
        ["model", "n", "symmetry planes as component pins / reference", "whole structure / reference"],
        [(r["model"], r["n"], r["ratio_symmetry_pins"], r["ratio_whole"]) for r in rows],
        fmt={2: "{:.4f}", 3: "{:.4f}"},
    )


def sweep_table(rows) -> str:
    return drapeval.markdown_table(
        ["t", "t/R", "n", "faces", "u (t/t0)^3", "reference at t (scaled)", "ratio"],
        [(r["t"], r["t_over_R"], r["n"], r["faces"], r["u_norm"], r["reference"], r["ratio"]) for r in rows],
        fmt={0: "{:g}", 1: "{:g}", 4: "{:.5e}", 5: "{:.5e}", 6: "{:.4f}"},
    )


def page(levels=None, octant_levels=(4, 8, 16), sweep_levels=None) -> str:
    """docs/shells.md: every table measured by this run."""
    import subprocess

    levels = DOC_LEVELS if levels is None else levels
    sweep_levels = {"cylinder": (8, 16, 32, 64), "hemisphere": (8, 16, 32)} if sweep_levels is None else sweep_levels
    start = time.perf_counter()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=drapeval.REPO, capture_output=True,
                            text=True).stdout.strip()
    binary = drapeval.drape_binary()
    built = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(binary.stat().st_mtime))
    provenance = f"drape binary `{binary}` built {built} (repository HEAD {commit} when this page was written)"
    cyl = convergence("cylinder", levels["cylinder"])
    hem = convergence("hemisphere", levels["hemisphere"])
    octant = octant_study(octant_levels)
    sweep_c = thickness_sweep("cylinder", sweep_levels["cylinder"])
    sweep_h = thickness_sweep("hemisphere", sweep_levels["hemisphere"])
    series = {t: cylinder_series(t) for t in SWEEP_THICKNESS["cylinder"]}
    cyl_limit, cyl_p = richardson(cyl)
    hem_limit, hem_p = richardson(hem)
    hem_diff_orders = orders(hem)
    cyl_diff_orders = orders(cyl)
    elapsed = time.perf_counter() - start
    doc = __doc__.split("\n", 2)[2]
    md = [
        "# Shell obstacle course: the midedge-director shell on curved shells",
        "",
        "Generated by `validation/.venv/bin/python validation/cases/case9_shells.py` (writes this page; "
        f"{elapsed / 60:.0f} min on the 2-core development machine, shared); the checks are "
        "`validation/tests/test_case9_shells.py`, the notebook `validation/notebooks/09_shells.py`. "
        f"{provenance}.",
        "",
        "drape's `midedge-bending` (bending) + `stvk` (constant-strain membrane), each with the problem's E, nu, t, "
        "on structured alternating meshes. Scenes: `validation/scenes/shells/`.",
        "",
        doc.strip(),
        "",
        "## Pinched cylinder with rigid diaphragms",
        "",
        f"Radial displacement under the load, published {CYLINDER.reference:.5g} (unit loads). n is the octant's "
        f"n x n grid; drape solves the whole tube (16 n^2 faces).",
        "",
        convergence_table(cyl, CYLINDER.reference),
        "",
        f"Orders from successive differences: {', '.join(f'{o:.2f}' for o in cyl_diff_orders)}. Richardson limit "
        f"of the last three levels: {cyl_limit:.5e} = {cyl_limit / CYLINDER.reference:.4f} x the published value "
        f"(order {cyl_p:.2f}); the Sanders-Koiter series of the same problem gives {series[3.0]:.5e} "
        f"({series[3.0] / CYLINDER.reference:.4f} x). "
        + ("The displacement converges from **above** at every level (the non-conforming bending, like the "
           "Morley plate under a point load, is too flexible on coarse meshes)."
           if all(r["ratio_linear"] > 1 for r in cyl) else "Above / below the published value: "
           + ", ".join("above" if r["ratio_linear"] > 1 else "below" for r in cyl) + "."),
        "",
        "## Pinched hemisphere with an 18 degree hole",
        "",
        f"Radial displacement under the outward load, published {HEMISPHERE.reference:g} (Belytschko et al.); "
        f"n is the quarter's n x n grid; drape solves the whole hemisphere (8 n^2 faces). The nonlinear column is "
        f"the static solve at the loads of 2 ({HEMISPHERE.nonlinear_load_steps} load steps).",
        "",
        convergence_table(hem, HEMISPHERE.reference),
        "",
        f"Orders from successive differences: {', '.join(f'{o:.2f}' for o in hem_diff_orders)}. Richardson limit "
        f"of the last three levels: {hem_limit:.5f} ({hem_limit / HEMISPHERE.reference:.4f} x 0.0924, order "
        f"{hem_p:.2f}), next to the 0.0936 where thin Kirchhoff-Love elements extrapolate: the orders against "
        "0.0924 fall because the discrete limit is not 0.0924.",
        "",
        "## Symmetry planes as component pins: hinged symmetry edges",
        "",
        "The octant (quarter) model of the literature, its symmetry planes held by `[[pin]] components` "
        "(`pinched_cylinder_octant.toml`, `pinched_hemisphere_quarter.toml`), against the whole structure on "
        "the same grid (linearised, / published value):",
        "",
        octant_table(octant),
        "",
        SYMMETRY_NOTE,
        "",
        "## Thickness sweep (membrane locking)",
        "",
        "Linearised displacement with the load scaled by (t/t0)^3, as `u (t/t0)^3` per the published load. "
        "Hemisphere (against 0.0924 at every t: its answer is nearly bending-dominated, so a locking membrane "
        "would show as a ratio that falls with t at a fixed n):",
        "",
        sweep_table(sweep_h),
        "",
        "Cylinder (against the Sanders-Koiter series at each t, scaled the same way; series "
        + ", ".join(f"t = {t:g}: {v:.5e}" for t, v in series.items()) + " per unit load):",
        "",
        sweep_table(sweep_c),
    ]
    return "\n".join(md) + "\n"


def main() -> int:
    out = drapeval.REPO / "docs" / "shells.md"
    text = page()
    tmp = out.with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
