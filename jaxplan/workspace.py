"""The pick workspace and its grid of gripper-down tool poses (thesis §4.2.2).

Positions are sampled on a regular lattice (horizontal step, vertical step) inside a box, a vertical
cylinder or a sphere; orientations are gripper-down (tool z = world −z, roll and pitch locked) with
``yaw_samples`` yaws spread over [0, π) (a parallel gripper is symmetric under a half turn).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Literal

import numpy as np

from jaxplan._toml import read_toml
from jaxplan.errors import WorkspaceError

Shape = Literal["box", "cylinder", "sphere"]

# Tool orientation with yaw 0: tool x = world x, tool z = world −z.
R_DOWN = np.diag([1.0, -1.0, -1.0])


@dataclasses.dataclass(frozen=True)
class WorkspaceSpec:
    """Where the pick poses lie and how densely they are sampled."""

    name: str = "workspace"
    """Grid name (also the default output directory under ``grids/``)."""
    frame: str = "base_link"
    """Reference frame of the coordinates (the robot's root link)."""
    shape: Shape = "box"
    """``box`` (min/max), ``cylinder`` (vertical: centre xy + radius, z from min/max) or ``sphere``."""
    min: tuple[float, float, float] = (0.2, -1.0, 0.0)
    """Lower corner [m] (box; cylinder z range; also bounds the lattice of the other shapes)."""
    max: tuple[float, float, float] = (0.9, -0.3, 0.6)
    """Upper corner [m]."""
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Centre of a cylinder (x, y used) or sphere [m]."""
    radius: float = 0.0
    """Radius of a cylinder or sphere [m]."""
    step_xy: float = 0.07
    """Horizontal sampling step [m] (thesis: 7 cm)."""
    step_z: float = 0.14
    """Vertical sampling step [m] (thesis: 14 cm)."""
    yaw_samples: int = 2
    """Yaws per position, spread over [0, π) (thesis: 2)."""
    yaw_offset: float = 0.0
    """First yaw [rad]."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise `WorkspaceError` naming the first bad field."""
        for f in ("min", "max", "center"):
            v = getattr(self, f)
            if len(v) != 3 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in v):
                raise WorkspaceError(f"workspace {self.name!r}: {f} must be 3 finite numbers, got {v!r}")
        if self.shape not in ("box", "cylinder", "sphere"):
            raise WorkspaceError(f"workspace {self.name!r}: unknown shape {self.shape!r} (box, cylinder, sphere)")
        axes = "xyz"
        for i in range(3):
            if self.shape == "box" or (self.shape == "cylinder" and i == 2):
                if self.min[i] > self.max[i]:
                    raise WorkspaceError(
                        f"workspace {self.name!r}: min {axes[i]} = {self.min[i]} > max {axes[i]} = {self.max[i]}"
                    )
        if self.shape != "box" and not (math.isfinite(self.radius) and self.radius > 0):
            raise WorkspaceError(f"workspace {self.name!r}: a {self.shape} needs radius > 0, got {self.radius}")
        for f in ("step_xy", "step_z"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise WorkspaceError(f"workspace {self.name!r}: {f} must be > 0, got {v!r}")
        if not (isinstance(self.yaw_samples, int) and self.yaw_samples >= 1):
            raise WorkspaceError(f"workspace {self.name!r}: yaw_samples must be an integer >= 1, got {self.yaw_samples!r}")
        if not self.name or "/" in self.name:
            raise WorkspaceError(f"workspace name must be non-empty without '/', got {self.name!r}")

    @staticmethod
    def from_toml(path: str | Path) -> "WorkspaceSpec":
        """Load from a TOML file whose keys are the field names (lists for the 3-vectors)."""
        p = Path(path)
        data = read_toml(p, "workspace", WorkspaceError)
        data = data.get("workspace", data)
        known = {f.name for f in dataclasses.fields(WorkspaceSpec)}
        unknown = set(data) - known
        if unknown:
            raise WorkspaceError(f"workspace file {str(p)!r}: unknown keys {sorted(unknown)}; known {sorted(known)}")
        try:
            return WorkspaceSpec.from_dict(data)
        except WorkspaceError as e:
            raise WorkspaceError(f"workspace file {str(p)!r}: {e}") from None

    @staticmethod
    def from_dict(data: dict) -> "WorkspaceSpec":
        """From a plain dict (TOML table, stored manifest); 3-vectors may be lists."""
        data = dict(data)
        for k in ("min", "max", "center"):
            if k in data:
                v = data[k]
                if not isinstance(v, (list, tuple)) or not all(isinstance(x, (int, float)) for x in v):
                    raise WorkspaceError(f"{k} = {v!r}: must be 3 finite numbers")
                data[k] = tuple(float(x) for x in v)
        return WorkspaceSpec(**data)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def positions(self) -> np.ndarray:
        """Lattice positions inside the shape, ``(N, 3)``, z-major then y then x."""
        lo, hi = np.asarray(self.min, float), np.asarray(self.max, float)
        if self.shape != "box":
            c, r = np.asarray(self.center, float), self.radius
            lo = np.array([c[0] - r, c[1] - r, lo[2] if self.shape == "cylinder" else c[2] - r])
            hi = np.array([c[0] + r, c[1] + r, hi[2] if self.shape == "cylinder" else c[2] + r])
        axes = [_axis(lo[i], hi[i], self.step_xy if i < 2 else self.step_z) for i in range(3)]
        z, y, x = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
        P = np.stack([x.ravel(), y.ravel(), z.ravel()], -1)
        if self.shape == "cylinder":
            P = P[np.hypot(P[:, 0] - self.center[0], P[:, 1] - self.center[1]) <= self.radius + 1e-9]
        elif self.shape == "sphere":
            P = P[np.linalg.norm(P - np.asarray(self.center), axis=1) <= self.radius + 1e-9]
        return P

    def yaws(self) -> np.ndarray:
        """``(yaw_samples,)`` yaws in [offset, offset + π)."""
        return self.yaw_offset + np.pi * np.arange(self.yaw_samples) / self.yaw_samples


def _axis(lo: float, hi: float, step: float) -> np.ndarray:
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    return lo + step * np.arange(n)


def gripper_down(positions: np.ndarray, yaws: np.ndarray) -> np.ndarray:
    """Tool poses ``(N, 4, 4)`` at ``positions (N, 3)`` with yaw ``yaws (N,)`` about world z."""
    c, s = np.cos(yaws), np.sin(yaws)
    Rz = np.zeros((len(yaws), 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
    T = np.tile(np.eye(4), (len(yaws), 1, 1))
    T[:, :3, :3] = Rz @ R_DOWN
    T[:, :3, 3] = positions
    return T


@dataclasses.dataclass(frozen=True)
class PoseGrid:
    """All grid poses of a workspace: position × yaw, as flat arrays (structure of arrays)."""

    positions: np.ndarray
    """(M, 3) tool positions [m]."""
    yaws: np.ndarray
    """(M,) yaws [rad]."""
    poses: np.ndarray
    """(M, 4, 4) gripper-down tool poses ``T_world_tool``."""

    @staticmethod
    def from_spec(spec: WorkspaceSpec) -> "PoseGrid":
        P, Y = spec.positions(), spec.yaws()
        if len(P) == 0:
            raise WorkspaceError(f"workspace {spec.name!r} contains no lattice point (region smaller than a step?)")
        pos = np.repeat(P, len(Y), axis=0)
        yaw = np.tile(Y, len(P))
        return PoseGrid(pos, yaw, gripper_down(pos, yaw))

    def __len__(self) -> int:
        return len(self.yaws)


__all__ = ["R_DOWN", "PoseGrid", "WorkspaceSpec", "gripper_down"]
