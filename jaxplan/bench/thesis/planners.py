"""The planners under test in the thesis benchmark (but OMPL's projected state space, `projected`): each
plans one query and returns a `Trial` with its wall time."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np


@dataclasses.dataclass
class Trial:
    """One planning call of one configuration."""

    success: bool
    time_s: float
    """Wall time around the planning call [s], overruns of the time limit included."""
    path: np.ndarray | None = None
    """(T, dof) returned waypoints."""
    note: str = ""
    """Short category: the planner's message, `PickResult.mode`, ..."""
    evals: int = 0
    """Constraint evaluations (``orientation_projected``)."""


NO_GOAL = "no goal configuration"
"""`Trial.note` of a configuration that found no goal configuration (not planned)."""


def no_goal() -> Trial:
    """The trial of a configuration without a goal configuration."""
    return Trial(False, 0.0, None, NO_GOAL)


def plan_joint(robot, scene, q0, qg, lo, hi, check, time_limit, seed) -> Trial:
    """RRTConnect in 6-D joint space through the project's OMPL adapter (one batched check per edge), simplified
by OMPL's simplifier as MoveIt does."""
    from jaxplan.planning.checker import states_valid
    from jaxplan.planning.ompl import plan
    from jaxplan.planning.params import PlannerConfig

    cfg = PlannerConfig(planner="RRTConnect", time_limit=time_limit, attempts=1, repeats=1, simplify=True,
                        simplifier="ompl", resolution=math.radians(1.0), seed=seed, try_direct=False)
    t = time.perf_counter()
    res = plan(q0, qg, np.asarray(lo, np.float64), np.asarray(hi, np.float64),
               lambda Q: states_valid(robot, scene, Q, check), cfg)
    return Trial(res.success, time.perf_counter() - t, res.path, res.message)


def plan_chart(robot, scene, chart, q0, qg, time_limit, seed, try_direct) -> Trial:
    """`plan_motion` on the tool-vertical chart, as the grid's fill-in uses it (``try_direct``: the straight
    chart segment first)."""
    from jaxplan.planning.motion import plan_motion
    from jaxplan.planning.params import CheckParams, PlannerConfig

    cfg = PlannerConfig(time_limit=time_limit, attempts=1, repeats=1)
    t = time.perf_counter()
    path, _ = plan_motion(robot, scene, CheckParams(margin=0.01), cfg, chart, np.asarray(q0, np.float32),
                          np.asarray(qg, np.float32),
                          None, None, None, seed, try_direct=try_direct)
    return Trial(path is not None, time.perf_counter() - t, path, "ok" if path is not None else "no solution")


def plan_precomputed(robot, grid, scene, T, time_limit, seed) -> Trial:
    """`PickPlanner.plan_approach` with the stored grid (thesis §4.4)."""
    from jaxplan.pick import PickParams, PickPlanner
    from jaxplan.planning.params import PlannerConfig

    pp = PickPlanner(robot, grid, scene, PickParams(seed=seed, full=PlannerConfig(time_limit=time_limit, attempts=1,
                                                                                   repeats=1)))
    t = time.perf_counter()
    res = pp.plan_approach(T)
    return Trial(res.success, time.perf_counter() - t, res.path, res.mode)


__all__ = ["NO_GOAL", "Trial", "no_goal", "plan_chart", "plan_joint", "plan_precomputed"]
