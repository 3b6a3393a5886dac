"""Compute, verify and store a cell grid (thesis §4.2), and write its Rerun recording.

    jaxplan grid --robot ur10 [--spec FILE] [--out grids/NAME] [--rrd PATH] [--workers N] [--tiles N]
        [--executor local|ray] [--ray-address ADDR]
    jaxplan grid --cell robots/ur10/cells/thesis_cell.toml [--task NAME] [--out grids] [--rrd PATH]
    python scripts/compute_grid.py ...   (the same, from a checkout)

With ``--cell``, every task's grid (or the one of ``--task``) is computed in the work cell, against its
fixed environment, and stored as ``<out>/<cell name>/<task name>`` (``--out`` default: ``grids``).

Interrupt it (Ctrl-C, or kill -9) and run the same command again: finished OMPL cells are kept in
``<out>.work/`` and not recomputed. Default output: ``grids/<workspace name>`` under `jaxplan.workdir`.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from pathlib import Path
from typing import Annotated, Literal

from jaxplan.commands.common import integer, number, plain_warnings

INTERRUPTED = "interrupted: finished cells are kept; run the same command again to continue"


@dataclasses.dataclass
class Args:
    """Compute, verify and store a cell grid (thesis §4.2), and write its Rerun recording."""

    robot: str | None = None
    """Robot name (robots/<name>/) or path to a robot.toml (default: ur10; not with --cell: the cell names it)."""
    cell: Path | None = None
    """A work-cell file, or a shipped cell by name (ur10/thesis_cell): compute its tasks' grids in the cell."""
    task: str | None = None
    """With --cell: only this task (default: every task of the cell)."""
    spec: Path | None = None
    """Workspace TOML (default: robots/<robot>/workspace.toml); the flags below override its fields."""
    name: str | None = None
    """Workspace/grid name."""
    shape: Literal["box", "cylinder", "sphere"] | None = None
    min: tuple[float, float, float] | None = None
    """Lower corner [m]."""
    max: tuple[float, float, float] | None = None
    """Upper corner [m]."""
    center: tuple[float, float, float] | None = None
    """Centre of a cylinder (its axis' xy) or sphere [m]."""
    radius: Annotated[float | None, number("--radius", optional=True)] = None
    """Radius of a cylinder or sphere [m]."""
    step_xy: float | None = None
    """Horizontal step [m] (thesis: 0.07)."""
    step_z: float | None = None
    """Vertical step [m] (thesis: 0.14)."""
    yaw_samples: int | None = None
    """Yaws per position (thesis: 2)."""
    out: Path | None = None
    """Output grid directory (default: grids/<workspace name> of the checkout, else of the current directory)."""
    rrd: Path | None = None
    """Rerun recording to write (.rrd)."""
    workers: Annotated[int, integer("--workers", 0)] = 2
    """Processes for the OMPL fill-in (with ``--executor ray``: shards in flight, 0 = every cluster CPU)."""
    tiles: Annotated[int, integer("--tiles", 1)] = 1
    """Compute the grid in this many workspace blocks, each block's whole pipeline a task on the workers (dense
    grids: the batch phase, shortcuts and verification then run in parallel too; 1 = one pipeline)."""
    executor: Literal["local", "ray"] = "local"
    """Where the OMPL fill-in runs: this machine's process pool, or Ray tasks (``pip install 'jaxplan[ray]'``)."""
    ray_address: str | None = None
    """Ray cluster to connect to (``auto``, ``host:6379``, ``ray://host:10001``); default: ``RAY_ADDRESS`` or a
    local instance."""
    planner: Literal["RRTConnect", "RRT", "RRTstar", "KPIECE1", "PRM", "BKPIECE1", "LBKPIECE1", "BITstar"] = "RRTConnect"
    time_limit: Annotated[float, number("--time-limit")] = 2.0
    """Seconds per OMPL attempt (thesis: 2.0)."""
    attempts: Annotated[int, integer("--attempts", 1)] = 5
    """OMPL attempts per motion (thesis: 5)."""
    iterations: int | None = None
    """Also end an OMPL attempt after this many planner iterations: a budget of work, so the grid does not depend
    on the machine's load (``--time-limit`` is then only a safety cap)."""
    trapped_ratio: float | None = None
    """Do not retry an OMPL motion whose failed attempt left at most this many graph vertices per motion check
    (nearly every extension invalid); 0 = run every attempt (thesis); default: the planner's."""
    seed: Annotated[int, integer("--seed", 0)] = 1
    """Seed of the OMPL fill-in."""


def _planner(args: Args):
    import jaxplan

    given = {} if args.trapped_ratio is None else {"trapped_ratio": args.trapped_ratio}
    return jaxplan.PlannerConfig(planner=args.planner, time_limit=args.time_limit, attempts=args.attempts,
                                 iterations=args.iterations, **given)


class Bar:
    """One-line progress: phase, counts, rate, ETA."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    def __call__(self, phase: str, done: int, total: int, info: dict) -> None:
        extra = " ".join(f"{k}={v:.1f}" if isinstance(v, float) else f"{k}={v}" for k, v in info.items())
        end = "\n" if done >= total or phase not in ("ompl", "tiles") else "\r"
        print(f"[{time.perf_counter() - self.t0:7.1f}s] {phase:7s} {done}/{total} {extra}   ", end=end, flush=True)


@plain_warnings()  # a task region only partly reachable: one line `warning: ...`, no source line
def main(args: Args) -> int:
    import jaxplan
    from jaxplan.errors import InvalidInput
    from jaxplan.grid import CellGrid, GridParams, compute_grid, verify
    from jaxplan.grid.executors import make_executor
    from jaxplan.workdir import use_compilation_cache, workdir

    use_compilation_cache()
    if args.cell is not None:
        return _cell_main(args)
    if args.task is not None:
        raise InvalidInput("--task needs --cell")

    # Every input is checked before any work starts.
    robot = jaxplan.load_robot(args.robot or "ur10")
    spec = jaxplan.WorkspaceSpec.from_toml(args.spec) if args.spec else jaxplan.default_workspace(args.robot or "ur10")
    overrides = {f: getattr(args, f) for f in ("name", "shape", "min", "max", "center", "radius", "step_xy", "step_z",
                                               "yaw_samples") if getattr(args, f) is not None}
    if overrides:
        spec = dataclasses.replace(spec, **overrides)  # validated again by WorkspaceSpec
    planner = _planner(args)
    params = GridParams(planner=planner, seed=args.seed)
    executor = make_executor(args.executor, args.workers, args.ray_address)
    out = args.out or workdir() / "grids" / spec.name
    out.parent.mkdir(parents=True, exist_ok=True)
    if not os.access(out.parent, os.W_OK):
        raise InvalidInput(f"output directory {str(out.parent)!r} is not writable")
    if args.rrd is not None:
        args.rrd.parent.mkdir(parents=True, exist_ok=True)
        if not os.access(args.rrd.parent, os.W_OK):
            raise InvalidInput(f"recording directory {str(args.rrd.parent)!r} is not writable")

    print(f"robot {robot.name} ({robot.num_spheres} spheres), workspace {spec.name}: {spec.shape} {spec.min}..{spec.max}")
    t0 = time.perf_counter()
    grid = compute_grid(robot, spec, params, workers=args.workers, checkpoint_dir=out.with_name(out.name + ".work"),
                        progress=Bar(), executor=executor, tiles=args.tiles)
    t1 = time.perf_counter()
    grid.save(out)
    t_save = time.perf_counter() - t1
    # Re-check every stored trajectory after storage with the same dense checker (thesis §4.2.5).
    t2 = time.perf_counter()
    stored = CellGrid.load(out, robot)
    recheck = verify(robot, stored, jaxplan.Scene.build())
    t_recheck = time.perf_counter() - t2
    tm = grid.params["timings"]
    print("phases: " + ", ".join(f"{k[:-2]} {v:.1f} s" for k, v in tm.items() if k.endswith("_s")) +
          f", save {t_save:.2f} s, re-check {t_recheck:.2f} s")
    print(f"cells: {grid.counts()} ({len(grid)} poses, {grid.params['ik_reachable']} IK-reachable) -> {out}")
    if not recheck.all():
        print(f"ERROR: {int((~recheck).sum())} stored cells fail the re-check", file=sys.stderr)
        return 1
    if args.rrd is not None:
        from jaxplan.viz import record_grid

        record_grid(robot, stored, args.rrd)
        print(f"recording -> {args.rrd}")
    print(f"total {time.perf_counter() - t0:.1f} s")
    return 0


def _writable(path: Path, what: str) -> None:
    from jaxplan.errors import InvalidInput

    path.mkdir(parents=True, exist_ok=True)
    if not os.access(path, os.W_OK):
        raise InvalidInput(f"{what} {str(path)!r} is not writable")


def _cell_main(args: Args) -> int:
    """Every task's grid (or ``--task``'s) of a work cell, checked, stored and recorded."""
    import jaxplan
    from jaxplan.errors import InvalidInput
    from jaxplan.grid import GridParams, verify
    from jaxplan.grid.cells import compute_task_grid, load_task_grid, task_grid_path
    from jaxplan.grid.executors import make_executor
    from jaxplan.workdir import workdir

    given = [f for f in ("robot", "spec", "name", "shape", "min", "max", "center", "radius", "step_xy", "step_z",
                         "yaw_samples") if getattr(args, f) is not None]
    if given:
        raise InvalidInput(f"--cell defines the robot and the tasks' regions: drop {['--' + g.replace('_', '-') for g in given]}")
    cell = jaxplan.load_cell(args.cell)
    tasks = [cell.task(args.task).name] if args.task is not None else list(cell.tasks)
    planner = _planner(args)
    params = GridParams(planner=planner, seed=args.seed)
    executor = make_executor(args.executor, args.workers, args.ray_address)
    out = args.out or workdir() / "grids"
    _writable(out, "output directory")
    if args.rrd is not None:
        _writable(args.rrd.parent, "recording directory")
    print(f"cell {cell.name} ({cell.path}): robot {cell.robot.name}, {len(cell.environment)} environment objects, "
          f"tasks {tasks}")
    t0 = time.perf_counter()
    grids, failed = {}, 0
    for name in tasks:
        path = task_grid_path(out, cell, name)
        g = compute_task_grid(cell, name, params, workers=args.workers, checkpoint_dir=path.with_name(path.name + ".work"),
                              progress=Bar(), executor=executor, tiles=args.tiles)
        g.save(path)
        stored = load_task_grid(cell, name, path)
        bad = int((~verify(cell.task_robot(name), stored, cell.scene)).sum())
        failed += bad
        print(f"task {name}: {g.counts()} ({len(g)} poses) -> {path}" + (f"; {bad} cells fail the re-check" if bad else ""))
        grids[name] = stored
    if failed:
        print(f"ERROR: {failed} stored cells fail the re-check", file=sys.stderr)
        return 1
    if args.rrd is not None:
        from jaxplan.viz import record_cell

        record_cell(cell, grids, args.rrd)
        print(f"recording -> {args.rrd}")
    print(f"total {time.perf_counter() - t0:.1f} s")
    return 0


__all__ = ["INTERRUPTED", "Args", "Bar", "main"]
