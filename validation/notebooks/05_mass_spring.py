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
# # Case 5: FEM against the mass-spring baseline under mesh refinement
#
# Fixed material constants (FEM) against fixed spring constants (springs), in a stretch-dominated hanging
# cloth and a bending-dominated cantilever strip. The computation is `validation/cases/case5.py`; the
# assertions are in `validation/tests/test_case5_mass_spring.py`.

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
from cases import case5  # noqa: E402

# %%
res = case5.study()
display(Markdown("**Stretch**\n\n" + case5.stretch_table(res)))
display(Markdown("**Bending**\n\n" + case5.bend_table(res)))
print(f"Euler-Bernoulli tip drop of the FEM plate strip: {case5.euler_bernoulli_tip():.4f} m")

# %%
drapeval.FIGURES.mkdir(parents=True, exist_ok=True)
fig = case5.plot(res, drapeval.FIGURES / "case5_mass_spring.png")

# %% [markdown]
# The FEM converges to the continuum answer for its material constants. The lumped spring lattice settles
# in stretch to a pattern-dependent value; with constant vertex masses it does not settle at all; and in
# bending the bend springs fade away under refinement, leaving a strip with no bending stiffness.
