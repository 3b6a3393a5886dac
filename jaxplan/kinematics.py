"""Batched forward kinematics, tool tilt and the geometric Jacobian.

The hot core works on a structure-of-arrays layout: ``q`` is ``(dof, B)`` and every rotation entry is
its own ``(B,)`` array, so one FK is a few hundred fused elementwise operations (on this 2-core CPU that
layout ran ~9x faster than batched 4x4 matmuls). The public functions take the usual ``(*batch, dof)``
layout, check it, and transpose once.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxplan._arrays import device_f32
from jaxplan.errors import InvalidInput
from jaxplan.robot import Robot

# A frame in SoA form: (R, p) with R a 9-tuple (row-major) and p a 3-tuple of equally shaped arrays.
Frame = tuple[tuple[jax.Array, ...], tuple[jax.Array, ...]]


def sparse_term(x, code: int, value):
    """``x * value`` where the static ``code`` says value is 0 / ±1 / general; None for a zero term."""
    if code == 0 or (isinstance(x, float) and x == 0.0):
        return None
    if code == 1:
        return x
    if code == -1:
        return -x
    return x * value


def sparse_sum(*terms):
    out = None
    for t in terms:
        if t is not None:
            out = t if out is None else out + t
    return 0.0 if out is None else out


def _compose(frame: Frame, R_c: jax.Array, p_c: jax.Array, code: tuple[int, ...]) -> Frame:
    """``frame · (R_c, p_c)`` skipping the terms whose static ``code`` (9 R + 3 p entries) is 0 / ±1."""
    R, p = frame
    Rn = tuple(
        sparse_sum(*(sparse_term(R[3 * a + k], code[3 * k + b], R_c[k, b]) for k in range(3))) for a in range(3) for b in range(3)
    )
    pn = tuple(sparse_sum(p[a], *(sparse_term(R[3 * a + k], code[9 + k], p_c[k]) for k in range(3))) for a in range(3))
    return Rn, pn


def _cos_sin(q: jax.Array) -> jax.Array:
    """``(dof, *B)`` → ``(dof, 2, *B)`` cosines and sines, materialised.

    Computed in a `lax.map` on purpose: XLA's CPU fusion otherwise re-evaluates each sin/cos once per
    consumer (66 instead of 6 sines for one UR10 FK, measured), and the trigonometry dominates the FK.
    """
    return jax.lax.map(_cos_sin_row, q)


def _cos_sin_row(row: jax.Array) -> jax.Array:
    # Module level, not a lambda: an eager (un-jitted) FK call then reuses the traced loop body and its
    # compiled scan instead of compiling a new one per call (found as repeated compiles after warm-up).
    return jnp.stack([jnp.cos(row), jnp.sin(row)])


def frames_soa(robot: Robot, q: jax.Array) -> list[Frame]:
    """Internal frames ``F_0 .. F_dof`` in the world for ``q`` of shape ``(dof, *B)``.

    ``F_0`` is the root (identity as Python scalars, so XLA folds it away). Each joint is
    ``F_i = F_{i-1} · C_i · Rz(q_i)``; the zero and unit entries of ``C_i`` cost nothing.
    """
    R = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    frame: Frame = (R, (0.0, 0.0, 0.0))
    out: list[Frame] = [frame]
    cs = _cos_sin(q)
    for i in range(robot.dof):
        Rc, p = _compose(frame, robot.C_R[i], robot.C_p[i], robot.C_pattern[i])
        c, s = cs[i, 0], cs[i, 1]
        # Rz(q) turns columns 0 and 1; column 2 (the joint axis) stays.
        R = tuple(
            v
            for a in range(3)
            for v in (Rc[3 * a] * c + Rc[3 * a + 1] * s, Rc[3 * a + 1] * c - Rc[3 * a] * s, Rc[3 * a + 2])
        )
        frame = (R, p)
        out.append(frame)
    return out


def link_soa(robot: Robot, frames: list[Frame], link: int) -> Frame:
    """World frame of link ``link`` (index into ``robot.link_names``)."""
    T = robot.T_frame_link[link]
    return _compose(frames[robot.link_frame[link]], T[:3, :3], T[:3, 3], robot.link_pattern[link])


def tool_soa(robot: Robot, q: jax.Array) -> Frame:
    """Tool frame for ``q`` of shape ``(dof, *B)``."""
    return link_soa(robot, frames_soa(robot, q), len(robot.link_names) - 1)


def tilt_cos_soa(robot: Robot, q: jax.Array) -> jax.Array:
    """cos(tilt) = −(tool z)·(world z); 1 when the tool points straight down."""
    (R, _) = tool_soa(robot, q)
    return -R[8]


def _to_matrix(frame: Frame, batch_shape: tuple[int, ...]) -> jax.Array:
    """SoA frame → ``(*batch, 4, 4)``."""
    R, p = frame
    b = lambda x: jnp.broadcast_to(jnp.asarray(x, jnp.float32), batch_shape)  # noqa: E731
    m = [R[0], R[1], R[2], p[0], R[3], R[4], R[5], p[1], R[6], R[7], R[8], p[2], 0.0, 0.0, 0.0, 1.0]
    return jnp.moveaxis(jnp.stack([b(v) for v in m]), 0, -1).reshape(batch_shape + (4, 4))


def check_q(robot: Robot, q: object) -> jax.Array:
    """Validate a joint array ``(*batch, dof)``: shape and finiteness, with a clear error."""
    a = np.asarray(q) if not isinstance(q, jax.Array) else q
    if a.ndim < 1 or a.shape[-1] != robot.dof:
        raise InvalidInput(f"joint array must have shape (*batch, {robot.dof}), got {tuple(a.shape)}")
    finite = bool(jnp.all(jnp.isfinite(a))) if isinstance(a, jax.Array) else bool(np.all(np.isfinite(a)))
    if not finite:
        bad = np.argwhere(~np.isfinite(np.asarray(a)))[0]
        raise InvalidInput(f"joint array has a non-finite value at index {tuple(int(i) for i in bad)}")
    return device_f32(a)


@jax.jit
def tool_pose_core(robot: Robot, q: jax.Array) -> jax.Array:
    qT = jnp.moveaxis(q, -1, 0)
    return _to_matrix(tool_soa(robot, qT), q.shape[:-1])


@jax.jit
def link_poses_core(robot: Robot, q: jax.Array) -> jax.Array:
    qT = jnp.moveaxis(q, -1, 0)
    frames = frames_soa(robot, qT)
    mats = [_to_matrix(link_soa(robot, frames, i), q.shape[:-1]) for i in range(len(robot.link_names))]
    return jnp.stack(mats, -3)


def tool_pose(robot: Robot, q: object) -> jax.Array:
    """``T_world_tool`` of shape ``(*batch, 4, 4)`` for joint values ``q`` of shape ``(*batch, dof)``."""
    return tool_pose_core(robot, check_q(robot, q))


def link_poses(robot: Robot, q: object) -> jax.Array:
    """``Ts_world_link`` of shape ``(*batch, num_links, 4, 4)``, links in ``robot.link_names`` order."""
    return link_poses_core(robot, check_q(robot, q))


@jax.jit
def tool_tilt_core(robot: Robot, q: jax.Array) -> jax.Array:
    c = tilt_cos_soa(robot, jnp.moveaxis(q, -1, 0))
    return jnp.arccos(jnp.clip(c, -1.0, 1.0))


def tool_tilt(robot: Robot, q: object) -> jax.Array:
    """Angle between the tool z axis and world −z [rad], shape ``(*batch,)``."""
    return tool_tilt_core(robot, check_q(robot, q))


def jacobian_soa(robot: Robot, q: jax.Array) -> tuple[Frame, jax.Array]:
    """Tool frame and geometric Jacobian ``(6, dof, *B)`` (rows: linear xyz, angular xyz) in the world."""
    frames = frames_soa(robot, q)
    tool = link_soa(robot, frames, len(robot.link_names) - 1)
    pt = tool[1]
    cols = []
    for i in range(1, robot.dof + 1):
        R, p = frames[i]
        z = (R[2], R[5], R[8])  # joint i rotates about the z axis of its internal frame
        d = tuple(pt[a] - p[a] for a in range(3))
        lin = (z[1] * d[2] - z[2] * d[1], z[2] * d[0] - z[0] * d[2], z[0] * d[1] - z[1] * d[0])
        cols.append(jnp.stack(jnp.broadcast_arrays(*lin, *z)))
    return tool, jnp.stack(cols, 1)


@jax.jit
def jacobian_core(robot: Robot, q: jax.Array) -> jax.Array:
    _, J = jacobian_soa(robot, jnp.moveaxis(q, -1, 0))
    return jnp.moveaxis(J, (0, 1), (-2, -1))


def jacobian(robot: Robot, q: object) -> jax.Array:
    """Geometric Jacobian of the tool, ``(*batch, 6, dof)``, linear rows first, world frame."""
    return jacobian_core(robot, check_q(robot, q))


def link_pose_host(robot: Robot, q: np.ndarray, link: int) -> np.ndarray:
    """Float64 numpy FK of link ``link`` (index into ``robot.link_names``; the tool is the last) for ``q (N, dof)``:
    ``(N, 4, 4)``. For a few configurations on the host (load-time checks, a chart's reference): no JAX program
    to trace, compile or load."""
    q = np.asarray(q, np.float64)
    T = np.tile(np.eye(4), (len(q), 1, 1))
    C_R, C_p = np.asarray(robot.C_R, np.float64), np.asarray(robot.C_p, np.float64)
    for i in range(robot.link_frame[link]):
        C = np.eye(4)
        C[:3, :3], C[:3, 3] = C_R[i], C_p[i]
        c, s = np.cos(q[:, i]), np.sin(q[:, i])
        Rz = np.tile(np.eye(4), (len(q), 1, 1))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1] = c, -s, s, c
        T = T @ C @ Rz
    return T @ np.asarray(robot.T_frame_link[link], np.float64)
