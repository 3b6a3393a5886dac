"""Compute, verify and store a cell grid (thesis §4.2), and write its Rerun recording.

    jaxplan grid --robot ur10 [--spec FILE] [--out grids/NAME] [--rrd PATH] [--workers N] [--tiles N]
        [--executor local|ray] [--ray-address ADDR]
    jaxplan grid --cell robots/ur10/cells/thesis_cell.toml [--task NAME] [--out grids] [--rrd PATH]
    python scripts/compute_grid.py ...   (the same, from a checkout)

With ``--cell``, every task's grid (or the one of ``--task``) is computed in the work cell, against its
fixed environment, and stored as ``<out>/<cell name>/<task name>`` (``--out`` default: ``grids``).

Interrupt it (Ctrl-C, or kill -9) and run the same command again: finished OMPL cells are kept in
``<out>.work/`` and not recomputed. Default output: ``grids/<workspace name>`` under `jaxplan.workdir`; a
workspace the flags or ``--spec`` change from the robot's default, or another robot's default workspace, needs
``--name`` or ``--out`` (a default grid, which ``pick-demo`` uses, is not overwritten).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path
from typing import Annotated, Literal

from jaxplan.commands.common import check_output, integer, number, plain_warnings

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
    """Workspace TOML (default: robots/<robot>/workspace.toml); the flags below override its fields (not the
    region flags --shape/--min/--max/--center/--radius on a file of [[region]] tables: an error)."""
    name: str | None = None
    """Workspace/grid name (default: the file's). Needed (or --out) when the flags or --spec change the robot's
    default workspace: its grid grids/<robot>_default, the one pick-demo uses, is not overwritten."""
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


REGION_FLAGS = ("shape", "min", "max", "center", "radius")
"""The flags of the single region, which a workspace of ``[[region]]`` tables does not use."""
SPEC_FLAGS = ("name", *REGION_FLAGS, "step_xy", "step_z", "yaw_samples")
"""The flags that override the workspace file's fields."""


def _flags(args: Args, fields: tuple[str, ...]) -> list[str]:
    """The ``--flag`` of each of ``fields`` given on the command line."""
    return ["--" + f.replace("_", "-") for f in fields if getattr(args, f) is not None]


def _workspace(args: Args):
    """The workspace to compute: ``--spec``'s (default: the robot's), its fields overridden by the flags. Refused:
    region flags on a file of ``[[region]]`` tables (they would be ignored), and a workspace other than the
    robot's default under the default's name without ``--name``/``--out`` (it would overwrite the default grid,
    which pick-demo uses)."""
    import jaxplan
    from jaxplan.errors import InvalidInput, RobotDescriptionError
    from jaxplan.workdir import workdir

    robot = args.robot or "ur10"
    try:
        default = jaxplan.default_workspace(robot)
    except RobotDescriptionError:
        if args.spec is None:
            raise
        default = None  # a robot without workspace.toml: no default grid to protect
    spec = jaxplan.WorkspaceSpec.from_toml(args.spec) if args.spec else default
    region_flags = _flags(args, REGION_FLAGS)
    if spec.regions and region_flags:
        source = f"--spec {str(args.spec)!r}" if args.spec else f"the default workspace of robot {robot!r}"
        raise InvalidInput(f"{source} defines its regions in [[region]] tables "
                           f"({', '.join(r.name for r in spec.regions)}), which {', '.join(region_flags)} cannot "
                           "change: drop them, or edit the regions in the file")
    changed = ([f"--spec {args.spec}"] if args.spec is not None and spec != default else []) + _flags(args, SPEC_FLAGS)
    overrides = {f: getattr(args, f) for f in SPEC_FLAGS if getattr(args, f) is not None}
    if overrides:
        spec = dataclasses.replace(spec, **overrides)  # validated again by WorkspaceSpec
    if args.name is None and args.out is None and default is not None and spec.name == default.name and spec != default:
        grid = workdir() / "grids" / default.name
        raise InvalidInput(f"{', '.join(changed)} change the default workspace of robot {robot!r} but keep its name "
                           f"{default.name!r}: give --name NAME (grid grids/NAME) or --out DIR, so that the default "
                           f"grid {str(grid)!r}, which pick-demo uses, is not overwritten")
    if args.name is None and args.out is None:  # another robot's default workspace: its name is that robot's grid
        from jaxplan.description import available_robots

        for other in available_robots():
            if other != robot and spec.name == f"{other}_default":
                raise InvalidInput(f"workspace {spec.name!r} is the default of robot {other!r}: a grid of robot "
                                   f"{robot!r} under that name would replace the default grid of {other!r}, "
                                   f"{str(workdir() / 'grids' / spec.name)!r} (pick-demo --robot {other} uses it): "
                                   "give --name NAME or --out DIR")
    return spec


def _region_text(r) -> str:
    """A region's shape and extent, for the header."""
    if r.shape == "box":
        return f"box {tuple(r.min)}..{tuple(r.max)}"
    if r.shape == "cylinder":
        return f"cylinder centre {tuple(r.center[:2])} radius {r.radius}, z {r.min[2]}..{r.max[2]}"
    return f"sphere centre {tuple(r.center)} radius {r.radius}"


def describe(spec) -> str:
    """What a workspace's grid covers (every region, the steps, the yaws): the header of a computation."""
    regions = spec.region_list()
    where = (_region_text(regions[0]) if not spec.regions else
             f"{len(regions)} region{'s' if len(regions) > 1 else ''}: "
             + "; ".join(f"{r.name} {_region_text(r)}" for r in regions))
    yaws = f"{spec.yaw_samples} yaw{'s' if spec.yaw_samples > 1 else ''}"
    return f"{where}; step xy {spec.step_xy} m, z {spec.step_z} m, {yaws}"


def no_ok_warning(grid, what: str, obstacles: bool) -> str | None:
    """The warning line of a grid without an ok cell (None if it has one): nothing can be picked from it; which
    failures, and where to look (the status counts are printed beside it)."""
    counts = grid.counts()
    if counts["ok"]:
        return None
    failed = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
    near = "the robot's own links and the cell's environment" if obstacles else "the robot's own links"
    return (f"warning: {what} has no ok cell ({failed} of {len(grid)}): no stored motion serves a pick; check the "
            f"region's position and height (clear of {near}, reached from above), or give OMPL more time "
            "(--time-limit, --attempts)")


def _close(executor) -> None:
    """Shut an executor's workers down and delete its files (an executor without ``close`` holds none)."""
    close = getattr(executor, "close", None)
    if close is not None:
        close()


@plain_warnings()  # a task region only partly reachable: one line `warning: ...`, no source line
def main(args: Args) -> int:
    import jaxplan
    from jaxplan.errors import InvalidInput
    from jaxplan.grid import CellGrid, GridParams, compute_grid, verify
    from jaxplan.grid.executors import make_executor
    from jaxplan.grid.store import check_replaceable
    from jaxplan.workdir import use_compilation_cache, workdir

    use_compilation_cache()
    if args.cell is not None:
        return _cell_main(args)
    if args.task is not None:
        raise InvalidInput("--task needs --cell")

    # Every input is checked before any work starts.
    robot = jaxplan.load_robot(args.robot or "ur10")
    spec = _workspace(args)
    planner = _planner(args)
    params = GridParams(planner=planner, seed=args.seed)
    out = args.out or workdir() / "grids" / spec.name
    check_output(out, "--out", directory=True)
    check_replaceable(out.resolve())  # (a folder of other files: refused now, not after the computation)
    if args.rrd is not None:
        check_output(args.rrd, "--rrd")

    executor = make_executor(args.executor, args.workers, args.ray_address)  # (checks --executor, --workers)
    try:  # closed on every path (its inputs file, its worker processes), Ctrl-C included
        print(f"robot {robot.name} ({robot.num_spheres} spheres), workspace {spec.name}: {describe(spec)}")
        t0 = time.perf_counter()
        grid = compute_grid(robot, spec, params, workers=args.workers, checkpoint_dir=out.with_name(out.name + ".work"),
                            progress=Bar(), executor=executor, tiles=args.tiles)
    finally:
        _close(executor)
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
    warning = no_ok_warning(grid, f"grid {spec.name!r}", obstacles=False)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    if not recheck.all():
        print(f"ERROR: {int((~recheck).sum())} stored cells fail the re-check", file=sys.stderr)
        return 1
    if args.rrd is not None:
        from jaxplan.viz import record_grid

        record_grid(robot, stored, args.rrd)
        print(f"recording -> {args.rrd}")
    print(f"total {time.perf_counter() - t0:.1f} s")
    return 0


def _cell_main(args: Args) -> int:
    """Every task's grid (or ``--task``'s) of a work cell, checked, stored and recorded."""
    import jaxplan
    from jaxplan.errors import InvalidInput
    from jaxplan.grid import GridParams, verify
    from jaxplan.grid.cells import compute_task_grid, load_task_grid, task_grid_path
    from jaxplan.grid.executors import make_executor
    from jaxplan.grid.store import check_replaceable
    from jaxplan.workdir import workdir

    given = [f for f in ("robot", "spec", *SPEC_FLAGS) if getattr(args, f) is not None]
    if given:
        raise InvalidInput(f"--cell defines the robot and the tasks' regions: drop {['--' + g.replace('_', '-') for g in given]}")
    cell = jaxplan.load_cell(args.cell)
    tasks = [cell.task(args.task).name] if args.task is not None else list(cell.tasks)
    planner = _planner(args)
    params = GridParams(planner=planner, seed=args.seed)
    out = args.out or workdir() / "grids"
    check_output(out, "--out", directory=True)
    for name in tasks:
        check_replaceable(task_grid_path(out, cell, name).resolve())
    if args.rrd is not None:
        check_output(args.rrd, "--rrd")
    executor = make_executor(args.executor, args.workers, args.ray_address)  # (checks --executor, --workers)
    try:  # closed on every path (its inputs file, its worker processes), Ctrl-C included
        print(f"cell {cell.name} ({cell.path}): robot {cell.robot.name}, {len(cell.environment)} environment "
              f"objects, tasks {tasks}")
        t0 = time.perf_counter()
        grids, failed = {}, 0
        for name in tasks:
            path = task_grid_path(out, cell, name)
            g = compute_task_grid(cell, name, params, workers=args.workers,
                                  checkpoint_dir=path.with_name(path.name + ".work"), progress=Bar(), executor=executor,
                                  tiles=args.tiles)
            g.save(path)
            stored = load_task_grid(cell, name, path)
            bad = int((~verify(cell.task_robot(name), stored, cell.scene)).sum())
            failed += bad
            print(f"task {name}: {g.counts()} ({len(g)} poses) -> {path}"
                  + (f"; {bad} cells fail the re-check" if bad else ""))
            warning = no_ok_warning(g, f"the grid of task {name!r}", obstacles=True)
            if warning:
                print(warning, file=sys.stderr, flush=True)
            grids[name] = stored
    finally:
        _close(executor)
    if failed:
        print(f"ERROR: {failed} stored cells fail the re-check", file=sys.stderr)
        return 1
    if args.rrd is not None:
        from jaxplan.viz import record_cell

        record_cell(cell, grids, args.rrd)
        print(f"recording -> {args.rrd}")
    print(f"total {time.perf_counter() - t0:.1f} s")
    return 0


__all__ = ["INTERRUPTED", "Args", "Bar", "describe", "main", "no_ok_warning"]
