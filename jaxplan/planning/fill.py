"""OMPL fill-in of the grid cells the batch candidates could not serve, sharded over an executor, resumable.

Each job plans one motion (approach: initial → cell, or retract: cell → final) in the tool-vertical
chart's 4 coordinates with the same batched checker the batch phase used, so the tilt constraint holds
by construction and the validity of every edge is one JAX call. Finished chunks of jobs are written to
a `ResumeStore` as they arrive, so an interrupted run loses at most the chunks in flight.

Executors: `LocalExecutor` (a process pool on this machine) and, with the ``ray`` extra,
`jaxplan.planning.ray_executor.RayExecutor` (the same shards as Ray tasks on a cluster).
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing as mp
import os
import tempfile
import time
from pathlib import Path
from typing import Any, Iterator, Protocol

import jax
import numpy as np

from jaxplan.planning.constrained import from_joints, to_joints

CHUNK_JOBS = 8
_to_joints = jax.jit(to_joints)
_from_joints = jax.jit(from_joints)


class ResumeStore:
    """Finished fill-in jobs on disk: one ``.npz`` per chunk under ``directory/<fingerprint>/``."""

    def __init__(self, directory: str | os.PathLike, fingerprint: str):
        self.dir = Path(directory) / f"fill-{fingerprint}"
        self.dir.mkdir(parents=True, exist_ok=True)

    def load(self) -> dict[tuple[int, str], tuple[np.ndarray | None, float]]:
        out: dict[tuple[int, str], tuple[np.ndarray | None, float]] = {}
        for f in sorted(self.dir.glob("chunk-*.npz")):
            try:
                with np.load(f) as z:
                    for i, (c, k) in enumerate(zip(z["cells"], z["kinds"])):
                        n = int(z["lengths"][i])
                        path = z[f"path{i}"] if n > 0 else None
                        out[(int(c), str(k))] = (path, float(z["times"][i]))
            except (OSError, ValueError, KeyError):
                f.unlink(missing_ok=True)  # a chunk cut short by a kill: recompute it
        return out

    def add(self, results: dict[tuple[int, str], tuple[np.ndarray | None, float]]) -> None:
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
        fd, tmp = tempfile.mkstemp(dir=self.dir, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, self.dir / f"chunk-{keys[0][0]:06d}-{keys[0][1]}-{len(keys)}.npz")


# --------------------------------------------------------------------------------------------------
# Worker side


_W: dict[str, Any] = {}


def _init_worker(robot, spec, params, scene, chart, q_cell, boxes, obj) -> None:
    # Each worker is single-threaded: the pool supplies the parallelism.
    _W.update(robot=robot, spec=spec, params=params, scene=scene, chart=chart, q_cell=q_cell, boxes=boxes, obj=obj)
    _warm_up(robot, scene, params, chart, boxes, obj)


def _warm_up(robot, scene, params, chart, boxes, obj) -> None:
    """Compile the checker shapes OMPL's callbacks use (single states, edges) before any timed planning:
    compilation inside a planner's time limit would make results depend on which worker ran a job."""
    from jaxplan.planning.checker import states_valid

    check = params.check()
    q = np.asarray(robot.q_initial, np.float32)[None]
    u = np.asarray(_from_joints(robot, chart, q))
    _to_joints(robot, chart, u)
    for n in (1, 100, 200):
        qs = np.repeat(q, n, 0)
        states_valid(robot, scene, qs, check, boxes["storage"][0])
        states_valid(robot, scene, qs, check, boxes["storage"][0], obj, boxes["storage_attached"][0])


def plan_motion(
    robot, scene, params, chart, q_start, q_goal, vboxes, attached, vboxes_att, seed, try_direct: bool = True
) -> tuple[np.ndarray | None, float]:
    """Plan one motion on the chart with OMPL; returns joint waypoints (or None) and the time spent."""
    from jaxplan.grid import realize
    from jaxplan.planning import PlannerConfig, plan
    from jaxplan.planning.checker import states_valid

    check = params.check()

    def is_valid(U: np.ndarray) -> np.ndarray:
        q = np.asarray(_to_joints(robot, chart, np.asarray(U, np.float32)))
        return states_valid(robot, scene, q, check, vboxes, attached, vboxes_att)

    u0 = np.asarray(_from_joints(robot, chart, np.asarray(q_start, np.float32)), np.float64)
    u1 = np.asarray(_from_joints(robot, chart, np.asarray(q_goal, np.float32)), np.float64)
    lo = np.asarray(robot.restrict_lower, np.float64)[:4].copy()
    hi = np.asarray(robot.restrict_upper, np.float64)[:4].copy()
    if chart.family == "ur":
        lo[3], hi[3] = robot.restrict_lower[5], robot.restrict_upper[5]
    else:
        lo[3], hi[3] = -10.0, 10.0
    # The 4th coordinate (wrist 3 / yaw) needs no more than a half turn beyond the endpoints.
    lo[3] = max(lo[3], min(u0[3], u1[3]) - math.pi)
    hi[3] = min(hi[3], max(u0[3], u1[3]) + math.pi)
    lo, hi = np.minimum(lo, np.minimum(u0, u1)), np.maximum(hi, np.maximum(u0, u1))
    cfg = PlannerConfig(
        planner=params.planner, time_limit=params.time_limit, attempts=params.attempts, repeats=params.repeats,
        simplify=params.simplify, resolution=math.radians(params.resolution_deg) / 2, seed=seed,
        try_direct=try_direct,
    )
    res = plan(u0, u1, lo, hi, is_valid, cfg)
    if not res.success:
        return None, res.planning_time
    corners = np.array(_to_joints(robot, chart, res.path.astype(np.float32)))
    corners[0], corners[-1] = q_start, q_goal
    path = realize(robot, chart, corners[None], math.radians(params.resolution_deg))[0]
    return path, res.planning_time


def _run_chunk(jobs: list[tuple[int, str]]) -> dict[tuple[int, str], tuple[np.ndarray | None, float]]:
    w = _W
    robot, params, chart = w["robot"], w["params"], w["chart"]
    out = {}
    for c, kind in jobs:
        if kind == "approach":
            args = (robot.q_initial, w["q_cell"][c], w["boxes"]["storage"][c], None, None)
        else:
            args = (w["q_cell"][c], robot.q_final, w["boxes"]["storage"][c], w["obj"], w["boxes"]["storage_attached"][c])
        q0, q1, vb, att, vba = args
        out[(c, kind)] = plan_motion(robot, w["scene"], params, chart, np.asarray(q0), np.asarray(q1), vb, att, vba,
                                     params.seed + 2 * c + (kind == "retract"))
    return out


# --------------------------------------------------------------------------------------------------
# Driver side


Job = tuple[int, str]
"""One fill-in job: ``(cell index, "approach" | "retract")``."""
JobResult = tuple[np.ndarray | None, float]
"""Its joint path ``(T, dof)`` (None if OMPL failed) and the planning time [s]."""

_SINGLE_THREAD_XLA = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"


class Executor(Protocol):
    """Where the fill-in shards run. ``map_chunks`` yields each shard's results as it finishes (any
    order); the driver (`fill_in`) checkpoints them on arrival. Closing the iterator early (an error or
    Ctrl-C in the driver) cancels the shards still running."""

    chunk_jobs: int
    """Jobs per shard (and per checkpoint file)."""

    def map_chunks(self, init: tuple, chunks: list[list[Job]]) -> Iterator[dict[Job, JobResult]]: ...


class LocalExecutor:
    """The fill-in on this machine: inline for ``workers <= 1``, else a spawn process pool whose
    processes load the robot once (pool initializer) and run single-threaded XLA."""

    def __init__(self, workers: int = 1, chunk_jobs: int = CHUNK_JOBS):
        if workers < 1 or chunk_jobs < 1:
            raise ValueError(f"LocalExecutor needs workers >= 1 and chunk_jobs >= 1, got {workers}, {chunk_jobs}")
        self.workers, self.chunk_jobs = workers, chunk_jobs

    def map_chunks(self, init: tuple, chunks: list[list[Job]]) -> Iterator[dict[Job, JobResult]]:
        if not chunks:
            return
        if self.workers <= 1:
            _init_worker(*init)
            for ch in chunks:
                yield _run_chunk(ch)
            return
        ctx = mp.get_context("spawn")  # JAX is not fork-safe
        env_flags = os.environ.get("XLA_FLAGS", "")
        os.environ["XLA_FLAGS"] = (env_flags + " " + _SINGLE_THREAD_XLA).strip()
        try:
            with cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=_init_worker,
                                        initargs=init) as ex:
                futs = [ex.submit(_run_chunk, ch) for ch in chunks]
                try:
                    for f in cf.as_completed(futs):
                        yield f.result()
                except BaseException:  # includes GeneratorExit: the driver stopped listening
                    for f in futs:
                        f.cancel()
                    raise
        finally:
            os.environ["XLA_FLAGS"] = env_flags


EXECUTORS = ("local", "ray")


def make_executor(name: str, workers: int = 1, address: str | None = None) -> Executor:
    """``"local"`` (process pool of ``workers``) or ``"ray"`` (``workers`` concurrent shards, 0 = every
    CPU of the cluster; ``address`` of a running cluster, None = ``RAY_ADDRESS`` or a local instance)."""
    if name == "local":
        if address is not None:
            raise ValueError("--ray-address needs --executor ray")
        return LocalExecutor(workers)
    if name == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ValueError("executor 'ray' needs Ray, which is not installed: pip install 'jaxplan[ray]'") from None
        from jaxplan.planning.ray_executor import RayExecutor

        return RayExecutor(address=address, workers=workers or None)
    raise ValueError(f"unknown executor {name!r}; choose one of {list(EXECUTORS)}")


def fill_in(robot, spec, params, scene, chart, q_cell, jobs, *, workers=1, store=None, progress=None,
            executor: Executor | None = None):
    """Plan every ``(cell, kind)`` job; returns ``{job: (path or None, seconds)}``.

    The jobs are cut into shards of ``executor.chunk_jobs`` (default: a `LocalExecutor` of ``workers``);
    every shard is added to ``store`` as soon as it arrives, and jobs already in ``store`` are skipped.
    Each job is seeded by its cell and kind alone, so the results do not depend on the executor.
    """
    from jaxplan.grid import object_spheres, task_boxes
    from jaxplan.workspace import PoseGrid

    executor = executor if executor is not None else LocalExecutor(workers)
    results: dict[Job, JobResult] = {}
    if store is not None:
        done = store.load()
        results.update({j: done[j] for j in jobs if j in done})
    todo = [j for j in jobs if j not in results]
    total = len(jobs)
    positions = PoseGrid.from_spec(spec).positions
    boxes = task_boxes(spec, params, positions)
    obj = object_spheres(params)
    init = (robot, spec, params, scene, chart, np.asarray(q_cell), boxes, obj)
    n = executor.chunk_jobs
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
