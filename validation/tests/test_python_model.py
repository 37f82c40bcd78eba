"""drape.Model from Python: the gradient is the derivative of the energy, the Hessian that of the gradient,
symmetric and complete, per term and summed, for every energy kind of the scene format, by each
differentiation method, with and without director unknowns.

The derivative checks follow drape's own (docs/forces.md): central differences over a sweep of steps,
the error compared with the size of the result, and the best step of the sweep must agree to a tolerance
well above round-off and well below a wrong derivative (a sign or factor error fails by O(1)).
"""

from __future__ import annotations

import numpy as np
import pytest

from drapeval import REPO
from python_package import drape

PLATE = {"young": 1.0e5, "poisson": 0.3, "thickness": 1.0e-3}

# every energy kind with the keys a scene file gives it (docs/scene-format.md)
KINDS = {
    "stvk": {"kind": "stvk", **PLATE},
    "neo-hookean": {"kind": "neo-hookean", **PLATE},
    "ds-membrane": {"kind": "ds-membrane", "young": 1.0e5, "poisson": 0.4, "thickness": 1.0e-3},
    "baraff-witkin": {"kind": "baraff-witkin", "k_u": 50.0, "k_v": 40.0, "k_s": 10.0},
    "hinge": {"kind": "hinge", **PLATE},
    "quadratic-bending": {"kind": "quadratic-bending", "stiffness": 1.0e-3},
    "midedge-bending": {"kind": "midedge-bending", **PLATE},
    "springs": {"kind": "springs", "structural": {"stiffness": 100.0}, "bend": {"stiffness": 1.0}},
}


def grid(n=4):
    return drape.Grid((n, n), (1.0, 1.0), diagonal="alternating").build()


def perturbed(mesh, seed=1, amplitude=0.03):
    rng = np.random.default_rng(seed)
    return mesh.vertices + amplitude * rng.standard_normal(mesh.vertices.shape)


def fd_error(f, grad, x, steps=(1e-3, 1e-4, 1e-5, 1e-6)):
    """The smallest relative error, over `steps`, of `grad` against central differences of `f` at `x`
    (flat), and the errors of the sweep."""
    x = np.asarray(x, dtype=float).ravel()
    scale = max(np.max(np.abs(grad)), 1e-300)
    errors = []
    for h in steps:
        fd = np.empty_like(x)
        for k in range(x.size):
            e = np.zeros_like(x)
            e[k] = h
            fd[k] = (f(x + e) - f(x - e)) / (2 * h)
        errors.append(np.max(np.abs(fd - grad)) / scale)
    return min(errors), errors


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_gradient_is_the_derivative_of_the_energy(kind):
    mesh = grid()
    model = drape.Model(mesh, energies=[KINDS[kind]])
    x = perturbed(mesh)
    if model.num_directors:
        d = 0.05 * np.sin(np.arange(model.num_directors))
        gx, gd = model.gradient(x, d)
        best, sweep = fd_error(lambda y: model.energy(y.reshape(-1, 3), d), gx, x)
        assert best < 1e-6, (kind, sweep)
        best, sweep = fd_error(lambda phi: model.energy(x, phi), gd, d)
        assert best < 1e-6, (kind, sweep)
    else:
        g = model.gradient(x)
        assert g.shape == (3 * mesh.num_vertices,) and np.max(np.abs(g)) > 0
        best, sweep = fd_error(lambda y: model.energy(y), g, x)
        assert best < 1e-6, (kind, sweep)


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_hessian_is_symmetric_and_the_derivative_of_the_gradient(kind):
    mesh = grid(3)
    model = drape.Model(mesh, energies=[KINDS[kind]])
    x = perturbed(mesh, seed=2)
    n3, e = 3 * mesh.num_vertices, model.num_directors
    d = 0.05 * np.cos(np.arange(e)) if e else None
    H = model.hessian(x, d) if e else model.hessian(x)
    assert H.shape == (n3 + e, n3 + e) == (model.num_dofs, model.num_dofs)
    dense = H.toarray()
    assert np.array_equal(dense, dense.T), "the full matrix, both triangles, exactly symmetric"
    assert np.count_nonzero(np.tril(dense, -1)) > 0, "not only the upper triangle"

    def flat_gradient(z):
        if e:
            gx, gd = model.gradient(z[:n3].reshape(-1, 3), z[n3:])
            return np.concatenate([gx, gd])
        return model.gradient(z.reshape(-1, 3))

    z = np.concatenate([x.ravel(), d]) if e else x.ravel()
    scale = np.max(np.abs(dense))
    errors = []
    for h in (1e-4, 1e-5, 1e-6):
        fd = np.empty_like(dense)
        for k in range(z.size):
            step = np.zeros_like(z)
            step[k] = h
            fd[:, k] = (flat_gradient(z + step) - flat_gradient(z - step)) / (2 * h)
        errors.append(np.max(np.abs(fd - dense)) / scale)
    assert min(errors) < 1e-5, (kind, errors)


def test_terms_sum_to_the_model_and_are_selected_by_index_or_name():
    mesh = grid()
    model = drape.Model(mesh, energies=[KINDS["stvk"], KINDS["hinge"]])
    assert [t["name"] for t in model.terms] == ["stvk", "hinge"]
    assert [t["method"] for t in model.terms] == ["reduced-ad", "reduced-ad"]
    x = perturbed(mesh)
    e = [model.energy(x, term=k) for k in range(2)]
    assert e[0] > 0 and e[1] > 0
    assert model.energy(x) == pytest.approx(sum(e), rel=1e-15)
    assert model.energy(x, term="hinge") == e[1]
    # a term is also found by the scene's kind for it (`neo-hookean` is the term `neo_hookean`)
    other = drape.Model(mesh, energies=[KINDS["neo-hookean"], KINDS["quadratic-bending"]])
    assert [t["name"] for t in other.terms] == ["neo_hookean", "quadratic"]
    assert other.energy(x, term="neo-hookean") == other.energy(x, term="neo_hookean") == other.energy(x, term=0)
    assert other.energy(x, term="quadratic-bending") == other.energy(x, term=1)
    with pytest.raises(drape.InputError, match="no such term"):
        other.energy(x, term="stvk")
    g = model.gradient(x, term="stvk") + model.gradient(x, term="hinge")
    np.testing.assert_allclose(model.gradient(x), g, rtol=0, atol=1e-13 * np.max(np.abs(g)))
    H = model.hessian(x)
    Hs = model.hessian(x, term=0) + model.hessian(x, term=1)
    assert abs(H - Hs).max() <= 1e-13 * abs(H).max()
    # a term's Hessian has only its own stencil's entries
    assert model.hessian(x, term="stvk").nnz < H.nnz


def test_scene_model_is_the_scenes_potential_without_loads():
    scene = drape.Scene.from_toml(REPO / "docs" / "scenes" / "default.toml")
    model = scene.model()
    x0 = scene.rest_positions
    assert x0.shape == (625, 3) and x0.dtype == np.float64
    assert scene.triangles.shape == (1152, 3)
    # at rest the elastic energy and forces vanish: gravity is not in the model
    assert abs(model.energy(x0)) < 1e-20
    assert np.max(np.abs(model.gradient(x0))) < 1e-12
    assert model.hessian(x0).shape == (1875, 1875)


def test_differentiation_methods_agree():
    scene = drape.Scene.from_toml(REPO / "docs" / "scenes" / "default.toml")
    ad, fd = scene.model(), scene.model(forces="one-ring-fd")
    assert {t["method"] for t in fd.terms} == {"one-ring-fd"}
    assert {t["method"] for t in ad.terms} == {"reduced-ad"}
    x = perturbed(scene.mesh, amplitude=0.01)
    assert ad.energy(x) == pytest.approx(fd.energy(x), rel=1e-14)
    g_ad, g_fd = ad.gradient(x), fd.gradient(x)
    assert np.max(np.abs(g_ad - g_fd)) < 1e-5 * np.max(np.abs(g_ad))
    H_ad, H_fd = ad.hessian(x), fd.hessian(x)
    assert abs(H_ad - H_fd).max() < 1e-4 * abs(H_ad).max()


def test_model_energies_are_the_scene_formats():
    # the same cloth built from a scene file and from drape.Model(mesh, energies) gives the same bits
    text = """
[mesh]
grid = { size = [1.0, 1.0], cells = [5, 4], diagonal = "alternating" }
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 1e5
poisson = 0.3
thickness = 1e-3
[[energy]]
kind = "midedge-bending"
young = 1e5
poisson = 0.3
thickness = 1e-3
formulation = "sin"
[solve]
kind = "static"
"""
    scene_model = drape.Scene.from_str(text).model()
    mesh = drape.Grid((5, 4), (1.0, 1.0), diagonal="alternating").build()
    model = drape.Model(
        mesh, energies=[KINDS["stvk"], {**KINDS["midedge-bending"], "formulation": "sin"}]
    )
    x = perturbed(mesh)
    d = 0.02 * np.arange(model.num_directors) / model.num_directors
    assert model.num_directors == mesh.edges.shape[0] == scene_model.num_directors
    assert model.energy(x, d) == scene_model.energy(x, d)
    for a, b in zip(model.gradient(x, d), scene_model.gradient(x, d)):
        assert np.array_equal(a, b)
    assert (model.hessian(x, d) != scene_model.hessian(x, d)).nnz == 0


def test_directors_default_to_rest():
    mesh = grid(3)
    model = drape.Model(mesh, energies=[KINDS["midedge-bending"]])
    x = perturbed(mesh)
    zero = np.zeros(model.num_directors)
    assert model.energy(x) == model.energy(x, zero)


def test_projection_makes_the_hessian_positive_semidefinite():
    mesh = grid(3)
    model = drape.Model(mesh, energies=[KINDS["stvk"], KINDS["hinge"]])
    x = perturbed(mesh, amplitude=0.2)
    raw = np.linalg.eigvalsh(model.hessian(x).toarray())
    assert raw.min() < -1e-8 * raw.max(), "the test state must have an indefinite Hessian"
    for p in ("clamp", "abs"):
        w = np.linalg.eigvalsh(model.hessian(x, projection=p).toarray())
        assert w.min() > -1e-10 * w.max(), p


def test_inputs_are_read_in_any_real_layout():
    mesh = grid()
    model = drape.Model(mesh, energies=[KINDS["stvk"]])
    x = perturbed(mesh)
    g = model.gradient(x)
    # flattened, Fortran-ordered, strided, read-only and list inputs give the same bits
    f = np.asfortranarray(x)
    wide = np.zeros((x.shape[0], 6))
    wide[:, ::2] = x
    ro = x.copy()
    ro.flags.writeable = False
    for y in (x.ravel(), f, wide[:, ::2], ro, x.tolist()):
        assert np.array_equal(model.gradient(y), g)
    # float32 and integers are converted exactly (the values they hold)
    x32 = x.astype(np.float32)
    assert np.array_equal(model.gradient(x32), model.gradient(x32.astype(np.float64)))
    xi = np.round(100 * x).astype(np.int32)
    assert model.energy(xi) == model.energy(xi.astype(np.float64))


def test_hessian_values_on_the_fixed_structure_are_the_hessian():
    import scipy.sparse

    mesh = grid()
    model = drape.Model(mesh, energies=[KINDS["stvk"], KINDS["midedge-bending"]])
    x, d = perturbed(mesh), 0.01 * np.ones(model.num_directors)
    for term in (None, 0, "midedge-bending"):
        indices, indptr, shape = model.hessian_structure(term=term)
        values = model.hessian_values(x, d, term=term)
        H = model.hessian(x, d, term=term)
        assert shape == H.shape and values.shape == (H.nnz,)
        assert np.array_equal(indices, H.indices) and np.array_equal(indptr, H.indptr)
        assert np.array_equal(values, H.data)
        rebuilt = scipy.sparse.csc_matrix((values, indices, indptr), shape=shape)
        assert (rebuilt != H).nnz == 0
    # the structure does not depend on the state: a second state fills the same slots
    y = perturbed(mesh, seed=7)
    assert np.array_equal(model.hessian(y, d).indices, model.hessian_structure()[0])
    # per-term Hessians of a model with directors (a membrane that never touches them) sum to the whole
    H = model.hessian(x, d)
    Hs = model.hessian(x, d, term=0) + model.hessian(x, d, term=1)
    assert abs(H - Hs).max() <= 1e-13 * abs(H).max()


def test_every_hessian_is_a_matrix_scipy_cannot_tell_from_its_own():
    """After the first matrix of a structure (built by scipy's constructor), `hessian` makes the next
    ones from that matrix's attributes and fresh arrays (docs/performance.md, "The scipy constructor"): each must be what the
    constructor gives, with arrays of its own, in every operation a user may apply."""
    import scipy.sparse
    import scipy.sparse.linalg

    mesh = grid()
    model = drape.Model(mesh, energies=[KINDS["stvk"], KINDS["hinge"]])
    x = perturbed(mesh)
    for term in (None, 1):
        calls = [model.hessian(x, term=term, projection="abs") for _ in range(3)]
        indices, indptr, shape = model.hessian_structure(term=term)
        reference = scipy.sparse.csc_matrix(
            (model.hessian_values(x, term=term, projection="abs"), indices, indptr), shape=shape
        )
        for H in calls:
            assert type(H) is scipy.sparse.csc_matrix
            assert sorted(vars(H)) == sorted(vars(reference))
            assert H.shape == shape and H.dtype == np.float64 and H.maxprint == reference.maxprint
            H.check_format(full_check=True)
            assert H.has_canonical_format and (H != reference).nnz == 0
            v = np.linspace(-1.0, 1.0, shape[0])
            assert np.array_equal(H @ v, reference @ v)
            assert np.array_equal(H.toarray(), reference.toarray())
            assert abs(H.T - H).max() <= 1e-12 * abs(H).max()
            assert (H.tocsr() != reference.tocsr()).nnz == 0
            shifted = H + scipy.sparse.identity(shape[0], format="csc")
            u = scipy.sparse.linalg.spsolve(shifted, v)
            assert np.allclose(shifted @ u, v, rtol=0, atol=1e-9 * np.abs(v).max())
        # no two matrices share an array, so changing one in place leaves the next call alone
        a, b = calls[1], calls[2]
        for name in ("data", "indices", "indptr"):
            assert not np.shares_memory(getattr(a, name), getattr(b, name))
        a.data[:] = 0.0
        a.indices[:] = 0
        a.eliminate_zeros()
        assert (model.hessian(x, term=term, projection="abs") != reference).nnz == 0


def test_core_seconds_time_the_evaluation_inside_each_call():
    """`Model._core_seconds` (crates/python/bench/overhead.py's measure of the boundary) is the part of
    the last call spent in drape's own evaluation: positive and never more than the call itself."""
    import time

    mesh = grid(16)
    model = drape.Model(mesh, energies=[KINDS["stvk"], KINDS["hinge"]])
    x = perturbed(mesh)
    for call in (model.gradient, model.hessian, model.hessian_values):
        for _ in range(3):
            t = time.perf_counter()
            call(x)
            outer = time.perf_counter() - t
            assert 0.0 < model._core_seconds <= outer, (call.__name__, model._core_seconds, outer)
