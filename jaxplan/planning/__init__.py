"""Sampling-based planning (OMPL adapter with batched validity checks)."""

from jaxplan.planning.ompl_adapter import PLANNERS as PLANNERS
from jaxplan.planning.ompl_adapter import BatchValidity as BatchValidity
from jaxplan.planning.ompl_adapter import PlannerConfig as PlannerConfig
from jaxplan.planning.ompl_adapter import PlannerName as PlannerName
from jaxplan.planning.ompl_adapter import PlanResult as PlanResult
from jaxplan.planning.ompl_adapter import densify as densify
from jaxplan.planning.ompl_adapter import path_length as path_length
from jaxplan.planning.ompl_adapter import path_valid as path_valid
from jaxplan.planning.ompl_adapter import plan as plan

__all__ = [
    "PLANNERS",
    "BatchValidity",
    "PlanResult",
    "PlannerConfig",
    "PlannerName",
    "densify",
    "path_length",
    "path_valid",
    "plan",
]
