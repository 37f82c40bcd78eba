"""Contact with obstacles from Python: the same runs as `drape run`, the contact term of a model, the
contact forces after a step and the contact columns of a step table.

Every scene is small (a few dozen vertices, a few dozen steps): the barrier's work per step is a few
milliseconds here.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from drapeval import read_vtu, run_scene
from python_package import drape

G = 9.81


def drop_on_sphere(friction: float = 0.0, fields: str = '"displacement", "contact-force"') -> str:
    """A 0.6 m cloth (8 x 8 cells) dropped from 0.02 m above a sphere of radius 0.25 m."""
    return f"""description = "a cloth dropped on a sphere"
[mesh]
grid = {{ size = [0.6, 0.6], cells = [8, 8], origin = [-0.3, -0.3, 0.27] }}
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 5.0e5
poisson = 0.3
thickness = 1.0e-3
[[energy]]
kind = "hinge"
young = 5.0e5
poisson = 0.3
thickness = 1.0e-3
[[obstacle]]
kind = "sphere"
centre = [0.0, 0.0, 0.0]
radius = 0.25
friction = {friction}
[contact]
distance = 1e-3
[load]
gravity = [0.0, 0.0, -{G}]
drag = 0.002
[solve]
kind = "backward-euler"
dt = 0.01
duration = 0.3
[output]
every = 5
fields = [{fields}]
"""


def rest_on_plane(friction: float = 0.2) -> str:
    """A 0.5 m cloth (6 x 6 cells) released 2 mm above a plane: it lands and rests within 0.2 s."""
    return f"""[mesh]
grid = {{ size = [0.5, 0.5], cells = [6, 6], origin = [-0.25, -0.25, 0.002] }}
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 1.0e5
poisson = 0.3
thickness = 1.0e-3
[[energy]]
kind = "hinge"
young = 1.0e5
poisson = 0.3
thickness = 1.0e-3
[[obstacle]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
friction = {friction}
[contact]
distance = 1e-3
[load]
gravity = [0.0, 0.0, -{G}]
drag = 0.002
[solve]
kind = "backward-euler"
dt = 0.01
duration = 0.4
"""


STATIC_SAG = """[mesh]
grid = { size = [1.0, 1.0], cells = [6, 6], origin = [-0.5, -0.5, 0.0] }
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 1.0e4
poisson = 0.3
thickness = 1.0e-3
[[pin]]
corners = ["x0y0", "x1y0", "x0y1", "x1y1"]
[[obstacle]]
kind = "sphere"
centre = [0.0, 0.0, -0.32]
radius = 0.3
[contact]
distance = 1e-3
[load]
gravity = [0.0, 0.0, -9.81]
[solve]
kind = "static"
load_steps = 2
[output]
fields = ["displacement", "contact-force"]
"""


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def test_a_drop_on_a_sphere_is_bit_identical_to_drape_run_with_its_contact_forces(tmp_path):
    steps = 25
    path = tmp_path / "scene.toml"
    path.write_text(drop_on_sphere(friction=0.3))
    cli = run_scene(path, out=tmp_path / "cli", extra_args=["--steps", steps])
    sim = drape.Scene.from_toml(path).simulate()
    table = sim.run(steps=steps)
    assert np.max(np.abs(sim.positions - drape.Scene.from_toml(path).rest_positions)) > 1e-3
    assert np.array_equal(bits(cli.points), bits(sim.positions))
    # the contact-force field of final.vtu is sim.contact_forces, bit for bit, and not zero
    field = np.asarray(read_vtu(cli.out / "run" / "final.vtu").point_data["contact-force"])
    assert np.array_equal(bits(field), bits(sim.contact_forces))
    assert np.count_nonzero(np.linalg.norm(field, axis=1)) >= 4
    # the table's contact columns fold into summary.json's contact record
    c = cli.summary["contact"]
    assert c["steps"] == steps
    assert c["active_max"] == int(table["contact_active_max"].max())
    assert c["active_mean"] == pytest.approx(float(table["contact_active"].mean()), rel=1e-15)
    assert c["min_distance"] == float(np.min(table["contact_min_distance"]))
    assert c["bounded_line_searches"] == int(table["contact_bounded_line_searches"].sum())
    assert c["kappa_raises"] == int(table["contact_kappa_raises"].sum())
    assert c["kappa_first"] == table["contact_kappa"][0] and c["kappa_last"] == table["contact_kappa"][-1]
    assert c["kappa_min"] == table["contact_kappa"].min() and c["kappa_max"] == table["contact_kappa"].max()
    cuts = table["contact_smallest_bound"]
    if c["smallest_bound"] is None:
        assert np.isnan(cuts).all()
    else:
        assert c["smallest_bound"] == np.nanmin(cuts)
    assert table["contact_active"].dtype == np.int64 and table["contact_kappa"].dtype == np.float64
    # the last row is the last step's report
    last = sim.step()
    d = last.as_dict()
    assert d["contact_active"] == last.contact_active >= 1
    assert drape.table([last])["contact_kappa"][0] == last.contact_kappa


def test_the_contact_term_is_selectable_and_sums_to_the_model(tmp_path):
    scene = drape.Scene.from_str(rest_on_plane(), base_dir=str(tmp_path))
    model = scene.model()
    names = [t["name"] for t in model.terms]
    assert names == ["stvk", "hinge", "contact", "friction"]
    assert [t["name"] for t in scene.info()["terms"]] == names
    x0 = scene.rest_positions.copy()
    far = x0.copy()
    far[:, 2] = 0.01  # every vertex beyond the activation distance (1 mm)
    assert model.energy(far, term="contact") == 0.0
    assert not np.any(model.gradient(far, term="contact"))
    # three vertices within reach, at different gaps
    near = far.copy()
    picked = {3: 2e-4, 17: 5e-4, 30: 8e-4}
    for v, z in picked.items():
        near[v, 2] = z
    e = model.energy(near, term="contact")
    assert e > 0.0
    # a point-plane barrier is a sum over vertices: the energy of all three is the sum of each alone
    alone = []
    for v, z in picked.items():
        y = far.copy()
        y[v, 2] = z
        alone.append(model.energy(y, term="contact"))
    assert e == pytest.approx(sum(alone), rel=1e-13)
    assert alone[0] > alone[1] > alone[2] > 0.0  # closer is costlier
    # the whole model is the sum of its terms, by name and by index
    total = sum(model.energy(near, term=k) for k in range(len(names)))
    assert model.energy(near) == pytest.approx(total, rel=1e-13)
    g = model.gradient(near, term="contact")
    assert np.allclose(sum(model.gradient(near, term=n) for n in names), model.gradient(near), rtol=0, atol=1e-12)
    # the barrier pushes the close vertices up (the gradient is minus the force), nothing else
    moved = np.flatnonzero(np.abs(g) > 0)
    assert sorted(moved.tolist()) == sorted(3 * v + 2 for v in picked)
    assert np.all(g[[3 * v + 2 for v in picked]] < 0)
    # its derivatives are the energy's: central differences of the energy and of the gradient
    v = 17
    h = 1e-9
    up, down = near.copy(), near.copy()
    up[v, 2] += h
    down[v, 2] -= h
    fd = (model.energy(up, term="contact") - model.energy(down, term="contact")) / (2 * h)
    assert g[3 * v + 2] == pytest.approx(fd, rel=1e-5)
    H = model.hessian(near, term="contact")
    assert H.shape == (3 * len(x0), 3 * len(x0))
    assert abs(H - H.T).max() == 0.0
    fd_h = (model.gradient(up, term="contact") - model.gradient(down, term="contact")) / (2 * h)
    assert H[3 * v + 2, 3 * v + 2] == pytest.approx(fd_h[3 * v + 2], rel=1e-5)
    assert H[3 * v + 2, 3 * v + 2] > 0.0
    # the friction term has nothing lagged before a step: zero
    assert model.energy(near, term="friction") == 0.0
    # at or behind the plane the barrier is infinite: refused, naming the vertex and the obstacle
    behind = near.copy()
    behind[30, 2] = -1e-4
    for call in (model.energy, model.gradient, model.hessian):
        with pytest.raises(drape.EvalError, match=r"vertex 30 .*obstacle\[0\] \(plane\)"):
            call(behind, term="contact")


def test_contact_forces_after_a_resting_drop_carry_the_weight(tmp_path):
    scene = drape.Scene.from_str(rest_on_plane(), base_dir=str(tmp_path))
    sim = scene.simulate()
    assert sim.contact_forces.shape == (len(scene.rest_positions), 3)
    assert not np.any(sim.contact_forces), "zero before the first step"
    table = sim.run(energies=True)
    assert len(table["step"]) == 40
    weight = scene.info()["total_mass"] * G
    f = sim.contact_forces
    assert f.sum(axis=0)[2] == pytest.approx(weight, rel=1e-3)
    assert abs(f.sum(axis=0)[0]) < 1e-6 * weight and abs(f.sum(axis=0)[1]) < 1e-6 * weight
    assert np.all(f[:, 2] > 0.0), "every vertex rests on the plane"
    assert table["contact_active"][-1] == len(scene.rest_positions)
    # landed within a few steps, and never through the plane
    d = table["contact_min_distance"]
    assert np.all(d > 0.0) and np.all(d[10:] < 1e-3)
    # the energies of the contact terms are columns too, and in sim.energies()
    assert "energy_contact" in table and "energy_friction" in table
    assert table["energy_contact"][-1] > 0.0
    assert set(sim.energies()["terms"]) == {"stvk", "hinge", "contact", "friction"}


def test_a_scene_without_obstacles_has_no_contact_columns_and_zero_contact_forces():
    from drapeval import REPO

    scene = drape.Scene.from_toml(REPO / "docs" / "scenes" / "default.toml")
    sim = scene.simulate()
    table = sim.run(steps=1)
    assert not any(k.startswith("contact_") for k in table)
    report = sim.step()
    assert report.contact_active is None and report.contact_kappa is None
    assert report.contact_bounded_line_searches == 0 and report.contact_smallest_bound is None
    assert not any(k.startswith("contact_") for k in report.as_dict())
    assert not np.any(sim.contact_forces)
    assert scene.info()["obstacles"] == [] and scene.info()["contact"] is None


def test_a_static_solve_against_a_sphere_reports_what_drape_run_reports(tmp_path):
    path = tmp_path / "sag.toml"
    path.write_text(STATIC_SAG)
    cli = run_scene(path, out=tmp_path / "cli")
    solution = drape.Scene.from_toml(path).solve_static()
    assert solution.converged
    assert np.array_equal(bits(cli.points), bits(solution.positions))
    py = solution.report["contact"]
    assert py["active"] > 0
    # summary.json's record, every number the same (JSON floats read back exactly)
    expected = json.loads(json.dumps(cli.summary["static_report"]["contact"]))
    assert py == expected


def test_scene_info_lists_the_obstacles_and_the_contact_parameters(tmp_path):
    text = drop_on_sphere(friction=0.4).replace(
        "[contact]\ndistance = 1e-3",
        '[[obstacle]]\nkind = "plane"\npoint = [0.0, 0.0, -1.0]\nnormal = [0.0, 0.0, 3.0]\n'
        "velocity = [0.0, 0.0, 0.5]\n[contact]\ndistance = 2e-3\nstiffness = 1e3",
    )
    info = drape.Scene.from_str(text, base_dir=str(tmp_path)).info()
    sphere, plane = info["obstacles"]
    assert sphere == {
        "name": "obstacle[0] (sphere)",
        "kind": "sphere",
        "centre": [0.0, 0.0, 0.0],
        "radius": 0.25,
        "friction": 0.4,
        "motion": {"kind": "fixed"},
    }
    assert plane["normal"] == [0.0, 0.0, 1.0] and plane["point"] == [0.0, 0.0, -1.0]
    assert plane["motion"] == {"kind": "translate", "velocity": [0.0, 0.0, 0.5]}
    assert info["contact"] == {
        "distance": 2e-3,
        "thickness": 0.0,
        "stiffness": 1e3,
        "friction_velocity": 1e-3,
        "friction_iterations": 1,
    }
