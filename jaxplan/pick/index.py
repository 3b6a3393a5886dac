"""The ok cells of a grid for neighbourhood queries (spatial hashing, so a query's cost does not grow with
the grid)."""

from __future__ import annotations

import numpy as np

_OFF = 1 << 20
_NEIGH = np.stack(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1], indexing="ij"), -1).reshape(-1, 3)


def _keys(ijk: np.ndarray) -> np.ndarray:
    i = ijk.astype(np.int64) + _OFF
    return (i[..., 0] << 42) | (i[..., 1] << 21) | i[..., 2]


class CellIndex:
    """Positions hashed into voxels of the query radius: a query looks at the 27 voxels around its point."""

    def __init__(self, positions: np.ndarray, radius: float):
        self.P = np.asarray(positions, np.float64)
        self.radius = float(radius)
        keys = _keys(np.floor(self.P / self.radius))
        self.order = np.argsort(keys, kind="stable")
        self.keys = keys[self.order]

    def near(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All (query, index, distance) with the indexed position within the radius of query point
        ``points (N, 3)``: three flat arrays, grouped by query, nearest first within a query."""
        Q = np.atleast_2d(np.asarray(points, np.float64))
        cell = np.floor(Q / self.radius).astype(np.int64)
        k = _keys(cell[:, None, :] + _NEIGH[None])  # (N, 27)
        lo = np.searchsorted(self.keys, k.ravel(), "left")
        hi = np.searchsorted(self.keys, k.ravel(), "right")
        cnt = hi - lo
        qid = np.repeat(np.repeat(np.arange(len(Q)), 27), cnt)
        idx = self.order[np.repeat(lo, cnt) + (np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt))]
        d = np.linalg.norm(self.P[idx] - Q[qid], axis=1)
        keep = d <= self.radius
        qid, idx, d = qid[keep], idx[keep], d[keep]
        o = np.lexsort((d, qid))
        return qid[o], idx[o], d[o]


__all__ = ["CellIndex"]
