"""Online pick demo with a Rerun recording: `jaxplan pick-demo` from a checkout (code: jaxplan/commands/pick_demo.py).

    python scripts/pick_demo.py [--robot ur10] [--grid grids/ur10_default] [--seed 0] [--picks 3] [--rrd out/pick_demo.rrd]
"""

from jaxplan.cli import run
from jaxplan.commands.pick_demo import Args, main

if __name__ == "__main__":
    run(main, Args)
