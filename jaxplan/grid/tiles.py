"""A grid in tiles: the whole pipeline run per block of poses, so that workers share all of it (issue 14).

The fill-in alone is too small a part of a dense grid to scale out (its OMPL shards are seconds; the batch
phase, the neighbour reuse, the shortcuts and the verification are minutes, on the driver). In tiles, each
worker computes a compact block of the workspace end to end (`jaxplan.grid.compute.compute_tile`) and the
driver only merges. A tile is cut by recursive bisection of the lattice positions along the longest axis
(all yaws of a position stay together), so neighbour reuse still finds neighbours inside it; motions are
not shared across tile borders. The tiling depends on the tile count alone, never on the workers, so any
executor gives the same grid; they are submitted heaviest first by a cheap estimate of their cost
(`jaxplan.grid.compute.tile_order`), so that no costly tile starts last. Finished tiles are kept on disk (`TileStore`): an interrupted
run loses at most the tiles in flight.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np

from jaxplan.errors import GridFileError
from jaxplan.grid.store import CellGrid
from jaxplan.paths import pad_paths
from jaxplan.robot import Robot
from jaxplan.workspace import PoseGrid, WorkspaceSpec

ARRAY_MERGE = ("poses", "q", "status", "approach_len", "retract_len", "plan_time", "path_length", "source", "aabb")
"""`CellGrid` arrays merged by scattering rows (the padded paths are re-padded to the longest tile's)."""


def tile_indices(grid: PoseGrid, tiles: int) -> list[np.ndarray]:
    """Pose indices ``(M_i,)`` of each of ``tiles`` compact blocks, together every pose once, sorted.

    Positions (with all their yaws) are split in two along the axis of largest extent, in proportion to
    the tile counts of the two halves, until each block is one tile; sizes differ by at most one position.
    """
    if tiles < 1:
        raise ValueError(f"tiles must be >= 1, got {tiles}")
    pos, inverse = np.unique(np.round(grid.positions, 9), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    if tiles > len(pos):
        raise ValueError(f"{tiles} tiles for a grid of {len(pos)} positions: at most one tile per position")
    blocks: list[np.ndarray] = []

    def split(ids: np.ndarray, k: int) -> None:
        if k == 1:
            blocks.append(ids)
            return
        p = pos[ids]
        axis = int(np.argmax(p.max(0) - p.min(0)))
        order = ids[np.lexsort((p[:, (axis + 2) % 3], p[:, (axis + 1) % 3], p[:, axis]))]
        k1 = k // 2
        n1 = int(round(len(ids) * k1 / k))
        split(order[:n1], k1)
        split(order[n1:], k - k1)

    split(np.arange(len(pos)), tiles)
    by_position = np.argsort(inverse, kind="stable")
    starts = np.searchsorted(inverse[by_position], np.arange(len(pos) + 1))
    return [np.sort(np.concatenate([by_position[starts[i] : starts[i + 1]] for i in b])) for b in blocks]


def subset(grid: PoseGrid, index: np.ndarray) -> PoseGrid:
    """The poses ``index (N,)`` of ``grid``."""
    return PoseGrid(grid.positions[index], grid.yaws[index], grid.poses[index])


def merge_tiles(spec: WorkspaceSpec, grid: PoseGrid, index: list[np.ndarray], parts: list[CellGrid]) -> CellGrid:
    """One `CellGrid` of all of ``grid`` from the tiles ``parts`` (tile ``i`` holds the poses ``index[i]``).

    Timings and reachability counts are summed over the tiles (worker seconds, not wall time)."""
    M = len(grid)
    first = parts[0]
    out = {}
    for f in ARRAY_MERGE:
        a = getattr(first, f)
        full = np.zeros((M,) + a.shape[1:], a.dtype)
        for idx, p in zip(index, parts):
            full[idx] = getattr(p, f)
        out[f] = full
    for f, n in (("approach", "approach_len"), ("retract", "retract_len")):
        paths: list[np.ndarray | None] = [None] * M
        for idx, p in zip(index, parts):
            P, L = getattr(p, f), getattr(p, n)
            for c, k in zip(idx.tolist(), range(len(idx))):
                paths[c] = P[k, : L[k]] if L[k] > 0 else None
        out[f], _ = pad_paths(paths, first.q.shape[1], getattr(first, f).dtype)  # re-padded to the longest tile's
    params = {"grid": first.params["grid"]}
    timings: dict[str, float] = {}
    for p in parts:
        for k, v in p.params["timings"].items():
            timings[k] = timings.get(k, 0) + v
    params["timings"] = timings
    for k in ("ik_reachable", "reachable_on_chart"):
        params[k] = int(sum(p.params[k] for p in parts))
    return dataclasses.replace(first, name=spec.name, spec=spec, params=params, **out)


class TileStore:
    """Finished tiles on disk: ``directory/tiles-<fingerprint>-<count>/tile-<i>`` (each a saved `CellGrid`)."""

    def __init__(self, directory: str | Path, fingerprint: str, tiles: int):
        self.dir = Path(directory) / f"tiles-{fingerprint}-{tiles}"
        self.dir.mkdir(parents=True, exist_ok=True)

    def path(self, i: int) -> Path:
        return self.dir / f"tile-{i:04d}"

    def work(self, i: int) -> Path:
        """Where tile ``i``'s own fill-in keeps its finished OMPL jobs."""
        return self.dir / f"work-{i:04d}"

    def load(self, i: int, robot: Robot, size: int) -> CellGrid | None:
        """Tile ``i`` if it was finished (``size`` poses, this robot), else None (a damaged one is dropped)."""
        p = self.path(i)
        if not p.exists():
            return None
        try:
            g = CellGrid.load(p, robot)
        except GridFileError:
            shutil.rmtree(p, ignore_errors=True)
            return None
        return g if len(g) == size else None

    def add(self, i: int, g: CellGrid) -> None:
        g.save(self.path(i))
        shutil.rmtree(self.work(i), ignore_errors=True)


__all__ = ["TileStore", "merge_tiles", "subset", "tile_indices"]
