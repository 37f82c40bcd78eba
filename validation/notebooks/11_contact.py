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
# # Case 11: contact with obstacles, against ipctk and against mechanics
#
# Obstacles (a plane, a sphere, a triangle mesh) enter drape as IPC's barrier energy (Li et al. 2020; the
# codimensional form of Li, Kaufman, Jiang 2021), minimised in the same Newton as the cloth, with a line
# search that CCD keeps short of every obstacle, and lagged friction. Computation in
# `validation/cases/case11_contact.py`; the physics and the conventions in `docs/contact.md`. This notebook
# runs small versions of each check (a few seconds each); the tests in
# `validation/tests/test_case11_contact.py` assert them.

# %%
import math
import sys
from pathlib import Path

ROOT = Path.cwd()
while not (ROOT / "validation" / "drapeval.py").exists():
    ROOT = ROOT.parent
sys.path.insert(0, str(ROOT / "validation"))

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import drapeval  # noqa: E402
from cases import case11_contact as c11  # noqa: E402

drapeval.FIGURES.mkdir(exist_ok=True)
plt.rcParams.update({"font.size": 9, "axes.grid": True, "grid.alpha": 0.3, "savefig.dpi": 150})

# %% [markdown]
# ## The barrier equals ipctk's
#
# Random small cloths over a bumpy obstacle grid, turned and tilted (every fifth within a degree of the
# flat obstacle's edges, so nearly parallel edge pairs take the mollifier). drape's contact term through the
# Python package (`model.energy/gradient/hessian(x, term="contact")`) against ipctk 1.6.1's
# `BarrierPotential` at the same fixed kappa, the exact (unprojected) Hessians.

# %%
for thickness in (0.0, 0.02):
    r = c11.barrier_vs_ipctk(40, thickness=thickness)
    w = r["worst"]
    print(f"thickness {thickness}: {r['checked']} configurations, worst relative error: energy {w['energy']:.1e}, "
          f"gradient {w['gradient']:.1e}, Hessian {w['hessian']:.1e}")
    print("   collisions by type:", ", ".join(f"{k} {v}" for k, v in r["kinds"].items()))
f = c11.friction_vs_ipctk(30)
print(f"lagged friction against FrictionPotential ({f['checked']} configurations): "
      + ", ".join(f"{k} {v:.1e}" for k, v in f["worst"].items()))

# %% [markdown]
# ## The step bound against Tight Inclusion's time of impact
#
# Each point is a random motion of the cloth down through the obstacle: drape's step bound (the largest
# fraction of the step that closes at most 90% of every pair's gap) against ipctk's collision-free step
# with Tight Inclusion (a time of impact, no margin) and with additive CCD (the same 90% rule). Without
# thickness drape is below the diagonal; with a thickness Tight Inclusion measures the separation in the
# infinity norm and stops early, which the Euclidean gap at its time shows.

# %%
fig, axes = plt.subplots(1, 2, figsize=(7.5, 3.4), sharey=True)
for ax, thickness in zip(axes, (0.0, 0.02)):
    r = c11.step_bound_vs_ipctk(40, thickness=thickness)
    t = r["bounds"]
    ax.plot(t[:, 1], t[:, 0], "o", ms=4, label="drape vs Tight Inclusion")
    ax.plot(t[:, 2], t[:, 0], "x", ms=4, label="drape vs additive CCD")
    lim = [0, 1.05 * t.max()]
    ax.plot(lim, lim, "k-", lw=0.8)
    ax.plot(lim, [0.9 * v for v in lim], "k:", lw=0.8, label="0.9 x")
    ax.set_xlabel("ipctk's collision-free step")
    ax.set_title(f"thickness {thickness} m", fontsize=9)
    print(f"thickness {thickness}: {r['trajectories']} motions, above Tight Inclusion {r['above_tight_inclusion']} "
          f"(Euclidean gap there: {np.round(r['ti_early_gap'] * 1e3, 2).tolist()} mm), "
          f"ratio to additive {r['ratio_to_additive'][0]:.4f}..{r['ratio_to_additive'][1]:.4f}, "
          f"smallest sampled gap kept {r['smallest_margin']:.4f} of the start")
axes[0].set_ylabel("drape's step bound")
axes[0].legend(fontsize=7)
fig.tight_layout()
fig.savefig(drapeval.FIGURES / "case11_step_bound.png")

# %% [markdown]
# ## Resting contact and friction on an incline
#
# A free cloth dropped 2 cm onto a plane, heavily damped, comes to rest: the contact forces (`final.vtu`'s
# `contact-force`) carry its weight. On an incline tilted by theta with mu = 0.3 it slides at
# g (sin(theta) - mu cos(theta)) when tan(theta) > mu, and creeps below the smoothed friction's bound
# eps_v (1 - sqrt(1 - tan(theta)/mu)) when tan(theta) < mu.

# %%
rest = c11.resting_contact(6, 1.5)
print(f"weight {rest['weight']:.6f} N, lift {rest['lift']:.9f} N (relative error {rest['relative_error']:.1e}), "
      f"smallest distance {rest['min_distance']:.5e} m (thickness {rest['thickness']:.0e} m)")
slide = c11.incline(math.radians(30), 0.3)
creep = c11.incline(math.radians(10), 0.3)
print(f"30 deg: acceleration {slide['acceleration']:.4f} m/s^2, Coulomb {slide['expected_acceleration']:.4f} "
      f"({abs(slide['acceleration'] / slide['expected_acceleration'] - 1) * 100:.2f}%)")
print(f"10 deg: final speed {creep['final_speed']:.4e} m/s, bound {creep['creep_bound']:.4e} m/s")
fig, axes = plt.subplots(1, 2, figsize=(7.5, 3.0))
axes[0].plot(slide["times"], slide["speeds"], "o", ms=3, label="drape")
axes[0].plot(slide["times"], slide["expected_acceleration"] * slide["times"], "k-", lw=0.8, label="g (sin - mu cos) t")
axes[0].set_title("theta = 30 deg, mu = 0.3: sliding", fontsize=9)
axes[1].plot(creep["times"], creep["speeds"] * 1e3, "o", ms=3, label="drape")
axes[1].axhline(creep["creep_bound"] * 1e3, color="k", lw=0.8, label="creep bound")
axes[1].set_title("theta = 10 deg, mu = 0.3: creeping", fontsize=9)
axes[1].set_ylabel("mean speed along the slope (mm/s)")
axes[0].set_ylabel("mean speed along the slope (m/s)")
for ax in axes:
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig(drapeval.FIGURES / "case11_incline.png")

# %% [markdown]
# ## A cloth on a sphere, on a spinning sphere, on a table
#
# The classic scenes, coarse: a 1 m cloth dropped on a 0.25 m sphere; C-IPC's cloth on a sphere spinning at
# pi rad/s with mu = 0.4 and dt = 0.04; a tablecloth on a table read from an OBJ (a mesh obstacle). The
# smallest distance reached is over every accepted Newton iterate (summary.json's `contact.min_distance`).

# %%
drop = c11.sphere_drop(12, 1.0)
spin = c11.rotating_sphere(10, duration=2.0)
table = c11.table(12, 1.0)
late = spin["times"] >= 1.0
rate = np.polyfit(spin["times"][late], spin["cloth_angle"][late], 1)[0]
for name, r in (("sphere", drop), ("spinning sphere", spin), ("table", table)):
    n = r["summary"]["newton"]
    print(f"{name:16s} smallest distance {r['min_distance']:.2e} m, Newton {n['iterations_mean']:.1f} it/step, "
          f"{n['unconverged_steps']} unconverged steps")
print(f"sphere: smallest vertex gap over the frames {drop['frame_min_gap']:.2e} m")
print(f"spinning sphere: the cloth turns at {rate:.3f} rad/s, the sphere at {math.pi:.3f}")
print(f"table: vertices inside the table at any frame {table['inside']}, share hanging below the top "
      f"{table['hanging']:.2f}")
fig = plt.figure(figsize=(9, 3.2))
for k, (r, title) in enumerate([(drop, "dropped on a sphere, t = 1 s"), (table, "on a table, t = 1 s")]):
    ax = fig.add_subplot(1, 3, k + 1, projection="3d")
    p = r["points"]
    ax.plot_trisurf(p[:, 0], p[:, 1], p[:, 2], triangles=r["triangles"], color="0.8", edgecolor="0.3", linewidth=0.2)
    ax.set_title(title, fontsize=9)
    ax.set_box_aspect(np.ptp(p, axis=0))
ax = fig.add_subplot(1, 3, 3)
ax.plot(spin["times"], spin["sphere_angle"], "k-", lw=0.8, label="sphere")
ax.plot(spin["times"], spin["cloth_angle"], "o", ms=3, label="cloth (top)")
ax.set_xlabel("t (s)")
ax.set_ylabel("angle turned (rad)")
ax.set_title("on a sphere spinning at pi rad/s", fontsize=9)
ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig(drapeval.FIGURES / "case11_scenes.png")

# %% [markdown]
# ## What this shows
#
# * **The energy is ipctk's**, to rounding (1e-13 at worst), on every distance type, with and without
#   thickness; lagged friction too (1e-11). A notebook can hold drape's contact term against ipctk on any
#   configuration of its own the same way.
# * **The line search never crosses anything**: the bound keeps exactly a tenth of the smallest gap (the
#   additive-CCD rule), never later than Tight Inclusion's time of impact without thickness, and the
#   smallest distance over every accepted iterate stays positive in every scene.
# * **Mechanics**: weight balance to 1e-7, Coulomb sliding within 1%, creep below the smoothed bound, a cloth
#   that turns with the sphere at 99% of its rate.
# * **What it costs**: IPC's automatic stiffness, in drape's scaling of the potential (kappa_min takes the
#   masses over h^2) and balanced once at first contact, keeps the cloth 1e-5 .. 1e-4 m from an obstacle,
#   where the CCD is cheap and Newton converges in a few iterations a step; docs/contact.md ("Stiffness")
#   has what the unscaled rule cost (gaps of 1e-12 m, steps unconverged at the iteration cap).
