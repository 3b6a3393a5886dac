"""`jaxplan bench density`: the robot's default workspace at three densities, up to ~40,000 poses (issue 14).

    jaxplan bench density [--robot ur10] [--workers 2] --json benchmarks/density.json

Each density computes, verifies and saves the whole grid from an empty checkpoint directory, then loads
it back; the figures per density (`scaling_curve`) are the poses, the seconds per phase, the OMPL jobs and
the motions served by neighbours, the size on disk and the load time, and the densest one is reported
under the issue's keys (``dense_*``). The densest grid: 3.5 cm horizontal, 7 cm vertical, 4 yaws.

Then the default and the densest grid answer the same online problems (`jaxplan.bench.online.problem`:
random targets, clutter, far content of changing size), the two planners alternating: with the grid's part
alone (``PickParams(shortcut=False)``, no straight motion from the initial configuration), the share served by
a stored motion + short segment (``hit_rate_*``) and the latency of those queries (``grid_p50_ms_*``).
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
import time
from pathlib import Path

DENSITIES = ((0.07, 0.14, 2), (0.05, 0.10, 3), (0.035, 0.07, 4))
"""(step_xy [m], step_z [m], yaws): the default grid, one between, the dense one."""


def _size_mb(path: Path) -> float:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) / 1e6


def run(args) -> dict:
    import jaxplan
    from jaxplan.grid import CellGrid, GridParams, compute_grid
    from jaxplan.grid.executors import LocalExecutor

    robot_name = getattr(args, "robot", "ur10")
    workers = max(1, int(getattr(args, "workers", 2)))
    robot = jaxplan.load_robot(robot_name)
    base = jaxplan.default_workspace(robot_name)
    params = GridParams(seed=1)
    curve, grids = [], []
    for step_xy, step_z, yaws in DENSITIES:
        spec = dataclasses.replace(base, name=f"{base.name}_{step_xy}", step_xy=step_xy, step_z=step_z,
                                   yaw_samples=yaws)
        work = Path(tempfile.mkdtemp(prefix="jaxplan-density-"))
        try:
            t0 = time.perf_counter()
            with LocalExecutor(workers) as ex:
                g = compute_grid(robot, spec, params, checkpoint_dir=work / "ck", executor=ex)
            g.save(work / "grid")
            wall = time.perf_counter() - t0
            t1 = time.perf_counter()
            CellGrid.load(work / "grid", robot)
            load_s = time.perf_counter() - t1
            size = _size_mb(work / "grid")
        finally:
            shutil.rmtree(work, ignore_errors=True)
        tm = g.params["timings"]
        row = {"step_xy": step_xy, "step_z": step_z, "yaws": yaws, "poses": len(g), "cells_ok": g.counts()["ok"],
               "wall_s": wall, "load_s": load_s, "size_mb": size,
               **{k: tm[k] for k in ("ik_s", "batch_s", "ompl_s", "ompl_jobs", "neighbour_reused", "verify_s")}}
        curve.append(row)
        if len(grids) < 1 or (step_xy, step_z, yaws) == DENSITIES[-1]:
            grids.append(g)
        print(f"{len(g):6d} poses: {wall:6.1f} s (IK {tm['ik_s']:.1f}, batch {tm['batch_s']:.1f}, OMPL {tm['ompl_s']:.1f}"
              f" / {tm['ompl_jobs']} jobs, verify {tm['verify_s']:.1f}), {g.counts()['ok']} ok, {size:.1f} MB, "
              f"load {load_s:.2f} s", flush=True)
    hits = _hit_rates(robot, base, grids[0], grids[-1], int(getattr(args, "seed", 0)))
    d = curve[-1]
    return {**hits, "robot": robot_name, "workers": workers, "scaling_curve": curve, "dense_cells_total": d["poses"],
            "dense_cells_ok": d["cells_ok"], "dense_wall_s": d["wall_s"], "dense_size_mb": d["size_mb"],
            "dense_load_s": d["load_s"]}


def _hit_rates(robot, spec, default, dense, seed: int, n: int = 40) -> dict:
    import numpy as np

    from jaxplan.bench.online import problem
    from jaxplan.pick import PickParams, PickPlanner

    params = dataclasses.replace(PickParams(), shortcut=False, exact=None)
    planners = {"default": PickPlanner(robot, default, params=params), "dense": PickPlanner(robot, dense, params=params)}
    for pp in planners.values():
        pp.warm_up(max_batch=1)
    rng = np.random.default_rng(seed)
    for pp in planners.values():  # the query path once, untimed
        T, scene = problem(robot, spec, np.random.default_rng(seed + 1))
        pp.set_scene(scene)
        pp.plan_approach(T)
    stats = {k: {"hit": 0, "ok": 0, "ms": []} for k in planners}
    for i in range(n):
        T, scene = problem(robot, spec, rng)
        names = list(planners) if i % 2 == 0 else list(planners)[::-1]  # alternate: no order favoured
        for k in names:
            planners[k].set_scene(scene)
            t = time.perf_counter()
            res = planners[k].plan_approach(T)
            ms = (time.perf_counter() - t) * 1e3
            stats[k]["ok"] += bool(res.success)
            if res.success and res.mode == "grid":
                stats[k]["hit"] += 1
                stats[k]["ms"].append(ms)
    out = {"hit_problems": n}
    for k, st in stats.items():
        out[f"hit_rate_{k}"] = st["hit"] / n
        out[f"success_rate_{k}"] = st["ok"] / n
        out[f"grid_p50_ms_{k}"] = float(np.median(st["ms"])) if st["ms"] else float("nan")
    print(f"grid hit rate: default {out['hit_rate_default']:.3f} ({out['grid_p50_ms_default']:.1f} ms), dense "
          f"{out['hit_rate_dense']:.3f} ({out['grid_p50_ms_dense']:.1f} ms)", flush=True)
    return out


__all__ = ["DENSITIES", "run"]
