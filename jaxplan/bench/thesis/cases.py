"""The planning queries of the thesis benchmark: the thesis' single target, or random targets in clutter."""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxplan.bench.thesis.goals import goal


@dataclasses.dataclass(frozen=True)
class Case:
    """One planning query: a gripper-down target and the scene around it."""

    T: np.ndarray
    """(4, 4) target tool pose in the world."""
    scene: object
    """`jaxplan.Scene`."""


def single_case(robot, spec) -> tuple[Case, dict]:
    """The thesis' single query: half a lattice step off a lattice point near the middle of the box (in x, y
    and z), yaw 0.6 rad (the grid has yaws 0 and π/2), no obstacles; and its description for the JSON."""
    import jaxplan
    from jaxplan.workspace import gripper_down

    lo, hi = np.asarray(spec.min, float), np.asarray(spec.max, float)
    step = np.array([spec.step_xy, spec.step_xy, spec.step_z])
    n = np.floor((hi - lo) / step + 1e-9).astype(int) + 1
    p = lo + step * (n // 2) + step / 2
    yaw = 0.6
    T = gripper_down(p[None], np.array([yaw]))[0]
    return Case(T, jaxplan.Scene.build()), {"position": p.tolist(), "yaw": yaw, "T_world_tool": T.tolist(),
                                           "lattice_offset": (step / 2).tolist(), "grid_yaws": spec.yaws().tolist()}


def random_cases(robot, spec, n: int, k: int, rng: np.random.Generator) -> list[Case]:
    """``n`` random gripper-down targets in the workspace box (random yaw), each with ``k`` random boxes
    (half extents 5–15 cm) around the robot, none within 0.35 m (xy) of the target, none touching the start
    configuration or the target's chart configuration (5 cm margin)."""
    from jaxplan.clutter import random_box_scene
    from jaxplan.planning.chart import chart_for
    from jaxplan.planning.params import CheckParams
    from jaxplan.scene import Scene, bucket
    from jaxplan.workspace import gripper_down

    chart = chart_for(robot, robot.q_initial)
    lo, hi = np.asarray(spec.min, float), np.asarray(spec.max, float)
    q0 = np.asarray(robot.q_initial, np.float64)
    free = CheckParams(tilt_tol_deg=180.0, restricted=True, margin=0.0)
    cap = {"box": bucket(k)}
    cases = []
    for _ in range(n):
        T = gripper_down(rng.uniform(lo, hi)[None], rng.uniform(-np.pi, np.pi, 1))[0]
        qg = goal(robot, Scene.build(), T, q0, robot.restrict_lower, robot.restrict_upper, free, chart)
        keep = np.stack([q0] + ([qg] if qg is not None else []))
        scene = random_box_scene(robot, rng, k, T[:2, 3], half=(0.05, 0.15), keep_clear=keep, capacity=cap["box"])
        cases.append(Case(T, scene))
    return cases


__all__ = ["Case", "random_cases", "single_case"]
