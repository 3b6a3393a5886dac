"""Shortening the stored motions offline: chart shortcuts, checked in batches.

The batch candidates and the fill-in leave detours in some stored motions: a retract via the lift point or
the initial configuration, a neighbour's motion plus the segment to it, an OMPL path. Every round tries one
cut on every motion with a corner, in turn: from a random point along it (an arc-length position, so a cut
may start inside a segment) to its end; from its start to a random point; between two random points. The part cut is replaced by the chart segment joining its ends if that shortens
the estimated executed time (`jaxplan.paths.path_durations`) and the changed part is clear: one batched dense
check per round for all motions (the object attached for retracts). The changed part is checked with the
same sampling the grid's verification uses, so a shortcut never costs a cell.
"""

from __future__ import annotations

import math

import numpy as np

from jaxplan.paths import pad_paths, path_corners, polyline_durations
from jaxplan.planning.chart import VerticalChart, realize
from jaxplan.planning.checker import paths_valid
from jaxplan.planning.params import CheckParams
from jaxplan.robot import Robot
from jaxplan.scene import Scene

MIN_GAIN = 0.01
"""A shortcut is kept only if it saves at least this share of the motion's estimated duration."""


def _at(path: np.ndarray, cum: np.ndarray, s: float) -> tuple[int, np.ndarray]:
    """The segment index ``i`` holding arc position ``s`` and the point there (``path (T, dof)``,
    ``cum (T,)`` its cumulative arc length)."""
    i = int(np.clip(np.searchsorted(cum, s, "right") - 1, 0, len(path) - 2))
    L = cum[i + 1] - cum[i]
    t = 0.0 if L <= 1e-12 else (s - cum[i]) / L
    return i, path[i] + (path[i + 1] - path[i]) * t


def _joined(*parts: np.ndarray) -> np.ndarray:
    """The polylines ``parts`` end to end, a state equal to the one before it dropped."""
    p = np.concatenate(parts)
    keep = np.concatenate([[True], np.abs(np.diff(p, axis=0)).max(axis=1) > 1e-9])
    return p[keep]


def _cornered(robot: Robot, paths: list, cells: list) -> list:
    """The ``cells`` whose path has a corner (a chart-straight motion, however densely sampled, has none)."""
    if not cells:
        return []
    P, L = pad_paths([paths[c] for c in cells], robot.dof, np.float64)
    return [c for c, k in zip(cells, path_corners(P, L)) if k > 0]


def _durations(robot: Robot, paths: list) -> np.ndarray:
    """`path_durations` of a list of paths (dense paths vary a lot in length: `polyline_durations`)."""
    return polyline_durations(paths, np.asarray(robot.velocity, np.float64), np.asarray(robot.acceleration, np.float64))


def shortcut(robot: Robot, scene: Scene, check: CheckParams, chart: VerticalChart, paths: list,
             vboxes: np.ndarray, rounds: int, rng: np.random.Generator, attached: np.ndarray | None = None,
             vboxes_attached: np.ndarray | None = None) -> tuple[list, int]:
    """Shortened copies of the joint paths ``paths`` (``(T, dof)`` or None per cell; endpoints kept) and the
    number of paths shortened. ``vboxes (M, V, 6)`` (and ``vboxes_attached``) are the cells' virtual boxes,
    ``attached`` the object held (retracts)."""
    out = [None if p is None else np.asarray(p, np.float32) for p in paths]
    res = math.radians(check.resolution_deg)
    active = _cornered(robot, out, [c for c, p in enumerate(out) if p is not None and len(p) >= 3])
    cur = dict(zip(active, _durations(robot, [out[c] for c in active])))
    changed: set[int] = set()
    for r in range(rounds):
        if not active:
            break
        cand, parts, cells = [], [], []
        for c in active:
            p = out[c].astype(np.float64)
            cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
            # Rounds take turns: a cut from a random point to the end, from the start to a random point, between
            # two random points (around a via point). A cut ending inside a segment adds a corner, which is not
            # worth it where one corner (a lift point) is the whole detour.
            a, b = np.sort(rng.uniform(0.0, cum[-1], 2))
            if r % 3 == 0:
                b = cum[-1]
            elif r % 3 == 1:
                a = 0.0
            ia, pa = _at(p, cum, a)
            ib, pb = _at(p, cum, b)
            if ib - ia < 1:  # both in one segment: nothing to cut
                continue
            cells.append(c)
            parts.append((p[: ia + 1], pa, pb, p[ib + 1:]))
        better: list[int] = []
        if cells:
            segs = realize(robot, chart, np.stack([np.stack([pa, pb]) for _, pa, pb, _ in parts]), res)
            cand = [_joined(head, seg, tail).astype(np.float32) for (head, _, _, tail), seg in zip(parts, segs)]
            new_d = _durations(robot, cand)
            worth = [i for i, c in enumerate(cells) if new_d[i] <= (1.0 - MIN_GAIN) * cur[c]]
            if worth:
                # The changed part: from the last kept corner before the cut to the first kept one after it (the
                # same segments, sampled the same way, as the verification of the whole motion will see).
                P, L = pad_paths([_joined(parts[i][0][-1:], segs[i], parts[i][3][:1]) for i in worth], robot.dof)
                cs = np.asarray([cells[i] for i in worth])
                ok = paths_valid(robot, scene, P, L, check, vboxes[cs], attached,
                                 None if vboxes_attached is None else vboxes_attached[cs])
                for i in np.nonzero(ok)[0]:
                    c = int(cs[i])
                    out[c], cur[c] = cand[worth[i]], float(new_d[worth[i]])
                    better.append(c)
        changed.update(better)
        active = sorted([c for c in active if c not in better] + _cornered(robot, out, better))
    return out, len(changed)


__all__ = ["MIN_GAIN", "shortcut"]
