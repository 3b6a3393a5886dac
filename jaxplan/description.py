"""Loading robots: URDF (through pytorch-kinematics' parser) + ``robot.toml`` + ``spheres.toml`` → `Robot`.

A robot directory holds the URDF and its meshes, ``spheres.toml`` (collision spheres per link) and
``robot.toml`` (IK family, gripper-down initial/final configurations, joint restrictions, limits the URDF
cannot express, self-collision pairs to skip). Every field is checked; a malformed description raises
`RobotDescriptionError` naming the file, the field and the value. ``robots/README.md`` says, step by step,
how to add a robot.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from pathlib import Path
from typing import Any

import numpy as np

from jaxplan._arrays import device_f32
from jaxplan._toml import read_toml
from jaxplan.errors import RobotDescriptionError, finite_number, finite_numbers, is_number, where
from jaxplan.ik import IK_FAMILIES, IK_FRAMES, check_ik_fits, params_from_spec
from jaxplan.robot import Robot, with_model_hash
from jaxplan.workspace import WorkspaceSpec

ROBOT_KEYS = {"name", "urdf", "spheres", "base_link", "tool_link", "ik", "configurations", "restrictions", "limits",
              "collision", "end_effector", "sphere_fit"}
"""Top-level keys of ``robot.toml`` (``sphere_fit`` holds settings of `scripts/fit_spheres.py` only)."""

MESH_ALLOWANCE = 0.005
"""[m] added to the spheres' coverage bound for the default clearance margin: the collision meshes are
models of the real arm, good to a few millimetres."""


def robots_dir() -> Path:
    """Where the shipped robots live: ``$JAXPLAN_ROBOTS``, else the ``robots/`` directory of the package."""
    env = os.environ.get("JAXPLAN_ROBOTS")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    for cand in (here / "robots", here.parent / "robots"):  # installed wheel / source checkout
        if cand.is_dir():
            return cand
    return here.parent / "robots"


def available_robots() -> list[str]:
    """Names of the robots shipped in `robots_dir`."""
    d = robots_dir()
    if not d.is_dir():
        return []
    return sorted(p.name for p in d.iterdir() if (p / "robot.toml").is_file())


def robot_file(name_or_path: str | os.PathLike) -> Path:
    """The ``robot.toml`` of a shipped robot name, a robot directory or a ``robot.toml`` path."""
    s = str(name_or_path)
    path = Path(s)
    if path.is_dir() and (path / "robot.toml").is_file():
        return path / "robot.toml"
    if path.is_file():
        return path
    cand = robots_dir() / s / "robot.toml"
    if cand.is_file():
        return cand
    raise RobotDescriptionError(
        f"unknown robot {s!r}: not a file or directory, and not one of {available_robots()}")


def load_robot(name_or_path: str | os.PathLike, *, tool_link: str | None = None, end_effector: bool = True) -> Robot:
    """Load a robot by name (``"ur10"``), by a directory or ``robot.toml`` path, or from a bare URDF.

    A bare URDF gets no collision spheres, no restrictions and the numeric IK only; ``tool_link``
    then names the tip link (default: the last link of the chain). ``end_effector=False`` leaves the
    description's end effector off (the bare flange is the tool), e.g. to compare with and without it.
    """
    path = Path(str(name_or_path))
    if path.suffix == ".urdf":
        if not path.is_file():
            raise RobotDescriptionError(f"URDF file not found: {str(path)!r}")
        return _build(path, {}, None, None, tool_link)
    path = robot_file(name_or_path)
    spec = read_toml(path, "robot", RobotDescriptionError)
    unknown = sorted(set(spec) - ROBOT_KEYS)
    if unknown:
        raise RobotDescriptionError(f"{where(path)}: unknown keys {unknown}; known {sorted(ROBOT_KEYS)}")
    for key in ("name", "urdf"):
        if key not in spec:
            raise RobotDescriptionError(f"{where(path, key)}: missing (required)")
    urdf = path.parent / str(spec["urdf"])
    if not urdf.is_file():
        raise RobotDescriptionError(f"{where(path, 'urdf')} = {spec['urdf']!r}: file not found ({urdf})")
    spheres = path.parent / str(spec["spheres"]) if "spheres" in spec else None
    if spheres is not None and not spheres.is_file():
        raise RobotDescriptionError(f"{where(path, 'spheres')} = {spec['spheres']!r}: file not found ({spheres})")
    if not end_effector:
        spec = {k: v for k, v in spec.items() if k != "end_effector"}
    return _build(urdf, spec, spheres, path, tool_link or spec.get("tool_link"))


@dataclasses.dataclass(frozen=True)
class EndEffector:
    """A tool mounted on the flange: its collision geometry, its TCP and how it grasps."""

    name: str
    link: str
    """Link name of its spheres (their frame is the mount frame)."""
    T_mount: np.ndarray
    """(4, 4) the mount frame in the robot's tool link."""
    T_tcp: np.ndarray
    """(4, 4) the TCP in the mount frame."""
    mesh: Path | None
    spheres: Path
    symmetry: int
    grasp_depth: float


def load_end_effector(table: dict, toml: Path) -> EndEffector:
    """The ``[end_effector]`` table of a robot.toml: ``path`` (a directory with end_effector.toml) and an optional
    mount offset ``xyz``/``rpy`` in the tool link."""
    extra = sorted(set(table) - {"path", "xyz", "rpy"})
    if extra or "path" not in table:
        raise RobotDescriptionError(f"{where(toml, 'end_effector')} = {table!r}: needs path (and optional xyz, rpy)")
    d = toml.parent / str(table["path"])
    f = d / "end_effector.toml" if d.is_dir() else d
    if not f.is_file():
        raise RobotDescriptionError(f"{where(toml, 'end_effector.path')} = {table['path']!r}: no end_effector.toml there")
    ee = read_toml(f, "end effector", RobotDescriptionError)
    known = {"name", "link", "mesh", "spheres", "symmetry", "tcp", "grasp_depth", "dimensions", "sphere_fit"}
    extra = sorted(set(ee) - known)
    if extra:
        raise RobotDescriptionError(f"{where(f)}: unknown keys {extra}; known {sorted(known)}")
    for key in ("name", "link", "spheres"):
        if key not in ee:
            raise RobotDescriptionError(f"{where(f, key)}: missing (required)")

    def pose(tb: Any, field: str, path: Path) -> np.ndarray:
        tb = tb or {}
        if not isinstance(tb, dict) or set(tb) - {"xyz", "rpy"}:
            raise RobotDescriptionError(f"{where(path, field)} = {tb!r}: expected {{xyz = [..], rpy = [..]}}")
        T = np.eye(4)
        r, pch, y = _vector(tb.get("rpy", [0, 0, 0]), 3, where(path, field + ".rpy"))
        Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
        Ry = np.array([[np.cos(pch), 0, np.sin(pch)], [0, 1, 0], [-np.sin(pch), 0, np.cos(pch)]])
        Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
        T[:3, :3] = Rz @ Ry @ Rx
        T[:3, 3] = _vector(tb.get("xyz", [0, 0, 0]), 3, where(path, field + ".xyz"))
        return T

    spheres = f.parent / str(ee["spheres"])
    if not spheres.is_file():
        raise RobotDescriptionError(f"{where(f, 'spheres')} = {ee['spheres']!r}: file not found ({spheres})")
    mesh = f.parent / str(ee["mesh"]) if "mesh" in ee else None
    if mesh is not None and not mesh.is_file():
        raise RobotDescriptionError(f"{where(f, 'mesh')} = {ee['mesh']!r}: file not found ({mesh})")
    sym, gd = ee.get("symmetry", 1), ee.get("grasp_depth", 0.0)
    if isinstance(sym, bool) or not isinstance(sym, int) or sym < 0:
        raise RobotDescriptionError(f"{where(f, 'symmetry')} = {sym!r}: an integer >= 0 (0: any yaw)")
    if _number(gd, where(f, "grasp_depth")) < 0:
        raise RobotDescriptionError(f"{where(f, 'grasp_depth')} = {gd!r}: a number >= 0 [m]")
    return EndEffector(str(ee["name"]), str(ee["link"]), pose({k: v for k, v in table.items() if k != "path"},
                       "end_effector", toml), pose(ee.get("tcp"), "tcp", f), mesh, spheres, sym, float(gd))


def default_workspace(name_or_path: str | os.PathLike) -> WorkspaceSpec:
    """The robot's default pick workspace: ``workspace.toml`` beside its ``robot.toml``."""
    p = robot_file(name_or_path).parent / "workspace.toml"
    if not p.is_file():
        raise RobotDescriptionError(f"robot {str(name_or_path)!r} has no default workspace ({p} not found)")
    return WorkspaceSpec.from_toml(p)


# --------------------------------------------------------------------------------------------------
# URDF


def _axis_frame(axis: np.ndarray) -> np.ndarray:
    """A rotation A with A @ e_z = axis (exact permutation for ±x/±y/±z axes)."""
    a = axis / np.linalg.norm(axis)
    ref = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(ref, a)
    x /= np.linalg.norm(x)
    y = np.cross(a, x)
    A = np.stack([x, y, a], axis=1)
    return np.round(A, 15) if np.allclose(np.abs(A), np.round(np.abs(A)), atol=1e-12) else A


def _urdf_xml(urdf: Path) -> Any:
    """The URDF's XML root element (ElementTree: no torch, a few milliseconds)."""
    import xml.etree.ElementTree as ET

    try:
        return ET.parse(urdf).getroot()
    except FileNotFoundError:
        raise RobotDescriptionError(f"URDF {str(urdf)!r} not found") from None
    except (ET.ParseError, OSError) as e:
        raise RobotDescriptionError(f"malformed URDF {str(urdf)!r}: {type(e).__name__}: {e}") from None


def urdf_mesh_path(urdf: Path, filename: str) -> Path:
    """Where a URDF ``<mesh filename>`` is: relative to the URDF (``package://<pkg>/`` and ``file://`` stripped; the
    loader's check and `jaxplan.exact` read meshes by it)."""
    if filename.startswith("package://"):
        filename = filename.split("/", 3)[-1]
    elif filename.startswith("file://"):
        filename = filename[len("file://"):]
    return urdf.parent / filename


@functools.lru_cache(maxsize=32)
def _collision_table(urdf: str, mtime_ns: int) -> dict[str, list[str | None]]:
    """`_collision_links` of the URDF file ``urdf`` as of ``mtime_ns`` (each grid, planner and set-up step asks)."""
    return _collision_links(_urdf_xml(Path(urdf)))


def _collision_links(root: Any) -> dict[str, list[str | None]]:
    """Per URDF link with collision geometry, the ``filename`` of each ``<collision>`` mesh (None for a box,
    cylinder or sphere)."""
    out: dict[str, list[str | None]] = {}
    for link in root.findall("link"):
        for col in link.findall("collision"):
            g = col.find("geometry")
            if g is None or len(g) == 0:
                continue
            out.setdefault(link.get("name"), []).append(g[0].get("filename", "") if g[0].tag == "mesh" else None)
    return out


def _check_urdf(urdf: Path) -> None:
    """What pytorch-kinematics' parse does not report: a joint naming a link that does not exist (its subtree is
    silently cut off) and a collision mesh file that does not exist (the exact checker would fail on it mid-query).
    Only the existence of the meshes is checked; they are read when first needed."""
    root = _urdf_xml(urdf)
    links = [ln.get("name") for ln in root.findall("link")]
    for j in root.findall("joint"):
        for end in ("parent", "child"):
            el = j.find(end)
            ln = None if el is None else el.get("link")
            if ln not in links:
                raise RobotDescriptionError(f"{where(urdf)}: joint {j.get('name')!r}: {end} link = {ln!r}: not a link "
                                            f"of the URDF; links are {sorted(links)}")
    for link, files in _collision_links(root).items():
        for fn in files:
            if fn is not None and not urdf_mesh_path(urdf, fn).is_file():
                raise RobotDescriptionError(f"{where(urdf)}: link {link!r}: collision mesh = {fn!r}: file not found "
                                            f"({urdf_mesh_path(urdf, fn)})")


def links_without_spheres(robot: Robot) -> list[str]:
    """The links of ``robot``'s chain that have collision geometry in its URDF but carry no collision sphere: the
    batched checks (obstacles, self-collision) do not see them. Empty for every shipped robot; all of its arm
    links for a robot loaded before ``scripts/fit_spheres.py`` has made its ``spheres.toml``."""
    urdf = Path(robot.urdf_path)
    try:
        geometry = _collision_table(str(urdf), urdf.stat().st_mtime_ns)
    except FileNotFoundError:
        raise RobotDescriptionError(f"URDF {str(urdf)!r} not found") from None
    covered = {robot.link_names[i] for i in robot.sphere_link}
    return [ln for ln in robot.link_names if ln in geometry and ln not in covered]


def require_collision_spheres(robot: Robot, what: str) -> None:
    """Raise `RobotDescriptionError` if ``robot`` has links without collision spheres (`links_without_spheres`):
    ``what`` (computing a grid, planning picks) would not check them against obstacles or the rest of the arm.
    Loading such a robot stays possible (to fit its spheres, to look at it)."""
    missing = links_without_spheres(robot)
    if not missing:
        return
    urdf = Path(robot.urdf_path)
    toml = urdf.parent / "robot.toml"  # the description beside its URDF (as `jaxplan.cell_file` names a robot)
    fit = f"`python scripts/fit_spheres.py --robot {urdf.parent}`"
    named = read_toml(toml, "robot", RobotDescriptionError).get("spheres") if toml.is_file() else None
    if named:
        advice = (f"robot.toml names spheres = {named!r}: load the robot by its robot.toml, not by its bare URDF, or "
                  f"fit the spheres again with {fit}")
    else:
        advice = (f"fit them with {fit}, which writes spheres.toml, and name it in robot.toml: "
                  'spheres = "spheres.toml"')
    raise RobotDescriptionError(
        f"{where(toml if toml.is_file() else urdf)}: robot {robot.name!r}: links {missing} have collision geometry in "
        f"the URDF but no collision sphere, so {what} would not check them against obstacles or the rest of the arm; "
        f"{advice}")


def parse_urdf(urdf: Path) -> Any:
    """The pytorch-kinematics chain of a URDF file (torch stays out of every hot path: only loaders use it)."""
    import pytorch_kinematics as pk

    try:
        return pk.build_chain_from_urdf(urdf.read_bytes())
    except Exception as e:  # the parser raises assorted XML / attribute errors
        raise RobotDescriptionError(f"malformed URDF {str(urdf)!r}: {type(e).__name__}: {e}") from None


@dataclasses.dataclass(frozen=True)
class _Frame:
    """One link of the URDF tree with the joint into it, as plain data (from pytorch-kinematics' parse)."""

    link: str
    joint: str
    joint_type: str
    offset: np.ndarray
    """(4, 4) the joint's origin in the parent link."""
    axis: np.ndarray
    limits: tuple[float, float] | None
    velocity: float | None
    children: tuple[_Frame, ...]

    def to_dict(self) -> dict:
        return {"link": self.link, "joint": self.joint, "joint_type": self.joint_type,
                "offset": np.asarray(self.offset).tolist(), "axis": np.asarray(self.axis).tolist(),
                "limits": None if self.limits is None else list(self.limits), "velocity": self.velocity,
                "children": [c.to_dict() for c in self.children]}

    @staticmethod
    def from_dict(d: dict) -> _Frame:
        return _Frame(d["link"], d["joint"], d["joint_type"], np.asarray(d["offset"], np.float64),
                      np.asarray(d["axis"], np.float64), None if d["limits"] is None else tuple(d["limits"]),
                      d["velocity"], tuple(_Frame.from_dict(c) for c in d["children"]))


_TREE_FORMAT = 1


def _cache_dir() -> Path:
    return Path(os.environ.get("JAXPLAN_CACHE_DIR") or Path.home() / ".cache" / "jaxplan") / "urdf"


def urdf_tree(urdf: Path) -> _Frame:
    """The URDF's kinematic tree, parsed by pytorch-kinematics once per file content and then read from a
    small JSON cache (``$JAXPLAN_CACHE_DIR/urdf``, default ``~/.cache/jaxplan/urdf``), so that a second
    process loads a robot without importing torch (start-up time)."""
    import hashlib
    import json

    data = urdf.read_bytes() if urdf.is_file() else None
    if data is None:
        raise RobotDescriptionError(f"URDF {str(urdf)!r} not found")
    key = hashlib.sha256(data + f"format {_TREE_FORMAT}".encode()).hexdigest()[:32]
    cached = _cache_dir() / f"{key}.json"
    try:
        return _Frame.from_dict(json.loads(cached.read_text()))
    except (OSError, ValueError, KeyError, TypeError):
        pass  # not cached yet, or unreadable: parse again

    def plain(frame: Any) -> _Frame:
        j = frame.joint
        off = np.eye(4) if j.offset is None else j.offset.get_matrix()[0].detach().cpu().double().numpy()
        lim = None if j.limits is None else (float(j.limits[0]), float(j.limits[1]))
        vel = None if j.velocity_limits is None else float(j.velocity_limits[1])
        return _Frame(frame.link.name, j.name, j.joint_type, off, j.axis.detach().cpu().double().numpy(), lim, vel,
                      tuple(plain(c) for c in frame.children))

    tree = plain(parse_urdf(urdf)._root)
    try:
        cached.parent.mkdir(parents=True, exist_ok=True)
        tmp = cached.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(tree.to_dict()))
        tmp.replace(cached)
    except OSError:
        pass  # a read-only home: parse every time
    return tree


def _chain_path(root: _Frame, tool_link: str | None, origin: str, urdf: Path) -> list[_Frame]:
    """Frames from the root to ``tool_link`` (default: the deepest leaf)."""

    def walk(frame: _Frame, trail: list[_Frame]) -> list[list[_Frame]]:
        trail = trail + [frame]
        if not frame.children:
            return [trail]
        out = []
        for child in frame.children:
            out += walk(child, trail)
        return out

    paths = walk(root, [])
    if tool_link is None:
        return max(paths, key=len)
    for p in paths:
        for i, f in enumerate(p):
            if f.link == tool_link:
                return p[: i + 1]
    names = sorted({f.link for p in paths for f in p})
    raise RobotDescriptionError(f"{origin} = {tool_link!r}: not a link of the URDF {str(urdf)!r}; links are {names}")


def _vector(value: Any, n: int, what: str) -> np.ndarray:
    """``n`` finite TOML numbers (no booleans, no numeric strings); ``what`` names the file and the field."""
    return np.asarray(finite_numbers(RobotDescriptionError, what, value, n), np.float64)


def _number(value: Any, what: str) -> float:
    """A finite TOML number (no boolean, no numeric string); ``what`` names the file and the field."""
    return finite_number(RobotDescriptionError, what, value)


def _table(spec: dict, key: str, path: Path | None, known: set[str] | None = None) -> dict:
    t = spec.get(key, {})
    if not isinstance(t, dict):
        raise RobotDescriptionError(f"{where(path, key)} = {t!r}: expected a table")
    if known is not None:
        extra = sorted(set(t) - known)
        if extra:
            raise RobotDescriptionError(f"{where(path, key)}: unknown keys {extra}; known {sorted(known)}")
    return t


def _build(urdf: Path, spec: dict, spheres_path: Path | None, toml: Path | None, tool_link: str | None) -> Robot:
    tree = urdf_tree(urdf)
    _check_urdf(urdf)
    path = _chain_path(tree, tool_link, where(toml, "tool_link") if toml else f"{where(urdf)}: tool_link", urdf)
    root = path[0].link
    if "base_link" in spec and spec["base_link"] != root:
        raise RobotDescriptionError(f"{where(toml, 'base_link')} = {spec['base_link']!r}: the URDF root link is "
                                    f"{root!r}")

    joint_names, C_R, C_p, lower, upper, velocity = [], [], [], [], [], []
    link_names, link_frame, T_frame_link = [root], [0], [np.eye(4)]
    A_prev = np.eye(3)
    T_acc = np.eye(4)  # URDF frame of the current link relative to the last actuated URDF frame
    for f in path[1:]:
        O = f.offset
        if f.joint_type == "fixed":
            T_acc = T_acc @ O
        elif f.joint_type == "revolute":
            A = _axis_frame(f.axis)
            Tj = T_acc @ O
            C_R.append(A_prev.T @ Tj[:3, :3] @ A)
            C_p.append(A_prev.T @ Tj[:3, 3])
            joint_names.append(f.joint)
            lim = f.limits if f.limits is not None else (-np.pi, np.pi)
            lower.append(float(lim[0]))
            upper.append(float(lim[1]))
            velocity.append(float(f.velocity if f.velocity is not None else np.pi))
            A_prev, T_acc = A, np.eye(4)
        else:
            raise RobotDescriptionError(
                f"URDF {str(urdf)!r}: joint {f.joint!r} is {f.joint_type}; only revolute and fixed joints are supported")
        link_names.append(f.link)
        link_frame.append(len(joint_names))
        T_int = np.eye(4)
        T_int[:3, :3] = A_prev.T
        T_frame_link.append(T_int @ T_acc)
    if not joint_names:
        raise RobotDescriptionError(f"URDF {str(urdf)!r} has no revolute joint between root and tool")
    dof = len(joint_names)
    ee = load_end_effector(_table(spec, "end_effector", toml), toml) if spec.get("end_effector") else None
    if ee is not None:  # the gripper body, then its TCP: the tool is the last link
        if ee.link in link_names:
            raise RobotDescriptionError(f"{where(toml, 'end_effector')}: its link {ee.link!r} is already a URDF link")
        T_mount = T_frame_link[-1] @ ee.T_mount
        link_names += [ee.link, f"{ee.name}_tcp"]
        link_frame += [link_frame[-1], link_frame[-1]]
        T_frame_link += [T_mount, T_mount @ ee.T_tcp]
    lower_a, upper_a = np.array(lower), np.array(upper)
    name = spec.get("name", tree.link)

    # Task data: configurations, restrictions, limits.
    cfg = _table(spec, "configurations", toml, {"initial", "final"})
    q_init = _vector(cfg.get("initial", np.zeros(dof)), dof, where(toml, "configurations.initial"))
    q_final = _vector(cfg.get("final", q_init), dof, where(toml, "configurations.final"))
    r_lo, r_hi = lower_a.copy(), upper_a.copy()
    for jn, rng in _table(spec, "restrictions", toml).items():
        if jn not in joint_names:
            raise RobotDescriptionError(f"{where(toml, 'restrictions')}: unknown joint {jn!r}; joints are {joint_names}")
        lo, hi = _vector(rng, 2, where(toml, f"restrictions.{jn}"))
        if not lo < hi:
            raise RobotDescriptionError(f"{where(toml, f'restrictions.{jn}')} = {rng!r}: lower must be < upper")
        i = joint_names.index(jn)
        r_lo[i], r_hi[i] = max(lo, lower_a[i]), min(hi, upper_a[i])
    lim = _table(spec, "limits", toml, {"acceleration", "jerk", "coupled"})
    acc = (_vector(lim["acceleration"], dof, where(toml, "limits.acceleration")) if "acceleration" in lim
           else 2.0 * np.array(velocity))
    jerk = _vector(lim["jerk"], dof, where(toml, "limits.jerk")) if "jerk" in lim else np.full(dof, np.inf)
    for what, v in (("acceleration", acc), ("jerk", jerk)):
        if np.any(v <= 0):
            raise RobotDescriptionError(f"{where(toml, 'limits.' + what)} = {v.tolist()}: limits must be > 0")
    cA, cl, cu = _coupled(lim.get("coupled", []), dof, toml)
    for label, q in (("initial", q_init), ("final", q_final)):
        field = where(toml, f"configurations.{label}")
        bad = np.nonzero((q < lower_a - 1e-9) | (q > upper_a + 1e-9))[0]
        if bad.size:
            i = int(bad[0])
            raise RobotDescriptionError(
                f"{field} = {q.tolist()}: {joint_names[i]} = {q[i]:.6g} is outside its limits "
                f"[{lower_a[i]:.6g}, {upper_a[i]:.6g}]")
        bad = np.nonzero((q < r_lo - 1e-9) | (q > r_hi + 1e-9))[0]
        if bad.size:
            i = int(bad[0])
            raise RobotDescriptionError(
                f"{field} = {q.tolist()}: {joint_names[i]} = {q[i]:.6g} is outside its restriction "
                f"[{r_lo[i]:.6g}, {r_hi[i]:.6g}]")
        s = cA @ q
        bad = np.nonzero((s < cl - 1e-9) | (s > cu + 1e-9))[0]
        if bad.size:
            k = int(bad[0])
            raise RobotDescriptionError(
                f"{field} = {q.tolist()}: violates limits.coupled #{k} ({s[k]:.6g} not in [{cl[k]:.6g}, {cu[k]:.6g}])")

    # Collision spheres and self-collision pairs.
    centers, radii, s_link, bound = (_load_spheres(spheres_path, link_names) if spheres_path
                                     else ([], [], [], 0.0))
    if ee is not None:
        c2, r2, l2, b2 = _load_spheres(ee.spheres, link_names)
        centers, radii, s_link, bound = centers + c2, radii + r2, s_link + l2, max(bound, b2)
    s_frame = [link_frame[i] for i in s_link]
    c_int = [(T_frame_link[li] @ np.append(c, 1.0))[:3] for c, li in zip(centers, s_link)]
    coll = _table(spec, "collision", toml, {"disabled_pairs", "margin"})
    disabled = set()
    for k, p in enumerate(coll.get("disabled_pairs", [])):
        if not (isinstance(p, list) and len(p) == 2):
            raise RobotDescriptionError(f"{where(toml, f'collision.disabled_pairs[{k}]')} = {p!r}: expected 2 link names")
        for ln in p:
            if ln not in link_names:
                raise RobotDescriptionError(
                    f"{where(toml, f'collision.disabled_pairs[{k}]')} = {p!r}: unknown link {ln!r}; links are {link_names}")
        disabled.add(frozenset(p))
    pa, pb = [], []
    for a in range(len(s_link)):
        for b in range(a + 1, len(s_link)):
            la, lb = s_link[a], s_link[b]
            if abs(s_frame[a] - s_frame[b]) <= 1:  # same rigid body, or joined by one joint (adjacent)
                continue
            if frozenset((link_names[la], link_names[lb])) in disabled:
                continue
            pa.append(a)
            pb.append(b)
    # The clearance margin must exceed what the spheres may leave uncovered (spheres.toml coverage bound):
    # by default the bound plus the meshes' own allowance, and never less than 1 cm.
    margin = _number(coll.get("margin", max(0.01, bound + MESH_ALLOWANCE)), where(toml, "collision.margin"))
    if not margin >= bound + MESH_ALLOWANCE:
        raise RobotDescriptionError(f"{where(toml, 'collision.margin')} = {margin!r}: must be at least the spheres' "
                                    f"coverage bound {bound} m + {MESH_ALLOWANCE} m")
    margin = float(margin)

    # IK frames.
    ik = _table(spec, "ik", toml)
    family = ik.get("family", "numeric")
    if family not in IK_FAMILIES:
        raise RobotDescriptionError(f"{where(toml, 'ik.family')} = {family!r}: unknown IK family; known {IK_FAMILIES}")
    ik_params, T_world_ikbase, T_iktip_tool = None, np.eye(4), np.eye(4)
    T_frame_tool = T_frame_link[-1]
    if family != "numeric":
        ik_params = params_from_spec(family, ik, where(toml, "ik"))
        base_f = ik.get("base_frame") or IK_FRAMES[family][0]
        tip_f = ik.get("tip_frame") or IK_FRAMES[family][1]
        for key, ln in (("base_frame", base_f), ("tip_frame", tip_f)):
            if ln not in link_names:
                note = "" if key in ik else f" (the default of family {family!r})"
                raise RobotDescriptionError(f"{where(toml, 'ik.' + key)} = {ln!r}{note}: not a link of the chain "
                                            f"{link_names}")
        bi, ti = link_names.index(base_f), link_names.index(tip_f)
        if link_frame[bi] != 0:
            raise RobotDescriptionError(f"{where(toml, 'ik.base_frame')} = {base_f!r}: must be fixed to the root")
        if link_frame[ti] != dof:
            raise RobotDescriptionError(f"{where(toml, 'ik.tip_frame')} = {tip_f!r}: must be after the last joint")
        T_world_ikbase = T_frame_link[bi]
        T_iktip_tool = np.linalg.inv(T_frame_link[ti]) @ T_frame_tool

    C_R, C_p = np.asarray(C_R), np.asarray(C_p)
    C_code = []
    for i in range(dof):
        code, snapped = _pattern(np.concatenate([C_R[i].ravel(), C_p[i]]))
        C_R[i], C_p[i] = snapped[:9].reshape(3, 3), snapped[9:]
        C_code.append(code)
    L_code = []
    for i, T in enumerate(T_frame_link):
        code, snapped = _pattern(np.concatenate([T[:3, :3].ravel(), T[:3, 3]]))
        T_frame_link[i] = np.block([[snapped[:9].reshape(3, 3), snapped[9:, None]], [np.array([[0, 0, 0, 1.0]])]])
        L_code.append(code)
    T_frame_tool = T_frame_link[-1]
    S_code = []
    for k, c in enumerate(c_int):
        code, c_int[k] = _pattern(np.asarray(c), unit=False)
        S_code.append(code)

    f32 = lambda x: device_f32(np.asarray(x, dtype=np.float64))  # noqa: E731 (23 arrays: ~0.25 s with jnp.asarray)
    reach = _joint_reach(C_p, link_frame, T_frame_link, s_frame, c_int, radii)
    robot = Robot(
        name=name,
        joint_names=tuple(joint_names),
        link_names=tuple(link_names),
        link_frame=tuple(link_frame),
        sphere_frame=tuple(s_frame),
        sphere_link=tuple(s_link),
        self_pairs=(tuple(pa), tuple(pb)),
        base_link=link_names[0],
        tool_link=path[-1].link,
        ik_family=family,
        model_hash="",
        C_pattern=tuple(C_code),
        link_pattern=tuple(L_code),
        sphere_pattern=tuple(S_code),
        urdf_path=str(urdf.resolve()),
        end_effector="" if ee is None else ee.name,
        end_effector_mesh="" if ee is None or ee.mesh is None else str(ee.mesh.resolve()),
        grasp_symmetry=2 if ee is None else ee.symmetry,
        grasp_depth=0.0 if ee is None else ee.grasp_depth,
        coupled_wide_joints=tuple(j for j in range(dof) if upper_a[j] - lower_a[j] > 2 * np.pi and np.any(cA[:, j] != 0)),
        C_R=f32(C_R),
        C_p=f32(C_p),
        T_frame_link=f32(T_frame_link),
        T_frame_tool=f32(T_frame_tool),
        sphere_center=f32(np.reshape(c_int, (-1, 3))),
        sphere_radius=f32(np.reshape(radii, (-1,))),
        lower=f32(lower_a),
        upper=f32(upper_a),
        coupled_A=f32(cA),
        coupled_lower=f32(cl),
        coupled_upper=f32(cu),
        velocity=f32(velocity),
        acceleration=f32(acc),
        jerk=f32(jerk),
        restrict_lower=f32(r_lo),
        restrict_upper=f32(r_hi),
        q_initial=f32(q_init),
        q_final=f32(q_final),
        sphere_bound=f32(bound),
        margin=f32(margin),
        joint_reach=f32(reach),
        ik_params=ik_params,
        T_world_ikbase=f32(T_world_ikbase),
        T_iktip_tool=f32(T_iktip_tool),
    )
    if family != "numeric":
        check_ik_fits(robot, where(toml, "ik.family"))
    return with_model_hash(robot)


def mount(robot: Robot, T_world_base: np.ndarray) -> Robot:
    """The robot standing at ``T_world_base (4, 4)`` in a work cell: its root link (and everything fixed to it)
    moved there, so FK, IK, spheres and charts all work in the cell frame. Gripper-down stays world −z, so
    the base may only turn about the vertical (checked)."""
    T = np.asarray(T_world_base, np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)) or np.abs(T[:3, :3].T @ T[:3, :3] - np.eye(3)).max() > 1e-6:
        raise RobotDescriptionError(f"mount pose must be a finite rigid transform (4, 4), got {T.tolist()}")
    if abs(T[2, 2] - 1.0) > 1e-9:
        raise RobotDescriptionError("the robot base may only be turned about the vertical axis (roll = pitch = 0)")
    R, p = T[:3, :3], T[:3, 3]
    C_R, C_p = np.asarray(robot.C_R, np.float64).copy(), np.asarray(robot.C_p, np.float64).copy()
    C_R[0], C_p[0] = R @ C_R[0], R @ C_p[0] + p
    code0, snapped = _pattern(np.concatenate([C_R[0].ravel(), C_p[0]]))
    C_R[0], C_p[0] = snapped[:9].reshape(3, 3), snapped[9:]
    C_pattern = (code0,) + robot.C_pattern[1:]
    links = np.asarray(robot.T_frame_link, np.float64).copy()
    link_pattern = list(robot.link_pattern)
    for i, f in enumerate(robot.link_frame):
        if f == 0:
            code, s = _pattern(np.concatenate([(T @ links[i])[:3, :3].ravel(), (T @ links[i])[:3, 3]]))
            links[i] = np.block([[s[:9].reshape(3, 3), s[9:, None]], [np.array([[0, 0, 0, 1.0]])]])
            link_pattern[i] = code
    centers = np.asarray(robot.sphere_center, np.float64).copy()
    sphere_pattern = list(robot.sphere_pattern)
    for k, f in enumerate(robot.sphere_frame):
        if f == 0:
            sphere_pattern[k], centers[k] = _pattern(R @ centers[k] + p, unit=False)
    f32 = device_f32
    out = dataclasses.replace(
        robot, C_R=f32(C_R), C_p=f32(C_p), C_pattern=C_pattern, T_frame_link=f32(links),
        link_pattern=tuple(link_pattern), T_frame_tool=f32(links[-1]) if robot.link_frame[-1] == 0 else robot.T_frame_tool,
        sphere_center=f32(centers), sphere_pattern=tuple(sphere_pattern),
        T_world_ikbase=f32(T @ np.asarray(robot.T_world_ikbase, np.float64)))
    return with_model_hash(out)


def _joint_reach(C_p, link_frame, T_frame_link, s_frame, c_int, radii) -> np.ndarray:
    """``(dof,)`` bound on the distance of every sphere centre (and of the tool + a held object) from each joint
    axis: the joint's origin to the point, through the chain's offsets (triangle inequality)."""
    from jaxplan.robot import HELD_OBJECT_REACH

    C_p = np.asarray(C_p, np.float64)
    dof = len(C_p)
    # Distance from frame i's origin to frame k's origin is at most the sum of the offsets between them.
    off = np.linalg.norm(C_p, axis=1)  # |F_{i-1} -> F_i origin| for i = 1..dof (index i-1)
    reach = np.zeros(dof)
    points = [(f, float(np.linalg.norm(c))) for f, c in zip(s_frame, c_int)]
    tool = np.linalg.norm(np.asarray(T_frame_link[-1])[:3, 3]) + HELD_OBJECT_REACH
    points.append((link_frame[-1], tool))
    for j in range(1, dof + 1):  # joint j turns frame j and everything after it
        for f, r in points:
            if f >= j:
                reach[j - 1] = max(reach[j - 1], off[j:f].sum() + r)
    return reach


def _coupled(rows: Any, dof: int, toml: Path | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``[[limits.coupled]]`` tables (``coefficients``, ``lower``, ``upper``) → ``A (K, dof)``, ``lo``, ``hi``."""
    A, lo, hi = [], [], []
    if not isinstance(rows, list):
        raise RobotDescriptionError(f"{where(toml, 'limits.coupled')} = {rows!r}: expected [[limits.coupled]] tables")
    for k, r in enumerate(rows):
        field = where(toml, f"limits.coupled[{k}]")
        if not isinstance(r, dict) or set(r) - {"coefficients", "lower", "upper", "note"} or \
                not {"coefficients", "lower", "upper"} <= set(r):
            raise RobotDescriptionError(f"{field} = {r!r}: needs coefficients, lower, upper (and an optional note)")
        a = _vector(r["coefficients"], dof, f"{field}.coefficients")
        lu = [_number(r["lower"], f"{field}.lower"), _number(r["upper"], f"{field}.upper")]
        if not lu[0] < lu[1]:
            raise RobotDescriptionError(f"{field}: lower {lu[0]} must be < upper {lu[1]}")
        A.append(a)
        lo.append(lu[0])
        hi.append(lu[1])
    return np.reshape(A, (-1, dof)), np.asarray(lo, np.float64), np.asarray(hi, np.float64)


def _pattern(v: np.ndarray, unit: bool = True, tol: float = 1e-9) -> tuple[tuple[int, ...], np.ndarray]:
    """Codes 0 / ±1 / 2 for the entries of ``v`` (zero, exactly ±1, general) and ``v`` snapped to them."""
    codes, out = [], v.astype(np.float64).copy()
    for i, x in enumerate(v):
        if abs(x) < tol:
            codes.append(0)
            out[i] = 0.0
        elif unit and abs(abs(x) - 1.0) < tol:
            codes.append(1 if x > 0 else -1)
            out[i] = float(np.sign(x))
        else:
            codes.append(2)
    return tuple(codes), out


def _load_spheres(path: Path, link_names: list[str]) -> tuple[list[np.ndarray], list[float], list[int], float]:
    """Typed loader for ``spheres.toml``: ``[[sphere]]`` tables with link, center, radius, and an optional
    top-level ``coverage_bound_m`` (how far a mesh surface point may lie outside the union; default 0)."""
    data = read_toml(path, "sphere", RobotDescriptionError)
    extra = set(data) - {"sphere", "coverage_bound_m"}
    if extra:
        raise RobotDescriptionError(f"sphere file {str(path)!r}: unknown top-level keys {sorted(extra)}")
    bound = data.get("coverage_bound_m", 0.0)
    if not (is_number(bound) and bound >= 0):
        raise RobotDescriptionError(f"{where(path, 'coverage_bound_m')} = {bound!r}: must be a number >= 0")
    centers, radii, links = [], [], []
    for i, s in enumerate(data.get("sphere", [])):
        at = f"sphere file {str(path)!r}, sphere #{i}"
        if set(s) != {"link", "center", "radius"}:
            raise RobotDescriptionError(f"{at}: keys must be link, center, radius; got {sorted(s)}")
        if s["link"] not in link_names:
            raise RobotDescriptionError(f"{at}: link = {s['link']!r}: unknown link; links are {link_names}")
        c = _vector(s["center"], 3, f"{at} center")
        r = s["radius"]
        if _number(r, f"{at}: radius") <= 0:
            raise RobotDescriptionError(f"{at}: radius = {r!r}: radius must be positive")
        centers.append(c)
        radii.append(float(r))
        links.append(link_names.index(s["link"]))
    if not centers:
        raise RobotDescriptionError(f"sphere file {str(path)!r} defines no [[sphere]]")
    return centers, radii, links, float(bound)


__all__ = ["EndEffector", "available_robots", "default_workspace", "links_without_spheres", "load_end_effector",
           "load_robot", "mount", "parse_urdf", "require_collision_spheres", "robot_file", "robots_dir", "urdf_mesh_path",
           "urdf_tree"]
