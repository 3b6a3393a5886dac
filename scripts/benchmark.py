"""Benchmarks with peers in the same process: `jaxplan bench` from a checkout (code: jaxplan/commands/bench.py,
the benchmarks in jaxplan/bench/).

    python scripts/benchmark.py kinematics --json benchmarks/kinematics.json
    python scripts/benchmark.py online --json benchmarks/online.json
"""

from jaxplan.cli import run
from jaxplan.commands.bench import Args, main

if __name__ == "__main__":
    run(main, Args)
