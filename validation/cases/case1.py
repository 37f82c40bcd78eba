"""Case 1: in-plane membrane (plane stress) against scikit-fem P1 on the identical mesh.

A rectangle 1 m x 0.5 m, pinned along its left edge `x = 0`, loaded in its plane by gravity along -y (a body
force `rho g` per unit area). drape's StVK membrane (`validation/scenes/membrane_linear.toml`) is the
P1 total-Lagrangian StVK element: on each triangle the deformation gradient is constant and the energy is
`A h (mu tr(E^2) + lambda*/2 tr(E)^2)`, `E = (F^T F - I)/2`, with plane-stress
`lambda* = E nu / (1 - nu^2)`, `mu = E / (2 (1 + nu))`. Two comparisons on the same vertices and triangles:

* **linear**: drape's static solves at load scales `+s` and `-s`, central-differenced,
  `u_lin = (u(+s) - u(-s)) / (2 s)` (error O(s^2) relative, the O(s) term cancels), against
  scikit-fem's P1 linear elasticity `K u = f`: the same discretisation, so only round-off and the O(s^2)
  term remain. Both must use the LUMPED load (drape lumps masses, `A rho / 3` per triangle to each vertex),
  which scikit-fem gives as the row sums of its P1 mass matrix.
* **finite**: drape at g = 5 m/s^2 (the linear and StVK answers differ by about 4%; the largest Green
  strain, at the pinned corners, is several percent) against a StVK Newton solve in scikit-fem (residual
  and tangent of the same energy written as skfem forms).

Errors are `max_i |u_i - u_ref,i| / max_i |u_ref,i|` over all vertices and both components. The
linearisation scale is s = 1e-3 of the finite load: the O(s^2) term is then ~1e-9 relative, and the
solver's round-off floor (relative residual ~1e-10 at this tiny load, hence `tolerance = 1e-9` for the two
small runs) is of the same size. The scene adds hinge bending, which is exactly zero for the flat sheet but
makes the out-of-plane Hessian positive definite (without it the static Newton solve needed
regularisation and, at tolerances below 1e-10, wandered out of plane).
"""

from __future__ import annotations

import numpy as np

import drapeval

LX, LY = 1.0, 0.5
YOUNG, POISSON, THICK, DENSITY = 500.0, 0.25, 0.02, 0.02
LAM = THICK * YOUNG * POISSON / (1 - POISSON**2)  # h lambda*, N/m
MU = THICK * YOUNG / (2 * (1 + POISSON))  # h mu, N/m
G_FINITE = 5.0  # m/s^2 along -y: max strain about 1%
S_LINEAR = 1e-3  # load scale for the central difference, relative to G_FINITE


def grid(nx, ny, diagonal="ij"):
    """drape's grid numbering (crates/mesh/src/generators/grid.rs): vertex (i, j) = j (nx+1) + i at
    (LX i/nx, LY j/ny); triangles 2c, 2c+1 of cell c = j nx + i. Returns (points (n, 2), triangles (m, 3))."""
    i, j = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1))
    p = np.column_stack([LX * i.ravel() / nx, LY * j.ravel() / ny])
    tris = []
    for jj in range(ny):
        for ii in range(nx):
            v = lambda a, b: b * (nx + 1) + a  # noqa: E731
            ij = diagonal == "ij" or (diagonal == "alternating" and (ii + jj) % 2 == 0)
            if ij:
                tris += [[v(ii, jj), v(ii + 1, jj), v(ii + 1, jj + 1)], [v(ii, jj), v(ii + 1, jj + 1), v(ii, jj + 1)]]
            else:
                tris += [[v(ii, jj), v(ii + 1, jj), v(ii, jj + 1)], [v(ii + 1, jj), v(ii + 1, jj + 1), v(ii, jj + 1)]]
    return p, np.array(tris, dtype=np.int64)


def max_green_strain(points, triangles, u):
    """Largest |eigenvalue| of the Green strain E = (F^T F - I)/2 over the triangles (P1: F per triangle)."""
    X = points[triangles]  # (m, 3, 2)
    x = X + u[triangles]
    Dm = np.stack([X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]], axis=2)
    Ds = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=2)
    F = Ds @ np.linalg.inv(Dm)
    E = 0.5 * (np.transpose(F, (0, 2, 1)) @ F - np.eye(2))
    return float(np.max(np.abs(np.linalg.eigvalsh(E))))


def drape_run(nx, ny, diagonal, g):
    """drape's static equilibrium under gravity (0, -g, 0)."""
    text = drapeval.scene_text(
        "membrane_linear.toml", nx=nx, ny=ny, diagonal=diagonal, gx=0.0, gy=repr(-g), load_steps=1,
        tolerance=1e-10 if abs(g) >= 1 else 1e-9,
    )
    return drapeval.run_scene(text)


class Skfem:
    """scikit-fem P1 on drape's mesh: linear elasticity and a StVK Newton solve, lumped gravity load."""

    def __init__(self, points, triangles, linear=True):
        from skfem import Basis, BilinearForm, ElementTriP1, ElementVector, MeshTri, asm
        from skfem.models.elasticity import linear_elasticity

        self.mesh = MeshTri(points.T.copy(), triangles.T.copy())
        # same vertices, same triangles (skfem may sort the vertices inside each triangle, not renumber)
        assert np.array_equal(self.mesh.p, points.T)
        assert np.array_equal(np.sort(self.mesh.t, axis=0), np.sort(triangles.T, axis=0))
        self.basis = Basis(self.mesh, ElementVector(ElementTriP1()))
        self.scalar = Basis(self.mesh, ElementTriP1())
        # lambda*, mu already times h; linear=False skips it (case 6 times the StVK solve alone)
        self.K = asm(linear_elasticity(LAM, MU), self.basis) if linear else None

        @BilinearForm
        def mass(u, v, w):
            return u * v

        self.lumped = np.asarray(asm(mass, self.scalar).sum(axis=1)).ravel() * DENSITY  # A rho / 3 per triangle
        self.xdofs, self.ydofs = self.basis.nodal_dofs  # dof of each vertex's x and y component
        left = np.flatnonzero(points[:, 0] <= 1e-12)
        self.fixed = np.concatenate([self.xdofs[left], self.ydofs[left]])

    def load(self, g):
        f = np.zeros(self.basis.N)
        f[self.ydofs] = -g * self.lumped
        return f

    def displacement(self, dofs):
        return np.column_stack([dofs[self.xdofs], dofs[self.ydofs]])

    def linear(self, g):
        from skfem import condense, solve

        return self.displacement(solve(*condense(self.K, self.load(g), D=self.fixed)))

    def stvk(self, g, tol=1e-13, max_iter=50):
        """Newton on the total-Lagrangian StVK residual r(u) = int P(F) : grad v - f, P = F S,
        S = 2 mu E + lambda tr(E) I (per unit reference area, constants times h). Returns (u, iterations)."""
        from skfem import BilinearForm, LinearForm, asm, condense, solve
        from skfem.helpers import ddot, eye, grad, mul, trace, transpose

        def stress(F):
            E = 0.5 * (mul(transpose(F), F) - eye(np.ones(F.shape[2:]), 2))
            return 2 * MU * E + LAM * eye(trace(E), 2)

        @LinearForm
        def residual(v, w):
            F = eye(np.ones(w["u"].grad.shape[2:]), 2) + w["u"].grad
            return ddot(mul(F, stress(F)), grad(v))

        @BilinearForm
        def tangent(du, v, w):
            F = eye(np.ones(w["u"].grad.shape[2:]), 2) + w["u"].grad
            S = stress(F)
            dF = grad(du)
            dE = 0.5 * (mul(transpose(dF), F) + mul(transpose(F), dF))
            dS = 2 * MU * dE + LAM * eye(trace(dE), 2)
            return ddot(mul(dF, S) + mul(F, dS), grad(v))

        f = self.load(g)
        u = np.zeros(self.basis.N)
        for it in range(1, max_iter + 1):
            uh = self.basis.interpolate(u)
            r = asm(residual, self.basis, u=uh) - f
            K = asm(tangent, self.basis, u=uh)
            du = solve(*condense(K, -r, D=self.fixed))
            u += du
            if np.linalg.norm(du) <= tol * max(np.linalg.norm(u), 1e-300):
                return self.displacement(u), it
        raise RuntimeError(f"scikit-fem StVK Newton did not converge in {max_iter} iterations")


def compare(nx=12, ny=6, diagonal="ij"):
    """Runs drape (three static solves) and scikit-fem on the same mesh; returns a dict of results."""
    p, tris = grid(nx, ny, diagonal)
    s = S_LINEAR * G_FINITE
    plus, minus = drape_run(nx, ny, diagonal, s), drape_run(nx, ny, diagonal, -s)
    finite = drape_run(nx, ny, diagonal, G_FINITE)
    # drape's mesh is the one we built: same numbering, same triangles, same rest positions
    assert np.array_equal(plus.triangles, tris), "drape's triangles differ from the documented grid numbering"
    assert np.max(np.abs(plus.rest[:, :2] - p)) <= 1e-12
    fem = Skfem(p, tris)
    u_lin = (plus.displacement[:, :2] - minus.displacement[:, :2]) / (2 * s)  # per unit g
    ref_lin = fem.linear(1.0)
    ref_stvk, newton_iters = fem.stvk(G_FINITE)
    u_fin = finite.displacement[:, :2]
    rel = lambda a, b: np.max(np.abs(a - b)) / np.max(np.abs(b))  # noqa: E731
    lin_scaled = ref_lin * G_FINITE
    strain = max_green_strain(p, tris, ref_stvk)
    return {
        "nx": nx, "ny": ny, "diagonal": diagonal, "points": p, "triangles": tris,
        "u_lin": u_lin, "ref_lin": ref_lin, "err_linear": rel(u_lin, ref_lin),
        "u_finite": u_fin, "ref_stvk": ref_stvk, "err_finite": rel(u_fin, ref_stvk),
        "nonlinear_effect": rel(lin_scaled, ref_stvk), "newton_skfem": newton_iters,
        "newton_drape": finite.summary["newton"]["iterations_total"],
        "out_of_plane": max(np.max(np.abs(r.displacement[:, 2])) for r in (plus, minus, finite)),
        "tip_finite": u_fin[:, 1].min(), "strain": strain,
    }


def study(levels=((6, 3), (12, 6), (24, 12)), diagonals=("ij", "alternating")):
    return [compare(nx, ny, d) for d in diagonals for nx, ny in levels]


def table(results):
    rows = [
        (f"{r['nx']}x{r['ny']}", r["diagonal"], r["err_linear"], r["err_finite"], r["nonlinear_effect"],
         r["tip_finite"], r["newton_drape"], r["newton_skfem"])
        for r in results
    ]
    return drapeval.markdown_table(
        ["cells", "pattern", "linear: rel. error vs P1", "finite: rel. error vs skfem StVK",
         "nonlinearity (linear vs StVK)", "tip u_y at g = 5 (m)", "Newton drape", "Newton skfem"],
        rows, fmt={2: "{:.2e}", 3: "{:.2e}", 4: "{:.2e}", 5: "{:.6e}"},
    )


def plot(result, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p, tris = result["points"], result["triangles"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.2))
    for ax, u, title in [
        (axes[0], result["u_lin"] * G_FINITE, "drape linearised (x g), deformed x20"),
        (axes[1], result["u_finite"], "drape StVK at g = 5, deformed x20"),
    ]:
        ax.triplot(p[:, 0], p[:, 1], tris, color="0.8", lw=0.5)
        q = p + 20 * u
        ref = result["ref_lin"] * G_FINITE if ax is axes[0] else result["ref_stvk"]
        diff = np.linalg.norm(u - ref, axis=1)
        tc = ax.tripcolor(q[:, 0], q[:, 1], tris, diff, shading="gouraud")
        fig.colorbar(tc, ax=ax, label="|u - u_skfem| (m)")
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def section(figdir=None):
    """Markdown for docs/validation.md."""
    results = study()
    md = [
        "## 1. In-plane membrane against scikit-fem P1",
        "",
        __doc__.split("\n", 2)[2].strip(),
        "",
        "Scene: `validation/scenes/membrane_linear.toml` (E = 500 Pa, nu = 0.25, h = 0.02 m, rho = 0.02 kg/m^2,"
        f" 1 m x 0.5 m). Linearisation scale s = {S_LINEAR * G_FINITE:g} m/s^2; finite load g = {G_FINITE} m/s^2"
        f" (max strain {results[-1]['strain']:.2%}).",
        "",
        table(results),
        "",
        "Check: `validation/tests/test_case1_membrane.py` (linear to 1e-8, finite to 1e-6).",
    ]
    if figdir is not None:
        plot(results[1], figdir / "case1_membrane.png")
        md += ["", "![case 1](validation/case1_membrane.png)"]
    return "\n".join(md)
