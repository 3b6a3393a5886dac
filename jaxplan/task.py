"""Pick-task geometry: the picked object, the approach gap and the virtual storage boxes (thesis §4.2.3.2).

During offline planning the storage surface and the object below each grid pose are not in the scene,
so each cell gets *virtual* axis-aligned boxes the arm must clear: the storage surface around the cell up
to the object's top (the arm stays above the target height), and the object itself (§4.2.5). For the
retract the object is attached to the tool as spheres.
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

    def __post_init__(self) -> None:
        for f in ("object_diameter", "object_height"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidInput(f"TaskGeometry.{f} = {v!r}: must be > 0")
        for f in ("approach_gap", "storage_half"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InvalidInput(f"TaskGeometry.{f} = {v!r}: must be >= 0")

    def object_spheres(self) -> np.ndarray:
        """The picked object as spheres ``(5, 4)`` ``[x, y, z, r]`` in the tool frame (tool z points down
        into the object), inside the object's cylinder with their lowest points on its bottom face."""
        r, h, g = self.object_diameter / 2, self.object_height, self.approach_gap
        rs = 0.6 * r
        out = [[0.0, 0.0, g + h - min(r, h / 2), min(r, h / 2)]]
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            rr = min(rs, h / 2)
            out.append([dx * (r - rr), dy * (r - rr), g + h - rr, rr])
        return np.asarray(out, np.float32)

    def virtual_boxes(self, positions: np.ndarray) -> dict[str, np.ndarray]:
        """Per-cell virtual boxes ``(M, V, 6)`` ``[lo xyz, hi xyz]`` for cell tool positions ``(M, 3)``:
        ``storage`` (surface up to the object's top), ``object`` (the pick object) and ``storage_attached``
        (the surface for the attached object, which rests on it when the retract starts)."""
        P = np.asarray(positions, np.float64)
        lo_xy = P[:, :2] - self.storage_half
        hi_xy = P[:, :2] + self.storage_half
        top = P[:, 2] - self.approach_gap
        surface = top - self.object_height
        storage = np.zeros((len(P), 6))
        storage[:, :2], storage[:, 2], storage[:, 3:5], storage[:, 5] = lo_xy, -1.0e3, hi_xy, top
        r = self.object_diameter / 2
        obj = np.stack([P[:, 0] - r, P[:, 1] - r, surface, P[:, 0] + r, P[:, 1] + r, top], -1)
        # The attached object rests on the surface when the retract starts: its box ends 5 mm lower.
        storage_att = storage.copy()
        storage_att[:, 5] = surface - 0.005
        return {
            "storage": storage[:, None].astype(np.float32),
            "object": obj[:, None].astype(np.float32),
            "storage_attached": storage_att[:, None].astype(np.float32),
        }


__all__ = ["TaskGeometry"]
