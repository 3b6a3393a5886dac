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
        """The grasped object as spheres ``(n, 4)`` ``[x, y, z, r]`` in the tool frame (tool z points down into
        the object: it spans tool z in [-grasp_depth, height - grasp_depth]) whose union *covers* the object's
        cylinder (every point of it inside a sphere, so that coal on the real cylinder never finds a contact the
        spheres miss).

        Tall objects: n spheres on the axis, each over a slab of half-height a = height / 2n with radius
        √(r² + a²); n ≈ height / diameter keeps the sideways protrusion small, fewer and taller slabs are used
        where the cover would reach below the object by more than half the clearance it has at the start of a
        retract (``approach_gap + grasp_depth``). Flat objects, where even one slab reaches that far: one layer
        of k × k squares over the disc, each covered with its slab by a sphere of radius √(s²/2 + a²)."""
        r, h = self.object_diameter / 2, self.object_height
        top = -(self.grasp_depth or 0.0)
        room = 0.5 * (self.approach_gap + (self.grasp_depth or 0.0))
        n = max(1, round(h / (2 * r)) * 2)
        while n > 1 and math.sqrt(r * r + (h / (2 * n)) ** 2) - h / (2 * n) > room:
            n -= 1
        a = h / (2 * n)
        if math.sqrt(r * r + a * a) - a <= room:
            z = top + a * (2 * np.arange(n) + 1)
            return np.stack([np.zeros(n), np.zeros(n), z, np.full(n, math.sqrt(r * r + a * a))], -1).astype(np.float32)
        a = h / 2
        for k in range(2, 65):
            sq = 2 * r / k
            R = math.sqrt(sq * sq / 2 + a * a)
            if R - a <= room:
                break
        c = -r + sq * (np.arange(k) + 0.5)
        X, Y = (g.ravel() for g in np.meshgrid(c, c))
        near = np.maximum(np.hypot(X, Y) - sq / math.sqrt(2), 0.0) < r  # squares that meet the disc
        X, Y = X[near], Y[near]
        return np.stack([X, Y, np.full(len(X), top + a), np.full(len(X), R)], -1).astype(np.float32)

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
