"""Serving grid cells from their neighbours' motions, and choosing which cells OMPL plans first.

Cells the batch candidates cannot serve cluster (behind the same obstacle, next to the same virtual
storage box), and a motion found for one of them almost always serves its neighbours too: the
neighbour's stored motion plus a short chart segment to (approach) or from (retract) the cell. So the
OMPL fill-in runs in waves: a spread-out subset of the cells still in need (`spread`), then one
batched check of neighbour candidates for all the others (`NeighbourReuse`), repeated until every cell
is served or was planned by OMPL itself. OMPL then plans only what no neighbour can serve.
"""

from __future__ import annotations

import math

import numpy as np

from jaxplan.paths import pad_paths
from jaxplan.planning.chart import VerticalChart, realize
from jaxplan.planning.checker import paths_valid
from jaxplan.planning.params import CheckParams
from jaxplan.robot import Robot
from jaxplan.scene import Scene


def spread(q: np.ndarray, spacing: float) -> np.ndarray:
    """Greedy subset of configurations ``q (N, dof)`` no two of which are closer than ``spacing`` [rad,
    Euclidean in joint space], in input order: indices ``(S,)``. ``spacing <= 0`` keeps all of them."""
    q = np.asarray(q, np.float64)
    if spacing <= 0 or len(q) == 0:
        return np.arange(len(q))
    keep: list[int] = []
    for i in range(len(q)):
        if not keep or np.linalg.norm(q[keep] - q[i], axis=1).min() >= spacing:
            keep.append(i)
    return np.asarray(keep, int)


class NeighbourReuse:
    """Candidate motions from served neighbours for one motion kind, checked in batches.

    ``kind`` "approach": the neighbour's path to its cell, then the chart segment to this cell;
    "retract": the segment from this cell to the neighbour's, then the neighbour's path (the object
    attached). Neighbours farther than ``reach`` [rad, joint space] are not used (a long detour is a
    poor motion); a pair (cell, neighbour) is checked at most once.
    """

    def __init__(self, robot: Robot, scene: Scene, check: CheckParams, chart: VerticalChart, q_cell: np.ndarray,
                 vboxes: np.ndarray, kind: str, attached: np.ndarray | None = None,
                 vboxes_attached: np.ndarray | None = None, k: int = 3, reach: float = 1.0):
        if kind not in ("approach", "retract"):
            raise ValueError(f"kind must be 'approach' or 'retract', got {kind!r}")
        self.robot, self.scene, self.check, self.chart, self.kind = robot, scene, check, chart, kind
        self.k, self.reach = k, reach
        self.q = np.asarray(q_cell, np.float64)
        self.vboxes, self.attached, self.vboxes_attached = vboxes, attached, vboxes_attached
        self.tried: set[tuple[int, int]] = set()

    def _candidates(self, need: np.ndarray, served: np.ndarray) -> list[tuple[int, int]]:
        pairs = []
        qs = self.q[served]
        rows = max(1, (1 << 20) // max(1, len(served)))  # distance blocks of about a million entries
        for s in range(0, len(need), rows):
            block = need[s : s + rows]
            D = np.sqrt(((self.q[block][:, None] - qs[None]) ** 2).sum(-1))  # (block, served)
            order = np.argsort(D, axis=1, kind="stable")
            for i, c in enumerate(block.tolist()):
                o = order[i][D[i, order[i]] <= self.reach]
                fresh = [int(n) for n in served[o] if (c, int(n)) not in self.tried]
                pairs += [(c, n) for n in fresh[: self.k]]
        return pairs

    def serve(self, paths: list, need: np.ndarray) -> dict[int, np.ndarray]:
        """Paths for cells in ``need`` from their ``k`` nearest served cells (``paths[n]`` not None), in
        rounds until no round serves another cell (a cell served in one round serves in the next).
        ``paths`` is the grid's list of joint paths of this kind (``(T, dof)`` or None); it is not changed.
        Returns ``{cell: path}`` for the cells served."""
        if self.k <= 0:
            return {}
        paths = list(paths)
        need = np.asarray([c for c in need if paths[c] is None], int)
        out: dict[int, np.ndarray] = {}
        res = math.radians(self.check.resolution_deg)
        while len(need):
            served = np.asarray([i for i, p in enumerate(paths) if p is not None], int)
            if len(served) == 0:
                break
            pairs = self._candidates(need, served)
            if not pairs:
                break
            self.tried.update(pairs)
            cs = np.asarray([c for c, _ in pairs])
            ns = np.asarray([n for _, n in pairs])
            ends = (self.q[cs], self.q[ns]) if self.kind == "retract" else (self.q[ns], self.q[cs])
            segs = realize(self.robot, self.chart, np.stack(ends, 1), res)
            if self.kind == "retract":
                full = [np.concatenate([s, paths[n][1:]]) for s, n in zip(segs, ns)]
            else:
                full = [np.concatenate([paths[n], s[1:]]) for s, n in zip(segs, ns)]
            P, L = pad_paths(full, self.robot.dof)
            ok = paths_valid(self.robot, self.scene, P, L, self.check, self.vboxes[cs], self.attached,
                             None if self.vboxes_attached is None else self.vboxes_attached[cs])
            new = 0
            for i in np.nonzero(ok)[0]:
                c = int(cs[i])
                if c not in out:  # the nearest valid neighbour wins
                    out[c] = paths[c] = P[i, : L[i]]
                    new += 1
            if new == 0:
                break
            need = np.asarray([c for c in need if paths[c] is None], int)
        return out


__all__ = ["NeighbourReuse", "spread"]
