# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Case 4: dynamics, observed orders under time-step refinement
#
# An 8x8 StVK + hinge cloth hangs from two corners and is released with 1 m/s out of plane; each
# integrator runs to T = 0.5 s at dt = T/n, and its final state is compared with a Richardson-extrapolated
# fine-step BDF2 reference (`validation/cases/case4.py` holds the computation, the pytest check
# `validation/tests/test_case4_dynamics.py` asserts the orders).

# %%
import sys
from pathlib import Path

# validation/ (which holds drapeval.py and cases/) from wherever the notebook runs
for d in (Path.cwd(), *Path.cwd().parents):
    if (d / "drapeval.py").exists() or (d / "validation" / "drapeval.py").exists():
        sys.path.insert(0, str(d if (d / "drapeval.py").exists() else d / "validation"))
        break

from IPython.display import Markdown, display  # noqa: E402

import drapeval  # noqa: E402
from cases import case4  # noqa: E402

# %%
res = case4.study()
print(f"critical dt (drape info): {res['critical_dt']:.3e} s; reference correction {res['reference_correction']:.2e} m")
display(Markdown(case4.summary_table(res)))
display(Markdown(case4.table(res)))

# %%
drapeval.FIGURES.mkdir(parents=True, exist_ok=True)
fig = case4.plot(res, drapeval.FIGURES / "case4_dynamics.png")

# %% [markdown]
# The first-order schemes reach slope 1 only once omega dt is small for the stiff in-plane modes that
# backward Euler damps; BDF2 overshoots 2 at coarse steps and settles at 2.
