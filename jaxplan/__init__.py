"""jaxplan: batched, GPU-free motion planning for 6-DoF industrial arms on JAX.

Offline, a grid of gripper-down pick poses with verified approach/retract motions; online, a short
motion from the nearest stored cell (Bonn 2017 thesis method, made strict: the tool-vertical
constraint is verified on every stored state).
"""

from jaxplan import collision as collision
from jaxplan import ik as ik
from jaxplan import kinematics as kinematics
from jaxplan.collision import Scene as Scene
from jaxplan.grid import CellGrid as CellGrid
from jaxplan.grid import GridParams as GridParams
from jaxplan.grid import compute_grid as compute_grid
from jaxplan.ik import solve_ik as solve_ik
from jaxplan.ik import solve_ik_numeric as solve_ik_numeric
from jaxplan.kinematics import link_poses as link_poses
from jaxplan.kinematics import tool_pose as tool_pose
from jaxplan.kinematics import tool_tilt as tool_tilt
from jaxplan.robot import Robot as Robot
from jaxplan.robot import available_robots as available_robots
from jaxplan.pick import PickParams as PickParams
from jaxplan.pick import PickPlanner as PickPlanner
from jaxplan.robot import load_robot as load_robot
from jaxplan.trajectory import JointTrajectory as JointTrajectory
from jaxplan.workspace import WorkspaceSpec as WorkspaceSpec

__all__ = [
    "CellGrid",
    "GridParams",
    "JointTrajectory",
    "PickParams",
    "PickPlanner",
    "Robot",
    "Scene",
    "WorkspaceSpec",
    "compute_grid",
    "available_robots",
    "collision",
    "ik",
    "kinematics",
    "link_poses",
    "load_robot",
    "solve_ik",
    "solve_ik_numeric",
    "tool_pose",
    "tool_tilt",
]
