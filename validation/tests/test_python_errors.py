"""Bad input to the Python package raises a drape.DrapeError subclass with drape's message, never crashes
the interpreter and never escapes as a Rust panic (PyO3's PanicException is a BaseException, so every
`pytest.raises(drape.DrapeError)` below would let it through and fail)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from drapeval import REPO
from python_package import drape

STVK = {"kind": "stvk", "young": 1.0e5, "poisson": 0.3, "thickness": 1.0e-3}


@pytest.fixture(scope="module")
def mesh():
    return drape.Grid((3, 3), (1.0, 1.0)).build()


@pytest.fixture(scope="module")
def model(mesh):
    return drape.Model(mesh, energies=[STVK, {"kind": "hinge", "stiffness": 1e-3}])


@pytest.fixture(scope="module")
def shell(mesh):
    return drape.Model(mesh, energies=[STVK, {"kind": "midedge-bending", **{k: STVK[k] for k in ("young", "poisson", "thickness")}}])


def test_exception_classes_are_drape_errors_and_builtin_ones():
    assert issubclass(drape.MeshError, drape.DrapeError) and issubclass(drape.MeshError, ValueError)
    assert issubclass(drape.DtypeError, TypeError)
    assert issubclass(drape.SolveError, RuntimeError)
    assert issubclass(drape.FileError, OSError)
    for c in (drape.SceneError, drape.InputError, drape.EvalError):
        assert issubclass(c, drape.DrapeError)


@pytest.mark.parametrize(
    "vertices, triangles, cls, words",
    [
        (np.zeros((3, 3)), [[0, 1, 5]], drape.MeshError, "refers to vertex 5, but the mesh has only 3"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 1]], drape.MeshError, "uses vertex 1 more than once"),
        ([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], drape.MeshError, "degenerate"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]], [[0, 1, 2]], drape.MeshError, "vertex 3"),
        ([[0, 0, 0], [1, 0, np.nan], [0, 1, 0]], [[0, 1, 2]], drape.MeshError, "non-finite"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, -1]], drape.InputError, "negative vertex id -1"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2**40]], drape.InputError, "at most 2^32 - 2"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.array([[0, 1, 2**64 - 1]], dtype=np.uint64), drape.InputError, "at most 2^32 - 2"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0.0, 1.0, 2.0]], drape.DtypeError, "integer array"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2, 3]], drape.InputError, "shape (1, 4)"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [0, 1, 2], drape.InputError, "shape (3,)"),
        ([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], drape.InputError, "shape (3, 2)"),
        (np.zeros((0, 3)), np.zeros((0, 3), dtype=int), drape.MeshError, "empty"),
        ([["a", "b", "c"]] * 3, [[0, 1, 2]], drape.DtypeError, "not a real number"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=object), [[0, 1, 2]], drape.DtypeError, "object"),
        (np.zeros((3, 3), dtype=complex), [[0, 1, 2]], drape.DtypeError, "complex"),
    ],
)
def test_trimesh_rejects_bad_meshes_with_drape_mesh_messages(vertices, triangles, cls, words):
    with pytest.raises(cls) as e:
        drape.TriMesh(vertices, triangles)
    assert words in str(e.value)


def test_trimesh_messages_are_drape_mesh_ones_verbatim():
    # the Rust message, unchanged (crates/mesh/src/error.rs)
    with pytest.raises(drape.MeshError) as e:
        drape.TriMesh(np.zeros((3, 3)), [[0, 1, 7]])
    assert str(e.value) == (
        "triangle 0 refers to vertex 7, but the mesh has only 3 vertices (valid ids are 0..3)"
    )


BAD_POSITIONS = [
    ("wrong rows", lambda n: np.zeros((n + 1, 3)), drape.InputError, "shape"),
    ("wrong columns", lambda n: np.zeros((n, 2)), drape.InputError, "shape"),
    ("3-D", lambda n: np.zeros((n, 3, 1)), drape.InputError, "shape"),
    ("wrong length", lambda n: np.zeros(3 * n - 1), drape.InputError, "shape"),
    ("scalar", lambda n: 1.0, drape.InputError, "shape"),
    ("NaN", lambda n: np.where(np.arange(3 * n).reshape(n, 3) == 7, np.nan, 0.0), drape.InputError, "row 2, column 1 is NaN"),
    ("inf", lambda n: np.full((n, 3), np.inf), drape.InputError, "finite"),
    ("object", lambda n: np.zeros((n, 3), dtype=object), drape.DtypeError, "object"),
    ("bool", lambda n: np.zeros((n, 3), dtype=bool), drape.DtypeError, "bool"),
    ("complex", lambda n: np.zeros((n, 3), dtype=np.complex128), drape.DtypeError, "complex"),
    ("strings", lambda n: [["x"] * 3] * n, drape.DtypeError, "real number"),
    ("ragged", lambda n: [[0.0, 1.0]] + [[0.0, 0.0, 0.0]] * (n - 1), drape.DtypeError, "numpy array"),
    ("None", lambda n: None, drape.DtypeError, "object"),
]


@pytest.mark.parametrize("what, make, cls, words", BAD_POSITIONS, ids=[b[0] for b in BAD_POSITIONS])
@pytest.mark.parametrize("call", ["energy", "gradient", "hessian"])
def test_model_rejects_bad_positions(model, what, make, cls, words, call):
    with pytest.raises(cls) as e:
        getattr(model, call)(make(model.num_vertices))
    assert words in str(e.value)
    assert str(e.value).startswith("x:")


def test_model_rejects_bad_directors_and_arguments(model, shell, mesh):
    x = mesh.vertices
    with pytest.raises(drape.InputError, match="no director unknowns"):
        model.energy(x, np.zeros(3))
    with pytest.raises(drape.InputError, match="no director unknowns"):
        model.hessian(x, np.zeros(3))
    e = shell.num_directors
    for bad, cls in [
        (np.zeros(e + 1), drape.InputError),
        (np.zeros((e, 1)), drape.InputError),
        (np.full(e, np.nan), drape.InputError),
        (np.zeros(e, dtype=object), drape.DtypeError),
    ]:
        for call in (shell.energy, shell.gradient, shell.hessian):
            with pytest.raises(cls):
                call(x, bad)
    with pytest.raises(drape.InputError, match="this model has 2 terms"):
        model.energy(x, term=2)
    with pytest.raises(drape.InputError, match="this model has 2 terms"):
        model.gradient(x, term=-1)
    with pytest.raises(drape.InputError, match="no such term; this model has stvk, hinge"):
        model.hessian(x, term="neo-hookean")
    with pytest.raises(drape.InputError, match="index or name"):
        model.energy(x, term=1.5)
    with pytest.raises(drape.InputError, match="projection"):
        model.hessian(x, projection="psd")
    with pytest.raises(TypeError):
        model.energy()


def test_duplicate_term_names_must_be_selected_by_index(mesh):
    twice = drape.Model(mesh, energies=[STVK, STVK])
    with pytest.raises(drape.InputError, match="2 terms have that name"):
        twice.energy(mesh.vertices, term="stvk")
    assert twice.energy(mesh.vertices, term=1) == twice.energy(mesh.vertices, term=0)


@pytest.mark.parametrize(
    "energies, cls, words",
    [
        ([{"kind": "stvk", "yung": 1.0}], drape.SceneError, "did you mean `young`"),
        ([{"kind": "stvk", "young": -1.0, "poisson": 0.3, "thickness": 1e-3}], drape.SceneError, "young"),
        ([{"kind": "stvk", "young": float("nan"), "poisson": 0.3, "thickness": 1e-3}], drape.SceneError, "young"),
        ([{"kind": "stvk", "young": 1e5, "poisson": 0.5, "thickness": 1e-3}], drape.SceneError, "poisson"),
        ([{"kind": "silk"}], drape.SceneError, "silk"),
        ([{"young": 1.0}], drape.SceneError, "kind"),
        (["stvk"], drape.InputError, "give a dict"),
        ([{"kind": "stvk", "young": object()}], drape.InputError, "energies[0].young"),
        (5, drape.InputError, "a list of dicts"),
        ([{"kind": "baraff-witkin", "k_u": 1.0, "k_v": 1.0, "k_s": 1.0}], drape.SceneError, "UV"),
        ({"kind": "stvk", "young": 1e5, "poisson": 0.3, "thickness": 1e-3}, drape.InputError, "a dict; give a list of dicts"),
        ("stvk", drape.InputError, "a str; give a list of dicts"),
    ],
)
def test_model_rejects_bad_energies_with_scene_messages(energies, cls, words):
    mesh = drape.TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    with pytest.raises(cls) as e:
        drape.Model(mesh, energies=energies)
    assert words in str(e.value)
    # the model's mesh is the caller's: the temporary OBJ drape.Model reads it through is never named
    assert "drape-model-" not in str(e.value) and ".obj" not in str(e.value), str(e.value)


def test_model_rejects_unknown_forces(mesh):
    with pytest.raises(drape.SceneError, match="forces"):
        drape.Model(mesh, energies=[STVK], forces="finite-differences")
    scene = drape.Scene.from_toml(REPO / "docs" / "scenes" / "default.toml")
    with pytest.raises(drape.SceneError, match="forces"):
        scene.model(forces="symbolic")


def test_scene_errors_name_file_line_and_fix(tmp_path):
    with pytest.raises(drape.SceneError) as e:
        drape.Scene.from_str('[mesh]\ngrid = { size = [1.0, 1.0], cells = [2, 2] }\n[mass]\ndensty = 1.0\n[solve]\nkind = "static"\n', name="bad.toml")
    assert str(e.value).startswith("bad.toml:4:") and "density" in str(e.value)
    # a scene file that cannot be read is a FileError (an OSError), as a missing OBJ is
    with pytest.raises(drape.FileError, match="cannot read"):
        drape.Scene.from_toml(tmp_path / "missing.toml")
    with pytest.raises(OSError, match="cannot read"):
        drape.Scene.from_toml(tmp_path)
    with pytest.raises(drape.FileError, match="cannot read"):
        drape.converge(tmp_path / "missing.toml", refine=[2, 4])
    with pytest.raises(drape.SceneError):
        drape.Scene.from_str("this is not toml = = =")
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(drape.FileError, match="UTF-8"):
        drape.Scene.from_toml(tmp_path / "bin.toml")
    static = drape.Scene.from_toml(REPO / "docs" / "scenes" / "membrane_static.toml")
    with pytest.raises(drape.SceneError, match="solve_static"):
        static.simulate()
    dynamic = drape.Scene.from_toml(REPO / "docs" / "scenes" / "default.toml")
    with pytest.raises(drape.SceneError, match="simulate"):
        dynamic.solve_static()


def test_obj_errors(tmp_path, mesh):
    with pytest.raises(drape.FileError, match="missing.obj"):
        drape.read_obj(tmp_path / "missing.obj")
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv one 1 0\nf 1 2 3\n")
    with pytest.raises(drape.MeshError, match="bad.obj:3"):
        drape.read_obj(tmp_path / "bad.obj")
    with pytest.raises(drape.FileError):
        mesh.write_obj(tmp_path / "no" / "such" / "folder" / "m.obj")
    with pytest.raises(drape.InputError):
        mesh.write_obj(tmp_path / "m.obj", positions=np.zeros((2, 3)))
    assert not (tmp_path / "m.obj").exists()


def test_obj_round_trip_is_exact(tmp_path):
    mesh = drape.Cylinder(0.3, 0.6, 8, 4, angle=np.pi).build()
    x = mesh.vertices + 1e-3 * np.sin(np.arange(mesh.num_vertices))[:, None]
    mesh.write_obj(tmp_path / "c.obj", positions=x)
    back = drape.read_obj(tmp_path / "c.obj")
    assert np.array_equal(back.vertices, x)
    assert np.array_equal(back.triangles, mesh.triangles)
    assert np.array_equal(back.uv, mesh.uv)


def test_generators_reject_bad_parameters():
    with pytest.raises(drape.MeshError):
        drape.Grid((0, 3), (1.0, 1.0)).build()
    with pytest.raises(drape.InputError, match="diagonal"):
        drape.Grid((2, 2), (1.0, 1.0), diagonal="zigzag")
    with pytest.raises(drape.InputError, match="plane"):
        drape.Grid((2, 2), (1.0, 1.0), plane="xw")
    with pytest.raises(drape.InputError, match="vertex"):
        drape.Grid((2, 2), (1.0, 1.0)).vertex(3, 0)
    # counts and indices are Python ints: negative or too large ones are InputErrors naming the argument
    for make, name in [
        (lambda: drape.Grid((-1, 2), (1.0, 1.0)), "cells[0]"),
        (lambda: drape.Grid((2, 2**64), (1.0, 1.0)), "cells[1]"),
        (lambda: drape.Grid((2, 2), (1.0, 1.0)).vertex(0, -1), "vertex (0, -1)"),
        (lambda: drape.Cylinder(1.0, 1.0, -8, 2), "segments_around"),
        (lambda: drape.Cylinder(1.0, 1.0, 8, -2), "segments_along"),
        (lambda: drape.Sphere(1.0, subdivisions=-1), "subdivisions"),
        (lambda: drape.Sphere(1.0, subdivisions=2**33), "subdivisions"),
        # a fixed-length argument of another length names itself and the length it takes
        (lambda: drape.Grid((2, 3, 4), (1.0, 1.0)), "`cells` has 3 entries; give 2"),
        (lambda: drape.Grid((2, 3), (1.0,)), "`size` has 1 entries; give 2"),
        (lambda: drape.Grid((2, 3), (1.0, 1.0), origin=(0.0, 0.0)), "`origin` has 2 entries; give 3"),
        (lambda: drape.Cylinder(1.0, 1.0, 8, 2, origin=[0.0]), "`origin` has 1 entries; give 3"),
        (lambda: drape.Sphere(1.0, centre=[0.0] * 4), "`centre` has 4 entries; give 3"),
    ]:
        with pytest.raises(drape.InputError, match=re.escape(name)):
            make()
    with pytest.raises(drape.MeshError):
        drape.Cylinder(-1.0, 1.0, 8, 2).build()
    with pytest.raises(drape.MeshError):
        drape.Sphere(1.0, subdivisions=99).build()
    assert drape.Grid((2, 3), (1.0, 1.0)).vertex(2, 3) == 11
    assert drape.Grid((2, 2), (1.0, 1.0), diagonal="crossed").build().num_vertices == 9 + 4
    assert drape.Sphere(1.0, 1).build().num_vertices == 42


def test_a_barrage_of_bad_arguments_never_escapes_as_anything_but_an_exception(model, mesh):
    # every argument position of every call, fed values of the wrong kind: each must raise an
    # Exception (a Rust panic would be a BaseException and fail this test; a crash would end pytest)
    bad = [None, "x", 1, -1, 1.5, float("nan"), [], [[]], {}, object(), np.zeros(0), np.zeros((2, 2, 2)),
           np.array(["a"]), np.zeros(3, dtype=np.complex64), 2**70, b"bytes"]
    x = mesh.vertices
    calls = [
        lambda v: model.energy(v),
        lambda v: model.gradient(x, term=v),
        lambda v: model.hessian(x, projection=v),
        lambda v: model.hessian(v, term=0),
        lambda v: drape.TriMesh(v, mesh.triangles),
        lambda v: drape.TriMesh(x, v),
        lambda v: drape.TriMesh(x, mesh.triangles, uv=v),
        lambda v: drape.Model(mesh, energies=[{"kind": "stvk", "young": v, "poisson": 0.3, "thickness": 1e-3}]),
        lambda v: drape.Model(v, energies=[STVK]),
        lambda v: drape.Scene.from_str(v),
        lambda v: drape.Grid(v, (1.0, 1.0)).build(),
        lambda v: drape.Sphere(v).build(),
        lambda v: mesh.write_obj("/nonexistent/dir/x.obj", positions=v),
    ]
    raised = 0
    for call in calls:
        for v in bad:
            try:
                call(v)
            except Exception:
                raised += 1
    assert raised > len(calls) * (len(bad) - 3)
