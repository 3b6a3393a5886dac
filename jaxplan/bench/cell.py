"""`jaxplan bench cell --cell FILE` (`scripts/benchmark.py cell`): a work cell's task grids computed in the cell,
the same grids computed as if the cell were empty (re-checked against it: what the fixed environment would have
rejected), and online picks in the task regions with random extra clutter (issue 11).
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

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


def _mesh_obstacle(obj) -> tuple:
    """A mesh object of the cell as (coal BVH of its real triangles, pose in the cell frame)."""
    from jaxplan.cell import rpy_matrix
    from jaxplan.exact import mesh_geometry

    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rpy_matrix(obj.params.get("rpy", (0, 0, 0))), obj.params.get("xyz", (0, 0, 0))
    return mesh_geometry(Path(obj.params["file"]), obj.params.get("scale", 1.0)), T


def mesh_false_hits(cell, task: str, n_base: int = 200, per: int = 10, seed: int = 0) -> list[dict]:
    """How the batched checker sees each mesh obstacle of the cell, against coal on the real meshes.

    ``n_base`` reachable grid configurations of ``task``, each perturbed ``per`` times (σ 0.08 rad), are checked
    against each mesh alone: by the batched checker (the mesh's covering boxes, the robot's spheres; tilt and
    restrictions off) and by coal (robot meshes + gripper vs the mesh, within the robot's margin minus its
    certified sphere bound). Per mesh: ``configs``, ``within_margin`` (coal), ``within_margin_called_free``
    (must be 0: the representation is conservative) and ``false_hit_rate`` (share of the configurations coal
    finds clear that the batched checker calls hit: how conservative it is).
    """
    from jaxplan.exact import ExactChecker
    from jaxplan.grid.compute import reachability
    from jaxplan.planning.checker import states_valid
    from jaxplan.planning.params import CheckParams
    from jaxplan.scene import Scene
    from jaxplan.workspace import PoseGrid

    robot = cell.task_robot(task)
    q, found, _ = reachability(robot, PoseGrid.from_spec(cell.task(task).workspace))
    rng = np.random.default_rng(seed)
    base = q[found][rng.choice(int(found.sum()), n_base)]
    Q = (base[:, None] + rng.normal(0, 0.08, (n_base, per, robot.dof))).reshape(-1, robot.dof)
    check = CheckParams(tilt_tol_deg=180.0, restricted=False)
    exact = ExactChecker(robot)
    margin = float(robot.margin) - float(robot.sphere_bound)
    out = []
    for obj in (o for o in cell.environment if o.kind == "mesh"):
        free = states_valid(robot, Scene.build(boxes=list(obj.boxes)), Q, check)
        near = exact.collides_with(Q, [_mesh_obstacle(obj)], margin - 1e-4, self_collision=False)
        out.append({"mesh": obj.name, "task": task, "configs": len(Q), "within_margin": int(near.sum()),
                    "within_margin_called_free": int(np.sum(free & near)),
                    "false_hit_rate": float(np.mean(~free[~near])) if (~near).any() else math.nan})
    return out


def _exact_environment(cell) -> list:
    """The fixed environment for coal: primitives as they are, meshes as their real triangles (not the
    covering boxes the batched checker uses)."""
    from jaxplan.exact import scene_geometry
    from jaxplan.scene import Scene

    kw: dict = {}
    out = []
    for o in cell.environment:
        if o.kind == "mesh":
            out.append(_mesh_obstacle(o))
        else:
            for k, v in o.primitives().items():
                kw.setdefault(k, []).extend(v)
    return out + scene_geometry(Scene.build(**kw))


def run(args) -> dict:
    from jaxplan.cell import load_cell
    from jaxplan.cell_planner import CellPlanner
    from jaxplan.clutter import random_box_scene
    from jaxplan.description import robots_dir
    from jaxplan.exact import ExactChecker, scene_geometry
    from jaxplan.grid import GridParams
    from jaxplan.grid.cells import compute_task_grid
    from jaxplan.grid.verify import revalidate
    from jaxplan.paths import densify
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
        own = int(np.sum(revalidate(robot, g, cell.scene) & g.ok))  # consistency: the in-cell grid passes its cell
        tasks[name] = {"cells_total": len(g), "cells_ok": int(g.ok.sum()), "wall_s": wall,
                       "max_tilt_deg": _max_tilt(robot, g), "cells_ok_env_ignored": ok0, "cells_ok_revalidated": own,
                       "ok_if_env_ignored": int(ok0 - np.sum(still & g0.ok))}
        print(name, tasks[name], flush=True)
    cp = CellPlanner(cell, grids, PickParams())
    warm = cp.warm_up()
    rng = np.random.default_rng(args.seed)
    n = args.targets or 40
    ms, modes, ok, colliding = [], {}, 0, 0
    names = list(cell.tasks)
    env = _exact_environment(cell)
    exact = {name: ExactChecker(cell.task_robot(name)) for name in names}
    for i in range(n):
        task = cell.task(names[i % len(names)])
        T = _target(task, rng)
        robot = cell.task_robot(task.name)
        keep = np.stack([np.asarray(robot.q_initial), np.asarray(robot.q_final)]).astype(np.float32)
        clutter = random_box_scene(robot, rng, int(rng.integers(2, 6)), T[:2, 3], avoid_radius=0.3,
                                   half=(0.025, 0.1), keep_clear=keep)
        cp.set_scene(clutter)
        t = time.perf_counter()
        res = cp.plan_approach(T)
        dt = (time.perf_counter() - t) * 1e3
        modes[res.mode] = modes.get(res.mode, 0) + 1
        ok += res.success
        if res.success:  # independent re-check: coal, real robot meshes, real obstacle meshes
            dense = densify(np.asarray(res.path, np.float64), math.radians(1.0))
            colliding += bool(exact[res.task or task.name].collides_with(dense, env + scene_geometry(clutter)).any())
        if res.mode in ("grid", "direct"):
            ms.append(dt)
    online = {"queries": n, "success_rate": ok / n, "modes": modes, "warm_up_s": warm, "colliding_exact": colliding,
              "query_p50_ms": float(np.median(ms)) if ms else math.nan}
    print("online", online, flush=True)
    meshes = [m for name in cell.tasks for m in mesh_false_hits(cell, name)]
    print("meshes", meshes, flush=True)
    return {"cell": cell.name, "robot": cell.robot.name, "tasks": tasks, "online": online, "meshes": meshes}


__all__ = ["mesh_false_hits", "run"]
