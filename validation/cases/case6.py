"""Case 6: cost against the reference, drape and scikit-fem on the same problems, end to end.

Two problems, each solved by both codes and timed end to end (wall clock of the whole computation):

* **membrane, linear** (item (a) of issue 10): case 1's setup (1 m x 0.5 m, pinned along x = 0, in-plane
  gravity, StVK) on `ij` grids of `nx x ny` cells, as the plane-stress problem scikit-fem solves
  (`scenes/membrane_plane.toml`: every vertex's z pinned, 2 DOFs per vertex). drape: one `drape run` of a
  linear static analysis (`[solve] linear = true`: one solve with the exact tangent at rest, which for
  StVK is P1 linear elasticity). scikit-fem: P1 linear elasticity on the identical mesh (drape's vertex
  numbering and triangles, `cases.case1.grid`), lumped load; timed as mesh + basis, assembly (stiffness and
  lumped load), solve (condense + sparse direct solve). The same discretisation: the answers differ by
  round-off, max |u_drape - u_P1| / max |u_P1|.
* **membrane, StVK** (item (b)): the same plane problem at the finite load g = 5 m/s^2: drape's static
  Newton on the exact tangent (`projection = "none"`, the full load at once) against case 1's scikit-fem
  StVK Newton (residual and tangent written as skfem forms, stopped at a relative step of 1e-13), each
  timed end to end. The same energy on the same mesh: the answers differ by the solvers' tolerances.
* **plate**: case 2's simply supported square plate (`scenes/plate_simply_supported.toml`), drape's best
  bending model there (`hinge` on `crossed` grids; case 2 shows that no hinge-type model converges to the
  Kirchhoff plate, `crossed` lands nearest) against scikit-fem's Morley element on an n x n mesh: centre
  deflection coefficient w D / (q a^4); difference relative to Morley. The models differ, so this
  difference measures drape's discretisation error, not round-off.

drape's time is the wall time of its `drape run` process (scene load, assembly, Newton, writing final.vtu
and summary.json; summary.json's split of assembly, factorisation and solve is reported beside it).
`validation/bench/cost.py` runs the full sizes and prints the table; the pytest check runs the smallest
size only and asserts that the answers agree (no timing assertion).

Why the plane problem: drape's 3D sheet (case 1's scene, StVK + hinge) has out-of-plane unknowns whose
stiffness is the geometric stiffness of the in-plane stress, negative where the sheet is compressed (near
the pinned corner), so Newton needs a projected or regularised tangent there. The per-element projection
also changes the in-plane tangent of every compressed element, and Newton then converges linearly near
the answer: docs/performance.md, "Static solves", has the iteration counts.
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
    """drape's linear static answer per unit gravity, (n, 2), and the timings of its run."""
    t0 = time.perf_counter()
    r = drapeval.run_scene(_plane_scene(nx, ny, -1.0, "linear = true"))
    wall = time.perf_counter() - t0
    return r.displacement[:, :2], _timing(wall, (r,))


def drape_membrane_stvk(nx, ny):
    """drape's StVK equilibrium at g = G_FINITE on the plane problem, (n, 2), and the timings of its run."""
    solve = f'projection = "none"\ntolerance = {drape_tolerance(nx)}'
    t0 = time.perf_counter()
    r = drapeval.run_scene(_plane_scene(nx, ny, -case1.G_FINITE, solve))
    wall = time.perf_counter() - t0
    return r.displacement[:, :2], _timing(wall, (r,))


def drape_tolerance(nx) -> float:
    """Newton's relative force tolerance for the finite-load runs: 1e-10 at 64 cells, scaled with nx^2 like
    the round-off floor of the relative residual (Newton also stops on a relative step of 1e-6, after
    which its quadratic convergence has the answer to about 1e-12)."""
    return 1e-10 * max(1.0, (nx / 64) ** 2)


def _plane_scene(nx, ny, g, solve):
    return drapeval.scene_text("membrane_plane.toml", nx=nx, ny=ny, g=repr(g), solve=solve)


def _timing(wall, results):
    keys = ("assembly", "factorization", "solve", "total")
    t = {k: sum(r.summary["timing"][k] for r in results) for k in keys}
    t["wall"] = wall
    t["newton"] = sum(r.summary["newton"]["iterations_total"] for r in results)
    return t


def skfem_stvk(nx, ny):
    """scikit-fem's StVK Newton (case 1's) at g = G_FINITE on drape's grid. Returns (u (n, 2), timings)."""
    t = {}
    t0 = time.perf_counter()
    p, tris = case1.grid(nx, ny, "ij")
    fem = case1.Skfem(p, tris, linear=False)
    t1 = time.perf_counter()
    t["mesh"] = t1 - t0  # mesh, bases, lumped load
    u, iterations = fem.stvk(case1.G_FINITE)
    t2 = time.perf_counter()
    t["assembly"] = float("nan")  # Newton's assemblies and solves interleave: reported as one
    t["solve"] = t2 - t1
    t["total"] = t2 - t0
    t["newton"] = iterations
    return u, t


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
    """(a): the linear membrane."""
    drapeval.drape_binary()  # build (once) before any clock starts
    u_ref, ts = skfem_membrane(nx, ny)
    u, td = drape_membrane(nx, ny)
    return {"problem": "membrane linear", "size": f"{nx}x{ny}", "dofs": 2 * (nx + 1) * (ny + 1),
            "skfem": ts, "drape": td, "difference": _relative(u, u_ref)}


def membrane_stvk_row(nx, ny) -> dict:
    """(b): the finite-load StVK membrane."""
    drapeval.drape_binary()
    u_ref, ts = skfem_stvk(nx, ny)
    u, td = drape_membrane_stvk(nx, ny)
    return {"problem": "membrane StVK", "size": f"{nx}x{ny}", "dofs": 2 * (nx + 1) * (ny + 1),
            "skfem": ts, "drape": td, "difference": _relative(u, u_ref)}


def sheet_3d_row(nx, ny, projection) -> dict:
    """Case 1's 3D sheet (StVK + hinge, 3 unknowns per vertex) at g = G_FINITE with the given Newton
    projection, against scikit-fem's StVK: why the plane problem and `out-of-plane` need fewer Newton
    iterations (docs/performance.md, "Static solves against scikit-fem")."""
    drapeval.drape_binary()
    text = drapeval.scene_text(
        "membrane_linear.toml", nx=nx, ny=ny, diagonal="ij", gx=0.0, gy=repr(-case1.G_FINITE), load_steps=1,
        tolerance=drape_tolerance(nx),
    ).replace('kind = "static"', f'kind = "static"\nprojection = "{projection}"')
    t0 = time.perf_counter()
    r = drapeval.run_scene(text)
    td = _timing(time.perf_counter() - t0, (r,))
    td["factorizations"] = r.summary["newton"]["factorizations"]
    p, tris = case1.grid(nx, ny, "ij")
    u_ref, _ = case1.Skfem(p, tris, linear=False).stvk(case1.G_FINITE)
    return {"size": f"{nx}x{ny}", "projection": projection, "drape": td,
            "difference": _relative(r.displacement[:, :2], u_ref),
            "out_of_plane": float(np.max(np.abs(r.displacement[:, 2])))}


def sheet_3d_table(rows) -> str:
    out = [[r["size"], r["projection"], r["drape"]["newton"], r["drape"]["factorizations"], r["drape"]["wall"],
            r["drape"]["assembly"], r["drape"]["factorization"] + r["drape"]["solve"], r["difference"]]
           for r in rows]
    return drapeval.markdown_table(
        ["cells", "projection", "Newton its", "factorisations", "drape wall (s)", "assembly (s)",
         "factor+solve (s)", "vs scikit-fem StVK (rel.)"],
        out, fmt={4: "{:.3f}", 5: "{:.3f}", 6: "{:.3f}", 7: "{:.1e}"},
    )


def _relative(u, u_ref) -> float:
    return float(np.max(np.abs(u - u_ref)) / np.max(np.abs(u_ref)))


def plate_row(n) -> dict:
    drapeval.drape_binary()
    c_ref, ts = skfem_morley(n)
    c, td = drape_plate(n)
    return {"problem": "plate", "size": f"{n}x{n}", "coef_morley": c_ref, "coef_drape": c,
            "navier": case2.navier_centre(), "skfem": ts, "drape": td, "difference": abs(c - c_ref) / c_ref}


def study(membrane_sizes=MEMBRANE_SIZES, plate_sizes=PLATE_SIZES) -> list:
    return ([membrane_row(nx, ny) for nx, ny in membrane_sizes]
            + [membrane_stvk_row(nx, ny) for nx, ny in membrane_sizes]
            + [plate_row(n) for n in plate_sizes])


def table(rows) -> str:
    out = []
    for r in rows:
        s, d = r["skfem"], r["drape"]
        out.append([
            r["problem"], r["size"], s["mesh"], s["assembly"], s["solve"], s["total"], s.get("newton", 1),
            d["wall"], d["assembly"], d["factorization"] + d["solve"], d["newton"], d["wall"] / s["total"],
            r["difference"],
        ])
    return drapeval.markdown_table(
        ["problem", "cells", "skfem mesh (s)", "skfem assembly (s)", "skfem solve (s)", "skfem total (s)",
         "skfem Newton its", "drape wall (s)", "drape assembly (s)", "drape factor+solve (s)",
         "drape Newton its", "drape / skfem", "answer difference (rel.)"],
        out,
        fmt={2: "{:.3f}", 3: "{:.3f}", 4: "{:.3f}", 5: "{:.3f}", 7: "{:.3f}", 8: "{:.3f}", 9: "{:.3f}",
             11: "{:.2f}", 12: "{:.2e}"},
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
only; drape's wall time includes process start, scene parsing and writing final.vtu and summary.json;
scikit-fem's StVK "solve" is its whole Newton loop, assemblies included):

{table(rows)}

{plate_table(rows)}

Full sizes (64x32 to 256x128 membrane, plates to 64x64): `validation/.venv/bin/python validation/bench/cost.py`.
Check: `validation/tests/test_case6_cost.py` (smallest size; answers agree, no timing assertion).
"""
