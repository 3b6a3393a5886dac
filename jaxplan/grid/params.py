"""How the motions of a cell grid are computed (thesis defaults where the thesis gives one)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from jaxplan.errors import InvalidInput
from jaxplan.planning.params import CheckParams, PlannerConfig
from jaxplan.task import TaskGeometry


@dataclasses.dataclass(frozen=True)
class GridParams:
    """Parameters of `jaxplan.grid.compute_grid`; stored with every grid (nested, as JSON)."""

    check: CheckParams = CheckParams()
    """Tolerances every stored state is checked with (margin, tilt, dense resolution)."""
    planner: PlannerConfig = PlannerConfig()
    """OMPL for the cells the batch candidates could not serve (thesis: RRTConnect, 2 s × up to 5
    attempts, best of 2, simplified)."""
    geometry: TaskGeometry = TaskGeometry()
    """Pick object, approach gap and virtual storage boxes."""
    lift: float = 0.25
    """Height of the lift waypoint above a cell for the second batch candidate [m]."""
    seed: int = 0
    """Seed of the OMPL fill-in (per job: seed + 2 · cell + is_retract)."""
    neighbours: int = 3
    """Before OMPL plans a cell, its nearest this many served cells (within ``neighbour_reach``) are tried:
    their motion plus a short chart segment (`jaxplan.grid.neighbours`); 0 turns the reuse off."""
    neighbour_reach: float = 1.0
    """Farthest neighbour whose motion is reused [rad, joint space]."""
    fill_waves: tuple[float, ...] = (0.6, 0.3)
    """Spacing [rad, joint space] of the cells OMPL plans in each wave before the last (which plans all
    that are left); neighbours are reused between waves. Empty: one wave."""

    shortcut_rounds: int = 24
    """Rounds of random chart shortcuts over the stored motions with corners, each round one batched check
    (`jaxplan.grid.shortcut`); 0 stores the motions as planned."""

    def __post_init__(self) -> None:
        for name, cls in (("check", CheckParams), ("planner", PlannerConfig), ("geometry", TaskGeometry)):
            if not isinstance(getattr(self, name), cls):
                raise InvalidInput(f"GridParams.{name} must be a {cls.__name__}, got {getattr(self, name)!r}")
        if not (isinstance(self.lift, (int, float)) and math.isfinite(self.lift) and self.lift >= 0):
            raise InvalidInput(f"GridParams.lift = {self.lift!r}: must be >= 0")
        for name in ("seed", "neighbours", "shortcut_rounds"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise InvalidInput(f"GridParams.{name} = {v!r}: must be an integer >= 0")
        if not (isinstance(self.neighbour_reach, (int, float)) and math.isfinite(self.neighbour_reach)
                and self.neighbour_reach > 0):
            raise InvalidInput(f"GridParams.neighbour_reach = {self.neighbour_reach!r}: must be > 0")
        waves = self.fill_waves
        if not isinstance(waves, (tuple, list)) or not all(
                isinstance(w, (int, float)) and not isinstance(w, bool) and math.isfinite(w) and w > 0 for w in waves):
            raise InvalidInput(f"GridParams.fill_waves = {waves!r}: must be a sequence of spacings > 0")
        object.__setattr__(self, "fill_waves", tuple(float(w) for w in waves))

    def to_dict(self) -> dict:
        """The parameters, and the attached object's spheres they imply (so that a grid computed with another
        object model is not taken for this one)."""
        d = dataclasses.asdict(self)
        d["fill_waves"] = list(self.fill_waves)
        d["object_spheres"] = np.round(self.geometry.object_spheres().astype(np.float64), 6).tolist()
        return d

    @staticmethod
    def from_dict(d: dict) -> "GridParams":
        """Inverse of `to_dict` (the parameters stored in a grid's manifest)."""
        d = dict(d)
        d.pop("object_spheres", None)
        return GridParams(check=CheckParams(**d.pop("check")), planner=PlannerConfig(**d.pop("planner")),
                          geometry=TaskGeometry(**d.pop("geometry")), **d)


__all__ = ["GridParams"]
