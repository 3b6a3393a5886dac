"""Inverse kinematics for tool poses: closed forms per robot family plus a numeric fallback.

`solve_ik` maps world tool poses to every analytic branch (UR: `jaxplan.ik.ur`, FANUC and other
ortho-parallel arms: `jaxplan.ik.opw`), moves each joint to the 2π-equivalent value nearest a reference
configuration that lies within the limits, and flags branches outside the joint limits as invalid.
`solve_ik_numeric` is damped least squares on any chain (`jaxplan.ik.numeric`).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from jaxplan._arrays import device_f32
from jaxplan.errors import InvalidInput, RobotDescriptionError, finite_number, finite_numbers
from jaxplan.ik.numeric import ik_numeric_core
from jaxplan.ik.opw import OPWParams, opw_fk, opw_ik
from jaxplan.ik.ur import URParams, ur_fk_dh, ur_ik
from jaxplan.kinematics import link_pose_host
from jaxplan.robot import Robot

NUM_BRANCHES = 8
IK_FAMILIES = ("ur", "opw", "numeric")
"""``ur``: Universal Robots (Hawkins 2013); ``opw``: ortho-parallel arms with a spherical wrist
(Brandstötter et al. 2014); ``numeric``: any serial chain (damped least squares, no closed form)."""

IK_FRAMES = {"ur": ("base_link_inertia", "wrist_3_link"), "opw": ("base_link", "link_6")}
"""Default frames the analytic solvers work in, per family (URDF link names): (solver base, solver tip)."""

_KEYS = {"ur": ("d1", "a2", "a3", "d4", "d5", "d6"),
         "opw": ("a1", "a2", "b", "c1", "c2", "c3", "c4", "joint_offsets", "joint_sign_corrections")}


def params_from_spec(family: str, spec: dict[str, Any], where: str) -> Any:
    """IK parameters from a robot.toml ``[ik]`` table (``where`` names it in errors)."""
    if family not in _KEYS:
        raise RobotDescriptionError(f"{where}.family = {family!r}: no analytic parameters for this family")
    keys = _KEYS[family]
    missing = [k for k in keys if k not in spec]
    if missing:
        raise RobotDescriptionError(f"{where}: family {family!r} needs keys {missing}")
    extra = sorted(set(spec) - set(keys) - {"family", "base_frame", "tip_frame"})
    if extra:
        raise RobotDescriptionError(f"{where}: unknown keys {extra} for family {family!r}")
    for k in keys:  # TOML numbers only (no booleans, no numeric strings), finite
        v = spec[k]
        if isinstance(v, list):
            finite_numbers(RobotDescriptionError, f"{where}.{k}", v)
        else:
            finite_number(RobotDescriptionError, f"{where}.{k}", v)
    # float64 leaves: exact in x64 mode (tests against float64 references), float32 inside jit otherwise.
    if family == "ur":
        return URParams(*(np.float64(spec[k]) for k in keys))
    off = np.asarray(spec["joint_offsets"], np.float64)
    sgn = np.asarray(spec["joint_sign_corrections"], np.float64)
    if off.shape != (6,):
        raise RobotDescriptionError(f"{where}.joint_offsets = {off.tolist()}: expected 6 numbers")
    if sgn.shape != (6,) or not np.all(np.abs(sgn) == 1):
        raise RobotDescriptionError(f"{where}.joint_sign_corrections = {sgn.tolist()}: expected 6 values of +1 or -1")
    return OPWParams(*(np.float64(spec[k]) for k in keys[:7]), off, sgn)


_FK_COMPILED = {"ur": jax.jit(ur_fk_dh), "opw": jax.jit(opw_fk)}
"""The families' forward kinematics for `check_ik_fits`, compiled: a process that loads a robot reads them from
the persistent compilation cache in milliseconds, where running them op by op compiled every operation."""


def check_ik_fits(robot: Robot, where: str, samples: int = 16, tol: float = 1e-4) -> None:
    """Raise `RobotDescriptionError` unless the analytic family's forward kinematics reproduces the URDF's
    solver-tip pose (in the solver base) at ``samples`` fixed random configurations to ``tol`` m and rad.
    The closed forms invert exactly that forward kinematics (tests/test_ik_solvers.py), so this is the
    check that the IK fits the robot."""
    rng = np.random.default_rng(0)
    lo, hi = np.asarray(robot.lower, np.float64), np.asarray(robot.upper, np.float64)
    q = rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi), (samples, robot.dof))
    T_tool = link_pose_host(robot, q, len(robot.link_names) - 1)
    T_base = np.asarray(robot.T_world_ikbase, np.float64)
    T_tip = np.linalg.inv(T_base) @ T_tool @ np.linalg.inv(np.asarray(robot.T_iktip_tool, np.float64))
    fk = _FK_COMPILED["ur" if robot.ik_family == "ur" else "opw"]
    R, p = fk(robot.ik_params, device_f32(q))
    dp = np.linalg.norm(np.asarray(p, np.float64) - T_tip[:, :3, 3], axis=-1)
    # |R_a - R_b|_F = 2 sqrt(2) sin(angle / 2): precise for small angles, unlike arccos of the trace
    dR = np.linalg.norm(np.asarray(R, np.float64) - T_tip[:, :3, :3], axis=(-2, -1))
    dr = 2.0 * np.arcsin(np.clip(dR / 8**0.5, 0.0, 1.0))
    k = int(np.argmax(np.maximum(dp, dr)))
    if not (dp[k] <= tol and dr[k] <= tol):
        raise RobotDescriptionError(
            f"{where} = {robot.ik_family!r}: the family's closed form does not fit this robot's kinematics: at q = "
            f"{np.round(q[k], 4).tolist()} its forward kinematics is {dp[k]:.3g} m / {dr[k]:.3g} rad away from the "
            f"URDF {robot.urdf_path!r}; fix the [ik] parameters and frames, or use family = \"numeric\"")


def check_pose_array(T: object) -> np.ndarray:
    """Validate ``(*batch, 4, 4)`` poses (shape, finiteness, rotation part orthonormal) on the host: float64."""
    a = np.asarray(T, dtype=np.float64)
    if a.ndim < 2 or a.shape[-2:] != (4, 4):
        raise InvalidInput(f"poses must have shape (*batch, 4, 4), got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise InvalidInput(f"pose array has a non-finite value at index {tuple(int(i) for i in bad)}")
    R = a[..., :3, :3]
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max() if a.size else 0.0
    if err > 1e-4:
        raise InvalidInput(f"pose rotation is not orthonormal (max |RᵀR − I| = {err:.3g})")
    row = np.abs(a[..., 3, :] - [0.0, 0.0, 0.0, 1.0]).max() if a.size else 0.0
    if row > 1e-6:
        bad = np.argwhere(np.abs(a[..., 3, :] - [0.0, 0.0, 0.0, 1.0]).max(-1) > 1e-6)[0]
        at = f" {tuple(int(i) for i in bad)}" if a.ndim > 2 else ""
        raise InvalidInput(f"pose{at} is not a homogeneous transform: its last row is "
                           f"{a[tuple(bad)][3].tolist()}, not [0, 0, 0, 1]")
    return a


def check_poses(T: object) -> jax.Array:
    """`check_pose_array` as a float32 device array."""
    return device_f32(check_pose_array(T))


def check_joints(x: object, name: str, dof: int, batch: tuple[int, ...] = ()) -> jax.Array:
    """``x`` as float32 joint values ``(..., dof)`` on the device that broadcast to ``batch + (dof,)``; anything
    else (not numbers, non-finite, the wrong joint count or batch) is an `InvalidInput` naming ``name``. A JAX
    array is taken as it is (its values may be traced)."""
    if isinstance(x, jax.Array):
        a = x
    else:
        try:
            a = np.asarray(x, np.float64)
        except (TypeError, ValueError):
            raise InvalidInput(f"{name} must be numbers (joint values), got {type(x).__name__} {str(x)[:60]!r}") from None
        if not np.isfinite(a).all():
            raise InvalidInput(f"{name} has a non-finite value at index {tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])}")
    if a.ndim < 1 or a.shape[-1] != dof:
        raise InvalidInput(f"{name} must end in {dof} joints, got shape {a.shape}")
    try:
        np.broadcast_shapes(a.shape[:-1], batch)
    except ValueError:
        raise InvalidInput(f"{name} of shape {a.shape} does not broadcast to the {batch} poses") from None
    return device_f32(a)


def wrap_near(q: jax.Array, q_ref: jax.Array, lower: jax.Array, upper: jax.Array) -> jax.Array:
    """Each joint of ``q`` moved by a multiple of 2π to the value nearest ``q_ref``, then by ±2π back
    inside the limits if that one is outside (joints with less than 2π of range may stay outside)."""
    two_pi = 2.0 * jnp.pi
    q = q + two_pi * jnp.round((q_ref - q) / two_pi)
    q = jnp.where(q > upper + 1e-6, q - two_pi, q)
    return jnp.where(q < lower - 1e-6, q + two_pi, q)


def within_limits(robot: Robot, q: jax.Array, lower: jax.Array | None = None, upper: jax.Array | None = None,
                  tol: float = 1e-6) -> jax.Array:
    """``(*B,)``: ``q (*B, dof)`` inside ``[lower, upper]`` (default: the joint limits) and the coupled limits."""
    lo = robot.lower if lower is None else lower
    hi = robot.upper if upper is None else upper
    ok = jnp.all((q >= lo - tol) & (q <= hi + tol), -1)
    if robot.coupled_A.shape[0]:
        s = q @ robot.coupled_A.T
        ok &= jnp.all((s >= robot.coupled_lower - tol) & (s <= robot.coupled_upper + tol), -1)
    return ok


def shift_for_coupling(robot: Robot, q: jax.Array) -> jax.Array:
    """For a joint with more than 2π of range that a coupled limit involves (the FANUC's J3), the 2π-equivalent
    nearest the reference may break the coupling while another one keeps it: take the first of
    ``q, q + 2π, q - 2π`` that satisfies the joint and coupled limits. ``q (*B, dof)``."""
    for j in robot.coupled_wide_joints:
        best = q
        for shift in (-2 * np.pi, 2 * np.pi):  # later candidates win only where the earlier ones fail
            cand = q.at[..., j].add(shift)
            best = jnp.where((~within_limits(robot, best) & within_limits(robot, cand))[..., None], cand, best)
        q = best
    return q


@jax.jit
def solve_ik_core(robot: Robot, T_world_tool: jax.Array, q_ref: jax.Array) -> tuple[jax.Array, jax.Array]:
    """The jitted core of `solve_ik` (no input checks): ``T (*B, 4, 4)``, ``q_ref (*B, dof)`` →
    ``q (*B, 8, dof)``, ``valid (*B, 8)``."""
    # Solver frames: T_ikbase_iktip = T_world_ikbase⁻¹ · T_world_tool · T_iktip_tool⁻¹ (rigid inverses).
    Rb, pb = robot.T_world_ikbase[:3, :3], robot.T_world_ikbase[:3, 3]
    Rt, pt = robot.T_iktip_tool[:3, :3], robot.T_iktip_tool[:3, 3]
    Rw, pw = T_world_tool[..., :3, :3], T_world_tool[..., :3, 3]
    R = Rb.T @ Rw @ Rt.T
    p = (pw - pb) @ Rb - jnp.einsum("...ij,j->...i", R, pt)
    if robot.ik_family == "ur":
        q, valid = ur_ik(robot.ik_params, R, p)
    elif robot.ik_family == "opw":
        q, valid = opw_ik(robot.ik_params, R, p)
    else:
        raise InvalidInput(f"robot {robot.name!r} has no analytic IK (family {robot.ik_family!r})")
    q = shift_for_coupling(robot, wrap_near(q, q_ref[..., None, :], robot.lower, robot.upper))
    return q, valid & within_limits(robot, q)


def solve_ik(robot: Robot, T_world_tool: object, q_ref: object | None = None) -> tuple[jax.Array, jax.Array]:
    """All analytic IK branches for tool poses ``(*batch, 4, 4)``.

    Returns ``q (*batch, 8, dof)`` and ``valid (*batch, 8)`` (reachable and inside the joint limits,
    coupled limits included). Joints with more than 2π of range are unwrapped to the value nearest
    ``q_ref`` (default: the robot's initial configuration).
    """
    if robot.ik_family not in ("ur", "opw"):
        raise InvalidInput(f"robot {robot.name!r} has no analytic IK; use solve_ik_numeric")
    T = check_poses(T_world_tool)
    ref = robot.q_initial if q_ref is None else check_joints(q_ref, "q_ref", robot.dof, T.shape[:-2])
    return solve_ik_core(robot, T, jnp.broadcast_to(ref, T.shape[:-2] + (robot.dof,)))


def select_branch(
    q: jax.Array, valid: jax.Array, q_ref: jax.Array, lower: jax.Array, upper: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """The valid branch inside ``[lower, upper]`` nearest ``q_ref`` (max-norm), per pose.

    ``q (*B, 8, dof)``, ``valid (*B, 8)`` → ``q (*B, dof)``, ``found (*B,)``.
    """
    ok = valid & jnp.all((q >= lower - 1e-6) & (q <= upper + 1e-6), -1)
    dist = jnp.where(ok, jnp.max(jnp.abs(q - q_ref[..., None, :]), -1), jnp.inf)
    i = jnp.argmin(dist, -1)
    best = jnp.take_along_axis(q, i[..., None, None], -2)[..., 0, :]
    return best, jnp.any(ok, -1)


def solve_ik_numeric(
    robot: Robot,
    T_world_tool: object,
    q0: object | None = None,
    *,
    iterations: int = 40,
    tol_pos: float = 1e-4,
    tol_rot: float = 1e-3,
) -> tuple[jax.Array, jax.Array]:
    """Damped-least-squares IK from seeds ``q0`` ``(*batch, dof)`` (default: the initial configuration).

    Returns ``q (*batch, dof)`` and ``converged (*batch,)`` (within ``tol_pos`` m and ``tol_rot`` rad).
    """
    T = check_poses(T_world_tool)
    batch = T.shape[:-2]
    seed = robot.q_initial if q0 is None else check_joints(q0, "q0", robot.dof, batch)
    seed = jnp.broadcast_to(seed, batch + (robot.dof,)).reshape(-1, robot.dof)
    q, ep, er = ik_numeric_core(robot, T.reshape(-1, 4, 4), seed, iterations=iterations)
    ok = (ep < tol_pos) & (er < tol_rot)
    return q.reshape(batch + (robot.dof,)), ok.reshape(batch)


__all__ = [
    "IK_FAMILIES",
    "IK_FRAMES",
    "NUM_BRANCHES",
    "check_ik_fits",
    "check_joints",
    "check_pose_array",
    "check_poses",
    "params_from_spec",
    "select_branch",
    "shift_for_coupling",
    "solve_ik",
    "solve_ik_core",
    "solve_ik_numeric",
    "within_limits",
    "wrap_near",
]
