"""Case 6 benchmark: drape against scikit-fem on the same membrane and plate problems, end to end.

    validation/.venv/bin/python validation/bench/cost.py [--membrane 64x32,128x64,256x128] [--plate 16,32,64]
        [--sheet-3d abs,clamp,out-of-plane]

Prints, per problem and size, scikit-fem's time split (mesh + basis, assembly, solve) and total, drape's
wall time (the `drape run` processes: scene load, assembly, Newton, output) with summary.json's split,
their ratio and the answers' relative difference (see validation/cases/case6.py for what is compared).
`--sheet-3d` adds case 1's 3D sheet (StVK + hinge) at the membrane sizes with each Newton projection named.
This is a benchmark that prints figures; nothing is asserted. Run it on a quiet machine: timings of a
shared machine are indicative only. scikit-fem's first call pays its imports (in its `mesh` time).
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cases import case6  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--membrane", default=",".join(f"{a}x{b}" for a, b in case6.MEMBRANE_SIZES),
                    help="membrane sizes NXxNY, comma separated")
    ap.add_argument("--plate", default=",".join(map(str, case6.PLATE_SIZES)), help="plate sizes n, comma separated")
    ap.add_argument("--sheet-3d", default="", help="projections for case 1's 3D sheet, comma separated")
    args = ap.parse_args(argv)
    try:
        membrane = [tuple(int(v) for v in s.split("x")) for s in args.membrane.split(",") if s]
        plate = [int(s) for s in args.plate.split(",") if s]
        if any(len(m) != 2 or min(m) < 1 for m in membrane) or any(n < 2 or n % 2 for n in plate):
            raise ValueError
    except ValueError:
        ap.error("sizes: --membrane NXxNY,... (positive integers), --plate N,... (even integers >= 2)")
    rows = case6.study(membrane, plate)
    print(case6.table(rows))
    print()
    print(case6.plate_table(rows))
    projections = [p for p in args.sheet_3d.split(",") if p]
    if projections:
        print()
        print(case6.sheet_3d_table([case6.sheet_3d_row(nx, ny, p) for nx, ny in membrane for p in projections]))


if __name__ == "__main__":
    main()
