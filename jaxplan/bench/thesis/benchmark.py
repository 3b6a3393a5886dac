"""The thesis benchmark's entry point `run`: cases, comparison, JSON figures, box plot and table."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from jaxplan.bench.thesis.cases import Case, random_cases, single_case
from jaxplan.bench.thesis.compare import compare
from jaxplan.bench.thesis.configs import PROJECTED_MAX_TARGETS, THESIS
from jaxplan.bench.thesis.report import command, figure, table
from jaxplan.workdir import workdir


def run(args, *, grid=None, time_limit: float = 2.0, target: np.ndarray | None = None, warm_up: bool = True) -> dict:
    """The dispatcher's entry point (``args``: ``trials``, ``seed``, ``targets``, ``obstacles``, ``json``,
    optionally ``robot``). Keyword overrides (for tests): ``grid`` (a `CellGrid`, default the robot's stored
    default grid), ``time_limit`` [s], ``target`` (4, 4) for the single case, ``warm_up``."""
    import jaxplan
    from jaxplan.bench.online import default_grid

    robot_name = getattr(args, "robot", "ur10")
    robot, spec = jaxplan.load_robot(robot_name), jaxplan.default_workspace(robot_name)
    if grid is None:
        _, _, grid = default_grid(robot_name)
    multi = bool(args.targets)
    suffix = f"_targets{args.targets}_obstacles{args.obstacles}" if multi else ""
    if not hasattr(args, "_thesis_json_arg"):  # the --json as given, before the suffix below (repeated runs)
        args._thesis_json_arg = args.json
    t0 = time.perf_counter()
    if multi:
        rng = np.random.default_rng(args.seed)
        cases = random_cases(robot, spec, args.targets, args.obstacles, rng)
        info = {"targets": args.targets, "obstacles": args.obstacles, "seed": args.seed,
                "sampling": "uniform in the default workspace box, yaw uniform in (-pi, pi); boxes half extents "
                            "0.05-0.15 m in x [-1.2, 1.2], y [-1.4, 0.8], z [0, 1.4], >= 0.35 m (xy) from the target"}
        res = compare(robot, grid, cases, seed=args.seed, time_limit=time_limit,
                      projected_cases=PROJECTED_MAX_TARGETS, warm_up=warm_up)
    else:
        case, info = single_case(robot, spec)
        if target is not None:
            T = np.asarray(target, np.float64)
            case, info = Case(T, case.scene), {"T_world_tool": T.tolist()}
        d = np.linalg.norm(grid.poses[:, :3, 3] - case.T[:3, 3], axis=1)
        info["nearest_grid_pose_m"] = float(d.min())
        res = compare(robot, grid, [case] * args.trials, seed=args.seed, time_limit=time_limit, warm_up=warm_up)
    cmd = command(args, multi, args._thesis_json_arg)
    fig = {
        **res,
        "thesis": THESIS,
        "target": info,
        "multi": multi,
        "time_limit_s": time_limit,
        "attempts": 1,
        "planner": "RRTConnect",
        "grid": {"name": grid.name, "cells": len(grid), "ok": int(grid.ok.sum())},
        "seeds": f"OMPL seed 1 + {args.seed} + trial",
        "wall_s": time.perf_counter() - t0,
        "command": cmd,
    }
    out_dir = Path(args.json).parent if args.json is not None else workdir() / "benchmarks"
    out_dir.mkdir(parents=True, exist_ok=True)
    if multi and args.json is not None and not Path(args.json).stem.endswith(suffix):
        args.json = Path(args.json).with_name(Path(args.json).stem + suffix + Path(args.json).suffix)
    png = out_dir / f"thesis_fig5_2{suffix}.png"
    title = (f"{robot.name}, {args.targets} random targets, {args.obstacles} boxes each" if multi else
             f"{robot.name}, thesis §5.1 single target, {args.trials} trials") + f", RRTConnect {time_limit:g} s, 1 attempt"
    figure(fig, png, title)
    md = out_dir / f"thesis_table5_1{suffix}.md"
    md.write_text(table(fig, cmd, multi))
    fig["figure"], fig["table"] = str(png), str(md)
    print(md.read_text())
    return fig


__all__ = ["run"]
