"""Coordinates in which the tool stays vertical by construction ("tool-vertical charts").

Planning with the tool-vertical constraint by rejection sampling or by OMPL's projected state space
rarely succeeds (thesis Table 5.1 benchmark, `scripts/bench_thesis.py`). Both arm families have a
closed-form parameterisation of the gripper-down submanifold instead, so we plan in 4 coordinates ``u``:

* UR family: with ``q5 = ±π/2`` and ``q2 + q3 + q4 = C`` (the constant that matches the sign), the tool
  z axis is world −z for any ``q1, q2, q3, q6``; ``u = (q1, q2, q3, q6)``. The map is *linear*, so a
  straight joint-space segment between two chart states is vertical everywhere.
* OPW family (FANUC): the spherical wrist ``q4..q6`` follows in closed form from ``q1..q3`` and the
  desired tool orientation ``Rz(yaw) · R_down``; ``u = (q1, q2, q3, yaw)``, one fixed wrist branch. The
  map is non-linear, so stored paths are sampled densely in ``u``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxplan._pytree import pytree_dataclass, static
from jaxplan.errors import InvalidInput, RobotDescriptionError
from jaxplan.ik import select_branch, solve_ik_core, within_limits
from jaxplan.ik.opw import opw_wrist
from jaxplan.kinematics import tool_pose, tool_soa
from jaxplan.robot import Robot
from jaxplan.workspace import R_DOWN


@pytree_dataclass
class VerticalChart:
    """A tool-vertical parameterisation fixed by a reference configuration."""

    family: str = static()
    """``ur`` or ``opw``."""
    wrist_branch: int = static()
    """OPW: which of the two wrist solutions (0: raw θ5 ≥ 0)."""
    q5: jax.Array
    """UR: the wrist-2 value (±π/2 + 2πk) of the chart."""
    c234: jax.Array
    """UR: q2 + q3 + q4 on the chart."""
    wrist_ref: jax.Array
    """OPW: (3,) reference wrist angles used to pick the 2π-equivalents of q4..q6."""

    @property
    def linear(self) -> bool:
        """Whether joint-space interpolation between chart states stays on the chart."""
        return self.family == "ur"


def chart_for(robot: Robot, q_ref: object) -> VerticalChart:
    """The chart through the gripper-down configuration ``q_ref`` (e.g. the initial configuration)."""
    q = np.asarray(q_ref, np.float64)
    tilt = np.degrees(np.arccos(np.clip(-np.asarray(tool_pose(robot, q))[2, 2], -1, 1)))
    if tilt > 0.05:
        raise InvalidInput(f"reference configuration is not gripper-down (tilt {tilt:.3f}°)")
    if robot.ik_family == "ur":
        s = np.sin(q[4])
        if abs(abs(s) - 1.0) > 1e-5:
            raise InvalidInput(f"UR chart needs wrist_2 = ±π/2, got {q[4]:.6f}")
        return VerticalChart("ur", 0, jnp.float32(q[4]), jnp.float32(q[1] + q[2] + q[3]), jnp.zeros(3))
    if robot.ik_family == "opw":
        u = np.asarray(from_joints(robot, VerticalChart("opw", 0, jnp.float32(0), jnp.float32(0), jnp.zeros(3)), q))
        for branch in (0, 1):
            ch = VerticalChart("opw", branch, jnp.float32(0), jnp.float32(0), jnp.asarray(q[3:], jnp.float32))
            if np.abs(np.asarray(to_joints(robot, ch, u)) - q).max() < 1e-3:
                return ch
        raise InvalidInput("could not find the wrist branch of the reference configuration")
    raise RobotDescriptionError(f"robot {robot.name!r} (IK family {robot.ik_family!r}) has no tool-vertical chart")


def _wrap(x: jax.Array) -> jax.Array:
    return (x + jnp.pi) % (2 * jnp.pi) - jnp.pi


def to_joints(robot: Robot, chart: VerticalChart, u: jax.Array) -> jax.Array:
    """Chart coordinates ``u (*B, 4)`` → joints ``(*B, 6)`` (tool vertical by construction)."""
    u = jnp.asarray(u, jnp.float32)
    if chart.family == "ur":
        q4 = chart.c234 - u[..., 1] - u[..., 2]
        q5 = jnp.broadcast_to(chart.q5, q4.shape)
        return jnp.stack([u[..., 0], u[..., 1], u[..., 2], q4, q5, u[..., 3]], -1)
    c, s = jnp.cos(u[..., 3]), jnp.sin(u[..., 3])
    zero, one = jnp.zeros_like(c), jnp.ones_like(c)
    Rz = jnp.stack([jnp.stack([c, -s, zero], -1), jnp.stack([s, c, zero], -1), jnp.stack([zero, zero, one], -1)], -2)
    R_tool = Rz @ jnp.asarray(R_DOWN, jnp.float32)
    # Flange (IK tip) orientation: R_world_ikbase · R_tip · R_tip_tool = R_tool.
    Rb = robot.T_world_ikbase[:3, :3]
    Rt = robot.T_iktip_tool[:3, :3]
    R_tip = Rb.T @ R_tool @ Rt.T
    w, _ = opw_wrist(robot.ik_params, u[..., :3], R_tip)
    w = w[..., chart.wrist_branch, :]
    # Nearest 2π-equivalent of the reference wrist angles (J4/J6 have more than 2π of range).
    w = chart.wrist_ref + _wrap(w - chart.wrist_ref)
    return jnp.concatenate([u[..., :3], w], -1)


def from_joints(robot: Robot, chart: VerticalChart, q: jax.Array) -> jax.Array:
    """Joints ``(*B, 6)`` → chart coordinates ``(*B, 4)`` (the inverse of `to_joints` on the chart)."""
    q = jnp.asarray(q, jnp.float32)
    if chart.family == "ur":
        return jnp.stack([q[..., 0], q[..., 1], q[..., 2], q[..., 5]], -1)
    R, _ = tool_soa(robot, jnp.moveaxis(q, -1, 0))
    yaw = jnp.arctan2(R[3], R[0])
    return jnp.concatenate([q[..., :3], yaw[..., None]], -1)


def align_to_chart(robot: Robot, chart: VerticalChart, q: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Move IK solutions ``q (*B, 6)`` onto the chart's 2π-branch; ``on_chart (*B,)`` says which made it.

    UR: q5 must equal the chart's wrist-2 value mod 2π and q4 is shifted by 2πk so that
    q2 + q3 + q4 = C exactly. OPW: the wrist is recomputed from the chart and must match ``q``.
    """
    q = jnp.asarray(q, jnp.float32)
    if chart.family == "ur":
        d5 = _wrap(q[..., 4] - chart.q5)
        s234 = q[..., 1] + q[..., 2] + q[..., 3]
        d234 = _wrap(s234 - chart.c234)
        ok = (jnp.abs(d5) < 1e-3) & (jnp.abs(d234) < 1e-3)
        q4 = chart.c234 - q[..., 1] - q[..., 2]
        out = q.at[..., 3].set(q4).at[..., 4].set(chart.q5)
        return out, ok
    u = from_joints(robot, chart, q)
    back = to_joints(robot, chart, u)
    ok = jnp.max(jnp.abs(_wrap(back - q)), -1) < 1e-3
    return back, ok


# --------------------------------------------------------------------------------------------------
# Paths and targets on the chart


def realize(robot: Robot, chart: VerticalChart, corners: np.ndarray, resolution: float) -> np.ndarray:
    """Chart-state corners as joint waypoints ``(C, K, dof)`` → joint paths ``(C, T, dof)``.

    On a linear chart (UR) the corners already are exact waypoints. Otherwise the corners are
    densified in chart coordinates at ``resolution`` [rad] and mapped, so joint interpolation between
    the stored samples stays within the tilt tolerance (checked by the verification).
    """
    corners = np.asarray(corners, np.float32)
    if chart.linear:
        return corners.copy()
    C, K, _ = corners.shape
    u = np.asarray(from_joints(robot, chart, corners), np.float64)
    # The same number of samples per segment for every path (the largest step over the batch).
    d = np.abs(np.diff(u, axis=1)).max(axis=(0, 2)) if K > 1 else np.zeros(0)
    n = np.maximum(1, np.ceil(d / resolution - 1e-9)).astype(int)
    parts = [u[:, :1]]
    for k, nk in enumerate(n):
        t = (np.arange(1, nk + 1) / nk)[None, :, None]
        parts.append(u[:, k : k + 1] + (u[:, k + 1 : k + 2] - u[:, k : k + 1]) * t)
    q = np.array(to_joints(robot, chart, np.concatenate(parts, axis=1)), np.float32)  # a writable copy
    q[:, 0], q[:, -1] = corners[:, 0], corners[:, -1]
    return q


def chart_branch(robot: Robot, chart: VerticalChart, qs: jax.Array, valid: jax.Array, q_ref: jax.Array
                 ) -> tuple[jax.Array, jax.Array]:
    """Of IK branches ``qs (*B, 8, dof)`` / ``valid (*B, 8)``, the one on ``chart`` (moved onto its 2π-branch),
    inside the restrictions and the coupled limits, nearest ``q_ref (*B, dof)``: ``q (*B, dof)``, ``found (*B,)``."""
    qa, on = align_to_chart(robot, chart, qs)
    return select_branch(qa, valid & on & within_limits(robot, qa), q_ref, robot.restrict_lower, robot.restrict_upper)


@jax.jit
def chart_ik_core(robot: Robot, chart: VerticalChart, T: jax.Array, q_ref: jax.Array) -> tuple[jax.Array, jax.Array]:
    """The IK branch of tool poses ``T (*B, 4, 4)`` that lies on ``chart`` (`chart_branch`), nearest
    ``q_ref (*B, dof)``: ``q (*B, dof)``, ``found (*B,)``."""
    qs, valid = solve_ik_core(robot, T, q_ref)
    return chart_branch(robot, chart, qs, valid, q_ref)


def chart_ik(robot: Robot, chart: VerticalChart, T: object, q_ref: object) -> tuple[np.ndarray, np.ndarray]:
    """`chart_ik_core` for numpy inputs: ``T (*B, 4, 4)``, ``q_ref (dof,)`` or ``(*B, dof)``."""
    T = jnp.asarray(T, jnp.float32)
    ref = jnp.broadcast_to(jnp.asarray(q_ref, jnp.float32), T.shape[:-2] + (robot.dof,))
    q, found = chart_ik_core(robot, chart, T, ref)
    return np.asarray(q), np.asarray(found)


def chart_bounds(robot: Robot, chart: VerticalChart, u0: np.ndarray, u1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The box in chart coordinates a planner samples for a motion ``u0 → u1`` (both ``(4,)``): the
    restrictions of the first three joints; the fourth coordinate (wrist 3 / yaw) at most a half turn
    beyond the endpoints (more is never needed)."""
    lo = np.asarray(robot.restrict_lower, np.float64)[:4].copy()
    hi = np.asarray(robot.restrict_upper, np.float64)[:4].copy()
    if chart.family == "ur":
        lo[3], hi[3] = robot.restrict_lower[5], robot.restrict_upper[5]
    else:
        lo[3], hi[3] = -10.0, 10.0
    lo[3] = max(lo[3], min(u0[3], u1[3]) - np.pi)
    hi[3] = min(hi[3], max(u0[3], u1[3]) + np.pi)
    return np.minimum(lo, np.minimum(u0, u1)), np.maximum(hi, np.maximum(u0, u1))


__all__ = ["VerticalChart", "align_to_chart", "chart_bounds", "chart_branch", "chart_for", "chart_ik", "chart_ik_core", "from_joints",
           "realize", "to_joints"]
