# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Case 9: the shell obstacle course for the midedge-director shell
#
# drape's `midedge-bending` (Chen, Wang, Vouga et al. 2018) with the constant-strain `stvk` membrane on two
# curved shells of MacNeal & Harder (1985) and Belytschko et al. (1985): the pinched cylinder with rigid
# diaphragms (published 1.8248e-5) and the pinched hemisphere with an 18 degree hole (published 0.0924).
# Computation in `validation/cases/case9_shells.py`; this notebook runs the levels up to n = 32 (the
# octant's or quarter's n x n grid); `docs/shells.md`, written by
# `validation/.venv/bin/python validation/cases/case9_shells.py`, has the finest levels (cylinder n = 96,
# 147,456 faces; hemisphere n = 64).
#
# **drape solves the whole structures**, not the octant and quarter of the literature: with
# `midedge-bending` a symmetry plane cannot be represented (a `[[pin]] components` holds the displacement
# normal to the plane, but the rotation about a boundary edge, its director, stays free, so the symmetry
# edge is a hinge; `[[clamp]]` holds the rotation but pins all three coordinates). The meshes are the
# octant's (quarter's) alternating grid mirrored onto the whole, so the discrete problem keeps the mirror
# symmetries exactly, and the pins on the mirror planes only hold what symmetry makes zero.

# %%
import sys
from pathlib import Path

ROOT = Path.cwd()
while not (ROOT / "validation" / "drapeval.py").exists():
    ROOT = ROOT.parent
sys.path.insert(0, str(ROOT / "validation"))

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import drapeval  # noqa: E402
from cases import case9_shells as c9  # noqa: E402

drapeval.FIGURES.mkdir(exist_ok=True)
fig = plt.figure(figsize=(9, 4))
for k, (mesh, title) in enumerate([(c9.cylinder_mesh, "pinched cylinder, n = 4 (whole tube)"),
                                   (c9.hemisphere_mesh, "pinched hemisphere, n = 4 (whole)")]):
    p, t = mesh(4)
    ax = fig.add_subplot(1, 2, k + 1, projection="3d")
    ax.plot_trisurf(p[:, 0], p[:, 1], p[:, 2], triangles=t, color="0.85", edgecolor="0.3", linewidth=0.3)
    ax.set_title(title, fontsize=9)
    ax.set_box_aspect(np.ptp(p, axis=0))
fig.savefig(drapeval.FIGURES / "case9_meshes.png", dpi=80)

# %% [markdown]
# ## Pinched cylinder: linearised and nonlinear, against 1.8248e-5
#
# Linearised as case 1 does it (`(u(+s) - u(-s)) / 2s`, here s = 1000 x the unit load because drape's force
# balance has a round-off floor that grows as 1/load); the nonlinear column is the static solve at the unit
# load, which moves the shell by 6e-6 t: linear to below the floor.

# %%
cyl = c9.convergence("cylinder", c9.NOTEBOOK_LEVELS["cylinder"])
print(c9.convergence_table(cyl, c9.CYLINDER.reference))
series = c9.cylinder_series(c9.CYLINDER.thickness)
print(f"\nSanders-Koiter series of the same problem: {series:.5e} ({series / c9.CYLINDER.reference:.4f} x published)")

# %% [markdown]
# ## Pinched hemisphere: linearised and nonlinear, against 0.0924
#
# Linearised at s = 0.1 x the loads of 2; the nonlinear column is the static solve at the loads of 2 (the
# shell moves by 2.3 t).

# %%
hem = c9.convergence("hemisphere", c9.NOTEBOOK_LEVELS["hemisphere"])
print(c9.convergence_table(hem, c9.HEMISPHERE.reference))
print("\nsuccessive-difference order:", ", ".join(f"{o:.2f}" for o in c9.orders(hem)))
limit, p = c9.richardson(hem)
print(f"Richardson limit of n = 8, 16, 32: {limit:.5f} (order {p:.2f}); thin Kirchhoff-Love elements: ~0.0936")

# %%
fig, ax = plt.subplots(figsize=(5, 3.5))
for rows, ref, label in [(cyl, c9.CYLINDER.reference, "cylinder"), (hem, c9.HEMISPHERE.reference, "hemisphere")]:
    n = [r["n"] for r in rows]
    ax.loglog(n, [abs(r["u_linear"] / ref - 1) for r in rows], "o-", label=f"{label}: |u / published - 1|")
ax.set_xlabel("n (octant / quarter grid)")
ax.set_ylabel("relative error")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(drapeval.FIGURES / "case9_convergence.png", dpi=80)

# %% [markdown]
# ## Symmetry planes as component pins
#
# The literature's octant (quarter) with its symmetry planes held by `[[pin]] components`
# (`validation/scenes/shells/pinched_cylinder_octant.toml`, `pinched_hemisphere_quarter.toml`), beside the
# whole structure on the same grid: the hinged symmetry edges make the octant cylinder 2-3 times too
# flexible, and the error grows with refinement.

# %%
print(c9.octant_table(c9.octant_study((4, 8, 16))))

# %% [markdown]
# ## Thickness sweep: does the constant-strain membrane lock?
#
# Two decades of t/R, the load scaled by (t/t0)^3 so that a bending-dominated answer stays the same number
# (`u (t/t0)^3`; each linearisation at a load giving the same u/t). The hemisphere is nearly
# bending-dominated: a locking membrane would make the ratio fall with t at a fixed n. The cylinder is not
# (its `u t^3` changes with t), so it is compared with the Sanders-Koiter series at each thickness.

# %%
print(c9.sweep_table(c9.thickness_sweep("hemisphere", (8, 16))))

# %%
print(c9.sweep_table(c9.thickness_sweep("cylinder", (8, 16))))

# %% [markdown]
# ## What this shows
#
# * **Convergence from above, not below.** Both shells converge from above (the published value is
#   approached by displacements that are too large), like the Morley plate under a point load: the
#   midedge bending is non-conforming and too flexible on coarse meshes. The cylinder is slow: the local
#   bending length under the load, sqrt(R t) = 30, is two cells of the n = 32 octant grid; docs/shells.md
#   has it to n = 96. The hemisphere settles about 1% above Belytschko's 0.0924, where thin
#   Kirchhoff-Love elements extrapolate (0.0936).
# * **Membrane locking** is not what limits these meshes: on the hemisphere the normalised answer at
#   t/R = 4e-4 equals the one at 4e-3 to 0.1% at n = 8. On the thinnest cylinder (t/R = 1e-3) the coarse
#   levels are far too stiff, which is what locking looks like, but it is also what an unresolved bending
#   length (sqrt(R t) = 9.5, under one cell at n = 16) looks like; docs/shells.md follows it to n = 64.
#   Were a constant-strain membrane to lock, the fixes are the known ones: a membrane strain assumed
#   (or integrated) over the edge midpoints rather than taken constant per flat facet (assumed-strain or
#   reduced-integration membranes), a higher-order (quadratic) membrane, or an energy that measures strain
#   against the smooth surface rather than the facets (Quaglino 2012, "Membrane locking in discrete shell
#   theories").
# * **Geometric nonlinearity** at the published loads: none measurable on the cylinder (u = 6e-6 t), and
#   under 1% on the hemisphere (the outward point moves 0.6-0.7% less than linear, the inward one 0.5% more).
# * **What drape could not do**: represent a symmetry plane of a midedge shell (above), and reach a
#   relative force balance below about 1e-6 .. 2e-5 at the cylinder's unit load (round-off in the stiff
#   membrane forces: E t = 9e6 N/m against loads of 1 N), so the linearisation runs at 1000 x the load and
#   the nonlinear solve at the unit load at `tolerance = 1e-4`.
