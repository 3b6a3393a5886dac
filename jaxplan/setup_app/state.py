"""The cell being edited, as plain data (no GUI, no JAX): `CellDraft` with one `TaskDraft` and its
`RegionDraft`s, convertible to and from the dict of a cell file (`jaxplan.cell_file`).

A draft holds whatever the user typed; it is checked only by loading it through the library
(`jaxplan.setup_app.validate`), so the GUI shows exactly the errors `jaxplan.load_cell` raises. `OutputDir`
is the one place that turns names into paths, and it refuses any path outside the chosen output directory.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
from pathlib import Path
from typing import Any

from jaxplan.errors import InvalidInput

SHAPES = ("box", "cylinder", "sphere")


@dataclasses.dataclass
class RegionDraft:
    """One pick region (the fields of `jaxplan.workspace.Region`, as lists)."""

    name: str = "region0"
    shape: str = "box"
    min: list[float] = dataclasses.field(default_factory=lambda: [0.3, -0.8, 0.2])
    """Lower corner [m] (box; cylinder z range)."""
    max: list[float] = dataclasses.field(default_factory=lambda: [0.6, -0.5, 0.4])
    """Upper corner [m]."""
    center: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Centre of a cylinder (x, y) or sphere [m]."""
    radius: float = 0.0
    """Radius of a cylinder or sphere [m]."""

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"name": self.name, "shape": self.shape}
        if self.shape in ("box", "cylinder"):
            d["min"], d["max"] = list(self.min), list(self.max)
        if self.shape in ("cylinder", "sphere"):
            d["center"], d["radius"] = list(self.center), self.radius
        return d

    @staticmethod
    def from_dict(d: dict) -> "RegionDraft":
        r = RegionDraft(name=str(d.get("name", "region0")), shape=str(d.get("shape", "box")))
        for k in ("min", "max", "center"):
            if k in d:
                setattr(r, k, [float(x) for x in d[k]])
        r.radius = float(d.get("radius", 0.0))
        if r.shape != "box" and "min" not in d and "center" in d:  # a sphere: the bounds around it
            r.min = [c - r.radius for c in r.center]
            r.max = [c + r.radius for c in r.center]
        return r

    def bounds(self) -> tuple[list[float], list[float]]:
        """The axis-aligned bounding box ``(lo, hi)`` (as `Region.bounds`), for drawing."""
        if self.shape == "box":
            return list(self.min), list(self.max)
        c, r = self.center, self.radius
        zlo, zhi = (self.min[2], self.max[2]) if self.shape == "cylinder" else (c[2] - r, c[2] + r)
        return [c[0] - r, c[1] - r, zlo], [c[0] + r, c[1] + r, zhi]


@dataclasses.dataclass
class TaskDraft:
    """The task being edited (the fields of a cell file's ``[[task]]``)."""

    name: str = "pick"
    regions: list[RegionDraft] = dataclasses.field(default_factory=lambda: [RegionDraft()])
    step_xy: float = 0.07
    step_z: float = 0.14
    yaw_samples: int = 2
    yaw_offset: float = 0.0
    symmetry: int = 2
    object_diameter: float = 0.10
    object_height: float = 0.10
    approach_gap: float = 0.05
    storage_half: float = 0.15
    initial: list[float] | None = None
    """Joint values [rad]; None: the robot's own initial configuration."""
    final: list[float] | None = None
    restrictions: dict[str, list[float]] = dataclasses.field(default_factory=dict)
    """Joint name → [lower, upper] [rad]; joints not named keep the robot's own restriction."""

    def to_dict(self) -> dict:
        d: dict[str, Any] = {
            "name": self.name, "step_xy": self.step_xy, "step_z": self.step_z, "yaw_samples": self.yaw_samples,
            "yaw_offset": self.yaw_offset, "symmetry": self.symmetry,
            "object": {"diameter": self.object_diameter, "height": self.object_height},
            "approach_gap": self.approach_gap, "storage_half": self.storage_half,
        }
        if self.initial is not None:
            d["initial"] = [float(v) for v in self.initial]
        if self.final is not None:
            d["final"] = [float(v) for v in self.final]
        if self.restrictions:
            d["restrictions"] = {k: [float(a), float(b)] for k, (a, b) in self.restrictions.items()}
        d["region"] = [r.to_dict() for r in self.regions]
        return d

    @staticmethod
    def from_dict(d: dict) -> "TaskDraft":
        obj = d.get("object", {})
        t = TaskDraft(name=str(d["name"]), regions=[RegionDraft.from_dict(r) for r in d.get("region", [])])
        for k in ("step_xy", "step_z", "yaw_offset", "approach_gap", "storage_half"):
            if k in d:
                setattr(t, k, float(d[k]))
        for k in ("yaw_samples", "symmetry"):
            if k in d:
                setattr(t, k, int(d[k]))
        t.object_diameter = float(obj.get("diameter", t.object_diameter))
        t.object_height = float(obj.get("height", t.object_height))
        t.initial = None if "initial" not in d else [float(v) for v in d["initial"]]
        t.final = None if "final" not in d else [float(v) for v in d["final"]]
        t.restrictions = {k: [float(v[0]), float(v[1])] for k, v in d.get("restrictions", {}).items()}
        return t


@dataclasses.dataclass
class CellDraft:
    """The work cell being edited: robot, mount, fixed environment, the task being edited, and the cell's
    other tasks (kept as they were, written back unchanged)."""

    name: str = "my_cell"
    robot: str = "ur10"
    """A shipped robot name, or the path of a robot directory / ``robot.toml``."""
    mount_xyz: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    mount_yaw: float = 0.0
    objects: list[dict] = dataclasses.field(default_factory=list)
    """The fixed environment, as the cell file's ``[[object]]`` tables (mesh files as absolute paths)."""
    task: TaskDraft = dataclasses.field(default_factory=TaskDraft)
    other_tasks: list[dict] = dataclasses.field(default_factory=list)
    mesh_pitch: float | None = None

    def to_dict(self) -> dict:
        """The cell-file dict (`jaxplan.cell_file.write_cell` writes it)."""
        d: dict[str, Any] = {"name": self.name, "robot": self.robot,
                             "mount": {"xyz": [float(v) for v in self.mount_xyz], "yaw": float(self.mount_yaw)}}
        if self.mesh_pitch is not None:
            d["mesh_pitch"] = self.mesh_pitch
        if self.objects:
            d["object"] = copy.deepcopy(self.objects)
        d["task"] = [self.task.to_dict()] + copy.deepcopy(self.other_tasks)
        return d

    @staticmethod
    def from_dict(d: dict, task: str | None = None) -> "CellDraft":
        """A draft of a cell-file dict (`jaxplan.cell_file.cell_to_dict`), editing ``task`` (default: the first)."""
        tasks = list(d.get("task", []))
        names = [t.get("name") for t in tasks]
        if not tasks:
            raise InvalidInput("the cell has no task to edit")
        if task is not None and task not in names:
            raise InvalidInput(f"unknown task {task!r}; the cell's tasks are {names}")
        k = 0 if task is None else names.index(task)
        m = d.get("mount", {})
        return CellDraft(name=str(d["name"]), robot=str(d["robot"]),
                         mount_xyz=[float(v) for v in m.get("xyz", [0.0, 0.0, 0.0])],
                         mount_yaw=float(m.get("yaw", 0.0)), objects=copy.deepcopy(list(d.get("object", []))),
                         task=TaskDraft.from_dict(tasks[k]), other_tasks=copy.deepcopy(tasks[:k] + tasks[k + 1:]),
                         mesh_pitch=d.get("mesh_pitch"))

    def copy(self) -> "CellDraft":
        return copy.deepcopy(self)


def parse_numbers(text: str, n: int, what: str) -> list[float]:
    """``"a, b, c"`` or ``"[a, b, c]"`` → ``n`` finite floats; `InvalidInput` naming ``what`` otherwise."""
    s = text.strip().removeprefix("[").removesuffix("]")
    try:
        v = [float(x) for x in s.replace(",", " ").split()]
    except ValueError:
        raise InvalidInput(f"{what} = {text!r}: expected {n} numbers") from None
    if len(v) != n or not all(math.isfinite(x) for x in v):
        raise InvalidInput(f"{what} = {text!r}: expected {n} finite numbers")
    return v


class OutputDir:
    """The output directory: every file the app writes goes through `path`, which refuses paths outside it."""

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root).expanduser().resolve()

    def path(self, rel: str | os.PathLike) -> Path:
        """``root / rel`` resolved; `InvalidInput` if it leaves the output directory."""
        s = str(rel).strip()
        if not s:
            raise InvalidInput("an output file name is required")
        p = (self.root / s).resolve()
        if not p.is_relative_to(self.root) or p == self.root:
            raise InvalidInput(f"output path {s!r} is outside the output directory {str(self.root)!r}: "
                               "the set-up writes only there")
        return p

    def ensure(self) -> Path:
        """Create the output directory (and nothing else); `InvalidInput` if it cannot be written."""
        self.root.mkdir(parents=True, exist_ok=True)
        if not os.access(self.root, os.W_OK):
            raise InvalidInput(f"output directory {str(self.root)!r} is not writable")
        return self.root


__all__ = ["SHAPES", "CellDraft", "OutputDir", "RegionDraft", "TaskDraft", "parse_numbers"]
