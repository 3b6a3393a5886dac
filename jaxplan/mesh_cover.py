"""Mesh obstacles as axis-aligned boxes that provably contain every point of the mesh surface.

The batched checker tests spheres against boxes fast; a mesh (a bin, a fixture) is turned into a few
dozen boxes once, when a work cell is loaded. Construction:

1. Every triangle is subdivided until its longest edge is at most ``edge``; every surface point then
   lies within ``h = edge / √3`` of a subdivision vertex (the point of a triangle farthest from its
   nearest vertex is at most its longest edge / √3 away).
2. The vertices are binned into voxels of side ``pitch``; runs of occupied voxels are merged into
   boxes (along x, then y, then z).
3. Every box is grown by ``h``: it then contains the ball of radius ``h`` around each vertex it holds,
   hence every surface point near those vertices.

So the union of boxes ⊇ the surface, and a robot sphere that comes within the check margin of the mesh
also comes within it of a box: conservative. How much larger the boxes are than the surface (the cost
in false hits) is measured by `tests/test_cell.py` and the cell benchmark.
"""

from __future__ import annotations

import math

import numpy as np


def subdivide(vertices: np.ndarray, faces: np.ndarray, edge: float) -> np.ndarray:
    """All vertices of the triangles ``faces (F, 3)`` over ``vertices (V, 3)`` subdivided to edges ≤ ``edge``."""
    V = np.asarray(vertices, np.float64)
    out = [V]
    for tri in V[np.asarray(faces, np.int64)]:
        a, b, c = tri
        longest = max(np.linalg.norm(b - a), np.linalg.norm(c - b), np.linalg.norm(a - c))
        n = int(math.ceil(longest / edge - 1e-9))
        if n <= 1:
            continue
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = (i + j) <= n
        u, v = i[keep] / n, j[keep] / n
        out.append(a + u[:, None] * (b - a) + v[:, None] * (c - a))
    return np.concatenate(out)


def merge_voxels(occupied: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Boxes ``(lo, hi)`` (inclusive voxel indices) whose union is exactly the ``True`` voxels of a 3-D grid."""
    occ = np.asarray(occupied, bool).copy()
    boxes = []
    X, Y, Z = occ.shape
    for z in range(Z):
        for y in range(Y):
            x = 0
            while x < X:
                if not occ[x, y, z]:
                    x += 1
                    continue
                x1 = x
                while x1 + 1 < X and occ[x1 + 1, y, z]:
                    x1 += 1
                y1 = y
                while y1 + 1 < Y and occ[x : x1 + 1, y1 + 1, z].all():
                    y1 += 1
                z1 = z
                while z1 + 1 < Z and occ[x : x1 + 1, y : y1 + 1, z1 + 1].all():
                    z1 += 1
                occ[x : x1 + 1, y : y1 + 1, z : z1 + 1] = False
                boxes.append((np.array([x, y, z]), np.array([x1, y1, z1])))
                x = x1 + 1
    return boxes


def cover_mesh(vertices: np.ndarray, faces: np.ndarray, pitch: float = 0.03, edge: float | None = None
               ) -> tuple[np.ndarray, np.ndarray, float]:
    """Boxes containing the mesh surface (in the mesh's frame): centres ``(K, 3)``, half extents ``(K, 3)``,
    and the growth ``h`` each box got (see the module docstring)."""
    edge = pitch / 2 if edge is None else edge
    P = subdivide(vertices, faces, edge)
    h = edge / math.sqrt(3.0)
    origin = P.min(0)
    idx = np.floor((P - origin) / pitch).astype(np.int64)
    occ = np.zeros(idx.max(0) + 1, bool)
    occ[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    lo_hi = merge_voxels(occ)
    lo = np.array([origin + lo * pitch for lo, _ in lo_hi]) - h
    hi = np.array([origin + (hi + 1) * pitch for _, hi in lo_hi]) + h
    return (lo + hi) / 2, (hi - lo) / 2, h


__all__ = ["cover_mesh", "merge_voxels", "subdivide"]
