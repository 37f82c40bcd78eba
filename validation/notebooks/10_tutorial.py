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
# # Tutorial: drape from Python
#
# A first session with the `drape` Python package (docs/python.md is the reference). We build a cloth from
# numpy arrays, hang it by two corners, plot the energy of each term over time, and compare two bending
# models on the same cloth: the discrete-shells hinge (what cloth codes use) and the midedge-director shell
# (the one that converges to Kirchhoff-Love plates, docs/bending.md). Everything runs in this process: no
# scene files on disk except the mesh, no `drape` binary, no VTU parsing.

# %%
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import drape  # noqa: E402

ROOT = Path.cwd()
while not (ROOT / "validation").is_dir():
    ROOT = ROOT.parent
FIGURES = ROOT / "validation" / "figures"
FIGURES.mkdir(exist_ok=True)

# %% [markdown]
# ## 1. A cloth from numpy
#
# A 1 m x 1 m square in the xz plane (gravity is -y), `n x n` cells, each cut along its diagonal. A
# `TriMesh` checks what it is given: indices in range, no degenerate or repeated triangles, a manifold mesh.

# %%
n = 16
i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1))
vertices = np.column_stack([i.ravel() / n, np.zeros(i.size), j.ravel() / n])


def vid(a, b):
    return b * (n + 1) + a


triangles = np.array(
    [t for b in range(n) for a in range(n)
     for t in ([vid(a, b), vid(a + 1, b), vid(a + 1, b + 1)], [vid(a, b), vid(a + 1, b + 1), vid(a, b + 1)])]
)
mesh = drape.TriMesh(vertices, triangles)
print(mesh)

# %% [markdown]
# Bad input is a `drape.DrapeError` with the message the Rust library gives, never a crash:

# %%
for bad in (np.array([[0, 1, 1]]), np.array([[0, 1, len(vertices)]])):
    try:
        drape.TriMesh(vertices, bad)
    except drape.DrapeError as e:
        print(f"{type(e).__name__}: {e}")

# %% [markdown]
# ## 2. Hang it
#
# A scene says which energies act, the masses, the pins, loads and the solver, with the same keys as a
# scene file (docs/scene-format.md). The mesh comes from our array through an OBJ file in a temporary
# folder. We keep the bending model as a placeholder to swap it later.

# %%
work = Path(tempfile.mkdtemp(prefix="drape_tutorial_"))
mesh.write_obj(work / "cloth.obj")

SCENE = """
[mesh]
obj = "cloth.obj"

[mass]
density = 0.2

[[energy]]
kind = "stvk"
young = 5.0e5
poisson = 0.3
thickness = 1.0e-3

[[energy]]
kind = "{bending}"
young = 5.0e5
poisson = 0.3
thickness = 1.0e-3

[[pin]]
where = "z >= 1 and (x <= 0 or x >= 1)"

[load]
gravity = [0.0, -9.81, 0.0]
drag = 0.002

[solve]
kind = "backward-euler"
dt = 0.016666666666666666
duration = 1.0
"""

scene = drape.Scene.from_str(SCENE.format(bending="hinge"), base_dir=str(work))
model = scene.model()
x0 = scene.rest_positions
print(f"{len(x0)} vertices, energy at rest {model.energy(x0):.3e} J")

# %% [markdown]
# At rest the elastic energy and its gradient vanish; the Hessian is a `scipy.sparse` matrix, symmetric.

# %%
g = model.gradient(x0)
H = model.hessian(x0)
print(f"|gradient| at rest {np.abs(g).max():.2e}, Hessian {H.shape}, {H.nnz} non-zeros, "
      f"asymmetry {abs(H - H.T).max():.1e}")
assert np.abs(g).max() < 1e-9 and abs(H - H.T).max() < 1e-9 * abs(H).max()

# %% [markdown]
# Now the simulation: one second at 60 steps per second, recording the energy of every term after each
# step (`energies=True`). The table is a dict of numpy arrays; `pandas.DataFrame(table)` takes it as is.

# %%
sim = scene.simulate()
table = sim.run(energies=True)
print(f"t = {sim.time:.3f} s, {int(table['newton_iterations'].sum())} Newton iterations, "
      f"lowest point y = {sim.positions[:, 1].min():.3f} m")
print(sorted(k for k in table if k.startswith("energy_")))

# %%
fig, ax = plt.subplots(figsize=(6, 3.5))
for k in sorted(k for k in table if k.startswith("energy_")):
    ax.plot(table["time"], table[k], label=k.removeprefix("energy_"))
ax.plot(table["time"], table["kinetic"], label="kinetic")
ax.set_yscale("log")
ax.set_xlabel("time (s)")
ax.set_ylabel("energy (J)")
ax.legend()
fig.tight_layout()
fig.savefig(FIGURES / "tutorial_energies.png", dpi=120)

# %% [markdown]
# ## 3. Two bending models on the same problem
#
# The hanging cloth is membrane-dominated: both bending models give nearly the same drape. To see them
# differ, take a problem that bending alone carries and whose answer is known: a strip L = 1 m by
# b = 0.125 m, clamped along x = 0, under a small load q (N/m^2) so the response is linear. With nu = 0
# beam theory gives the tip deflection w = q L^4 / (8 D), D = E h^3 / 12. We solve it statically on
# finer and finer grids with the hinge and with the midedge-director shell (its clamp holds the slope of
# the clamped edge; the hinge's clamp is a row of ghost hinges) and compare.

# %%
STRIP = """
[mesh]
grid = {{ size = [1.0, 0.125], cells = [{nx}, {ny}], diagonal = "ij", plane = "xy" }}

[mass]
density = 1.0

[[energy]]
kind = "stvk"
young = 1.0e6
poisson = 0.0
thickness = 0.01

[[energy]]
kind = "{bending}"
young = 1.0e6
poisson = 0.0
thickness = 0.01

[[clamp]]
where = "x <= 0"

[load]
gravity = [0.0, 0.0, -1.0e-4]

[solve]
kind = "static"
tolerance = 1e-9
projection = "none"
"""
D = 1.0e6 * 0.01**3 / 12
w_beam = 1.0e-4 / (8 * D)
rows = []
for bending in ("hinge", "midedge-bending"):
    for nx in (16, 32, 64):
        s = drape.Scene.from_str(STRIP.format(nx=nx, ny=nx // 8, bending=bending), base_dir=".")
        sol = s.solve_static()
        assert sol.converged
        w = -sol.positions[:, 2].min()
        rows.append((bending, nx, w / w_beam))
        print(f"{bending:16s} {nx:3d} x {nx // 8:2d} cells: tip deflection {w:.4e} m = {w / w_beam:.4f} x beam")

# %%
fig, ax = plt.subplots(figsize=(5, 3.5))
for bending in ("hinge", "midedge-bending"):
    r = [row for row in rows if row[0] == bending]
    ax.plot([row[1] for row in r], [row[2] for row in r], marker="o", label=bending)
ax.axhline(1.0, color="k", lw=0.8, ls="--", label="beam theory")
ax.set_xscale("log", base=2)
ax.set_xlabel("cells along the strip")
ax.set_ylabel("tip deflection / beam value")
ax.legend()
fig.tight_layout()
fig.savefig(FIGURES / "tutorial_bending.png", dpi=120)

# %% [markdown]
# The midedge shell tends to the beam value as the grid is refined (within 0.1% at 64 cells); the hinge on
# this grid pattern converges too, but to a different limit (docs/validation.md, case 3: about 1.23x the
# beam value on ij grids), so refining does not fix it. That is why drape ships both: the hinge
# is what cloth codes use, the midedge shell is what a comparison with FEM needs.

# %%
mid = [row[2] for row in rows if row[0] == "midedge-bending"]
assert abs(mid[-1] - 1) < abs(mid[0] - 1) and abs(mid[-1] - 1) < 0.02, mid
