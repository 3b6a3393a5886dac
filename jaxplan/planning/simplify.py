"""Batched shortcutting: the path simplifier that checks many candidate shortcuts per validity call.

OMPL's ``PathSimplifier.simplifyMax`` asks the motion validator about one edge at a time: a few hundred calls
for a three-vertex path. Our validity check is batched (one JAX call for any number of states), so each of those
calls pays a dispatch and a padded batch for a handful of states. Here every round draws candidate shortcuts —
pairs of points on the path, by arc length, between vertices or inside edges (OMPL's ``shortcutPath`` move) —
checks all of them in two calls (every ``stride``-th state first, where most blocked shortcuts already fail, then
the rest of the survivors), and replaces the valid ones with the largest gains that do not overlap. The first
and the last cut vertices wherever the segment joining two is valid, whatever the gain (OMPL's
``reduceVertices``): a kink left in costs the arm a stop or a blend. Deterministic for a seed.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from jaxplan.paths import densify_batch, sample_positions

BatchValidity = Callable[[np.ndarray], np.ndarray]


def _arc(P: np.ndarray) -> np.ndarray:
    """Arc length at every vertex of ``P (K, n)``: ``(K,)``."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])


def _at(P: np.ndarray, s: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Points of ``P`` at arc lengths ``x (M,)`` (``s`` from `_arc`): ``(M, n)``."""
    i = np.clip(np.searchsorted(s, x, side="right") - 1, 0, len(P) - 2)
    d = s[i + 1] - s[i]
    t = np.where(d > 0, (x - s[i]) / np.where(d > 0, d, 1.0), 0.0)
    return P[i] + np.clip(t, 0.0, 1.0)[:, None] * (P[i + 1] - P[i])


def _tidy(P: np.ndarray) -> np.ndarray:
    """``P`` without repeated vertices and without vertices that lie on the straight line through their
    neighbours (neither changes the states the path passes through)."""
    keep = np.concatenate([[True], np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-12])
    P = P[keep]
    if len(P) < 3:
        return P
    out = [P[0]]
    for k in range(1, len(P) - 1):
        u, v = P[k] - out[-1], P[k + 1] - P[k]
        nu, nv = np.linalg.norm(u), np.linalg.norm(v)
        if abs(float(u @ v) - nu * nv) > 1e-12 * max(nu * nv, 1e-300):
            out.append(P[k])
    out.append(P[-1])
    return np.stack(out)


def _check(a: np.ndarray, b: np.ndarray, is_valid: BatchValidity, resolution: float, stride: int) -> np.ndarray:
    """Which straight segments ``a[m] → b[m]`` are valid at ``resolution``: ``(M,)``, two ``is_valid`` calls."""
    M = len(a)
    flat, owner = densify_batch(np.stack([a, b], 1), np.full(M, 2), resolution)
    flat, owner = flat[M:], owner[M:]  # the states after each a (a lies on the checked path)
    pos, n = sample_positions(owner, M)
    coarse = (pos % stride == stride - 1) | (pos == n[owner] - 1)
    ok = np.ones(M, bool)
    ok[owner[coarse][~np.asarray(is_valid(flat[coarse]), bool)]] = False
    rest = ~coarse & ok[owner]
    if rest.any():  # guard: shortcut fine check
        ok[owner[rest][~np.asarray(is_valid(flat[rest]), bool)]] = False
    return ok


def _round(P: np.ndarray, s: np.ndarray, sa: np.ndarray, sb: np.ndarray, is_valid: BatchValidity, resolution: float,
           stride: int, min_gain: float) -> np.ndarray | None:
    """``P`` with the valid candidate shortcuts ``sa[m] → sb[m]`` (arc lengths) of the largest gains that do
    not overlap, or None if none gains more than ``min_gain`` [length] and is valid."""
    a, b = _at(P, s, sa), _at(P, s, sb)
    gain = (sb - sa) - np.linalg.norm(b - a, axis=1)
    m = gain > min_gain
    if not m.any():
        return None
    sa, sb, a, b, gain = sa[m], sb[m], a[m], b[m], gain[m]
    ok = _check(a, b, is_valid, resolution, stride)
    taken: list[int] = []
    for k in np.argsort(-gain, kind="stable"):
        if ok[k] and all(sb[k] <= sa[t] or sa[k] >= sb[t] for t in taken):
            taken.append(int(k))
    if not taken:
        return None
    out, at = [P[:1]], 0.0
    for k in sorted(taken, key=lambda t: sa[t]):
        out += [P[(s > at) & (s < sa[k])], a[k][None], b[k][None]]
        at = sb[k]
    out += [P[s > at], P[-1:]]
    return _tidy(np.concatenate(out))


def _vertices(P: np.ndarray, is_valid: BatchValidity, resolution: float, stride: int, passes: int = 4) -> np.ndarray:
    """Vertices cut out wherever the segment joining their neighbours (or, on paths of at most 20 vertices,
    any two vertices) is valid, whatever the gain: a kink left in costs the arm a stop or a blend."""
    for _ in range(passes):
        if len(P) < 3:
            break
        s, K = _arc(P), len(P)
        i, j = np.triu_indices(K, 2) if K <= 20 else (np.arange(K - 2), np.arange(2, K))
        Q = _round(P, s, s[i], s[j], is_valid, resolution, stride, 1e-12)
        if Q is None:
            break
        P = Q
    return P


def shortcut_path(path: np.ndarray, is_valid: BatchValidity, resolution: float, *, rounds: int = 10,
                  candidates: int = 16, stride: int = 8, seed: int = 0, min_gain: float = 1e-3) -> np.ndarray:
    """A shorter path with the same ends as the valid path ``path (K, n)``: every new segment is checked by
    ``is_valid`` (states ``(M, n)`` → ``(M,)`` bool) at ``resolution`` (max coordinate step). Vertex cuts
    first and last (`_vertices`); between them at most ``rounds`` rounds of ``candidates`` random shortcuts
    (stopping after two that gain nothing), each to gain at least ``min_gain`` of the path's length.
    Returns ``(K', n)``."""
    P = _vertices(_tidy(np.asarray(path, np.float64)), is_valid, resolution, stride)
    rng = np.random.default_rng(seed)
    idle = 0
    for _ in range(rounds):
        if len(P) < 3 or idle >= 2:
            break
        s = _arc(P)
        x = np.sort(rng.uniform(0.0, s[-1], (candidates, 2)), axis=1)
        snap = rng.random((candidates, 2)) < 0.5  # half the ends at the nearest vertex
        x = np.sort(np.where(snap, s[np.abs(x[..., None] - s).argmin(-1)], x), axis=1)
        Q = _round(P, s, x[:, 0], x[:, 1], is_valid, resolution, stride, min_gain * s[-1])
        idle = idle + 1 if Q is None else 0
        P = P if Q is None else Q
    return _vertices(P, is_valid, resolution, stride)


__all__ = ["shortcut_path"]
