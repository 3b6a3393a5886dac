"""Online picks in a work cell: one `PickPlanner` per task, every check against the cell's fixed
environment plus the live scene; a target goes to the task whose pick region contains it (or the task
named in the call), and the result says which task and cell served it."""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from jaxplan.cell import Cell, load_cell
from jaxplan.grid.cells import load_cell_grids
from jaxplan.grid.store import CellGrid
from jaxplan.pick import PickParams, PickPlanner, PickResult
from jaxplan.scene import Scene


class CellPlanner:
    """Pick planning for every task of a `Cell` (see the module docstring)."""

    def __init__(self, cell: Cell, grids: dict[str, CellGrid], params: PickParams = PickParams()):
        missing = sorted(set(cell.tasks) - set(grids))
        if missing:
            from jaxplan.errors import GridFileError

            raise GridFileError(f"cell {cell.name!r}: no grid given for tasks {missing}")
        for name, g in grids.items():
            cell.check_grid(g, name)
        self.cell = cell
        self.planners = {name: PickPlanner(cell.task_robot(name), grids[name], cell.scene, params) for name in cell.tasks}
        self.live: Scene | None = None

    @staticmethod
    def load(cell: Cell | str | os.PathLike, directory: str | os.PathLike = "grids",
             params: PickParams = PickParams()) -> "CellPlanner":
        """The planner of a cell (a `Cell` or a cell file) with its task grids from ``directory``."""
        c = cell if isinstance(cell, Cell) else load_cell(cell)
        return CellPlanner(c, load_cell_grids(c, directory), params)

    def warm_up(self) -> float:
        """Compile every task planner's query path; returns the seconds spent."""
        return sum(p.warm_up() for p in self.planners.values())

    def set_scene(self, live: Scene | None) -> None:
        """The live obstacles (None: none); every check uses them together with the fixed environment."""
        self.live = live
        scene = self.cell.scene if live is None else self.cell.scene.merge(live)
        for p in self.planners.values():
            p.set_scene(scene)

    def task_for(self, T_cell_tool: np.ndarray) -> str | None:
        """The first task whose pick regions contain the target position, or None."""
        p = np.asarray(T_cell_tool, np.float64)[:3, 3]
        for name, task in self.cell.tasks.items():
            if any(r.contains(p)[0] for r in task.workspace.region_list()):
                return name
        return None

    def _nearest_task(self, p: np.ndarray) -> str:
        def dist(task) -> float:
            d = []
            for r in task.workspace.region_list():
                lo, hi = r.bounds()
                d.append(float(np.linalg.norm(np.maximum(np.maximum(lo - p, p - hi), 0.0))))
            return min(d)

        return min(self.cell.tasks, key=lambda n: dist(self.cell.tasks[n]))

    def plan_approach(self, T_cell_tool: np.ndarray, task: str | None = None,
                      current_q: np.ndarray | None = None) -> PickResult:
        """The approach to a gripper-down target in the cell frame, by the task whose region contains it (or
        ``task``); a target outside every region is planned in full from the nearest region's task."""
        note = ""
        name = task if task is not None else self.task_for(T_cell_tool)
        if name is None:
            name = self._nearest_task(np.asarray(T_cell_tool, np.float64)[:3, 3])
            note = f"target outside every pick region of cell {self.cell.name!r}; task {name!r}'s configurations: "
        self.cell.task(name)  # an unknown name is a clear error
        res = self.planners[name].plan_approach(T_cell_tool, current_q)
        return dataclasses.replace(res, reason=note + res.reason, task=name, work_cell=self.cell.name)

    def plan_retract(self, grasp_q: np.ndarray, task: str) -> PickResult:
        """The retract of ``task`` from the grasp configuration, the object attached."""
        self.cell.task(task)
        res = self.planners[task].plan_retract(grasp_q)
        return dataclasses.replace(res, task=task, work_cell=self.cell.name)


__all__ = ["CellPlanner"]
