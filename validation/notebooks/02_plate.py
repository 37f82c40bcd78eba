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
# # Case 2: Kirchhoff plate, simply supported and clamped
#
# Centre deflection of a uniformly loaded square plate: drape's `hinge` and `quadratic-bending` on the
# `ij`, `alternating` and `crossed` grids, against the Navier series, the classical clamped coefficient and
# scikit-fem's Morley element (plus Morley with the `ij` hinge's continuum density from docs/bending.md,
# the plate the `ij` models actually converge to). Computation in `validation/cases/case2.py`.

# %%
import sys
from pathlib import Path

ROOT = Path.cwd()
while not (ROOT / "validation" / "drapeval.py").exists():
    ROOT = ROOT.parent
sys.path.insert(0, str(ROOT / "validation"))

import drapeval  # noqa: E402
from cases import case2  # noqa: E402

drapeval.FIGURES.mkdir(exist_ok=True)
print("Navier centre coefficient:", case2.navier_centre())

# %%
# In this process through the Python package `drape` (no `drape` process per solve, no VTU to parse);
# validation/tests/test_case2_plate.py runs the same study through the `drape` binary, and
# validation/tests/test_inprocess.py checks that the two give the same bits.
with drapeval.in_process():
    rows = case2.study()
print(case2.table(rows))

# %%
case2.plot(rows, drapeval.FIGURES / "case2_plate.png")
