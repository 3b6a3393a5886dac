"""Benchmarks with peers in the same process; medians; a table on stdout and a JSON of the figures.

    jaxplan bench kinematics --json benchmarks/kinematics.json
    jaxplan bench grid --json benchmarks/grid.json
    jaxplan bench timing --json benchmarks/timing.json
    python scripts/benchmark.py ...   (the same, from a checkout)

Each benchmark is a module of `jaxplan.bench` with ``run(args) -> dict``; the figures are written with the
benchmark's name, the commit and the machine. Peers: ``pip install 'jaxplan[bench]'`` (``[ray]`` for scaling).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated, Literal

import tyro

from jaxplan.commands.common import check_output, integer, number, plain_warnings


@dataclasses.dataclass
class Args:
    """Benchmarks with peers in the same process; medians; a table on stdout and a JSON of the figures."""

    which: tyro.conf.Positional[Literal["kinematics", "grid", "online", "cycle", "cell", "gripper", "thesis", "scaling", "timing",
                                         "density", "coldstart", "simplify"]]
    """Which benchmark (a module of jaxplan.bench)."""
    robot: str = "ur10"
    """Robot, a name in robots/ or a path to a robot.toml, of grid, online, cycle, gripper, thesis, density,
    coldstart, simplify and cell (its default --cell); not used by kinematics, scaling, timing."""
    json: Path | None = None
    """Where to write the figures."""
    workers: Annotated[int, integer("--workers", 1)] = 2
    """Processes (grid, cell, gripper, density)."""
    runs: Annotated[int, integer("--runs", 0)] = 0
    """Cold and warm-cache runs of the grid, alternating (grid; 0 = 3), processes timed (coldstart; 0 = 5), or
    rounds of the four timed runs, each round in the reverse order of the one before (scaling; 0 = 2); their
    medians are reported."""
    trials: Annotated[int, integer("--trials", 1)] = 50
    """Trials per configuration (thesis)."""
    seed: Annotated[int, integer("--seed", 0)] = 0
    """Seed (online, cycle, cell, gripper, thesis, density, scaling, timing, simplify)."""
    targets: Annotated[int, integer("--targets", 0)] = 0
    """Random targets instead of the thesis' single case (thesis; 0 = the single case); random targets (online,
    cycle: 0 = 60; cell, gripper: 0 = 40); planned paths (simplify; 0 = 16)."""
    obstacles: Annotated[int, integer("--obstacles", 0)] = 10
    """Random boxes per scene (thesis with --targets)."""
    clutter: Annotated[int, integer("--clutter", 0)] = 30
    """Cluttered problems timed against the OMPL + coal peer's simplified path (cycle)."""
    cell: Path | None = None
    """A work-cell file (cell; default: the robot's robots/<robot>/cells/thesis_cell.toml)."""
    deviation: Annotated[float, number("--deviation", inclusive=True)] = 0.02
    """Largest blend deviation from the path [rad] (timing)."""
    density: Literal["default", "dense"] = "default"
    """Grid of the scaling benchmark: the default UR10 workspace, or the same box at the densest step of the
    density benchmark (3.5 cm, 7 cm, 4 yaws)."""
    tiles: Annotated[int, integer("--tiles", 0)] = 0
    """Workspace tiles of the scaling benchmark's tiled runs (0 = 4 on the default grid, 32 on the dense one)."""
    figures_from: Path | None = None
    """Recompute the figures of this stored JSON of the benchmark from its own measurements, with this code, instead
    of running it (scaling): its ``commit`` and ``machine`` stay those of the run, ``figures_commit`` is this code's."""


@plain_warnings()
def main(args: Args) -> int:
    import importlib

    from jaxplan.bench.common import commit, machine, speed, write_json

    if args.json is not None:
        check_output(args.json, "--json")  # before the benchmark runs, not when its figures are written
    code = commit()  # the code this run imported (a commit made while it runs is not what it measured)
    if args.figures_from is not None:
        write_json(args.json, _refigured(args.which, args.figures_from, code))
        return 0
    before = speed()
    fig = importlib.import_module(f"jaxplan.bench.{args.which}").run(args)
    fig = {"benchmark": args.which, "commit": code, "machine": {**machine(), "speed_before": before,
                                                                 "speed_after": speed()}, **fig}
    write_json(args.json, fig)  # after run: the thesis benchmark may re-point args.json
    return 0


def _refigured(which: str, path: Path, code: str) -> dict:
    """The stored figures of benchmark ``which`` at ``path``, recomputed from their measurements by this code."""
    import importlib
    import json

    from jaxplan.errors import InvalidInput

    module = importlib.import_module(f"jaxplan.bench.{which}")
    if not hasattr(module, "figures"):
        raise InvalidInput(f"--figures-from: the {which} benchmark keeps no measurements to recompute its figures "
                           "from (scaling does)")
    try:
        stored = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise InvalidInput(f"--figures-from: cannot read {str(path)!r}: {e}") from None
    if not isinstance(stored, dict) or stored.get("benchmark") != which:
        got = stored.get("benchmark") if isinstance(stored, dict) else type(stored).__name__
        raise InvalidInput(f"--figures-from: {str(path)!r} is not a {which} benchmark's JSON (benchmark = {got!r})")
    bad = module.malformed(stored)  # (a benchmark with `figures` checks its records)
    if bad is not None:
        raise InvalidInput(f"--figures-from: {str(path)!r}: {bad}")
    return {**module.figures(stored), "figures_commit": code}


__all__ = ["Args", "main"]
