"""Case 6: cost against the reference, drape and scikit-fem on the same problems, end to end.

Two problems, each solved by both codes and timed end to end (wall clock of the whole computation):

* **membrane**: case 1's setup (`scenes/membrane_linear.toml`: 1 m x 0.5 m, pinned along x = 0, in-plane
  gravity, StVK + hinge, static) on `ij` grids of `nx x ny` cells. drape's linearised answer is the central
  difference of two static solves at load scales +s and -s (case 1); drape's time is the wall time of the
  two `drape run` processes (scene load, assembly, Newton, output; summary.json's split of assembly,
  factorisation and solve is reported beside it). scikit-fem: P1 linear elasticity on the identical mesh
  (drape's vertex numbering and triangles, `cases.case1.grid`), lumped load; timed as mesh + basis,
  assembly (stiffness and lumped load), solve (condense + sparse direct solve). The answers' difference is
  max |u_drape - u_P1| / max |u_P1|, round-off plus O(s^2).
* **plate**: case 2's simply supported square plate (`scenes/plate_simply_supported.toml`), drape's best
  bending model there (`hinge` on `crossed` grids; case 2 shows that no hinge-type model converges to the
  Kirchhoff plate, `crossed` lands nearest) against scikit-fem's Morley element on an n x n mesh: centre
  deflection coefficient w D / (q a^4); difference relative to Morley. The models differ, so this
  difference measures drape's discretisation error, not round-off.

`validation/bench/cost.py` runs the full sizes and prints the table; the pytest check runs the smallest
size only and asserts that the answers agree (no timing assertion).
"""

from __future__ import annotations

import time

import numpy as np

import drapeval
from cases import case1, case2

MEMBRANE_SIZES = ((64, 32), (128, 64), (256, 128))
PLATE_SIZES = (16, 32, 64)
PLATE_MODEL = ("hinge", "crossed")


def skfem_membrane(nx, ny):
    """scikit-fem P1 linear elasticity on drape's grid, per unit gravity. Returns (u (n, 2), timings)."""
    t = {}
    t0 = time.perf_counter()
    from skfem import Basis, BilinearForm, ElementTriP1, ElementVector, MeshTri, asm, condense, solve
    from skfem.models.elasticity import linear_elasticity

    p, tris = case1.grid(nx, ny, "ij")
    mesh = MeshTri(p.T.copy(), tris.T.copy())
    basis = Basis(mesh, ElementVector(ElementTriP1()))
    scalar = Basis(mesh, ElementTriP1())
    t1 = time.perf_counter()
    t["mesh"] = t1 - t0
    K = asm(linear_elasticity(case1.LAM, case1.MU), basis)

    @BilinearForm
    def mass(u, v, w):
        return u * v

    lumped = np.asarray(asm(mass, scalar).sum(axis=1)).ravel() * case1.DENSITY
    xd, yd = basis.nodal_dofs
    f = np.zeros(basis.N)
    f[yd] = -lumped
    left = np.flatnonzero(p[:, 0] <= 1e-12)
    fixed = np.concatenate([xd[left], yd[left]])
    t2 = time.perf_counter()
    t["assembly"] = t2 - t1
    u = solve(*condense(K, f, D=fixed))
    t3 = time.perf_counter()
    t["solve"] = t3 - t2
    t["total"] = t3 - t0
    return np.column_stack([u[xd], u[yd]]), t


def drape_membrane(nx, ny):
    """drape's linearised displacement per unit gravity, (n, 2), and timings of its two runs."""
    s = case1.S_LINEAR * case1.G_FINITE
    t0 = time.perf_counter()
    plus, minus = _drape_static(nx, ny, s), _drape_static(nx, ny, -s)
    wall = time.perf_counter() - t0
    u = (plus.displacement[:, :2] - minus.displacement[:, :2]) / (2 * s)
    return u, _timing(wall, (plus, minus))


def drape_tolerance(nx) -> float:
    """Newton's relative force tolerance for the membrane runs: 1e-8 at 64 cells, scaled with nx^2 like
    the round-off floor of the relative residual (measured stagnation: 1.4e-9 at 64x32, 1.05e-8 at
    128x64; case 1's 1e-9 is below the floor from 64x32 on)."""
    return 1e-8 * max(1.0, (nx / 64) ** 2)


def _drape_static(nx, ny, g):
    text = drapeval.scene_text(
        "membrane_linear.toml", nx=nx, ny=ny, diagonal="ij", gx=0.0, gy=repr(-g), load_steps=1,
        tolerance=drape_tolerance(nx),
    )
    return drapeval.run_scene(text)


def _timing(wall, results):
    keys = ("assembly", "factorization", "solve", "total")
    t = {k: sum(r.summary["timing"][k] for r in results) for k in keys}
    t["wall"] = wall
    t["newton"] = sum(r.summary["newton"]["iterations_total"] for r in results)
    return t


def skfem_morley(n):
    """Morley on an n x n mesh of the unit square, simply supported: (w D / (q a^4) at the centre, timings)."""
    t = {}
    t0 = time.perf_counter()
    from skfem import Basis, BilinearForm, ElementTriMorley, MeshTri, asm, condense, solve
    from skfem.helpers import dd, ddot, eye, trace
    from skfem.models.poisson import unit_load

    x = np.linspace(0.0, 1.0, n + 1)
    mesh = MeshTri.init_tensor(x, x)
    basis = Basis(mesh, ElementTriMorley())
    t1 = time.perf_counter()
    t["mesh"] = t1 - t0
    D, nu, q = case2.D, case2.POISSON, case2.Q

    @BilinearForm
    def bending(u, v, w):
        def moment(T):
            return D * ((1 - nu) * T + nu * eye(trace(T), 2))

        return ddot(moment(dd(u)), dd(v))

    K = asm(bending, basis)
    f = q * asm(unit_load, basis)
    fixed = basis.get_dofs().all("u")
    t2 = time.perf_counter()
    t["assembly"] = t2 - t1
    w = solve(*condense(K, f, D=fixed))
    t3 = time.perf_counter()
    t["solve"] = t3 - t2
    t["total"] = t3 - t0
    centre = np.flatnonzero(np.all(np.abs(mesh.p - 0.5) < 1e-12, axis=0))[0]
    return float(w[basis.nodal_dofs[0, centre]]) * D / q, t


def drape_plate(n):
    bending, pattern = PLATE_MODEL
    t0 = time.perf_counter()
    coef, r = case2.drape_plate(n, pattern, bending, "simply_supported")
    return coef, _timing(time.perf_counter() - t0, (r,))


def membrane_row(nx, ny) -> dict:
    drapeval.drape_binary()  # build (once) before any clock starts
    u_ref, ts = skfem_membrane(nx, ny)
    u, td = drape_membrane(nx, ny)
    diff = float(np.max(np.abs(u - u_ref)) / np.max(np.abs(u_ref)))
    return {"problem": "membrane", "size": f"{nx}x{ny}", "dofs": 2 * (nx + 1) * (ny + 1),
            "skfem": ts, "drape": td, "difference": diff}


def plate_row(n) -> dict:
    drapeval.drape_binary()
    c_ref, ts = skfem_morley(n)
    c, td = drape_plate(n)
    return {"problem": "plate", "size": f"{n}x{n}", "coef_morley": c_ref, "coef_drape": c,
            "navier": case2.navier_centre(), "skfem": ts, "drape": td, "difference": abs(c - c_ref) / c_ref}


def study(membrane_sizes=MEMBRANE_SIZES, plate_sizes=PLATE_SIZES) -> list:
    return [membrane_row(nx, ny) for nx, ny in membrane_sizes] + [plate_row(n) for n in plate_sizes]


def table(rows) -> str:
    out = []
    for r in rows:
        s, d = r["skfem"], r["drape"]
        out.append([
            r["problem"], r["size"], s["mesh"], s["assembly"], s["solve"], s["total"], d["wall"],
            d["assembly"], d["factorization"] + d["solve"], d["newton"], d["wall"] / s["total"], r["difference"],
        ])
    return drapeval.markdown_table(
        ["problem", "cells", "skfem mesh (s)", "skfem assembly (s)", "skfem solve (s)", "skfem total (s)",
         "drape wall (s)", "drape assembly (s)", "drape factor+solve (s)", "drape Newton its",
         "drape / skfem", "answer difference (rel.)"],
        out,
        fmt={2: "{:.3f}", 3: "{:.3f}", 4: "{:.3f}", 5: "{:.3f}", 6: "{:.3f}", 7: "{:.3f}", 8: "{:.3f}",
             10: "{:.2f}", 11: "{:.2e}"},
    )


def plate_table(rows) -> str:
    out = [[r["size"], r["coef_morley"], r["coef_drape"], r["navier"]] for r in rows if r["problem"] == "plate"]
    return drapeval.markdown_table(
        ["cells", "Morley w D / q a^4", f"drape {PLATE_MODEL[0]} ({PLATE_MODEL[1]})", "Navier series"],
        out, fmt={1: "{:.6f}", 2: "{:.6f}", 3: "{:.6f}"},
    )


def section(figdir=None) -> str:
    # the doc shows the small sizes only (fast); `validation/bench/cost.py` prints the full table
    rows = study(MEMBRANE_SIZES[:1], PLATE_SIZES[:2])
    return f"""## Case 6: cost against the reference

{__doc__.split(chr(10), 2)[2].strip()}

Small sizes (as generated for this page; timings from one run on a shared 2-core machine, indicative
only; drape's wall time includes process start, scene parsing and writing final.vtu and summary.json, and
for the membrane two static solves):

{table(rows)}

{plate_table(rows)}

Full sizes (64x32 to 256x128 membrane, plates to 64x64): `validation/.venv/bin/python validation/bench/cost.py`.
Check: `validation/tests/test_case6_cost.py` (smallest size; answers agree, no timing assertion).
"""
