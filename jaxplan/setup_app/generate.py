"""The last step: write the cell file, compute the task's grid (resumable), record it (no GUI).

Everything goes into the output directory: ``<out>/<file>`` (the cell), ``<out>/grids/<cell>/<task>`` (the
grid, with its ``.work`` checkpoints beside it while it is computed) and ``<out>/<cell>.rrd`` (the Rerun
recording). A task whose stored grid still matches the cell is not computed again; an interrupted
computation continues from its checkpoints when it is started again.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Callable

from jaxplan.cell import load_cell
from jaxplan.cell_file import write_cell
from jaxplan.description import load_robot, require_collision_spheres
from jaxplan.errors import GridFileError, InvalidInput
from jaxplan.grid.cells import compute_cell_grids, load_task_grid, task_grid_path
from jaxplan.grid.params import GridParams
from jaxplan.planning.params import PlannerConfig
from jaxplan.setup_app.state import CellDraft, OutputDir

Progress = Callable[[str, int, int, dict], None]


@dataclasses.dataclass(frozen=True)
class Generated:
    cell_file: Path
    grids: dict[str, Path]
    """Task name → grid directory."""
    recording: Path | None
    counts: dict[str, dict[str, int]]
    """Task name → cells per status."""
    reused: list[str]
    """Tasks whose stored grid still matched (not recomputed)."""
    seconds: float


def grid_params(time_limit: float = 2.0, attempts: int = 5, seed: int = 0) -> GridParams:
    """The grid's parameters (thesis defaults; the OMPL budget adjustable)."""
    return GridParams(planner=PlannerConfig(time_limit=time_limit, attempts=attempts), seed=seed)


def generate(draft: CellDraft, out: OutputDir, file_name: str, *, all_tasks: bool = False,
             params: GridParams = GridParams(), workers: int = 1, record: bool = True,
             progress: Progress | None = None) -> Generated:
    """Write ``draft`` to ``<out>/<file_name>``, load it back, compute the grid of the edited task (or of every
    task) and write the recording; returns where everything went."""
    t0 = time.perf_counter()
    if not file_name.endswith(".toml"):
        raise InvalidInput(f"cell file name {file_name!r}: must end in .toml")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"workers = {workers!r}: must be an integer >= 1")
    require_collision_spheres(load_robot(draft.robot), "a grid computed for it")  # before any file is written
    out.ensure()
    path = write_cell(draft.to_dict(), out.path(file_name))
    cell = load_cell(path)
    grids_dir = out.path("grids")
    tasks = list(cell.tasks) if all_tasks else [draft.task.name]
    grids, reused, todo = {}, [], []
    for name in tasks:
        p = task_grid_path(grids_dir, cell, name)
        out.path(p.relative_to(out.root))  # refuses a cell or task name that would leave the directory
        if (p / "manifest.json").is_file():
            try:
                load_task_grid(cell, name, p)
                grids[name] = p
                reused.append(name)
                continue
            except GridFileError:
                pass  # stale: computed again below
        todo.append(name)
    if todo:
        grids.update(compute_cell_grids(cell, grids_dir, todo, params, workers=workers, progress=progress))
    loaded = {name: load_task_grid(cell, name, p) for name, p in grids.items()}
    counts = {name: g.counts() for name, g in loaded.items()}
    recording = None
    if record:
        from jaxplan.viz import record_cell

        if progress is not None:
            progress("recording", 0, 1, {})
        recording = record_cell(cell, loaded, out.path(f"{cell.name}.rrd"))
    return Generated(path, grids, recording, counts, reused, time.perf_counter() - t0)


__all__ = ["Generated", "generate", "grid_params"]
