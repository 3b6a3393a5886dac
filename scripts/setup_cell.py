"""Guided set-up of a work cell in the browser: `jaxplan setup` from a checkout (code: jaxplan/commands/setup.py).

    python scripts/setup_cell.py [--cell FILE] [--out DIR] [--port 8080]
"""

from jaxplan.cli import run
from jaxplan.commands.setup import Args, main

if __name__ == "__main__":
    run(main, Args)
