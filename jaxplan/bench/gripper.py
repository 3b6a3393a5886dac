"""`jaxplan bench gripper` (`scripts/benchmark.py gripper`): the same grid and online picks with the robot's
gripper modelled and without it (issue 15).

- grid: the robot's default grid with the gripper (TCP poses over the default workspace) and the same workspace
  computed for the bare flange (``load_robot(..., end_effector=False)``): cells total / ok, wall time.
- online: the same random cluttered problems as `jaxplan.bench.online` (TCP targets). The gripper-on planner
  plans to the TCP target; the bare planner plans to the flange pose that puts the real TCP there (what a user
  who knows the tool offset but not the gripper's shape would do). Both returned motions are re-checked with coal
  on the real meshes *with the gripper mounted* (`colliding_exact_gripper_on`), so the bare model's misses show.
"""

from __future__ import annotations

import time

import numpy as np

from jaxplan.workdir import workdir


def _online(pp, problems, goal, exact):
    ok, colliding, ms = 0, 0, []
    for i, (T, scene) in enumerate(problems):
        pp.set_scene(scene)
        t = time.perf_counter()
        res = pp.plan_approach(goal(T))
        ms.append((time.perf_counter() - t) * 1e3)
        if res.success:
            ok += 1
            colliding += exact.path_collides(res.path, scene, resolution_deg=1.0)
    return {"success_rate": ok / len(problems), "colliding_exact_gripper_on": int(colliding),
            "query_p50_ms": float(np.median(ms))}


def run(args) -> dict:
    import jaxplan
    from jaxplan.bench.online import default_grid, problem
    from jaxplan.exact import ExactChecker
    from jaxplan.grid import GridParams, load_or_compute
    from jaxplan.pick import PickParams, PickPlanner

    robot, spec, grid = default_grid(args.robot, workers=args.workers)
    if not robot.end_effector:
        raise SystemExit(f"robot {robot.name!r} has no end effector to compare with")
    bare = jaxplan.load_robot(args.robot, end_effector=False)
    t = time.perf_counter()
    grid_bare = load_or_compute(bare, spec, workdir() / "grids" / f"{spec.name}_no_gripper", GridParams(seed=1),
                                workers=args.workers)
    bare_wall = time.perf_counter() - t
    Tl = np.asarray(robot.T_frame_link, np.float64)
    tcp = np.linalg.inv(Tl[robot.link_names.index(robot.tool_link)]) @ Tl[-1]  # flange -> TCP
    rng = np.random.default_rng(args.seed)
    n = args.targets or 40
    problems = [problem(robot, spec, rng) for _ in range(n)]
    exact = ExactChecker(robot)  # the real arm: gripper mesh on the flange
    with_g = PickPlanner(robot, grid, params=PickParams())
    without = PickPlanner(bare, grid_bare, params=PickParams())
    for pp in (with_g, without):  # compile the query path once, untimed
        pp.set_scene(problems[0][1])
        pp.plan_approach(problems[0][0] if pp is with_g else problems[0][0] @ np.linalg.inv(tcp))
    on = _online(with_g, problems, lambda T: T, exact)
    off = _online(without, problems, lambda T: T @ np.linalg.inv(tcp), exact)
    fig = {
        "robot": robot.name,
        "end_effector": robot.end_effector,
        "tcp_offset_m": float(np.linalg.norm(tcp[:3, 3])),
        "spheres": {"with": int(len(robot.sphere_link)), "without": int(len(bare.sphere_link))},
        "grid": {"with": {"cells_total": len(grid), "cells_ok": int(grid.ok.sum()),
                          "cells_ik_reachable": grid.params["ik_reachable"]},
                 "without": {"cells_total": len(grid_bare), "cells_ok": int(grid_bare.ok.sum()),
                             "cells_ik_reachable": grid_bare.params["ik_reachable"], "wall_s": bare_wall}},
        "online": {"queries": n, "with": on, "without": off},
    }
    print(fig)
    return fig


__all__ = ["run"]
