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
# # Case 3: cantilever strip under its own weight
#
# Small load against Euler-Bernoulli (and Morley strips), large deflection against the elastica solved
# with `scipy.integrate.solve_bvp`. Computation and discussion of which EI applies in
# `validation/cases/case3.py`.

# %%
import sys
from pathlib import Path

ROOT = Path.cwd()
while not (ROOT / "validation" / "drapeval.py").exists():
    ROOT = ROOT.parent
sys.path.insert(0, str(ROOT / "validation"))

import drapeval  # noqa: E402
from cases import case3  # noqa: E402

drapeval.FIGURES.mkdir(exist_ok=True)

# %%
res = case3.study()
print(case3.table(res))

# %%
case3.plot(res, drapeval.FIGURES / "case3_cantilever.png")
