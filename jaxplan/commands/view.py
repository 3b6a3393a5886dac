"""Record a stored grid for Rerun: robot meshes, poses coloured by status, selectable trajectories.

    jaxplan view grids/ur10_default [--rrd out.rrd] [--spawn] [--trajectories 12]
    jaxplan view --cell robots/ur10/cells/thesis_cell.toml [--grids grids] [--rrd out.rrd]
    python scripts/view_grid.py ...   (the same, from a checkout)
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import tyro


@dataclasses.dataclass
class Args:
    """Record a stored grid for Rerun: robot meshes, poses coloured by status, selectable trajectories."""

    grid: tyro.conf.Positional[Path | None] = None
    """Stored grid directory (not with --cell)."""
    cell: Path | None = None
    """A work-cell file: record its fixed environment and every task's grid (from --grids)."""
    grids: Path | None = None
    """With --cell: where the task grids are (default: grids/ of the checkout or the current directory)."""
    robot: str | None = None
    """The robot of a grid (default: the name stored in it)."""
    rrd: Path | None = None
    """Recording to write (default: <grid>.rrd, or <cell name>.rrd beside the cell's grids)."""
    trajectories: int = 12
    """How many ok cells get their approach/retract drawn."""
    spawn: bool = False
    """Open the Rerun viewer on the written recording."""


def main(args: Args) -> int:
    import json

    import jaxplan
    from jaxplan.grid import CellGrid
    from jaxplan.viz import record_grid

    if args.cell is not None:
        from jaxplan.grid.cells import load_cell_grids
        from jaxplan.viz import record_cell
        from jaxplan.workdir import workdir

        if args.grid is not None or args.robot is not None:
            raise jaxplan.InvalidInput("--cell records the cell's task grids: drop the grid path and --robot")
        cell = jaxplan.load_cell(args.cell)
        grids_dir = args.grids or workdir() / "grids"
        grids = load_cell_grids(cell, grids_dir)
        out = args.rrd or grids_dir / f"{cell.name}.rrd"
        record_cell(cell, grids, out, n_trajectories=args.trajectories)
        print(f"{cell.name}: " + ", ".join(f"{n} {g.counts()['ok']}/{len(g)} ok" for n, g in grids.items()) + f" -> {out}")
    else:
        if args.grid is None:
            raise jaxplan.InvalidInput("give a stored grid directory, or --cell FILE")
        mf = args.grid / "manifest.json"
        man = json.loads(mf.read_text()) if mf.is_file() else None
        if man is None:
            raise jaxplan.InvalidInput(f"not a jaxplan grid (no manifest.json): {str(args.grid)!r}")
        robot = jaxplan.load_robot(args.robot or man["robot"])
        grid = CellGrid.load(args.grid, robot)
        out = args.rrd or args.grid.with_suffix(".rrd")
        record_grid(robot, grid, out, n_trajectories=args.trajectories)
        print(f"{grid.name}: {grid.counts()} -> {out}")
    if args.spawn:
        import subprocess

        subprocess.Popen([sys.executable, "-m", "rerun", str(out)])
    return 0


__all__ = ["Args", "main"]
