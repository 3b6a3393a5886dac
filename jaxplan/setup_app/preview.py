"""The live pose-grid preview: batched IK reachability of every grid pose in one compiled call.

The poses are padded to a few fixed sizes (`SIZES`), so dragging a region that changes the number of poses
reuses compiled code; `ReachabilityPreview.warm_up` compiles every size when the robot is loaded. The robot
is made hash-neutral (`live_robot`), so new restrictions or a new initial
configuration recompile nothing either.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from jaxplan.errors import WorkspaceError
from jaxplan.robot import Robot, replace
from jaxplan.workspace import PoseGrid, WorkspaceSpec

SIZES = (64, 512, 4096)
"""Padded batch sizes; larger grids are done in chunks of the largest."""

MAX_POSES = 40_000
"""Grids larger than this are not previewed (a hint to coarsen the steps instead)."""


@dataclasses.dataclass(frozen=True)
class Preview:
    """The reachability of a task's pose grid."""

    positions: np.ndarray
    """(M, 3) grid poses' positions [m]."""
    yaws: np.ndarray
    """(M,) [rad]."""
    found: np.ndarray
    """(M,) on the initial configuration's tool-vertical chart, inside the restrictions (what the grid uses)."""
    any_ik: np.ndarray
    """(M,) any IK solution inside the joint limits."""
    seconds: float

    def per_position(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unique positions ``(P, 3)``, the fraction of their yaws found ``(P,)`` and whether any yaw has IK."""
        pos, inv = np.unique(np.round(self.positions, 9), axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        n = np.bincount(inv, minlength=len(pos))
        frac = np.bincount(inv, weights=self.found.astype(float), minlength=len(pos)) / np.maximum(n, 1)
        anyik = np.bincount(inv, weights=self.any_ik.astype(float), minlength=len(pos)) > 0
        return pos, frac, anyik

    def counts(self) -> str:
        return (f"{int(self.found.sum())} of {len(self.found)} poses reachable on the chart "
                f"({int(self.any_ik.sum())} with any IK)")


def live_robot(robot: Robot) -> Robot:
    """``robot`` with a fixed model hash: the hash is static pytree metadata, so live checks of a robot whose
    restrictions or configurations change while dragging would otherwise recompile every time."""
    return replace(robot, model_hash="setup-live")


def padded_size(n: int) -> int:
    for s in SIZES:
        if n <= s:
            return s
    return SIZES[-1]


class ReachabilityPreview:
    """Batched reachability for one robot (the task's: mounted, with its restrictions and initial configuration)."""

    def __init__(self, robot: Robot):
        self.robot = live_robot(robot)

    def set_robot(self, robot: Robot) -> None:
        self.robot = live_robot(robot)

    def warm_up(self) -> float:
        """Compile every padded size; returns the seconds spent."""
        from jaxplan.kinematics import tool_pose
        from jaxplan.workspace import gripper_down

        t = time.perf_counter()
        p = np.asarray(tool_pose(self.robot, np.asarray(self.robot.q_initial, np.float32)[None]))[0, :3, 3]
        for n in SIZES:
            pos, yaw = np.repeat(p[None], n, 0), np.zeros(n)
            self._run(PoseGrid(pos, yaw, gripper_down(pos, yaw)))
        return time.perf_counter() - t

    def _run(self, grid: PoseGrid) -> tuple[np.ndarray, np.ndarray]:
        from jaxplan.grid.compute import reachability

        M = len(grid)
        found, any_ik = np.zeros(M, bool), np.zeros(M, bool)
        step = SIZES[-1]
        for s in range(0, M, step):
            e = min(s + step, M)
            n = padded_size(e - s)
            idx = np.minimum(np.arange(s, s + n), e - 1)  # pad with the last pose
            sub = PoseGrid(grid.positions[idx], grid.yaws[idx], grid.poses[idx])
            _, f, a = reachability(self.robot, sub)
            found[s:e], any_ik[s:e] = f[: e - s], a[: e - s]
        return found, any_ik

    def compute(self, spec: WorkspaceSpec) -> Preview:
        """The reachability of every pose of ``spec``'s grid (`WorkspaceError` if it is empty or too large)."""
        t = time.perf_counter()
        grid = PoseGrid.from_spec(spec)
        if len(grid) > MAX_POSES:
            raise WorkspaceError(f"workspace {spec.name!r} has {len(grid)} poses: more than the preview's {MAX_POSES} "
                                 "(use larger steps)")
        found, any_ik = self._run(grid)
        return Preview(grid.positions, grid.yaws, found, any_ik, time.perf_counter() - t)


__all__ = ["MAX_POSES", "SIZES", "Preview", "ReachabilityPreview", "live_robot", "padded_size"]
