"""Stored cell grids (thesis §4.2.4): the `CellGrid` arrays, written with orbax-checkpoint atomically
(temporary directory + rename) with a JSON manifest and a checksum, read back with synchronous tensorstore
calls (`read_arrays`), and refused on load when they were computed for another robot model.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from jaxplan._files import plain_mode
from jaxplan.errors import GridFileError
from jaxplan.grid.params import GridParams
from jaxplan.robot import Robot
from jaxplan.workspace import WorkspaceSpec

STATUS = ("ok", "unreachable", "approach_failed", "retract_failed", "verify_failed")
OK, UNREACHABLE, APPROACH_FAILED, RETRACT_FAILED, VERIFY_FAILED = range(5)
SOURCE = ("none", "direct", "lift", "ompl", "via_initial", "neighbour")
FORMAT_VERSION = 4
"""4: swept AABBs per piece of every motion; 3: parameters stored nested, model hash of the parsed robot."""


@dataclasses.dataclass(frozen=True)
class CellGrid:
    """A stored grid of pick cells with their approach and retract motions (thesis §4.2.4)."""

    name: str
    spec: WorkspaceSpec
    robot_name: str
    robot_hash: str
    """`Robot.model_hash` of the robot it was computed for."""
    params: dict
    """Creation record: ``grid`` (`GridParams.to_dict`), ``timings``, reachability counts."""
    poses: np.ndarray
    """(M, 4, 4) cell tool poses."""
    q: np.ndarray
    """(M, dof) IK configuration of each cell (zeros when unreachable)."""
    status: np.ndarray
    """(M,) int8 index into `STATUS`."""
    approach: np.ndarray
    """(M, Ta, dof) approach waypoints, initial → cell, padded with the last waypoint."""
    approach_len: np.ndarray
    """(M,) number of real approach waypoints (0 when none)."""
    retract: np.ndarray
    """(M, Tr, dof) retract waypoints, cell → final."""
    retract_len: np.ndarray
    plan_time: np.ndarray
    """(M, 2) seconds spent on approach / retract."""
    path_length: np.ndarray
    """(M, 2) joint-space length [rad] of approach / retract."""
    source: np.ndarray
    """(M, 2) int8 index into `SOURCE`: how each motion was found."""
    aabb: np.ndarray
    """(M, 2, S, 6) swept AABBs of approach / retract (retract with the object), one per piece of S
    (`jaxplan.planning.checker.SEGMENTS`) of its dense samples: the broad phase of every later re-check."""

    def __len__(self) -> int:
        return len(self.status)

    @property
    def ok(self) -> np.ndarray:
        return self.status == OK

    @property
    def grid_params(self) -> GridParams:
        """The `GridParams` the grid was computed with."""
        return GridParams.from_dict(self.params["grid"])

    def counts(self) -> dict[str, int]:
        return {s: int((self.status == i).sum()) for i, s in enumerate(STATUS)}

    # ----------------------------------------------------------------------------------------------
    # Storage: orbax-checkpoint, atomically (temporary directory + rename), JSON manifest beside it.

    def _arrays(self) -> dict[str, np.ndarray]:
        return {f: getattr(self, f) for f in ARRAY_FIELDS}

    def manifest(self) -> dict:
        return {
            "format_version": FORMAT_VERSION,
            "name": self.name,
            "robot": self.robot_name,
            "robot_hash": self.robot_hash,
            "spec": self.spec.to_dict(),
            "params": self.params,
            "cells": len(self),
            "counts": self.counts(),
            "shapes": {k: list(v.shape) for k, v in self._arrays().items()},
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write to ``path`` (a directory) atomically; returns the path. What is there already is replaced only if
        it is a stored grid or an empty directory (`check_replaceable`)."""
        import orbax.checkpoint as ocp

        path = Path(path).resolve()
        check_replaceable(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        if not os.access(path.parent, os.W_OK):
            raise GridFileError(f"grid output directory {str(path.parent)!r} is not writable")
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.tmp-", dir=path.parent))
        try:
            plain_mode(tmp, directory=True)  # (mkdtemp's is owner-only)
            with ocp.StandardCheckpointer() as ckpt:  # closing it ends its background threads
                ckpt.save(tmp / "arrays", self._arrays())
                ckpt.wait_until_finished()
            man = self.manifest()
            man["checksum"] = checksum(self._arrays())
            (tmp / "manifest.json").write_text(json.dumps(man, indent=1))
            old = None
            check_replaceable(path)  # (again: something may have appeared there while the arrays were written)
            if path.exists():
                old = path.with_name(f".{path.name}.old-{os.getpid()}")
                path.rename(old)
            tmp.rename(path)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return path

    @staticmethod
    def load(path: str | os.PathLike, robot: Robot | None = None) -> "CellGrid":
        """Restore a grid; refuses one computed for another robot model (hash) when ``robot`` is given."""
        path = Path(path).resolve()
        mf = path / "manifest.json"
        if not mf.is_file():
            raise GridFileError(f"not a jaxplan grid (no manifest.json): {str(path)!r}")
        try:
            man = json.loads(mf.read_text())
            version = man["format_version"]
        except (json.JSONDecodeError, KeyError, TypeError) as e:
            raise GridFileError(f"corrupt grid manifest {str(mf)!r}: {e}") from None
        if version != FORMAT_VERSION:
            raise GridFileError(f"grid {str(path)!r} has format {version}, this jaxplan reads {FORMAT_VERSION}")
        try:
            name, robot_name, robot_hash, params = man["name"], man["robot"], man["robot_hash"], man["params"]
            spec = WorkspaceSpec.from_dict(man["spec"])
            shapes = man["shapes"]
        except (KeyError, TypeError) as e:
            raise GridFileError(f"corrupt grid manifest {str(mf)!r}: {type(e).__name__}: {e}") from None
        if robot is not None:
            require_robot(robot, robot_name, robot_hash, f"grid {str(path)!r}")
        if not isinstance(shapes, dict) or sorted(shapes) != sorted(ARRAY_FIELDS):
            raise GridFileError(f"corrupt grid manifest {str(mf)!r}: shapes name {sorted(shapes)}, not {sorted(ARRAY_FIELDS)}")
        try:
            arrays = read_arrays(path / "arrays", ARRAY_FIELDS)
        except Exception as e:  # tensorstore raises many kinds for truncated or missing files
            msg = str(e).split(" [tensorstore_spec", 1)[0]  # the long JSON specs after the reason say nothing more
            raise GridFileError(f"corrupt or truncated grid arrays in {str(path)!r}: {type(e).__name__}: {msg}") from None
        for k, a in arrays.items():
            if list(a.shape) != list(shapes[k]):
                raise GridFileError(f"grid {str(path)!r}: array {k!r} has shape {list(a.shape)}, the manifest says "
                                    f"{shapes[k]}: the arrays are corrupt")
        if checksum(arrays) != man.get("checksum"):  # guard: grid checksum
            raise GridFileError(f"grid {str(path)!r} fails its checksum: the arrays are corrupt")
        return CellGrid(name=name, spec=spec, robot_name=robot_name, robot_hash=robot_hash, params=params, **arrays)


def check_replaceable(path: Path) -> None:
    """Raise `GridFileError` unless saving a grid may replace what is at ``path``: nothing, a stored grid (its
    ``manifest.json``) or an empty directory. Never a folder of other files: ``jaxplan grid --out`` given one
    deleted everything in it."""
    if not os.path.lexists(path):
        return
    if path.is_dir() and ((path / "manifest.json").is_file() or not any(path.iterdir())):
        return
    raise GridFileError(f"grid output {str(path)!r} is not a grid directory (no manifest.json) and is not empty: "
                        "it was left untouched; choose a new or empty directory")


def read_arrays(directory: Path, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The arrays orbax wrote to ``directory`` (zarr in OCDBT, as its ``_METADATA`` says), read with
    synchronous tensorstore calls.

    Not ``orbax.checkpoint``'s restore: that gathers every array's read in a fresh asyncio loop and closes
    the loop at the first error while the other reads are still in flight; when they finish, tensorstore's
    threads call into the closed loop, and a corrupt grid's one-line error is followed by a wall of
    ``RuntimeError: Event loop is closed`` tracebacks. Without a loop, an unfinished read just ends.
    """
    import tensorstore as ts

    meta = json.loads((directory / "_METADATA").read_text())
    driver = "zarr3" if meta.get("use_zarr3") else "zarr"

    def kvstore(name: str) -> dict:
        if meta.get("use_ocdbt", True):
            return {"driver": "ocdbt", "base": {"driver": "file", "path": f"{directory}/"}, "path": f"{name}/"}
        return {"driver": "file", "path": f"{directory / name}/"}

    opening = {k: ts.open({"driver": driver, "kvstore": kvstore(k)}, read=True) for k in names}  # all at once
    reading = {k: f.result().read() for k, f in opening.items()}
    return {k: np.asarray(f.result()).astype(_DTYPES[k], copy=False) for k, f in reading.items()}


def require_robot(robot: Robot, stored_name: str, stored_hash: str, what: str) -> None:
    """Raise `GridFileError` unless ``robot`` is the robot model something was stored for (``what`` names it)."""
    if stored_hash != robot.model_hash:  # guard: robot hash
        raise GridFileError(
            f"{what} was computed for robot {stored_name!r} with model hash {stored_hash[:12]}…, not for "
            f"{robot.name!r} ({robot.model_hash[:12]}…): recompute it")


ARRAY_FIELDS = (
    "poses", "q", "status", "approach", "approach_len", "retract", "retract_len", "plan_time", "path_length", "source",
    "aabb",
)
_DTYPES = {
    "poses": np.float32, "q": np.float32, "status": np.int8, "approach": np.float32, "approach_len": np.int32,
    "retract": np.float32, "retract_len": np.int32, "plan_time": np.float32, "path_length": np.float32,
    "source": np.int8, "aabb": np.float32,
}


def checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(np.asarray(arrays[k], _DTYPES[k]))
        h.update(k.encode())
        h.update(a.tobytes())
    return h.hexdigest()


__all__ = ["APPROACH_FAILED", "ARRAY_FIELDS", "FORMAT_VERSION", "OK", "RETRACT_FAILED", "SOURCE", "STATUS", "UNREACHABLE",
           "VERIFY_FAILED", "CellGrid", "check_replaceable", "checksum", "read_arrays", "require_robot"]
