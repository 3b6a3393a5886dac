"""`jaxplan bench cell --cell FILE` (`scripts/benchmark.py cell`): a work cell's task grids computed in the cell,
the same grids computed as if the cell were empty (re-checked against it: what the fixed environment would have
rejected), and online picks in the task regions with random extra clutter (issue 11).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np


def _max_tilt(robot, grid) -> float:
    from jaxplan.grid.store import OK
    from jaxplan.planning.checker import path_tilt_deg

    ok = np.nonzero(grid.status == OK)[0]
    if not len(ok):
        return math.nan
    a = path_tilt_deg(robot, grid.approach[ok], grid.approach_len[ok])
    r = path_tilt_deg(robot, grid.retract[ok], grid.retract_len[ok])
    return float(max(a.max(), r.max()))


def _target(task, rng):
    """A random gripper-down pose inside one of the task's regions."""
    from jaxplan.workspace import gripper_down

    regions = task.workspace.region_list()
    reg = regions[rng.integers(len(regions))]
    lo, hi = (np.asarray(b, float) for b in reg.bounds())
    for _ in range(1000):
        p = rng.uniform(lo, hi)
        if reg.contains(p)[0]:
            return gripper_down(p[None], rng.uniform(-np.pi, np.pi, 1))[0]
    raise RuntimeError(f"no point found in region {reg.name!r}")


def run(args) -> dict:
    from jaxplan.cell import load_cell
    from jaxplan.cell_planner import CellPlanner
    from jaxplan.clutter import random_box_scene
    from jaxplan.description import robots_dir
    from jaxplan.grid import GridParams
    from jaxplan.grid.cells import compute_task_grid
    from jaxplan.grid.verify import revalidate
    from jaxplan.pick import PickParams
    from jaxplan.scene import Scene

    path = args.cell or robots_dir() / args.robot / "cells" / "thesis_cell.toml"
    cell = load_cell(path)
    empty = dataclasses.replace(cell, scene=Scene.build(), environment=())
    params = GridParams(seed=1)
    tasks, grids = {}, {}
    for name in cell.tasks:
        robot = cell.task_robot(name)
        t = time.perf_counter()
        g = compute_task_grid(cell, name, params, workers=args.workers)
        wall = time.perf_counter() - t
        grids[name] = g
        g0 = compute_task_grid(empty, name, params, workers=args.workers)
        still = revalidate(robot, g0, cell.scene)
        ok0 = int(g0.ok.sum())
        tasks[name] = {"cells_total": len(g), "cells_ok": int(g.ok.sum()), "wall_s": wall,
                       "max_tilt_deg": _max_tilt(robot, g), "cells_ok_env_ignored": ok0,
                       "ok_if_env_ignored_rejected": int(ok0 - np.sum(still & g0.ok))}
        print(name, tasks[name], flush=True)
    cp = CellPlanner(cell, grids, PickParams())
    warm = cp.warm_up()
    rng = np.random.default_rng(args.seed)
    n = args.targets or 40
    ms, modes, ok = [], {}, 0
    names = list(cell.tasks)
    for i in range(n):
        task = cell.task(names[i % len(names)])
        T = _target(task, rng)
        robot = cell.task_robot(task.name)
        keep = np.stack([np.asarray(robot.q_initial), np.asarray(robot.q_final)]).astype(np.float32)
        cp.set_scene(random_box_scene(robot, rng, int(rng.integers(2, 6)), T[:2, 3], avoid_radius=0.3,
                                      half=(0.025, 0.1), keep_clear=keep))
        t = time.perf_counter()
        res = cp.plan_approach(T)
        dt = (time.perf_counter() - t) * 1e3
        modes[res.mode] = modes.get(res.mode, 0) + 1
        ok += res.success
        if res.mode in ("grid", "direct"):
            ms.append(dt)
    online = {"queries": n, "success_rate": ok / n, "modes": modes, "warm_up_s": warm,
              "query_p50_ms": float(np.median(ms)) if ms else math.nan}
    print("online", online, flush=True)
    return {"cell": cell.name, "robot": cell.robot.name, "tasks": tasks, "online": online}


__all__ = ["run"]
