"""Parameters shared by every planner: the state check's tolerances and the OMPL planner settings.

Plain frozen dataclasses (no OMPL import), composed by `jaxplan.grid.GridParams` and
`jaxplan.pick.PickParams`; a change of a number recompiles nothing.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal, get_args

from jaxplan.errors import InvalidInput

PlannerName = Literal["RRTConnect", "RRT", "RRTstar", "KPIECE1", "PRM", "BKPIECE1", "LBKPIECE1", "BITstar"]
"""OMPL geometric planners the adapter offers (OMPL 2.0.1 Python has no BiTRRT, LazyPRM, EST, SBL, STRIDE)."""
PLANNERS: tuple[str, ...] = get_args(PlannerName)
SimplifierName = Literal["shortcut", "ompl"]
SIMPLIFIERS: tuple[str, ...] = get_args(SimplifierName)

_SEED_MAX = 2**32 - 1


def _number(owner: str, name: str, value: Any, *, positive: bool = True) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (value <= 0 if positive else value < 0):
        raise InvalidInput(f"{owner}.{name} = {value!r}: must be a finite number {'> 0' if positive else '>= 0'}")


def _integer(owner: str, name: str, value: Any, low: int = 1) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise InvalidInput(f"{owner}.{name} = {value!r}: must be an integer >= {low}")


@dataclasses.dataclass(frozen=True)
class CheckParams:
    """Tolerances of the dense state check (`jaxplan.planning.checker`)."""

    margin: float | None = None
    """Clearance added to every robot sphere against the scene [m]; None = the robot's own margin, which
    exceeds its spheres' coverage bound (`Robot.margin`)."""
    tilt_tol_deg: float = 1.0
    """Maximum angle between tool z and world −z [deg]."""
    resolution_deg: float = 1.0
    """Maximum joint step between densely checked path samples [deg]."""
    restricted: bool = True
    """Apply the task's joint restrictions (thesis §4.2.3.2) on top of the joint limits."""
    scene_only: bool = False
    """Check only what depends on the scene (robot and attached spheres vs obstacles): for re-validating
    stored motions against a new scene, whose limits, tilt, self-collision and task boxes were verified
    when they were stored and cannot change."""

    def __post_init__(self) -> None:
        if self.margin is not None:
            _number("CheckParams", "margin", self.margin, positive=False)
        _number("CheckParams", "tilt_tol_deg", self.tilt_tol_deg)
        _number("CheckParams", "resolution_deg", self.resolution_deg)


@dataclasses.dataclass(frozen=True)
class PlannerConfig:
    """How OMPL is run (`jaxplan.planning.ompl.plan`); thesis procedure by default (§4.2.3.2), except that a
    trapped job is not retried (``trapped_ratio``)."""

    planner: PlannerName = "RRTConnect"
    time_limit: float = 2.0
    """Seconds per attempt (thesis default)."""
    iterations: int | None = None
    """Also stop an attempt after this many planner iterations: a budget of work, so that results depend
    on the seed alone and not on the machine's load while ``time_limit`` is not reached (None: time only)."""
    attempts: int = 5
    """Up to this many attempts until one succeeds (thesis)."""
    trapped_ratio: float = 0.2
    """Stop before the next attempt when a failed one left at most this many graph vertices per motion check
    (nearly every extension invalid: a new attempt draws the same odds); 0 = never (the thesis runs every
    attempt). Measured (default grids of the three robots, the middle and dense UR10 grids, every attempt
    logged): failed jobs' first attempts ended at 0.09–0.19 vertices per check, the one job that succeeded later
    (at attempt 4) at 0.21, open spaces (toy problems) at ~0.3."""
    repeats: int = 2
    """Runs in total after the first success (the successful one included); shortest kept (thesis)."""
    simplify: bool = True
    """Simplify the planned path (with ``simplifier``); re-validated, else the raw path is kept."""
    simplifier: SimplifierName = "shortcut"
    """``"shortcut"``: `jaxplan.planning.simplify.shortcut_path` (candidate shortcuts checked many per validity call);
    ``"ompl"``: ``og.PathSimplifier.simplifyMax`` (one call per edge). Both run until they stop improving (ours at
    most 10 rounds), with no time limit, so the result depends on the seed alone, not on the machine's load."""
    resolution: float = 0.0174533
    """Maximum coordinate step (rad) between densely checked states (1 degree); callers planning on a
    chart derive it from their `CheckParams`."""
    range: float = 0.0
    """Planner range (``setRange``); 0 = OMPL default; ignored by planners without a range."""
    seed: int | None = None
    """``ompl.util.RNG.setSeed`` at the start of ``plan`` when given (1 .. 2**32-1)."""
    try_direct: bool = True
    """Return the straight segment start -> goal without OMPL when it is valid."""
    verbose: bool = False
    """Keep OMPL's log level; otherwise it is raised to WARN for the duration of ``plan``."""

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise InvalidInput(f"PlannerConfig.planner = {self.planner!r}: unknown planner; choose one of {list(PLANNERS)}")
        if self.simplifier not in SIMPLIFIERS:
            raise InvalidInput(f"PlannerConfig.simplifier = {self.simplifier!r}: choose one of {list(SIMPLIFIERS)}")
        for name in ("time_limit", "resolution"):
            _number("PlannerConfig", name, getattr(self, name))
        _number("PlannerConfig", "range", self.range, positive=False)
        _number("PlannerConfig", "trapped_ratio", self.trapped_ratio, positive=False)
        for name in ("attempts", "repeats"):
            _integer("PlannerConfig", name, getattr(self, name))
        if self.iterations is not None:
            _integer("PlannerConfig", "iterations", self.iterations)
        if self.seed is not None:
            _integer("PlannerConfig", "seed", self.seed)
            if self.seed > _SEED_MAX:
                raise InvalidInput(f"PlannerConfig.seed = {self.seed!r}: must be in [1, 2**32-1]")


__all__ = ["PLANNERS", "CheckParams", "PlannerConfig", "PlannerName"]
