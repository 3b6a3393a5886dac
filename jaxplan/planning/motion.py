"""One motion on the tool-vertical chart with OMPL: the planner the grid fill-in and the online picks share.

OMPL samples the chart's 4 coordinates, so the tilt constraint holds by construction; every edge is
checked by one batched call of the dense state checker on the joint states the chart maps it to. OMPL steps
along its edges uniformly in chart coordinates, the dense check at the arm's own joint weights (finer for the
joints that move the most), so the realized path is checked densely once more before it is returned: every
caller (the grid fill-in, online picks, the set-up trial) gets only paths the dense check passes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from jaxplan.planning.chart import VerticalChart, chart_bounds, chart_from_joints, chart_to_joints, realize
from jaxplan.planning.checker import paths_valid, states_valid
from jaxplan.planning.params import CheckParams, PlannerConfig
from jaxplan.robot import Robot
from jaxplan.scene import Scene


def plan_motion(
    robot: Robot,
    scene: Scene,
    check: CheckParams,
    planner: PlannerConfig,
    chart: VerticalChart,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    vboxes: np.ndarray | None = None,
    attached: np.ndarray | None = None,
    vboxes_attached: np.ndarray | None = None,
    seed: int | None = None,
    try_direct: bool = True,
    near: tuple[int, ...] | None = None,
) -> tuple[np.ndarray | None, float]:
    """Plan ``q_start (dof,) → q_goal`` on ``chart``; ``q_goal`` is one configuration ``(dof,)`` or several
    ``(K, dof)`` (any of them will do: e.g. every IK branch of a target). Returns joint waypoints ``(T, dof)`` (or
    None) and the seconds spent. ``vboxes (V, 6)`` / ``attached (A, 4)`` / ``vboxes_attached`` as in
    `states_valid` (``near`` too). A path the dense check (`paths_valid`) rejects is no path: None."""
    from jaxplan.planning.ompl import plan  # OMPL is loaded only when something is planned

    def is_valid(U: np.ndarray) -> np.ndarray:
        return states_valid(robot, scene, chart_to_joints(robot, chart, U), check, vboxes, attached, vboxes_attached,
                            near)

    goals = np.atleast_2d(np.asarray(q_goal, np.float64))
    u = chart_from_joints(robot, chart, np.concatenate([np.asarray(q_start, np.float64)[None], goals])).astype(np.float64)
    u0, ug = u[0], u[1:]
    lo, hi = chart_bounds(robot, chart, u0, ug)
    cfg = dataclasses.replace(planner, resolution=math.radians(check.resolution_deg) / 2, seed=seed,
                              try_direct=try_direct)
    res = plan(u0, ug if len(ug) > 1 else ug[0], lo, hi, is_valid, cfg)
    if not res.success:
        return None, res.planning_time
    corners = chart_to_joints(robot, chart, res.path)
    reached = int(np.argmin(np.abs(ug - res.path[-1]).max(axis=1)))
    corners[0], corners[-1] = q_start, goals[reached]
    path = realize(robot, chart, corners[None], math.radians(check.resolution_deg))[0]
    per_path = [None if b is None else np.asarray(b, np.float32)[None] for b in (vboxes, vboxes_attached)]
    if not paths_valid(robot, scene, path[None], np.array([len(path)]), check, per_path[0], attached, per_path[1], near)[0]:  # guard: OMPL path re-check
        return None, res.planning_time
    return path, res.planning_time


def warm_up_motion_checks(robot: Robot, scene: Scene, check: CheckParams, chart: VerticalChart,
                          vboxes: np.ndarray | None = None, attached: np.ndarray | None = None,
                          vboxes_attached: np.ndarray | None = None,
                          sizes: tuple[int, ...] = (1, 100, 200, 400, 1000)) -> None:
    """Compile the checker shapes OMPL's callbacks use (single states, edges up to the direct start–goal edge)
    before any timed planning: compilation inside a planner's time limit would make results depend on which
    process ran a job."""
    q = np.asarray(robot.q_initial, np.float32)[None]
    u = chart_from_joints(robot, chart, q)
    for n in sizes:
        chart_to_joints(robot, chart, np.repeat(u, n, 0))
        qs = np.repeat(q, n, 0)
        states_valid(robot, scene, qs, check, vboxes)
        if attached is not None:
            states_valid(robot, scene, qs, check, vboxes, attached, vboxes_attached)


__all__ = ["plan_motion", "warm_up_motion_checks"]
