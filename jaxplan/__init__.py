"""jaxplan: batched, GPU-free motion planning for 6-DoF industrial arms on JAX.

Offline, a grid of gripper-down pick poses with verified approach/retract motions; online, a short
motion from the nearest stored cell (Bonn 2017 thesis method, made strict: the tool-vertical
constraint is verified on every stored state).

The whole job from top-level names::

    robot = jaxplan.load_robot("ur10")
    grid = jaxplan.compute_grid(robot, jaxplan.default_workspace("ur10"))
    grid.save("grids/ur10_default")
    planner = jaxplan.PickPlanner(robot, jaxplan.CellGrid.load("grids/ur10_default", robot))
    planner.plan_approach(T_world_tool).trajectory.to_json("approach.json")

Importing the package loads neither OMPL, Ray nor Rerun; they are imported where they are used.
"""

from jaxplan import collision as collision
from jaxplan import ik as ik
from jaxplan import kinematics as kinematics
from jaxplan.cache import enable_compilation_cache as enable_compilation_cache
from jaxplan.cell import Cell as Cell
from jaxplan.cell import available_cells as available_cells
from jaxplan.cell import load_cell as load_cell
from jaxplan.cell_planner import CellPlanner as CellPlanner
from jaxplan.description import available_robots as available_robots
from jaxplan.description import default_workspace as default_workspace
from jaxplan.description import load_robot as load_robot
from jaxplan.errors import CellError as CellError
from jaxplan.errors import GridFileError as GridFileError
from jaxplan.errors import InvalidInput as InvalidInput
from jaxplan.errors import JaxplanError as JaxplanError
from jaxplan.errors import RobotDescriptionError as RobotDescriptionError
from jaxplan.errors import SceneError as SceneError
from jaxplan.errors import WorkspaceError as WorkspaceError
from jaxplan.grid import CellGrid as CellGrid
from jaxplan.grid import GridParams as GridParams
from jaxplan.grid import compute_grid as compute_grid
from jaxplan.ik import solve_ik as solve_ik
from jaxplan.ik import solve_ik_numeric as solve_ik_numeric
from jaxplan.kinematics import link_poses as link_poses
from jaxplan.kinematics import tool_pose as tool_pose
from jaxplan.kinematics import tool_tilt as tool_tilt
from jaxplan.pick import PickParams as PickParams
from jaxplan.pick import PickPlanner as PickPlanner
from jaxplan.planning.params import CheckParams as CheckParams
from jaxplan.planning.params import PlannerConfig as PlannerConfig
from jaxplan.robot import Robot as Robot
from jaxplan.scene import Scene as Scene
from jaxplan.task import TaskGeometry as TaskGeometry
from jaxplan.trajectory import JointTrajectory as JointTrajectory
from jaxplan.workspace import WorkspaceSpec as WorkspaceSpec

__all__ = [
    "Cell",
    "CellError",
    "CellGrid",
    "CellPlanner",
    "CheckParams",
    "GridFileError",
    "GridParams",
    "InvalidInput",
    "JaxplanError",
    "JointTrajectory",
    "PickParams",
    "PickPlanner",
    "PlannerConfig",
    "Robot",
    "RobotDescriptionError",
    "Scene",
    "SceneError",
    "TaskGeometry",
    "WorkspaceError",
    "WorkspaceSpec",
    "available_cells",
    "available_robots",
    "collision",
    "compute_grid",
    "default_workspace",
    "enable_compilation_cache",
    "ik",
    "kinematics",
    "link_poses",
    "load_cell",
    "load_robot",
    "solve_ik",
    "solve_ik_numeric",
    "tool_pose",
    "tool_tilt",
]
