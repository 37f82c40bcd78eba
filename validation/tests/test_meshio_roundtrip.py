"""drape's mesh files, read by meshio 5.3, and meshio's OBJ read by drape.

The Rust example ``crates/mesh/examples/write_samples.rs`` writes a VTU frame (in the default format,
and once in each of ``ascii``, ``binary`` and ``binary-zlib``), a PVD series of three frames and an OBJ
with UV, together with ``reference.json`` holding every number it wrote (in shortest round-trip form,
so ``json`` gives back the same doubles). Every comparison here is exact: ``==`` on the values and on
their bits (which also tells ``-0.0`` from ``0.0``): drape promises bit-for-bit round trips, not "close
enough".

Run from the repository root:  ``validation/.venv/bin/pytest validation``
(the first run builds the example with drapeval's cargo profile: release, or ``$DRAPE_PROFILE``;
``drapeval.cargo_selection`` says what is built).
"""

import json
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest

import drapeval

REPO = Path(__file__).resolve().parents[2]


def write_samples():
    """The write_samples example's binary (built on first use with drapeval's cargo profile)."""
    try:
        return drapeval.example_binary("write_samples")
    except drapeval.DrapeError as e:
        pytest.fail(str(e))


def cargo_example(*args):
    """Runs the write_samples example from the repository root; returns its stdout."""
    cmd = [str(write_samples()), *map(str, args)]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if done.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr}")
    return done.stdout


def read_with_meshio(path):
    """meshio.read, with meshio's sys.exit(1) on a read failure turned into a test failure."""
    try:
        return meshio.read(path)
    except SystemExit as e:
        pytest.fail(f"meshio could not read {path} (SystemExit {e.code})")


@pytest.fixture(scope="session")
def samples(tmp_path_factory):
    out = tmp_path_factory.mktemp("drape_samples")
    cargo_example(out)
    reference = json.loads((out / "reference.json").read_text())
    return out, reference


def triangles(mesh):
    assert [c.type for c in mesh.cells] == ["triangle"], "one block of triangles"
    return mesh.cells[0].data


def assert_exact(name, got, expected):
    expected = np.asarray(expected, dtype=float)
    got = np.asarray(got)
    assert got.dtype == np.float64, f"{name}: dtype {got.dtype}"
    assert got.shape == expected.shape, f"{name}: shape {got.shape} vs {expected.shape}"
    same = (got == expected) & (got.view(np.uint64) == expected.view(np.uint64))
    if not same.all():
        bad = np.argwhere(~same)[0]
        pytest.fail(f"{name}: differs first at {tuple(bad)}: {got[tuple(bad)]!r} vs {expected[tuple(bad)]!r}")


def assert_frame(mesh, ref, tris, label):
    """Points, triangles and every point and cell field of a VTU frame equal the reference exactly."""
    assert_exact(f"{label} points", mesh.points, ref["points"])
    assert np.array_equal(triangles(mesh), np.array(tris)), f"{label}: triangles"
    assert set(mesh.point_data) == set(ref["point_data"]), f"{label}: point fields"
    for name, values in ref["point_data"].items():
        assert_exact(f"{label} point field {name}", mesh.point_data[name], values)
    assert set(mesh.cell_data) == set(ref["cell_data"]), f"{label}: cell fields"
    for name, values in ref["cell_data"].items():
        blocks = mesh.cell_data[name]
        assert len(blocks) == 1, f"{label}: {name} has {len(blocks)} blocks"
        assert_exact(f"{label} cell field {name}", blocks[0], values)


def test_vtu_points_triangles_and_fields_read_back_exactly(samples):
    out, ref = samples
    r = ref["vtu"]
    mesh = read_with_meshio(out / r["file"])
    assert_frame(mesh, r, r["triangles"], "grid.vtu")
    assert mesh.point_data["displacement"].shape == (len(r["points"]), 3)
    assert mesh.cell_data["area"][0].shape == (len(r["triangles"]),), "a scalar field has one component"
    assert np.any(mesh.point_data["displacement"] != 0.0), "the sample is displaced"


FORMATS = ["ascii", "binary", "binary-zlib"]

# What identifies each format in the file's XML: the DataArray format, the compressor.
MARKERS = {
    "ascii": (b'format="ascii"', None),
    "binary": (b'<AppendedData encoding="raw">', None),
    "binary-zlib": (b'<AppendedData encoding="raw">', b'compressor="vtkZLibDataCompressor"'),
}


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_vtu_format_reads_back_bit_for_bit(samples, fmt):
    """Each format, read by meshio, equals the reference and the ASCII file exactly, field by field."""
    out, ref = samples
    r = ref["vtu"]
    path = out / r["formats"][fmt]
    raw = path.read_bytes()
    marker, compressor = MARKERS[fmt]
    assert marker in raw, f"{path.name} is not {fmt}"
    assert (b"compressor=" in raw) == (compressor is not None) and (compressor is None or compressor in raw)
    mesh = read_with_meshio(path)
    assert_frame(mesh, r, r["triangles"], path.name)
    ascii = read_with_meshio(out / r["formats"]["ascii"])
    assert_exact(f"{fmt} points vs ascii", mesh.points, ascii.points)
    assert triangles(mesh).dtype == triangles(ascii).dtype, "the same connectivity type in every format"
    assert np.array_equal(triangles(mesh), triangles(ascii))
    for name in ascii.point_data:
        assert_exact(f"{fmt} point field {name} vs ascii", mesh.point_data[name], ascii.point_data[name])
    for name in ascii.cell_data:
        assert_exact(f"{fmt} cell field {name} vs ascii", mesh.cell_data[name][0], ascii.cell_data[name][0])
    awkward = mesh.cell_data["awkward"][0]
    assert np.signbit(awkward[0]) and awkward[0] == 0.0, "-0.0 survives"
    assert awkward[1] == 5e-324 and awkward[3] == np.finfo(float).max, "subnormal and extreme survive"


def test_the_default_format_is_binary(samples):
    out, ref = samples
    default = (out / ref["vtu"]["file"]).read_bytes()
    assert default == (out / ref["vtu"]["formats"]["binary"]).read_bytes()


def test_every_pvd_frame_exists_reads_and_matches(samples):
    out, ref = samples
    r = ref["pvd"]
    root = ET.parse(out / r["file"]).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    datasets = root.find("Collection").findall("DataSet")
    assert len(datasets) == len(r["frames"]) == 3
    for ds, frame in zip(datasets, r["frames"]):
        assert float(ds.get("timestep")) == frame["time"]
        assert ds.get("file") == frame["file"]
        path = out / ds.get("file")
        assert path.is_file(), f"{path} listed but missing"
        assert_frame(read_with_meshio(path), frame, r["triangles"], ds.get("file"))
    times = [float(ds.get("timestep")) for ds in datasets]
    assert times == sorted(times) and len(set(times)) == len(times)


def test_obj_points_triangles_and_uv_read_back_exactly(samples):
    out, ref = samples
    r = ref["obj"]
    mesh = read_with_meshio(out / r["file"])
    assert_exact("obj points", mesh.points, r["points"])
    assert np.array_equal(triangles(mesh), np.array(r["triangles"]))
    assert_exact("obj vt", mesh.point_data["obj:vt"], r["uv"])


def parse_drape_listing(text):
    """Parses the --read-obj listing: counts, positions, UV and 0-based triangles."""
    lines = text.splitlines()
    head = dict(line.split(" ", 1) for line in lines[:4])
    v = [[float(t) for t in line.split()[1:]] for line in lines if line.startswith("v ")]
    vt = [[float(t) for t in line.split()[1:]] for line in lines if line.startswith("vt ")]
    f = [[int(t) for t in line.split()[1:]] for line in lines if line.startswith("f ")]
    assert int(head["vertices"]) == len(v) and int(head["triangles"]) == len(f)
    return head["uv"] == "yes", np.array(v), np.array(vt), np.array(f)


def test_drape_reads_an_obj_written_by_meshio(tmp_path):
    rng = np.random.default_rng(12345)
    # A 3 x 3 vertex patch (counter-clockwise triangles), lifted by random amounts of many magnitudes.
    i, j = np.meshgrid(np.arange(3), np.arange(3), indexing="xy")
    points = np.column_stack([i.ravel() * 0.5, j.ravel() * 0.5, np.zeros(9)])
    points += rng.uniform(-1, 1, points.shape) * 10.0 ** rng.integers(-12, -2, points.shape)
    v = lambda a, b: 3 * b + a
    tris = []
    for b in range(2):
        for a in range(2):
            tris += [[v(a, b), v(a + 1, b), v(a + 1, b + 1)], [v(a, b), v(a + 1, b + 1), v(a, b + 1)]]
    tris = np.array(tris)
    path = tmp_path / "from_meshio.obj"
    meshio.write(path, meshio.Mesh(points, [("triangle", tris)]))

    has_uv, got_v, _, got_f = parse_drape_listing(cargo_example("--read-obj", path))
    assert not has_uv
    assert_exact("positions read by drape", got_v, points)
    assert np.array_equal(got_f, tris)


def test_drape_fan_triangulates_quads_written_by_meshio(tmp_path):
    points = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0]]) * 0.3
    quads = np.array([[0, 1, 4, 3], [1, 2, 5, 4]])
    path = tmp_path / "quads.obj"
    meshio.write(path, meshio.Mesh(points, [("quad", quads)]))
    _, got_v, _, got_f = parse_drape_listing(cargo_example("--read-obj", path))
    assert_exact("positions", got_v, points)
    # Corners c0..c3 become [c0, c1, c2], [c0, c2, c3].
    assert np.array_equal(got_f, [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]])


def test_drape_reports_a_bad_obj_with_its_line(tmp_path):
    path = tmp_path / "bad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n")
    cmd = [str(write_samples()), "--read-obj", str(path)]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 1
    assert "bad.obj:3:" in done.stderr, done.stderr
