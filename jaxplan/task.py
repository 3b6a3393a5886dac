"""Pick-task geometry: the picked object, the approach gap and the virtual storage boxes (thesis §4.2.3.2).

During offline planning the storage surface and the object below each grid pose are not in the scene,
so each cell gets *virtual* axis-aligned boxes the arm must clear: the storage surface around the cell up
to the object's top (the arm stays above the target height), and the object itself (§4.2.5). For the
retract the object is attached to the tool as spheres.

A pick: the approach ends at the cell pose, the tool (TCP) ``approach_gap`` above the object's top; the
grasp itself (down by the gap, close, up by the gap) is the controller's; the retract starts at the cell
pose again, with the object in the gripper: its top ``grasp_depth`` above the TCP (between the fingers),
so its bottom is ``approach_gap + grasp_depth`` above the surface it was taken from.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from jaxplan.errors import InvalidInput


@dataclasses.dataclass(frozen=True)
class TaskGeometry:
    """The pick object and the space kept around it (thesis values by default)."""

    object_diameter: float = 0.10
    """Pick object (thesis: ~10 cm diameter) [m]."""
    object_height: float = 0.10
    """Pick object height (thesis: ~10 cm) [m]."""
    approach_gap: float = 0.05
    """Gap between the tool (TCP) and the object's top at a cell pose [m]."""
    storage_half: float = 0.15
    """Half side of the virtual storage surface around each cell (xy) [m]; the arm stays above the
    object's top inside it (thesis §4.2.3.2: the end-effector stays above the target height)."""
    grasp_depth: float | None = None
    """How far the grasped object's top reaches above the TCP, between the fingers [m]; None: the robot's end
    effector's (`Robot.grasp_depth`, 0 for the bare flange), filled in by `resolve`."""

    def __post_init__(self) -> None:
        if self.grasp_depth is not None and not (isinstance(self.grasp_depth, (int, float))
                                                 and math.isfinite(self.grasp_depth)
                                                 and 0 <= self.grasp_depth < self.object_height):
            raise InvalidInput(f"TaskGeometry.grasp_depth = {self.grasp_depth!r}: must be in [0, object_height)")
        for f in ("object_diameter", "object_height"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidInput(f"TaskGeometry.{f} = {v!r}: must be > 0")
        for f in ("approach_gap", "storage_half"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InvalidInput(f"TaskGeometry.{f} = {v!r}: must be >= 0")

    def resolve(self, robot) -> "TaskGeometry":
        """This geometry with ``grasp_depth`` taken from the robot's end effector where it is None."""
        if self.grasp_depth is not None:
            return self
        return dataclasses.replace(self, grasp_depth=min(float(robot.grasp_depth), 0.9 * self.object_height))

    def object_spheres(self) -> np.ndarray:
        """The grasped object as spheres ``(5, 4)`` ``[x, y, z, r]`` in the tool frame (tool z points down
        into the object: it spans tool z in [-grasp_depth, height - grasp_depth]), inside the object's
        cylinder with their lowest points on its bottom face."""
        r, h = self.object_diameter / 2, self.object_height
        bottom = h - (self.grasp_depth or 0.0)
        rs = 0.6 * r
        out = [[0.0, 0.0, bottom - min(r, h / 2), min(r, h / 2)]]
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            rr = min(rs, h / 2)
            out.append([dx * (r - rr), dy * (r - rr), bottom - rr, rr])
        return np.asarray(out, np.float32)

    def virtual_boxes(self, positions: np.ndarray) -> dict[str, np.ndarray]:
        """Per-cell virtual boxes ``(M, V, 6)`` ``[lo xyz, hi xyz]`` for cell tool positions ``(M, 3)``:
        ``storage`` (surface up to the object's top), ``object`` (the pick object) and ``storage_attached``
        (the surface itself, which the grasped object must stay above)."""
        P = np.asarray(positions, np.float64)
        lo_xy = P[:, :2] - self.storage_half
        hi_xy = P[:, :2] + self.storage_half
        top = P[:, 2] - self.approach_gap
        surface = top - self.object_height
        storage = np.zeros((len(P), 6))
        storage[:, :2], storage[:, 2], storage[:, 3:5], storage[:, 5] = lo_xy, -1.0e3, hi_xy, top
        r = self.object_diameter / 2
        obj = np.stack([P[:, 0] - r, P[:, 1] - r, surface, P[:, 0] + r, P[:, 1] + r, top], -1)
        storage_att = storage.copy()
        storage_att[:, 5] = surface
        return {
            "storage": storage[:, None].astype(np.float32),
            "object": obj[:, None].astype(np.float32),
            "storage_attached": storage_att[:, None].astype(np.float32),
        }


__all__ = ["TaskGeometry"]
