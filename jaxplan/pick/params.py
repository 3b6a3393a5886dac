"""Parameters and results of online pick planning."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from jaxplan.errors import InvalidInput
from jaxplan.planning.params import CheckParams, PlannerConfig
from jaxplan.trajectory import JointTrajectory

CAPACITY = {"plane": 8, "box": 64, "sphere": 4096, "capsule": 16, "cylinder": 16}
"""How many primitives of each kind a live scene may hold (beyond a work cell's fixed environment): scenes
are padded to it, so a new scene never recompiles anything. A point cloud is voxelised into at most this
many spheres (coarser voxels when needed)."""

QUERY_CAPACITY = {"plane": 8, "box": 16, "sphere": 64, "capsule": 8, "cylinder": 8}
"""Each query checks only the obstacles whose boxes meet its motions' swept boxes, padded to `QUERY_CAPACITY_SMALL`
when they fit, else to this (or, when more of them are near, to the full capacity): the narrow check stays cheap
in a large scene."""

QUERY_CAPACITY_SMALL = {"plane": 4, "box": 4, "sphere": 4, "capsule": 1, "cylinder": 1}
"""The first, small tier of the near check (plus a work cell's fixed environment): a dense check against it
costs about a fifth of one against `QUERY_CAPACITY` (measured, UR10, 1,024 states)."""


@dataclasses.dataclass(frozen=True)
class PickParams:
    """Online planning parameters."""

    check: CheckParams = CheckParams()
    """Tolerances every returned state is checked with (margin, tilt, dense resolution)."""
    radius: float = 0.10
    """Cells within this distance of the target are candidates [m] (thesis §4.4.1: 10 cm)."""
    candidates: int = 8
    """Candidate cells per target, the quickest first (predicted duration of stored + short motion)."""
    shortcut: bool = True
    """Try the straight chart motion from the start to the target first: where it is clear it is the fastest."""
    warp: bool = True
    """Also offer each candidate cell's stored motion warped onto the target (`jaxplan.pick.warp`): the short
    motion spread over the stored one, so the arm does not stop at the cell. False: stored + short motion only."""
    short: PlannerConfig = PlannerConfig(time_limit=0.2, attempts=1, repeats=1)
    """OMPL for the short motion when the straight one is blocked."""
    repair: PlannerConfig = PlannerConfig(time_limit=0.3, attempts=1, repeats=1)
    """OMPL for repairing a stored motion blocked near its end: from its last clear state to the target."""
    repair_prefix: float = 0.3
    """A stored motion is repaired only if at least this share of it is clear before the first collision."""
    full: PlannerConfig = PlannerConfig(time_limit=2.0, attempts=3, repeats=1)
    """OMPL for the full fallback plan (to every valid IK branch of the target)."""
    exact: PlannerConfig | None = PlannerConfig(time_limit=5.0, attempts=1, repeats=1)
    """The last fallback, where the sphere model finds no clear goal or no full plan: OMPL with coal on the real
    meshes (same margin, dense re-check; `jaxplan.pick.exact`). None: no such fallback."""
    blend: float = 0.03
    """Corners of a returned motion (the join of stored and online segments, a via point, a planner's corners)
    are rounded within this joint-space deviation [rad] so that the arm passes them without stopping; the
    rounded parts are re-checked (collision, tilt, limits) and the motion keeps its corners where they fail.
    0 stops at every corner."""
    capacity: tuple[tuple[str, int], ...] = tuple(CAPACITY.items())
    """Live-scene capacity per primitive kind (`CAPACITY`)."""
    seed: int = 1

    def __post_init__(self) -> None:
        for name in ("shortcut", "warp"):
            if not isinstance(getattr(self, name), bool):
                raise InvalidInput(f"PickParams.{name} = {getattr(self, name)!r}: must be True or False")
        if not (isinstance(self.blend, (int, float)) and math.isfinite(self.blend) and self.blend >= 0):
            raise InvalidInput(f"PickParams.blend = {self.blend!r}: must be >= 0 [rad]")
        for name in ("radius", "repair_prefix"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidInput(f"PickParams.{name} = {v!r}: must be > 0")
        if isinstance(self.candidates, bool) or not isinstance(self.candidates, int) or self.candidates < 1:
            raise InvalidInput(f"PickParams.candidates = {self.candidates!r}: must be an integer >= 1")


@dataclasses.dataclass(frozen=True)
class PickResult:
    """A planned motion with per-segment provenance."""

    success: bool
    path: np.ndarray | None
    """(T, dof) joint waypoints of the whole motion."""
    segments: list[tuple[int, str]]
    """(first waypoint index, ``stored`` / ``online`` / ``warped``) per segment; ``warped``: a stored motion moved
    onto the target online (`jaxplan.pick.warp`)."""
    trajectory: JointTrajectory | None
    """Time-parameterized motion (velocity/acceleration limits)."""
    mode: str
    """``direct`` (the straight chart motion), ``grid`` (stored + short online, or a warped stored motion), ``repair`` (a stored motion's
    clear part + an online repair), ``full_plan`` (online only), ``exact_plan`` (online only, checked on the real
    meshes where the sphere model found none), ``named`` or ``failed``."""
    reason: str
    """Why this mode: e.g. ``cell 1234 (3.2 cm away)`` or ``no ok cell within 10 cm``."""
    cell: int
    """The grid cell used, -1 if none."""
    timings: dict[str, float]
    task: str = ""
    """The work cell's task that served the pick (`jaxplan.cell_planner.CellPlanner`), ``""`` otherwise."""
    work_cell: str = ""
    """The work cell's name, ``""`` outside a work cell."""
    predicted_s: float = math.nan
    """The duration predicted when the candidate cell was chosen [s] (the trajectory's is the parameterized one)."""


__all__ = ["CAPACITY", "QUERY_CAPACITY", "QUERY_CAPACITY_SMALL", "PickParams", "PickResult"]
