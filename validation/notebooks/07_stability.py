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
# # Case 7: stability study, stiffness against time step for every integrator
#
# `drape stability` sweeps Young's modulus (a 6x6 StVK + hinge membrane, no gravity, no drag) and the
# structural spring stiffness (a 6x6 mass-spring cloth, with the drape-springs baseline; and the same cloth
# with the implicit integrators on the raw, unprojected Hessian) over six decades against dt over four, for every
# integrator, and bisects each explicit integrator's critical time step.
# `validation/cases/case7_stability.py` runs it (cached in `validation/figures/case7/`);
# `validation/tests/test_case7_stability.py` asserts the three claims.

# %%
import sys
from pathlib import Path

for d in (Path.cwd(), *Path.cwd().parents):
    if (d / "drapeval.py").exists() or (d / "validation" / "drapeval.py").exists():
        sys.path.insert(0, str(d if (d / "drapeval.py").exists() else d / "validation"))
        break

from IPython.display import Markdown, display  # noqa: E402

import drapeval  # noqa: E402
from cases import case7_stability as case7  # noqa: E402

# %%
studies = {name: case7.study(name) for name in case7.STUDIES}
for name, s in studies.items():
    display(Markdown(f"### {name}: cells by status\n\n" + case7.summary_table(s)))

# %%
drapeval.FIGURES.mkdir(parents=True, exist_ok=True)
for name, s in studies.items():
    case7.plot_map(s, drapeval.FIGURES / f"case7_map_{name}.png", title=f"{name}: stability map")

# %% [markdown]
# ## Critical time step: measured against 2/omega_max
#
# Symplectic Euler (drape's and the baseline's) should sit on the estimate; both scale as
# stiffness^(-1/2), since omega_max ~ sqrt(E / rho). Forward Euler has no such limit: undamped it grows
# by 1 + h^2 omega^2 per step at every dt, and what the bisection finds is the step at which that growth
# reaches the energy bound within the cell's steps (the horizon h_N).

# %%
bisected = {name: s for name, s in studies.items() if s["parameters"]["bisect"]}
for name, s in bisected.items():
    display(Markdown(f"### {name}\n\n" + case7.critical_table(s)))
fig = case7.plot_critical(bisected, drapeval.FIGURES / "case7_critical.png")
for name, s in bisected.items():
    print(name, {k: round(case7.slope(s, k), 4) for k in ("symplectic-euler", "baseline") if k in s["parameters"]["integrators"]})
