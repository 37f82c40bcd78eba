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
# # Case 6: cost against the reference
#
# drape and scikit-fem on the same linear membrane (case 1's setup) and the simply supported plate
# (drape's hinge on crossed grids against Morley), timed end to end. Small sizes only here, so the
# notebook stays fast; the full table is printed by `validation/bench/cost.py`. The computation is
# `validation/cases/case6.py`, the answer check `validation/tests/test_case6_cost.py`.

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
from cases import case6  # noqa: E402

# %%
rows = case6.study(case6.MEMBRANE_SIZES[:1], case6.PLATE_SIZES[:2])
display(Markdown(case6.table(rows)))
display(Markdown(case6.plate_table(rows)))

# %%
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

fig, ax = plt.subplots(figsize=(6, 3.5))
labels = [f"{r['problem']} {r['size']}" for r in rows]
x = range(len(rows))
ax.bar([i - 0.2 for i in x], [r["skfem"]["total"] for r in rows], 0.4, label="scikit-fem (mesh + assembly + solve)")
ax.bar([i + 0.2 for i in x], [r["drape"]["wall"] for r in rows], 0.4, label="drape run (wall)")
ax.set_xticks(list(x), labels)
ax.set_ylabel("seconds")
ax.legend(fontsize=8)
fig.tight_layout()
drapeval.FIGURES.mkdir(parents=True, exist_ok=True)
fig.savefig(drapeval.FIGURES / "case6_cost.png")
