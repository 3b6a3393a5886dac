"""Record a stored grid for Rerun: robot meshes, poses coloured by status, selectable trajectories.

    jaxplan view grids/ur10_default [--rrd out.rrd] [--spawn] [--trajectories 12]
    jaxplan view --cell robots/ur10/cells/thesis_cell.toml [--task NAME ...] [--grids grids] [--rrd out.rrd]
    python scripts/view_grid.py ...   (the same, from a checkout)
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Annotated

import tyro

from jaxplan.commands.common import check_output, integer, load_grid, plain_warnings, select_tasks


@dataclasses.dataclass
class Args:
    """Record a stored grid for Rerun: robot meshes, poses coloured by status, selectable trajectories."""

    grid: tyro.conf.Positional[Path | None] = None
    """Stored grid directory (not with --cell)."""
    cell: Path | None = None
    """A work-cell file (or a shipped cell, ur10/thesis_cell): record its fixed environment and every task's
    grid (from --grids)."""
    task: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """With --cell: record only this task's grid (repeat for more; default: every task of the cell)."""
    grids: Path | None = None
    """With --cell: where the task grids are (default: grids/ of the checkout or the current directory)."""
    robot: str | None = None
    """The robot of a grid (default: the name stored in it)."""
    rrd: Path | None = None
    """Recording to write (default: <grid>.rrd, or <cell name>.rrd beside the cell's grids)."""
    trajectories: Annotated[int, integer("--trajectories", 0)] = 12
    """How many ok cells get their approach/retract drawn."""
    spawn: bool = False
    """Open the Rerun viewer on the written recording."""


@plain_warnings()
def main(args: Args) -> int:
    import jaxplan
    from jaxplan.viz import record_grid

    if args.cell is not None:
        from jaxplan.grid.cells import load_cell_grids
        from jaxplan.viz import record_cell
        from jaxplan.workdir import workdir

        if args.grid is not None or args.robot is not None:
            raise jaxplan.InvalidInput("--cell records the cell's task grids: drop the grid path and --robot")
        grids_dir = args.grids or workdir() / "grids"
        cell = select_tasks(jaxplan.load_cell(args.cell), args.task, grids_dir)  # only the tasks of --task, if given
        out = args.rrd or grids_dir / f"{cell.name}.rrd"
        check_output(out, "--rrd")  # before the grids are loaded
        grids = load_cell_grids(cell, grids_dir)
        record_cell(cell, grids, out, n_trajectories=args.trajectories)
        print(f"{cell.name}: " + ", ".join(f"{n} {g.counts()['ok']}/{len(g)} ok" for n, g in grids.items()) + f" -> {out}")
    else:
        if args.task or args.grids is not None:
            raise jaxplan.InvalidInput(f"{'--task' if args.task else '--grids'} needs --cell")
        if args.grid is None:
            raise jaxplan.InvalidInput("give a stored grid directory, or --cell FILE")
        out = args.rrd or args.grid.with_suffix(".rrd")
        check_output(out, "--rrd")  # before the grid is loaded
        robot, grid = load_grid(args.grid, args.robot)  # the robot named in the grid unless --robot names one
        record_grid(robot, grid, out, n_trajectories=args.trajectories)
        print(f"{grid.name}: {grid.counts()} -> {out}")
    if args.spawn:
        import subprocess

        subprocess.Popen([sys.executable, "-m", "rerun", str(out)])
    return 0


__all__ = ["Args", "main"]
