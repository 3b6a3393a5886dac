"""Work cells as data: the robot, where it stands, the fixed environment, and the pick tasks (thesis §4.1).

A cell file (TOML) names the robot (a shipped name or a path to a robot directory / ``robot.toml``) and its
mount pose, the fixed environment as named objects (planes, boxes, spheres, capsules, cylinders and
meshes, in the cell frame), and one or more tasks: pick regions, object size, approach gap, grid steps,
yaw samples and gripper symmetry, initial and final configurations (joint values, or a gripper-down tool
pose solved by IK near a stated configuration) and joint restrictions. Task fields default to the
robot's own defaults, so a one-task cell is a few lines. Grids of a cell are computed per task in the
cell frame, against the fixed environment (`jaxplan.grid.compute_grid` with `Cell.scene`).

Meshes become boxes that provably contain their surface (`jaxplan.mesh_cover`), so the batched checker
stays fast and conservative. Every field is checked on loading; errors name the file, the field and the
value (`CellError`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from jaxplan._toml import read_toml
from jaxplan.description import load_robot, mount, robots_dir
from jaxplan.errors import CellError, JaxplanError, finite_number, finite_numbers, where
from jaxplan.robot import Robot, replace
from jaxplan.scene import Scene
from jaxplan.task import TaskGeometry
from jaxplan.workspace import REGION_KEYS, Region, WorkspaceSpec, region_table_problem

OBJECT_TYPES = ("plane", "box", "sphere", "capsule", "cylinder", "mesh")
_OBJECT_KEYS = {
    "plane": {"normal", "offset"},
    "box": {"center", "size", "rpy"},
    "sphere": {"center", "radius"},
    "capsule": {"p0", "p1", "radius"},
    "cylinder": {"p0", "p1", "radius"},
    "mesh": {"file", "xyz", "rpy", "scale", "pitch"},
}
_TASK_KEYS = {"name", "region", "step_xy", "step_z", "yaw_samples", "yaw_offset", "symmetry", "object", "approach_gap",
              "storage_half", "initial", "final", "initial_pose", "final_pose", "restrictions"}
_CELL_KEYS = {"name", "robot", "mount", "object", "task", "mesh_pitch"}


class CellWarning(UserWarning):
    """Something in a cell is usable but probably not what was meant (e.g. a region only partly reachable)."""


def rpy_matrix(rpy: Any) -> np.ndarray:
    """URDF roll-pitch-yaw (``Rz(y) Ry(p) Rx(r)``) as a rotation matrix."""
    r, p, y = (float(v) for v in rpy)
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


@dataclasses.dataclass(frozen=True)
class EnvObject:
    """One named object of the fixed environment, in the cell frame."""

    name: str
    kind: str
    """One of `OBJECT_TYPES`."""
    params: dict
    """The object's fields as in the cell file (numbers, lists; a mesh's ``file`` resolved to an absolute path)."""
    boxes: tuple = ()
    """Mesh: the covering boxes ``(center, R, half)`` in the cell frame; empty for primitives."""

    def primitives(self) -> dict[str, list]:
        """The object as `Scene.build` keyword lists."""
        p = self.params
        if self.kind == "plane":
            return {"planes": [(p["normal"], p["offset"])]}
        if self.kind == "box":
            return {"boxes": [(p["center"], rpy_matrix(p.get("rpy", (0, 0, 0))), np.asarray(p["size"], float) / 2)]}
        if self.kind == "sphere":
            return {"spheres": [(p["center"], p["radius"])]}
        if self.kind in ("capsule", "cylinder"):
            return {self.kind + "s": [(p["p0"], p["p1"], p["radius"])]}
        return {"boxes": list(self.boxes)}

    def digest(self) -> str:
        h = hashlib.sha256(self.kind.encode())
        h.update(json.dumps({k: v for k, v in self.params.items() if k != "file"}, sort_keys=True).encode())
        if self.kind == "mesh":
            h.update(Path(self.params["file"]).read_bytes())
        return h.hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class Task:
    """One pick task of a cell: where the objects are and how the arm starts and ends."""

    name: str
    workspace: WorkspaceSpec
    """The pick regions (cell frame), grid steps, yaw samples and gripper symmetry."""
    geometry: TaskGeometry
    """Pick object, approach gap, virtual storage surface."""
    q_initial: tuple[float, ...]
    q_final: tuple[float, ...]
    restrict_lower: tuple[float, ...]
    restrict_upper: tuple[float, ...]

    def to_dict(self) -> dict:
        return {"name": self.name, "workspace": self.workspace.to_dict(), "geometry": dataclasses.asdict(self.geometry),
                "q_initial": list(self.q_initial), "q_final": list(self.q_final),
                "restrict_lower": list(self.restrict_lower), "restrict_upper": list(self.restrict_upper)}

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class Cell:
    """A loaded work cell (see the module docstring)."""

    name: str
    path: Path
    robot: Robot
    """The robot standing at its mount pose, with its own default configurations and restrictions."""
    T_cell_base: np.ndarray
    """(4, 4) the robot's root link in the cell frame."""
    environment: tuple[EnvObject, ...]
    tasks: dict[str, Task]
    scene: Scene
    """The fixed environment as one scene (meshes as their covering boxes)."""

    def task(self, name: str | None = None) -> Task:
        """The named task (the only one when ``name`` is None)."""
        if name is None:
            if len(self.tasks) != 1:
                raise CellError(f"cell {self.name!r} has tasks {sorted(self.tasks)}: name one")
            return next(iter(self.tasks.values()))
        if name not in self.tasks:
            raise CellError(f"{where(self.path)}: unknown task {name!r}; tasks are {sorted(self.tasks)}")
        return self.tasks[name]

    def task_robot(self, name: str | None = None) -> Robot:
        """The robot as the task uses it: mounted, with the task's configurations and restrictions."""
        t = self.task(name)
        f32 = lambda v: np.asarray(v, np.float32)  # noqa: E731
        return replace(self.robot, q_initial=_jnp(f32(t.q_initial)), q_final=_jnp(f32(t.q_final)),
                       restrict_lower=_jnp(f32(t.restrict_lower)), restrict_upper=_jnp(f32(t.restrict_upper)))

    def environment_digest(self) -> dict[str, str]:
        """Per object, a digest of its definition (mesh bytes included): stored with every grid of the cell."""
        return {o.name: o.digest() for o in self.environment}

    def fingerprint(self, task: str) -> dict:
        """What a task's grid depends on, by component (compared on loading a grid, `check_grid`)."""
        return {"cell": self.name, "task": task, "robot_hash": self.task_robot(task).model_hash,
                "environment": self.environment_digest(), "task_digest": self.task(task).digest()}

    def check_grid(self, grid, task: str) -> None:
        """Raise `GridFileError` naming what changed if ``grid`` was not computed for this cell's ``task`` as it is now."""
        from jaxplan.errors import GridFileError

        stored = grid.params.get("cell")
        if not stored:
            raise GridFileError(f"grid {grid.name!r} was not computed for a cell (recompute it for cell {self.name!r})")
        now = self.fingerprint(task)
        what = []
        if stored.get("cell") != now["cell"] or stored.get("task") != now["task"]:
            what.append(f"it belongs to cell {stored.get('cell')!r}, task {stored.get('task')!r}")
        if stored.get("robot_hash") != now["robot_hash"]:
            what.append("the robot model, its mount or the task's configurations/restrictions changed")
        old, new = stored.get("environment", {}), now["environment"]
        added = sorted(set(new) - set(old))
        removed = sorted(set(old) - set(new))
        changed = sorted(k for k in set(old) & set(new) if old[k] != new[k])
        for label, names in (("added", added), ("removed", removed), ("changed", changed)):
            if names:
                what.append(f"environment objects {label}: {names}")
        if stored.get("task_digest") != now["task_digest"]:
            what.append(f"task {task!r} changed (regions, steps, object or configurations)")
        if what:
            raise GridFileError(f"grid {grid.name!r} does not match cell {self.name!r} ({where(self.path)}): "
                                + "; ".join(what) + ": recompute it")


def _jnp(a):
    from jaxplan._arrays import device_f32

    return device_f32(a)


# --------------------------------------------------------------------------------------------------
# Loading


def _vec(value: Any, n: int, field: str, path: Path) -> list[float]:
    """``n`` finite TOML numbers (no booleans, no numeric strings)."""
    return finite_numbers(CellError, where(path, field), value, n)


def _finite(value: Any, field: str, path: Path) -> float:
    """A finite TOML number (no boolean, no numeric string)."""
    return finite_number(CellError, where(path, field), value)


def _num(value: Any, field: str, path: Path, positive: bool = True) -> float:
    v = _finite(value, field, path)
    if v <= 0 if positive else v < 0:
        raise CellError(f"{where(path, field)} = {value!r}: expected a number {'> 0' if positive else '>= 0'}")
    return float(value)


def _object(o: Any, k: int, path: Path, pitch: float) -> EnvObject:
    at = f"object[{k}]"
    if not isinstance(o, dict):
        raise CellError(f"{where(path, at)} = {o!r}: expected a table")
    name, kind = o.get("name"), o.get("type")
    if not isinstance(name, str) or not name:
        raise CellError(f"{where(path, at + '.name')} = {name!r}: every object needs a name")
    at = f"object {name!r}"
    if kind not in OBJECT_TYPES:
        raise CellError(f"{where(path, at + '.type')} = {kind!r}: expected one of {list(OBJECT_TYPES)}")
    extra = sorted(set(o) - {"name", "type"} - _OBJECT_KEYS[kind])
    if extra:
        raise CellError(f"{where(path, at)}: unknown keys {extra} for a {kind}; known {sorted(_OBJECT_KEYS[kind])}")
    req = {"plane": ("normal", "offset"), "box": ("center", "size"), "sphere": ("center", "radius"),
           "capsule": ("p0", "p1", "radius"), "cylinder": ("p0", "p1", "radius"), "mesh": ("file",)}[kind]
    missing = [r for r in req if r not in o]
    if missing:
        raise CellError(f"{where(path, at)}: a {kind} needs {missing}")
    p: dict = {}
    for key in ("normal", "center", "size", "p0", "p1", "xyz", "rpy"):
        if key in o:
            p[key] = _vec(o[key], 3, f"{at}.{key}", path)
    for key in ("radius", "scale"):
        if key in o:
            p[key] = _num(o[key], f"{at}.{key}", path)
    if "offset" in o:
        p["offset"] = _finite(o["offset"], f"{at}.offset", path)
    if kind == "box" and any(s <= 0 for s in p["size"]):
        raise CellError(f"{where(path, at + '.size')} = {p['size']}: every side must be > 0")
    if kind in ("capsule", "cylinder") and np.linalg.norm(np.subtract(p["p1"], p["p0"])) < 1e-9:
        raise CellError(f"{where(path, at)}: p0 and p1 coincide")
    if kind == "plane" and np.linalg.norm(p["normal"]) < 1e-9:
        raise CellError(f"{where(path, at + '.normal')} = {p['normal']}: the normal is zero")
    boxes: tuple = ()
    if kind == "mesh":
        p["file"] = str((path.parent / str(o["file"])).resolve())
        mp = _num(o.get("pitch", pitch), f"{at}.pitch", path)
        boxes = _mesh_boxes(Path(p["file"]), p.get("xyz", [0, 0, 0]), p.get("rpy", [0, 0, 0]), p.get("scale", 1.0), mp,
                            f"{where(path, at + '.file')} = {o['file']!r}")
        p["pitch"] = mp
    return EnvObject(name, kind, p, boxes)


def _mesh_boxes(file: Path, xyz, rpy, scale: float, pitch: float, what: str) -> tuple:
    import trimesh

    from jaxplan.mesh_cover import cover_mesh

    if not file.is_file():
        raise CellError(f"{what}: mesh file not found ({file})")
    try:
        m = trimesh.load(file, force="mesh")
        V, F = np.asarray(m.vertices, np.float64) * scale, np.asarray(m.faces, np.int64)
    except Exception as e:  # trimesh raises many kinds for malformed files
        raise CellError(f"{what}: cannot read the mesh: {type(e).__name__}: {e}") from None
    if len(F) == 0 or not np.all(np.isfinite(V)):
        raise CellError(f"{what}: the mesh has no triangles or non-finite vertices")
    centers, halves, _ = cover_mesh(V, F, pitch)
    R = rpy_matrix(rpy)
    return tuple((R @ c + np.asarray(xyz), R, h) for c, h in zip(centers, halves))


def _configuration(t: dict, which: str, robot: Robot, task: str, path: Path, default: np.ndarray) -> np.ndarray:
    """A task's initial/final configuration: joint values, or a gripper-down tool pose solved near a stated one."""
    at = f"task {task!r}.{which}"
    if which in t and f"{which}_pose" in t:
        raise CellError(f"{where(path, at)}: give {which} (joint values) or {which}_pose (a tool pose), not both")
    if which in t:
        q = np.asarray(_vec(t[which], robot.dof, at, path))
    elif f"{which}_pose" in t:
        q = _pose_configuration(t[f"{which}_pose"], robot, f"{at}_pose", path)
    else:
        return default
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    bad = np.nonzero((q < lo - 1e-9) | (q > hi + 1e-9))[0]
    if bad.size:
        i = int(bad[0])
        raise CellError(f"{where(path, at)} = {q.tolist()}: {robot.joint_names[i]} = {q[i]:.6g} is outside its limits "
                        f"[{lo[i]:.6g}, {hi[i]:.6g}]")
    return q


def _pose_configuration(spec: Any, robot: Robot, at: str, path: Path) -> np.ndarray:
    from jaxplan.ik import select_branch, solve_ik
    from jaxplan.workspace import gripper_down

    if not isinstance(spec, dict) or set(spec) - {"xyz", "yaw", "near"} or not {"xyz", "near"} <= set(spec):
        raise CellError(f"{where(path, at)} = {spec!r}: expected {{xyz = [x, y, z], yaw = rad, near = [joint values]}}")
    xyz = np.asarray(_vec(spec["xyz"], 3, at + ".xyz", path))
    yaw = _finite(spec.get("yaw", 0.0), at + ".yaw", path)
    near = np.asarray(_vec(spec["near"], robot.dof, at + ".near", path))
    T = gripper_down(xyz[None], np.array([yaw]))[0]
    if robot.ik_family in ("ur", "opw"):
        qs, valid = solve_ik(robot, T, near)
        q, found = select_branch(qs, valid, np.asarray(near, np.float32), robot.lower, robot.upper)
    else:
        from jaxplan.ik import solve_ik_numeric

        q, found = solve_ik_numeric(robot, T, near)
    if not bool(np.asarray(found)):
        raise CellError(f"{where(path, at)} = {spec!r}: the tool pose has no IK solution inside the joint limits")
    return np.asarray(q, np.float64).reshape(-1)


def _region(r: Any, k: int, task: str, path: Path) -> Region:
    at = f"task {task!r}.region[{k}]"
    if not isinstance(r, dict):
        raise CellError(f"{where(path, at)} = {r!r}: expected a table")
    extra = sorted(set(r) - REGION_KEYS)
    if extra:
        raise CellError(f"{where(path, at)}: unknown keys {extra}; known {sorted(REGION_KEYS)}")
    problem = region_table_problem(r, f"{at}.")  # no fallback on Region's defaults, no field its shape ignores
    if problem:
        raise CellError(where(path, problem))
    d = dict(r)
    for key in ("min", "max", "center"):
        if key in d:
            d[key] = tuple(_vec(d[key], 3, f"{at}.{key}", path))
    if "radius" in d:
        _finite(d["radius"], f"{at}.radius", path)
    d.setdefault("name", f"region{k}")
    try:
        return Region(**d)
    except JaxplanError as e:
        raise CellError(f"{where(path, at)}: {e}") from None


def _task(t: Any, k: int, robot: Robot, path: Path) -> Task:
    if not isinstance(t, dict) or not isinstance(t.get("name"), str) or not t.get("name"):
        raise CellError(f"{where(path, f'task[{k}]')}: every task needs a name")
    name = t["name"]
    at = f"task {name!r}"
    extra = sorted(set(t) - _TASK_KEYS)
    if extra:
        raise CellError(f"{where(path, at)}: unknown keys {extra}; known {sorted(_TASK_KEYS)}")
    regions = t.get("region", [])
    if not isinstance(regions, list) or not regions:
        raise CellError(f"{where(path, at + '.region')}: a task needs at least one [[task.region]]")
    regs = tuple(_region(r, i, name, path) for i, r in enumerate(regions))
    ws = {key: t[key] for key in ("step_xy", "step_z", "yaw_samples", "yaw_offset", "symmetry") if key in t}
    for key in ("step_xy", "step_z", "yaw_offset", "approach_gap", "storage_half"):  # types here, ranges below
        if key in t:
            _finite(t[key], f"{at}.{key}", path)
    ws.setdefault("symmetry", robot.grasp_symmetry)  # the end effector's, unless the task says otherwise
    try:
        spec = WorkspaceSpec(name=name, regions=regs, **ws)
    except JaxplanError as e:
        raise CellError(f"{where(path, at)}: {e}") from None
    obj = t.get("object", {})
    if not isinstance(obj, dict) or set(obj) - {"diameter", "height"}:
        raise CellError(f"{where(path, at + '.object')} = {obj!r}: expected {{diameter = m, height = m}}")
    for key in obj:
        _finite(obj[key], f"{at}.object.{key}", path)
    geo_kw = {"object_diameter": obj.get("diameter", TaskGeometry.object_diameter),
              "object_height": obj.get("height", TaskGeometry.object_height)}
    for key in ("approach_gap", "storage_half"):
        if key in t:
            geo_kw[key] = t[key]
    try:
        geometry = TaskGeometry(**geo_kw)
    except JaxplanError as e:
        raise CellError(f"{where(path, at)}: {e}") from None
    q0 = _configuration(t, "initial", robot, name, path, np.asarray(robot.q_initial, np.float64))
    q1 = _configuration(t, "final", robot, name, path, np.asarray(robot.q_final, np.float64))
    lo, hi = np.asarray(robot.restrict_lower, np.float64).copy(), np.asarray(robot.restrict_upper, np.float64).copy()
    rest = t.get("restrictions", {})
    if not isinstance(rest, dict):
        raise CellError(f"{where(path, at + '.restrictions')} = {rest!r}: expected a table of joint = [lower, upper]")
    for jn, rng in rest.items():
        if jn not in robot.joint_names:
            raise CellError(f"{where(path, at + '.restrictions')}: unknown joint {jn!r}; joints are {list(robot.joint_names)}")
        a, b = _vec(rng, 2, f"{at}.restrictions.{jn}", path)
        if not a < b:
            raise CellError(f"{where(path, f'{at}.restrictions.{jn}')} = {rng!r}: lower must be < upper")
        i = robot.joint_names.index(jn)
        lo[i], hi[i] = max(a, float(robot.lower[i])), min(b, float(robot.upper[i]))
    for which, q in (("initial", q0), ("final", q1)):
        bad = np.nonzero((q < lo - 1e-9) | (q > hi + 1e-9))[0]
        if bad.size:
            i = int(bad[0])
            raise CellError(f"{where(path, f'{at}.{which}')} = {q.tolist()}: {robot.joint_names[i]} = {q[i]:.6g} is "
                            f"outside the task's restriction [{lo[i]:.6g}, {hi[i]:.6g}]")
    return Task(name, spec, geometry, tuple(q0), tuple(q1), tuple(lo), tuple(hi))


def available_cells() -> list[str]:
    """The shipped cells, as `load_cell` takes them by name: ``<robot>/<cell>`` (``robots/<robot>/cells/<cell>.toml``)."""
    return sorted(f"{p.parent.parent.name}/{p.stem}" for p in robots_dir().glob("*/cells/*.toml"))


def cell_file(name_or_path: str | os.PathLike) -> Path:
    """The cell file ``name_or_path`` names: a path, or a shipped cell ``<robot>/<cell>`` (`available_cells`; from an
    installed package too, where the checkout's ``robots/...`` paths do not exist)."""
    path = Path(name_or_path)
    if path.exists():
        return path.resolve()
    parts = Path(str(name_or_path).removesuffix(".toml")).parts
    if len(parts) == 2:
        shipped = robots_dir() / parts[0] / "cells" / f"{parts[1]}.toml"
        if shipped.is_file():
            return shipped.resolve()
    raise CellError(f"cell file not found: {str(name_or_path)!r} (a path, or a shipped cell: {available_cells()})")


def load_cell(path: str | os.PathLike) -> Cell:
    """Load and check a cell file (a path, or a shipped cell by name: `cell_file`); `CellError` names the file, field
    and value."""
    path = cell_file(path)
    data = read_toml(path, "cell", CellError)
    extra = sorted(set(data) - _CELL_KEYS)
    if extra:
        raise CellError(f"{where(path)}: unknown keys {extra}; known {sorted(_CELL_KEYS)}")
    for key in ("name", "robot", "task"):
        if key not in data:
            raise CellError(f"{where(path, key)}: missing (required)")
    name = data["name"]
    if not isinstance(name, str) or not name or "/" in name:
        raise CellError(f"{where(path, 'name')} = {name!r}: a non-empty name without '/'")
    rname = str(data["robot"])
    rpath = path.parent / rname
    try:
        robot = load_robot(rpath if (rpath.exists() and rname not in ("", ".")) else rname)
    except JaxplanError as e:
        raise CellError(f"{where(path, 'robot')} = {rname!r}: {e}") from None
    m = data.get("mount", {})
    if not isinstance(m, dict) or set(m) - {"xyz", "yaw"}:
        raise CellError(f"{where(path, 'mount')} = {m!r}: expected {{xyz = [x, y, z], yaw = rad}}")
    T = np.eye(4)
    yaw = _finite(m.get("yaw", 0.0), "mount.yaw", path)
    T[:3, :3] = rpy_matrix((0.0, 0.0, yaw))
    T[:3, 3] = _vec(m.get("xyz", [0.0, 0.0, 0.0]), 3, "mount.xyz", path)
    mounted = mount(robot, T)
    pitch = _num(data.get("mesh_pitch", 0.03), "mesh_pitch", path)
    objs = data.get("object", [])
    if not isinstance(objs, list):
        raise CellError(f"{where(path, 'object')}: expected [[object]] tables")
    env = tuple(_object(o, k, path, pitch) for k, o in enumerate(objs))
    names = [o.name for o in env]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise CellError(f"{where(path, 'object')}: duplicate object names {dup}")
    kw: dict[str, list] = {}
    for o in env:
        for k, v in o.primitives().items():
            kw.setdefault(k, []).extend(v)
    scene = Scene.build(**kw)
    tasks_raw = data["task"]
    if not isinstance(tasks_raw, list) or not tasks_raw:
        raise CellError(f"{where(path, 'task')}: a cell needs at least one [[task]]")
    tasks = {}
    for k, t in enumerate(tasks_raw):
        task = _task(t, k, mounted, path)
        if task.name in tasks:
            raise CellError(f"{where(path, 'task')}: duplicate task name {task.name!r}")
        tasks[task.name] = task
    cell = Cell(name, path, mounted, T, env, tasks, scene)
    for t in tasks.values():
        _check_task_against_environment(cell, t)
    return cell


def _check_task_against_environment(cell: Cell, task: Task) -> None:
    """The initial and final configurations must be clear of the fixed environment (naming the object)."""
    from jaxplan.planning.checker import states_valid
    from jaxplan.planning.params import CheckParams

    robot = cell.task_robot(task.name)
    q = np.stack([task.q_initial, task.q_final]).astype(np.float32)
    check = CheckParams(tilt_tol_deg=180.0, restricted=False)
    free = states_valid(robot, Scene.build(), q, check)
    for which, ok in zip(("initial", "final"), free):
        if not ok:
            raise CellError(f"{where(cell.path, f'task {task.name!r}.{which}')} = {q[0 if which == 'initial' else 1].tolist()}:"
                            " the configuration collides with the robot itself or leaves its limits")
    if not states_valid(robot, cell.scene, q, check).all():
        for o in cell.environment:
            alone = Scene.build(**o.primitives())
            hit = ~states_valid(robot, alone, q, check)
            for which, h in zip(("initial", "final"), hit):
                if h:
                    raise CellError(f"{where(cell.path, f'task {task.name!r}.{which}')} = "
                                    f"{q[0 if which == 'initial' else 1].tolist()}: the configuration collides with "
                                    f"environment object {o.name!r} (with the robot's clearance margin)")


def check_reachability(cell: Cell, task: str, found: np.ndarray, total: int) -> None:
    """A region out of reach is an error; one only partly reachable is a warning with the counts."""
    n = int(np.sum(found))
    if n == 0:
        raise CellError(f"{where(cell.path, f'task {task!r}.region')}: no grid pose of the task is reachable gripper-down "
                        f"by {cell.robot.name} at its mount ({total} poses)")
    if n < total:
        warnings.warn(f"cell {cell.name!r}, task {task!r}: {n} of {total} grid poses are reachable gripper-down",
                      CellWarning, stacklevel=2)


__all__ = ["OBJECT_TYPES", "Cell", "CellWarning", "EnvObject", "Task", "available_cells", "cell_file", "check_reachability",
           "load_cell", "rpy_matrix"]
