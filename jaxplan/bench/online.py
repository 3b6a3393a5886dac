"""`jaxplan bench online` (`scripts/benchmark.py online`): pick queries with the default UR10 grid vs full OMPL plans, same run.

Random gripper-down targets in the default workspace, each with its own random box scene. End-to-end
query time (lookup, batched re-check, short motion, concatenation, time parameterization) of
`PickPlanner.plan_approach` against RRTConnect on the tool-vertical chart from the initial
configuration to the same target with the same scene and checker. Every returned path is re-checked
densely at half the planning resolution.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from jaxplan.workdir import workdir


def default_grid(robot_name: str, workers: int = 2):
    """The robot's default grid (``grids/<workspace name>`` under `jaxplan.workdir`), computed and saved if
    missing or stale."""
    import jaxplan
    from jaxplan.grid import GridParams, load_or_compute

    robot = jaxplan.load_robot(robot_name)
    spec = jaxplan.default_workspace(robot_name)
    return robot, spec, load_or_compute(robot, spec, workdir() / "grids" / spec.name, GridParams(seed=1), workers=workers)


def run(args) -> dict:
    from jaxplan.clutter import random_box_scene
    from jaxplan.pick import PickParams, PickPlanner, dense_recheck
    from jaxplan.planning.motion import plan_motion
    from jaxplan.workspace import gripper_down

    n = max(args.targets, 200) if args.targets else 200
    robot, spec, grid = default_grid(args.robot)
    rng = np.random.default_rng(args.seed)
    pp = PickPlanner(robot, grid, params=PickParams())
    lo, hi = np.asarray(spec.min), np.asarray(spec.max)

    def scene_for(T):
        return random_box_scene(robot, rng, 6, T[:2, 3], capacity=8)

    # warm-up (compilation of every padded size), as a robot cell does at start-up; not timed
    pp.set_scene(scene_for(gripper_down(((lo + hi) / 2)[None], np.zeros(1))[0]))
    warm = pp.warm_up()
    for _ in range(3):
        T = gripper_down(rng.uniform(lo, hi)[None], rng.uniform(-np.pi, np.pi, 1))[0]
        pp.set_scene(scene_for(T))
        pp.plan_approach(T)

    full_cfg = dataclasses.replace(pp.gparams.planner, attempts=1, repeats=1)
    q_ms, full_ms, modes, colliding, success, full_ok = [], [], {}, 0, 0, 0
    for i in range(n):
        T = gripper_down(rng.uniform(lo, hi)[None], rng.uniform(-np.pi, np.pi, 1))[0]
        pp.set_scene(scene_for(T))
        t = time.perf_counter()
        res = pp.plan_approach(T)
        dt = time.perf_counter() - t
        modes[res.mode] = modes.get(res.mode, 0) + 1
        if res.success:
            success += 1
            q_ms.append(dt * 1e3)
            if not dense_recheck(robot, pp.scene, res.path):
                colliding += 1
        # The peer: a full RRTConnect plan with the same constraints, same target and scene.
        q_t = pp.target_config(T, np.asarray(robot.q_initial, np.float64))
        if q_t is not None:
            t = time.perf_counter()
            path, _ = plan_motion(robot, pp.scene, pp.gparams.check, full_cfg, pp.chart, np.asarray(robot.q_initial),
                                  q_t, None, None, None, 1 + i, try_direct=False)
            if path is not None:
                full_ok += 1
                full_ms.append((time.perf_counter() - t) * 1e3)
    fig = {
        "robot": robot.name,
        "queries": n,
        "warm_up_s": warm,
        "query_p50_ms": float(np.median(q_ms)) if q_ms else math.nan,
        "query_p95_ms": float(np.percentile(q_ms, 95)) if q_ms else math.nan,
        "full_plan_p50_ms": float(np.median(full_ms)) if full_ms else math.nan,
        "full_plan_success": full_ok / n,
        "success_rate": success / n,
        "fallback_rate": modes.get("full_plan", 0) / n,
        "modes": modes,
        "colliding_returned": colliding,
    }
    fig["speedup_p50"] = fig["full_plan_p50_ms"] / fig["query_p50_ms"]
    for k in ("query_p50_ms", "query_p95_ms", "full_plan_p50_ms", "speedup_p50", "success_rate", "fallback_rate",
              "colliding_returned"):
        print(f"{k:20s} {fig[k]}")
    return fig


__all__ = ["default_grid", "run"]
