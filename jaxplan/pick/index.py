"""The ok cells of a grid for neighbourhood queries (spatial hashing, so a query's cost does not grow with
the grid), and the cheap duration estimates that rank candidates by executed time."""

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


def line_durations(delta: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> np.ndarray:
    """Time-optimal rest-to-rest durations [s] of straight joint motions ``delta (..., dof)`` (a trapezoid or a
    triangle along the line, the slowest joint binding)."""
    d = np.abs(np.asarray(delta, np.float64))
    L = np.linalg.norm(d, axis=-1)
    u = d / np.maximum(L, 1e-12)[..., None]
    with np.errstate(divide="ignore"):
        vs = np.min(np.where(u > 0, vmax / u, np.inf), axis=-1)
        a_s = np.min(np.where(u > 0, amax / u, np.inf), axis=-1)
    vs, a_s = np.where(np.isfinite(vs), vs, 1.0), np.where(np.isfinite(a_s), a_s, 1.0)
    tri = L < vs * vs / a_s
    return np.where(L <= 1e-12, 0.0, np.where(tri, 2.0 * np.sqrt(L / a_s), L / vs + vs / a_s))


def path_durations(paths: np.ndarray, lengths: np.ndarray, vmax: np.ndarray, amax: np.ndarray,
                   corner: float = np.radians(10.0)) -> np.ndarray:
    """Estimated executed durations ``(C,)`` [s] of padded polylines ``(C, T, dof)``: each edge at its line speed,
    plus one acceleration + deceleration per stop (a corner sharper than ``corner``, and the ends)."""
    P = np.asarray(paths, np.float64)
    C, T, dof = P.shape
    d = np.diff(P, axis=1)
    L = np.linalg.norm(d, axis=-1)
    live = (np.arange(T - 1)[None] < (np.asarray(lengths)[:, None] - 1)) & (L > 1e-12)
    u = np.abs(d) / np.maximum(L, 1e-12)[..., None]
    with np.errstate(divide="ignore"):
        vs = np.min(np.where(u > 0, vmax / u, np.inf), axis=-1)
        a_s = np.min(np.where(u > 0, amax / u, np.inf), axis=-1)
    vs, a_s = np.where(np.isfinite(vs), vs, 1.0), np.where(np.isfinite(a_s), a_s, 1.0)
    cruise = np.where(live, L / vs, 0.0).sum(1)
    ramp = np.where(live, vs / a_s, 0.0)
    dirs = d / np.maximum(L, 1e-12)[..., None]
    cos = np.sum(dirs[:, :-1] * dirs[:, 1:], -1)
    stops = 1 + np.sum(live[:, 1:] & live[:, :-1] & (cos < np.cos(corner)), axis=1)
    return cruise + stops * np.where(live.any(1), ramp.max(1, initial=0.0), 0.0)


__all__ = ["CellIndex", "line_durations", "path_durations"]
