"""drape: energy-based simulation of cloth and thin shells on triangle meshes, in-process from Python.

    import drape
    scene = drape.Scene.from_toml("docs/scenes/default.toml")
    model = scene.model()                       # the scene's [[energy]] terms, loads excluded
    x0 = scene.rest_positions                   # (n, 3) float64
    e, g, H = model.energy(x0), model.gradient(x0), model.hessian(x0)   # float, (3n,), scipy.sparse
    sim = scene.simulate(); sim.run(steps=10); x = sim.positions

Everything is drape's Rust code (the extension module `drape._drape`); this package adds the exceptions
(`drape.DrapeError` and its subclasses) and small helpers. docs/python.md is the guide.

The studies of `drape converge` and `drape stability` run in-process too, and return their tables as dicts
of numpy arrays (`pandas.DataFrame(study.rows)` takes one as it is):

    study = drape.converge("docs/scenes/membrane_static.toml", refine=[4, 8, 16], max_runs=1)
    study.rows["error"], study.orders, study.to_json()     # study.json's exact text
    smap = drape.stability(scene, young=[1e3, 1e5], dt=[1e-4, 1e-3], integrators=["symplectic-euler"])
    smap.cells["status"], smap.critical["symplectic_estimate"]
"""

from __future__ import annotations

from ._errors import (
    DrapeError,
    DtypeError,
    EvalError,
    FileError,
    InputError,
    MeshError,
    SceneError,
    SolveError,
)
from ._drape import (
    ConvergeStudy,
    Cylinder,
    Grid,
    Model,
    Scene,
    Simulation,
    Sphere,
    StabilityStudy,
    StaticSolution,
    StepReport,
    TriMesh,
    __version__,
    converge,
    stability,
)


def read_obj(path) -> TriMesh:
    """Reads an OBJ file into a `TriMesh` (same as `TriMesh.read_obj`)."""
    return TriMesh.read_obj(path)


def table(rows) -> dict:
    """A list of dicts (or of `StepReport`s) as one dict of numpy arrays, one column per key, in the order
    of the first row: the shape `Simulation.run` returns, which `pandas.DataFrame(table)` takes as is."""
    import numpy as np

    rows = [r.as_dict() if isinstance(r, StepReport) else dict(r) for r in rows]
    if not rows:
        return {}
    return {k: np.asarray([r[k] for r in rows]) for k in rows[0]}


__all__ = [
    "ConvergeStudy",
    "Cylinder",
    "DrapeError",
    "DtypeError",
    "EvalError",
    "FileError",
    "Grid",
    "InputError",
    "MeshError",
    "Model",
    "Scene",
    "SceneError",
    "Simulation",
    "SolveError",
    "Sphere",
    "StabilityStudy",
    "StaticSolution",
    "StepReport",
    "TriMesh",
    "converge",
    "read_obj",
    "stability",
    "table",
    "__version__",
]
