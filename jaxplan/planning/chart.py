"""Coordinates in which the tool stays vertical by construction ("tool-vertical charts").

Planning with the tool-vertical constraint by rejection sampling or by OMPL's projected state space
rarely succeeds (thesis Table 5.1 benchmark, `jaxplan/bench/thesis/`). Both arm families have a
closed-form parameterisation of the gripper-down submanifold instead, so we plan in 4 coordinates ``u``:

* UR family: with ``q5 = ±π/2`` and ``q2 + q3 + q4 = C`` (the constant that matches the sign), the tool
  z axis is world −z for any ``q1, q2, q3, q6``; ``u = (q1, q2, q3, q6)``. The map is *linear*, so a
  straight joint-space segment between two chart states is vertical everywhere.
* OPW family (FANUC): the spherical wrist ``q4..q6`` follows in closed form from ``q1..q3`` and the
  desired tool orientation ``Rz(yaw) · R_down``; ``u = (q1, q2, q3, yaw)``, one fixed wrist branch. The
  map is non-linear, so stored paths are sampled densely in ``u``.
* Generic (any other 6R arm, e.g. the xArm6, IK family ``numeric``): the same coordinates, with the wrist
  solved from the robot's own constant transforms by the Paden–Kahan subproblems (`jaxplan.ik.subproblems`):
  the tool orientation is ``R_0..3(q1, q2, q3) · C4 Rz(q4) C5 Rz(q5) C6 Rz(q6) · R_tool``, i.e. three
  rotations about known axes. Where ``u`` asks for an orientation the wrist cannot reach, `to_joints`
  returns NaN, which every check rejects. Tool poses are mapped to the chart by a 3-D Newton solve on
  ``(q1, q2, q3)`` for the tool position (`chart_newton`) from several seeds.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxplan._arrays import device_f32
from jaxplan._pytree import pytree_dataclass, static
from jaxplan.errors import InvalidInput, RobotDescriptionError
from jaxplan.ik import select_branch, solve_ik_core, within_limits
from jaxplan.ik.opw import opw_wrist
from jaxplan.ik.subproblems import rotation_matrix, subproblem1, subproblem2
from jaxplan.kinematics import link_pose_host, tool_soa
from jaxplan.paths import sample_positions
from jaxplan.robot import Robot
from jaxplan.workspace import R_DOWN


@pytree_dataclass
class VerticalChart:
    """A tool-vertical parameterisation fixed by a reference configuration."""

    family: str = static()
    """``ur``, ``opw`` or ``generic``."""
    wrist_branch: int = static()
    """OPW / generic: which of the two wrist solutions (OPW 0: raw θ5 ≥ 0; generic 0: subproblem 2's + root)."""
    q5: jax.Array
    """UR: the wrist-2 value (±π/2 + 2πk) of the chart."""
    c234: jax.Array
    """UR: q2 + q3 + q4 on the chart."""
    wrist_ref: jax.Array
    """OPW / generic: (3,) reference wrist angles used to pick the 2π-equivalents of q4..q6."""

    @property
    def linear(self) -> bool:
        """Whether joint-space interpolation between chart states stays on the chart."""
        return self.family == "ur"


def chart_for(robot: Robot, q_ref: object) -> VerticalChart:
    """The chart through the gripper-down configuration ``q_ref`` (e.g. the initial configuration)."""
    q = np.asarray(q_ref, np.float64)
    tilt = np.degrees(np.arccos(np.clip(-link_pose_host(robot, q[None], len(robot.link_names) - 1)[0, 2, 2], -1, 1)))
    if tilt > 0.05:
        raise InvalidInput(f"reference configuration is not gripper-down (tilt {tilt:.3f}°)")
    if robot.ik_family == "ur":
        s = np.sin(q[4])
        if abs(abs(s) - 1.0) > 1e-5:
            raise InvalidInput(f"UR chart needs wrist_2 = ±π/2, got {q[4]:.6f}")
        return VerticalChart("ur", 0, jnp.float32(q[4]), jnp.float32(q[1] + q[2] + q[3]), jnp.zeros(3))
    if robot.ik_family != "opw" and (robot.dof != 6 or robot.link_frame[-1] != robot.dof):
        raise RobotDescriptionError(f"robot {robot.name!r}: a tool-vertical chart needs 6 joints and the tool after "
                                    "the last one")
    family = "opw" if robot.ik_family == "opw" else "generic"
    # The jitted, padded maps (programs the planners compile anyway, kept in the persistent cache), not eager
    # ones: eagerly, each of the maps' few hundred operations compiles on its own in every new process.
    u = chart_from_joints(robot, VerticalChart(family, 0, jnp.float32(0), jnp.float32(0), jnp.zeros(3)), q[None])
    for branch in (0, 1):
        ch = VerticalChart(family, branch, jnp.float32(0), jnp.float32(0), device_f32(q[3:]))
        back = chart_to_joints(robot, ch, u)[0]
        if np.all(np.isfinite(back)) and np.abs(back - q).max() < 1e-3:
            return ch
    if family == "opw":
        raise InvalidInput("could not find the wrist branch of the reference configuration")
    raise InvalidInput(f"robot {robot.name!r}: the reference configuration {q.tolist()} is on neither wrist branch "
                       "of the generic chart (wrist at a singularity?)")


def _wrap(x: jax.Array) -> jax.Array:
    return (x + jnp.pi) % (2 * jnp.pi) - jnp.pi


def _rz(theta: jax.Array) -> jax.Array:
    """``Rz(theta)`` as ``(*B, 3, 3)``."""
    c, s = jnp.cos(theta), jnp.sin(theta)
    zero, one = jnp.zeros_like(c), jnp.ones_like(c)
    return jnp.stack([jnp.stack([c, -s, zero], -1), jnp.stack([s, c, zero], -1), jnp.stack([zero, zero, one], -1)], -2)


def generic_wrist(robot: Robot, branch: int, q123: jax.Array, R_tool: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Joints 4–6 ``(*B, 3)`` that give the tool orientation ``R_tool (*B, 3, 3)`` after joints 1–3 ``q123 (*B, 3)``,
    from the robot's constant transforms alone; ``valid (*B,)`` False where the wrist cannot reach it.

    ``R_0..3 · C4 Rz(q4) C5 Rz(q5) C6 Rz(q6) · R_ft = R_tool``. With ``A = C4ᵀ R_0..3ᵀ R_tool R_ftᵀ`` and
    ``BC = C5 C6``: ``Rz(q4) Rot(b, q5) Rot(c, q6) = A BCᵀ =: N`` with ``b = C5 e_z``, ``c = BC e_z``; applied to
    ``c`` that is subproblem 2 for ``(q4, q5)``, then ``Rot(c, q6) = Rot(b, q5)ᵀ Rz(q4)ᵀ N`` is subproblem 1."""
    R0 = jnp.broadcast_to(jnp.eye(3, dtype=jnp.float32), q123.shape[:-1] + (3, 3))
    for i in range(3):
        R0 = R0 @ robot.C_R[i] @ _rz(q123[..., i])
    R_ft = robot.T_frame_tool[:3, :3]
    A = robot.C_R[3].T @ jnp.swapaxes(R0, -1, -2) @ R_tool @ R_ft.T
    B5, BC = robot.C_R[4], robot.C_R[4] @ robot.C_R[5]
    N = A @ BC.T
    ez = jnp.broadcast_to(jnp.array([0.0, 0.0, 1.0], jnp.float32), q123.shape)
    b = jnp.broadcast_to(B5[:, 2], q123.shape)
    c = jnp.broadcast_to(BC[:, 2], q123.shape)
    d = jnp.einsum("...ij,...j->...i", N, c)
    q4, q5, ok = subproblem2(ez, b, c, d, 1.0 if branch == 0 else -1.0)
    K = jnp.swapaxes(rotation_matrix(b, q5), -1, -2) @ jnp.swapaxes(_rz(q4), -1, -2) @ N
    v = jnp.broadcast_to(BC[:, 0], q123.shape)  # a unit vector normal to c
    q6 = subproblem1(c, v, jnp.einsum("...ij,...j->...i", K, v))
    return jnp.stack([q4, q5, q6], -1), ok & jnp.isfinite(q6)


def to_joints(robot: Robot, chart: VerticalChart, u: jax.Array) -> jax.Array:
    """Chart coordinates ``u (*B, 4)`` → joints ``(*B, 6)`` (tool vertical by construction)."""
    u = jnp.asarray(u, jnp.float32)
    if chart.family == "ur":
        q4 = chart.c234 - u[..., 1] - u[..., 2]
        q5 = jnp.broadcast_to(chart.q5, q4.shape)
        return jnp.stack([u[..., 0], u[..., 1], u[..., 2], q4, q5, u[..., 3]], -1)
    R_tool = _rz(u[..., 3]) @ jnp.asarray(R_DOWN, jnp.float32)
    if chart.family == "generic":
        w, ok = generic_wrist(robot, chart.wrist_branch, u[..., :3], R_tool)
        w = chart.wrist_ref + _wrap(w - chart.wrist_ref)
        return jnp.where(ok[..., None], jnp.concatenate([u[..., :3], w], -1), jnp.nan)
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


@jax.jit
def align_to_chart(robot: Robot, chart: VerticalChart, q: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Move IK solutions ``q (*B, 6)`` onto the chart's 2π-branch; ``on_chart (*B,)`` says which made it.

    UR: q5 must equal the chart's wrist-2 value mod 2π and q4 is shifted by 2πk so that
    q2 + q3 + q4 = C exactly. OPW: the wrist is recomputed from the chart and must match ``q``.
    """
    # Jitted: callers on the host (one grasp configuration at a time) reuse one compiled function per shape
    # instead of running op by op, whose FK loop (`lax.map`) compiled anew on every call.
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
# Padded, compiled maps (an OMPL edge or a batch of any length reuses the compiled code)

to_joints_core = jax.jit(to_joints)
from_joints_core = jax.jit(from_joints)


MAX_BATCH = 16384
"""Larger inputs of the chart maps run in chunks of this many states: sizes 64 … `MAX_BATCH` are all that
compile (`jaxplan.pick.PickPlanner.warm_up` compiles them)."""


def padded_size(n: int) -> int:
    """The batch size ``n`` states are padded to (64, 256, 1024, 4096, `MAX_BATCH`): five shapes, so five
    compilations per map (a generic chart's map takes 1–2 s to compile here and 0.3–0.7 µs per state to run,
    so padding up to 4× costs less than compiling the sizes in between)."""
    bits = max(0, (n - 1).bit_length())
    return min(MAX_BATCH, max(64, 1 << (bits + bits % 2)))


def _padded(core, robot: Robot, chart: VerticalChart, X: np.ndarray, width: int, out: int) -> np.ndarray:
    X = np.asarray(X, np.float32).reshape(-1, width)
    n = len(X)
    if n == 0:
        return np.zeros((0, out), np.float32)
    if n > MAX_BATCH:
        return np.concatenate([_padded(core, robot, chart, X[s: s + MAX_BATCH], width, out)
                               for s in range(0, n, MAX_BATCH)])
    P = np.empty((padded_size(n), width), np.float32)
    P[:n], P[n:] = X, X[-1]
    return np.array(core(robot, chart, P))[:n]


def chart_to_joints(robot: Robot, chart: VerticalChart, U: np.ndarray) -> np.ndarray:
    """`to_joints` of ``U (K, 4)`` → ``(K, 6)`` (a writable array), compiled for padded sizes."""
    return _padded(to_joints_core, robot, chart, U, 4, robot.dof)


def chart_from_joints(robot: Robot, chart: VerticalChart, Q: np.ndarray) -> np.ndarray:
    """`from_joints` of ``Q (K, 6)`` → ``(K, 4)``, compiled for padded sizes."""
    return _padded(from_joints_core, robot, chart, Q, robot.dof, 4)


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
    C, K, dof = corners.shape
    u = chart_from_joints(robot, chart, corners.reshape(-1, dof)).reshape(C, K, 4).astype(np.float64)
    # The same number of samples per segment for every path (the largest step over the batch).
    d = np.abs(np.diff(u, axis=1)).max(axis=(0, 2)) if K > 1 else np.zeros(0)
    n = np.maximum(1, np.ceil(d / resolution - 1e-9)).astype(int)
    parts = [u[:, :1]]
    for k, nk in enumerate(n):
        t = (np.arange(1, nk + 1) / nk)[None, :, None]
        parts.append(u[:, k : k + 1] + (u[:, k + 1 : k + 2] - u[:, k : k + 1]) * t)
    dense = np.concatenate(parts, axis=1)
    q = chart_to_joints(robot, chart, dense.reshape(-1, 4)).reshape(C, dense.shape[1], dof)
    q[:, 0], q[:, -1] = corners[:, 0], corners[:, -1]
    return q


def realize_lines(robot: Robot, chart: VerticalChart, a: np.ndarray, b: np.ndarray, resolution: float) -> list[np.ndarray]:
    """The straight chart motions ``a[i] → b[i]`` (joint configurations ``(C, dof)``) as joint paths, each densified
    at ``resolution`` [rad] on its own: path ``i`` is ``(T_i, dof)``, its ends exactly ``a[i]`` and ``b[i]``.

    `realize` gives every path of a batch the samples of its longest one; for the lines of one pick (a few long
    ones from the start, many short ones from nearby cells) that maps most states for nothing. Here all samples go
    through one chart map call."""
    a, b = np.asarray(a, np.float64).reshape(-1, robot.dof), np.asarray(b, np.float64).reshape(-1, robot.dof)
    if chart.linear or len(a) == 0:
        return list(np.stack([a, b], axis=1))  # (C, 2, dof) in one call: path i is row i
    u = chart_from_joints(robot, chart, np.concatenate([a, b])).astype(np.float64)
    ua, ub = u[: len(a)], u[len(a):]
    n = np.maximum(1, np.ceil(np.abs(ub - ua).max(axis=1) / resolution - 1e-9)).astype(np.int64)
    owner = np.repeat(np.arange(len(a)), n + 1)
    t = sample_positions(owner, len(a))[0] / n[owner]
    q = chart_to_joints(robot, chart, ua[owner] + (ub - ua)[owner] * t[:, None]).astype(np.float64)
    out = np.split(q, np.cumsum(n + 1)[:-1])
    for p, x, y in zip(out, a, b):
        p[0], p[-1] = x, y
    return out


def chart_branch(robot: Robot, chart: VerticalChart, qs: jax.Array, valid: jax.Array, q_ref: jax.Array
                 ) -> tuple[jax.Array, jax.Array]:
    """Of IK branches ``qs (*B, 8, dof)`` / ``valid (*B, 8)``, the one on ``chart`` (moved onto its 2π-branch),
    inside the restrictions and the coupled limits, nearest ``q_ref (*B, dof)``: ``q (*B, dof)``, ``found (*B,)``."""
    qa, on = align_to_chart(robot, chart, qs)
    return select_branch(qa, valid & on & within_limits(robot, qa), q_ref, robot.restrict_lower, robot.restrict_upper)


NEWTON_SEEDS = ((0.0, 0.0), (0.4, 0.0), (-0.4, 0.0), (0.0, 0.6), (0.0, -0.6), (0.4, -0.8), (-0.4, 0.8), (0.8, -1.2))
"""(Δq2, Δq3) offsets of the seeds of `chart_newton` from the reference (q1 turned towards the target)."""


_FD_H = 1e-3
"""Forward-difference step of `chart_newton`'s Jacobian [rad]."""
_FD_STEPS = np.concatenate([np.zeros((1, 3)), _FD_H * np.eye(3)]).astype(np.float32)


def chart_newton(robot: Robot, chart: VerticalChart, T: jax.Array, q_ref: jax.Array, iterations: int = 30,
                 tol: float = 1e-4) -> tuple[jax.Array, jax.Array]:
    """Tool poses ``T (*B, 4, 4)`` (gripper down) on a generic chart: ``(q1, q2, q3)`` with the tool at ``T``'s
    position, the wrist from `generic_wrist` for ``T``'s yaw, by damped Gauss–Newton from the seeds
    `NEWTON_SEEDS` around ``q_ref (*B, dof)``. Returns ``q (*B, S, dof)`` and ``converged (*B, S)`` (within
    ``tol`` m, wrist reachable), one slot per seed, like the branches of a closed form."""
    yaw = jnp.arctan2(T[..., 1, 0], T[..., 0, 0])
    target = T[..., :3, 3]
    lo, hi = robot.lower[:3], robot.upper[:3]

    def position(q123, yaw_):
        q = to_joints(robot, chart, jnp.concatenate([q123, yaw_[None]]))
        _, p = tool_soa(robot, q)
        return jnp.stack(p), q

    def solve_one(q123, yaw_, tgt):
        def step(_, x):
            # Forward differences in one batched evaluation (4 positions): the same steps as the exact Jacobian
            # to float32 precision, at a third of the compile time of `jax.jacfwd` through the chart and FK.
            P = jax.vmap(lambda y: position(y, yaw_)[0])(x[None] + _FD_STEPS)
            e = P[0] - tgt
            J = (P[1:] - P[0]).T / _FD_H
            dx = -jnp.linalg.solve(J.T @ J + 1e-6 * jnp.eye(3), J.T @ e)
            dx = jnp.where(jnp.all(jnp.isfinite(dx)), dx, 0.0)
            dx = dx * jnp.minimum(1.0, 0.3 / jnp.maximum(jnp.max(jnp.abs(dx)), 1e-12))
            return jnp.clip(x + dx, lo, hi)

        x = jax.lax.fori_loop(0, iterations, step, q123)
        p, q = position(x, yaw_)
        ok = jnp.all(jnp.isfinite(q)) & (jnp.linalg.norm(p - tgt) < tol)
        return jnp.where(ok, q, 0.0), ok

    # Seeds: the reference turned about the base towards the target, plus offsets of q2, q3.
    _, p_ref = tool_soa(robot, jnp.moveaxis(q_ref, -1, 0))
    turn = jnp.arctan2(target[..., 1], target[..., 0]) - jnp.arctan2(p_ref[1], p_ref[0])
    base = jnp.stack([q_ref[..., 0] + turn, q_ref[..., 1], q_ref[..., 2]], -1)
    off = jnp.asarray([[0.0, a, b] for a, b in NEWTON_SEEDS], jnp.float32)
    seeds = jnp.clip(base[..., None, :] + off, lo, hi)  # (*B, S, 3)
    S = off.shape[0]
    flat = seeds.reshape(-1, 3)
    yaws = jnp.repeat(yaw.reshape(-1), S)
    tgts = jnp.repeat(target.reshape(-1, 3), S, axis=0)
    q, ok = jax.vmap(solve_one)(flat, yaws, tgts)
    q = q.reshape(seeds.shape[:-1] + (robot.dof,))
    ok = ok.reshape(seeds.shape[:-1]) & within_limits(robot, q)
    return q, ok


def chart_solutions(robot: Robot, chart: VerticalChart, T: jax.Array, q_ref: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Candidate configurations of tool poses ``T (*B, 4, 4)``: the closed-form branches (UR, OPW) or the
    Newton solutions from several seeds (generic chart): ``q (*B, K, dof)``, ``valid (*B, K)``."""
    if chart.family == "generic":
        return chart_newton(robot, chart, T, q_ref)
    return solve_ik_core(robot, T, q_ref)


@jax.jit
def chart_ik_core(robot: Robot, chart: VerticalChart, T: jax.Array, q_ref: jax.Array
                  ) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The IK solution of tool poses ``T (*B, 4, 4)`` that lies on ``chart`` (`chart_branch`), nearest
    ``q_ref (*B, dof)``: ``q (*B, dof)``, ``found (*B,)``, and ``any_ik (*B,)``: whether any solution exists
    inside the joint limits at all (on the chart or not)."""
    qs, valid = chart_solutions(robot, chart, T, q_ref)
    q, found = chart_branch(robot, chart, qs, valid, q_ref)
    return q, found, jnp.any(valid, -1)


def chart_ik(robot: Robot, chart: VerticalChart, T: object, q_ref: object) -> tuple[np.ndarray, np.ndarray]:
    """`chart_ik_core` for numpy inputs: ``T (*B, 4, 4)``, ``q_ref (dof,)`` or ``(*B, dof)``."""
    T = jnp.asarray(T, jnp.float32)
    ref = jnp.broadcast_to(jnp.asarray(q_ref, jnp.float32), T.shape[:-2] + (robot.dof,))
    q, found, _ = chart_ik_core(robot, chart, T, ref)
    return np.asarray(q), np.asarray(found)


def chart_bounds(robot: Robot, chart: VerticalChart, u0: np.ndarray, u1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The box in chart coordinates a planner samples for a motion ``u0 (4,)`` → ``u1`` (one goal ``(4,)`` or a
    goal set ``(G, 4)``: the box holds every goal): the restrictions of the first three joints; the fourth
    coordinate (wrist 3 / yaw) at most a half turn beyond the endpoints (more is never needed)."""
    ends = np.concatenate([np.asarray(u0, np.float64)[None], np.atleast_2d(np.asarray(u1, np.float64))])
    emin, emax = ends.min(0), ends.max(0)
    rlo, rhi = np.asarray(robot.restrict_lower, np.float64), np.asarray(robot.restrict_upper, np.float64)  # host
    lo, hi = rlo[:4].copy(), rhi[:4].copy()
    if chart.family == "ur":
        lo[3], hi[3] = rlo[5], rhi[5]
    else:
        lo[3], hi[3] = -10.0, 10.0
    lo[3] = max(lo[3], emin[3] - np.pi)
    hi[3] = min(hi[3], emax[3] + np.pi)
    return np.minimum(lo, emin), np.maximum(hi, emax)


__all__ = ["VerticalChart", "align_to_chart", "chart_bounds", "chart_branch", "chart_for", "chart_ik", "chart_ik_core",
           "chart_from_joints", "chart_newton", "chart_solutions", "chart_to_joints",
           "from_joints_core", "generic_wrist", "padded_size", "to_joints_core", "from_joints",
           "realize", "realize_lines", "to_joints"]
