"""The OMPL fill-in on a Ray cluster (optional extra: ``pip install 'jaxplan[ray]'``).

The driver (`jaxplan.grid.fill.fill_in`) cuts the fill-in jobs into shards; each shard becomes one
Ray task. The task inputs (robot, scene, cell configurations, virtual boxes) are put into the object
store once per grid (the fill-in's waves share them) and passed to the tasks *unresolved*, so a worker process fetches and
loads them only on its first shard and keeps them (and its compiled JAX functions) for the next ones.
At most ``workers`` shards are in flight; results stream back with ``ray.wait`` and are checkpointed by
the driver on arrival (`ResumeStore`). A worker that dies mid-shard is replaced by Ray and the shard
re-run (``max_retries``); since every job is seeded by its cell and kind alone
(``params.seed + 2 * cell + is_retract``), the retried shard gives the same paths, and the driver keeps
exactly one result per job.

Grid tiles (`jaxplan.grid.tiles`) go the same way through `RayExecutor.map_tasks`: each tile one task of one
single-threaded CPU, at most ``workers`` in flight, retried if its worker dies, cancelled if the driver stops.

Cluster use: every node needs jaxplan (and its robot assets) installed at the same version as the
driver; the driver connects with ``address`` (or ``RAY_ADDRESS``).
"""

from __future__ import annotations

import os
import time
import uuid
from typing import Any, Callable, Iterator

from jaxplan.errors import InvalidInput
from jaxplan.grid.worker import (CHUNK_JOBS, Job, JobResult, init_worker, run_chunk, run_task,
                                 same_inputs, single_thread_env)

try:
    import ray
except ImportError as e:  # pragma: no cover - exercised only without the extra
    raise ImportError("jaxplan.grid.ray_executor needs Ray: pip install 'jaxplan[ray]'") from e

_LOADED: dict[str, Any] = {"key": None}
"""Worker side: which task inputs this worker process has loaded (`init_worker`)."""


def _fill_shard(key: str, boxed_init: list, chunk: list[Job]) -> tuple[dict[Job, JobResult], dict]:
    """One shard on a Ray worker: load the inputs once per worker process, then plan the jobs."""
    t0 = time.perf_counter()
    first = _LOADED["key"] != key
    if first:
        init_worker(*ray.get(boxed_init[0]))
        _LOADED["key"] = key
    out = run_chunk(chunk)
    stats = {"jobs": len(chunk), "shard_s": time.perf_counter() - t0, "first_on_worker": first, "pid": os.getpid(),
             "node": ray.get_runtime_context().get_node_id(), "first_job": list(chunk[0])}
    return out, stats


_remote_fill_shard = ray.remote(_fill_shard)


def _task(fn: Callable, args: tuple) -> tuple[Any, dict]:
    out, stats = run_task(fn, args)
    return out, {**stats, "node": ray.get_runtime_context().get_node_id()}


_remote_task = ray.remote(_task)


class RayExecutor:
    """Runs the fill-in shards and grid tiles as Ray tasks (see the module docstring).

    ``address``: a running cluster (``"auto"``, ``"ray://host:10001"``, ``"host:6379"``); None connects
    to ``RAY_ADDRESS`` if set, otherwise starts a local instance (no dashboard). ``workers``: shards in
    flight at once (None = every CPU of the cluster). ``max_retries``: re-runs of a shard whose worker
    died. ``shard_stats`` collects, per finished shard, its job count, seconds on the worker and whether
    it was the worker's first (which includes loading the inputs and compiling).
    """

    def __init__(self, address: str | None = None, workers: int | None = None, chunk_jobs: int = CHUNK_JOBS,
                 max_retries: int = 3):
        if workers is not None and workers < 1:
            raise InvalidInput(f"RayExecutor workers must be >= 1 or None, got {workers}")
        if chunk_jobs < 1 or max_retries < 0:
            raise InvalidInput(f"RayExecutor needs chunk_jobs >= 1 and max_retries >= 0, got {chunk_jobs}, {max_retries}")
        self.address, self.workers, self.chunk_jobs, self.max_retries = address, workers, chunk_jobs, max_retries
        self.shard_stats: list[dict] = []
        self.task_stats: list[dict] = []
        """Per finished `map_tasks` task: its wall and CPU seconds on the worker (``task_s``, ``cpu_s``), pid, node
        and index."""
        self.submitted = 0
        """Shards submitted so far (a retry by Ray is not counted again)."""
        self.rounds = 0
        self._init: tuple | None = None
        self._key, self._boxed = "", []
        """`map_chunks` calls so far; each shard's stats carry its ``round``."""

    def close(self) -> None:
        """Release this grid's inputs in the object store (the driver's reference to them; workers that loaded them
        keep their copy until they load other inputs). Ray stays connected, and the executor can run another grid."""
        self._init, self._key, self._boxed = None, "", []

    def __enter__(self) -> "RayExecutor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _connect(self) -> None:
        if not ray.is_initialized():
            if self.address is None and "RAY_ADDRESS" not in os.environ:
                ray.init(include_dashboard=False, logging_level="warning")
            else:
                ray.init(address=self.address, logging_level="warning")

    local_files = False  # a task may run on another machine

    def _options(self, remote):
        """``remote`` on one single-threaded CPU, retried if its worker dies, with this process's JAX settings."""
        env = {**single_thread_env(os.environ), "JAX_PLATFORMS": os.environ.get("JAX_PLATFORMS", "cpu")}
        if "JAX_COMPILATION_CACHE_DIR" in os.environ:
            env["JAX_COMPILATION_CACHE_DIR"] = os.environ["JAX_COMPILATION_CACHE_DIR"]
        return remote.options(num_cpus=1, max_retries=self.max_retries, retry_exceptions=False,
                              runtime_env={"env_vars": env})

    def _in_flight(self) -> int:
        return self.workers or max(1, int(ray.cluster_resources().get("CPU", 1)))

    def map_tasks(self, fn: Callable, args: list[tuple]) -> Iterator[tuple[int, Any, dict]]:
        if not args:
            return
        self._connect()
        task = self._options(_remote_task)
        todo = iter(enumerate(args))
        pending: dict[Any, int] = {}

        def submit() -> None:
            item = next(todo, None)
            if item is not None:
                pending[task.remote(fn, item[1])] = item[0]

        for _ in range(self._in_flight()):
            submit()
        try:
            while pending:
                (ref,), _ = ray.wait(list(pending), num_returns=1)
                i = pending.pop(ref)
                out, stats = ray.get(ref)
                self.task_stats.append({**stats, "index": i})
                submit()
                yield i, out, stats
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def map_chunks(self, init: tuple, chunks: list[list[Job]]) -> Iterator[dict[Job, JobResult]]:
        if not chunks:
            return
        self._connect()
        n = self._in_flight()
        task = self._options(_remote_fill_shard)
        if not same_inputs(self._init, init):  # a new grid: new inputs in the object store, workers reload
            self._init, self._key, self._boxed = init, uuid.uuid4().hex, [ray.put(init)]
        key, boxed = self._key, self._boxed  # boxed in a list: Ray hands the ref over unresolved
        round_ = self.rounds
        self.rounds += 1
        todo = iter(chunks)
        pending: dict[Any, int] = {}

        def submit() -> None:
            ch = next(todo, None)
            if ch is not None:
                pending[task.remote(key, boxed, ch)] = len(ch)
                self.submitted += 1

        for _ in range(n):
            submit()
        try:
            while pending:
                (ref,), _ = ray.wait(list(pending), num_returns=1)
                pending.pop(ref)
                out, stats = ray.get(ref)
                self.shard_stats.append({**stats, "round": round_})
                submit()
                yield out
        finally:
            for ref in pending:  # the driver stopped early (error, Ctrl-C): do not leave work behind
                ray.cancel(ref, force=True)
