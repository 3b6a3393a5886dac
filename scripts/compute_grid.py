"""Compute, verify and store a cell grid: `jaxplan grid` from a checkout (code: jaxplan/commands/grid.py).

    python scripts/compute_grid.py --robot ur10 [--spec FILE] [--out grids/NAME] [--rrd PATH] [--workers N]
"""

from jaxplan.cli import run
from jaxplan.commands.grid import INTERRUPTED, Args, main

if __name__ == "__main__":
    run(main, Args, INTERRUPTED)
