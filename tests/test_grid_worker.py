"""The fill-in worker: workers that share a persistent compilation cache warm up one after another; a planned
path the dense check rejects is dropped."""

import threading
import time

import jax

from jaxplan.grid import worker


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



def test_a_fill_in_path_the_dense_check_rejects_is_dropped(monkeypatch, ur10):
    """OMPL checks its edges at a uniform chart step; the fill-in keeps only what the dense check passes."""
    import dataclasses

    import numpy as np

    from jaxplan.grid import GridParams
    from jaxplan.kinematics import tool_pose
    from jaxplan.planning.chart import chart_for
    from jaxplan.scene import Scene

    params = GridParams(seed=1)
    params = dataclasses.replace(params, geometry=params.geometry.resolve(ur10))
    q0 = np.asarray(ur10.q_initial, np.float64)
    q_cell = (q0 + np.array([0.4, 0, 0, 0, 0, 0]))[None]
    straight = np.linspace(q0, q_cell[0], 5)  # what the (replaced) planner returns
    monkeypatch.setattr(worker, "plan_motion", lambda *a, **k: (straight, 0.1))
    tool_mid = np.asarray(tool_pose(ur10, (straight[1] + straight[2]) / 2))[:3, 3] + [0.0, 0.0, 0.1]  # in the gripper
    boxes = params.geometry.virtual_boxes(np.array([[0.6, -0.6, 0.2]]))

    def run(scene):
        worker._STATE.clear()
        worker._STATE.update(robot=ur10, scene=scene, params=params, chart=chart_for(ur10, ur10.q_initial),
                             q_cell=q_cell, boxes=boxes, obj=params.geometry.object_spheres())
        return worker.run_chunk([(0, "approach")])[(0, "approach")][0]

    try:
        assert run(Scene.build()) is not None  # clear: kept
        assert run(Scene.build(boxes=[(tool_mid, None, [0.01, 0.01, 0.01])])) is None  # a cube between waypoints
    finally:
        worker._STATE.clear()
