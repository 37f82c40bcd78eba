"""A garment with UV seams, from another tool into drape and back out to another tool.

``validation/scenes/seamed_skirt.obj`` was written by libigl 2.6.3 (``igl.writeOBJ``, per-corner ``f v/vt``)
by ``validation/scenes/make_seamed_obj.py``: a tube of two flat panels stitched along two seams, whose 14
seam vertices each have one UV in the front panel's triangles and another in the back panel's. Neither
meshio 5.3 nor trimesh 5.2 can *write* per-corner ``vt`` indices (both write one ``vt`` per ``v``), which is
why libigl wrote the fixture; trimesh *reads* them (splitting each seam vertex in two, its one-UV-per-vertex
model), and that is the independent reader used here.

Checked: drape reads the file as one connected mesh (112 vertices, seams not split) with every triangle's
corner UVs exactly those in the file (parsed here by a few lines of Python); drape's writer
(``write_samples --copy-obj``) writes per-corner ``f v/vt`` indices with each distinct UV once; trimesh
reads drape's file with the same per-corner UVs; and drape reads its own file back bit for bit. meshio
5.3 cannot read a seamed OBJ at all (its reader keeps ``vt`` as point data and fails when their count
differs from the points'), so it is not used for seams.
"""

from pathlib import Path

import numpy as np
import pytest

from test_meshio_roundtrip import cargo_example

REPO = Path(__file__).resolve().parents[2]
FIXTURE = REPO / "validation" / "scenes" / "seamed_skirt.obj"


def parse_obj_corners(path):
    """Positions, 0-based triangles and per-corner UVs (m, 3, 2) of a triangle OBJ with ``v/vt`` corners."""
    v, vt, f, ft = [], [], [], []
    for line in Path(path).read_text().splitlines():
        tok = line.split("#", 1)[0].split()
        if not tok:
            continue
        if tok[0] == "v":
            v.append([float(t) for t in tok[1:4]])
        elif tok[0] == "vt":
            vt.append([float(t) for t in tok[1:3]])
        elif tok[0] == "f":
            corners = [c.split("/") for c in tok[1:]]
            assert len(corners) == 3
            f.append([int(c[0]) - 1 for c in corners])
            ft.append([int(c[1]) - 1 for c in corners])
    vt = np.array(vt)
    return np.array(v), np.array(f), vt[np.array(ft)]


def parse_listing(text):
    """write_samples --read-obj: header, positions, triangles, per-corner UVs (m, 3, 2)."""
    lines = text.splitlines()
    head = dict(line.split(" ", 1) for line in lines[:4])
    v = np.array([[float(t) for t in l.split()[1:]] for l in lines if l.startswith("v ")])
    f = np.array([[int(t) for t in l.split()[1:]] for l in lines if l.startswith("f ")])
    ft = np.array([[float(t) for t in l.split()[1:]] for l in lines if l.startswith("ft ")]).reshape(-1, 3, 2)
    return head, v, f, ft


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def test_drape_reads_the_libigl_seamed_skirt_as_one_mesh_with_per_corner_uv():
    head, v, f, ft = parse_listing(cargo_example("--read-obj", FIXTURE))
    assert head["uv"] == "yes" and head["seams"] == "yes"
    pv, pf, puv = parse_obj_corners(FIXTURE)
    assert int(head["vertices"]) == len(pv) == 112, "seam vertices are not split"
    assert np.array_equal(f, pf)
    assert np.array_equal(bits(v), bits(pv))
    assert np.array_equal(bits(ft), bits(puv)), "each triangle has its own corners' UVs"
    # the seam: some vertex has two different UVs
    per_vertex = {}
    for tri, uvs in zip(f, ft):
        for vert, uv in zip(tri, uvs):
            per_vertex.setdefault(int(vert), set()).add(tuple(uv))
    assert sum(len(s) == 2 for s in per_vertex.values()) == 14


def test_a_drape_written_seamed_obj_reads_back_in_trimesh_and_in_drape(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    out = tmp_path / "skirt_by_drape.obj"
    cargo_example("--copy-obj", FIXTURE, out)
    text = out.read_text()
    faces = [l for l in text.splitlines() if l.startswith("f ")]
    vts = [l for l in text.splitlines() if l.startswith("vt ")]
    assert len(faces) == 192 and len(vts) == 126, "per-corner vt, each distinct UV once"
    assert any(a.split("/")[0] != a.split("/")[1] for l in faces for a in l.split()[1:]), "v/vt indices differ"

    _, _, want = parse_obj_corners(FIXTURE)
    pv, pf, got = parse_obj_corners(out)
    assert np.array_equal(bits(got), bits(want))

    # trimesh, an independent reader: same triangles (as positions) and the same UV at every corner.
    tm = trimesh.load(out, process=False)
    assert len(tm.faces) == 192
    assert len(tm.vertices) == 112 + 14, "trimesh splits each seam vertex in two"
    assert np.allclose(np.asarray(tm.vertices)[tm.faces], pv[pf], rtol=0, atol=1e-12)
    assert np.allclose(np.asarray(tm.visual.uv)[tm.faces], want, rtol=0, atol=1e-12)

    # and drape reads its own file back bit for bit
    _, v2, f2, ft2 = parse_listing(cargo_example("--read-obj", out))
    assert np.array_equal(f2, pf) and np.array_equal(bits(v2), bits(pv))
    assert np.array_equal(bits(ft2), bits(want))
