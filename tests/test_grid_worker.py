"""The fill-in worker: workers that share a persistent compilation cache warm up one after another; a worker
that dies while it starts fails the run with the reason instead of hanging it; workers end with their parent,
and no inputs file outlives the executor."""

import os
import signal
import subprocess
import sys
import threading
import time

import jax
import pytest

from jaxplan.grid import worker
from jaxplan.grid.executors import MAIN_GUARD


def test_workers_sharing_a_cache_warm_up_one_at_a_time(tmp_path):
    old = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", str(tmp_path))
    spans = {}

    def warm(name, delay):
        time.sleep(delay)
        with worker._one_at_a_time():
            t = time.perf_counter()
            time.sleep(0.3)
            spans[name] = (t, time.perf_counter())

    try:
        threads = [threading.Thread(target=warm, args=("first", 0.0)), threading.Thread(target=warm, args=("second", 0.05))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        jax.config.update("jax_compilation_cache_dir", old)
    assert spans["second"][0] >= spans["first"][1]  # the second waited for the first to finish
    assert (tmp_path / "jaxplan-warm-up.lock").exists()


NO_MAIN_GUARD = """
import numpy as np
import jaxplan
from jaxplan.grid import GridParams
from jaxplan.grid.executors import LocalExecutor
from jaxplan.grid.worker import worker_inputs
from jaxplan.planning.chart import chart_for
from jaxplan.scene import Scene

robot = jaxplan.load_robot("ur10")
M = 20000  # a grid's inputs of ~1 MB: far more than a pipe holds (64 KB)
init = worker_inputs(robot, Scene.build(), GridParams(), chart_for(robot, robot.q_initial), np.zeros((M, 6)),
                     {"storage": np.zeros((M, 1, 6), np.float32)})
with LocalExecutor(2) as ex:  # no main guard: raises in each spawned worker while it imports this script
    ex.prepare(init)
    next(ex.map_chunks(init, [[(0, "approach")]]))
"""


def _run_script(tmp_path, name: str, text: str, timeout: float):
    """Run ``text`` as the script ``tmp_path/name`` with its own TMPDIR: ``(completed process, that TMPDIR)``."""
    script = tmp_path / name
    script.write_text(text)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=timeout, cwd=tmp_path,
                       env={**os.environ, "TMPDIR": str(tmp)})
    return r, tmp


def test_a_script_without_a_main_guard_fails_with_the_reason_instead_of_hanging(tmp_path):
    """Each spawned worker dies while it imports the script; the parent used to block for good writing the
    grid's inputs into the first worker's pipe (spawn pickles the initializer's arguments into it)."""
    r, tmp = _run_script(tmp_path, "no_guard.py", NO_MAIN_GUARD, 120)
    assert r.returncode != 0
    assert "RuntimeError: a fill-in worker process died" in r.stderr and MAIN_GUARD in r.stderr
    assert r.stderr.count("Traceback") == 1  # the parent's; each worker says why in one line
    assert "a grid computation started while the worker was starting" in r.stderr
    assert not list(tmp.glob("jaxplan-worker-inputs-*"))  # the inputs file went with the pool


LOADED_POOL = """
import glob, os, sys, tempfile, time
import numpy as np
import jaxplan
from jaxplan.grid import GridParams
from jaxplan.grid.executors import LocalExecutor
from jaxplan.grid.worker import worker_inputs
from jaxplan.planning.chart import chart_for
from jaxplan.planning.params import PlannerConfig
from jaxplan.scene import Scene


def inputs():
    robot = jaxplan.load_robot("ur10")
    q = np.tile(np.asarray(robot.q_initial, np.float64), (2, 1))  # two cells at the initial configuration
    far = np.tile(np.float32([10, 10, 10, 10.1, 10.1, 10.1]), (2, 1, 1))  # virtual boxes out of the robot's reach
    return worker_inputs(robot, Scene.build(), GridParams(planner=PlannerConfig(time_limit=0.5, attempts=1)),
                         chart_for(robot, robot.q_initial), q, {"storage": far, "storage_attached": far})


def left():
    return glob.glob(os.path.join(tempfile.gettempdir(), "jaxplan-worker-inputs-*"))


if __name__ == "__main__":
    ex = LocalExecutor(2)
"""

KILLED_PARENT = LOADED_POOL + """
    if sys.argv[1] == "chunks":  # the pool of a grid's fill-in, killed while its workers load the inputs
        ex.prepare(inputs())
    else:  # the plain pool of grid tiles, killed while its workers wait for more
        list(ex.map_tasks(time.sleep, [(1.0,), (1.0,)]))
    while len(ex._pool._processes) < 2:
        time.sleep(0.05)
    print(*ex._pool._processes, flush=True)
    time.sleep(600)
"""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] not in "ZX"  # a zombie is gone (init may not reap it)
    except FileNotFoundError:
        return False
    except OSError:
        pass
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize("pool", ["chunks", "tasks"])
def test_workers_end_when_their_parent_is_killed(tmp_path, pool):
    """``kill -9`` of a process computing a grid left its worker processes running for good (~300 MB each)."""
    script = tmp_path / "parent.py"
    script.write_text(KILLED_PARENT)
    p = subprocess.Popen([sys.executable, str(script), pool], stdout=subprocess.PIPE, text=True, cwd=tmp_path,
                         env={**os.environ, "TMPDIR": str(tmp_path)})
    try:
        pids = [int(x) for x in p.stdout.readline().split()]
    finally:
        p.kill()
        p.wait()
    assert len(pids) == 2
    deadline = time.monotonic() + 10
    while any(_alive(q) for q in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    still = [q for q in pids if _alive(q)]
    for q in still:  # (do not leave them behind when the test fails)
        os.kill(q, signal.SIGKILL)
    assert not still, f"worker processes {still} outlived their killed parent"


NEVER_CLOSED = LOADED_POOL + """
    init = inputs()
    ex.prepare(init)
    t = time.monotonic()
    del ex  # dropped at once, its workers still starting: the pool ends and its inputs file goes with it
    dropped_s = time.monotonic() - t
    print("collected", left(), flush=True)
    print("dropped in", round(dropped_s, 1), "s", file=sys.stderr, flush=True)
    assert dropped_s < 5, dropped_s  # (its workers are ended, not waited for: they were still loading, ~20 s)
    ex = LocalExecutor(2)
    out = [r for ch in ex.map_chunks(init, [[(0, "approach")], [(1, "approach")]]) for r in ch]
    assert len(out) == 2
    t = time.monotonic()
    while left() and time.monotonic() < t + 120:  # every worker has read it: the last one deleted it
        time.sleep(0.1)
    print("loaded", left(), flush=True)
"""


def test_an_executor_never_closed_leaves_no_inputs_file(tmp_path):
    """Callers that never closed a LocalExecutor left a /tmp/jaxplan-worker-inputs-*.pkl of every grid run."""
    r, tmp = _run_script(tmp_path, "never_closed.py", NEVER_CLOSED, 300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["collected []", "loaded []"], r.stdout + r.stderr
    assert "Traceback" not in r.stderr, r.stderr
    assert not list(tmp.glob("jaxplan-worker-inputs-*"))


def test_a_task_reports_its_wall_and_cpu_seconds():
    """`run_task`'s stats: a sleeping task keeps no core busy, a computing one counts the CPU seconds it used (the
    scaling benchmark's ``task_cores``). Judged against the task's own clocks, not against its wall time: on a
    contended host (CI runs tests two at a time on two cores) a computing task gets well under one core."""

    def compute(n):
        t0, c0 = time.perf_counter(), time.process_time()
        sum(i * i for i in range(n))
        return time.perf_counter() - t0, time.process_time() - c0

    _, idle = worker.run_task(time.sleep, (0.2,))
    (wall, cpu), busy = worker.run_task(compute, (2_000_000,))
    assert idle["pid"] == busy["pid"] == os.getpid()
    assert idle["task_s"] >= 0.2 and idle["cpu_s"] < 0.05
    assert busy["task_s"] >= wall > 0 and cpu > 0.02
    assert cpu <= busy["cpu_s"] <= cpu + 0.05 + 0.1 * cpu


def test_pool_workers_start_single_threaded_and_the_parent_keeps_its_environment():
    from jaxplan.grid.executors import LocalExecutor

    before = dict(os.environ)
    ex = LocalExecutor(2)
    try:
        got = {i: out for i, out, _ in ex.map_tasks(os.getenv, [("XLA_FLAGS",), ("XLA_FLAGS",)])}
    finally:
        ex.close()
    assert worker.SINGLE_THREAD_XLA in got[0] and got[0] == got[1]
    assert dict(os.environ) == before
