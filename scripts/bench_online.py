"""`scripts/benchmark.py online`: pick queries with the default UR10 grid vs full OMPL plans, same run.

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
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _grid(robot):
    from jaxplan.grid import CellGrid, GridParams, compute_grid
    from jaxplan.workspace import default_spec

    path = ROOT / "grids" / "ur10_default"
    try:
        return CellGrid.load(path, robot)
    except ValueError:
        g = compute_grid(robot, default_spec("ur10"), GridParams(seed=1), workers=2)
        g.save(path)
        return g


def run(args) -> dict:
    import jaxplan
    from jaxplan import collision as C
    from jaxplan.pick import PickParams, PickPlanner, dense_recheck
    from jaxplan.planning.fill import plan_motion
    from jaxplan.workspace import default_spec, gripper_down

    n = max(args.targets, 200) if args.targets else 200
    robot = jaxplan.load_robot("ur10")
    grid = _grid(robot)
    spec = default_spec("ur10")
    rng = np.random.default_rng(args.seed)
    pp = PickPlanner(robot, grid, params=PickParams())
    lo, hi = np.asarray(spec.min), np.asarray(spec.max)

    def scene_for(T):
        return C.random_box_scene(robot, rng, 6, T[:2, 3], capacity=8)

    # warm-up (compilation of every padded size), as a robot cell does at start-up; not timed
    pp.set_scene(scene_for(gripper_down(((lo + hi) / 2)[None], np.zeros(1))[0]))
    warm = pp.warm_up()
    for _ in range(3):
        T = gripper_down(rng.uniform(lo, hi)[None], rng.uniform(-np.pi, np.pi, 1))[0]
        pp.set_scene(scene_for(T))
        pp.plan_approach(T)

    full_params = dataclasses.replace(pp.gparams, attempts=1, repeats=1)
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
        q_t = pp._target_config(T, np.asarray(robot.q_initial, np.float64))
        if q_t is not None:
            t = time.perf_counter()
            path, _ = plan_motion(robot, pp.scene, full_params, pp.chart, np.asarray(robot.q_initial), q_t,
                                  None, None, None, 1 + i, try_direct=False)
            if path is not None:
                full_ok += 1
                full_ms.append((time.perf_counter() - t) * 1e3)
    fig = {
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
