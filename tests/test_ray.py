"""The OMPL fill-in on Ray (optional extra): the same grid as a local run, a killed worker's shard is
retried with no job lost or duplicated, an interrupted driver resumes from its checkpoints, grid tiles as Ray
tasks give the local tiled grid; and the core works without Ray. Ray runs as a local instance started here (2 CPUs, loopback only)."""

import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from jaxplan.grid import GridParams, compute_grid
from jaxplan.grid.executors import make_executor
from jaxplan.grid.worker import SINGLE_THREAD_XLA
from jaxplan.planning.params import PlannerConfig
from jaxplan.workspace import WorkspaceSpec

# High cells on the far side whose retract needs OMPL (straight, lift and via-initial candidates fail).
SPEC = WorkspaceSpec(name="rr", min=(0.35, -0.44, 0.56), max=(0.49, -0.44, 0.56), step_xy=0.07, step_z=0.14)
# Every job to OMPL, on a budget of planner iterations (time only a safety cap): a run on a loaded machine plans
# the same paths, so the runs below can be compared with the local one array for array.
PARAMS = GridParams(planner=PlannerConfig(time_limit=10.0, attempts=2, iterations=1000), seed=3, neighbours=0)
# ray.init starts its processes with fork + exec, which JAX's fork warning cannot tell apart from a bare fork.
pytestmark = pytest.mark.filterwarnings("ignore:os.fork:RuntimeWarning")
FIELDS = ("status", "q", "approach", "approach_len", "retract", "retract_len", "source")


@pytest.fixture(scope="module")
def ray_local():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, logging_level="warning")
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def local_grid(ur10):
    g = compute_grid(ur10, SPEC, PARAMS, workers=2)
    assert g.params["timings"]["ompl_jobs"] >= 3, "the test workspace no longer needs OMPL"
    return g


def _assert_same_grid(a, b):
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


def _kill_first_busy_worker(stop: threading.Event, killed: list, delay: float = 1.0) -> None:
    """SIGKILL the first Ray worker process seen executing a fill-in shard, ``delay`` s into it."""
    import psutil

    while not stop.is_set():
        for p in psutil.process_iter(["pid", "cmdline"]):
            if " ".join(p.info["cmdline"] or []).startswith("ray::_fill_shard"):
                time.sleep(delay)
                try:
                    p.kill()
                    killed.append(p.info["pid"])
                except psutil.NoSuchProcess:
                    continue
                return
        time.sleep(0.05)


def test_ray_grid_equals_local_despite_killed_worker(tmp_path, ur10, ray_local, local_grid):
    pytest.importorskip("psutil")
    from jaxplan.grid.ray_executor import RayExecutor

    ex = RayExecutor(workers=2, chunk_jobs=1, max_retries=3)
    stop, killed = threading.Event(), []
    killer = threading.Thread(target=_kill_first_busy_worker, args=(stop, killed), daemon=True)
    killer.start()
    try:
        g = compute_grid(ur10, SPEC, PARAMS, checkpoint_dir=tmp_path / "ck", executor=ex)
    finally:
        stop.set()
        killer.join(5)
    assert killed, "no worker was killed mid-shard"
    _assert_same_grid(g, local_grid)
    # Every job came back exactly once: one shard per job, one checkpoint per shard.
    n_jobs = local_grid.params["timings"]["ompl_jobs"]
    assert ex.submitted == len(ex.shard_stats) == n_jobs
    assert sorted(tuple(s["first_job"]) for s in ex.shard_stats) == sorted(
        {tuple(s["first_job"]) for s in ex.shard_stats})
    assert len(list((tmp_path / "ck").rglob("chunk-*.npz"))) == n_jobs
    assert killed[0] not in {s["pid"] for s in ex.shard_stats[-1:]}  # the last shard ran on a live worker


def test_interrupted_driver_resumes_from_checkpoints(tmp_path, ur10, ray_local, local_grid):
    from jaxplan.grid.ray_executor import RayExecutor

    class Killed(Exception):
        pass

    def die_after_first_shard(phase, done, total, info):
        if phase == "ompl" and done >= 1:
            raise Killed

    ck = tmp_path / "ck"
    with pytest.raises(Killed):
        compute_grid(ur10, SPEC, PARAMS, checkpoint_dir=ck, progress=die_after_first_shard,
                     executor=RayExecutor(workers=2, chunk_jobs=1))
    saved = {f.name for f in ck.rglob("chunk-*.npz")}
    assert saved
    ex = RayExecutor(workers=2, chunk_jobs=1)
    g = compute_grid(ur10, SPEC, PARAMS, checkpoint_dir=ck, executor=ex)
    assert ex.submitted == local_grid.params["timings"]["ompl_jobs"] - len(saved)  # finished shards skipped
    assert {f.name for f in ck.rglob("chunk-*.npz")} >= saved
    _assert_same_grid(g, local_grid)
    key = ex._key
    with ex:  # (the grid commands close their executor at the end)
        assert ex._boxed
    assert not ex._boxed and ex._init is None  # the inputs' reference released: Ray may free them
    assert ex._key != key


def test_tiles_on_ray_give_the_local_tiled_grid(ur10, ray_local):
    from jaxplan.grid.ray_executor import RayExecutor

    local = compute_grid(ur10, SPEC, PARAMS, tiles=3, workers=2)
    ex = RayExecutor(workers=2)
    g = compute_grid(ur10, SPEC, PARAMS, tiles=3, executor=ex)
    _assert_same_grid(g, local)
    assert sorted(t["index"] for t in ex.task_stats) == [0, 1, 2]  # each tile once, as a task
    assert not ex.shard_stats  # the fill-in ran inside the tiles, not as shards


def test_ray_tasks_run_single_threaded(ray_local):
    from jaxplan.grid.ray_executor import RayExecutor

    got = {i: out for i, out, _ in RayExecutor(workers=2).map_tasks(os.getenv, [("XLA_FLAGS",), ("JAX_PLATFORMS",)])}
    assert SINGLE_THREAD_XLA in got[0] and got[1] == os.environ.get("JAX_PLATFORMS", "cpu")


def test_ray_executor_without_ray_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    with pytest.raises(ValueError, match=r"executor 'ray' needs Ray, which is not installed: pip install 'jaxplan\[ray\]'"):
        make_executor("ray", 2)
    with pytest.raises(ValueError, match=r"unknown executor 'dask'"):
        make_executor("dask", 2)
    with pytest.raises(ValueError, match=r"--ray-address needs --executor ray"):
        make_executor("local", 2, "auto")


def test_core_imports_without_ray():
    code = ("import sys; sys.modules['ray'] = None\n"
            "import jaxplan, jaxplan.grid, jaxplan.grid.executors as f\n"
            "assert isinstance(f.make_executor('local', 2), f.LocalExecutor)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
