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
# # Case 1: in-plane membrane against scikit-fem P1
#
# drape's StVK membrane on a rectangle pinned along `x = 0`, loaded in its plane by gravity, against
# scikit-fem P1 elasticity on the identical mesh: linearised (central difference in the load scale)
# against linear elasticity, and at finite load against a StVK Newton solve. The computation lives in
# `validation/cases/case1.py` (also used by the pytest check and by `make_validation_doc.py`).

# %%
import sys
from pathlib import Path

ROOT = Path.cwd()
while not (ROOT / "validation" / "drapeval.py").exists():
    ROOT = ROOT.parent
sys.path.insert(0, str(ROOT / "validation"))

import drapeval  # noqa: E402
from cases import case1  # noqa: E402

drapeval.FIGURES.mkdir(exist_ok=True)

# %%
# In this process through the Python package `drape` (no `drape` process per solve, no VTU to parse);
# validation/tests/test_case1_membrane.py runs the same study through the `drape` binary, and
# validation/tests/test_inprocess.py checks that the two give the same bits.
with drapeval.in_process():
    results = case1.study()
print(case1.table(results))

# %%
worst_linear = max(r["err_linear"] for r in results)
worst_finite = max(r["err_finite"] for r in results)
print(f"worst linear error {worst_linear:.2e} (bar 1e-8), worst finite error {worst_finite:.2e} (bar 1e-6)")
assert worst_linear < 1e-8 and worst_finite < 1e-6

# %%
case1.plot(results[1], drapeval.FIGURES / "case1_membrane.png")
