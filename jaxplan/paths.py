"""Joint-space (or chart-space) polylines: dense sampling, lengths, duration estimates and padding to one array.

A path is a polyline of waypoints ``(T, n)``; a batch of paths is padded to ``(C, T, n)`` with the last
waypoint repeated and a length per path. Every planner and checker in jaxplan samples paths with these
functions, so "the states that were checked" means the same thing everywhere.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from jaxplan.errors import InvalidInput


def _steps(d: np.ndarray, resolution: float) -> np.ndarray:
    """Pieces per segment so that no coordinate moves more than ``resolution`` (at least one)."""
    return np.maximum(1, np.ceil(d / resolution - 1e-9)).astype(np.int64)


def segment_points(a: np.ndarray, b: np.ndarray, resolution: float) -> np.ndarray:
    """States strictly after ``a`` up to and including ``b`` (exactly) with max |step| <= resolution."""
    k = int(_steps(np.asarray(float(np.max(np.abs(b - a), initial=0.0))), resolution))
    t = np.arange(1, k + 1, dtype=np.float64) / k
    pts = a + t[:, None] * (b - a)
    pts[-1] = b
    return pts


def densify(path: np.ndarray, resolution: float) -> np.ndarray:
    """Waypoints ``(T, n)`` → samples ``(T', n)`` with max coordinate step ≤ ``resolution``, every waypoint kept."""
    if not (math.isfinite(resolution) and resolution > 0):
        raise InvalidInput(f"resolution must be a finite number > 0, got {resolution!r}")
    p = np.asarray(path, dtype=np.float64)
    if p.ndim != 2 or p.shape[0] < 1:
        raise InvalidInput(f"path must have shape (T, n) with T >= 1, got {p.shape}")
    parts = [p[:1]] + [segment_points(p[i], p[i + 1], resolution) for i in range(len(p) - 1)]
    return np.concatenate(parts, axis=0)


def _segment_counts(paths: np.ndarray, lengths: np.ndarray, resolution: float, weights: np.ndarray | None,
                    max_move: float | None) -> np.ndarray:
    """Samples after the start of each segment of padded paths ``(C, T, n)`` → ``(C, T-1)`` (0 past a path's end)."""
    delta = np.abs(np.diff(paths, axis=1))
    n = _steps(delta.max(-1), resolution)
    if weights is not None:
        n = np.maximum(n, _steps(delta @ np.asarray(weights, np.float64), max_move))
    return np.where(np.arange(paths.shape[1] - 1)[None] < (np.asarray(lengths)[:, None] - 1), n, 0)


def densify_batch(paths: np.ndarray, lengths: np.ndarray, resolution: float, weights: np.ndarray | None = None,
                  max_move: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Padded paths ``(C, T, n)`` with ``lengths (C,)`` → dense samples ``(N, n)`` and owner ``(N,)``.

    Each segment gets enough samples that no coordinate moves more than ``resolution`` between two, and,
    with ``weights (n,)`` and ``max_move``, that ``Σ_j weights_j |Δ_j| ≤ max_move`` too (for joints: the
    distance any point of the arm can travel, `jaxplan.planning.checker.sampling`). Without weights these
    are the samples `densify` gives for each path. Order: the C first waypoints, then each path's further
    samples in order along it, path after path (so owner and position are non-decreasing after the first C)."""
    paths = np.asarray(paths, np.float64)
    return _densify(paths, _segment_counts(paths, lengths, resolution, weights, max_move))


def _densify(paths: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`densify_batch` of float64 ``paths (C, T, n)`` with their `_segment_counts` ``(C, T-1)``."""
    C, T, _ = paths.shape
    cnt = counts.ravel()
    total = int(cnt.sum())
    out = np.empty((C + total, paths.shape[2]), np.float64)
    owner = np.empty(C + total, np.int64)
    out[:C], owner[:C] = paths[:, 0], np.arange(C)
    if total:
        live = np.nonzero(cnt)[0]  # segments with samples: repeat over them only (most padded ones have none)
        cl = cnt[live]
        seg = np.repeat(live, cl)
        first = np.repeat(np.cumsum(cl) - cl, cl)
        frac = (np.arange(1, total + 1) - first) / np.repeat(cl, cl)
        a = paths[:, :-1].reshape(-1, paths.shape[2])
        np.multiply(np.diff(paths, axis=1).reshape(-1, paths.shape[2])[seg], frac[:, None], out=out[C:])
        out[C:] += a[seg]
        owner[C:] = seg // (T - 1)
    return out, owner


GROUP_SAMPLES = 1 << 18
"""Dense samples per group of paths (`path_groups`): ~12 MB of float64 states, so that the work arrays of a
large batch are allocated once and reused (a fresh 100 MB array costs seconds of page faults here)."""


def path_groups(paths: np.ndarray, lengths: np.ndarray, resolution: float, weights: np.ndarray | None = None,
                max_move: float | None = None, budget: int | None = None) -> list[slice]:
    """Consecutive groups of padded paths whose `densify_batch` samples add up to about ``budget`` each (of equal
    size, so that none is much smaller than the others; one group when all fit)."""
    counts = _segment_counts(np.asarray(paths, np.float64), lengths, resolution, weights, max_move)
    return _groups(1 + counts.sum(1), GROUP_SAMPLES if budget is None else budget)


def _groups(per_path: np.ndarray, budget: int) -> list[slice]:
    C = len(per_path)
    total = int(per_path.sum())
    g = max(1, -(-total // budget))
    if g == 1:
        return [slice(0, C)]
    edges = np.searchsorted(np.cumsum(per_path), np.arange(1, g) * (total / g))
    bounds = [0] + sorted(set(int(e) + 1 for e in edges if 0 <= e < C - 1)) + [C]
    return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def densify_groups(paths: np.ndarray, lengths: np.ndarray, resolution: float, weights: np.ndarray | None = None,
                   max_move: float | None = None, budget: int | None = None):
    """`densify_batch` in the groups of `path_groups`, the segments counted once: yields
    ``(group slice, samples (N, n), owner (N,) within the group)``."""
    paths = np.asarray(paths, np.float64)
    counts = _segment_counts(paths, lengths, resolution, weights, max_move)
    for g in _groups(1 + counts.sum(1), GROUP_SAMPLES if budget is None else budget):
        yield (g,) + _densify(paths[g], counts[g])


def sample_positions(owner: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """For `densify_batch` output with ``count`` paths: each sample's index along its own path ``(N,)`` and the
    number of samples per path ``(count,)`` (a path's first sample has index 0)."""
    owner = np.asarray(owner)
    n = np.bincount(owner, minlength=count)
    order = np.argsort(owner, kind="stable")  # stable: a path's samples in their order along it
    start = np.concatenate([[0], np.cumsum(n)[:-1]])
    pos = np.empty(len(owner), np.int64)
    pos[order] = np.arange(len(owner)) - np.repeat(start, n)
    return pos, n


def path_order(owner: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The samples of ``count`` paths (``owner (N,)``) sorted path by path, each along its path: ``order (N,)``
    (indices into the samples), each sorted sample's index along its path ``(N,)`` and the samples per path
    ``(count,)``. `densify_batch`'s layout (the first waypoints, then the further samples path after path) is
    sorted in O(N) without a sort (156,000 samples: ~1 ms, the two sorts ~6 ms); any other order by a stable
    sort."""
    owner = np.asarray(owner)
    N = len(owner)
    if N >= count and np.array_equal(owner[:count], np.arange(count)) and bool(np.all(np.diff(owner[count:]) >= 0)):
        n = np.bincount(owner, minlength=count)
        first = np.cumsum(n) - n  # where each path starts in the sorted order
        order = np.empty(N, np.int64)
        further = np.ones(N, bool)
        further[first] = False
        order[first] = np.arange(count)
        order[further] = np.arange(count, N)
        return order, np.arange(N) - np.repeat(first, n), n
    pos, n = sample_positions(owner, count)
    order = np.lexsort((pos, owner))
    return order, pos[order], n


def path_length(path: np.ndarray) -> float:
    """Euclidean length of one polyline ``(T, n)``."""
    p = np.asarray(path, dtype=np.float64)
    if p.shape[0] < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))


def path_lengths(paths: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Euclidean length of padded paths ``(C, T, n)`` → ``(C,)``."""
    seg = np.linalg.norm(np.diff(np.asarray(paths, np.float64), axis=1), axis=-1)
    mask = np.arange(paths.shape[1] - 1)[None] < (np.asarray(lengths)[:, None] - 1)
    return (seg * mask).sum(-1)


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
    """Estimated executed durations ``(C,)`` [s] of padded polylines ``(C, T, dof)``: the stops (corners sharper
    than ``corner``, and the ends) cut a path into runs, taken here as equally long; a run is timed like a straight
    line (`line_durations`) in units of its time at full speed (each edge at its line speed: its slowest joint's
    time ``max_j |d_j| / vmax_j``): trapezoid ``t + r`` or, where it never reaches full speed, triangle ``2 √(t r)``,
    ``r`` the slowest edge's time to accelerate to full speed (``max_j |d_j| / amax_j`` over its full-speed time)."""
    d, L, live = _edges(paths, lengths)
    C, E = live.shape
    return _run_durations(d.reshape(C * E, d.shape[-1]), L.reshape(-1), live.reshape(-1), np.repeat(np.arange(C), E),
                          np.arange(C) * E, vmax, amax, corner)


def polyline_durations(paths: Sequence[np.ndarray], vmax: np.ndarray, amax: np.ndarray,
                       corner: float = np.radians(10.0)) -> np.ndarray:
    """`path_durations` of polylines ``paths[c] (T_c, dof)`` of any lengths, from their edges in one flat array:
    no padding to the longest (a pick's lines: a few long ones from the start, many short ones from nearby
    cells), the same figures up to the order of summation."""
    n = np.array([len(p) for p in paths], np.int64)
    if len(n) == 0:
        return np.zeros(0)
    d, L, live, owner = _flat_edges(paths, n)
    return _run_durations(d, L, live, owner, np.cumsum(n) - n, vmax, amax, corner)


def _run_durations(d: np.ndarray, L: np.ndarray, live: np.ndarray, owner: np.ndarray, first: np.ndarray, vmax, amax,
                   corner: float) -> np.ndarray:
    """`path_durations` from flat edges ``d (E, dof)``, lengths ``L (E,)``, ``live (E,)``, path ``owner (E,)``, path
    ``c`` owning the edges ``first[c]`` up to the next path's first (the non-live ones among them add nothing)."""
    a = np.abs(d)
    t_v = np.where(live, np.max(a / np.asarray(vmax, np.float64), -1, initial=0.0), 0.0)
    t_a = np.max(a / np.asarray(amax, np.float64), -1, initial=0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(live, t_a / t_v, 0.0)
    at = np.minimum(first, len(d))  # (a last path without edges: the appended zero)
    cruise = np.add.reduceat(np.append(t_v, 0.0), at)
    ramp = np.maximum.reduceat(np.append(r, 0.0), at)
    runs = 1 + _turns(d, L, live, owner, len(first), corner)
    per = cruise / runs
    return runs * np.where(per < ramp, 2.0 * np.sqrt(per * ramp), per + ramp)


def _flat_edges(paths: Sequence[np.ndarray], n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The edges of polylines ``paths[c] (n[c], dof)`` in one flat array: ``d (E, dof)``, lengths ``L (E,)``,
    ``live (E,)`` (inside a path and not zero) and ``owner (E,)``, ``E = Σ n - 1``."""
    Q = np.concatenate([np.asarray(p, np.float64).reshape(len(p), -1) for p in paths])
    d = np.diff(Q, axis=0)
    L = np.sqrt(np.einsum("ej,ej->e", d, d))
    first = np.cumsum(n) - n  # each path's first waypoint: its edges start there
    owner = np.repeat(np.arange(len(n)), n)[:-1]
    live = (np.arange(len(d)) - first[owner] < n[owner] - 1) & (L > 1e-12)  # (not an edge between two paths)
    return d, L, live, owner


def _edges(paths: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edge vectors ``(C, T'-1, dof)``, their lengths and which of them are real (inside the path, not zero), ``T'``
    the longest path's length (a grid pads its motions to its longest one: those edges would add nothing)."""
    lengths = np.asarray(lengths)
    P = np.asarray(paths, np.float64)[:, : max(int(lengths.max(initial=0)), 1)]
    d = np.diff(P, axis=1)
    L = np.sqrt(np.einsum("ctj,ctj->ct", d, d))
    live = (np.arange(P.shape[1] - 1)[None] < (lengths[:, None] - 1)) & (L > 1e-12)
    return d, L, live


def _turns(d: np.ndarray, L: np.ndarray, live: np.ndarray, owner: np.ndarray, count: int, corner: float) -> np.ndarray:
    """Corners sharper than ``corner`` per path ``(count,)`` of flat edges ``d (E, dof)``, lengths ``L (E,)``, path
    ``owner (E,)``: between consecutive ``live`` edges of one path (a repeated waypoint's zero edge dropped first, as
    `jaxplan.timing` drops it), ``cos θ = d_k·d_k+1 / (L_k L_k+1)`` compared without dividing."""
    c = np.cos(corner)
    sharp = live[:-1] & live[1:] & (owner[:-1] == owner[1:])  # neighbouring edges (views: no copies)
    sharp &= np.einsum("ej,ej->e", d[:-1], d[1:]) < c * (L[:-1] * L[1:])
    turns = np.bincount(owner[1:][sharp], minlength=count)
    if not (~live[:-1] & (owner[:-1] == owner[1:])).any():  # no zero (or padding) edge inside a path
        return turns
    k = np.flatnonzero(live)
    a, b = k[:-1], k[1:]
    gap = (b > a + 1) & (owner[a] == owner[b])  # live edges of one path with zero edges between (few)
    a, b = a[gap], b[gap]
    across = np.einsum("ej,ej->e", d[a], d[b]) < c * (L[a] * L[b])
    return turns + np.bincount(owner[b][across], minlength=count)


def path_corners(paths: np.ndarray, lengths: np.ndarray, corner: float = np.radians(10.0)) -> np.ndarray:
    """Number of corners sharper than ``corner`` [rad] of padded polylines ``(C, T, dof)`` → ``(C,)`` (the
    stops `path_durations` counts besides the ends)."""
    d, L, live = _edges(paths, lengths)
    C, E = live.shape
    return _turns(d.reshape(C * E, -1), L.reshape(-1), live.reshape(-1), np.repeat(np.arange(C), E), C, corner)


def polyline_corners(paths: Sequence[np.ndarray], corner: float = np.radians(10.0)) -> np.ndarray:
    """`path_corners` of polylines ``paths[c] (T_c, dof)`` of any lengths, all their edges in one flat array:
    ``(C,)``."""
    n = np.array([len(p) for p in paths], np.int64)
    if len(n) == 0:
        return np.zeros(0, np.int64)
    d, L, live, owner = _flat_edges(paths, n)
    return _turns(d, L, live, owner, len(n), corner)


def pad_paths(paths: Sequence[np.ndarray | None], n: int, dtype=np.float32) -> tuple[np.ndarray, np.ndarray]:
    """A list of polylines (None for "no path") → padded ``(C, T, n)`` (last waypoint repeated; zeros for None)
    and lengths ``(C,)`` (0 for None)."""
    T = max([len(p) for p in paths if p is not None], default=1)
    out = np.zeros((len(paths), T, n), dtype)
    lengths = np.zeros(len(paths), np.int32)
    for i, p in enumerate(paths):
        if p is not None:
            out[i, : len(p)] = p
            out[i, len(p) :] = p[-1]
            lengths[i] = len(p)
    return out, lengths


__all__ = ["GROUP_SAMPLES", "densify", "densify_batch", "densify_groups", "line_durations", "pad_paths", "path_corners", "path_durations", "path_groups", "path_length",
           "path_lengths", "path_order", "polyline_corners", "polyline_durations", "sample_positions", "segment_points"]
