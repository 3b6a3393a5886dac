"""Where the OMPL fill-in shards run: the `Executor` protocol, this machine's process pool, the factory."""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing as mp
import os
import weakref
from typing import Any, Callable, Iterator, Protocol

from jaxplan.errors import InvalidInput
from jaxplan.grid.worker import (CHUNK_JOBS, Job, JobResult, init_worker, run_chunk, run_task,
                                 same_inputs, save_inputs, single_thread_env, start_worker)

EXECUTORS = ("local", "ray")


class Executor(Protocol):
    """Runs fill-in shards. ``map_chunks`` yields each shard's results as it finishes (any order); the
    driver (`jaxplan.grid.fill.fill_in`) checkpoints them on arrival. Closing the iterator early (an
    error or Ctrl-C in the driver) cancels the shards still running."""

    chunk_jobs: int
    """Jobs per shard (and per checkpoint file)."""

    def map_chunks(self, init: tuple, chunks: list[list[Job]]) -> Iterator[dict[Job, JobResult]]: ...

    local_files: bool
    """Whether tasks run on this machine (and may keep files in the driver's checkpoint directory)."""

    def map_tasks(self, fn: Callable, args: list[tuple]) -> Iterator[tuple[int, Any, dict]]:
        """``fn(*a)`` for every ``a`` of ``args`` on single-threaded workers (grid tiles); yields ``(index, result,
        stats)`` as each finishes (any order; stats: ``task_s``, ``cpu_s``, ``pid``: `run_task`). Closing it early
        cancels the rest."""
        ...

    # Optional: ``prepare(init)`` starts loading the workers before the first `map_chunks` (see LocalExecutor);
    # ``close()`` releases what the executor holds (its processes, its inputs), as the grid commands do at the end.


MAIN_GUARD = ("a script that computes a grid with workers > 1 must run it under `if __name__ == \"__main__\":` "
              "(the worker processes are spawned and import the script again)")


def check_not_bootstrapping() -> None:
    """Fail at once in a spawned process that is still importing the parent's main script: there, a script
    without a main guard would compute the grid again before each worker failed (minutes of silent work)."""
    if getattr(mp.current_process(), "_inheriting", False):  # (one line and exit: no traceback per worker)
        raise SystemExit(f"jaxplan worker {os.getpid()}: a grid computation started while the worker was starting: "
                         f"{MAIN_GUARD}")


class LocalExecutor:
    """The fill-in on this machine: inline for ``workers <= 1``, else a spawn process pool whose
    processes load the grid inputs once (pool initializer) and run single-threaded XLA. The pool lives
    across `map_chunks` calls with the same ``init`` (the waves of one grid) until `close` (or until the executor
    is garbage-collected or the interpreter exits, for a caller that never closes it). Each worker process
    exits by itself when this process dies (`jaxplan.grid.worker.watch_parent`)."""

    def __init__(self, workers: int = 1, chunk_jobs: int = CHUNK_JOBS):
        if workers < 1 or chunk_jobs < 1:
            raise InvalidInput(f"LocalExecutor needs workers >= 1 and chunk_jobs >= 1, got {workers}, {chunk_jobs}")
        if workers > 1:
            check_not_bootstrapping()
        self.workers, self.chunk_jobs = workers, chunk_jobs
        self._pool: cf.ProcessPoolExecutor | None = None
        self._init: tuple | None = None
        self._inputs_file: str | None = None  # the pool's inputs on disk (`save_inputs`), deleted with the pool
        self._finalizer: weakref.finalize | None = None  # closes the pool of an executor nobody closed

    local_files = True

    def _pool_for(self, init: tuple | None) -> cf.ProcessPoolExecutor:
        """The pool of processes loaded with ``init`` (None: a plain pool, for `map_tasks`)."""
        if self._pool is not None and (self._init is init or (init is not None and same_inputs(self._init, init))):
            return self._pool
        self.close()
        ctx = mp.get_context("spawn")  # JAX is not fork-safe
        env = single_thread_env(os.environ)
        saved = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
        try:
            loaded = None  # how many workers have read the inputs file (the last one deletes it)
            if init is not None:
                self._inputs_file = save_inputs(init)
                loaded = ctx.Value("i", 0)
            self._pool = cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=start_worker,
                                                initargs=(os.getpid(), self._inputs_file, loaded, self.workers))
            self._finalizer = weakref.finalize(self, _shut_down, self._pool, self._inputs_file)
            for _ in range(self.workers):  # each submit spawns a process (on demand) while the flags are set
                self._pool.submit(int)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        self._init = init
        return self._pool

    def prepare(self, init: tuple) -> None:
        """Start the worker processes now (they load ``init`` and compile while the caller does other work)."""
        if self.workers > 1:
            self._pool_for(init)

    def map_chunks(self, init: tuple, chunks: list[list[Job]]) -> Iterator[dict[Job, JobResult]]:
        if not chunks:
            return
        if self.workers <= 1:
            if not same_inputs(self._init, init):
                init_worker(*init)
                self._init = init
            for ch in chunks:
                yield run_chunk(ch)
            return
        ex = self._pool_for(init)
        for _, out in self._results(ex, lambda: {ex.submit(run_chunk, ch): i for i, ch in enumerate(chunks)}):
            yield out

    def map_tasks(self, fn: Callable, args: list[tuple]) -> Iterator[tuple[int, Any, dict]]:
        if self.workers <= 1:
            for i, a in enumerate(args):
                yield (i, *run_task(fn, a))
            return
        if not args:
            return
        ex = self._pool_for(None)
        for i, (out, stats) in self._results(ex, lambda: {ex.submit(run_task, fn, a): i for i, a in enumerate(args)}):
            yield i, out, stats

    def _results(self, ex: cf.ProcessPoolExecutor, submit_all: Callable[[], dict]) -> Iterator[tuple[int, Any]]:
        """``(index, result)`` of the futures ``submit_all`` submits (``{future: index}``), as they finish."""
        futs: dict = {}
        try:
            try:  # the pool breaks at a submit when a worker died before (e.g. at start-up), else at a result
                futs = submit_all()
                for f in cf.as_completed(futs):
                    yield futs[f], f.result()
            except cf.process.BrokenProcessPool:
                raise RuntimeError("a fill-in worker process died (its error, if it had one, is printed above); "
                                   f"if a script computes this grid: {MAIN_GUARD}") from None
        except BaseException:  # includes GeneratorExit: the driver stopped listening
            for f in futs:
                f.cancel()
            if any(f.running() for f in futs):
                self._terminate()  # a tile can run for minutes: stop it instead of waiting at close
            raise

    def _terminate(self) -> None:
        """End the pool's processes now (what is running is lost; finished results were already yielded)."""
        if self._pool is None:
            return
        for p in list(getattr(self._pool, "_processes", {}).values()):  # the pool has no public way to stop them
            p.terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._forget()

    def close(self) -> None:
        """Shut the process pool down (waiting for nothing still queued)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        self._forget()

    def _forget(self) -> None:
        """Drop the (shut down) pool and its finalizer, and delete its inputs file."""
        if self._finalizer is not None:
            self._finalizer.detach()
        _delete(self._inputs_file)
        self._pool, self._init, self._inputs_file, self._finalizer = None, None, None, None

    def __enter__(self) -> "LocalExecutor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _shut_down(pool: cf.ProcessPoolExecutor, inputs_file: str | None) -> None:
    """`LocalExecutor.close` for an executor that was garbage-collected or is still open at exit: its callers
    need not close it for its pool to end and its inputs file to go. Nobody can receive its results any more, so
    its processes are ended at once (a graceful shutdown waited for workers still loading and compiling, ~20 s)."""
    for p in list((getattr(pool, "_processes", None) or {}).values()):
        p.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    _delete(inputs_file)


def _delete(path: str | None) -> None:
    """Delete the file at ``path`` if there is one (a pool's inputs file; its last worker may have deleted it)."""
    if path is not None:
        with contextlib.suppress(OSError):
            os.unlink(path)


def make_executor(name: str, workers: int = 1, address: str | None = None) -> Executor:
    """``"local"`` (process pool of ``workers``) or ``"ray"`` (``workers`` concurrent shards, 0 = every
    CPU of the cluster; ``address`` of a running cluster, None = ``RAY_ADDRESS`` or a local instance)."""
    if name == "local":
        if address is not None:
            raise InvalidInput("--ray-address needs --executor ray")
        if workers < 1:
            raise InvalidInput(f"--workers must be >= 1 for the local executor, got {workers}")
        return LocalExecutor(workers)
    if name == "ray":
        if workers < 0:
            raise InvalidInput(f"--workers must be >= 0 for the ray executor, got {workers}")
        try:
            import ray  # noqa: F401
        except ImportError:
            raise InvalidInput("executor 'ray' needs Ray, which is not installed: pip install 'jaxplan[ray]'") from None
        from jaxplan.grid.ray_executor import RayExecutor

        return RayExecutor(address=address, workers=workers or None)
    raise InvalidInput(f"unknown executor {name!r}; choose one of {list(EXECUTORS)}")


__all__ = ["CHUNK_JOBS", "EXECUTORS", "Executor", "LocalExecutor", "check_not_bootstrapping", "make_executor"]
