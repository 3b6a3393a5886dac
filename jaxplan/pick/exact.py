"""The last fallback of an online pick: OMPL on the tool-vertical chart with coal on the robot's real meshes as
the state check.

The sphere model is conservative (its certified cover protrudes beyond the meshes by a few cm, plus the
clearance margin), so in clutter it can reject every IK branch of a target that the real arm reaches, or close a
narrow passage. Only then does the planner plan the way a plain OMPL + coal planner does: states are valid when
they keep the restrictions (and coupled limits), keep the tool vertical within the tolerance, the real
meshes (gripper and attached object included) clear the scene *by the same margin* the spheres are held to, and
the arm clears itself: its spheres do not overlap (the planner's own self-collision test, one batched JAX call;
the spheres cover the meshes), or where they do, its meshes clear each other by the margin (coal). Most of the
coal calls of a long path had been self pairs whose loose boxes overlap (a UR10 straight motion's dense
re-check: ~2.9 pairs per state, no scene pair). And where the planner's own sphere check passes a state (the
spheres clear the scene by the margin and each other), coal is not asked at all (`ExactFallback` ``vouch``: a long
path's re-check, `VOUCH_MIN`). The
result is re-checked at the dense check's sampling (`jaxplan.planning.checker.sampling`: no point of the arm
moves more than the margin between two samples), so what it returns is clear on the real geometry.
Obstacles out of the arm's reach (horizontal distance from the base axis beyond `Robot.joint_reach`) are left
out of the coal calls.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from jaxplan.paths import densify_batch
from jaxplan.planning.chart import VerticalChart, chart_bounds, chart_from_joints, chart_to_joints, realize
from jaxplan.planning.checker import resolve_margin, sampling, self_clear
from jaxplan.planning.ompl import plan
from jaxplan.planning.params import CheckParams, PlannerConfig
from jaxplan.robot import Robot
from jaxplan.scene import Scene, primitive_lists


def reachable_part(robot: Robot, scene: Scene, reach: float) -> Scene:
    """The primitives of ``scene`` that come within ``reach`` [m] (horizontally) of the robot's base axis: a
    primitive's centre's horizontal distance less its bounding radius (a capsule's or a cylinder's: about the middle
    of its axis, which also bounds its end caps). Every primitive of a kind at once (a point cloud: thousands)."""
    c = np.asarray(robot.T_frame_link, np.float64)[0][:2, 3]
    a = lambda field: np.asarray(getattr(scene, field), np.float64)  # noqa: E731

    def within(kind: str, centre: np.ndarray, extent: np.ndarray) -> np.ndarray:
        near = np.linalg.norm(centre[:, :2] - c, axis=1) - extent <= reach
        return np.asarray(getattr(scene, f"{kind}_mask"), bool) & near

    def axial(kind: str) -> np.ndarray:
        p0, p1 = a(f"{kind}_p0"), a(f"{kind}_p1")
        return within(kind, (p0 + p1) / 2, a(f"{kind}_radius") + np.linalg.norm(p1 - p0, axis=1) / 2)

    cut = dataclasses.replace(scene, box_mask=within("box", a("box_center"), np.linalg.norm(a("box_half"), axis=1)),
                              sphere_mask=within("sphere", a("sphere_center"), a("sphere_radius")),
                              capsule_mask=axial("capsule"), cylinder_mask=axial("cylinder"))
    planes, boxes, spheres, caps, cyls = primitive_lists(cut)
    return Scene.build(planes=planes, boxes=boxes, spheres=spheres, capsules=caps, cylinders=cyls)


VOUCH_MIN = 64
"""`ExactFallback.valid` asks its ``vouch`` check first from this many states on (a path's dense re-check; an OMPL
edge's few states go to coal directly, where one more batched call would cost more than it saves)."""


class ExactFallback:
    """Plans and checks on the real meshes with coal (see the module docstring). Building it reads the meshes
    (pytorch-kinematics + coal): the planner makes one on first need.

    ``vouch(q (N, dof), scene, attached) -> (N,)``: optionally the planner's own sphere check; a state it passes
    is valid here too (the spheres cover the meshes and clear the scene by the margin), so coal is asked only about
    the others (`VOUCH_MIN`): a long path's re-check costs one batched call where the spheres clear it."""

    def __init__(self, robot: Robot, chart: VerticalChart, check: CheckParams, attached_geometry: tuple,
                 vouch: Callable[[np.ndarray, Scene, bool], np.ndarray] | None = None):
        from jaxplan.exact import ExactChecker

        self.vouch = vouch
        self.robot, self.chart, self.check = robot, chart, check
        self.exact = ExactChecker(robot)
        self.attached_geometry = attached_geometry
        self.margin = resolve_margin(robot, check)
        self._sampling = sampling(robot, check)
        self._cos_tol = math.cos(math.radians(check.tilt_tol_deg))
        self._reach = float(np.max(np.asarray(robot.joint_reach, np.float64))) + self.margin + 0.05
        self._near: tuple[Scene, Scene] | None = None  # (live scene, its reachable part): one per set scene
        self._geometry: tuple[Scene, list] | None = None  # (scene, its coal obstacles): built once per scene

    def _obstacles(self, scene: Scene) -> list:
        if self._geometry is None or self._geometry[0] is not scene:
            from jaxplan.exact import scene_geometry

            self._geometry = (scene, scene_geometry(scene))
        return self._geometry[1]

    def valid(self, q: np.ndarray, scene: Scene, attached: bool = False) -> np.ndarray:
        """``(N,)``: restrictions, coupled limits, tool tilt, the real meshes clear of ``scene`` (its part within the
        arm's reach) by the margin, and the arm clear of itself (its spheres apart, as the planner's check has them,
        or else its meshes apart by the margin); states ``vouch`` passes are valid without coal."""
        r = self.robot
        q = np.atleast_2d(np.asarray(q, np.float64))
        lo, hi = ((r.restrict_lower, r.restrict_upper) if self.check.restricted else (r.lower, r.upper))
        ok = np.all((q >= np.asarray(lo) - 1e-6) & (q <= np.asarray(hi) + 1e-6), axis=1)
        A = np.asarray(r.coupled_A, np.float64)
        if len(A):
            s = q @ A.T
            ok &= np.all((s >= np.asarray(r.coupled_lower)) & (s <= np.asarray(r.coupled_upper)), axis=1)
        sure = np.zeros(len(q), bool)
        if self.vouch is not None and ok.sum() >= VOUCH_MIN:
            idx = np.flatnonzero(ok)
            sure[idx[np.asarray(self.vouch(q[idx], scene, attached), bool)]] = True
            ok &= ~sure
        if ok.any():
            tool = self.exact.tcp_poses(q[ok])
            ok[ok] = -tool[:, 2, 2] >= self._cos_tol
        if ok.any():  # self-collision: the spheres first (one batched call), coal's mesh pairs where they overlap
            overlap = ~self_clear(r, q[ok])
            ok[ok] = ~self.exact.collides_with(q[ok], self._obstacles(self._reachable(scene)), self.margin,
                                               self.attached_geometry if attached else None,
                                               self_collision=overlap)  # guard: exact fallback self-collision
        return ok | sure

    def _reachable(self, scene: Scene) -> Scene:
        if self._near is None or self._near[0] is not scene:
            self._near = (scene, reachable_part(self.robot, scene, self._reach))
        return self._near[1]

    def clear_sets(self, sets: list[np.ndarray], scene: Scene, attached: bool = False) -> list[np.ndarray]:
        """`valid` of several sets of states ``(G_k, dof)`` against ``scene`` in one call (one FK, one coal batch):
        per set ``(G_k,)``."""
        flat = np.concatenate([np.reshape(q, (-1, self.robot.dof)) for q in sets])
        ok = self.valid(flat, scene, attached) if len(flat) else np.zeros(0, bool)
        return np.split(ok, np.cumsum([len(q) for q in sets])[:-1])

    def plan(self, q_from: np.ndarray, goals: np.ndarray, scene: Scene, attached: bool,
             config: PlannerConfig, goals_clear: np.ndarray | None = None) -> np.ndarray | None:
        """A joint path ``(T, dof)`` from ``q_from`` to one of ``goals (G, dof)``, checked densely on the real
        meshes, or None. ``goals_clear (G,)``: the goals' `valid` against this scene when already known
        (`clear_sets`)."""
        r, chart = self.robot, self.chart
        goals = np.atleast_2d(np.asarray(goals, np.float64))
        goals = goals[self.valid(goals, scene, attached) if goals_clear is None else np.asarray(goals_clear, bool)]
        q0 = np.asarray(q_from, np.float64)
        if len(goals) == 0 or not self.valid(q0[None], scene, attached)[0]:
            return None
        u = chart_from_joints(r, chart, np.concatenate([q0[None], goals])).astype(np.float64)
        blo, bhi = chart_bounds(r, chart, u[0], u[1:])
        res = plan(u[0], u[1:] if len(u) > 2 else u[1], blo, bhi,
                   lambda U: self.valid(chart_to_joints(r, chart, U), scene, attached), config)
        if not res.success:
            return None
        path = realize(r, chart, chart_to_joints(r, chart, res.path)[None].astype(np.float64),
                       self._sampling[0]).astype(np.float64)[0]
        dense, _ = densify_batch(path[None], np.array([len(path)]), *self._sampling)
        return path if self.valid(dense, scene, attached).all() else None  # guard: exact fallback re-check


__all__ = ["ExactFallback", "reachable_part"]
