"""The exceptions jaxplan raises for bad input.

Every error a user can cause by what they pass in (a file, a field, a value, an array) is a
`JaxplanError`; it subclasses `ValueError` so ``except ValueError`` keeps working. A `ValueError` that is
*not* a `JaxplanError` is a programming error, and the command-line entry points let it show its
traceback instead of turning it into a one-line message (`jaxplan.cli.run`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any


class JaxplanError(ValueError):
    """Root of the input errors: the message names the file, the field and the value where there is one."""


class RobotDescriptionError(JaxplanError):
    """A robot description (``robot.toml``, URDF, ``spheres.toml``, end effector) is missing or malformed."""


class WorkspaceError(JaxplanError):
    """A pick workspace (region, steps, yaws) is malformed or empty."""


class CellError(JaxplanError):
    """A work-cell file (environment, tasks) is malformed, or names something that does not exist."""


class SceneError(JaxplanError):
    """Obstacle primitives are malformed, or do not fit the scene's capacity."""


class GridFileError(JaxplanError):
    """A stored grid is missing, corrupt, or was computed for another robot, cell or task."""


class InvalidInput(JaxplanError):
    """An array passed to a public function has the wrong shape, is not finite, or is out of range."""


def where(path: str | Path | None, field: str | None = None) -> str:
    """``"'file': field"`` for error messages (either part may be missing)."""
    parts = []
    if path is not None:
        parts.append(repr(str(path)))
    if field:
        parts.append(field)
    return ": ".join(parts)


def field_error(cls: type[JaxplanError], path: str | Path | None, field: str, value: Any, problem: str) -> JaxplanError:
    """``cls("'file': field = value: problem")``."""
    return cls(f"{where(path, field)} = {value!r}: {problem}")


def is_number(value: Any) -> bool:
    """True for a finite ``int`` or ``float``: a TOML number. A boolean (an ``int`` to Python), a numeric string, NaN
    and ±inf are not numbers."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _not_a_number(value: Any) -> str | None:
    """Why ``value`` is not a finite number (a TOML integer or float), or None if it is one."""
    if isinstance(value, bool):
        return "expected a number, not a boolean"
    if isinstance(value, str):
        return "expected a number, not a string (write it without quotes)"
    if not isinstance(value, (int, float)):
        return "expected a number"
    if not math.isfinite(value):
        return "expected a finite number"
    return None


def finite_number(cls: type[JaxplanError], at: str, value: Any) -> float:
    """``value`` as a float if it is a finite int or float (never a bool or a numeric string), else ``cls("<at> =
    value: ...")``; ``at`` names the file and the field (`where`). The one number check of the file loaders."""
    problem = _not_a_number(value)
    if problem is not None:
        raise cls(f"{at} = {value!r}: {problem}")
    return float(value)


def finite_numbers(cls: type[JaxplanError], at: str, value: Any, n: int | None = None) -> list[float]:
    """``value`` (an array of ``n`` entries, any length if None) as floats, each checked by `finite_number`
    (the message names the bad entry ``at[i]``); ``cls`` if it is not an array or has another length. A NumPy
    array (a loader's default value) is read as its list of entries."""
    items = value.tolist() if getattr(value, "ndim", 0) == 1 else value
    if not isinstance(items, (list, tuple)):
        raise cls(f"{at} = {value!r}: expected {'an array of' if n is None else n} numbers")
    if n is not None and len(items) != n:
        raise cls(f"{at} = {value!r}: expected {n} numbers, got {len(items)}")
    return [finite_number(cls, f"{at}[{i}]", x) for i, x in enumerate(items)]


__all__ = [
    "CellError",
    "GridFileError",
    "InvalidInput",
    "JaxplanError",
    "RobotDescriptionError",
    "SceneError",
    "WorkspaceError",
    "field_error",
    "finite_number",
    "finite_numbers",
    "is_number",
    "where",
]
