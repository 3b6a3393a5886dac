"""Planning: the state checker, the tool-vertical charts, OMPL on the chart.

Modules: `params` (check tolerances, planner settings), `checker` (the one dense batched checker),
`chart` (tool-vertical coordinates, IK onto the chart, chart paths), `ompl` (OMPL 2.x with one batched
validity call per edge), `motion` (one motion on the chart). Importing this package does not load OMPL;
`jaxplan.planning.ompl` does.
"""

from jaxplan.planning.params import PLANNERS as PLANNERS
from jaxplan.planning.params import CheckParams as CheckParams
from jaxplan.planning.params import PlannerConfig as PlannerConfig
from jaxplan.planning.params import PlannerName as PlannerName

__all__ = ["PLANNERS", "CheckParams", "PlannerConfig", "PlannerName"]
