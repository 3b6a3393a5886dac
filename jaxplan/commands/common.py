"""What the jobs of `jaxplan.commands` share (not a job itself; not in `COMMANDS`).

- Flag types checked while the command line is parsed (`integer`, `number`): a value out of range is one line
  ``error: --flag value: must be …`` on stderr and exit 2, before any work (as argparse's own type errors).
- `plain_warnings`: jaxplan's own warnings (e.g. `jaxplan.cell.CellWarning`) as one line ``warning: …``.
- `check_output`: an output path refused before any work (an existing directory for a file, a parent that is a
  file or not writable), not with a traceback when the writer fails at the end.
- `load_grid`: a stored grid and its robot (by default the one named in the grid's manifest).
- `select_tasks`: a cell narrowed to the tasks of ``--task``, with a hint when a task's grid is missing.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import tyro

if TYPE_CHECKING:
    from jaxplan.cell import Cell
    from jaxplan.grid import CellGrid
    from jaxplan.robot import Robot


# ------------------------------------------------------------------------------------------ flag types


def bad_flag(flag: str, value: str, problem: str) -> NoReturn:
    """A usage error found while parsing: ``error: <flag> <value>: <problem>`` on stderr, exit 2."""
    print(f"error: {flag} {value}: {problem}", file=sys.stderr, flush=True)
    sys.exit(2)


def integer(flag: str, minimum: int = 0, maximum: int | None = None) -> tyro.constructors.PrimitiveConstructorSpec:
    """The tyro type of an integer flag ``flag`` (``"--picks"``) in ``minimum..maximum``, checked while parsing:
    ``Annotated[int, integer("--picks", 1)]``."""
    want = f"an integer >= {minimum}" if maximum is None else f"an integer in {minimum}..{maximum}"

    def ok(v: object) -> bool:
        return (isinstance(v, int) and not isinstance(v, bool) and v >= minimum
                and (maximum is None or v <= maximum))

    return tyro.constructors.PrimitiveConstructorSpec(
        nargs=1, metavar=f"INT>={minimum}" if maximum is None else f"INT:{minimum}..{maximum}",
        instance_from_str=_parser(flag, int, ok, want), is_instance=ok, str_from_instance=lambda v: [str(v)])


def number(flag: str, minimum: float = 0.0, *, inclusive: bool = False,
           optional: bool = False) -> tyro.constructors.PrimitiveConstructorSpec:
    """The tyro type of a finite float flag above ``minimum`` (or at it, ``inclusive``), checked while parsing;
    ``optional``: also ``None`` (the type ``float | None``)."""
    op = ">=" if inclusive else ">"
    want = f"a finite number {op} {minimum:g}"

    def ok(v: object) -> bool:
        if v is None:
            return optional
        return (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                and (v >= minimum if inclusive else v > minimum))

    def convert(s: str) -> float | None:
        return None if optional and s == "None" else float(s)

    return tyro.constructors.PrimitiveConstructorSpec(
        nargs=1, metavar=f"FLOAT{op}{minimum:g}", instance_from_str=_parser(flag, convert, ok, want), is_instance=ok,
        str_from_instance=lambda v: [str(v)])


def _parser(flag: str, convert: Callable[[str], object], ok: Callable[[object], bool], want: str):
    """tyro's ``instance_from_str`` of a checked flag: ``convert`` the one string, `bad_flag` unless ``ok``."""

    def parse(strings: list[str]):
        (s,) = strings
        try:
            v = convert(s)
        except ValueError:
            bad_flag(flag, s, f"must be {want}")
        if not ok(v):
            bad_flag(flag, s, f"must be {want}")
        return v

    return parse


# ------------------------------------------------------------------------------------------ warnings


@contextlib.contextmanager
def plain_warnings() -> Iterator[None]:
    """While the block (or the decorated function) runs, a warning of a jaxplan category prints as one line
    ``warning: <message>`` on stderr, without the source line; other warnings print as before."""
    shown = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if getattr(category, "__module__", "").split(".")[0] == "jaxplan":
            print(f"warning: {message}", file=file or sys.stderr, flush=True)
        else:
            shown(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = shown


# ------------------------------------------------------------------------------------------ output paths


def check_output(path: Path, flag: str, directory: bool = False) -> None:
    """Refuse, before any work, an output ``path`` (the value of ``flag``) its writer would fail on only at the
    end, with a traceback: for a file an existing directory, for a ``directory`` an existing file; an ancestor
    that is a file; a nearest existing ancestor that is not writable. Missing parents are fine: the writers
    create them (`jaxplan._files.atomic_path`, `jaxplan.grid.CellGrid.save`). `InvalidInput` naming both."""
    from jaxplan.errors import InvalidInput

    p = Path(path)
    if not directory and p.is_dir():
        raise InvalidInput(f"{flag} {str(p)!r} is a directory: give the path of a file to write")
    if directory and p.exists() and not p.is_dir():
        raise InvalidInput(f"{flag} {str(p)!r} is a file: give a directory")
    parent = p.absolute().parent
    while not parent.exists():  # the writer creates the missing ones below the nearest existing ancestor
        parent = parent.parent
    if not parent.is_dir():
        raise InvalidInput(f"{flag} {str(p)!r}: {str(parent)!r} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InvalidInput(f"{flag} {str(p)!r}: directory {str(parent)!r} is not writable")


# ------------------------------------------------------------------------------------------ stored grids


def load_grid(path: Path, robot: str | None = None) -> tuple[Robot, CellGrid]:
    """The stored grid at ``path`` and its robot: ``robot`` (a ``--robot`` value) or, when None, the robot named
    in the grid's manifest. A ``--robot`` naming another robot than the grid's is an error that names the
    grid's; the same robot with another model (changed files) is `jaxplan.grid.store.require_robot`'s error."""
    import jaxplan
    from jaxplan.errors import GridFileError
    from jaxplan.grid import CellGrid
    from jaxplan.grid.store import require_robot

    grid = CellGrid.load(path)  # manifest, format and checksum checked; the robot below
    model = jaxplan.load_robot(robot if robot is not None else grid.robot_name)
    if robot is not None and model.name != grid.robot_name and model.model_hash != grid.robot_hash:
        given = "" if robot == model.name else f" (--robot {robot})"
        raise GridFileError(f"grid {str(path)!r} was computed for robot {grid.robot_name!r}, not for {model.name!r}"
                            f"{given}: pass --robot {grid.robot_name}, or leave --robot out (the grid names its robot)")
    require_robot(model, grid.robot_name, grid.robot_hash, f"grid {str(path)!r}")
    return model, grid


# ------------------------------------------------------------------------------------------ cells and tasks


def select_tasks(cell: Cell, tasks: Sequence[str], grids: Path | None = None) -> Cell:
    """``cell`` with only the tasks named in ``tasks`` (a ``--task`` list, in its order; empty: every task). An
    unknown name is the cell's `CellError` listing its tasks. With ``grids`` (the directory of the task grids)
    and every task: a task without a grid, while others have one, is an error that says how to compute it or to
    name the computed ones with ``--task``."""
    from jaxplan.errors import GridFileError
    from jaxplan.grid.cells import grid_command, task_grid_path

    if tasks:
        return dataclasses.replace(cell, tasks={cell.task(n).name: cell.task(n) for n in tasks})
    if grids is not None:
        have = [n for n in cell.tasks if (task_grid_path(grids, cell, n) / "manifest.json").is_file()]
        missing = [n for n in cell.tasks if n not in have]
        if have and missing:
            raise GridFileError(
                f"no grid for task{'s' if len(missing) > 1 else ''} {', '.join(map(repr, missing))} of cell "
                f"{cell.name!r} under {str(grids)!r}: compute "
                + " and ".join(f"`{grid_command(cell, grids, n)}`" for n in missing)
                + ", or use the computed ones only: " + " ".join(f"--task {n}" for n in have))
    return cell


__all__ = ["bad_flag", "check_output", "integer", "load_grid", "number", "plain_warnings", "select_tasks"]
