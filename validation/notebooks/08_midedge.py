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
# # Case 8: the midedge-director bending model
#
# drape's `midedge-bending` against the hinge on case 2's plates (simply supported, clamped, and two
# opposite edges supported with nu = 0) on the `ij`, `alternating`, `crossed` and jittered `ij` meshes;
# the Morley identity (drape's vertex deflections against scikit-fem's `ElementTriMorley` on drape's own
# mesh with drape's lumped load); case 3's cantilever against Euler-Bernoulli and the elastica.
# Computation in `validation/cases/case8_midedge.py`; the same study as docs/validation.md (about 1.5
# minutes in all).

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
from cases import case8_midedge as c8  # noqa: E402

LEVELS = c8.LEVELS  # n = 8, 16, 32, 64
STRIP_CELLS = c8.STRIP_CELLS  # 80 x 8

drapeval.FIGURES.mkdir(exist_ok=True)
p, t = c8.jittered_mesh(16)
fig, ax = plt.subplots(figsize=(4, 4))
ax.triplot(p[:, 0], p[:, 1], t, lw=0.5)
ax.set_aspect("equal")
ax.set_title(f"jittered ij grid, n = 16 ({c8.JITTER:.0%}, seed {c8.SEED})")
fig.savefig(drapeval.FIGURES / "case8_jittered_mesh.png", dpi=80)

# %% [markdown]
# ## Plates: centre deflection / exact, midedge against hinge
#
# One cell per support (each a few dozen drape runs). The "Morley, drape's mesh and load" rows are
# scikit-fem's Morley element on the mesh drape used, under drape's lumped load: what the midedge model
# must reproduce.

# %%
rows = c8.plate_study(LEVELS, supports=("simply_supported",))
print(c8.plate_table(rows))

# %%
rows += c8.plate_study(LEVELS, supports=("clamped",))
print(c8.plate_table([r for r in rows if r["support"] == "clamped"]))

# %%
rows += c8.plate_study(LEVELS, supports=("two_edges",))
print(c8.plate_table([r for r in rows if r["support"] == "two_edges"]))

# %%
from IPython.display import Image  # noqa: E402

c8.plot(rows, drapeval.FIGURES / "case8_midedge.png")
Image(drapeval.FIGURES / "case8_midedge.png")

# %% [markdown]
# ## The Morley identity
#
# Load q / 100 (linear to ~1e-10). `max |w_drape - w_Morley| / max |w|` over every vertex must be below
# 1e-6.

# %%
ident = c8.identity_study()
print(c8.identity_table(ident))

# %%
d = c8.identity(16, "jittered", "clamped")
fig, ax = plt.subplots(figsize=(5, 4))
ax.scatter(d["w_morley"], (d["w_drape"] - d["w_morley"]) / np.max(d["w_morley"]), s=6)
ax.set_xlabel("Morley vertex value (per unit q)")
ax.set_ylabel("(drape - Morley) / max |w|")
ax.set_title("jittered, n = 16, clamped")
ax.grid(True, lw=0.3)
fig.tight_layout()

# %% [markdown]
# ## Cantilever strip
#
# One cell per pattern: the linear tip against Euler-Bernoulli, K = 1 and K = 10 against the elastica.

# %%
strip = c8.strip_study(patterns=("ij",), cells=STRIP_CELLS, bendings=(c8.MIDEDGE, "hinge"))
print(c8.strip_table(strip))

# %%
strip += c8.strip_study(patterns=("crossed",), cells=STRIP_CELLS, bendings=(c8.MIDEDGE, "hinge"))
print(c8.strip_table(strip))

# %%
res = {"plates": rows, "identity": ident, "strip": strip}
print(c8.findings(res))
