"""The fill-in worker: workers that share a persistent compilation cache warm up one after another; a worker
that dies while it starts fails the run with the reason instead of hanging it."""

import os
import subprocess
import sys
import threading
import time

import jax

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


def test_a_script_without_a_main_guard_fails_with_the_reason_instead_of_hanging(tmp_path):
    """Each spawned worker dies while it imports the script; the parent used to block for good writing the
    grid's inputs into the first worker's pipe (spawn pickles the initializer's arguments into it)."""
    script = tmp_path / "no_guard.py"
    script.write_text(NO_MAIN_GUARD)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path,
                       env={**os.environ, "TMPDIR": str(tmp)})
    assert r.returncode != 0
    assert "RuntimeError: a fill-in worker process died" in r.stderr and MAIN_GUARD in r.stderr
    assert r.stderr.count("Traceback") == 1  # the parent's; each worker says why in one line
    assert "a grid computation started while the worker was starting" in r.stderr
    assert not list(tmp.glob("jaxplan-worker-inputs-*"))  # the inputs file went with the pool
