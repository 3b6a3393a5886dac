"""Online pick demo: random scene and gripper-down target, stored vs online segments, Rerun recording.

    jaxplan pick-demo [--robot ur10] [--grid grids/ur10_default] [--seed 0] [--picks 3] [--rrd out/pick_demo.rrd]
    jaxplan pick-demo --cell robots/ur10/cells/thesis_cell.toml [--task NAME ...] [--grids grids]
    python scripts/pick_demo.py ...   (the same, from a checkout)

Default paths (``grids/``, ``out/``) are under `jaxplan.workdir`.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import tyro

from jaxplan.commands.common import check_output, integer, load_grid, plain_warnings, select_tasks
from jaxplan.workdir import workdir


@dataclasses.dataclass
class Args:
    """Online pick demo: random scene and gripper-down target, stored vs online segments, Rerun recording."""

    robot: str | None = None
    """Robot: a name in robots/ or a path to a robot.toml (default: the robot --grid was computed for, else
    ur10; not with --cell: the cell names it)."""
    grid: Path | None = None
    """Stored grid (default: grids/<the robot's default workspace name>, as `jaxplan grid --robot` writes it)."""
    cell: Path | None = None
    """A work-cell file (or a shipped cell, ur10/thesis_cell): pick in its task regions with its task grids
    (from --grids), against its environment."""
    task: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """With --cell: pick only in this task's regions (repeat for more; default: every task of the cell)."""
    grids: Path | None = None
    """With --cell: where the task grids are (default: grids/)."""
    seed: Annotated[int, integer("--seed", 0)] = 0
    """Seed of the random targets and boxes."""
    picks: Annotated[int, integer("--picks", 1)] = 3
    """Approach + retract cycles to plan and record."""
    boxes: Annotated[int, integer("--boxes", 0)] = 6
    """Random obstacle boxes."""
    rrd: Path = dataclasses.field(default_factory=lambda: workdir() / "out" / "pick_demo.rrd")
    """Recording to write."""
    json: Path | None = None
    """Write the first successful approach as a FollowJointTrajectory goal (JSON)."""


@plain_warnings()
def main(args: Args) -> int:
    import jaxplan
    from jaxplan.clutter import random_box_scene
    from jaxplan.pick import PickPlanner
    from jaxplan.viz import record_pick
    from jaxplan.workspace import gripper_down

    check_output(args.rrd, "--rrd")  # before any planning: not an existing directory, a writable place
    if args.json is not None:
        check_output(args.json, "--json")
    if args.cell is not None:
        return _cell_demo(args)
    if args.task or args.grids is not None:
        raise jaxplan.InvalidInput(f"{'--task' if args.task else '--grids'} needs --cell")
    name = args.robot or "ur10"
    path = args.grid or workdir() / "grids" / jaxplan.default_workspace(name).name
    if not (path / "manifest.json").is_file():
        how = f"--robot {name}" + (f" --out {path}" if args.grid is not None else "")
        raise jaxplan.InvalidInput(f"no grid at {str(path)!r}: run `jaxplan grid {how}` "
                                   f"(or `python scripts/compute_grid.py {how}`) first")
    robot, grid = load_grid(path, args.robot)  # the grid's own robot unless --robot names one
    rng = np.random.default_rng(args.seed)
    regions = grid.spec.region_list()  # a cell task's grid has several; the single-region fields are unused then
    targets = []
    for _ in range(args.picks):  # (one region: no draw of the region, the same targets per seed as before)
        lo, hi = regions[int(rng.integers(len(regions)))].bounds() if len(regions) > 1 else regions[0].bounds()
        targets.append(gripper_down(rng.uniform(lo, hi)[None], rng.uniform(-np.pi, np.pi, 1))[0])
    scene = random_box_scene(robot, rng, args.boxes, np.stack([T[:2, 3] for T in targets]))
    pp = PickPlanner(robot, grid, scene)
    results, written = [], False
    for i, T in enumerate(targets):
        a = pp.plan_approach(T)
        print(f"pick {i}: approach {a.mode} ({a.reason}), {a.timings.get('total_s', 0) * 1e3:.1f} ms")
        results.append(a)
        if a.success:
            r = pp.plan_retract(a.path[-1])
            print(f"pick {i}: retract {r.mode} ({r.reason}), {r.timings.get('total_s', 0) * 1e3:.1f} ms")
            results.append(r)
            written = written or _write_json(args, a, i)
    _nothing_written(args, written)
    record_pick(robot, scene, results, args.rrd, targets)
    print(f"recording -> {args.rrd}")
    return 0


def _cell_demo(args: Args) -> int:
    import jaxplan
    from jaxplan.clutter import random_box_scene
    from jaxplan.viz import record_pick
    from jaxplan.workspace import gripper_down

    given = [f"--{f}" for f in ("robot", "grid") if getattr(args, f) is not None]
    if given:
        raise jaxplan.InvalidInput(f"--cell names the robot and its task grids (from --grids): drop {' and '.join(given)}")
    grids_dir = args.grids or workdir() / "grids"
    cell = select_tasks(jaxplan.load_cell(args.cell), args.task, grids_dir)  # only the tasks of --task, if given
    planner = jaxplan.CellPlanner.load(cell, grids_dir)
    rng = np.random.default_rng(args.seed)
    names = list(cell.tasks)
    targets, tasks = [], []
    for i in range(args.picks):
        task = cell.tasks[names[i % len(names)]]
        region = task.workspace.region_list()[int(rng.integers(len(task.workspace.region_list())))]
        lo, hi = region.bounds()
        targets.append(gripper_down(rng.uniform(lo, hi)[None], rng.uniform(-np.pi, np.pi, 1))[0])
        tasks.append(task.name)
    keep = np.stack([q for t in cell.tasks.values() for q in (t.q_initial, t.q_final)])
    base = np.asarray(cell.T_cell_base)[:3, 3]
    live = random_box_scene(cell.robot, rng, args.boxes, np.stack([T[:2, 3] for T in targets]), keep_clear=keep,
                            low=base + [-1.2, -1.4, -0.6], high=base + [1.2, 1.4, 1.0])
    planner.set_scene(live)
    results, written = [], False
    for i, (T, name) in enumerate(zip(targets, tasks)):
        a = planner.plan_approach(T, name)
        print(f"pick {i} ({a.task}): approach {a.mode} ({a.reason}), {a.timings.get('total_s', 0) * 1e3:.1f} ms")
        results.append(a)
        if a.success:
            r = planner.plan_retract(a.path[-1], a.task)
            print(f"pick {i} ({r.task}): retract {r.mode} ({r.reason}), {r.timings.get('total_s', 0) * 1e3:.1f} ms")
            results.append(r)
            written = written or _write_json(args, a, i)
    _nothing_written(args, written)
    record_pick(cell.robot, live, results, args.rrd, targets, cell=cell)
    print(f"recording -> {args.rrd}")
    return 0


def _write_json(args: Args, approach, i: int) -> bool:
    """Write ``approach`` (pick ``i``'s, successful) to ``--json`` if given; whether it was written."""
    if args.json is None:
        return False
    approach.trajectory.to_json(args.json)
    print(f"pick {i}: approach trajectory -> {args.json}")
    return True


def _nothing_written(args: Args, written: bool) -> None:
    if args.json is not None and not written:
        print(f"warning: no approach succeeded: nothing written to --json {str(args.json)!r}", file=sys.stderr)


__all__ = ["Args", "main"]
