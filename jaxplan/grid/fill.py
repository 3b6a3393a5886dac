"""OMPL fill-in of the grid cells the batch candidates could not serve, sharded over an executor, resumable.

Each job plans one motion in the tool-vertical chart's 4 coordinates with the same batched checker the
batch phase used (`jaxplan.grid.worker`). Finished shards are written to a `ResumeStore` as they arrive,
so an interrupted run loses at most the shards in flight.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from jaxplan._files import atomic_write
from jaxplan.grid.executors import Executor, LocalExecutor
from jaxplan.grid.params import GridParams
from jaxplan.grid.worker import Job, JobResult, worker_inputs
from jaxplan.planning.chart import VerticalChart
from jaxplan.robot import Robot
from jaxplan.scene import Scene


class ResumeStore:
    """Finished fill-in jobs on disk: one ``.npz`` per shard under ``directory/fill-<fingerprint>/``."""

    def __init__(self, directory: str | os.PathLike, fingerprint: str):
        self.dir = Path(directory) / f"fill-{fingerprint}"
        self.dir.mkdir(parents=True, exist_ok=True)

    def load(self) -> dict[Job, JobResult]:
        out: dict[Job, JobResult] = {}
        for f in sorted(self.dir.glob("chunk-*.npz")):
            try:
                with np.load(f) as z:
                    for i, (c, k) in enumerate(zip(z["cells"], z["kinds"])):
                        n = int(z["lengths"][i])
                        path = z[f"path{i}"] if n > 0 else None
                        out[(int(c), str(k))] = (path, float(z["times"][i]))
            except (OSError, ValueError, KeyError, EOFError):
                f.unlink(missing_ok=True)  # a shard cut short by a kill: recompute it
        return out

    def add(self, results: dict[Job, JobResult]) -> None:
        if not results:
            return
        keys = sorted(results)
        arrays: dict[str, Any] = {
            "cells": np.array([c for c, _ in keys]),
            "kinds": np.array([k for _, k in keys]),
            "times": np.array([results[k][1] for k in keys]),
            "lengths": np.array([0 if results[k][0] is None else len(results[k][0]) for k in keys]),
        }
        for i, k in enumerate(keys):
            if results[k][0] is not None:
                arrays[f"path{i}"] = results[k][0]
        with atomic_write(self.dir / f"chunk-{keys[0][0]:06d}-{keys[0][1]}-{len(keys)}.npz", "wb") as fh:
            np.savez(fh, **arrays)


def fill_in(robot: Robot, scene: Scene, params: GridParams, chart: VerticalChart, q_cell: np.ndarray,
            boxes: dict[str, np.ndarray], jobs: list[Job], *, workers: int = 1, store: ResumeStore | None = None,
            progress=None, executor: Executor | None = None) -> dict[Job, JobResult]:
    """Plan every ``(cell, kind)`` job; returns ``{job: (path or None, seconds)}``.

    ``q_cell (M, dof)`` and ``boxes`` (`TaskGeometry.virtual_boxes`) are the grid's; the jobs are cut into
    shards of at most ``executor.chunk_jobs`` (default: a `LocalExecutor` of ``workers``); every shard is added to
    ``store`` as soon as it arrives, and jobs already in ``store`` are skipped. Each job is seeded by its
    cell and kind alone, so the results do not depend on the executor.
    """
    if executor is None:
        with LocalExecutor(workers) as own:
            return fill_in(robot, scene, params, chart, q_cell, boxes, jobs, store=store, progress=progress,
                           executor=own)
    results: dict[Job, JobResult] = {}
    if store is not None:
        done = store.load()
        results.update({j: done[j] for j in jobs if j in done})
    todo = [j for j in jobs if j not in results]
    total = len(jobs)
    init = worker_inputs(robot, scene, params, chart, q_cell, boxes)
    # Shards no larger than the executor's, and small enough that every worker gets a few (one long job in a
    # big shard would bound the wave's wall time).
    par = getattr(executor, "workers", None) or 1
    n = max(1, min(executor.chunk_jobs, math.ceil(len(todo) / (3 * par))))
    chunks = [todo[i : i + n] for i in range(0, len(todo), n)]
    t0 = time.perf_counter()
    n0 = len(results)

    def report():
        ok = sum(1 for p, _ in results.values() if p is not None)
        done = len(results)
        rate = (done - n0) / max(time.perf_counter() - t0, 1e-9)
        eta = (total - done) / rate if rate > 0 else float("nan")
        if progress is not None:
            progress("ompl", done, total, {"ok": ok, "failed": done - ok, "rate": rate, "eta_s": eta})

    report()
    if not chunks:
        return results
    shards = executor.map_chunks(init, chunks)
    try:
        for r in shards:
            results.update(r)
            if store is not None:
                store.add(r)
            report()
    finally:
        close = getattr(shards, "close", None)
        if close is not None:
            close()  # cancels the shards in flight when the loop above stopped early
    return results


__all__ = ["ResumeStore", "fill_in"]
