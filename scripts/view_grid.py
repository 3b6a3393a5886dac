"""Record a stored grid for Rerun: `jaxplan view` from a checkout (code: jaxplan/commands/view.py).

    python scripts/view_grid.py grids/ur10_default [--rrd out.rrd] [--spawn] [--trajectories 12]
"""

from jaxplan.cli import run
from jaxplan.commands.view import Args, main

if __name__ == "__main__":
    run(main, Args)
