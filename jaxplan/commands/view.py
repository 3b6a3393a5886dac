"""Record a stored grid for Rerun: robot meshes, poses coloured by status, selectable trajectories.

    jaxplan view grids/ur10_default [--rrd out.rrd] [--spawn] [--trajectories 12]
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

    grid: tyro.conf.Positional[Path]
    """Stored grid directory."""
    rrd: Path | None = None
    """Recording to write (default: <grid>.rrd)."""
    trajectories: int = 12
    """How many ok cells get their approach/retract drawn."""
    spawn: bool = False
    """Open the Rerun viewer on the written recording."""


def main(args: Args) -> int:
    import json

    import jaxplan
    from jaxplan.grid import CellGrid
    from jaxplan.viz import record_grid

    man = json.loads((args.grid / "manifest.json").read_text()) if (args.grid / "manifest.json").is_file() else None
    if man is None:
        raise jaxplan.InvalidInput(f"not a jaxplan grid (no manifest.json): {str(args.grid)!r}")
    robot = jaxplan.load_robot(man["robot"])
    grid = CellGrid.load(args.grid, robot)
    out = args.rrd or args.grid.with_suffix(".rrd")
    record_grid(robot, grid, out, n_trajectories=args.trajectories)
    print(f"{grid.name}: {grid.counts()} -> {out}")
    if args.spawn:
        import subprocess

        subprocess.Popen([sys.executable, "-m", "rerun", str(out)])
    return 0


__all__ = ["Args", "main"]
