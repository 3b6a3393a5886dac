"""The `Robot` pytree: a serial 6-DoF arm read from URDF (through pytorch-kinematics' parser) plus its
collision spheres, pick-task configurations and joint restrictions from ``robots/<name>/robot.toml``.

Kinematic layout. Fixed joints are folded away at load time. Every actuated joint ``i`` gets an
*internal frame* ``F_i`` whose z axis is the joint axis, so the forward kinematics is one constant
transform plus one rotation about z per joint (``F_i = F_{i-1} · C_i · Rz(q_i)``), which keeps the batched
FK in `jaxplan.kinematics` short elementwise math. ``F_0`` is the URDF root link (the world frame).
URDF link poses and sphere centres are stored relative to their internal frame.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from pathlib import Path
from typing import Any

import jax.numpy as jnp
import numpy as np

from jaxplan._pytree import pytree_dataclass, static
from jaxplan._toml import read_toml

ROBOTS_DIR = Path(os.environ.get("JAXPLAN_ROBOTS", Path(__file__).resolve().parent.parent / "robots"))

SPHERE_MARGIN_ALLOWANCE = 0.005
"""[m] added to a sphere file's coverage bound to get the smallest check margin (`Robot.sphere_margin`)."""

# Frames the analytic IK solvers work in, per family (URDF link names): (solver base, solver tip).
IK_FRAMES = {"ur": ("base_link_inertia", "wrist_3_link"), "opw": ("base_link", "link_6")}


@pytree_dataclass
class Robot:
    """A serial arm. Arrays are leaves; names and topology are static pytree metadata."""

    name: str = static()
    """Robot name (``ur10``, ``fanuc_m20ia20m``, or the URDF's name)."""
    joint_names: tuple[str, ...] = static()
    """Actuated joints, base to tool."""
    link_names: tuple[str, ...] = static()
    """URDF links on the base→tool path, base first."""
    link_frame: tuple[int, ...] = static()
    """Internal frame index (0 = root) each link is rigidly attached to."""
    sphere_frame: tuple[int, ...] = static()
    """Internal frame index of each collision sphere."""
    sphere_link: tuple[int, ...] = static()
    """Index into ``link_names`` of each collision sphere."""
    self_pairs: tuple[tuple[int, ...], tuple[int, ...]] = static()
    """Sphere index pairs (a, b) checked for self-collision: links neither adjacent nor disabled."""
    base_link: str = static()
    tool_link: str = static()
    ik_family: str = static()
    """``ur``, ``opw`` or ``numeric`` (no closed form known)."""
    model_hash: str = static()
    """SHA-256 of URDF + sphere file bytes; stored grids refuse a robot whose hash differs."""
    C_pattern: tuple[tuple[int, ...], ...] = static()
    """Per joint, 12 codes for the entries of (C_R row-major, C_p): 0 zero, ±1 exactly ±1, 2 general.
    The sparsity of the constant transforms is topology: the FK skips the zero and unit terms."""
    link_pattern: tuple[tuple[int, ...], ...] = static()
    """The same 12 codes for each ``T_frame_link`` (its top 3 rows)."""
    sphere_pattern: tuple[tuple[int, ...], ...] = static()
    """Per sphere, 3 codes (0 or 2) for its centre coordinates."""

    C_R: jnp.ndarray
    """(dof, 3, 3) rotation of the constant transform F_{i-1} → joint i (before its z rotation)."""
    C_p: jnp.ndarray
    """(dof, 3) translation of that transform."""
    T_frame_link: jnp.ndarray
    """(num_links, 4, 4) link pose in its internal frame."""
    T_frame_tool: jnp.ndarray
    """(4, 4) tool pose in the last internal frame."""
    sphere_center: jnp.ndarray
    """(num_spheres, 3) sphere centres in their internal frames [m]."""
    sphere_radius: jnp.ndarray
    """(num_spheres,) radii [m]."""
    lower: jnp.ndarray
    """(dof,) joint position limits [rad]."""
    upper: jnp.ndarray
    velocity: jnp.ndarray
    """(dof,) joint velocity limits [rad/s]."""
    acceleration: jnp.ndarray
    """(dof,) joint acceleration limits [rad/s²] (robot.toml; makers publish none)."""
    restrict_lower: jnp.ndarray
    """(dof,) joint-range restrictions of the pick task (thesis §4.2.3.2), within the limits."""
    restrict_upper: jnp.ndarray
    q_initial: jnp.ndarray
    """(dof,) folded, transport-safe initial configuration (thesis §4.2.1)."""
    q_final: jnp.ndarray
    """(dof,) place-ready final configuration (thesis §4.2.1)."""
    ik_params: Any
    """Parameters of the analytic IK (`URParams`, `OPWParams`) or None."""
    T_world_ikbase: jnp.ndarray
    """(4, 4) pose of the IK solver's base frame in the world (root link) frame."""
    T_iktip_tool: jnp.ndarray
    """(4, 4) tool pose in the IK solver's tip frame."""
    sphere_bound: float | None = static(default=None)
    """Stated coverage bound of the spheres [m] (``coverage_bound_m`` of spheres.toml): every point of every
    link's collision mesh lies within this distance of its link's spheres. None if the file states none."""

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    @property
    def num_spheres(self) -> int:
        return len(self.sphere_frame)

    @property
    def sphere_margin(self) -> float | None:
        """Smallest scene-check margin the sphere model supports: ``sphere_bound`` + 5 mm (the allowance for
        the meshes' deviation from the real arm, scripts/fit_spheres.py); None without a stated bound."""
        return None if self.sphere_bound is None else self.sphere_bound + SPHERE_MARGIN_ALLOWANCE


# --------------------------------------------------------------------------------------------------
# Loading


def available_robots() -> list[str]:
    """Names of the robots shipped in ``robots/``."""
    if not ROBOTS_DIR.is_dir():
        return []
    return sorted(p.name for p in ROBOTS_DIR.iterdir() if (p / "robot.toml").is_file())


def load_robot(name_or_path: str | os.PathLike, *, tool_link: str | None = None) -> Robot:
    """Load a robot by name (``"ur10"``), by a directory or ``robot.toml`` path, or from a bare URDF.

    A bare URDF gets no collision spheres, no restrictions and the numeric IK only; ``tool_link``
    then names the tip link (default: the last link of the chain).
    """
    s = str(name_or_path)
    path = Path(s)
    if path.suffix == ".urdf":
        if not path.is_file():
            raise ValueError(f"URDF file not found: {s!r}")
        return _build(path, {}, None, tool_link)
    if path.is_dir() and (path / "robot.toml").is_file():
        path = path / "robot.toml"
    elif not path.is_file():
        if (ROBOTS_DIR / s / "robot.toml").is_file():
            path = ROBOTS_DIR / s / "robot.toml"
        else:
            raise ValueError(
                f"unknown robot {s!r}: not a file or directory, and not one of {available_robots()}"
            )
    spec = read_toml(path, "robot")
    for key in ("name", "urdf"):
        if key not in spec:
            raise ValueError(f"robot file {str(path)!r} lacks the key {key!r}")
    urdf = path.parent / spec["urdf"]
    spheres = path.parent / spec["spheres"] if "spheres" in spec else None
    return _build(urdf, spec, spheres, tool_link or spec.get("tool_link"))


def _matrix(transform: Any) -> np.ndarray:
    if transform is None:
        return np.eye(4)
    return transform.get_matrix()[0].detach().cpu().double().numpy()


def _axis_frame(axis: np.ndarray) -> np.ndarray:
    """A rotation A with A @ e_z = axis (exact permutation for ±x/±y/±z axes)."""
    a = axis / np.linalg.norm(axis)
    ref = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(ref, a)
    x /= np.linalg.norm(x)
    y = np.cross(a, x)
    A = np.stack([x, y, a], axis=1)
    return np.round(A, 15) if np.allclose(np.abs(A), np.round(np.abs(A)), atol=1e-12) else A


def _parse_urdf(urdf: Path) -> Any:
    import pytorch_kinematics as pk  # torch stays out of every hot path: only the loader uses it

    try:
        data = urdf.read_bytes()
        return pk.build_chain_from_urdf(data)
    except Exception as e:  # the parser raises assorted XML / attribute errors
        raise ValueError(f"malformed URDF {str(urdf)!r}: {type(e).__name__}: {e}") from None


def _chain_path(root: Any, tool_link: str | None) -> list[Any]:
    """Frames from the root to ``tool_link`` (default: the deepest leaf)."""

    def walk(frame: Any, trail: list[Any]) -> list[list[Any]]:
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
            if f.link.name == tool_link:
                return p[: i + 1]
    names = sorted({f.link.name for p in paths for f in p})
    raise ValueError(f"tool link {tool_link!r} is not in the URDF; links are {names}")


def _build(urdf: Path, spec: dict, spheres_path: Path | None, tool_link: str | None) -> Robot:
    chain = _parse_urdf(urdf)
    path = _chain_path(chain._root, tool_link)

    joint_names, C_R, C_p, lower, upper, velocity = [], [], [], [], [], []
    link_names, link_frame, T_frame_link = [path[0].link.name], [0], [np.eye(4)]
    A_prev = np.eye(3)
    T_acc = np.eye(4)  # URDF frame of the current link relative to the last actuated URDF frame
    for f in path[1:]:
        j = f.joint
        O = _matrix(j.offset)
        if j.joint_type == "fixed":
            T_acc = T_acc @ O
        elif j.joint_type == "revolute":
            axis = j.axis.detach().cpu().double().numpy()
            A = _axis_frame(axis)
            Tj = T_acc @ O
            C = np.eye(4)
            C[:3, :3] = A_prev.T @ Tj[:3, :3] @ A
            C[:3, 3] = A_prev.T @ Tj[:3, 3]
            C_R.append(C[:3, :3])
            C_p.append(C[:3, 3])
            joint_names.append(j.name)
            lim = j.limits if j.limits is not None else (-np.pi, np.pi)
            lower.append(float(lim[0]))
            upper.append(float(lim[1]))
            vel = j.velocity_limits[1] if j.velocity_limits is not None else np.pi
            velocity.append(float(vel))
            A_prev, T_acc = A, np.eye(4)
        else:
            raise ValueError(
                f"URDF {str(urdf)!r}: joint {j.name!r} is {j.joint_type}; only revolute and fixed joints"
                " are supported"
            )
        link_names.append(f.link.name)
        link_frame.append(len(joint_names))
        T_int = np.eye(4)
        T_int[:3, :3] = A_prev.T
        T_frame_link.append(T_int @ T_acc)
    if not joint_names:
        raise ValueError(f"URDF {str(urdf)!r} has no revolute joint between root and tool")
    T_frame_tool = T_frame_link[-1]
    dof = len(joint_names)
    lower_a, upper_a = np.array(lower), np.array(upper)

    # Task data from robot.toml.
    name = spec.get("name", chain._root.link.name)
    cfg = spec.get("configurations", {})
    q_init = _vector(cfg.get("initial", np.zeros(dof)), dof, f"{name}: configurations.initial")
    q_final = _vector(cfg.get("final", q_init), dof, f"{name}: configurations.final")
    r_lo, r_hi = lower_a.copy(), upper_a.copy()
    for jn, rng in spec.get("restrictions", {}).items():
        if jn not in joint_names:
            raise ValueError(f"{name}: restriction for unknown joint {jn!r}; joints are {joint_names}")
        lo, hi = _vector(rng, 2, f"{name}: restrictions.{jn}")
        if not lo < hi:
            raise ValueError(f"{name}: restrictions.{jn} has lower {lo} >= upper {hi}")
        i = joint_names.index(jn)
        r_lo[i], r_hi[i] = max(lo, lower_a[i]), min(hi, upper_a[i])
    acc = spec.get("limits", {}).get("acceleration")
    acc = _vector(acc, dof, f"{name}: limits.acceleration") if acc is not None else 2.0 * np.array(velocity)
    for label, q in (("initial", q_init), ("final", q_final)):
        bad = np.nonzero((q < lower_a - 1e-9) | (q > upper_a + 1e-9))[0]
        if bad.size:
            raise ValueError(f"{name}: configurations.{label} violates the limit of {joint_names[bad[0]]}")

    # Collision spheres and self-collision pairs.
    centers, radii, s_link, bound = _load_spheres(spheres_path, link_names) if spheres_path else ([], [], [], None)
    s_frame = [link_frame[i] for i in s_link]
    c_int = [(T_frame_link[li] @ np.append(c, 1.0))[:3] for c, li in zip(centers, s_link)]
    disabled = {frozenset(p) for p in spec.get("collision", {}).get("disabled_pairs", [])}
    for p in disabled:
        for ln in p:
            if ln not in link_names:
                raise ValueError(f"{name}: collision.disabled_pairs names unknown link {ln!r}")
    pa, pb = [], []
    for a in range(len(s_link)):
        for b in range(a + 1, len(s_link)):
            la, lb = s_link[a], s_link[b]
            fa, fb = s_frame[a], s_frame[b]
            if abs(fa - fb) <= 1:  # same rigid body, or joined by one joint (adjacent)
                continue
            if frozenset((link_names[la], link_names[lb])) in disabled:
                continue
            pa.append(a)
            pb.append(b)

    # IK frames.
    family = spec.get("ik", {}).get("family", "numeric")
    ik_params, T_world_ikbase, T_iktip_tool = None, np.eye(4), np.eye(4)
    if family != "numeric":
        from jaxplan.ik import params_from_spec

        ik_params = params_from_spec(family, spec["ik"], name)
        base_f, tip_f = spec["ik"].get("base_frame"), spec["ik"].get("tip_frame")
        base_f = base_f or IK_FRAMES[family][0]
        tip_f = tip_f or IK_FRAMES[family][1]
        for ln in (base_f, tip_f):
            if ln not in link_names:
                raise ValueError(f"{name}: IK frame {ln!r} is not a link of the chain")
        bi, ti = link_names.index(base_f), link_names.index(tip_f)
        if link_frame[bi] != 0:
            raise ValueError(f"{name}: IK base frame {base_f!r} must be fixed to the root")
        T_world_ikbase = T_frame_link[bi]
        if link_frame[ti] != dof:
            raise ValueError(f"{name}: IK tip frame {tip_f!r} must be after the last joint")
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

    h = hashlib.sha256(urdf.read_bytes())
    if spheres_path:
        h.update(spheres_path.read_bytes())
    f32 = lambda x: jnp.asarray(np.asarray(x, dtype=np.float64), dtype=jnp.float32)  # noqa: E731
    return Robot(
        name=name,
        joint_names=tuple(joint_names),
        link_names=tuple(link_names),
        link_frame=tuple(link_frame),
        sphere_frame=tuple(s_frame),
        sphere_link=tuple(s_link),
        self_pairs=(tuple(pa), tuple(pb)),
        base_link=link_names[0],
        tool_link=link_names[-1],
        ik_family=family,
        model_hash=h.hexdigest(),
        C_pattern=tuple(C_code),
        link_pattern=tuple(L_code),
        sphere_pattern=tuple(S_code),
        C_R=f32(C_R),
        C_p=f32(C_p),
        T_frame_link=f32(T_frame_link),
        T_frame_tool=f32(T_frame_tool),
        sphere_center=f32(np.reshape(c_int, (-1, 3))),
        sphere_radius=f32(np.reshape(radii, (-1,))),
        lower=f32(lower_a),
        upper=f32(upper_a),
        velocity=f32(velocity),
        acceleration=f32(acc),
        restrict_lower=f32(r_lo),
        restrict_upper=f32(r_hi),
        q_initial=f32(q_init),
        q_final=f32(q_final),
        ik_params=ik_params,
        T_world_ikbase=f32(T_world_ikbase),
        T_iktip_tool=f32(T_iktip_tool),
        sphere_bound=bound,
    )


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


def _vector(value: Any, n: int, what: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected {n} numbers, got {value!r}") from None
    if v.shape != (n,):
        raise ValueError(f"{what}: expected {n} numbers, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{what}: non-finite value in {v.tolist()}")
    return v


def _load_spheres(
    path: Path, link_names: list[str]
) -> tuple[list[np.ndarray], list[float], list[int], float | None]:
    """Typed loader for ``spheres.toml``: ``[[sphere]]`` tables with link, center, radius, and an optional
    top-level ``coverage_bound_m`` (>= 0, returned last; None if absent)."""
    data = read_toml(path, "sphere")
    extra = set(data) - {"sphere", "coverage_bound_m"}
    if extra:
        raise ValueError(f"sphere file {str(path)!r}: unknown top-level keys {sorted(extra)}")
    bound = data.get("coverage_bound_m")
    if bound is not None:
        number = isinstance(bound, (int, float)) and not isinstance(bound, bool)
        if not (number and math.isfinite(bound) and bound >= 0):
            raise ValueError(f"sphere file {str(path)!r}: coverage_bound_m must be a number >= 0, got {bound!r}")
        bound = float(bound)
    centers, radii, links = [], [], []
    for i, s in enumerate(data.get("sphere", [])):
        where = f"sphere file {str(path)!r}, sphere #{i}"
        if set(s) != {"link", "center", "radius"}:
            raise ValueError(f"{where}: keys must be link, center, radius; got {sorted(s)}")
        if s["link"] not in link_names:
            raise ValueError(f"{where}: unknown link {s['link']!r}; links are {link_names}")
        c = _vector(s["center"], 3, f"{where} center")
        r = float(s["radius"])
        if not (np.isfinite(r) and r > 0):
            raise ValueError(f"{where}: radius must be positive, got {s['radius']!r}")
        centers.append(c)
        radii.append(r)
        links.append(link_names.index(s["link"]))
    if not centers:
        raise ValueError(f"sphere file {str(path)!r} defines no [[sphere]]")
    return centers, radii, links, bound


def replace(robot: Robot, **changes: Any) -> Robot:
    """A copy of ``robot`` with some fields replaced (e.g. other restrictions)."""
    return dataclasses.replace(robot, **changes)
