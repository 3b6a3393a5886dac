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

from jaxplan.ik.numeric import ik_numeric_core
from jaxplan.robot import Robot

NUM_BRANCHES = 8


def params_from_spec(family: str, spec: dict[str, Any], robot_name: str) -> Any:
    """IK parameters from a robot.toml ``[ik]`` table."""
    if family == "ur":
        from jaxplan.ik.ur import URParams

        keys = ("d1", "a2", "a3", "d4", "d5", "d6")
        missing = [k for k in keys if k not in spec]
        if missing:
            raise ValueError(f"{robot_name}: [ik] family 'ur' needs keys {missing}")
        return URParams(*(jnp.float32(spec[k]) for k in keys))
    if family == "opw":
        from jaxplan.ik.opw import OPWParams

        keys = ("a1", "a2", "b", "c1", "c2", "c3", "c4", "joint_offsets", "joint_sign_corrections")
        missing = [k for k in keys if k not in spec]
        if missing:
            raise ValueError(f"{robot_name}: [ik] family 'opw' needs keys {missing}")
        vals = [jnp.float32(spec[k]) for k in keys[:7]]
        off = jnp.asarray(spec["joint_offsets"], jnp.float32)
        sgn = jnp.asarray(spec["joint_sign_corrections"], jnp.float32)
        if off.shape != (6,) or sgn.shape != (6,):
            raise ValueError(f"{robot_name}: [ik] joint_offsets and joint_sign_corrections need 6 values")
        return OPWParams(*vals, off, sgn)
    raise ValueError(f"{robot_name}: unknown IK family {family!r}; known: 'ur', 'opw', 'numeric'")


def check_poses(T: object) -> jax.Array:
    """Validate ``(*batch, 4, 4)`` poses: shape, finiteness, rotation part orthonormal."""
    a = np.asarray(T, dtype=np.float64)
    if a.ndim < 2 or a.shape[-2:] != (4, 4):
        raise ValueError(f"poses must have shape (*batch, 4, 4), got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"pose array has a non-finite value at index {tuple(int(i) for i in bad)}")
    R = a[..., :3, :3]
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max() if a.size else 0.0
    if err > 1e-4:
        raise ValueError(f"pose rotation is not orthonormal (max |RᵀR − I| = {err:.3g})")
    return jnp.asarray(a, jnp.float32)


def wrap_near(q: jax.Array, q_ref: jax.Array, lower: jax.Array, upper: jax.Array) -> jax.Array:
    """Each joint of ``q`` moved by a multiple of 2π to the value nearest ``q_ref``, then by ±2π back
    inside the limits if that one is outside (joints with less than 2π of range may stay outside)."""
    two_pi = 2.0 * jnp.pi
    q = q + two_pi * jnp.round((q_ref - q) / two_pi)
    q = jnp.where(q > upper + 1e-6, q - two_pi, q)
    return jnp.where(q < lower - 1e-6, q + two_pi, q)


@jax.jit
def _solve(robot: Robot, T_world_tool: jax.Array, q_ref: jax.Array) -> tuple[jax.Array, jax.Array]:
    # Solver frames: T_ikbase_iktip = T_world_ikbase⁻¹ · T_world_tool · T_iktip_tool⁻¹ (rigid inverses).
    Rb, pb = robot.T_world_ikbase[:3, :3], robot.T_world_ikbase[:3, 3]
    Rt, pt = robot.T_iktip_tool[:3, :3], robot.T_iktip_tool[:3, 3]
    Rw, pw = T_world_tool[..., :3, :3], T_world_tool[..., :3, 3]
    R = Rb.T @ Rw @ Rt.T
    p = (pw - pb) @ Rb - jnp.einsum("...ij,j->...i", R, pt)
    if robot.ik_family == "ur":
        from jaxplan.ik.ur import ur_ik

        q, valid = ur_ik(robot.ik_params, R, p)
    elif robot.ik_family == "opw":
        from jaxplan.ik.opw import opw_ik

        q, valid = opw_ik(robot.ik_params, R, p)
    else:
        raise ValueError(f"robot {robot.name!r} has no analytic IK (family {robot.ik_family!r})")
    q = wrap_near(q, q_ref[..., None, :], robot.lower, robot.upper)
    inside = jnp.all((q >= robot.lower - 1e-6) & (q <= robot.upper + 1e-6), -1)
    return q, valid & inside


def solve_ik(robot: Robot, T_world_tool: object, q_ref: object | None = None) -> tuple[jax.Array, jax.Array]:
    """All analytic IK branches for tool poses ``(*batch, 4, 4)``.

    Returns ``q (*batch, 8, dof)`` and ``valid (*batch, 8)`` (reachable and inside the joint limits).
    Joints with more than 2π of range are unwrapped to the value nearest ``q_ref`` (default: the
    robot's initial configuration).
    """
    if robot.ik_family not in ("ur", "opw"):
        raise ValueError(f"robot {robot.name!r} has no analytic IK; use solve_ik_numeric")
    T = check_poses(T_world_tool)
    ref = robot.q_initial if q_ref is None else jnp.asarray(q_ref, jnp.float32)
    if ref.shape[-1] != robot.dof:
        raise ValueError(f"q_ref must end in {robot.dof} joints, got shape {ref.shape}")
    return _solve(robot, T, jnp.broadcast_to(ref, T.shape[:-2] + (robot.dof,)))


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
    seed = robot.q_initial if q0 is None else jnp.asarray(q0, jnp.float32)
    seed = jnp.broadcast_to(seed, batch + (robot.dof,)).reshape(-1, robot.dof)
    q, ep, er = ik_numeric_core(robot, T.reshape(-1, 4, 4), seed, iterations=iterations)
    ok = (ep < tol_pos) & (er < tol_rot)
    return q.reshape(batch + (robot.dof,)), ok.reshape(batch)
