"""Write the example cells' mesh obstacles (deterministic): open bins, each five wall slabs in one STL.

    python scripts/make_cell_meshes.py           # (re)write them
    python scripts/make_cell_meshes.py --check   # exit 1 if a written file differs from what this makes

Dimensions are those stated in the cell files' comments (robots/<robot>/cells/*.toml).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parent.parent

# name -> (outer size x, y, z [m], wall and floor thickness [m]); the bin's origin is the centre of its floor's
# underside.
BINS = {
    ROOT / "robots" / "ur10" / "cells" / "meshes" / "open_bin.stl": ((0.80, 0.60, 0.30), 0.02),
    ROOT / "robots" / "fanuc_m20ia20m" / "cells" / "meshes" / "open_bin.stl": ((1.00, 0.80, 0.50), 0.025),
}


def open_bin(size: tuple[float, float, float], wall: float) -> trimesh.Trimesh:
    X, Y, Z = size
    slabs = [((X, Y, wall), (0.0, 0.0, wall / 2))]  # floor
    for sx in (-1, 1):
        slabs.append(((wall, Y, Z), (sx * (X - wall) / 2, 0.0, Z / 2)))
    for sy in (-1, 1):
        slabs.append(((X - 2 * wall, wall, Z), (0.0, sy * (Y - wall) / 2, Z / 2)))
    parts = []
    for ext, c in slabs:
        m = trimesh.creation.box(extents=ext)
        m.apply_translation(c)
        parts.append(m)
    return trimesh.util.concatenate(parts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0],
                                 epilog="Files: " + ", ".join(str(p.relative_to(ROOT)) for p in BINS))
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if a mesh file is missing or differs from what this script makes")
    args = ap.parse_args(argv)
    stale = []
    for path, (size, wall) in BINS.items():
        m = open_bin(size, wall)
        rel = path.relative_to(ROOT)
        if args.check:
            data = m.export(file_type="stl")
            if not path.is_file() or path.read_bytes() != data:
                stale.append(str(rel))
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        m.export(path)
        print(f"{rel}: {len(m.faces)} triangles, bounds {np.round(m.bounds, 3).tolist()}")
    if stale:
        print(f"not what this script makes: {stale}; run `python scripts/make_cell_meshes.py`", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
