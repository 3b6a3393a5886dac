"""`jaxplan bench simplify` (`scripts/benchmark.py simplify`): our batched shortcutting
(`jaxplan.planning.simplify`) vs OMPL's ``PathSimplifier.simplifyMax``, on the same planned paths.

Paths, for ``--robot`` (default the UR10; the README has the UR10 and the FANUC /20M): RRTConnect's raw (unsimplified) paths on
the tool-vertical chart from the initial configuration to every clear IK branch of a random target, in the
online benchmark's scenes (3–8 boxes of 5–25 cm near the target, far content of changing size), checked by the
pick planner's state check (spheres, near obstacles) — what a full online plan simplifies. Paths of two
vertices (the straight motion is clear) need no simplification and are not drawn. Each path is simplified by
both with the same check and resolution, warmed, then timed in alternating order; medians. Reported per robot:
time, validity calls, the path's length on the chart and the duration of its realized joint path timed as the
planner times returned paths (ours relative to OMPL's), any result that fails the dense re-check, and any
whose realized joint path collides on the robot's real meshes (coal, `jaxplan.exact`, 1° steps).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from jaxplan.bench.common import alternating, pct

def _robot(name: str, n: int, seed: int, repeats: int) -> dict:
    from jaxplan.bench.online import default_grid, problem
    from jaxplan.exact import ExactChecker
    from jaxplan.paths import path_length
    from jaxplan.pick import PickParams, PickPlanner
    from jaxplan.pick.planner import TIMING
    from jaxplan.planning.chart import chart_bounds, chart_from_joints, chart_to_joints, realize
    from jaxplan.planning.ompl import path_valid, plan, simplifier
    from jaxplan.planning.params import PlannerConfig
    from jaxplan.timing import parameterize

    robot, spec, grid = default_grid(name)
    pp = PickPlanner(robot, grid, params=PickParams())
    exact = ExactChecker(robot)
    pp.warm_up()
    chart, check = pp.chart, pp.params.check
    resolution = math.radians(check.resolution_deg) / 2  # as `plan_motion`
    vmax, amax = np.asarray(robot.velocity, np.float64), np.asarray(robot.acceleration, np.float64)
    calls = [0]

    def is_valid(U: np.ndarray) -> np.ndarray:
        calls[0] += 1
        return pp._states(chart_to_joints(robot, chart, U))

    def joints(U: np.ndarray) -> np.ndarray:
        return np.asarray(realize(robot, chart, chart_to_joints(robot, chart, U)[None].astype(np.float64),
                                  math.radians(check.resolution_deg))[0], np.float64)

    rng = np.random.default_rng(seed)
    rows, drawn = [], 0
    while len(rows) < n and drawn < 30 * n:
        drawn += 1
        T, scene = problem(robot, spec, rng)
        pp.set_scene(scene)
        goals = pp.goal_configs(T)
        if len(goals) == 0:
            continue
        q0 = np.asarray(robot.q_initial, np.float64)
        u = chart_from_joints(robot, chart, np.concatenate([q0[None], goals])).astype(np.float64)
        lo, hi = chart_bounds(robot, chart, u[0], u[1:])
        cfg = PlannerConfig(time_limit=2.0, attempts=1, repeats=1, simplify=False, resolution=resolution, seed=drawn)
        res = plan(u[0], u[1:], lo, hi, is_valid, cfg)
        if not res.success or len(res.path) < 3:
            continue
        raw = res.path
        ompl = simplifier(u[0], u[1:], lo, hi, is_valid, dataclasses.replace(cfg, simplifier="ompl"))
        ours = simplifier(u[0], u[1:], lo, hi, is_valid, dataclasses.replace(cfg, simplifier="shortcut"))

        counted = {}
        for key, fn in (("ompl", ompl), ("shortcut", ours)):
            calls[0] = 0
            counted[key] = (fn(raw), calls[0])
        _, ms = alternating({"ompl": lambda: ompl(raw), "shortcut": lambda: ours(raw)}, repeats)
        row = {"raw_vertices": len(raw), "raw_length": path_length(raw)}
        for key, (P, c) in counted.items():
            q = None if P is None else joints(P)  # the realized joint path, timed and re-checked on the meshes
            row[key] = {"ms": ms[key], "calls": c, "vertices": None if P is None else len(P),
                        "length": math.nan if P is None else path_length(P),
                        "valid": P is not None and path_valid(P, is_valid, resolution),
                        "duration_s": math.nan if q is None else parameterize(
                            q, vmax, amax, robot.joint_names, **TIMING).duration,
                        "collides_exact": q is not None and exact.path_collides(q, scene, resolution_deg=1.0)}
        rows.append(row)
        print(f"{name} path {len(rows)}/{n}: {len(raw)} vertices; ompl {ms['ompl']:.1f} ms, "
              f"shortcut {ms['shortcut']:.1f} ms", flush=True)
    both = [r for r in rows if r["ompl"]["valid"] and r["shortcut"]["valid"]]
    ratio = lambda key: [r["shortcut"][key] / r["ompl"][key] for r in both]  # noqa: E731
    return {
        "paths": len(rows),
        "drawn": drawn,
        "raw_vertices_p50": pct([r["raw_vertices"] for r in rows], 50),
        "ompl_ms_p50": pct([r["ompl"]["ms"] for r in rows], 50),
        "shortcut_ms_p50": pct([r["shortcut"]["ms"] for r in rows], 50),
        "speedup_p50": pct([r["ompl"]["ms"] / r["shortcut"]["ms"] for r in rows], 50),
        "ompl_calls_p50": pct([r["ompl"]["calls"] for r in rows], 50),
        "shortcut_calls_p50": pct([r["shortcut"]["calls"] for r in rows], 50),
        "length_ratio_p50": pct(ratio("length"), 50),
        "length_ratio_p90": pct(ratio("length"), 90),
        "duration_ratio_p50": pct(ratio("duration_s"), 50),
        "duration_ratio_p90": pct(ratio("duration_s"), 90),
        "raw_over_ompl_length_p50": pct([r["raw_length"] / r["ompl"]["length"] for r in both], 50),
        "invalid_ompl": sum(not r["ompl"]["valid"] for r in rows),
        "invalid_shortcut": sum(not r["shortcut"]["valid"] for r in rows),
        "colliding_exact_ompl": sum(r["ompl"]["collides_exact"] for r in rows),
        "colliding_exact_shortcut": sum(r["shortcut"]["collides_exact"] for r in rows),
        "rows": rows,
    }


def run(args) -> dict:
    fig = _robot(args.robot, args.targets or 16, args.seed, 5)
    for key in ("paths", "ompl_ms_p50", "shortcut_ms_p50", "speedup_p50", "ompl_calls_p50", "shortcut_calls_p50",
                "length_ratio_p50", "duration_ratio_p50", "invalid_ompl", "invalid_shortcut"):
        print(f"{key}: {fig[key]:.3g}")
    return {"robot": args.robot, "repeats": 5, **fig}


__all__ = ["run"]
