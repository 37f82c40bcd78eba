"""Writes ``seamed_skirt.obj``: a garment-like tube of two panels stitched along two seams, written by libigl.

The tube (radius R = 0.2 m, length L = 0.3 m, axis z) is cut into a front panel (phi in [0, pi]) and a back
panel (phi in [pi, 2 pi]). Each panel has its own flat pattern as UV, in metres: u = R (phi - phi_start) +
u_offset (arc length; the back panel's pattern lies beside the front one, GAP metres to its right), v = z. The
two stitched edges (phi = 0 and phi = pi) are UV seams: every vertex on them is one vertex in 3D (the cloth
is connected) and has one UV in the front panel's triangles and another in the back panel's, as a pattern
tool or DCC package exports a sewn garment. The file uses per-corner ``f v/vt`` indices, which is what a
seam needs: neither trimesh 5.2 nor meshio 5.3 can write them (both write one ``vt`` per ``v``, so a seam
would have to be two vertices, tearing the cloth), so the file is written by libigl's ``igl.writeOBJ``
(positions V, faces F, texture coordinates TC and per-corner texture indices FTC) and then checked by
reading it back with trimesh, an independent OBJ reader, which splits the seam vertices in two as its own
one-UV-per-vertex model requires.

Regenerate (the file is committed; a private venv is enough):

    python3 -m venv /tmp/uvvenv && /tmp/uvvenv/bin/pip install libigl==2.6.3 trimesh==5.2.5 numpy
    /tmp/uvvenv/bin/python validation/scenes/make_seamed_obj.py

Counts: AROUND = 8 cells around each panel (16 around the tube), ALONG = 6 along; 16 x 7 = 112 vertices,
192 triangles, 2 x 7 = 14 seam vertices with two UVs each, 126 distinct UVs.
"""

from pathlib import Path

import igl
import numpy as np
import trimesh

R, L = 0.2, 0.3
AROUND, ALONG = 8, 6
GAP = 0.05
OUT = Path(__file__).with_name("seamed_skirt.obj")


def build():
    """V (n, 3), F (m, 3) counter-clockwise seen from outside, TC (k, 2) and FTC (m, 3)."""
    cols = 2 * AROUND  # vertex columns around the closed tube
    V = np.array(
        [[R * np.cos(2 * np.pi * c / cols), R * np.sin(2 * np.pi * c / cols), L * r / ALONG]
         for r in range(ALONG + 1) for c in range(cols)]
    )
    vid = lambda c, r: r * cols + (c % cols)
    # UV: panel p has its own (AROUND + 1) x (ALONG + 1) grid of coordinates.
    width = R * np.pi
    TC = np.array(
        [[p * (width + GAP) + R * np.pi * c / AROUND, L * r / ALONG]
         for p in range(2) for r in range(ALONG + 1) for c in range(AROUND + 1)]
    )
    tid = lambda p, c, r: p * (AROUND + 1) * (ALONG + 1) + r * (AROUND + 1) + c
    F, FTC = [], []
    for p in range(2):
        for r in range(ALONG):
            for c in range(AROUND):
                g = p * AROUND + c  # global column
                a, b, cc, d = vid(g, r), vid(g + 1, r), vid(g + 1, r + 1), vid(g, r + 1)
                ta, tb, tc, td = tid(p, c, r), tid(p, c + 1, r), tid(p, c + 1, r + 1), tid(p, c, r + 1)
                F += [[a, b, cc], [a, cc, d]]
                FTC += [[ta, tb, tc], [ta, tc, td]]
    return V, np.array(F, dtype=np.int64), TC, np.array(FTC, dtype=np.int64)


def main():
    V, F, TC, FTC = build()
    igl.writeOBJ(str(OUT), V, F, TC=TC, FTC=FTC)
    text = OUT.read_text()
    header = (
        f"# seamed_skirt.obj: written by libigl {getattr(igl, '__version__', '2.6.3')} igl.writeOBJ from\n"
        "# validation/scenes/make_seamed_obj.py (two panels of a tube, stitched along two UV seams; UV in m)\n"
    )
    OUT.write_text(header + text)

    # Independent read-back: trimesh keeps one UV per vertex, so it must split each seam vertex in two.
    back = trimesh.load(OUT, process=False)
    seam = np.unique(V[[i for i in range(len(V)) if (i % (2 * AROUND)) % AROUND == 0]], axis=0)
    assert len(back.faces) == len(F), (len(back.faces), len(F))
    assert len(back.vertices) == len(V) + len(seam), (len(back.vertices), len(V), len(seam))
    # every corner's UV as trimesh sees it equals the one written
    got = np.asarray(back.visual.uv)[back.faces]
    want = TC[FTC]
    assert np.allclose(got, want, rtol=0, atol=1e-7), np.abs(got - want).max()
    print(f"{OUT.name}: {len(V)} vertices, {len(F)} triangles, {len(TC)} UVs, {len(seam)} seam vertices "
          f"(trimesh {trimesh.__version__} reads {len(back.vertices)} vertices)")


if __name__ == "__main__":
    main()
