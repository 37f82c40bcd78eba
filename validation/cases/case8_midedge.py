"""Case 8: the midedge-director bending model (`midedge-bending`) on case 2's plates and case 3's strip.

drape's `midedge-bending` is the midedge-director thin shell (Chen, Wang, Vouga et al. 2018; libshell's
MidedgeAngle formulations): one extra unknown per edge, the director's angle about the edge, and a second
fundamental form per triangle built from its three vertices and its three edge directors. Linearised about
a flat plate it is the Morley element (vertex deflections plus one normal slope per edge), so it must
converge to the Kirchhoff plate at order 2 on any mesh, which no hinge energy does (case 2). Three claims:

* **Convergence.** Case 2's plates, linearised as case 2 does it (h = 0.01 m, q = 7e-4 N/m^2 as gravity
  on an areal density of 1 kg/m^2, one static load step: w_max about 0.3% of h, nonlinear terms ~2e-5
  relative), on the `ij`, `alternating` and `crossed` grids and on the `ij` grid with its interior vertices
  jittered by up to 25% of the cell size (seeded, the centre vertex kept; written as an OBJ that the scene
  reads with `mesh.obj`), n = 8 .. 64: simply supported (Navier), clamped (0.00126532 q a^4 / D) and
  simply supported on x = 0 and x = 1 (rollers: the scene says why) with the other two edges free, nu = 0
  (the beam, 5 q a^4 / (384 D)).
  Goal: centre deflection within 1% at n = 64, observed order >= 1.8 between every pair of levels.
* **The Morley identity.** On the mesh drape actually used (its points and triangles read back from
  final.vtu) scikit-fem's `ElementTriMorley` plate is solved with drape's lumped load, `q A_t / 3` from
  each triangle to each of its vertices' *value* DOFs (the edge normal-slope DOFs get no load), simply
  supported (`w = 0` on boundary vertices; natural conditions on the slopes), clamped (also the
  boundary edges' slope DOFs `= 0`) and the two-edge plate (`w = 0` on x = 0 and x = 1 only). drape's
  vertex deflections must equal Morley's vertex values to 1e-6 of the largest deflection. At case 2's
  load the geometric nonlinearity (up to ~2e-5) would hide a 1e-6 difference, so this check runs at
  q / 100 (nonlinearity ~1e-9; see `Q_IDENTITY`).
* **The cantilever** of case 3 (L = 1 m, b = 0.125 m, nu = 0, clamped at x = 0) at 80 x 8 cells on `ij`
  and `crossed`: the small-load tip against Euler-Bernoulli `q L^4 / (8 D)`, and the large-deflection tip
  at load parameters `K = q L^3 / D = 1` and `10` against the elastica of case 3 (EI = D b, nominal), all
  within 1%.

The hinge (`hinge`, k = D/6) runs on the same scenes for comparison.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

import drapeval
from cases import case2, case3

YOUNG, THICK = 1.0e6, 0.01
Q = case2.Q
"""Case 2's load, N/m^2."""
Q_IDENTITY = Q / 100
"""The Morley identity's load: the geometric nonlinearity of w is ~2e-9 relative instead of ~2e-5 at Q
(measured with the hinge: w / q at Q / 10 and Q / 100 differ by 2e-9 .. 2.4e-7, and it scales as q^2)."""
LEVELS = (8, 16, 32, 64)
PATTERNS = ("ij", "alternating", "crossed", "jittered")
SUPPORTS = ("simply_supported", "clamped", "two_edges")
IDENTITY_SUPPORTS = SUPPORTS
"""Simply supported, clamped, and the two-edge plate, whose free edges check the natural conditions."""
IDENTITY_LEVELS = (8, 16)
IDENTITY_TOLERANCE = 1e-6
MIDEDGE = "midedge-bending"
FORMULATIONS = ("tan", "sin", "angle")
JITTER = 0.25
"""Each coordinate of an interior vertex moves by uniform(-JITTER, JITTER) x the cell size."""
SEED = 20261217
TOLERANCE = 1e-5
"""Newton's relative force balance for the plate runs at Q, case 2's: Newton stops after 2 iterations at
~5e-8."""
IDENTITY_NEWTON_TOLERANCE = 1e-4
"""Newton's relative force balance at Q_IDENTITY. The floor set by round-off in the stiff membrane's forces
scales as 1 / q and is 5e-6 .. 1.1e-5 at Q / 100 (measured, n = 8 .. 32), so case 2's 1e-5 cannot always be
met there. Newton stops after one or two iterations: the first, from the flat rest state, is exactly drape's
linearisation `H(rest)^-1 f`; the second moves w by the geometric nonlinearity, ~1e-9 of w at this load."""
GOAL_ERROR, GOAL_ORDER = 1e-2, 1.8
STRIP_CELLS = (80, 8)
STRIP_PATTERNS = ("ij", "crossed")
STRIP_LOADS = (1.0, 10.0)
"""Elastica load parameters K = q L^3 / D."""
STRIP_LOAD_STEPS = {1.0: 1, 10.0: 5}
"""Load steps per K: the fewest Newton iterations measured at 80 x 8, ij (K = 1: 19 in one step, 30 in two;
K = 10: 94 in five, 209 in twenty); the tip is the same to 1e-6 either way."""

SUPPORT_NAMES = {
    "simply_supported": "simply supported",
    "clamped": "clamped",
    "two_edges": "two edges supported, two free (nu = 0)",
}


def poisson(support: str) -> float:
    return 0.0 if support == "two_edges" else 0.3


def rigidity(support: str) -> float:
    """D = E h^3 / (12 (1 - nu^2)), N m."""
    nu = poisson(support)
    return YOUNG * THICK**3 / (12 * (1 - nu**2))


def exact(support: str) -> float:
    """The centre deflection as w D / (q a^4)."""
    return {"simply_supported": case2.navier_centre(), "clamped": case2.CLAMPED, "two_edges": 5 / 384}[support]


# --- meshes -------------------------------------------------------------------------------------------------

def jittered_mesh(n: int, amplitude: float = JITTER, seed: int = SEED):
    """drape's `ij` grid of the unit square (vertex (i, j) is `j (n + 1) + i`, cell triangles
    `[a, b, c], [a, c, d]` counter-clockwise) with every interior vertex but the centre moved by
    `uniform(-amplitude, amplitude) / n` in x and in y, from `numpy.random.default_rng([seed, n])`.
    Returns points (N, 2) and triangles (M, 3)."""
    x = np.linspace(0.0, 1.0, n + 1)
    X, Y = np.meshgrid(x, x)  # X[j, i] = x_i
    p = np.column_stack([X.ravel(), Y.ravel()])
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1))
    i, j = i.ravel(), j.ravel()
    interior = (i > 0) & (i < n) & (j > 0) & (j < n) & ~((2 * i == n) & (2 * j == n))
    rng = np.random.default_rng([seed, n])
    p[interior] += rng.uniform(-amplitude, amplitude, size=(int(interior.sum()), 2)) / n
    tris = []
    for jj in range(n):
        for ii in range(n):
            a = jj * (n + 1) + ii
            b, c, d = a + 1, a + n + 2, a + n + 1
            tris += [[a, b, c], [a, c, d]]
    tris = np.array(tris, dtype=np.int64)
    area = signed_areas(p, tris)
    if not np.all(area > 0):
        raise ValueError(f"jittered mesh n = {n}, seed {seed}: {np.sum(area <= 0)} inverted triangles")
    return p, tris


def signed_areas(p, tris):
    a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def write_obj(path: Path, p, tris) -> None:
    """An OBJ of a flat mesh (z = 0), coordinates written with repr (round-trips exactly), faces 1-based."""
    lines = [f"# case 8 jittered ij grid, {len(p)} vertices, {len(tris)} triangles"]
    lines += [f"v {x!r} {y!r} 0.0" for x, y in p.tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in tris.tolist()]
    path.write_text("\n".join(lines) + "\n")


def mesh_key(pattern: str, n: int, folder: Path) -> str:
    """The scene's `[mesh]` line: drape's grid, or (`jittered`) an OBJ written to `folder/mesh.obj`."""
    if pattern == "jittered":
        write_obj(folder / "mesh.obj", *jittered_mesh(n))
        return 'obj = "mesh.obj"'
    return f'grid = {{ size = [1.0, 1.0], cells = [{n}, {n}], diagonal = "{pattern}", plane = "xy" }}'


def formulation_line(bending: str, formulation: str | None) -> str:
    return f'formulation = "{formulation}"' if formulation is not None else ""


# --- drape --------------------------------------------------------------------------------------------------

def run_plate(n, pattern, support, bending=MIDEDGE, formulation=None, q=Q, tolerance=TOLERANCE):
    """One static drape run of `validation/scenes/plate_midedge_SUPPORT.toml`; its Result."""
    folder = Path(tempfile.mkdtemp(prefix="case8_"))
    text = drapeval.scene_text(
        f"plate_midedge_{support}.toml", mesh=mesh_key(pattern, n, folder), bending=bending,
        formulation=formulation_line(bending, formulation), gravity=-q, tolerance=tolerance,
    )
    return drapeval.run_scene(text, out=folder)


def centre_coef(r: drapeval.Result, support: str, q: float = Q) -> float:
    """drape's centre deflection (positive down) as w D / (q a^4)."""
    (c,) = np.flatnonzero(np.all(np.abs(r.rest[:, :2] - 0.5) < 1e-12, axis=1))
    return -float(r.displacement[c, 2]) * rigidity(support) / q


# --- scikit-fem's Morley on drape's own mesh ----------------------------------------------------------------

def lumped_load(p, tris, q=1.0):
    """drape's lumped load (drape-energy `lumped_masses` times gravity): q A_t / 3 from each triangle to each
    of its vertices."""
    f = np.zeros(len(p))
    np.add.at(f, tris.ravel(), np.repeat(q * np.abs(signed_areas(p, tris)) / 3, 3))
    return f


def morley_vertices(p, tris, support, load="lumped", stiffness_scale=1.0):
    """scikit-fem's Morley plate on the mesh (p (N, 2), tris (M, 3), drape's numbering) under unit q;
    returns the deflection at every vertex (positive in the load's direction, per unit q).

    `load = "lumped"`: drape's q A_t / 3 on the vertex-value DOFs, nothing on the edge-slope DOFs;
    `"consistent"`: the integral of q times each Morley basis function (what case 2 uses).
    `support`: `simply_supported` fixes the boundary vertices' values; `clamped` also the boundary edges'
    normal-slope DOFs; `two_edges` the vertex values on x = 0 and x = 1."""
    from skfem import Basis, BilinearForm, ElementTriMorley, MeshTri, asm, condense, solve
    from skfem.helpers import dd, ddot, eye, trace
    from skfem.models.poisson import unit_load

    nu, D = poisson(support), rigidity(support) * stiffness_scale
    mesh = MeshTri(np.ascontiguousarray(p[:, :2].T, dtype=float), np.ascontiguousarray(tris.T))
    basis = Basis(mesh, ElementTriMorley())

    @BilinearForm
    def bending(u, v, w):
        T = dd(u)
        return ddot(D * ((1 - nu) * T + nu * eye(trace(T), 2)), dd(v))

    K = asm(bending, basis)
    if load == "lumped":
        f = np.zeros(basis.N)
        f[basis.nodal_dofs[0]] = lumped_load(p[:, :2], tris)
    else:
        f = asm(unit_load, basis)
    if support == "two_edges":
        fixed = basis.get_dofs(lambda x: (x[0] < 1e-12) | (x[0] > 1 - 1e-12)).all("u")
    elif support == "clamped":
        fixed = basis.get_dofs().all()
    else:
        fixed = basis.get_dofs().all("u")
    w = solve(*condense(K, f, D=fixed))
    return w[basis.nodal_dofs[0]]


def identity_run(n, pattern, support, formulation=None, q=Q_IDENTITY):
    return run_plate(n, pattern, support, formulation=formulation, q=q, tolerance=IDENTITY_NEWTON_TOLERANCE)


def identity(n, pattern, support, formulation=None):
    """drape's vertex deflections against Morley's vertex values on drape's own mesh with drape's load."""
    r = identity_run(n, pattern, support, formulation)
    out = compare_with_morley(r, support)
    out.update({"n": n, "pattern": pattern, "support": support, "formulation": formulation or "tan"})
    return out


def compare_with_morley(r: drapeval.Result, support: str, q: float = Q_IDENTITY, **morley):
    """`max_i |w_drape,i - w_Morley,i| / max_i |w_Morley,i|` over every vertex of the run `r` (made at load
    q), Morley solved on r's rest points and triangles; `morley` goes to `morley_vertices`."""
    if np.max(np.abs(r.rest[:, 2])) != 0.0:
        raise ValueError(f"{r.out}: the plate's rest mesh is not flat")
    w_drape = -r.displacement[:, 2] / q
    w_morley = morley_vertices(r.rest, r.triangles, support, **morley)
    scale = np.max(np.abs(w_morley))
    worst = int(np.argmax(np.abs(w_drape - w_morley)))
    return {
        "rel": float(np.abs(w_drape - w_morley)[worst] / scale),
        "worst_vertex": worst, "worst_at": r.rest[worst, :2].tolist(),
        "w_drape": w_drape, "w_morley": w_morley,
        "in_plane": float(np.max(np.abs(r.displacement[:, :2])) / q / scale),
        "coef_drape": centre_coef(r, support, q), "vertices": len(r.rest),
        "residual": r.summary["newton"]["residual_max"], "newton": r.summary["newton"]["iterations_total"],
        "seconds": r.summary["timing"]["total"],
    }


# --- the cantilever -----------------------------------------------------------------------------------------

def strip_tip(nx, ny, pattern, q, load_steps, bending=MIDEDGE, formulation=None):
    """Case 3's tip deflection (mean -u_z over the vertices of x = L) of `cantilever_midedge.toml`."""
    text = drapeval.scene_text(
        "cantilever_midedge.toml", nx=nx, ny=ny, diagonal=pattern, bending=bending,
        formulation=formulation_line(bending, formulation), gravity=-q, load_steps=load_steps,
    )
    r = drapeval.run_scene(text)
    tip = np.abs(r.rest[:, 0] - case3.L) < 1e-12
    return float(np.mean(-r.displacement[tip, 2])), r


def strip_study(patterns=STRIP_PATTERNS, loads=STRIP_LOADS, cells=STRIP_CELLS, bendings=(MIDEDGE,)):
    """Rows: the linear tip against Euler-Bernoulli and the tips at K = q L^3 / D against the elastica."""
    rows = []
    for bending in bendings:
        for pattern in patterns:
            w, r = strip_tip(*cells, pattern, case3.Q_SMALL, 1, bending)
            ref = case3.euler_bernoulli(case3.Q_SMALL)
            rows.append(_strip_row(bending, pattern, cells, "linear", ref, w, r))
            for K in loads:
                w, r = strip_tip(*cells, pattern, K * case3.D / case3.L**3, STRIP_LOAD_STEPS[K], bending)
                rows.append(_strip_row(bending, pattern, cells, f"K = {K:g}", -case3.elastica(K) * case3.L, w, r))
    return rows


def _strip_row(bending, pattern, cells, load, ref, w, r):
    return {"bending": bending, "pattern": pattern, "cells": cells, "load": load, "reference": ref, "tip": w,
            "err": w / ref - 1, "newton": r.summary["newton"]["iterations_total"],
            "seconds": r.summary["timing"]["total"]}


# --- the plate study ----------------------------------------------------------------------------------------

def plate_row(pattern, support, levels=LEVELS, bending=MIDEDGE, formulation=None):
    """Centre deflections / exact at `levels`, their errors and observed orders; for `midedge-bending` also
    Morley's centre value on drape's mesh with drape's lumped load (`morley_ratio`), which it must equal."""
    coef, morley, seconds, newton = [], [], [], []
    for n in levels:
        r = run_plate(n, pattern, support, bending, formulation)
        coef.append(centre_coef(r, support))
        seconds.append(r.summary["timing"]["total"])
        newton.append(r.summary["newton"]["iterations_total"])
        if bending == MIDEDGE:
            (c,) = np.flatnonzero(np.all(np.abs(r.rest[:, :2] - 0.5) < 1e-12, axis=1))
            morley.append(morley_vertices(r.rest, r.triangles, support)[c] * rigidity(support))
    coef = np.array(coef)
    err = np.abs(coef / exact(support) - 1)
    row = {"pattern": pattern, "support": support, "bending": bending, "levels": list(levels),
           "coef": coef, "ratio": coef / exact(support), "err": err,
           "order": drapeval.observed_orders(1.0 / np.array(levels), err),
           "seconds": seconds, "newton": newton}
    if morley:
        row["morley_ratio"] = np.array(morley) / exact(support)
    return row


def plate_study(levels=LEVELS, patterns=PATTERNS, supports=SUPPORTS, bendings=(MIDEDGE, "hinge")):
    return [plate_row(p, s, levels, b) for b in bendings for s in supports for p in patterns]


def identity_study(levels=IDENTITY_LEVELS, patterns=PATTERNS, supports=IDENTITY_SUPPORTS):
    rows = [identity(n, p, s) for s in supports for p in patterns for n in levels]
    for f in FORMULATIONS[1:]:  # the other formulations linearise to the same plate
        rows += [identity(levels[0], p, s, f) for s in supports for p in ("ij", "jittered")]
    return rows


def study():
    return {"plates": plate_study(), "identity": identity_study(), "strip": strip_study(bendings=(MIDEDGE, "hinge"))}


# --- reporting ----------------------------------------------------------------------------------------------

def plate_table(rows):
    out = []
    for support in SUPPORTS:
        sel = [r for r in rows if r["support"] == support]
        if not sel:
            continue
        levels = sel[0]["levels"]
        out += [f"**{SUPPORT_NAMES[support]}** (exact w D / (q a^4) = {exact(support):.8f})", ""]
        header = ["model", "pattern"] + [f"n={n}" for n in levels]
        header += [f"order {a}/{b}" for a, b in zip(levels, levels[1:])] + [f"seconds (n={levels[-1]})"]
        body = []
        for r in sorted(sel, key=lambda r: r["bending"] != MIDEDGE):
            body.append([f"drape {r['bending']}", r["pattern"], *[f"{x:.5f}" for x in r["ratio"]],
                         *[f"{o:.2f}" for o in r["order"]], f"{r['seconds'][-1]:.2f}"])
            if "morley_ratio" in r:
                e = np.abs(r["morley_ratio"] - 1)
                body.append(["Morley, drape's mesh and load", r["pattern"], *[f"{x:.5f}" for x in r["morley_ratio"]],
                             *[f"{o:.2f}" for o in drapeval.observed_orders(1.0 / np.array(levels), e)], "-"])
        out += [drapeval.markdown_table(header, body), ""]
    return "\n".join(out)


def identity_table(rows):
    body = [[r["support"].replace("_", " "), r["pattern"], r["n"], r["formulation"], r["vertices"],
             f"{r['rel']:.1e}", f"{r['coef_drape']:.8f}", f"{r['in_plane']:.1e}", f"{r['residual']:.0e}"]
            for r in rows]
    return drapeval.markdown_table(
        ["support", "pattern", "n", "formulation", "vertices", "max |w_drape - w_Morley| / max |w|",
         "drape w D / (q a^4)", "max in-plane |u| / max |w|", "Newton residual"], body)


def strip_table(rows):
    body = [[r["bending"], r["pattern"], f"{r['cells'][0]}x{r['cells'][1]}", r["load"], f"{r['reference']:.6e}",
             f"{r['tip']:.6e}", f"{r['err']:+.3%}", r["newton"], f"{r['seconds']:.1f}"] for r in rows]
    return drapeval.markdown_table(
        ["bending", "pattern", "cells", "load", "reference tip (m)", "drape tip (m)", "error", "Newton",
         "seconds"], body)


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    colours = dict(zip(PATTERNS, ("C0", "C1", "C2", "C3")))
    for ax, support in zip(axes, SUPPORTS):
        for r in rows:
            if r["support"] != support:
                continue
            style = "-o" if r["bending"] == MIDEDGE else "--s"
            ax.loglog(r["levels"], r["err"], style, color=colours[r["pattern"]], ms=4,
                      label=f"{r['bending']} {r['pattern']}")
            if "morley_ratio" in r:
                first = r["pattern"] == PATTERNS[0]
                ax.loglog(r["levels"], np.abs(r["morley_ratio"] - 1), "kx", ms=7, mew=0.8,
                          label="Morley, drape's mesh and load" if first else None)
        n = np.array([8, 64])
        ax.loglog(n, 0.05 * (n / 8.0) ** -2, "k:", lw=0.8, label="order 2")
        ax.axhline(GOAL_ERROR, color="0.6", lw=0.6)
        levels = sorted({n for r in rows for n in r["levels"]})
        ax.set_xticks(levels, [str(k) for k in levels])
        ax.minorticks_off()
        ax.set_xlabel("cells per side n")
        ax.set_ylabel("|w(centre) / exact - 1|")
        ax.set_title(SUPPORT_NAMES[support], fontsize=9)
        ax.grid(True, which="both", lw=0.3)
    axes[0].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def findings(res):
    mid = [r for r in res["plates"] if r["bending"] == MIDEDGE]
    hinge = [r for r in res["plates"] if r["bending"] == "hinge"]
    out = []
    worst_err = max(mid, key=lambda r: r["err"][-1])
    worst_order = min(mid, key=lambda r: np.min(r["order"]))
    met = all(r["err"][-1] <= GOAL_ERROR and np.min(r["order"]) >= GOAL_ORDER for r in mid)
    out.append(
        f"- `midedge-bending` {'meets' if met else 'does NOT meet'} the goal on every pattern and support: the "
        f"largest error at n = {worst_err['levels'][-1]} is {worst_err['err'][-1]:.2%} ({worst_err['pattern']}, "
        f"{worst_err['support'].replace('_', ' ')}), the smallest observed order {np.min(worst_order['order']):.2f} "
        f"({worst_order['pattern']}, {worst_order['support'].replace('_', ' ')}).")
    if hinge:
        h = max(hinge, key=lambda r: r["err"][-1])
        out.append(f"- The hinge on the same scenes is off by up to {h['err'][-1]:.1%} at n = {h['levels'][-1]} "
                   f"({h['pattern']}, {h['support'].replace('_', ' ')}) and does not converge to the plate (case 2).")
    diff = max(abs(r["ratio"] / r["morley_ratio"] - 1).max() for r in mid)
    out.append(f"- At case 2's load drape's centre deflection and Morley's on the same mesh differ by at most "
               f"{diff:.1e} (every pattern, support and n): the geometric nonlinearity of that load, which the "
               "identity's load, q / 100, removes.")
    ident = res["identity"]
    worst = max(ident, key=lambda r: r["rel"])
    ok = worst["rel"] <= IDENTITY_TOLERANCE
    out.append(
        f"- Morley identity: over {len(ident)} runs (every pattern and support at n = "
        f"{', '.join(map(str, IDENTITY_LEVELS))}, and the sin and angle formulations) drape's vertex deflections "
        f"{'equal' if ok else 'do NOT equal'} Morley's vertex values to {worst['rel']:.1e} of the largest "
        f"deflection (worst: {worst['pattern']}, n = {worst['n']}, {worst['support'].replace('_', ' ')}, "
        f"{worst['formulation']}); the tolerance is {IDENTITY_TOLERANCE:g}.")
    strip = [r for r in res["strip"] if r["bending"] == MIDEDGE]
    ws = max(strip, key=lambda r: abs(r["err"]))
    out.append(f"- Cantilever, 80 x 8: the largest midedge error against beam theory and the elastica is "
               f"{ws['err']:+.2%} ({ws['pattern']}, {ws['load']}).")
    return "\n".join(out)


def section(figdir=None):
    res = study()
    md = [
        "## 8. The midedge-director bending model (`midedge-bending`)",
        "",
        __doc__.split("\n", 2)[2].strip(),
        "",
        f"E = {YOUNG:g} Pa, h = {THICK} m; nu = 0.3 (D = {rigidity('clamped'):.7f} N m) except for the two-edge "
        f"plate and the strip (nu = 0, D = {rigidity('two_edges'):.7f} N m); q = {Q:g} N/m^2, a = 1 m; jitter "
        f"{JITTER:.0%} of the cell size, seed {SEED}. Plate tables: centre deflection / exact at each n, the "
        "observed orders `log(e_n / e_2n) / log 2` of the relative error, and the run's wall time.",
        "",
        plate_table(res["plates"]),
        "**Morley identity** (load q / 100, drape's lumped vertex loads on Morley's value DOFs):",
        "",
        identity_table(res["identity"]),
        "",
        "**Cantilever strip** (case 3's scene with `midedge-bending`; linear: q = "
        f"{case3.Q_SMALL:g} N/m^2 against `q L^4 / (8 D)`; K = q L^3 / D against the elastica, EI = D b):",
        "",
        strip_table(res["strip"]),
        "",
        "**Findings.**",
        "",
        findings(res),
        "",
        "Check: `validation/tests/test_case8_midedge.py`.",
    ]
    if figdir is not None:
        plot(res["plates"], figdir / "case8_midedge.png")
        md += ["", "![case 8](validation/case8_midedge.png)"]
    return "\n".join(md)
