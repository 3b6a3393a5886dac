"""Derive M-20iA/20M collision meshes for link_3 and link_4 from the BSD standard M-20iA ones.

    python scripts/make_fanuc_20m_meshes.py          # writes robots/fanuc_m20ia20m/meshes/link_{3,4}_20m.stl

The standard M-20iA (ros-industrial ``fanuc_m20ia_support``) has the J4 axis 0.250 m above J3 and the wrist
(J5) 0.835 m along the forearm; the /20M has 0.150 m and 0.860 m (robots.md §2.2). Both changes sit in
parts of the castings whose cross-section is simple, so each is a piecewise-linear map of the vertex
coordinates (same faces, so a watertight input stays watertight):

* link_3 (J3 casing + J4 housing, link_3 frame): heights ``z <= Z0`` stay, ``z >= Z1`` move down by 0.100 m
  (the J4 housing now sits around the 20M J4 axis, z = 0.150), and the band in between (the oblique web
  between the J3 casing and the J4 housing, whose side walls are vertical or planar) is compressed
  linearly along z.
* link_4 (forearm, link_4 frame): every vertex with ``x > X_CUT`` moves +0.025 m along x. No vertex lies in
  0.425 < x < 0.481, where the forearm tube has a constant cross-section, so this is an exact cut-and-extrude:
  the J5 fork moves to the 20M wrist (x = 0.860), the tube gets 25 mm longer.

The inputs are kept in ``meshes/m20ia_standard/``; the script prints the symmetric Hausdorff distance of
each derived mesh to its original (exact point-to-mesh distances of 20,000 area-uniform samples per side
plus all vertices) for the README.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import trimesh
from sphere_geometry import ROBOTS_DIR, MeshQuery, sample_surface

MESHES = ROBOTS_DIR / "fanuc_m20ia20m" / "meshes"
J4_DROP = 0.100  # 0.250 (M-20iA) -> 0.150 (20M)
Z0, Z1 = -0.050, 0.175  # link_3 compression band [m]
FOREARM_EXTRA = 0.025  # 0.835 -> 0.860
X_CUT = 0.450
X_FREE = (0.425, 0.481)  # no link_4 vertex in here (checked)


@dataclasses.dataclass
class Args:
    out: Path = MESHES
    """Directory for link_3_20m.stl and link_4_20m.stl."""
    samples: int = 20_000
    """Surface samples per side for the Hausdorff distance."""


def map_link_3(v: np.ndarray) -> np.ndarray:
    z = v[:, 2]
    band = Z1 - Z0
    zn = np.where(z <= Z0, z, np.where(z >= Z1, z - J4_DROP, Z0 + (z - Z0) * (band - J4_DROP) / band))
    return np.column_stack([v[:, 0], v[:, 1], zn])


def map_link_4(v: np.ndarray) -> np.ndarray:
    x = v[:, 0]
    if np.any((x > X_FREE[0]) & (x < X_FREE[1])):
        raise ValueError("link_4 has vertices inside the cut band; the cut would not be an exact extrusion")
    return np.column_stack([np.where(x > X_CUT, x + FOREARM_EXTRA, x), v[:, 1], v[:, 2]])


def hausdorff(a: trimesh.Trimesh, b: trimesh.Trimesh, n: int, seed: int) -> tuple[float, float]:
    """(max over a of dist to b, max over b of dist to a) [m] from vertices + ``n`` samples per side."""
    rng = np.random.default_rng(seed)
    out = []
    for x, y in ((a, b), (b, a)):
        pts = np.concatenate([x.vertices, sample_surface(x, n, rng)[0]])
        out.append(float(MeshQuery(y).closest(pts)[0].max()))
    return out[0], out[1]


def main(args: Args) -> int:
    rows = []
    for name, fn in (("link_3", map_link_3), ("link_4", map_link_4)):
        src = trimesh.load(MESHES / "m20ia_standard" / f"{name}.stl", force="mesh")
        new = trimesh.Trimesh(fn(np.asarray(src.vertices, np.float64)), np.asarray(src.faces), process=False)
        path = args.out / f"{name}_20m.stl"
        new.export(path)
        back = trimesh.load(path, force="mesh")
        h_fwd, h_bwd = hausdorff(new, src, args.samples, seed=7)
        rows.append((name, src, back, h_fwd, h_bwd))
        print(f"wrote {path}")
    print("\n| mesh | watertight | volume [m^3] (standard -> 20M) | bounds 20M [m] | Hausdorff 20M->std / std->20M [mm] |")
    print("|---|---|---|---|---|")
    for name, src, new, a, b in rows:
        lo, hi = np.round(new.bounds, 3)
        print(f"| {name}_20m.stl | {new.is_watertight} | {src.volume:.5f} -> {new.volume:.5f} | "
              f"({lo[0]}, {lo[1]}, {lo[2]})..({hi[0]}, {hi[1]}, {hi[2]}) | {a * 1e3:.1f} / {b * 1e3:.1f} |")
    return 0


if __name__ == "__main__":
    from jaxplan.cli import run

    run(main, Args)
