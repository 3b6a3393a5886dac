"""The body of a fill-in worker process: the inputs of one grid loaded once, then jobs planned one by one.

Used by every executor (`jaxplan.grid.executors.LocalExecutor`'s process pool, and Ray tasks in
`jaxplan.grid.ray_executor`). A job plans one motion (approach: initial → cell, or retract: cell → final
with the object attached) on the tool-vertical chart with `jaxplan.planning.motion.plan_motion`, seeded
by its cell and kind alone, so the result does not depend on the worker that ran it.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from jaxplan.grid.params import GridParams
from jaxplan.planning.chart import VerticalChart
from jaxplan.planning.motion import plan_motion, warm_up_motion_checks
from jaxplan.robot import Robot
from jaxplan.scene import Scene

Job = tuple[int, str]
"""One fill-in job: ``(cell index, "approach" | "retract")``."""
JobResult = tuple[np.ndarray | None, float]
"""Its joint path ``(T, dof)`` (None if OMPL failed) and the planning time [s]."""

CHUNK_JOBS = 8
"""Default jobs per shard (and per checkpoint file)."""

SINGLE_THREAD_XLA = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
"""XLA flags of a worker process: the pool supplies the parallelism, each worker runs one thread."""


def single_thread_env(environ: dict[str, str]) -> dict[str, str]:
    """The environment variables a worker process starts with, from its parent's ``environ``: `SINGLE_THREAD_XLA`
    added to ``XLA_FLAGS``. (The JAX CPU client's intra-op pool keeps one thread per core regardless: a worker alone
    keeps ~1.12 cores of a 2-core machine busy. ``PJRT_NPROC=1`` would make it one thread, but a lone worker then
    took 1.25–1.6× as long per tile on this VM as each of two workers at once, measured at 416104c: not used.)"""
    return {"XLA_FLAGS": (environ.get("XLA_FLAGS", "") + " " + SINGLE_THREAD_XLA).strip()}


PARENT_POLL_S = 1.0
"""How often a pool's worker checks that the process that started it is still alive [s] (`watch_parent`)."""

_STATE: dict[str, Any] = {}
"""This process's loaded inputs (set by `init_worker`)."""


def worker_inputs(robot: Robot, scene: Scene, params: GridParams, chart: VerticalChart, q_cell: np.ndarray,
                  boxes: dict[str, np.ndarray]) -> tuple:
    """The picklable tuple every worker is initialised with (`init_worker`)."""
    return (robot, scene, params, chart, np.asarray(q_cell), boxes)


def same_inputs(a: tuple | None, b: tuple) -> bool:
    """Whether two `worker_inputs` tuples hold the very same objects (the waves of one grid), so that loaded
    workers can keep them."""
    return a is not None and len(a) == len(b) and all(x is y for x, y in zip(a, b))


def init_worker(robot: Robot, scene: Scene, params: GridParams, chart: VerticalChart, q_cell: np.ndarray,
                boxes: dict[str, np.ndarray]) -> None:
    """Load one grid's inputs into this process and compile the checker shapes OMPL's callbacks use."""
    obj = params.geometry.object_spheres()
    _STATE.update(robot=robot, scene=scene, params=params, chart=chart, q_cell=q_cell, boxes=boxes, obj=obj)
    with _one_at_a_time():
        warm_up_motion_checks(robot, scene, params.check, chart, boxes["storage"][0], obj, boxes["storage_attached"][0])


def save_inputs(init: tuple) -> str:
    """``init`` (`worker_inputs`) pickled to a new temporary file; returns its path (the caller deletes it, or the
    last worker that reads it: `init_worker_from_file`).

    A process pool's workers read their inputs from this file (`init_worker_from_file`) instead of receiving
    them with the process: CPython's spawn writes the pickled process into a pipe whose read end the parent
    still holds, so a worker that dies while it starts (a script without a main guard) before reading more
    than the pipe's 64 KB left the parent blocked on that write for good. A path always fits."""
    fd, path = tempfile.mkstemp(prefix="jaxplan-worker-inputs-", suffix=".pkl")
    with os.fdopen(fd, "wb") as f:
        pickle.dump(init, f, protocol=pickle.HIGHEST_PROTOCOL)
    return path


def init_worker_from_file(path: str, loaded: Any = None, workers: int = 0) -> None:
    """`init_worker` with the inputs `save_inputs` wrote to ``path``. ``loaded``: a counter shared by the pool's
    ``workers`` processes; the last of them to read the file deletes it, so that no file is left behind even when
    the parent is killed (the pool never starts more than ``workers`` processes, none reads it later)."""
    with open(path, "rb") as f:
        init = pickle.load(f)
    if loaded is not None:
        with loaded.get_lock():
            loaded.value += 1
            last = loaded.value >= workers
        if last:
            with contextlib.suppress(OSError):
                os.unlink(path)
    init_worker(*init)


def watch_parent(parent_pid: int, poll_s: float = PARENT_POLL_S) -> None:
    """End this process (``os._exit(1)``) within ``poll_s`` of its parent ``parent_pid`` ending: nothing else tells a
    pool's worker when its parent is killed (``kill -9``, or ``-TERM``, which runs no cleanup); it would wait for work
    for good, owned by init, holding its loaded inputs (~300 MB)."""
    def watch() -> None:
        while os.getppid() == parent_pid:  # a new parent (init, a subreaper): the one that started us is gone
            time.sleep(poll_s)
        os._exit(1)

    threading.Thread(target=watch, name="jaxplan-watch-parent", daemon=True).start()


def start_worker(parent_pid: int, inputs_file: str | None = None, loaded: Any = None, workers: int = 0) -> None:
    """A process pool's initializer: `watch_parent`, then (``inputs_file`` given) `init_worker_from_file`."""
    watch_parent(parent_pid)
    if inputs_file is not None:
        init_worker_from_file(inputs_file, loaded, workers)


@contextlib.contextmanager
def _one_at_a_time() -> Iterator[None]:
    """Workers that share a persistent compilation cache warm up one after another: the first compiles, the
    others read its code from the cache instead of compiling the same shapes at the same time (on a 2-core
    machine two workers compiling at once took the cores from the batch phase running meanwhile)."""
    import jax

    directory = jax.config.jax_compilation_cache_dir
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock, each worker compiles
        fcntl = None
    if not directory or fcntl is None:
        yield
        return
    Path(directory).mkdir(parents=True, exist_ok=True)
    with open(Path(directory) / "jaxplan-warm-up.lock", "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def run_task(fn: Callable, args: tuple) -> tuple[Any, dict]:
    """``fn(*args)`` and its stats: the body of a whole-pipeline task (a grid tile,
    `jaxplan.grid.compute.compute_tile`) on any executor. ``task_s``: its wall seconds; ``cpu_s``: the CPU seconds
    of every thread of this process meanwhile (a single-threaded worker's XLA and library threads included, so
    ``cpu_s / task_s`` above 1 is work beside its main thread); ``pid``."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args)
    return out, {"task_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0, "pid": os.getpid()}


def run_chunk(jobs: list[Job]) -> dict[Job, JobResult]:
    """Plan the jobs of one shard with the inputs `init_worker` loaded."""
    w = _STATE
    robot, params, chart, boxes = w["robot"], w["params"], w["chart"], w["boxes"]
    out = {}
    for c, kind in jobs:
        if kind == "approach":
            q0, q1, vb, att, vba = robot.q_initial, w["q_cell"][c], boxes["storage"][c], None, None
        else:
            q0, q1, vb, att, vba = w["q_cell"][c], robot.q_final, boxes["storage"][c], w["obj"], boxes["storage_attached"][c]
        seed = params.seed + 2 * c + (kind == "retract")
        path, dt = plan_motion(robot, w["scene"], params.check, params.planner, chart, np.asarray(q0),
                               np.asarray(q1), vb, att, vba, seed=seed if seed >= 1 else None)
        out[(c, kind)] = (path, dt)  # densely re-checked by plan_motion
    return out


__all__ = ["CHUNK_JOBS", "PARENT_POLL_S", "SINGLE_THREAD_XLA", "single_thread_env", "Job", "JobResult", "init_worker",
           "init_worker_from_file", "run_chunk", "run_task", "same_inputs", "save_inputs", "start_worker",
           "watch_parent", "worker_inputs"]
