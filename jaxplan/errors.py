"""The exceptions jaxplan raises for bad input.

Every error a user can cause by what they pass in (a file, a field, a value, an array) is a
`JaxplanError`; it subclasses `ValueError` so ``except ValueError`` keeps working. A `ValueError` that is
*not* a `JaxplanError` is a programming error, and the command-line entry points let it show its
traceback instead of turning it into a one-line message (`jaxplan.cli.run`).
"""

from __future__ import annotations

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


__all__ = [
    "CellError",
    "GridFileError",
    "InvalidInput",
    "JaxplanError",
    "RobotDescriptionError",
    "SceneError",
    "WorkspaceError",
    "field_error",
    "where",
]
