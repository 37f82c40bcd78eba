"""Case 5: the FEM membrane/plate against the mass-spring baseline under mesh refinement.

The classic argument for energy-based cloth: an FEM energy takes material constants (E, nu, h, areal
density), so its answer converges to the continuum's as the mesh is refined; a spring lattice takes spring
constants, whose meaning changes with the mesh. Two problems, both run through drape's energy pipeline
(springs as `kind = "springs"`, the same springs and masses as drape-springs' baseline):

* **stretch** (`scenes/mass_spring_hanging.toml`): a 1 m square cloth hanging in its plane from its top
  edge, static. The sag is the largest downward displacement (m). Models: StVK membrane (E h = 20 N/m,
  nu = 0.3, 0.2 kg/m^2 lumped); structural + shear springs (k = 20 N/m, bend 2 N/m) with the same lumped
  masses; the same springs with the classic constant vertex mass (1 g per vertex).
* **bending** (`scenes/mass_spring_cantilever.toml`): a 1 m x 0.25 m strip held over x <= 0.125 m,
  drooping under its own weight; equilibrium by backward Euler at dt = 0.2 s for 10 s (measured: the
  largest velocity left is below 1e-4 m/s and the tip moves less than 1e-7 m between 50 and 100 steps).
  The tip drop is the largest downward displacement. Models: StVK + hinge plate (E = 5 MPa, h = 2 cm,
  D = E h^3 / (12 (1 - nu^2))); springs with bend springs (k_bend = 200 N/m); the same lattice without
  bend springs (the bending-free limit).

What the measurements show (and the pytest check asserts): the FEM's successive differences shrink by
2x or more in stretch and ~2x (first order) in bending at every refinement. With lumped masses the spring lattice's stretch sag also settles (its
in-plane stiffness is ~k whatever the spacing), but to a value fixed by the lattice pattern rather than a
material; with constant vertex masses it grows ~3.6x per refinement, because the total mass does. In
bending, the bend springs' contribution vanishes under refinement (a wing-to-wing spring across a flat
hinge is stretched only at second order in the fold angle): at fixed k_bend the spring strip tends to the
bending-free lattice, while the FEM strip keeps its bending stiffness D.
"""

from __future__ import annotations

import functools

import numpy as np

import drapeval

STRETCH_LEVELS = (4, 8, 16, 32)
BEND_LEVELS = (8, 16, 32, 64)
G = 9.81
DENSITY = 0.2

FEM_MEMBRANE = """[[energy]]
kind = "stvk"
young = 2.0e4
poisson = 0.3
thickness = 1.0e-3
"""
SPRINGS_STRETCH = """[[energy]]
kind = "springs"
structural = { stiffness = 20.0 }
shear = { stiffness = 20.0 }
bend = { stiffness = 2.0 }
"""
E_PLATE, NU_PLATE, H_PLATE = 5.0e6, 0.3, 2.0e-2
FEM_PLATE = f"""[[energy]]
kind = "stvk"
young = {E_PLATE!r}
poisson = {NU_PLATE!r}
thickness = {H_PLATE!r}

[[energy]]
kind = "hinge"
young = {E_PLATE!r}
poisson = {NU_PLATE!r}
thickness = {H_PLATE!r}
"""
SPRINGS_BEND = """[[energy]]
kind = "springs"
structural = { stiffness = 200.0 }
shear = { stiffness = 200.0 }
bend = { stiffness = 200.0 }
"""
SPRINGS_NO_BEND = """[[energy]]
kind = "springs"
structural = { stiffness = 200.0 }
shear = { stiffness = 200.0 }
"""

STRETCH_MODELS = {
    "FEM StVK (lumped)": (FEM_MEMBRANE, f"density = {DENSITY}"),
    "springs (lumped)": (SPRINGS_STRETCH, f"density = {DENSITY}"),
    "springs (1 g per vertex)": (SPRINGS_STRETCH, "per_vertex = 0.001"),
}
BEND_MODELS = {
    "FEM StVK + hinge": FEM_PLATE,
    "springs, k_bend = 200 N/m": SPRINGS_BEND,
    "springs, no bend springs": SPRINGS_NO_BEND,
}


def sag(result) -> float:
    """The largest downward (-z) displacement of a run (m)."""
    return float(-result.displacement[:, 2].min())


def euler_bernoulli_tip() -> float:
    """Small-deflection cantilever tip drop q L^4 / (8 D) for the strip (plate strip, D per unit width;
    q = rho g, L = 0.875 m free length) (m)."""
    d = E_PLATE * H_PLATE**3 / (12.0 * (1.0 - NU_PLATE**2))
    return DENSITY * G * 0.875**4 / (8.0 * d)


@functools.cache
def study() -> dict:
    stretch = {
        name: np.array(
            [
                sag(drapeval.run_scene(drapeval.scene_text("mass_spring_hanging.toml", n=n, mass=m, energy=e)))
                for n in STRETCH_LEVELS
            ]
        )
        for name, (e, m) in STRETCH_MODELS.items()
    }
    bend = {
        name: np.array(
            [
                sag(
                    drapeval.run_scene(
                        drapeval.scene_text(
                            "mass_spring_cantilever.toml", n=n, m=n // 4, energy=e, dt=0.2, steps=50
                        )
                    )
                )
                for n in BEND_LEVELS
            ]
        )
        for name, e in BEND_MODELS.items()
    }
    return {"stretch": stretch, "bend": bend}


def difference_ratios(values) -> np.ndarray:
    """|v_k - v_{k-1}| / |v_{k+1} - v_k|: how much the change shrinks per refinement (2 for order 1)."""
    d = np.abs(np.diff(values))
    return d[:-1] / d[1:]


def _table(levels, data, label) -> str:
    names = list(data)
    rows = [[n, *(data[k][i] for k in names)] for i, n in enumerate(levels)]
    rows.append(["change ratios", *(", ".join(f"{r:.2f}" for r in difference_ratios(data[k])) for k in names)])
    return drapeval.markdown_table(["cells", *(f"{k}: {label}" for k in names)], rows, fmt={i: "{:.5f}" for i in range(1, 9)})


def stretch_table(res) -> str:
    return _table(STRETCH_LEVELS, res["stretch"], "sag (m)")


def bend_table(res) -> str:
    return _table(BEND_LEVELS, res["bend"], "tip drop (m)")


def plot(res, path=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for name, v in res["stretch"].items():
        a.semilogx(STRETCH_LEVELS, v / v[-1], "o-", label=name, base=2)
    a.set_xlabel("cells per side")
    a.set_ylabel("sag / sag at the finest mesh")
    a.set_title("hanging cloth (stretch)")
    a.legend(fontsize=8)
    for name, v in res["bend"].items():
        b.semilogx(BEND_LEVELS, v, "o-", label=name, base=2)
    b.axhline(euler_bernoulli_tip(), color="k", ls=":", lw=0.8, label="Euler-Bernoulli q L^4 / 8D")
    b.set_xlabel("cells along the strip")
    b.set_ylabel("tip drop (m)")
    b.set_yscale("log")
    b.set_title("cantilever strip (bending)")
    b.legend(fontsize=8)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
    return fig


def section(figdir=None) -> str:
    """Markdown for docs/validation.md; with `figdir`, the plot is saved there as case5_mass_spring.png and linked."""
    res = study()
    figure = ""
    if figdir is not None:
        import matplotlib.pyplot as plt

        plt.close(plot(res, figdir / "case5_mass_spring.png"))
        figure = "![case5](validation/case5_mass_spring.png)"
    fem_b = res["bend"]["FEM StVK + hinge"]
    spr = res["bend"]["springs, k_bend = 200 N/m"]
    free = res["bend"]["springs, no bend springs"]
    gap = free - spr
    return f"""## Case 5: FEM membrane and plate against the mass-spring baseline under mesh refinement

Scenes `validation/scenes/mass_spring_hanging.toml` (a 1 m square cloth hanging in its plane from its top
edge, static) and `validation/scenes/mass_spring_cantilever.toml` (a 1 m x 0.25 m strip held over
x <= 0.125 m, settled by backward Euler at dt = 0.2 s for 50 steps), `ij` grids, all through the energy
pipeline. The FEM takes material constants, the springs take spring constants, both fixed while the mesh is
refined. "change ratios": |v_k - v_(k-1)| / |v_(k+1) - v_k|, 2 for first-order convergence.

**Stretch** (sag = largest downward displacement):

{stretch_table(res)}

**Bending** (tip drop; Euler-Bernoulli for the FEM's plate strip, q L^4 / 8D = {euler_bernoulli_tip():.4f} m):

{bend_table(res)}

What this shows. The FEM answers converge: successive changes shrink by about 2x or more per refinement (the
hinge on `ij` grids converges at first order, to a limit above Euler-Bernoulli: the `ij` pattern's
anisotropic limit, case 2/3 discuss the patterns). The spring lattice with lumped masses also settles in
stretch ({res['stretch']['springs (lumped)'][0]:.5f} to {res['stretch']['springs (lumped)'][-1]:.5f} m), as
docs/springs.md measured: its in-plane stiffness is ~k whatever the spacing, but the limit depends on the
lattice pattern, not a material. With the classic constant vertex mass the sag grows with the vertex count
({res['stretch']['springs (1 g per vertex)'][-1] / res['stretch']['springs (1 g per vertex)'][0]:.0f}x from
{STRETCH_LEVELS[0]} to {STRETCH_LEVELS[-1]} cells). In bending, the bend springs' contribution (the drop
below the bending-free lattice: {', '.join(f'{g:.4f}' for g in gap)} m) vanishes under refinement: at fixed
k_bend the spring strip tends to a strip with no bending stiffness at all ({free[-1]:.3f} m), while the FEM
strip keeps D ({fem_b[-1]:.4f} m at {BEND_LEVELS[-1]} cells). A spring constant tuned to match the FEM at
one resolution is wrong at the next.

{figure}

Reproduce: notebook `validation/notebooks/05_mass_spring.py`; check `validation/tests/test_case5_mass_spring.py`.
"""
