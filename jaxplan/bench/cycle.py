"""`jaxplan bench cycle` (`scripts/benchmark.py cycle`): how long the executed approach motions last (issue 16).

60 random gripper-down targets in the robot's default workspace, empty scene. For each, the executed duration
of `PickPlanner.plan_approach`'s trajectory, with the default parameters (the straight chart motion from the
start is one of the ranked options), with the grid's part alone (``shortcut=False``: the stored approach warped onto
the target, or stored approach + short online motion), with stored + short motion only (``warp=False``, corners
blended) and the same stopping at every corner (``blend=0``), against the reference the issue names: a straight joint-space line on the tool-vertical chart
from the initial configuration to the target configuration, timed by the same parameterization, the best over
every IK branch of every grasp-equivalent yaw. Also the online segment's duration and wrist turn (picks served by
stored + short motion), what a warp adds to its stored approach's duration, and how well the ranking's predicted
duration matches the parameterized one. In clutter (the online benchmark's problems),
the default planner's executed approach against the simplified path of the online benchmark's peer (plain OMPL
+ coal), timed by the same parameterization.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


def _segment_span(traj, label: str) -> tuple[float, int, int]:
    """Duration [s] and first/last sample index of the samples labelled ``label``."""
    idx = [k for k, lab in enumerate(traj.segment_labels) if lab == label]
    m = np.isin(traj.segment, idx)
    if not m.any():
        return 0.0, 0, 0
    k = np.nonzero(m)[0]
    a, b = max(int(k[0]) - 1, 0), int(k[-1])
    return float(traj.time_from_start[b] - traj.time_from_start[a]), a, b


def _timed(robot, path) -> float:
    """Duration [s] of a reference joint path (the straight motion, the peer's path) by our parameterization."""
    from jaxplan.timing import parameterize

    traj = parameterize(np.asarray(path, np.float64), np.asarray(robot.velocity, np.float64),
                        np.asarray(robot.acceleration, np.float64), robot.joint_names, max_step=0.05, min_pieces=32)
    return float(traj.time_from_start[-1])


def run(args) -> dict:
    from jaxplan.bench.online import default_grid
    from jaxplan.pick import PickParams, PickPlanner
    from jaxplan.planning.chart import realize
    from jaxplan.workspace import gripper_down

    n = args.targets or 60
    robot, spec, grid = default_grid(args.robot)
    rng = np.random.default_rng(args.seed)
    lo, hi = np.asarray(spec.min), np.asarray(spec.max)
    Ts = gripper_down(rng.uniform(lo, hi, (n, 3)), rng.uniform(-np.pi, np.pi, n))
    planners = {"default": PickPlanner(robot, grid, params=PickParams()),
                "grid_only": PickPlanner(robot, grid, params=dataclasses.replace(PickParams(), shortcut=False)),
                "grid_stored": PickPlanner(robot, grid, params=dataclasses.replace(PickParams(), shortcut=False,
                                                                                   warp=False)),
                "grid_only_stop": PickPlanner(robot, grid, params=dataclasses.replace(PickParams(), shortcut=False,
                                                                                      warp=False, blend=0.0))}
    q0 = np.asarray(robot.q_initial, np.float64)
    ref = planners["default"]
    straight = np.full(n, np.nan)
    for i, T in enumerate(Ts):
        goals = ref.goal_configs(T, clear=False)
        best = math.inf
        for g in goals:
            W = realize(robot, ref.chart, np.stack([q0, g])[None], math.radians(1.0))[0]
            best = min(best, _timed(robot, W))
        straight[i] = best
    fig: dict = {"robot": robot.name, "targets": n, "straight_duration_p50_s": float(np.nanmedian(straight))}
    for name, pp in planners.items():
        dur, ratio, online_s, turn, pred_err, extra, modes, served = [], [], [], [], [], [], {}, {}
        for i, T in enumerate(Ts):
            res = pp.plan_approach(T)
            modes[res.mode] = modes.get(res.mode, 0) + 1
            if not res.success:
                continue
            labels = [lab for _, lab in res.segments]
            key = "+".join(labels)
            served[key] = served.get(key, 0) + 1
            d = float(res.trajectory.time_from_start[-1])
            dur.append(d)
            if np.isfinite(straight[i]):
                ratio.append(d / straight[i])
            if np.isfinite(res.predicted_s):
                pred_err.append(abs(res.predicted_s - d) / d)
            if labels == ["warped"]:
                c = res.cell
                extra.append(d - _timed(robot, grid.approach[c, : grid.approach_len[c]]))
            if res.mode == "grid" and "online" in labels:
                s, a, b = _segment_span(res.trajectory, "online")
                online_s.append(s)
                P = res.trajectory.positions
                turn.append(math.degrees(abs(P[b, -1] - P[a, -1])))
        fig[name] = {
            "modes": modes,
            "served": served,
            "approach_duration_p50_s": float(np.median(dur)) if dur else math.nan,
            "duration_ratio_vs_straight_p50": float(np.median(ratio)) if ratio else math.nan,
            "duration_ratio_vs_straight_p90": float(np.percentile(ratio, 90)) if ratio else math.nan,
            "online_segment_p50_s": float(np.median(online_s)) if online_s else math.nan,
            "online_segment_p90_s": float(np.percentile(online_s, 90)) if online_s else math.nan,
            "wrist_turn_p50_deg": float(np.median(turn)) if turn else math.nan,
            "wrist_turn_max_deg": float(np.max(turn)) if turn else math.nan,
            "warp_extra_p50_s": float(np.median(extra)) if extra else math.nan,
            "warp_extra_p90_s": float(np.percentile(extra, 90)) if extra else math.nan,
            "predicted_error_p50": float(np.median(pred_err)) if pred_err else math.nan,
        }
        print(name, fig[name], flush=True)
    fig["clutter"] = _clutter(args, robot, spec, planners["default"])
    print("clutter", fig["clutter"], flush=True)
    return fig


def _clutter(args, robot, spec, pp) -> dict:
    """The online benchmark's cluttered problems: our executed approach against the peer's simplified path (plain
    OMPL + coal, `jaxplan.bench.online.peer_plan`, 10 s), the peer's path timed by the same parameterization."""
    from jaxplan.bench.online import peer_plan, problem
    from jaxplan.exact import ExactChecker
    from jaxplan.scene import Scene

    n = args.clutter
    rng = np.random.default_rng(args.seed + 1)
    exact = ExactChecker(robot)
    ratio, ours, theirs, both, only_ours, only_peer = [], [], [], 0, 0, 0
    for _ in range(n):
        T, scene = problem(robot, spec, rng)
        pp.set_scene(scene)
        res = pp.plan_approach(T)
        ok, _, _, path = peer_plan(pp, exact, scene, T, 10.0)
        if res.success and ok:
            both += 1
            d = float(res.trajectory.time_from_start[-1])
            dp = _timed(robot, path)
            ours.append(d)
            theirs.append(dp)
            ratio.append(d / dp)
        only_ours += int(res.success and not ok)
        only_peer += int(ok and not res.success)
    pp.set_scene(Scene.build())  # the empty scene again
    return {"problems": n, "both_solved": both, "only_ours": only_ours, "only_peer": only_peer,
            "approach_duration_p50_s": float(np.median(ours)) if ours else math.nan,
            "peer_duration_p50_s": float(np.median(theirs)) if theirs else math.nan,
            "duration_ratio_vs_peer_p50": float(np.median(ratio)) if ratio else math.nan,
            "duration_ratio_vs_peer_p90": float(np.percentile(ratio, 90)) if ratio else math.nan}


__all__ = ["run"]
