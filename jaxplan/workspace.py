"""The pick workspace and its grid of gripper-down tool poses (thesis §4.2.2).

Positions are sampled on a regular lattice (horizontal step, vertical step) inside a box, a vertical
cylinder or a sphere; orientations are gripper-down (tool z = world −z, roll and pitch locked) with
``yaw_samples`` yaws spread over one period of the gripper's symmetry (a parallel gripper grasps the same at
yaw and yaw + π, so by default [0, π)).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Literal

import numpy as np

from jaxplan._toml import read_toml
from jaxplan.errors import WorkspaceError, finite_number, finite_numbers, is_number

Shape = Literal["box", "cylinder", "sphere"]

# Tool orientation with yaw 0: tool x = world x, tool z = world −z.
R_DOWN = np.diag([1.0, -1.0, -1.0])

FRAMES = ("base_link",)
"""The frames a workspace's coordinates may be given in: the planner's world frame, the robot's root link
(``robots/README.md``: the root link is ``base_link``). A work cell's task regions are in the cell frame, where the
cell mounts the robot (`jaxplan.description.mount`); a cell file's tasks name no frame."""


MAX_POSES = 2_000_000
"""Most poses (positions of a region's bounding lattice × yaws) one region may have. A sane grid is far smaller (the
UR10 default: 2,880; the README's dense grid: about 45,000); more is nearly always a units slip (millimetres with
steps in metres) and would exhaust memory while the lattice is built."""

MAX_COORDINATE = 20.0
"""Largest coordinate a region may reach [m]: a robot cell is a few metres; beyond this the numbers are millimetres."""

SHAPE_FIELDS: dict[str, dict[str, tuple[int, ...]]] = {
    "box": {"min": (0, 1, 2), "max": (0, 1, 2)},
    "cylinder": {"center": (0, 1), "radius": (), "min": (2,), "max": (2,)},
    "sphere": {"center": (0, 1, 2), "radius": ()},
}
"""Per shape, the `Region` fields that define it, with the components it uses (``()``: the radius, a number). A
region table in a file must give all of them (`missing_region_field`); the others are unused."""

_NEEDS = {"box": "min and max", "cylinder": "center, radius, and min and max for its z range",
          "sphere": "center and radius"}


def missing_region_field(table: dict) -> tuple[str, str] | None:
    """The first field a region table (of a file) lacks for its shape, with a hint naming what the shape needs; None
    when complete or when the shape is unknown (`Region` reports that). Files must not fall back on `Region`'s
    defaults, which would silently place the region somewhere else."""
    shape = table.get("shape", "box")
    if not isinstance(shape, str) or shape not in SHAPE_FIELDS:
        return None
    for f in SHAPE_FIELDS[shape]:
        if f not in table:
            default = "" if "shape" in table else "; shape defaults to box"
            return f, f"a {shape} region needs {_NEEDS[shape]}{default}"
    return None


def unused_region_field(table: dict) -> tuple[str, str] | None:
    """The first field a region table (of a file) gives that its shape does not use, with a hint; None when there is
    none or the shape is unknown. A box's ``radius`` says the user meant a cylinder or a sphere and forgot ``shape``:
    loading it as a box would grid another region without a word. (Stored manifests hold every field: files only.)"""
    shape = table.get("shape", "box")
    if not isinstance(shape, str) or shape not in SHAPE_FIELDS:
        return None
    for f in ("min", "max", "center", "radius"):
        if f in table and f not in SHAPE_FIELDS[shape]:
            default = "" if "shape" in table else "; shape defaults to box"
            return f, f"a {shape} region uses only {_NEEDS[shape]}{default}"
    return None


_SINGLE_REGION_KEYS = ("shape", "min", "max", "center", "radius")
"""A workspace file's top-level keys that describe its single region (without ``[[region]]`` tables)."""


def region_table_problem(table: dict, at: str = "", unused: bool = True) -> str | None:
    """What is wrong with a region table, as ``"<at><field>: missing (...)"`` or ``"<at><field> = <value>:
    unused (...)"`` (`missing_region_field`, then with ``unused`` `unused_region_field`); None when it gives exactly
    its shape's fields. The one wording of workspace files, cell files and stored manifests (which hold every
    field: ``unused=False``)."""
    miss = missing_region_field(table)
    if miss:
        return f"{at}{miss[0]}: missing ({miss[1]})"
    bad = unused_region_field(table) if unused else None
    if bad:
        return f"{at}{bad[0]} = {table[bad[0]]!r}: unused ({bad[1]})"
    return None


def _check_file_regions(data: dict) -> None:
    """A workspace file's regions give exactly their shapes' fields: the ``[[region]]`` tables, or else the top-level
    single region when the file gives any of its keys (a file that gives none keeps the default region)."""
    tables = data.get("regions") or data.get("region")
    if tables:
        for f in _SINGLE_REGION_KEYS:
            if f in data:
                raise WorkspaceError(f"{f} = {data[f]!r}: unused (the file has [[region]] tables; the top-level "
                                     "single-region fields apply only without them)")
        for i, r in enumerate(tables if isinstance(tables, list) else ()):
            if isinstance(r, dict) and not set(r) - REGION_KEYS:  # other tables: reported by from_dict
                problem = region_table_problem(r, f"region[{i}].")
                if problem:
                    raise WorkspaceError(problem)
    elif any(f in data for f in _SINGLE_REGION_KEYS):
        problem = region_table_problem(data)
        if problem:
            raise WorkspaceError(problem)


def _vec3(owner: str, f: str, v) -> None:
    if not isinstance(v, (tuple, list)) or len(v) != 3 or not all(is_number(x) for x in v):
        raise WorkspaceError(f"{owner}: {f} must be 3 finite numbers, got {v!r}")


@dataclasses.dataclass(frozen=True)
class Region:
    """One pick region: a box, a vertical cylinder or a sphere."""

    name: str = "region"
    shape: Shape = "box"
    """``box`` (min/max), ``cylinder`` (vertical: centre xy + radius, z from min/max) or ``sphere``."""
    min: tuple[float, float, float] = (0.2, -1.0, 0.0)
    """Lower corner [m] (box; cylinder z range)."""
    max: tuple[float, float, float] = (0.9, -0.3, 0.6)
    """Upper corner [m]."""
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Centre of a cylinder (x, y used) or sphere [m]."""
    radius: float = 0.0
    """Radius of a cylinder or sphere [m]."""

    def __post_init__(self) -> None:
        owner = f"region {self.name!r}"
        for f in ("min", "max", "center"):
            _vec3(owner, f, getattr(self, f))
        if self.shape not in ("box", "cylinder", "sphere"):
            raise WorkspaceError(f"{owner}: unknown shape {self.shape!r} (box, cylinder, sphere)")
        for f, comps in SHAPE_FIELDS[self.shape].items():  # a radius that is no number: reported below
            v = getattr(self, f)
            far = [v[i] for i in comps] if comps else [v] if is_number(v) else []
            if any(abs(x) > MAX_COORDINATE for x in far):
                raise WorkspaceError(f"{owner}: {f} = {v!r}: beyond {MAX_COORDINATE:g} m, too far for a robot cell "
                                     "(coordinates are in metres, not millimetres)")
        for i, ax in enumerate("xyz"):
            if (self.shape == "box" or (self.shape == "cylinder" and i == 2)) and self.min[i] > self.max[i]:
                raise WorkspaceError(f"{owner}: min {ax} = {self.min[i]} > max {ax} = {self.max[i]}")
        if self.shape != "box" and not (is_number(self.radius) and self.radius > 0):
            raise WorkspaceError(f"{owner}: a {self.shape} needs radius > 0, got {self.radius}")

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The region's axis-aligned bounding box ``(lo, hi)``."""
        lo, hi = np.asarray(self.min, float), np.asarray(self.max, float)
        if self.shape != "box":
            c, r = np.asarray(self.center, float), self.radius
            lo = np.array([c[0] - r, c[1] - r, lo[2] if self.shape == "cylinder" else c[2] - r])
            hi = np.array([c[0] + r, c[1] + r, hi[2] if self.shape == "cylinder" else c[2] + r])
        return lo, hi

    def contains(self, p: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """``(N,)``: points ``(N, 3)`` inside the region."""
        P = np.atleast_2d(np.asarray(p, float))
        lo, hi = self.bounds()
        inside = np.all((P >= lo - tol) & (P <= hi + tol), axis=1)
        if self.shape == "cylinder":
            inside &= np.hypot(P[:, 0] - self.center[0], P[:, 1] - self.center[1]) <= self.radius + tol
        elif self.shape == "sphere":
            inside &= np.linalg.norm(P - np.asarray(self.center), axis=1) <= self.radius + tol
        return inside

    def lattice_size(self, step_xy: float, step_z: float) -> float:
        """Positions of the region's bounding-box lattice (those `positions` builds before keeping the inside ones),
        from the bounds and steps alone; ``inf`` if too many to count."""
        lo, hi = self.bounds()
        n = 1.0
        for i in range(3):
            k = float(hi[i] - lo[i]) / (step_xy if i < 2 else step_z) + 1e-9  # Python floats: inf, no warning
            n *= math.floor(k) + 1 if math.isfinite(k) else math.inf
        return n

    def positions(self, step_xy: float, step_z: float) -> np.ndarray:
        """Lattice positions inside the region, ``(N, 3)``, z-major then y then x, from its low corner."""
        lo, hi = self.bounds()
        axes = [_axis(lo[i], hi[i], step_xy if i < 2 else step_z) for i in range(3)]
        z, y, x = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
        P = np.stack([x.ravel(), y.ravel(), z.ravel()], -1)
        return P[self.contains(P)]


REGION_KEYS = frozenset(f.name for f in dataclasses.fields(Region))
"""The fields a region table may give (`Region`'s)."""


@dataclasses.dataclass(frozen=True)
class WorkspaceSpec:
    """Where the pick poses lie (one or more regions) and how densely they are sampled."""

    name: str = "workspace"
    """Grid name (also the default output directory under ``grids/``)."""
    frame: str = "base_link"
    """Reference frame of the coordinates: ``base_link``, the robot's root link, the planner's world frame (the only
    value, `FRAMES`). A work cell's tasks are in the cell frame, where the cell mounts the robot; they name no frame."""
    shape: Shape = "box"
    """The single region's shape when ``regions`` is empty (``box``, ``cylinder``, ``sphere``)."""
    min: tuple[float, float, float] = (0.2, -1.0, 0.0)
    """The single region's lower corner [m] (box; cylinder z range)."""
    max: tuple[float, float, float] = (0.9, -0.3, 0.6)
    """The single region's upper corner [m]."""
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Centre of a single cylinder (x, y used) or sphere region [m]."""
    radius: float = 0.0
    """Radius of a single cylinder or sphere region [m]."""
    regions: tuple[Region, ...] = ()
    """Several named regions (a work cell's task); when given, the single-region fields above are unused."""
    step_xy: float = 0.07
    """Horizontal sampling step [m] (thesis: 7 cm)."""
    step_z: float = 0.14
    """Vertical sampling step [m] (thesis: 14 cm)."""
    yaw_samples: int = 2
    """Yaws per position, spread over one symmetry period (thesis: 2)."""
    yaw_offset: float = 0.0
    """First yaw [rad]."""
    symmetry: int = 2
    """How often the gripper grasps the same per turn about the tool axis: 2 for a parallel gripper (yaw and
    yaw + π), 1 for none, 0 for any yaw (a suction cup). Yaw samples span one period, 2π / symmetry."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise `WorkspaceError` naming the first bad field."""
        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise WorkspaceError(f"workspace name must be non-empty without '/', got {self.name!r}")
        if self.frame not in FRAMES:
            raise WorkspaceError(f"workspace {self.name!r}: frame = {self.frame!r}: unknown frame; allowed "
                                 f"{list(FRAMES)} (the robot's root link, in which the planner works; a work cell's "
                                 "task regions are in the cell frame and name no frame)")
        if not self.regions:
            Region(self.name, self.shape, tuple(self.min), tuple(self.max), tuple(self.center), self.radius)
        elif not all(isinstance(r, Region) for r in self.regions):
            raise WorkspaceError(f"workspace {self.name!r}: regions must be Region objects")
        for f in ("step_xy", "step_z"):
            v = getattr(self, f)
            if not (is_number(v) and v > 0):
                raise WorkspaceError(f"workspace {self.name!r}: {f} must be > 0, got {v!r}")
        if not (isinstance(self.yaw_samples, int) and not isinstance(self.yaw_samples, bool) and self.yaw_samples >= 1):
            raise WorkspaceError(f"workspace {self.name!r}: yaw_samples must be an integer >= 1, got {self.yaw_samples!r}")
        if not (isinstance(self.symmetry, int) and not isinstance(self.symmetry, bool) and self.symmetry >= 0):
            raise WorkspaceError(f"workspace {self.name!r}: symmetry must be an integer >= 0, got {self.symmetry!r}")
        if not is_number(self.yaw_offset):
            raise WorkspaceError(f"workspace {self.name!r}: yaw_offset must be a finite number, got {self.yaw_offset!r}")
        for f in ("step_xy", "step_z"):
            v = getattr(self, f)
            if v > MAX_COORDINATE:
                raise WorkspaceError(f"workspace {self.name!r}: {f} = {v!r}: more than {MAX_COORDINATE:g} m "
                                     "(steps are in metres, not millimetres)")
        for r in self.region_list():  # before any lattice is built: a units slip would exhaust memory there
            n = r.lattice_size(self.step_xy, self.step_z) * self.yaw_samples
            if n > MAX_POSES:
                lo, hi = r.bounds()
                raise WorkspaceError(
                    f"workspace {self.name!r}: region {r.name!r} spans {_fmt(lo)} to {_fmt(hi)} "
                    f"(extent {_fmt(hi - lo)}) with step_xy = {self.step_xy!r}, step_z = {self.step_z!r} and "
                    f"{self.yaw_samples} yaws: {n:,.0f} poses, more than MAX_POSES = {MAX_POSES:,} "
                    "(coordinates and steps are in metres: a step or the bounds in other units?)")

    def region_list(self) -> tuple[Region, ...]:
        """The regions (the single-region fields as one region when ``regions`` is empty)."""
        if self.regions:
            return self.regions
        return (Region(self.name, self.shape, tuple(self.min), tuple(self.max), tuple(self.center), self.radius),)

    @staticmethod
    def from_toml(path: str | Path) -> "WorkspaceSpec":
        """Load from a TOML file whose keys are the field names (lists for the 3-vectors), with optional
        ``[[region]]`` tables."""
        p = Path(path)
        data = read_toml(p, "workspace", WorkspaceError)
        data = data.get("workspace", data)
        known = {f.name for f in dataclasses.fields(WorkspaceSpec)} | {"region"}
        unknown = set(data) - known
        if unknown:
            raise WorkspaceError(f"workspace file {str(p)!r}: unknown keys {sorted(unknown)}; known {sorted(known)}")
        try:
            _check_file_regions(data)
            return WorkspaceSpec.from_dict(data)
        except WorkspaceError as e:
            raise WorkspaceError(f"workspace file {str(p)!r}: {e}") from None

    @staticmethod
    def from_dict(data: dict) -> "WorkspaceSpec":
        """From a plain dict (TOML table, stored manifest); 3-vectors may be lists."""
        data = dict(data)

        def vec(d: dict, at: str = "") -> dict:
            """Type checks of a TOML table's numbers (no booleans, no numeric strings); ranges: `validate`."""
            for k in ("min", "max", "center"):
                if k in d:
                    d[k] = tuple(finite_numbers(WorkspaceError, at + k, d[k], 3))
            for k in ("radius", "step_xy", "step_z", "yaw_offset"):
                if k in d:
                    finite_number(WorkspaceError, at + k, d[k])
            return d

        regions = data.pop("regions", None) or data.pop("region", None) or ()
        out = []
        for i, r in enumerate(regions):
            if not isinstance(r, dict) or set(r) - REGION_KEYS:
                raise WorkspaceError(f"region #{i} = {r!r}: keys must be among {sorted(REGION_KEYS)}")
            problem = region_table_problem(r, f"region[{i}].", unused=False)  # a stored manifest holds every field
            if problem:
                raise WorkspaceError(problem)
            out.append(Region(**vec(dict(r), f"region[{i}].")))
        return WorkspaceSpec(**vec(data), regions=tuple(out))

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def positions(self) -> np.ndarray:
        """Lattice positions inside the regions, ``(N, 3)`` (each region's lattice from its low corner;
        positions shared by two regions appear once)."""
        P = np.concatenate([r.positions(self.step_xy, self.step_z) for r in self.region_list()])
        if len(self.region_list()) > 1:
            _, first = np.unique(np.round(P, 9), axis=0, return_index=True)
            P = P[np.sort(first)]
        return P

    @property
    def yaw_period(self) -> float:
        """The gripper's symmetry period about the tool axis [rad] (2π for symmetry 0 or 1)."""
        return 2.0 * np.pi / max(self.symmetry, 1)

    def yaws(self) -> np.ndarray:
        """``(yaw_samples,)`` yaws spread over one symmetry period from ``yaw_offset``."""
        return self.yaw_offset + self.yaw_period * np.arange(self.yaw_samples) / self.yaw_samples


def _fmt(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


def _axis(lo: float, hi: float, step: float) -> np.ndarray:
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    return lo + step * np.arange(n)


def gripper_down(positions: np.ndarray, yaws: np.ndarray) -> np.ndarray:
    """Tool poses ``(N, 4, 4)`` at ``positions (N, 3)`` with yaw ``yaws (N,)`` about world z."""
    c, s = np.cos(yaws), np.sin(yaws)
    Rz = np.zeros((len(yaws), 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
    T = np.tile(np.eye(4), (len(yaws), 1, 1))
    T[:, :3, :3] = Rz @ R_DOWN
    T[:, :3, 3] = positions
    return T


@dataclasses.dataclass(frozen=True)
class PoseGrid:
    """All grid poses of a workspace: position × yaw, as flat arrays (structure of arrays)."""

    positions: np.ndarray
    """(M, 3) tool positions [m]."""
    yaws: np.ndarray
    """(M,) yaws [rad]."""
    poses: np.ndarray
    """(M, 4, 4) gripper-down tool poses ``T_world_tool``."""

    @staticmethod
    def from_spec(spec: WorkspaceSpec) -> "PoseGrid":
        P, Y = spec.positions(), spec.yaws()
        if len(P) == 0:
            raise WorkspaceError(f"workspace {spec.name!r} contains no lattice point (region smaller than a step?)")
        pos = np.repeat(P, len(Y), axis=0)
        yaw = np.tile(Y, len(P))
        return PoseGrid(pos, yaw, gripper_down(pos, yaw))

    def __len__(self) -> int:
        return len(self.yaws)


__all__ = ["MAX_COORDINATE", "MAX_POSES", "REGION_KEYS", "R_DOWN", "SHAPE_FIELDS", "PoseGrid", "Region", "WorkspaceSpec",
           "gripper_down", "missing_region_field", "region_table_problem", "unused_region_field"]
