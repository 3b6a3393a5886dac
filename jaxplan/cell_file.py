"""Writing work-cell files: the inverse of `jaxplan.cell.load_cell`.

`write_cell` takes a loaded `Cell` or a plain dict shaped like the cell file (``name``, ``robot``, ``mount``,
``[[object]]``, ``[[task]]`` with ``[[task.region]]``; see `jaxplan.cell`) and writes TOML that the loader
reads back to the same cell: same tasks (configurations, restrictions, regions, steps, geometry), same
objects, same mount. Numbers are written with Python's shortest round-trip ``repr``, so nothing is rounded.
The file is written atomically (a temporary file beside it, then renamed).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from jaxplan._files import atomic_write
from jaxplan.cell import Cell, Task
from jaxplan.description import available_robots, robots_dir
from jaxplan.errors import CellError
from jaxplan.robot import Robot
from jaxplan.workspace import SHAPE_FIELDS, Region

HEADER = "# Work cell (jaxplan.cell_file.write_cell; format: jaxplan/cell.py). Cell frame, metres and radians.\n"

_BARE = re.compile(r"[A-Za-z0-9_-]+")


# --------------------------------------------------------------------------------------------------
# Cell -> dict


def robot_reference(robot: Robot) -> str:
    """How a cell file names ``robot``: the shipped name when it is a shipped robot (same URDF), else the
    directory of its URDF (which holds its ``robot.toml``)."""
    urdf = Path(robot.urdf_path).resolve()
    for name in available_robots():
        if (robots_dir() / name).resolve() == urdf.parent and name == robot.name:
            return name
    if (urdf.parent / "robot.toml").is_file():
        return str(urdf.parent)
    raise CellError(f"robot {robot.name!r} (URDF {str(urdf)!r}) has no robot.toml beside its URDF: a cell file "
                    "cannot name it")


def _region_dict(r: Region) -> dict:
    """The region's name, shape, the fields its shape needs (`SHAPE_FIELDS`: a file must give them) and any other
    field that differs from `Region`'s defaults."""
    out: dict[str, Any] = {"name": r.name, "shape": r.shape}
    for f in dataclasses.fields(Region):
        if f.name in out:
            continue
        v = getattr(r, f.name)
        if f.name in SHAPE_FIELDS[r.shape] or v != f.default:
            out[f.name] = list(v) if isinstance(v, tuple) else v
    return out


def task_to_dict(task: Task, robot: Robot) -> dict:
    """One ``[[task]]`` table; ``robot`` is the cell's mounted robot (its limits and default restrictions
    decide which restrictions must be written)."""
    ws, geo = task.workspace, task.geometry
    d: dict[str, Any] = {
        "name": task.name, "step_xy": ws.step_xy, "step_z": ws.step_z, "yaw_samples": ws.yaw_samples,
        "yaw_offset": ws.yaw_offset, "symmetry": ws.symmetry,
        "object": {"diameter": geo.object_diameter, "height": geo.object_height},
        "approach_gap": geo.approach_gap, "storage_half": geo.storage_half,
        "initial": [float(v) for v in task.q_initial], "final": [float(v) for v in task.q_final],
    }
    lo, hi = np.asarray(robot.lower, np.float64), np.asarray(robot.upper, np.float64)
    dlo, dhi = np.asarray(robot.restrict_lower, np.float64), np.asarray(robot.restrict_upper, np.float64)
    rest = {}
    for i, jn in enumerate(robot.joint_names):
        a, b = float(task.restrict_lower[i]), float(task.restrict_upper[i])
        # Written when the task restricts the joint, or when it widens the robot's own default restriction.
        if a != lo[i] or b != hi[i] or dlo[i] != lo[i] or dhi[i] != hi[i]:
            rest[jn] = [a, b]
    if rest:
        d["restrictions"] = rest
    d["region"] = [_region_dict(r) for r in ws.region_list()]
    return d


def cell_to_dict(cell: Cell, directory: str | os.PathLike | None = None) -> dict:
    """``cell`` as the dict of its file. Mesh files are named relative to ``directory`` (where the file will
    be written) when they lie inside it, else by their absolute path."""
    T = np.asarray(cell.T_cell_base, np.float64)
    d: dict[str, Any] = {
        "name": cell.name, "robot": robot_reference(cell.robot),
        "mount": {"xyz": T[:3, 3].tolist(), "yaw": math.atan2(T[1, 0], T[0, 0])},
    }
    objs = []
    base = None if directory is None else Path(directory).resolve()
    for o in cell.environment:
        od: dict[str, Any] = {"name": o.name, "type": o.kind}
        for k, v in o.params.items():
            if k == "file":
                f = Path(v).resolve()
                v = str(f.relative_to(base)) if base is not None and f.is_relative_to(base) else str(f)
            od[k] = v
        objs.append(od)
    if objs:
        d["object"] = objs
    d["task"] = [task_to_dict(t, cell.robot) for t in cell.tasks.values()]
    return d


# --------------------------------------------------------------------------------------------------
# dict -> TOML text


def _key(k: str) -> str:
    if not isinstance(k, str) or not k:
        raise CellError(f"cell file keys must be non-empty strings, got {k!r}")
    return k if _BARE.fullmatch(k) else json.dumps(k)


def _value(v: Any, at: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if not math.isfinite(x):
            raise CellError(f"{at} = {x!r}: a cell file holds finite numbers only")
        return repr(x)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # a TOML basic string: the same escapes
    if isinstance(v, Path):
        return json.dumps(str(v), ensure_ascii=False)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_value(x, f"{at}[{i}]") for i, x in enumerate(list(v))) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x, f'{at}.{k}')}" for k, x in v.items()) + " }"
    raise CellError(f"{at} = {v!r}: cannot be written to a cell file ({type(v).__name__})")


def _is_table_list(v: Any) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def _table(lines: list[str], path: str, d: dict, top: bool) -> None:
    """Plain keys first, then sub-tables (``[path.key]`` at the top level, inline below) and arrays of
    tables (``[[path.key]]``)."""
    later = []
    for k, v in d.items():
        if _is_table_list(v) or (top and isinstance(v, dict)):
            later.append((k, v))
        else:
            lines.append(f"{_key(k)} = {_value(v, f'{path}.{k}' if path else k)}")
    for k, v in later:
        sub = f"{path}.{_key(k)}" if path else _key(k)
        if isinstance(v, dict):
            lines += ["", f"[{sub}]"]
            _table(lines, sub, v, False)
        else:
            for item in v:
                lines += ["", f"[[{sub}]]"]
                _table(lines, sub, item, False)


def dumps_cell(data: dict) -> str:
    """The TOML text of a cell-file dict."""
    if not isinstance(data, dict):
        raise CellError(f"a cell is a table, got {type(data).__name__}")
    lines: list[str] = []
    _table(lines, "", data, True)
    text = HEADER + "\n".join(lines) + "\n"
    tomllib.loads(text)  # the emitter's own check: always valid TOML
    return text


def write_cell(spec: Cell | dict, path: str | os.PathLike) -> Path:
    """Write a cell file (a loaded `Cell`, or a dict shaped like the file) to ``path`` atomically; returns
    the path. `jaxplan.cell.load_cell` reads it back to the same cell."""
    path = Path(path)
    data = cell_to_dict(spec, path.parent) if isinstance(spec, Cell) else spec
    text = dumps_cell(data)
    with atomic_write(path, encoding="utf-8") as f:
        f.write(text)
    return path


__all__ = ["HEADER", "cell_to_dict", "dumps_cell", "robot_reference", "task_to_dict", "write_cell"]
