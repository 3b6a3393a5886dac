"""`jaxplan bench grid`: the robot's default grid end to end (wall time, phases, load; first run and a rerun
with the persistent compilation cache filled), the thesis' way
(every cell by OMPL) extrapolated from a sample, re-validation against a new scene of 20 boxes, and the stored
motions' estimated durations against the straight chart motion, with and without the offline shortcuts.

    jaxplan bench grid [--robot ur10] [--workers 2] --json benchmarks/grid.json
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from pathlib import Path

import numpy as np


def run(args) -> dict:
    """The dispatcher's entry point: ``args.robot``, ``args.workers``, ``args.runs``."""
    return bench_grid(getattr(args, "robot", "ur10"), getattr(args, "workers", 2), runs=getattr(args, "runs", 0) or 3)


def stored_motions(robot, chart, grid) -> dict:
    """Per motion kind over the ok cells: the estimated executed duration (`jaxplan.paths.path_durations`) of the
    stored motions, and its ratio to the straight chart motion between the same ends (the lower bound where the
    cell is free)."""
    from jaxplan.paths import pad_paths, path_durations
    from jaxplan.planning.chart import realize

    vmax, amax = np.asarray(robot.velocity, np.float64), np.asarray(robot.acceleration, np.float64)
    ok = np.nonzero(grid.ok)[0]
    out = {}
    for kind in ("approach", "retract"):
        P, L = getattr(grid, kind)[ok], getattr(grid, kind + "_len")[ok]
        d = path_durations(P, L, vmax, amax)
        ends = np.stack([P[:, 0], P[np.arange(len(ok)), L - 1]], 1)
        S, SL = pad_paths(list(realize(robot, chart, ends, math.radians(1.0))), robot.dof, np.float64)
        ratio = d / np.maximum(path_durations(S, SL, vmax, amax), 1e-9)
        out[kind] = {"duration_mean_s": float(d.mean()), "duration_p50_s": float(np.median(d)),
                     "ratio_vs_straight_p50": float(np.median(ratio)),
                     "ratio_vs_straight_p90": float(np.percentile(ratio, 90)),
                     "longer_than_straight": int((ratio > 1.0 + 1e-6).sum())}
    return out


def bench_grid(robot_name: str = "ur10", workers: int = 2, ompl_sample: int = 20, runs: int = 3) -> dict:
    import shutil
    import tempfile

    import jaxplan
    from jaxplan.grid import CellGrid, GridParams, compute_grid, revalidate, verify
    from jaxplan.planning.chart import chart_for
    from jaxplan.planning.checker import path_tilt_deg
    from jaxplan.planning.motion import plan_motion

    work = Path(tempfile.mkdtemp(prefix="jaxplan-bench-"))
    # As the grid command runs: JAX's persistent compilation cache on, for this process and the fill-in workers.
    # A cold run starts from an empty cache and this process's in-memory caches dropped, as a first run on a
    # machine does (wall_s); a warm run after it gets its compiled code from the persistent cache, as a rerun
    # does (e.g. after the cell changed): wall_s_warm_cache. Cold and warm alternate, `runs` of each; the
    # figures are their medians (one run on this VM varies by ±10 %).
    import jax

    from jaxplan.cache import enable_compilation_cache

    cache = Path(tempfile.mkdtemp(prefix="jaxplan-bench-cache-"))  # kept until the end: later checks compile too
    old_env = os.environ.get("JAX_COMPILATION_CACHE_DIR")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = str(cache)
    enable_compilation_cache(cache)
    robot = jaxplan.load_robot(robot_name)
    spec = jaxplan.default_workspace(robot_name)
    params = GridParams(seed=1)
    try:
        walls: dict[str, list[float]] = {"cold": [], "warm": []}
        phases: dict[str, list[dict]] = {"cold": [], "warm": []}
        statuses = []
        for i in range(runs):
            for run_ in ("cold", "warm"):
                if run_ == "cold":
                    for f in cache.iterdir():
                        shutil.rmtree(f, ignore_errors=True) if f.is_dir() else f.unlink(missing_ok=True)
                jax.clear_caches()
                t0 = time.perf_counter()
                g = compute_grid(robot, spec, params, workers=workers, checkpoint_dir=work / f"ck_{run_}{i}")
                g.save(work / f"grid_{run_}{i}")
                walls[run_].append(time.perf_counter() - t0)
                phases[run_].append(g.params["timings"])
                statuses.append(g.status)
                if run_ == "cold" and i == 0:
                    t1 = time.perf_counter()
                    stored = CellGrid.load(work / "grid_cold0", robot)
                    load_s = time.perf_counter() - t1
        wall, wall_warm = float(np.median(walls["cold"])), float(np.median(walls["warm"]))
        median_phases = {r: {k: v if isinstance(v, int) else float(np.median([p[k] for p in phases[r]]))
                             for k, v in phases[r][0].items()} for r in phases}  # counts: the same in every run
        same_runs = all(np.array_equal(s_, stored.status) for s_ in statuses)
        # The same grid with its motions stored as planned (no offline shortcuts), for the stored-motion figures.
        plain = compute_grid(robot, spec, dataclasses.replace(params, shortcut_rounds=0), workers=workers,
                             checkpoint_dir=work / "ck_plain")
    finally:
        if old_env is None:
            os.environ.pop("JAX_COMPILATION_CACHE_DIR", None)
        else:
            os.environ["JAX_COMPILATION_CACHE_DIR"] = old_env
        shutil.rmtree(work, ignore_errors=True)
    ok = np.nonzero(stored.ok)[0]
    tilt = max(path_tilt_deg(robot, stored.approach[ok], stored.approach_len[ok]).max(),
               path_tilt_deg(robot, stored.retract[ok], stored.retract_len[ok]).max())

    # Re-validate every stored trajectory against a new scene of 20 boxes: 15 out in the cell (behind the
    # robot and beyond the pick area) and 5 on the pick area's far side, so that some cells lose their motions.
    rng = np.random.default_rng(5)
    boxes = [((rng.uniform(-1.6, -0.9), rng.uniform(-1.5, 1.5), rng.uniform(0.0, 1.2)), None, rng.uniform(0.05, 0.2, 3))
             for _ in range(15)]
    boxes += [((rng.uniform(-0.5, 0.8), rng.uniform(-1.3, -1.15), rng.uniform(0.3, 0.9)), None, rng.uniform(0.05, 0.1, 3))
              for _ in range(5)]
    scene20 = jaxplan.Scene.build(boxes=boxes)
    revalidate(robot, stored, scene20)  # compile
    t2 = time.perf_counter()
    still = revalidate(robot, stored, scene20)
    revalidate_s = time.perf_counter() - t2
    full = verify(robot, stored, scene20)
    t3 = time.perf_counter()
    full = verify(robot, stored, scene20)
    verify_s = time.perf_counter() - t3
    if not np.array_equal(full[ok], still[ok]):
        raise RuntimeError("scene-only re-validation disagrees with the full verification")

    # OMPL alone, each cell as the thesis did (approach + retract planned from scratch), on a fixed
    # random subset of the reachable cells, extrapolated to all of them.
    chart = chart_for(robot, robot.q_initial)
    reach = np.nonzero(g.status != 0 + 1)[0]
    sub = rng.choice(reach, size=min(ompl_sample, len(reach)), replace=False)
    tb = params.geometry.virtual_boxes(stored.poses[:, :3, 3])
    obj = params.geometry.object_spheres()
    empty = jaxplan.Scene.build()
    t_cells = []
    ok_only = 0
    for c in sub:
        t = time.perf_counter()
        a, _ = plan_motion(robot, empty, params.check, params.planner, chart, np.asarray(robot.q_initial), stored.q[c],
                           tb["storage"][c], None, None, 1 + int(c), try_direct=False)
        if a is not None:
            r, _ = plan_motion(robot, empty, params.check, params.planner, chart, stored.q[c], np.asarray(robot.q_final),
                               tb["storage"][c], obj, tb["storage_attached"][c], 2 + int(c), try_direct=False)
            ok_only += r is not None
        t_cells.append(time.perf_counter() - t)
    ompl_only = float(np.mean(t_cells)) * len(reach)
    fig = {
        "robot": robot.name,
        "cells_total": len(stored),
        "cells_ok": int(stored.ok.sum()),
        "cells_ik_reachable": stored.params["ik_reachable"],
        "counts": stored.counts(),
        "wall_s": wall,
        "wall_s_runs": walls["cold"],
        "phases_s": median_phases["cold"],
        "wall_s_warm_cache": wall_warm,
        "wall_s_warm_cache_runs": walls["warm"],
        "phases_s_warm_cache": median_phases["warm"],
        "runs_same_statuses": same_runs,
        "load_s": load_s,
        "workers": workers,
        "wall_s_ompl_only": ompl_only,
        "ompl_only_sample": len(sub),
        "ompl_only_sample_ok": ok_only,
        "ompl_only_median_cell_s": float(np.median(t_cells)),
        "speedup_vs_ompl_only": ompl_only / wall,
        "max_tilt_deg": float(tilt),
        "revalidate_s": revalidate_s,
        "revalidate_cells_still_ok": int(still[ok].sum()),
        "verify_full_s": verify_s,
        "stored_motions": {"shortcut": stored_motions(robot, chart, stored),
                           "as_planned": stored_motions(robot, chart, plain)},
    }
    shutil.rmtree(cache, ignore_errors=True)
    print(f"{'cells total':28s} {fig['cells_total']}\n{'cells ok':28s} {fig['cells_ok']}")
    for k in ("wall_s", "wall_s_warm_cache", "wall_s_ompl_only", "speedup_vs_ompl_only", "max_tilt_deg", "revalidate_s", "load_s"):
        print(f"{k:28s} {fig[k]:.3f}")
    return fig


__all__ = ["bench_grid", "run"]
