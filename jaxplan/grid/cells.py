"""Grids of a work cell: one per task, computed in the cell frame against the fixed environment, stored
under ``<directory>/<cell name>/<task name>``, refused on loading when the cell has changed since."""

from __future__ import annotations

import dataclasses
import os
import shlex
from pathlib import Path

from jaxplan.cell import Cell, check_reachability
from jaxplan.errors import GridFileError
from jaxplan.grid.compute import Progress, compute_grid
from jaxplan.grid.executors import Executor
from jaxplan.grid.params import GridParams
from jaxplan.grid.store import CellGrid, require_robot


def task_grid_path(directory: str | os.PathLike, cell: Cell, task: str) -> Path:
    """Where a task's grid lives: ``<directory>/<cell name>/<task name>``."""
    return Path(directory) / cell.name / task


def grid_command(cell: Cell, directory: str | os.PathLike, task: str | None = None) -> str:
    """The ``jaxplan grid --cell …`` command that computes the cell's task grids (or ``task``'s) into ``directory``
    (for the hints of a missing grid): with ``--out`` unless ``directory`` is the one it writes to without it."""
    from jaxplan.workdir import workdir

    cmd = f"jaxplan grid --cell {shlex.quote(str(cell.path))}" + (f" --task {shlex.quote(task)}" if task else "")
    if Path(directory).resolve() != (workdir() / "grids").resolve():
        cmd += f" --out {shlex.quote(str(directory))}"
    return cmd


def compute_task_grid(cell: Cell, task: str, params: GridParams = GridParams(), *, workers: int = 1,
                      checkpoint_dir: str | os.PathLike | None = None, progress: Progress | None = None,
                      executor: Executor | None = None, tiles: int = 1) -> CellGrid:
    """The grid of one task of ``cell`` (the task's object geometry replaces ``params.geometry``; ``tiles``: see
    `jaxplan.grid.compute.compute_grid`)."""
    t = cell.task(task)

    def hook(phase: str, done: int, total: int, info: dict) -> None:
        if phase == "ik":
            check_reachability(cell, task, [1] * info["reachable"], total)
        if progress is not None:
            progress(phase, done, total, {"task": task, **info})

    g = compute_grid(cell.task_robot(task), t.workspace, dataclasses.replace(params, geometry=t.geometry), cell.scene,
                     workers=workers, checkpoint_dir=checkpoint_dir, progress=hook, executor=executor, tiles=tiles)
    g.params["cell"] = cell.fingerprint(task)
    return g


def compute_cell_grids(cell: Cell, directory: str | os.PathLike, tasks: list[str] | None = None,
                       params: GridParams = GridParams(), *, workers: int = 1, progress: Progress | None = None,
                       executor: Executor | None = None, tiles: int = 1) -> dict[str, Path]:
    """Compute and save the grid of every task (or of ``tasks``); each resumable from ``<grid>.work``.
    Returns task name → saved grid directory."""
    out = {}
    for name in tasks or list(cell.tasks):
        path = task_grid_path(directory, cell, name)
        g = compute_task_grid(cell, name, params, workers=workers, checkpoint_dir=path.with_name(path.name + ".work"),
                              progress=progress, executor=executor, tiles=tiles)
        out[name] = g.save(path)
    return out


def load_task_grid(cell: Cell, task: str, path: str | os.PathLike) -> CellGrid:
    """A stored task grid, refused (naming what changed) if the cell, its robot or the task differ now."""
    g = CellGrid.load(path)
    cell.check_grid(g, task)  # names what changed; includes the robot model (with mount and task configurations)
    require_robot(cell.task_robot(task), g.robot_name, g.robot_hash, f"grid {str(path)!r}")
    return g


def load_cell_grids(cell: Cell, directory: str | os.PathLike) -> dict[str, CellGrid]:
    """Every task's grid of ``cell`` from ``directory`` (`task_grid_path`)."""
    out = {}
    for name in cell.tasks:
        path = task_grid_path(directory, cell, name)
        if not (path / "manifest.json").is_file():
            raise GridFileError(f"no grid for task {name!r} of cell {cell.name!r} at {str(path)!r}: compute it with "
                                f"`{grid_command(cell, directory)}`")
        out[name] = load_task_grid(cell, name, path)
    return out


__all__ = ["compute_cell_grids", "compute_task_grid", "grid_command", "load_cell_grids", "load_task_grid",
           "task_grid_path"]
