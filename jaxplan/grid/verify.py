"""Verification of stored grid motions (thesis §4.2.5) and their re-validation against a new scene.

Verification re-checks every stored state densely with every guard of the state checker (limits,
restrictions, coupled limits, tilt, self-collision, scene with margin, the virtual storage boxes and the
pick object for the approach, the attached object for the retract) and checks the endpoints.
Re-validation against a changed scene checks only what depends on the scene, behind the swept-AABB
broad phase stored with every motion (exact for the dense check, `jaxplan.planning.checker.swept_aabbs`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxplan.grid.params import GridParams
from jaxplan.grid.store import OK, CellGrid
from jaxplan.planning.checker import aabb_may_hit, paths_valid, resolve_margin, union_aabbs
from jaxplan.robot import Robot
from jaxplan.scene import Scene

END_TOL = 1e-4
"""How close [rad] a stored motion must start and end at its configurations."""


def verify(robot: Robot, grid: CellGrid, scene: Scene, params: GridParams | None = None) -> np.ndarray:
    """§4.2.5 for every ok cell at once: the approach clears the scene, the storage surface and the
    pick object; the retract, with the object attached to the tool, clears the scene and the storage
    surface; every state within the tilt tolerance and every limit; the motions start and end where they
    should. Returns ``(M,)`` True where the cell passes (cells that are not ok pass trivially)."""
    p = params or grid.grid_params
    boxes = p.geometry.virtual_boxes(grid.poses[:, :3, 3])
    ok_cells = np.nonzero(grid.status == OK)[0]
    out = np.ones(len(grid), bool)
    if len(ok_cells) == 0:
        return out
    both = np.concatenate([boxes["storage"], boxes["object"]], 1)[ok_cells]
    a_ok = paths_valid(robot, scene, grid.approach[ok_cells], grid.approach_len[ok_cells], p.check, both)
    r_ok = paths_valid(
        robot, scene, grid.retract[ok_cells], grid.retract_len[ok_cells], p.check, boxes["storage"][ok_cells],
        p.geometry.object_spheres(), boxes["storage_attached"][ok_cells],
    )
    last = lambda paths, lengths: paths[ok_cells, np.maximum(lengths[ok_cells] - 1, 0)]  # noqa: E731
    ends = np.abs(grid.approach[ok_cells, 0] - np.asarray(robot.q_initial)).max(-1) < END_TOL
    ends &= np.abs(last(grid.approach, grid.approach_len) - grid.q[ok_cells]).max(-1) < END_TOL  # guard: approach ends at the cell
    ends &= np.abs(grid.retract[ok_cells, 0] - grid.q[ok_cells]).max(-1) < END_TOL
    ends &= np.abs(last(grid.retract, grid.retract_len) - np.asarray(robot.q_final)).max(-1) < END_TOL
    out[ok_cells] = a_ok & r_ok & ends  # guard: verification
    return out


def revalidate(robot: Robot, grid: CellGrid, scene: Scene, params: GridParams | None = None) -> np.ndarray:
    """Re-check every stored trajectory of the ok cells against a new ``scene`` (densely, approach
    without and retract with the attached object). Only scene collisions are checked: limits, tilt,
    self-collision and the task boxes do not depend on the scene and were verified when stored.
    Returns ``(M,)`` True where the cell is still usable."""
    p = params or grid.grid_params
    check = dataclasses.replace(p.check, scene_only=True)
    ok_cells = np.nonzero(grid.status == OK)[0]
    out = np.zeros(len(grid), bool)
    out[ok_cells] = True
    pad = resolve_margin(robot, check) + 1e-3
    for k, (paths, lengths, att) in enumerate(
        ((grid.approach, grid.approach_len, None), (grid.retract, grid.retract_len, p.geometry.object_spheres()))
    ):
        near = ok_cells[aabb_may_hit(union_aabbs(grid.aabb[ok_cells, k]), scene, pad)]  # broad phase
        if len(near):
            out[near] &= paths_valid(robot, scene, paths[near], lengths[near], check, None, att)  # guard: re-validation
    return out


__all__ = ["END_TOL", "revalidate", "verify"]
