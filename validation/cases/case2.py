"""Case 2: Kirchhoff plate, unit square, uniform load, simply supported and clamped.

drape (`validation/scenes/plate_simply_supported.toml`, `plate_clamped.toml`: a StVK membrane for in-plane
stability plus `hinge` or `quadratic-bending` with `k = D/6`, gravity along -z as the load, deflection about
0.3% of the thickness so the response is linear) against two references:

* the analytic solutions: Navier's double sine series for the simply supported plate,
  `w(a/2, a/2) = 16 q a^4 / (pi^6 D) sum_{m,n odd} (-1)^((m+n)/2 - 1) / (m n (m^2 + n^2)^2)`
  (computed here, 0.00406235 q a^4 / D), and the classical clamped value `0.00126532 q a^4 / D`
  (Timoshenko & Woinowsky-Krieger, Theory of Plates and Shells, ch. 6);
* scikit-fem's Morley element (`ElementTriMorley`, as in scikit-fem's example ex02), the classic
  nonconforming Kirchhoff plate element, whose centre deflection converges at order 2.

Reported: the centre deflection as the coefficient `w D / (q a^4)`, its error against the analytic value,
and the observed order `log2(e_n / e_2n)`. Hinge-type energies on structured grids are anisotropic
(docs/bending.md): their limit is not the Kirchhoff plate, so their error stops decreasing at a
pattern-dependent level. The table shows where.
"""

from __future__ import annotations

import numpy as np

import drapeval

YOUNG, POISSON, THICK, DENSITY = 1.0e6, 0.3, 0.01, 1.0
D = YOUNG * THICK**3 / (12 * (1 - POISSON**2))
Q = 7e-4  # N/m^2 (density 1 kg/m^2 times gravity): w_max ~ 3e-5 m = 0.3% of h
CLAMPED = 0.00126532
LEVELS = (8, 16, 32, 64)
PATTERNS = ("ij", "alternating", "crossed")


def navier_centre(terms=401):
    """Navier's series for the centre deflection of a simply supported square plate, as w D / (q a^4)."""
    m = np.arange(1, 2 * terms, 2, dtype=float)
    M, N = np.meshgrid(m, m)
    sign = (-1.0) ** ((M + N) / 2 - 1)
    return float(16 / np.pi**6 * np.sum(sign / (M * N * (M**2 + N**2) ** 2)))


def exact(support):
    return navier_centre() if support == "simply_supported" else CLAMPED


def morley(n, support, density="kirchhoff"):
    """Morley element on an n x n structured mesh of the unit square; centre deflection as w D / (q a^4).

    `density = "kirchhoff"`: the isotropic plate `D/2 [(1 - nu) kappa : kappa + nu tr(kappa)^2]`.
    `density = "hinge-ij"`: the continuum limit of the hinge energy on `ij` grids (docs/bending.md, section
    6), `3 k [(C12 + C22)^2 + (C11 + C12)^2 + 4 C12^2]` with `k = D/6`, `C` the Hessian of w: the plate
    that drape's `ij` models should converge to."""
    from skfem import Basis, BilinearForm, ElementTriMorley, MeshTri, asm, condense, solve
    from skfem.helpers import dd, ddot, eye, trace
    from skfem.models.poisson import unit_load

    x = np.linspace(0.0, 1.0, n + 1)
    mesh = MeshTri.init_tensor(x, x)
    basis = Basis(mesh, ElementTriMorley())

    @BilinearForm
    def bending(u, v, w):
        def moment(T):  # D [(1 - nu) kappa + nu tr(kappa) I]
            return D * ((1 - POISSON) * T + POISSON * eye(trace(T), 2))

        return ddot(moment(dd(u)), dd(v))

    @BilinearForm
    def hinge_ij(u, v, w):  # second variation of (D/2) [(C12 + C22)^2 + (C11 + C12)^2 + 4 C12^2]
        a, b = dd(u), dd(v)
        return D * (
            (a[0, 1] + a[1, 1]) * (b[0, 1] + b[1, 1]) + (a[0, 0] + a[0, 1]) * (b[0, 0] + b[0, 1])
            + 4 * a[0, 1] * b[0, 1]
        )

    K = asm({"kirchhoff": bending, "hinge-ij": hinge_ij}[density], basis)
    f = Q * asm(unit_load, basis)
    boundary = basis.get_dofs()
    fixed = boundary.all() if support == "clamped" else boundary.all("u")
    w = solve(*condense(K, f, D=fixed))
    centre = np.flatnonzero(np.all(np.abs(mesh.p - 0.5) < 1e-12, axis=0))[0]
    return float(w[basis.nodal_dofs[0, centre]]) * D / Q


def drape_plate(n, diagonal, bending, support):
    """drape's static centre deflection (positive down) as w D / (q a^4), and the run's Result."""
    text = drapeval.scene_text(f"plate_{support}.toml", nx=n, diagonal=diagonal, bending=bending, gravity=-Q)
    r = drapeval.run_scene(text)
    centre = np.flatnonzero(np.all(np.abs(r.rest[:, :2] - 0.5) < 1e-12, axis=1))
    assert len(centre) == 1, "the centre is a grid vertex for even n"
    return -float(r.displacement[centre[0], 2]) * D / Q, r


def models():
    """(support, bending, pattern) for every drape variant: clamps need the hinge."""
    out = []
    for support, benders in [("simply_supported", ("hinge", "quadratic-bending")), ("clamped", ("hinge",))]:
        for bending in benders:
            for pattern in PATTERNS:
                out.append((support, bending, pattern))
    return out


def study(levels=LEVELS, morley_levels=(8, 16, 32, 64)):
    """Every model at every level, and Morley. Returns a list of dicts (one per model) with the
    coefficients, errors against the analytic value and observed orders."""
    rows = []
    for support in ("simply_supported", "clamped"):
        c = np.array([morley(n, support) for n in morley_levels])
        rows.append(_row(support, "Morley (skfem)", "ij", morley_levels, c))
        c = np.array([morley(n, support, "hinge-ij") for n in morley_levels])
        rows.append(_row(support, "Morley, hinge-ij limit density", "ij", morley_levels, c))
    for support, bending, pattern in models():
        c = np.array([drape_plate(n, pattern, bending, support)[0] for n in levels])
        rows.append(_row(support, bending, pattern, levels, c))
    return rows


def _row(support, model, pattern, levels, coef):
    ref = exact(support)
    err = np.abs(coef - ref) / ref
    diffs = np.abs(np.diff(coef))
    return {
        "support": support, "model": model, "pattern": pattern, "levels": list(levels), "coef": coef,
        "err": err, "order": drapeval.observed_orders(1.0 / np.array(levels), err),
        # self-convergence: order of the successive differences (meaningful when the limit is not the plate)
        "self_order": np.log2(diffs[:-1] / diffs[1:]) if len(diffs) > 1 else np.array([]),
        # Richardson limit from the last three levels, assuming the observed self-convergence order
        "limit": _richardson(coef),
    }


def _richardson(c):
    if len(c) < 3:
        return float("nan")
    d1, d2 = c[-2] - c[-3], c[-1] - c[-2]
    if d1 == 0 or d2 / d1 <= 0 or d2 / d1 >= 1:
        return float("nan")
    r = d2 / d1
    return float(c[-1] + d2 * r / (1 - r))


def table(rows):
    out = []
    for support in ("simply_supported", "clamped"):
        ref = exact(support)
        out.append(f"**{support.replace('_', ' ')}** (exact w D / (q a^4) = {ref:.8f})")
        out.append("")
        sel = [r for r in rows if r["support"] == support]
        all_levels = sorted({n for r in sel for n in r["levels"]})
        header = ["model", "pattern"] + [f"n={n}: coef (error)" for n in all_levels]
        header += ["observed order (last)", "self-conv. order", "extrapolated limit / exact"]
        body = []
        for r in sel:
            cells = [r["model"], r["pattern"]]
            for n in all_levels:
                k = r["levels"].index(n) if n in r["levels"] else None
                cells.append("-" if k is None else f"{r['coef'][k]:.6f} ({r['err'][k]:.2%})")
            cells.append(f"{r['order'][-1]:.2f}")
            cells.append(f"{r['self_order'][-1]:.2f}" if len(r["self_order"]) else "-")
            cells.append(f"{r['limit'] / ref:.4f}" if np.isfinite(r["limit"]) else "-")
            body.append(cells)
        out.append(drapeval.markdown_table(header, body))
        out.append("")
    return "\n".join(out)


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, support in zip(axes, ("simply_supported", "clamped")):
        for r in rows:
            if r["support"] != support:
                continue
            style = ("k-o" if r["model"] == "Morley (skfem)" else "k--s") if r["model"].startswith("Morley") else "-o"
            ax.loglog(r["levels"], r["err"], style, label=f"{r['model']} {r['pattern']}", ms=4)
        n = np.array([8, 64])
        ax.loglog(n, 0.5 * (n / 8.0) ** -2, "k:", lw=0.8, label="order 2")
        ax.set_xlabel("cells per side n")
        ax.set_ylabel("relative error of w(centre)")
        ax.set_title(support.replace("_", " "))
        ax.legend(fontsize=7)
        ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def findings(rows):
    """The measured conclusions, as markdown bullets computed from the rows."""
    get = {(r["support"], r["model"], r["pattern"]): r for r in rows}
    out = []
    for support in ("simply_supported", "clamped"):
        m = get[(support, "Morley (skfem)", "ij")]
        out.append(f"- {support.replace('_', ' ')}: Morley converges to the analytic value at order "
                   f"{m['order'][-1]:.2f} ({m['err'][-1]:.2%} at n = {m['levels'][-1]}).")
        theory = get[(support, "Morley, hinge-ij limit density", "ij")]["limit"]
        h = get[(support, "hinge", "ij")]
        out.append(f"  - drape `hinge` on `ij` extrapolates to {h['limit'] / theory:.4f} x the limit predicted by "
                   f"the `ij` hinge density of docs/bending.md ({theory / exact(support):.3f} x the plate): the "
                   "analysis is confirmed, and the `ij` models converge to the wrong plate.")
        for pattern in PATTERNS:
            r = get[(support, "hinge", pattern)]
            out.append(f"  - `{pattern}`: limit {r['limit'] / exact(support):.3f} x the plate, self-convergence "
                       f"order {r['self_order'][-1]:.2f}, error at n = {r['levels'][-1]}: {r['err'][-1]:.2%}.")
    q = get[("simply_supported", "quadratic-bending", "crossed")]["coef"]
    hc = get[("simply_supported", "hinge", "crossed")]["coef"]
    out.append(f"- `quadratic-bending` equals `hinge` in this linear regime (largest relative difference "
               f"{max(abs(a / b - 1) for a, b in zip(q, hc)):.1e} on `crossed`), as its construction says.")
    c = get[("clamped", "hinge", "crossed")]
    k = int(np.argmin(c["err"]))
    out.append("- No drape bending model converges to the Kirchhoff plate on these grid patterns. The clamped "
               f"`crossed` error passes through {c['err'][k]:.2%} at n = {c['levels'][k]} on its way to a limit "
               f"{abs(c['limit'] / exact('clamped') - 1):.1%} off: a single small error at one resolution is not "
               "evidence of convergence.")
    return "\n".join(out)


def section(figdir=None):
    rows = study()
    md = [
        "## 2. Kirchhoff plate: simply supported and clamped square",
        "",
        __doc__.split("\n", 2)[2].strip(),
        "",
        f"E = {YOUNG:g} Pa, nu = {POISSON}, h = {THICK} m, D = {D:.7f} N m, q = {Q:g} N/m^2, a = 1 m. "
        "`coef (error)`: centre deflection w D / (q a^4) and its relative error against the analytic value; "
        "`observed order`: log2 of the error ratio between the last two levels; `self-conv. order`: the same "
        "for successive differences (the rate towards the model's own limit); `extrapolated limit`: "
        "Richardson from the last three levels.",
        "",
        table(rows),
        "**Findings.**",
        "",
        findings(rows),
        "",
        "Check: `validation/tests/test_case2_plate.py`.",
    ]
    if figdir is not None:
        plot(rows, figdir / "case2_plate.png")
        md += ["", "![case 2](validation/case2_plate.png)"]
    return "\n".join(md)
