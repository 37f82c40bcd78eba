"""Case 11: contact, against the IPC Toolkit and against mechanics.

Obstacles enter drape as IPC's barrier energy (Li et al. 2020; drape-contact, docs/contact.md), minimised in
the same Newton with a line search that CCD keeps short of every obstacle. This case checks it three ways:

* **against ipctk 1.6.1** (the IPC Toolkit's wheel, pinned in requirements.txt), on random configurations
  of a small cloth over a small obstacle surface, in-process through the Python package `drape`: the
  barrier's energy, gradient and (exact) Hessian with respect to the cloth, with and without thickness,
  every distance type; the step bound of CCD against ipctk's Tight-Inclusion time of impact; lagged friction
  against `FrictionPotential` on the same lagged data;
* **against mechanics**, through `drape run`: a free cloth dropped on a plane comes to rest with the contact
  forces carrying its weight; on an incline it slides at `g (sin theta - mu cos theta)` or creeps below
  the smoothed friction's bound; a cloth dropped on a sphere never enters it and settles; a cloth on a
  sphere spinning under it with `mu = 0.4` turns with it;
* **against the obstacle's guarantee**: a cloth on a table (a mesh obstacle from an OBJ), the Cusick drape
  test on a disk, and an obstacle crossing the cloth's plane at 10 m/s: the smallest distance reached over
  every accepted Newton iterate (summary.json's `contact.min_distance`) stays above the thickness.

`docs/contact.md` reports the figures; `validation/notebooks/11_contact.py` draws them.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

import drapeval

G = 9.81


# --- meshes --------------------------------------------------------------------------------------------


def grid(n: int, size: float) -> tuple[np.ndarray, np.ndarray]:
    """An n x n grid of [0, size]^2 in the xy plane (alternating diagonals): (vertices, triangles)."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1))
    v = np.stack([i.ravel() * size / n, j.ravel() * size / n, np.zeros(i.size)], axis=1)
    tris = []
    for b in range(n):
        for a in range(n):
            p = b * (n + 1) + a
            q, r, s = p + 1, p + n + 1, p + n + 2
            tris += [[p, q, s], [p, s, r]] if (a + b) % 2 == 0 else [[p, q, r], [q, s, r]]
    return v, np.array(tris, dtype=np.int64)


def write_obj(path: Path, v: np.ndarray, f: np.ndarray) -> Path:
    lines = [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in v] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    path.write_text("\n".join(lines) + "\n")
    return path


def disk(radius: float, rings: int) -> tuple[np.ndarray, np.ndarray]:
    """A disk of `radius` in the xy plane, centred at the origin: a centre vertex and `rings` rings of
    6 k vertices (k = 1..rings), near-equilateral triangles (the Cusick specimen)."""
    v = [(0.0, 0.0, 0.0)]
    ring_start = [0]
    for k in range(1, rings + 1):
        ring_start.append(len(v))
        for m in range(6 * k):
            a = 2 * math.pi * m / (6 * k)
            v.append((radius * k / rings * math.cos(a), radius * k / rings * math.sin(a), 0.0))
    f = []
    for m in range(6):
        f.append([0, 1 + m, 1 + (m + 1) % 6])
    for k in range(1, rings):
        inner, outer = ring_start[k], ring_start[k + 1]
        ni, no = 6 * k, 6 * (k + 1)
        # walk both rings by angle, emitting a triangle for each step
        i = o = 0
        while i < ni or o < no:
            ai = (i + 0.5) / ni if i < ni else 2.0
            ao = (o + 0.5) / no if o < no else 2.0
            if ao <= ai:
                f.append([inner + i % ni, outer + o, outer + (o + 1) % no])
                o += 1
            else:
                f.append([inner + i, outer + o % no, inner + (i + 1) % ni])
                i += 1
    return np.array(v), np.array(f, dtype=np.int64)


def slab(radius: float, segments: int, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed disk-shaped slab (a short cylinder with caps): the Cusick test's support disk."""
    v = [(0.0, 0.0, z0), (0.0, 0.0, z1)]
    for z in (z0, z1):
        for m in range(segments):
            a = 2 * math.pi * m / segments
            v.append((radius * math.cos(a), radius * math.sin(a), z))
    f = []
    b, t = 2, 2 + segments
    for m in range(segments):
        n = (m + 1) % segments
        f.append([0, b + n, b + m])  # bottom cap, facing down
        f.append([1, t + m, t + n])  # top cap, facing up
        f.append([b + m, b + n, t + n])  # side
        f.append([b + m, t + n, t + m])
    return np.array(v), np.array(f, dtype=np.int64)


# --- scenes ------------------------------------------------------------------------------------------


MATERIAL = """
[[energy]]
kind = "stvk"
young = {young}
poisson = {poisson}
thickness = {thickness}

[[energy]]
kind = "hinge"
young = {young}
poisson = {poisson}
thickness = {thickness}
"""


def cloth_scene(mesh: str, density: float, obstacles: str, solve: str, *, gravity=(0.0, 0.0, -G),
                drag: float = 0.0, material: dict | None = None, output: str = "") -> str:
    m = material or {"young": 1e5, "poisson": 0.3, "thickness": 1e-3}
    return f"""
[mesh]
{mesh}
[mass]
density = {density}
{MATERIAL.format(**m)}
{obstacles}
[load]
gravity = [{gravity[0]!r}, {gravity[1]!r}, {gravity[2]!r}]
drag = {drag}
{solve}
{output}
"""


def run(text: str, files: dict | None = None) -> drapeval.Result:
    """Runs a scene (TOML text) in a fresh folder holding `files` (name -> (vertices, triangles))."""
    out = Path(tempfile.mkdtemp(prefix="case11_"))
    for name, (v, f) in (files or {}).items():
        write_obj(out / name, v, f)
    return drapeval.run_scene(text, out=out)


def contact_record(r: drapeval.Result) -> dict:
    """summary.json's contact record."""
    return r.summary["contact"]


# --- mechanics: resting contact, incline, sphere -------------------------------------------------------


def resting_contact(cells: int = 8, duration: float = 3.0) -> dict:
    """A free 0.5 m cloth dropped from 2 cm onto the plane z = 0, heavily dragged, run to rest: the contact
    forces (final.vtu's `contact-force`) against its weight, and the smallest distance reached."""
    density = 0.2
    text = cloth_scene(
        f"grid = {{ size = [0.5, 0.5], cells = [{cells}, {cells}], origin = [-0.25, -0.25, 0.02] }}",
        density,
        '[[obstacle]]\nkind = "plane"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\n[contact]\ndistance = 1e-3\n'
        'thickness = 1e-4\n',
        f'[solve]\nkind = "backward-euler"\ndt = 0.01\nduration = {duration}\n',
        drag=0.05,
        output='[output]\nevery = 100\nfields = ["displacement", "velocity", "contact-force"]\n',
    )
    r = run(text)
    mesh = drapeval.read_vtu(r.out / "run" / "final.vtu")
    force = np.asarray(mesh.point_data["contact-force"])
    weight = density * 0.5 * 0.5 * G
    speed = float(np.abs(np.asarray(mesh.point_data["velocity"])).max())
    return {
        "weight": weight,
        "lift": float(force[:, 2].sum()),
        "sideways": float(np.abs(force[:, :2].sum(axis=0)).max()),
        "relative_error": abs(force[:, 2].sum() - weight) / weight,
        "min_distance": contact_record(r)["min_distance"],
        "thickness": 1e-4,
        "speed": speed,
        "lowest": float(r.points[:, 2].min()),
        "iterations_mean": r.summary["newton"]["iterations_mean"],
    }


def incline(theta: float, mu: float, eps_v: float = 1e-3, steps: int = 300, dt: float = 1e-3) -> dict:
    """A 0.2 m cloth on the plane z = 0 with gravity tilted by `theta` about y (the slope runs along +x),
    Coulomb friction `mu`: its mean velocity along the slope over the run (from the frames), the
    acceleration fitted over the second half, and the creep bound."""
    text = cloth_scene(
        "grid = { size = [0.2, 0.2], cells = [4, 4], origin = [0.0, 0.0, 5e-4] }",
        0.2,
        f'[[obstacle]]\nkind = "plane"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\nfriction = {mu}\n'
        f"[contact]\ndistance = 1e-3\nfriction_velocity = {eps_v}\n",
        f'[solve]\nkind = "backward-euler"\ndt = {dt}\nsteps = {steps}\n',
        gravity=(G * math.sin(theta), 0.0, -G * math.cos(theta)),
        material={"young": 1e6, "poisson": 0.3, "thickness": 1e-3},
        output='[output]\nevery = 10\nfields = ["displacement", "velocity"]\n',
    )
    r = run(text)
    times, speeds = [], []
    for frame in r.summary["frames"]:
        m = drapeval.read_vtu(r.out / "run" / frame["file"])
        times.append(frame["time"])
        speeds.append(float(np.asarray(m.point_data["velocity"])[:, 0].mean()))
    times, speeds = np.array(times), np.array(speeds)
    late = times >= times[-1] / 2
    accel = float(np.polyfit(times[late], speeds[late], 1)[0])
    return {
        "theta": theta,
        "mu": mu,
        "eps_v": eps_v,
        "times": times,
        "speeds": speeds,
        "acceleration": accel,
        "expected_acceleration": G * (math.sin(theta) - mu * math.cos(theta)),
        "final_speed": float(speeds[-1]),
        "creep_bound": eps_v * (1.0 - math.sqrt(max(0.0, 1.0 - math.tan(theta) / mu))),
        "min_distance": contact_record(r)["min_distance"],
    }


def sphere_drop(cells: int = 24, duration: float = 2.0, dt: float = 1.0 / 60.0) -> dict:
    """A 1 m cloth dropped from 5 cm above a 0.25 m sphere: the smallest vertex-sphere distance over the
    frames and over every accepted iterate, the final kinetic energy against the energy released."""
    radius = 0.25
    text = cloth_scene(
        f"grid = {{ size = [1.0, 1.0], cells = [{cells}, {cells}], origin = [-0.5, -0.5, {radius + 0.05}] }}",
        0.2,
        f'[[obstacle]]\nkind = "sphere"\ncentre = [0, 0, 0]\nradius = {radius}\n[contact]\ndistance = 1e-3\n',
        f'[solve]\nkind = "backward-euler"\ndt = {dt!r}\nduration = {duration}\n',
        drag=0.002,
        output='[output]\nevery = 10\nfields = ["displacement", "velocity"]\n',
    )
    r = run(text)
    gaps, kinetic = [], []
    masses = None
    for frame in r.summary["frames"]:
        m = drapeval.read_vtu(r.out / "run" / frame["file"])
        x = np.asarray(m.points)
        gaps.append(float((np.linalg.norm(x, axis=1) - radius).min()))
        v = np.asarray(m.point_data["velocity"])
        kinetic.append(float((v * v).sum()))
    return {
        "frame_min_gap": min(gaps),
        "frame_gaps": np.array(gaps),
        "kinetic_proxy": np.array(kinetic),
        "min_distance": contact_record(r)["min_distance"],
        "summary": r.summary,
        "points": r.points,
        "triangles": r.triangles,
    }


def rotating_sphere(cells: int = 16, dt: float = 0.04, spin: float = math.pi, t_spin: float = 1.0,
                    duration: float = 3.0, mu: float = 0.4) -> dict:
    """C-IPC's cloth on a rotating sphere: a 1 m cloth settles on a 0.3 m sphere, which starts turning
    about its vertical axis at `spin` rad/s at `t_spin` (a second obstacle entry would be needed to
    switch; here the sphere turns from t = 0 and the cloth is dropped onto it). The cloth's mean rotation
    angle about z against the sphere's."""
    radius = 0.3
    text = cloth_scene(
        f"grid = {{ size = [1.0, 1.0], cells = [{cells}, {cells}], origin = [-0.5, -0.5, {radius + 0.01}] }}",
        0.2,
        f'[[obstacle]]\nkind = "sphere"\ncentre = [0, 0, 0]\nradius = {radius}\nfriction = {mu}\n'
        f"rotate = {{ axis = [0, 0, 1], centre = [0, 0, 0], angular_velocity = {spin!r} }}\n"
        "[contact]\ndistance = 1e-3\n",
        f'[solve]\nkind = "backward-euler"\ndt = {dt!r}\nduration = {duration}\n',
        drag=0.002,
        output='[output]\nevery = 5\nfields = ["displacement", "velocity"]\n',
    )
    r = run(text)
    rest = r.rest
    angles, times = [], []
    for frame in r.summary["frames"]:
        m = drapeval.read_vtu(r.out / "run" / frame["file"])
        x = np.asarray(m.points)
        # the mean angle turned about z by the vertices near the top of the sphere
        near = np.hypot(rest[:, 0], rest[:, 1]) < 0.15
        a0 = np.arctan2(rest[near, 1], rest[near, 0])
        a1 = np.arctan2(x[near, 1], x[near, 0])
        # the circular mean (a plain mean of wrapped angles jumps as vertices wrap past pi one by one)
        angles.append(float(np.angle(np.mean(np.exp(1j * (a1 - a0))))))
        times.append(frame["time"])
    return {"times": np.array(times), "cloth_angle": np.unwrap(angles), "sphere_angle": spin * np.array(times),
            "min_distance": contact_record(r)["min_distance"], "summary": r.summary}


# --- mesh obstacles: a table, the Cusick drape test, a fast obstacle ------------------------------------


def box(a: float, b: float, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed box [-a, a] x [-b, b] x [z0, z1], 12 triangles facing out."""
    v = np.array([[x, y, z] for z in (z0, z1) for x, y in ((-a, -b), (a, -b), (a, b), (-a, b))], dtype=float)
    f = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5],
                  [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]], dtype=np.int64)
    return v, f


def inside_box(x: np.ndarray, a: float, b: float, z0: float, z1: float) -> np.ndarray:
    return (np.abs(x[:, 0]) < a) & (np.abs(x[:, 1]) < b) & (x[:, 2] > z0) & (x[:, 2] < z1)


def table(cells: int = 20, duration: float = 1.5, dt: float = 1.0 / 60.0, mu: float = 0.3) -> dict:
    """A 1 m tablecloth dropped from 2 cm onto a 0.6 m x 0.6 m table top (a box from an OBJ, a mesh
    obstacle), friction `mu`: it settles on the top and hangs over the edges. The vertices inside the box
    at any frame (must be none), the smallest distance reached, the part of the cloth below the top."""
    a, z1 = 0.3, 0.0
    text = cloth_scene(
        f"grid = {{ size = [1.0, 1.0], cells = [{cells}, {cells}], origin = [-0.5, -0.5, 0.02] }}",
        0.2,
        f'[[obstacle]]\nkind = "mesh"\nobj = "table.obj"\nfriction = {mu}\n[contact]\ndistance = 1e-3\n',
        f'[solve]\nkind = "backward-euler"\ndt = {dt!r}\nduration = {duration}\n',
        drag=0.002,
        output='[output]\nevery = 10\nfields = ["displacement", "velocity"]\n',
    )
    r = run(text, {"table.obj": box(a, a, -0.5, z1)})
    inside = 0
    for frame in r.summary["frames"]:
        x = np.asarray(drapeval.read_vtu(r.out / "run" / frame["file"]).points)
        inside = max(inside, int(inside_box(x, a, a, -0.5, z1).sum()))
    return {
        "inside": inside,
        "min_distance": contact_record(r)["min_distance"],
        "hanging": float((r.points[:, 2] < -0.05).mean()),
        "summary": r.summary,
        "points": r.points,
        "triangles": r.triangles,
    }


CIPC_MATERIALS = {
    # C-IPC's cloth materials (density kg/m^3, thickness m, E Pa, nu), ../shared/notes/contact.md
    "cotton": (473.0, 0.318e-3, 0.821e6, 0.243),
    "wool": (413.0, 0.568e-3, 0.170e6, 0.277),
    "wool-lycra": (543.0, 0.328e-3, 0.076e6, 0.071),
    "polyester": (653.0, 0.252e-3, 0.478e6, 0.381),
}


def shadow_area(x: np.ndarray, tris: np.ndarray, extent: float, n: int = 600) -> float:
    """The area (m^2) of the cloth's shadow on the xy plane: the union of its projected triangles,
    rasterised on an n x n grid over [-extent, extent]^2 (cell centres)."""
    c = (np.arange(n) + 0.5) / n * 2 * extent - extent
    px, py = np.meshgrid(c, c)
    covered = np.zeros(px.shape, dtype=bool)
    cell = (2 * extent / n) ** 2
    for a, b, d in tris:
        ax, ay = x[a, :2]
        bx, by = x[b, :2]
        dx, dy = x[d, :2]
        lo_x, hi_x = min(ax, bx, dx), max(ax, bx, dx)
        lo_y, hi_y = min(ay, by, dy), max(ay, by, dy)
        i0, i1 = np.searchsorted(c, [lo_x, hi_x])
        j0, j1 = np.searchsorted(c, [lo_y, hi_y])
        if i1 <= i0 or j1 <= j0:
            continue
        sx, sy = px[j0:j1, i0:i1], py[j0:j1, i0:i1]
        det = (by - dy) * (ax - dx) + (dx - bx) * (ay - dy)
        if det == 0:
            continue
        l1 = ((by - dy) * (sx - dx) + (dx - bx) * (sy - dy)) / det
        l2 = ((dy - ay) * (sx - dx) + (ax - dx) * (sy - dy)) / det
        inside = (l1 >= 0) & (l2 >= 0) & (l1 + l2 <= 1)
        covered[j0:j1, i0:i1] |= inside
    return float(covered.sum() * cell)


def node_count(x: np.ndarray, boundary: np.ndarray, bins: int = 360) -> int:
    """The number of nodes (folds) of a draped specimen: local maxima of the boundary's radial distance
    as a function of the angle about z, after a light circular smoothing."""
    ang = np.arctan2(x[boundary, 1], x[boundary, 0])
    rad = np.hypot(x[boundary, 0], x[boundary, 1])
    k = ((ang + math.pi) / (2 * math.pi) * bins).astype(int) % bins
    prof = np.full(bins, np.nan)
    for b in range(bins):
        sel = rad[k == b]
        if sel.size:
            prof[b] = sel.max()
    good = ~np.isnan(prof)
    idx = np.arange(bins)
    prof = np.interp(idx, idx[good], prof[good], period=bins)
    w = max(1, bins // 72)
    kernel = np.ones(2 * w + 1) / (2 * w + 1)
    smooth = np.convolve(np.r_[prof[-w:], prof, prof[:w]], kernel, mode="valid")
    amp = smooth.max() - smooth.min()
    peaks = 0
    for i in range(bins):
        if smooth[i] > smooth[i - 1] and smooth[i] >= smooth[(i + 1) % bins]:
            # a node stands out of the two valleys around it by a tenth of the profile's range
            left = smooth[(i - bins // 8):i] if i >= bins // 8 else np.r_[smooth[i - bins // 8:], smooth[:i]]
            right = smooth[i + 1:i + 1 + bins // 8]
            if right.size < bins // 8:
                right = np.r_[right, smooth[: bins // 8 - right.size]]
            if smooth[i] - max(left.min(), right.min()) > 0.1 * amp:
                peaks += 1
    return peaks


def cusick(material: str, rings: int = 14, duration: float = 2.0, dt: float = 1.0 / 100.0,
           specimen: float = 0.30, support: float = 0.18, mu: float = 0.3, bending: str = "hinge") -> dict:
    """The Cusick drape test: a circular specimen (diameter `specimen`) laid on a support disk (diameter
    `support`, a mesh obstacle) and left to drape under gravity; drape coefficient DC = (A_shadow -
    A_disk) / (A_specimen - A_disk) and the node count. The specimen starts flat 1 mm above the disk with a
    seeded random out-of-plane perturbation of 0.1 mm, which picks the folds' positions. `bending` is the
    bending term's kind (`"hinge"`, or `"midedge-bending"`, which converges under refinement)."""
    rho, h, young, nu = CIPC_MATERIALS[material]
    v, f = disk(specimen / 2, rings)
    rng = np.random.default_rng(7)
    v = v + np.c_[np.zeros((len(v), 2)), 1e-3 + 1e-4 * rng.standard_normal(len(v))]
    sv, sf = slab(support / 2, 72, -0.05, 0.0)
    text = cloth_scene(
        'obj = "specimen.obj"',
        rho * h,
        f'[[obstacle]]\nkind = "mesh"\nobj = "support.obj"\nfriction = {mu}\n'
        "[contact]\ndistance = 5e-4\n",
        f'[solve]\nkind = "backward-euler"\ndt = {dt!r}\nduration = {duration}\n',
        drag=1e-4,
        material={"young": young, "poisson": nu, "thickness": h},
        output='[output]\nevery = 50\nfields = ["displacement"]\n',
    )
    text = text.replace('kind = "hinge"', f'kind = "{bending}"')
    r = run(text, {"specimen.obj": (v, f), "support.obj": (sv, sf)})
    x = r.points
    a_shadow = shadow_area(x, r.triangles, specimen / 2 * 1.05)
    a_disk = math.pi * (support / 2) ** 2
    a_spec = math.pi * (specimen / 2) ** 2
    outer = np.arange(len(v) - 6 * rings, len(v))
    return {
        "material": material,
        "bending": bending,
        "rings": rings,
        "drape_coefficient": (a_shadow - a_disk) / (a_spec - a_disk),
        "nodes": node_count(x, outer),
        "min_distance": contact_record(r)["min_distance"],
        "vertices": len(v),
        "iterations_mean": r.summary["newton"]["iterations_mean"],
        "unconverged": r.summary["newton"]["unconverged_steps"],
        "wall": r.summary["timing"]["total"],
        "points": x,
        "triangles": r.triangles,
    }


def fast_obstacle(speed: float = 10.0, dt: float = 1e-3, steps: int = 60, cells: int = 12) -> dict:
    """A 0.4 m plate (a mesh obstacle) crossing a free cloth's plane at `speed` m/s, `speed dt` m a step
    (ten activation distances at 10 m/s and 1 ms): the cloth is swept along and never tunnels. The cloth
    lies in the xz plane (y = 0), the plate moves along +y from y = -5 cm through it. At every frame no
    cloth edge may pass through a plate triangle (an exact segment-triangle test), and the middle of the
    cloth over the plate must be ahead of it."""
    pv, pf = grid(4, 0.4)
    pv = pv[:, [0, 2, 1]] + np.array([0.3, -0.05, 0.3])  # a vertical plate in the xz plane, y = -0.05
    text = cloth_scene(
        f'grid = {{ size = [1.0, 1.0], cells = [{cells}, {cells}], plane = "xz" }}',
        0.2,
        f'[[obstacle]]\nkind = "mesh"\nobj = "plate.obj"\nvelocity = [0.0, {speed!r}, 0.0]\n'
        "[contact]\ndistance = 1e-3\n",
        f'[solve]\nkind = "backward-euler"\ndt = {dt!r}\nsteps = {steps}\n',
        gravity=(0.0, 0.0, -G),
        output='[output]\nevery = 5\nfields = ["displacement"]\n',
    )
    r = run(text, {"plate.obj": (pv, pf)})
    per_frame = []
    edges = np.unique(np.sort(np.r_[r.triangles[:, [0, 1]], r.triangles[:, [1, 2]], r.triangles[:, [2, 0]]],
                              axis=1), axis=0)
    for frame in r.summary["frames"]:
        x = np.asarray(drapeval.read_vtu(r.out / "run" / frame["file"]).points)
        shift = np.array([0.0, speed * frame["time"], 0.0])
        through = segments_through_triangles(x[edges[:, 0]], x[edges[:, 1]], pv[pf] + shift)
        mid = (x[:, 0] > 0.4) & (x[:, 0] < 0.6) & (x[:, 2] > 0.4) & (x[:, 2] < 0.6)
        per_frame.append((frame["step"], through, int((mid & (x[:, 1] < -0.05 + shift[1])).sum())))
    per_frame = np.array(per_frame)
    return {"behind": int(per_frame[:, 2].max()), "crossings": int(per_frame[:, 1].max()),
            "per_frame": per_frame, "min_distance": contact_record(r)["min_distance"], "summary": r.summary,
            "travel": speed * steps * dt, "points": r.points}


def segments_through_triangles(p: np.ndarray, q: np.ndarray, tris: np.ndarray) -> int:
    """How many segments p_i q_i pass through any of the triangles `tris` (k, 3, 3): the segment's ends on
    opposite sides of the triangle's plane (signed volumes) and the line through it inside the triangle
    (all three edge volumes of one sign). Touching counts as passing."""

    def vol(a, b, c, d):
        return np.einsum("...i,...i->...", np.cross(b - a, c - a), d - a)

    hit = np.zeros(len(p), dtype=bool)
    for t in tris:
        sp, sq = vol(t[0], t[1], t[2], p), vol(t[0], t[1], t[2], q)
        straddle = sp * sq <= 0
        s = [vol(p, q, t[i], t[(i + 1) % 3]) for i in range(3)]
        inside = ((s[0] >= 0) & (s[1] >= 0) & (s[2] >= 0)) | ((s[0] <= 0) & (s[1] <= 0) & (s[2] <= 0))
        hit |= straddle & inside & ~((sp == 0) & (sq == 0))
    return int(hit.sum())


# --- against ipctk 1.6.1: the barrier, the step bound, friction ------------------------------------------


DHAT = 0.1
"""The activation distance of the comparisons (m), against meshes of size 0.5-1 m: many pairs active."""
KAPPA = 7.5
"""A fixed barrier stiffness for the comparisons (ipctk's `BarrierPotential(dhat, kappa)`)."""


def _obstacle_surface(rng, flat: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A 1 m, 3 x 3 obstacle grid with random bumps of up to 5 cm (or flat)."""
    v, f = grid(3, 1.0)
    if not flat:
        v[:, 2] = 0.05 * rng.uniform(-1, 1, len(v))
    return v, f


def _cloth_over(rng, thickness: float, parallel: bool) -> tuple[np.ndarray, np.ndarray]:
    """A 0.5 m, 2 x 2 cloth grid over the obstacle, turned and tilted at random (or within about a
    degree of the flat obstacle's edges, for nearly parallel, mollified edge pairs), 6-14 cm above it, each
    vertex jiggled by 1 cm."""
    v, f = grid(2, 0.5)
    v -= np.array([0.25, 0.25, 0.0])
    a = rng.uniform(-0.02, 0.02) if parallel else rng.uniform(0, 2 * math.pi)
    tilt = rng.uniform(-0.02, 0.02) if parallel else rng.uniform(-0.3, 0.3)
    rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, math.cos(tilt), -math.sin(tilt)], [0, math.sin(tilt), math.cos(tilt)]])
    v = v @ (rx @ rz).T
    v += np.array([rng.uniform(0.3, 0.7), rng.uniform(0.3, 0.7), thickness + rng.uniform(0.06, 0.14)])
    if not parallel:
        v += 0.01 * rng.uniform(-1, 1, v.shape)
    return v, f


def _contact_scene(thickness: float, projection: str = "none", mu: float = 0.0) -> str:
    return f"""
[mesh]
obj = "cloth.obj"
[mass]
density = 0.1
[[obstacle]]
kind = "mesh"
obj = "obstacle.obj"
friction = {mu}
[contact]
distance = {DHAT}
thickness = {thickness}
stiffness = {KAPPA}
projection = "{projection}"
friction_velocity = 1e-2
[solve]
kind = "backward-euler"
dt = 0.01
steps = 1
"""


def _ipctk_mesh(ipctk, xc, fc, vo, fo, lift: float):
    """ipctk's collision mesh of the cloth (rest positions `xc` lifted by `lift`, as drape's scene has them)
    and the obstacle, filtered to cloth-obstacle pairs, and the stacked positions."""
    nc = len(xc)
    rest = np.vstack([xc + np.array([0, 0, lift]), vo])
    faces = np.vstack([fc, fo + nc])
    mesh = ipctk.CollisionMesh(rest, ipctk.edges(faces), faces)
    mesh.can_collide = lambda i, j: (i < nc) != (j < nc)
    return mesh, np.vstack([xc, vo])


def barrier_vs_ipctk(configurations: int = 60, seed: int = 11, thickness: float = 0.0) -> dict:
    """drape's contact energy, gradient and exact Hessian (with respect to the cloth) against ipctk's
    `BarrierPotential` on random cloth-over-obstacle configurations: the largest relative errors and the
    collision kinds ipctk found (point-point, point-edge, edge-edge plain and mollified, point-triangle)."""
    import drape
    import ipctk

    ipctk.set_logger_level(ipctk.LoggerLevel.error)
    rng = np.random.default_rng(seed)
    worst = {"energy": 0.0, "gradient": 0.0, "hessian": 0.0}
    kinds = {"vertex-vertex": 0, "edge-vertex": 0, "edge-edge": 0, "edge-edge mollified": 0, "face-vertex": 0}
    checked = 0
    lift = 10.0
    for c in range(configurations):
        parallel = c % 5 == 0
        vo, fo = _obstacle_surface(rng, flat=parallel)
        xc, fc = _cloth_over(rng, thickness, parallel=parallel)
        folder = Path(tempfile.mkdtemp(prefix="case11_ipctk_"))
        write_obj(folder / "cloth.obj", xc + np.array([0, 0, lift]), fc)
        write_obj(folder / "obstacle.obj", vo, fo)
        model = drape.Scene.from_str(_contact_scene(thickness), base_dir=str(folder)).model()
        mesh, V = _ipctk_mesh(ipctk, xc, fc, vo, fo, lift)
        C = ipctk.NormalCollisions()
        C.build(mesh, V, DHAT, thickness)
        if len(C) == 0 or C.compute_minimum_distance(mesh, V) <= thickness**2:
            continue
        B = ipctk.BarrierPotential(DHAT, KAPPA)
        n3 = 3 * len(xc)
        e_ref = B(C, mesh, V)
        g_ref = B.gradient(C, mesh, V)[:n3]
        h_ref = B.hessian(C, mesh, V, ipctk.PSDProjectionMethod.NONE).toarray()[:n3, :n3]
        e = model.energy(xc, term="contact")
        g = model.gradient(xc, term="contact")
        h = model.hessian(xc, term="contact").toarray()
        worst["energy"] = max(worst["energy"], abs(e - e_ref) / abs(e_ref))
        worst["gradient"] = max(worst["gradient"], np.linalg.norm(g - g_ref) / np.linalg.norm(g_ref))
        worst["hessian"] = max(worst["hessian"], np.linalg.norm(h - h_ref) / np.linalg.norm(h_ref))
        kinds["vertex-vertex"] += len(C.vv_collisions)
        kinds["edge-vertex"] += len(C.ev_collisions)
        kinds["face-vertex"] += len(C.fv_collisions)
        for ee in C.ee_collisions:
            a, b = ee.vertex_ids(mesh.edges, mesh.faces)[:2], ee.vertex_ids(mesh.edges, mesh.faces)[2:]
            cross = np.linalg.norm(np.cross(V[a[1]] - V[a[0]], V[b[1]] - V[b[0]])) ** 2
            kinds["edge-edge mollified" if cross < ee.eps_x else "edge-edge"] += 1
        checked += 1
    return {"worst": worst, "kinds": kinds, "checked": checked, "thickness": thickness}


def _min_distance(ipctk, mesh, V, reach: float = 0.5) -> float:
    """The smallest Euclidean distance (m) between the cloth and the obstacle at positions `V` (every pair
    within `reach`, which covers both small meshes whole)."""
    C = ipctk.NormalCollisions()
    C.build(mesh, V, reach)
    return math.sqrt(C.compute_minimum_distance(mesh, V)) if len(C) else math.inf


def step_bound_vs_ipctk(trajectories: int = 40, seed: int = 12, thickness: float = 0.0,
                        samples: int = 100) -> dict:
    """drape's CCD step bound (`Model.step_bound`) against ipctk's collision-free step size with Tight
    Inclusion CCD (`compute_collision_free_stepsize`) and with additive CCD, on random cloth motions into
    the obstacle, and against the Euclidean distance itself, sampled along the motion up to drape's bound
    with ipctk's distance functions.

    Without thickness drape's bound never exceeds Tight Inclusion's (a time of impact, no margin). With a
    thickness it may: Tight Inclusion's minimum separation is a box of half-width `thickness` in each
    coordinate (an infinity-norm distance), which a pair enters while its Euclidean distance is still up to
    sqrt(3) `thickness`, so its time is early; the returned `ti_early_gap` is the Euclidean gap (distance
    minus thickness) at Tight Inclusion's time in those cases. The guarantee drape gives is checked
    directly: the sampled distance before its bound stays above the thickness, by at least about
    `1 - eta` (a tenth) of the starting gap."""
    import drape
    import ipctk

    ipctk.set_logger_level(ipctk.LoggerLevel.error)
    rng = np.random.default_rng(seed)
    rows, margins, early = [], [], []
    lift = 10.0
    for _ in range(trajectories):
        vo, fo = _obstacle_surface(rng)
        xc, fc = _cloth_over(rng, thickness, parallel=False)
        folder = Path(tempfile.mkdtemp(prefix="case11_ccd_"))
        write_obj(folder / "cloth.obj", xc + np.array([0, 0, lift]), fc)
        write_obj(folder / "obstacle.obj", vo, fo)
        model = drape.Scene.from_str(_contact_scene(thickness), base_dir=str(folder)).model()
        mesh, V0 = _ipctk_mesh(ipctk, xc, fc, vo, fo, lift)
        d0 = _min_distance(ipctk, mesh, V0)
        if ipctk.has_intersections(mesh, V0) or not d0 > thickness:
            continue  # a start the scene would refuse
        # a motion down through the obstacle with a random twist and shear
        dx = np.array([0.0, 0.0, -0.3]) + 0.1 * rng.uniform(-1, 1, xc.shape)
        V1 = np.vstack([xc + dx, vo])
        t_drape = model.step_bound(xc, dx)
        t_ti = ipctk.compute_collision_free_stepsize(mesh, V0, V1, thickness, None, ipctk.TightInclusionCCD())
        t_add = ipctk.compute_collision_free_stepsize(mesh, V0, V1, thickness, None, ipctk.AdditiveCCD())
        rows.append((t_drape, t_ti, t_add))
        at = lambda t: np.vstack([xc + t * dx, vo])  # noqa: E731
        sampled = min(_min_distance(ipctk, mesh, at(t)) for t in np.linspace(0.0, t_drape, samples + 1))
        margins.append((sampled - thickness) / (d0 - thickness))
        if t_drape > t_ti:
            early.append(_min_distance(ipctk, mesh, at(t_ti)) - thickness)
    t = np.array(rows)
    return {
        "trajectories": len(t),
        "bounds": t,
        "above_tight_inclusion": int(np.sum(t[:, 0] > t[:, 1])),
        "ti_early_gap": np.array(early),
        "largest_ratio_to_tight_inclusion": float(np.max(t[:, 0] / t[:, 1])),
        "ratio_to_additive": (float(np.min(t[:, 0] / t[:, 2])), float(np.max(t[:, 0] / t[:, 2]))),
        "smallest_margin": float(min(margins)),
    }


def friction_vs_ipctk(configurations: int = 30, seed: int = 13, mu: float = 0.4, dt: float = 0.01) -> dict:
    """drape's lagged friction against ipctk's `FrictionPotential` on the same lagged data: both lag at a
    configuration `x0` (normal forces from the barrier at fixed kappa, tangent bases, closest points); then
    at end positions `x1 = x0 + dt v` drape's friction term is `dt D(v)`, its gradient in `x1` ipctk's
    gradient in `v`, its Hessian ipctk's divided by `dt`."""
    import drape
    import ipctk

    ipctk.set_logger_level(ipctk.LoggerLevel.error)
    rng = np.random.default_rng(seed)
    eps_v = 1e-2
    worst = {"energy": 0.0, "gradient": 0.0, "hessian": 0.0}
    checked = 0
    lift = 10.0
    for _ in range(configurations):
        vo, fo = _obstacle_surface(rng)
        xc, fc = _cloth_over(rng, 0.0, parallel=False)
        folder = Path(tempfile.mkdtemp(prefix="case11_friction_"))
        write_obj(folder / "cloth.obj", xc + np.array([0, 0, lift]), fc)
        write_obj(folder / "obstacle.obj", vo, fo)
        model = drape.Scene.from_str(_contact_scene(0.0, mu=mu), base_dir=str(folder)).model()
        mesh, V0 = _ipctk_mesh(ipctk, xc, fc, vo, fo, lift)
        C = ipctk.NormalCollisions()
        C.build(mesh, V0, DHAT)
        if len(C) == 0:
            continue
        B = ipctk.BarrierPotential(DHAT, KAPPA)
        TC = ipctk.TangentialCollisions()
        TC.build(mesh, V0, C, B, mu)
        D = ipctk.FrictionPotential(eps_v)
        # slips from far below eps_v (static) to far above (kinetic)
        v = np.exp(rng.uniform(math.log(1e-4), math.log(1.0))) * rng.standard_normal(xc.shape)
        vel = np.vstack([v, np.zeros_like(vo)])
        n3 = 3 * len(xc)
        e_ref = D(TC, mesh, vel)
        g_ref = D.gradient(TC, mesh, vel)[:n3]
        h_ref = D.hessian(TC, mesh, vel, ipctk.PSDProjectionMethod.NONE).toarray()[:n3, :n3]
        model.begin_step(xc, dt)
        x1 = xc + dt * v
        e = model.energy(x1, term="friction") / dt
        g = model.gradient(x1, term="friction")
        h = model.hessian(x1, term="friction").toarray() * dt
        worst["energy"] = max(worst["energy"], abs(e - e_ref) / abs(e_ref))
        worst["gradient"] = max(worst["gradient"], np.linalg.norm(g - g_ref) / np.linalg.norm(g_ref))
        worst["hessian"] = max(worst["hessian"], np.linalg.norm(h - h_ref) / np.linalg.norm(h_ref))
        checked += 1
    return {"worst": worst, "checked": checked}
