"""Online pick planning with stored cell grids (thesis §4.4): `PickPlanner`, its parameters and results."""

from jaxplan.pick.params import PickParams as PickParams
from jaxplan.pick.params import PickResult as PickResult
from jaxplan.pick.planner import PickPlanner as PickPlanner
from jaxplan.pick.planner import dense_recheck as dense_recheck

__all__ = ["PickParams", "PickPlanner", "PickResult", "dense_recheck"]
