"""Case 3: cantilever strip under its own weight, small load (Euler-Bernoulli) and large deflection (elastica).

A strip L = 1 m by b = 0.125 m (cells 16x2, 32x4, 64x8, pattern `ij` and `crossed`), clamped on x = 0 with
`[[clamp]]` (ghost hinges), E = 1e6 Pa, h = 0.01 m, **nu = 0**, areal density 1 kg/m^2, gravity along -z
(`validation/scenes/cantilever_strip.toml`).

**Which EI.** For a strip of width b the Kirchhoff plate gives EI = D b (D = E h^3 / (12 (1 - nu^2))) when
the strip cannot curve across its width (wide strips, or a clamp holding the cross-section), and the beam
value E h^3 b / 12 = D (1 - nu^2) b where the cross-section curves freely (anticlastic curvature `-nu kappa`,
narrow strips; linear plate theory away from the clamp). With nu = 0 both coincide, so Euler-Bernoulli
`w_tip = q L^4 / (8 D)` is the unambiguous reference. A discrete energy has its own effective Poisson
coupling, though, fixed by the mesh rather than by the material (docs/bending.md: the hinge energy on
equilateral meshes behaves like nu = -1/3; on `ij` grids it is anisotropic, with density
`3 k [(C12 + C22)^2 + (C11 + C12)^2 + 4 C12^2]`). A free strip relaxes into that coupling (cross curvature
and twist), so drape's hinge strip is more flexible than Euler-Bernoulli on `ij` grids: minimising the `ij`
density over C12 and C22 for a given C11 gives 0.8 D, a tip deflection 1.25x too large away from the clamp.
The table shows it, together with scikit-fem Morley solutions of the same strip with the Kirchhoff density
(must give Euler-Bernoulli) and with the `ij` hinge density (what drape's `ij` strip must converge to).

**Large deflection.** The elastica of a cantilever under a distributed dead load w per unit length,
`EI theta'' = w (L - s) cos(theta)`, `theta(0) = 0`, `theta'(L) = 0`, `z' = sin(theta)`, solved with
`scipy.integrate.solve_bvp`, at the load parameter `w L^3 / EI = 3`. drape's tip is compared with the
elastica for EI = D b (the nominal value) and for the strip's effective EI measured from drape's own
small-load tip at the same mesh (`EI_eff = q b L^4 / (8 w_tip)`): the second isolates the geometric
nonlinearity from the stiffness constant.
"""

from __future__ import annotations

import numpy as np

import drapeval

L, B, YOUNG, THICK = 1.0, 0.125, 1.0e6, 0.01
POISSON = 0.0
D = YOUNG * THICK**3 / (12 * (1 - POISSON**2))
Q_SMALL = 1e-4  # N/m^2: tip 1.5e-4 m = 1.5% of h, linear
LOAD_PARAMETER = 3.0  # q L^3 / D for the large deflection
Q_LARGE = LOAD_PARAMETER * D / L**3
LEVELS = ((16, 2), (32, 4), (64, 8))
PATTERNS = ("ij", "crossed")


def euler_bernoulli(q):
    return q * L**4 / (8 * D)


def elastica(load_parameter, n=101):
    """Tip deflection / L of the cantilever elastica under a distributed dead load, lambda = w L^3 / EI.
    Nondimensional (s in [0, 1]): theta'' = lambda (1 - s) cos(theta), z' = sin(theta)."""
    from scipy.integrate import solve_bvp

    s = np.linspace(0.0, 1.0, n)

    def rhs(s, y):
        return np.vstack([y[1], load_parameter * (1 - s) * np.cos(y[0]), np.sin(y[0])])

    def bc(a, b):
        return np.array([a[0], b[1], a[2]])

    guess = np.zeros((3, n))
    guess[0] = -load_parameter * (s - s**2 + s**3 / 3) / 2  # the linear solution, theta < 0 is downwards
    sol = solve_bvp(rhs, bc, s, guess, tol=1e-9, max_nodes=100000)
    if not sol.success:
        raise RuntimeError(f"elastica: solve_bvp failed: {sol.message}")
    return float(sol.sol(1.0)[2])  # z(L)/L, negative


def drape_tip(nx, ny, diagonal, q, load_steps):
    """drape's tip deflection (mean z displacement of the vertices on x = L; positive downwards), and its
    spread across the tip (max - min, relative) which measures twist."""
    text = drapeval.scene_text(
        "cantilever_strip.toml", nx=nx, ny=ny, diagonal=diagonal, poisson=POISSON, gravity=-q,
        load_steps=load_steps,
    )
    r = drapeval.run_scene(text)
    tip = np.abs(r.rest[:, 0] - L) < 1e-12
    w = -r.displacement[tip, 2]
    return float(w.mean()), float((w.max() - w.min()) / w.mean()), r


def morley_strip(nx, ny, density="kirchhoff"):
    """Morley on the strip (clamped at x = 0, the other edges free), centre of the tip edge's mean
    deflection, for the Kirchhoff density with nu or drape's ij hinge density (see case2.morley)."""
    from skfem import Basis, BilinearForm, ElementTriMorley, MeshTri, asm, condense, solve
    from skfem.helpers import dd, ddot, eye, trace
    from skfem.models.poisson import unit_load

    mesh = MeshTri.init_tensor(np.linspace(0, L, nx + 1), np.linspace(0, B, ny + 1))
    basis = Basis(mesh, ElementTriMorley())

    @BilinearForm
    def kirchhoff(u, v, w):
        T = dd(u)
        return ddot(D * ((1 - POISSON) * T + POISSON * eye(trace(T), 2)), dd(v))

    @BilinearForm
    def hinge_ij(u, v, w):
        a, b = dd(u), dd(v)
        return D * ((a[0, 1] + a[1, 1]) * (b[0, 1] + b[1, 1]) + (a[0, 0] + a[0, 1]) * (b[0, 0] + b[0, 1])
                    + 4 * a[0, 1] * b[0, 1])

    K = asm({"kirchhoff": kirchhoff, "hinge-ij": hinge_ij}[density], basis)
    f = Q_SMALL * asm(unit_load, basis)
    fixed = basis.get_dofs(lambda x: x[0] < 1e-12).all()
    w = solve(*condense(K, f, D=fixed))
    tip = np.flatnonzero(np.abs(mesh.p[0] - L) < 1e-12)
    return float(np.mean(w[basis.nodal_dofs[0, tip]]))


def study(levels=LEVELS, patterns=PATTERNS, morley_levels=((32, 4), (64, 8), (128, 16))):
    eb = euler_bernoulli(Q_SMALL)
    ela = -elastica(LOAD_PARAMETER) * L
    out = {"eb": eb, "elastica": ela, "drape": [], "morley": []}
    for density in ("kirchhoff", "hinge-ij"):
        for nx, ny in morley_levels:
            out["morley"].append({"density": density, "cells": (nx, ny), "ratio": morley_strip(nx, ny, density) / eb})
    for pattern in patterns:
        for nx, ny in levels:
            small, spread, _ = drape_tip(nx, ny, pattern, Q_SMALL, 1)
            large, _, r = drape_tip(nx, ny, pattern, Q_LARGE, 6)
            ei_eff = Q_SMALL * L**4 / (8 * small)  # per unit width
            ela_eff = -elastica(Q_LARGE * L**3 / ei_eff) * L
            out["drape"].append({
                "pattern": pattern, "cells": (nx, ny), "small": small, "ratio_eb": small / eb, "spread": spread,
                "large": large, "err_elastica": large / ela - 1, "elastica_eff": ela_eff,
                "err_elastica_eff": large / ela_eff - 1,
                "newton": r.summary["newton"]["iterations_total"],
            })
    return out


def table(res):
    rows = [
        (f"{d['pattern']}", f"{d['cells'][0]}x{d['cells'][1]}", d["ratio_eb"], d["spread"], d["large"],
         d["err_elastica"], d["elastica_eff"], d["err_elastica_eff"], d["newton"])
        for d in res["drape"]
    ]
    t1 = drapeval.markdown_table(
        ["pattern", "cells", "small: w_tip / (q L^4 / 8D)", "tip spread (twist)", "large: w_tip (m)",
         "vs elastica(EI = D b)", "elastica(EI_eff) (m)", "vs elastica(EI_eff)", "Newton (large)"],
        rows, fmt={2: "{:.4f}", 3: "{:.1e}", 4: "{:.5f}", 5: "{:+.2%}", 6: "{:.5f}", 7: "{:+.2%}"},
    )
    t2 = drapeval.markdown_table(
        ["Morley density", "cells", "w_tip / (q L^4 / 8D)"],
        [(m["density"], f"{m['cells'][0]}x{m['cells'][1]}", m["ratio"]) for m in res["morley"]],
        fmt={2: "{:.5f}"},
    )
    head = (f"Euler-Bernoulli tip at q = {Q_SMALL:g} N/m^2: {res['eb']:.6e} m. Elastica tip at "
            f"q L^3 / D = {LOAD_PARAMETER:g}: {res['elastica']:.6f} m (linear theory: {euler_bernoulli(Q_LARGE):.4f} m).")
    return head + "\n\n" + t1 + "\n\n" + t2


def plot(res, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for pattern in sorted({d["pattern"] for d in res["drape"]}):
        ds = [d for d in res["drape"] if d["pattern"] == pattern]
        n = [d["cells"][0] for d in ds]
        axes[0].semilogx(n, [d["ratio_eb"] for d in ds], "-o", label=f"drape hinge {pattern}")
        axes[1].loglog(n, [abs(d["err_elastica_eff"]) for d in ds], "-o", label=f"{pattern}: vs elastica(EI_eff)")
        axes[1].loglog(n, [abs(d["err_elastica"]) for d in ds], "--s", label=f"{pattern}: vs elastica(D b)")
    for density, style in [("kirchhoff", "k-"), ("hinge-ij", "k--")]:
        ms = [m for m in res["morley"] if m["density"] == density]
        axes[0].semilogx([m["cells"][0] for m in ms], [m["ratio"] for m in ms], style, label=f"Morley {density}")
    axes[0].axhline(1.0, color="0.5", lw=0.8)
    axes[0].set_xlabel("cells along the strip")
    axes[0].set_ylabel("w_tip / Euler-Bernoulli")
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("cells along the strip")
    axes[1].set_ylabel("|relative tip error|, large deflection")
    axes[1].legend(fontsize=7)
    for ax in axes:
        ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def findings(res):
    ij = [d for d in res["drape"] if d["pattern"] == "ij"]
    cr = [d for d in res["drape"] if d["pattern"] == "crossed"]
    target = [m["ratio"] for m in res["morley"] if m["density"] == "hinge-ij"][-1]
    return "\n".join([
        f"- `ij`: the small-load tip is {ij[-1]['ratio_eb']:.3f} x Euler-Bernoulli at {ij[-1]['cells'][0]} cells, "
        f"approaching the Morley solution of the `ij` hinge density ({target:.3f}) at first order; the tip edge "
        f"twists ({ij[-1]['spread']:.1%} spread across the width). This is the discrete energy's anisotropy, "
        "not a solver error.",
        f"- `crossed`: within {max(abs(d['ratio_eb'] - 1) for d in cr):.1%} of Euler-Bernoulli over the levels, "
        "no twist, but drifting below 1 (not converging to the beam either).",
        f"- Large deflection: against the elastica with the strip's effective EI the tip error is at most "
        f"{max(abs(d['err_elastica_eff']) for d in res['drape']):.2%} (`crossed`: "
        + ", ".join(f"{abs(d['err_elastica_eff']):.2%}" for d in cr)
        + " under refinement): the geometrically exact hinge and membrane reproduce the elastica's nonlinearity.",
    ])


def section(figdir=None):
    res = study()
    md = ["## 3. Cantilever strip: Euler-Bernoulli and the elastica", "", __doc__.split("\n", 2)[2].strip(), "",
          table(res), "", "**Findings.**", "", findings(res), "", "Check: `validation/tests/test_case3_cantilever.py`."]
    if figdir is not None:
        plot(res, figdir / "case3_cantilever.png")
        md += ["", "![case 3](validation/case3_cantilever.png)"]
    return "\n".join(md)
